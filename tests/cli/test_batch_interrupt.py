"""Fault injection: a batch of 12 takes stopped at random points, 20 times (issue 13).

Each time, ``python -m dance_keypose detect FOLDER --jobs 2 --out-dir OUT`` gets SIGINT or SIGTERM,
sent to the batch alone or to its whole process group (as Ctrl-C does), after a random delay. Then:
every input's hash is unchanged; the exit status is 128 + the signal (or 0 when the batch had
finished); the summary lists all 12 takes with their status; every result and report on disk is
complete and listed as ``ok``, and no temporary file is left; no worker printed a traceback. The
next round runs the same command, which keeps the finished takes and goes on with the rest; when
a round finds everything done, the results are removed so that the next round stops a real run.
"""

from __future__ import annotations

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy", reason="the bpy module is not installed")

from dance_keypose.cli.summary import SUMMARY_NAME  # noqa: E402
from tests.cli.takes import _env, _sha, build_takes  # noqa: E402
from tests.conftest import ROOT  # noqa: E402

N_TAKES = 12
N_ROUNDS = 20
#: Short takes: building and detecting each stays well under a second of analysis. 8 beats: since the
#: DP beat tracker, 6 beats of this scenario give no key pose (some seeds no beat at all); 8 give the
#: truth's 2 key poses for seeds 0-5.
SCENARIO = {"name": "clean", "seed": 3, "fps": 30.0, "sr": 16000, "n_beats": 8}
SEED = 20261216
#: Longest wait before the signal: a few takes finish in a round, so that the rounds stop the batch
#: at every stage (starting, between takes, during a take, while one writes) and the run time stays short.
MAX_DELAY_S = 7.0


def _start(folder: Path, out: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "dance_keypose", "detect", str(folder), "--jobs", "2",
                             "--out-dir", str(out)], cwd=ROOT, env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


_OPENED: set = set()


def _state(out: Path) -> dict:
    """Every file in ``out`` with its modification time."""
    return {p.name: p.stat().st_mtime_ns for p in out.iterdir()} if out.exists() else {}


def _check_round(out: Path, code: int, stderr: str, names: list[str], before: dict | None = None) -> dict | None:
    """What must hold after every round, stopped or not; returns the summary (None: none was written)."""
    assert "Traceback" not in stderr, stderr[-3000:]
    if before is not None and _state(out) == before:  # stopped while Python was starting: nothing done
        # before our handlers are installed the interpreter may die of the signal itself (a shell
        # reports that as 128 + signal too)
        assert code in (128 + signal.SIGINT, -signal.SIGINT, -signal.SIGTERM), (code, stderr)
        return None
    assert code in (0, 128 + signal.SIGINT, 128 + signal.SIGTERM), (code, stderr)
    summary = json.loads((out / SUMMARY_NAME).read_text())
    assert summary["generator"] == "dance_keypose"
    assert sorted(Path(t["input"]).name for t in summary["takes"]) == names
    assert summary["complete"] is (code == 0)
    if code:
        assert summary["interrupted_by"] == signal.Signals(code - 128).name
    statuses = {t["status"] for t in summary["takes"]}
    assert statuses <= ({"ok"} if code == 0 else {"ok", "interrupted", "not_started"}), statuses
    listed = {Path(t["output"]).name for t in summary["takes"] if t["status"] == "ok"}
    reports = {Path(t["report"]).name for t in summary["takes"] if t["status"] == "ok"}
    assert {p.name for p in out.glob("*_keyposes.blend")} == listed
    assert {p.name for p in out.glob("*_keyposes.json")} == reports
    for name in listed:
        report = json.loads((out / name.replace(".blend", ".json")).read_text())
        assert report["status"] == "ok" and report["key_poses"]
        stamp = (name, (out / name).stat().st_mtime_ns)
        if stamp not in _OPENED:  # a whole file: it opens and holds the markers its report names
            bpy.ops.wm.open_mainfile(filepath=str(out / name), load_ui=False, use_scripts=False)
            markers = {m.name for s in bpy.data.scenes for m in s.timeline_markers}
            assert {b["marker"] for b in report["beats"] if b["marker"]} <= markers
            _OPENED.add(stamp)
    leftovers = [p.name for p in out.iterdir() if p.name.startswith(".") or p.name.endswith("@")]
    assert leftovers == []
    return summary


@pytest.mark.slow
def test_a_batch_stopped_at_random_points_keeps_everything_whole_and_finishes_on_rerun(tmp_path):
    made = build_takes(tmp_path / "build", SCENARIO)
    folder = tmp_path / "takes"
    shutil.copytree(made["folder"] / "media", folder / "media")
    names = [f"take_{n:02d}.blend" for n in range(1, N_TAKES + 1)]
    for name in names:
        shutil.copy(made["take"], folder / name)
    shas = {p: _sha(p) for p in folder.rglob("*") if p.is_file()}
    out = tmp_path / "out"

    rng = random.Random(SEED)
    stopped = 0
    for round_ in range(N_ROUNDS):
        summary_path = out / SUMMARY_NAME
        if summary_path.exists() and all(t["status"] == "ok" for t in json.loads(summary_path.read_text())["takes"]):
            for p in [*out.glob("*_keyposes.*"), summary_path]:
                p.unlink()  # everything done: start over so that this round stops a real run
        before = _state(out)
        proc = _start(folder, out)
        time.sleep(rng.uniform(1.0, MAX_DELAY_S))
        how = rng.choice([signal.SIGINT, signal.SIGTERM])
        try:
            if rng.random() < 0.5:
                os.killpg(proc.pid, how)  # as Ctrl-C does: the batch and its workers
            else:
                os.kill(proc.pid, how)
        except ProcessLookupError:
            pass
        _, stderr = proc.communicate(timeout=600)
        summary = _check_round(out, proc.returncode, stderr, names, before)
        stopped += summary is not None and proc.returncode != 0
        assert {p: _sha(p) for p in shas} == shas, f"round {round_}: an input changed"
        if proc.returncode and summary is not None:
            assert summary["n_interrupted"] + summary["n_not_started"] > 0 or summary["n_ok"] == N_TAKES

    assert stopped >= N_ROUNDS // 2, f"only {stopped} of {N_ROUNDS} rounds were stopped mid-run"
    # the same command again finishes the rest and keeps what was done
    done = {str(folder / p.name.replace("_keyposes.json", ".blend")) for p in out.glob("*_keyposes.json")}
    proc = _start(folder, out)
    _, stderr = proc.communicate(timeout=600)
    summary = _check_round(out, proc.returncode, stderr, names)
    assert proc.returncode == 0 and summary["n_ok"] == N_TAKES
    assert {t["input"] for t in summary["takes"] if t["reused"]} == done
    assert {p: _sha(p) for p in shas} == shas

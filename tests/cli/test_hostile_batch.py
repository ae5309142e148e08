"""A hostile batch, short (issue 22): the faults of ``tools/hostile_batch.py`` on 6 takes, and the defects they found.

The short form: 6 takes (each with its own music), 4 seeded rounds: SIGKILL, one take's music replaced by
music of the same size with its old modification time, a full disk (RLIMIT_FSIZE, :mod:`tests.cli.hostile`),
and one of SIGINT/SIGTERM/SIGHUP; after each, the checks of :mod:`tests.cli.hostile_checks` (exit status,
the summary's truth, inputs unchanged, only our files in the out-dir, a rerun that redoes exactly what is
not up to date). Then the fixes, each on its own: a worker ends with its killed batch; a batch removes
what a run killed as a whole left; a single take removes its own leftovers.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from tests.cli.takes import _cli, _env
from tests.conftest import ROOT

N_TAKES = 6
SEED = 2212


@pytest.fixture(scope="module")
def takes(tmp_path_factory):
    pytest.importorskip("bpy", reason="the bpy module is not installed")
    from tests.cli.hostile import make_takes

    return make_takes(tmp_path_factory.mktemp("hostile"), N_TAKES)


@pytest.mark.slow
def test_a_short_hostile_batch_tells_the_truth_and_reruns_exactly_what_changed(takes, tmp_path):
    from tests.cli.hostile_checks import Hostile

    folder, names = takes
    game = Hostile(folder, names, tmp_path / "out")
    first = game.first_batch()
    assert first.code == 0, first.stderr
    game.same_time = True  # the replaced music: the same size, its old modification time
    blend_size = max(p.stat().st_size for p in game.out.glob("*_keyposes.blend"))
    rng = random.Random(SEED)
    faults = ["SIGKILL", "music_replaced", "disk_full", rng.choice(["SIGINT", "SIGTERM", "SIGHUP"])]
    rounds = [game.play(fault, rng, blend_size=blend_size) for fault in faults]
    assert [(r.fault, r.violations) for r in rounds] == [(f, []) for f in faults]
    assert sum(r.redone for r in rounds) + sum(r.code == 0 for r in rounds) > 0  # the faults met real work


_CHILD = textwrap.dedent("""
    import multiprocessing, os, sys, time
    from dance_keypose.cli.batch import stop_with_parent

    def body(parent):
        stop_with_parent(parent)
        time.sleep(60)

    if __name__ == "__main__":
        child = multiprocessing.get_context("spawn").Process(target=body, args=(os.getpid(),))
        child.start()
        print(child.pid, flush=True)
        time.sleep(60)
""")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_a_worker_ends_when_its_batch_is_killed(tmp_path):
    """A batch killed with SIGKILL (the OOM killer, a farm's timeout) leaves no worker writing beside the next run."""
    script = tmp_path / "batch.py"
    script.write_text(_CHILD)
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True, env=_env(), cwd=ROOT)
    child = int(proc.stdout.readline())
    time.sleep(1.0)  # the child is past its stop_with_parent
    os.kill(child, 0)  # alive
    proc.kill()
    proc.wait()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        os.kill(child, signal.SIGKILL)
        pytest.fail("the worker went on after its batch was killed")


def _leftovers(out, stem):
    names = [f".{stem}.blend.0123456789ab.part.blend", f".{stem}.blend.0123456789ab.part.blend@",
             f"{stem}.blend@", f".{stem}.blend.lock"]
    for name in names:
        (out / name).write_bytes(b"BLENDER-half")
    return [out / n for n in names]


@pytest.mark.slow
def test_a_batch_removes_what_a_run_killed_as_a_whole_left_also_beside_a_kept_take(takes, tmp_path):
    folder, names = takes
    out = tmp_path / "out"
    assert _cli("detect", folder, "--out-dir", out).returncode == 0
    left = _leftovers(out, f"{names[0]}_keyposes")  # SIGKILL to the process group: nobody tidied up
    again = _cli("detect", folder, "--out-dir", out)
    assert again.returncode == 0, again.stderr
    assert again.stdout.count("key poses -> ") == again.stdout.count("(up to date, kept)") == len(names)
    assert [p.name for p in left if os.path.lexists(p)] == []


def test_a_single_take_removes_its_own_leftovers(takes, tmp_path):
    folder, names = takes
    out = tmp_path / "out"
    out.mkdir()
    left = _leftovers(out, "r")
    proc = _cli("detect", folder / f"{names[0]}.blend", "--output", out / "r.blend")
    assert proc.returncode == 0, proc.stderr
    assert [p.name for p in left if os.path.lexists(p)] == []
    assert (out / "r.blend").stat().st_size > 1000


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the workers are found in /proc")
def test_a_sighup_to_a_worker_while_its_python_starts_does_not_fail_the_take(takes, tmp_path):
    """Workers ignore SIGINT and SIGHUP (the batch decides): also one that comes before the worker ignores it."""
    import shutil

    from tests.cli import hostile

    folder, names = takes
    one = tmp_path / "in"
    one.mkdir()
    shutil.copy(folder / f"{names[0]}.blend", one / "a.blend")  # its music stays where it is (an absolute path)
    shutil.copy(folder / f"{names[1]}.blend", one / "b.blend")
    proc = hostile.start_batch(one, tmp_path / "out")
    hit = set()
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline:
        for worker in set(hostile.workers(proc.pid)) - hit:  # at once: its Python is still starting
            os.kill(worker, signal.SIGHUP)
            hit.add(worker)
        time.sleep(0.005)
    stdout, stderr = proc.communicate(timeout=120)
    assert hit and proc.returncode == 0, (hit, stdout, stderr)
    assert stdout.count(" key poses -> ") == 2, stdout

"""Issue 22 (reliability round 3), the cases that run takes in Blender: the skip rule and the scene's music,
one writer per result, symlinked outputs and catalogs, batch names, a failed save, long names,
Blender's own lines, SIGHUP, the installed command on 4.5. Each test reproduces the review's case on
the short synthetic take (``tests.cli.takes``) and asserts the known answer.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

bpy = pytest.importorskip("bpy", reason="the bpy module is not installed")

from dance_keypose.cli import EXIT_FAILED, EXIT_OK, EXIT_USAGE  # noqa: E402
from tests.cli.takes import _cli, _env, _sha, build_takes, save_driver_copy  # noqa: E402
from tests.conftest import ROOT  # noqa: E402


@pytest.fixture(scope="module")
def takes(tmp_path_factory):
    """The test take and a copy of it with a Python-expression driver (the 4.5 exit hang)."""
    folder = tmp_path_factory.mktemp("round3")
    made = build_takes(folder)
    made["driver"] = save_driver_copy(made["take"], folder / "driver.blend")
    return made


def _batch_folder(takes, folder: Path, names=("a", "b")) -> Path:
    """A folder of takes (copies of the test take) that share the test take's music folder."""
    folder.mkdir(parents=True)
    shutil.copytree(takes["folder"] / "media", folder / "media")
    for name in names:
        shutil.copy(takes["take"], folder / f"{name}.blend")
    return folder


def _lines(text: str) -> list[str]:
    return [line for line in text.strip().splitlines() if line.strip()]


# ---------------------------------------------------------------- H1: the music a result depends on


def test_replacing_a_takes_music_redoes_it(takes, tmp_path):
    folder = _batch_folder(takes, tmp_path / "in")
    out = tmp_path / "out"
    first = _cli("detect", folder, "--out-dir", out)
    assert first.returncode == EXIT_OK, first.stderr
    report = json.loads((out / "a_keyposes.json").read_text())
    music = str(folder / "media" / "Dancer.flac")
    assert [(u["what"], u["path"]) for u in report["run"]["used"]] == [("sound", music)]
    kept = _cli("detect", folder, "--out-dir", out)
    assert kept.stdout.count("(up to date, kept)") == 2, kept.stdout
    with open(music, "ab") as f:  # other music: a different size (and time) than the report records
        f.write(b"\0" * 16)
    again = _cli("detect", folder, "--out-dir", out)
    assert again.returncode == EXIT_OK, again.stderr
    assert "up to date, kept" not in again.stdout and again.stdout.count(" key poses -> ") == 2, again.stdout


# ---------------------------------------------------------------- M1, L14: one writer, no backups, no chatter


def test_a_second_writer_of_a_result_is_refused_and_nothing_is_left_beside_it(takes, tmp_path):
    from dance_keypose.cli import locks

    out = tmp_path / "out"
    result = out / "r.blend"
    with locks.result_lock(result):  # another run is writing this result
        busy = _cli("detect", takes["take"], "--output", result, "--report", out / "r.json")
    assert busy.returncode == EXIT_FAILED
    assert f"another dance_keypose run (process {os.getpid()}) is writing {result}" in busy.stderr
    assert not result.exists() and not (out / "r.json").exists()
    for _ in range(2):  # the second run replaces the first run's result
        proc = _cli("detect", takes["take"], "--output", result, "--report", out / "r.json")
        assert proc.returncode == EXIT_OK, proc.stderr
        assert "Info:" not in proc.stdout + proc.stderr and "Saved" not in proc.stdout + proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ["blender_assets.cats.txt", "r.blend", "r.json"]  # no .blend1


# ---------------------------------------------------------------- M6, L2: symlinks and catalogs


def test_a_symlinked_output_never_writes_the_catalogs_of_the_links_folder(takes, tmp_path):
    library = tmp_path / "lib"
    library.mkdir()
    (library / "library.blend").write_bytes(takes["take"].read_bytes())
    cats = library / "blender_assets.cats.txt"
    cats.write_text("VERSION 1\n\n1a2b3c4d-0000-0000-0000-000000000001:Mine:Mine\n")
    before = {p.name: _sha(p) for p in library.iterdir()}
    out = tmp_path / "out"
    out.mkdir()
    (out / "latest.blend").symlink_to("../lib/library.blend")
    proc = _cli("detect", takes["take"], "--output", out / "latest.blend")
    assert proc.returncode == EXIT_OK, proc.stderr
    assert {p.name: _sha(p) for p in library.iterdir()} == before  # the user's library untouched
    assert not (out / "latest.blend").is_symlink() and (out / "blender_assets.cats.txt").is_file()


def test_catalogs_that_cannot_be_written_are_one_warning(takes, tmp_path):
    out = tmp_path / "out"
    (out / "blender_assets.cats.txt").mkdir(parents=True)  # cannot be read nor appended to (also as root)
    proc = _cli("detect", takes["take"], "--output", out / "r.blend", "--report", out / "r.json")
    assert proc.returncode == EXIT_OK, proc.stderr
    assert "Traceback" not in proc.stderr
    warning = [w for w in json.loads((out / "r.json").read_text())["warnings"] if "asset catalogs" in w]
    assert len(warning) == 1 and "Is a directory" in warning[0], warning
    assert any(line.startswith("warning: the asset catalogs were not written") for line in _lines(proc.stderr))


# ---------------------------------------------------------------- M7, L13: batch names, ours only replaced


def test_batch_results_are_named_by_the_take_and_never_replace_anothers(takes, tmp_path):
    x = _batch_folder(takes, tmp_path / "x", names=("take",))
    y = _batch_folder(takes, tmp_path / "y", names=("take",))
    out = tmp_path / "out"
    both = _cli("detect", x, y, "--out-dir", out)
    assert both.returncode == EXIT_USAGE and "would both write" in both.stderr and not out.exists()
    first = _cli("detect", x, "--out-dir", out)
    assert first.returncode == EXIT_OK, first.stderr
    before = _sha(out / "take_keyposes.blend")
    other = _cli("detect", y, "--out-dir", out)
    assert other.returncode == EXIT_USAGE
    assert f"holds the result of another take ({x / 'take.blend'})" in other.stderr
    assert _sha(out / "take_keyposes.blend") == before


def test_a_folder_batch_never_replaces_a_users_own_keyposes_file(takes, tmp_path):
    folder = _batch_folder(takes, tmp_path / "d", names=("a",))
    mine = folder / "a_keyposes.blend"
    shutil.copy(takes["take"], mine)  # the user's own file of that name
    before = _sha(mine)
    proc = _cli("detect", folder)
    assert proc.returncode == EXIT_USAGE
    assert f"{mine} exists and is not a result dance_keypose wrote" in proc.stderr
    assert _sha(mine) == before
    mine.unlink()
    assert _cli("detect", folder).returncode == EXIT_OK
    assert _cli("detect", folder, "--no-skip-existing").returncode == EXIT_OK  # our own result is replaced


# ---------------------------------------------------------------- L3, L8: long names, a failed save


def test_a_long_report_name_is_written(takes, tmp_path):
    name = "L" * 235
    report = tmp_path / f"{name}_keyposes.json"
    proc = _cli("detect", takes["take"], "--output", tmp_path / "r.blend", "--report", report)
    assert proc.returncode == EXIT_OK, proc.stderr
    assert json.loads(report.read_text())["status"] == "ok"


def test_a_failed_save_leaves_nothing_behind(takes, tmp_path, monkeypatch):
    from dance_keypose.cli import take as take_module
    from dance_keypose.cli.jobs import Job
    from dance_keypose.core.errors import SceneError
    from dance_keypose.run_options import RunOptions

    out = tmp_path / "out"
    out.mkdir()
    monkeypatch.setattr(take_module, "part_path", lambda path: str(tmp_path / "gone" / "x.blend"))  # cannot save
    job = Job(label="t", options=RunOptions(), blend=str(takes["take"]), output=str(out / "r.blend"),
              report=str(out / "r.json"), figure=str(out / "r.png"))
    with pytest.raises(SceneError, match=r"cannot save .*r\.blend: .* MB free in "):
        take_module.run_job(job)
    assert list(out.iterdir()) == []  # no figure, no catalog file, no report, no lock


# ---------------------------------------------------------------- L15: SIGHUP


def test_sighup_stops_a_batch_with_its_summary(takes, tmp_path):
    folder = _batch_folder(takes, tmp_path / "in", names=("a", "b", "c", "d"))
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "dance_keypose", "detect", str(folder), "--out-dir", str(out)],
                            cwd=ROOT, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not list(out.glob("*_keyposes.json")) and time.monotonic() < deadline:
        time.sleep(0.2)  # the first take is done: the batch is under way
    proc.send_signal(signal.SIGHUP)
    stdout, stderr = proc.communicate(timeout=180)
    assert proc.returncode == 128 + signal.SIGHUP, stderr
    summary = json.loads((out / "dance_keypose_summary.json").read_text())
    assert summary["interrupted_by"] == "SIGHUP" and summary["complete"] is False
    assert summary["n_takes"] == 4 and summary["n_ok"] >= 1 and "Traceback" not in stderr
    assert "stopped by SIGHUP" in stdout


# ---------------------------------------------------------------- M5: the installed command ends (bpy 4.5)


@pytest.mark.parametrize("entry", ["pyproject", "dance_keypose.cli:main"])
def test_the_installed_command_ends_after_a_file_with_a_python_driver(takes, tmp_path, entry):
    """As pip's console script calls ``[project.scripts]`` (``sys.exit(entry())``), not ``python -m``; also
    a console script installed before the entry point was ``console`` (it calls ``main``)."""
    if entry == "pyproject":
        entry = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]["dance-keypose"]
    module, func = entry.split(":")
    script = f"import sys; sys.argv[0] = 'dance-keypose'; from {module} import {func}; sys.exit({func}())"
    proc = subprocess.run([sys.executable, "-c", script, "detect", str(takes["driver"]), "--output",
                           str(tmp_path / "o.blend")], capture_output=True, text=True, env=_env(), cwd=ROOT,
                          timeout=120)
    assert proc.returncode == EXIT_OK, proc.stderr
    assert (tmp_path / "o.blend").is_file()


# ---------------------------------------------------------------- L10: a rig moved only by constraints


def test_a_retarget_rig_moved_only_by_constraints_is_read_through_the_depsgraph(takes, tmp_path):
    """A second armature, active, without keys, each bone Copy Transforms to the dancer's: the same take."""
    bpy.ops.wm.open_mainfile(filepath=str(takes["take"]))
    dancer = bpy.data.objects["Dancer"]
    puppet = bpy.data.objects.new("Puppet", dancer.data.copy())
    bpy.context.scene.collection.objects.link(puppet)
    puppet.matrix_world = dancer.matrix_world
    bpy.context.view_layer.update()  # the new object's pose exists once evaluated
    for pb in puppet.pose.bones:
        c = pb.constraints.new("COPY_TRANSFORMS")
        c.target, c.subtarget = dancer, pb.name
    bpy.context.view_layer.objects.active = puppet
    scene_path = tmp_path / "constrained.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(scene_path), copy=True)
    plain = _cli("detect", takes["take"], "--output", tmp_path / "plain.blend", "--report", tmp_path / "plain.json")
    proc = _cli("detect", scene_path, "--output", tmp_path / "r.blend", "--report", tmp_path / "r.json")
    assert plain.returncode == EXIT_OK and proc.returncode == EXIT_OK, proc.stderr
    want, got = (json.loads((tmp_path / f"{n}.json").read_text()) for n in ("plain", "r"))
    assert got["armature"] == "Puppet"
    assert [k["frame"] for k in got["key_poses"]] == [k["frame"] for k in want["key_poses"]]

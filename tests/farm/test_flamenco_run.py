"""The compiled Flamenco tasks run on this machine, as a worker runs them, the bpy module as ``{blender}``.

Each task's command line is the worker's (``{blender} {blenderArgs}`` expanded, Flamenco's default
``-b -y``), run through ``blender_standin.py``; its output is read as the worker reads it: a
``Time:`` line is a step, ``Saved: '<file>'`` the job's preview. Both ways of submitting are run:
as the Blender add-on submits (its own count of the takes) and as a bare API submission.
"""

from __future__ import annotations

import json
import os
import random
from pathlib import Path

import pytest

from dance_keypose.cli import manifest as mf
from dance_keypose.cli.progress_lines import take_lines, timecode
from tests.conftest import ROOT
from tests.farm.jobtype import NODE, command, compile_job, run_on_worker

ADDON = "bl_ext.user_default.dance_keypose"
needs_node = pytest.mark.skipif(NODE is None, reason="node is not installed (needed to run the job compiler)")


@pytest.mark.parametrize("seconds, text", [(0, "00:00.00"), (12.344, "00:12.34"), (59.999, "01:00.00"),
                                           (754.5, "12:34.50"), (3600, "01:00:00.00"), (3723.456, "01:02:03.46")])
def test_time_lines_read_like_blenders(seconds, text):
    assert timecode(seconds) == text


def test_a_take_prints_a_step_and_its_figure(tmp_path):
    figure = tmp_path / "t_keyposes.png"
    row = {"status": "ok", "seconds": 12.3, "figure": str(figure), "reused": False}
    assert take_lines("d/t.blend", row) == ["Time: 00:12.30 (d/t.blend)"]  # no figure on disk: no preview
    figure.write_bytes(b"\x89PNG\r\n\x1a\n")
    assert take_lines("d/t.blend", row) == ["Time: 00:12.30 (d/t.blend)", f"Saved: '{figure}'"]
    assert take_lines("d/t.blend", {**row, "reused": True})[0] == "Time: 00:00.00 (d/t.blend)"
    assert take_lines("x", {"status": "failed", "seconds": 1.0, "figure": None}) == ["Time: 00:01.00 (x)"]
    assert take_lines("x", {"status": "interrupted", "seconds": None, "figure": None}) == []


def test_progress_lines_are_for_a_batch(capsys):
    from dance_keypose.cli import EXIT_USAGE, main

    assert main(["detect", str(ROOT / "sample_scenes" / "aizu_clean.blend"), "--progress-lines"]) == EXIT_USAGE
    assert "--progress-lines is for a batch" in capsys.readouterr().err


def _library(tmp_path: Path, n: int) -> Path:
    """``n`` takes (the sample scenes, linked) in folders with spaces, several sharing a file name."""
    library = tmp_path / "mocap library"
    scenes = sorted((ROOT / "sample_scenes").glob("*.blend"))
    lines = []
    for i in range(n):
        scene = scenes[i % len(scenes)]
        folder = library / f"day {i % 4}" / f"dancer {i // 4}"
        folder.mkdir(parents=True)
        for source in (scene, scene.with_suffix(".flac")):
            os.symlink(source, folder / source.name)
        lines.append(f"{folder.relative_to(library).as_posix()}/{scene.name}")
    manifest = library / "takes list.txt"
    manifest.write_text(f"# {n} takes\n\n" + "\n".join(lines) + "\n", encoding="utf-8")
    return manifest


def _tasks(submission: str, manifest: Path, out: Path, **values) -> list[dict]:
    """As submitted: the add-on counts the takes itself (linked Takes), an API caller gives the count."""
    sent = {"manifest": str(manifest), "out_dir": str(out), **values}
    if submission == "api":
        sent["n_takes"] = len(mf.read_manifest(manifest).takes)
    return compile_job(sent, submission=submission, blend_file=manifest.parent / "submit.blend")["tasks"]


@needs_node
@pytest.mark.parametrize("submission", ["addon", "api"])
def test_the_recorded_merge_task_runs_here(tmp_path, submission):
    """The merge command as compiled, on shard summaries of a simulated run (one shard absent)."""
    pytest.importorskip("bpy", reason="the bpy module is not installed")
    from dance_keypose.cli import merge

    library = tmp_path / "mocap library"
    library.mkdir()
    manifest = library / "takes list.txt"
    manifest.write_text("".join(f"day {i % 2}/take {i:02d}.blend\n" for i in range(20)), encoding="utf-8")
    m = mf.read_manifest(manifest)
    out = tmp_path / "results dir"
    tasks = _tasks(submission, manifest, out, chunk_size=5)
    for k in (1, 2, 3):  # shard 4 of 4 never ran
        rows = [{"input": t.input, "status": "ok", "ok": True, "seconds": 1.0} for t in mf.shard_takes(m.takes, k, 4)]
        merge.write_shard_summary(rows, out, manifest=m, shard=(k, 4))
    run, steps, previews = run_on_worker(tasks[-1], cwd=tmp_path)
    assert run.returncode == 1, run.stdout + run.stderr  # missing takes fail the merge, even with --allow-failed
    summary = json.loads((out / mf.SUMMARY_NAME).read_text())
    assert (summary["n_ok"], summary["n_missing"]) == (15, 5) and summary["shards_absent"] == ["4/4"]
    assert "20 takes: 15 ok, 0 empty, 0 failed, 5 missing" in run.stdout
    assert (steps, previews) == (0, [])


@needs_node
@pytest.mark.slow
@pytest.mark.parametrize("submission", ["addon", "api"])
def test_each_take_is_a_step_and_its_figure_the_jobs_preview(tmp_path, submission):
    """3 takes in 2 tasks with figures: a step per take (kept ones too), each figure a preview."""
    pytest.importorskip("bpy", reason="the bpy module is not installed")
    pytest.importorskip("matplotlib", reason="figures need matplotlib")
    manifest = _library(tmp_path, 3)
    out = tmp_path / "results dir"
    detect = _tasks(submission, manifest, out, chunk_size=2, figures=True)[:-1]
    assert [command(t)["totalStepCount"] for t in detect] == [2, 2]
    takes = mf.read_manifest(manifest).takes
    for rerun in (False, True):
        for k, task in enumerate(detect, start=1):
            run, steps, previews = run_on_worker(task, cwd=tmp_path)
            assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
            own = mf.shard_takes(takes, k, len(detect))
            assert steps == len(own) and ("up to date, kept" in run.stdout) == rerun
            assert sorted(previews) == sorted(mf.outputs_for(t, out)["figure"] for t in own)
            assert all(Path(p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in previews)


@needs_node
@pytest.mark.slow
def test_the_compiled_job_runs_here_and_merges_every_take_once(tmp_path):
    """20 takes in 4 tasks, run in any order, one twice; both submissions give the same tasks."""
    pytest.importorskip("bpy", reason="the bpy module is not installed")
    manifest = _library(tmp_path, 20)
    out = tmp_path / "results dir"
    tasks = _tasks("addon", manifest, out, chunk_size=6)
    assert tasks == _tasks("api", manifest, out, chunk_size=6)
    detect, merge = tasks[:-1], tasks[-1]
    takes = mf.read_manifest(manifest).takes
    order = detect + detect[:1]  # any order, one task twice (a retried task)
    random.Random(1).shuffle(order)
    seen = set()
    for task in order:
        run, steps, _ = run_on_worker(task, cwd=tmp_path)
        assert run.returncode == 0, f"{task['name']}: {run.stdout[-2000:]}{run.stderr[-2000:]}"
        assert ("up to date, kept" in run.stdout) == (task["name"] in seen), run.stdout  # a retry keeps them
        args = command(task)["parameters"]["args"]
        k, n = mf.parse_shard(args[args.index("--shard") + 1])
        assert steps == len(mf.shard_takes(takes, k, n)) <= command(task)["totalStepCount"]
        seen.add(task["name"])
    assert not (out / mf.SUMMARY_NAME).exists()  # only the merge task writes it
    run, _, _ = run_on_worker(merge, cwd=tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "20 takes: 20 ok, 0 empty, 0 failed, 0 missing" in run.stdout
    summary = json.loads((out / mf.SUMMARY_NAME).read_text())
    assert summary["shards_absent"] == [] and len(summary["shards"]) == len(detect)
    for entry in summary["shards"]:  # each shard's summary lists its own takes, once
        shard = json.loads((out / entry["file"]).read_text())
        k, n = mf.parse_shard(shard["shard"])
        assert sorted(r["key"] for r in shard["takes"]) == sorted(t.key for t in mf.shard_takes(takes, k, n))
    keys = [row["key"] for row in summary["takes"]]
    assert sorted(keys) == sorted(t.key for t in takes) and len(set(keys)) == 20
    assert summary["n_ok"] + summary["n_empty"] == 20 and summary["n_missing"] == summary["n_failed"] == 0
    for take in takes:
        assert Path(mf.outputs_for(take, out)["report"]).is_file()

"""The Flamenco job type (``farm/flamenco/dance_keypose.js``) compiled under node, no farm needed.

``flamenco_stub.js`` stands in for the Manager's job compiler runtime (``author.Task``,
``author.Command``, ``print``, ``job.addTask``) and records the tasks. The checks: one task per
chunk plus a merge depending on all of them, the exact Blender command line (every path one
argument, spaces and all), the settings' ``eval`` counting a manifest's takes as the Flamenco
add-on evaluates it, and the shards the tasks name covering every take once. The last test runs
the recorded commands on this machine, the bpy module standing in for ``{blender}``, once
``detect`` reads manifests (``--manifest``, ``--shard``).
"""

from __future__ import annotations

import json
import math
import os
import random
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from dance_keypose.cli import manifest as mf
from tests.conftest import ROOT

JOB_TYPE = ROOT / "farm" / "flamenco" / "dance_keypose.js"
STUB = Path(__file__).with_name("flamenco_stub.js")
STANDIN = Path(__file__).with_name("blender_standin.py")
NODE = shutil.which("node")
ADDON = "bl_ext.user_default.dance_keypose"
BLENDER_PREFIX = ["-b", "--factory-startup", "--addons", ADDON]

pytestmark = pytest.mark.skipif(NODE is None, reason="node is not installed (needed to run the job compiler)")


def compile_job(settings: dict, *, ok: bool = True) -> dict:
    run = subprocess.run([NODE, str(STUB), str(JOB_TYPE), json.dumps(settings)],
                         capture_output=True, text=True, timeout=60)
    result = json.loads(run.stdout)
    assert (run.returncode == 0) == ok, run.stdout + run.stderr
    return result


def _settings(**changes) -> dict:
    base = {"manifest": "/srv/mocap library/spring takes.txt", "out_dir": "/srv/results/spring run",
            "n_takes": 20, "chunk_size": 5}
    return {**base, **changes}


def _params(task: dict) -> dict:
    (command,) = task["commands"]
    assert command["name"] == "blender-render"
    return command["parameters"]


def _argv(task: dict) -> list[str]:
    """The command line the worker runs: {exe} {exeArgs} {argsBefore} {blendfile} {args} (no shell)."""
    p = _params(task)
    assert p["exeArgs"] == "" and p["blendfile"] == ""  # the worker drops an empty blend file
    return [p["exe"], *p["argsBefore"], *p["args"]]


@pytest.mark.parametrize("chunk_size, n_detect", [(1, 20), (3, 7), (5, 4), (7, 3), (20, 1), (50, 1)])
def test_one_task_per_chunk_and_a_merge_that_waits_for_all(chunk_size, n_detect):
    tasks = compile_job(_settings(chunk_size=chunk_size))["tasks"]
    assert n_detect == math.ceil(20 / chunk_size)
    assert len(tasks) == n_detect + 1
    detect, merge = tasks[:-1], tasks[-1]
    assert [t["name"] for t in detect] == [f"detect-{k}-of-{n_detect}" for k in range(1, n_detect + 1)]
    assert all(t["type"] == "blender" and t["dependencies"] == [] for t in detect)
    assert merge["name"] == "merge-summaries" and merge["type"] == "blender"
    assert sorted(merge["dependencies"]) == sorted(t["name"] for t in detect)


def test_the_command_lines_with_paths_with_spaces():
    tasks = compile_job(_settings(detect_args='--mode full --truth-tolerance 0.1 --scene "Take 1"'))["tasks"]
    assert _argv(tasks[1]) == [
        "{blender}", *BLENDER_PREFIX, "--command", "dance_keypose", "detect",
        "--manifest", "/srv/mocap library/spring takes.txt", "--shard", "2/4",
        "--out-dir", "/srv/results/spring run", "--skip-existing", "--allow-failed-takes",
        "--mode", "full", "--truth-tolerance", "0.1", "--scene", "Take 1"]
    assert _argv(tasks[-1]) == [
        "{blender}", *BLENDER_PREFIX, "--command", "dance_keypose", "summary", "merge",
        "/srv/results/spring run", "--manifest", "/srv/mocap library/spring takes.txt", "--allow-failed"]


def test_settings_change_the_command():
    settings = _settings(blender="C:\\Program Files\\Blender Foundation\\Blender 4.5\\blender.exe",
                         addon_module="bl_ext.studio_repo.dance_keypose", skip_existing=False,
                         failed_takes_fail_job=True, detect_args="--figures  --beats 'C:\\beat files\\b.txt'")
    tasks = compile_job(settings)["tasks"]
    argv = _argv(tasks[0])
    assert argv[0] == settings["blender"]  # one argument, backslashes and spaces kept
    assert argv[1:5] == ["-b", "--factory-startup", "--addons", "bl_ext.studio_repo.dance_keypose"]
    assert "--jobs" not in argv  # inside Blender the takes of a task run one after another
    assert "--skip-existing" not in argv and "--allow-failed-takes" not in argv
    assert "--no-skip-existing" in argv  # a manifest run keeps up-to-date takes unless told not to
    assert argv[-3:] == ["--figures", "--beats", "C:\\beat files\\b.txt"]
    assert "--allow-failed" not in _argv(tasks[-1])


@pytest.mark.parametrize("changes, message", [
    ({"n_takes": 0}, "n_takes"), ({"chunk_size": 0}, "chunk_size"), ({"chunk_size": 2.5}, "chunk_size"),
    ({"manifest": ""}, "manifest"), ({"detect_args": "--scene 'Take 1"}, "unbalanced"),
])
def test_bad_settings_are_refused(changes, message):
    result = compile_job(_settings(**changes), ok=False)
    assert message in result["error"]


def test_defaults_and_settings_metadata():
    result = compile_job({"manifest": "m.txt", "out_dir": "out", "n_takes": 45})
    keys = {s["key"]: s for s in result["job_type"]["settings"]}
    assert {"manifest", "out_dir", "n_takes", "chunk_size", "blender", "addon_module", "detect_args"} <= set(keys)
    assert keys["manifest"]["subtype"] == "file_path" and keys["out_dir"]["subtype"] == "dir_path"
    assert result["settings"]["chunk_size"] == 20 and len(result["tasks"]) == 3 + 1
    assert result["settings"]["addon_module"] == ADDON and result["settings"]["blender"] == "{blender}"


def _eval_setting(expression: str, manifest: Path):
    """As the Flamenco add-on evaluates a setting: ``eval(expr, {}, locals)``."""
    settings = SimpleNamespace(manifest=str(manifest))
    local = {"bpy": None, "C": None, "jobname": "job", "Path": Path, "abspath": os.path.abspath,
             "last_n_dir_parts": None, "settings": settings}
    return eval(expression, {}, local)  # noqa: S307 - the job type's own expression, as Flamenco runs it


def test_the_take_count_eval_counts_the_manifest_like_read_manifest(tmp_path):
    manifest = tmp_path / "takes.txt"
    manifest.write_text("\ufeff# spring\n\na/t1.blend\n  b/t2.blend\n   # indented comment\n"
                        '{"input": "c/t3.bvh", "audio": "c/m.flac"}\n\n', encoding="utf-8")
    (expression,) = [s["eval"] for s in compile_job(_settings())["job_type"]["settings"] if s["key"] == "n_takes"]
    assert _eval_setting(expression, manifest) == len(mf.read_manifest(manifest).takes) == 3


@pytest.mark.parametrize("chunk_size", [1, 3, 6, 20])
def test_the_tasks_shards_cover_every_take_once(tmp_path, chunk_size):
    manifest = tmp_path / "takes.txt"
    manifest.write_text("".join(f"s{i % 3}/take {i:02d}.blend\n" for i in range(20)), encoding="utf-8")
    m = mf.read_manifest(manifest)
    tasks = compile_job(_settings(manifest=str(manifest), chunk_size=chunk_size))["tasks"][:-1]
    seen = []
    for task in tasks:
        args = _params(task)["args"]
        k, n = mf.parse_shard(args[args.index("--shard") + 1])
        seen += [t.key for t in mf.shard_takes(m.takes, k, n)]
    assert sorted(seen) == sorted(t.key for t in m.takes)
    sizes = [len(mf.shard_takes(m.takes, k, len(tasks))) for k in range(1, len(tasks) + 1)]
    assert max(sizes) <= chunk_size and max(sizes) - min(sizes) <= 1


# --------------------------------------------------------------------------------------------
# The recorded commands, run here


def _detect_reads_manifests() -> bool:
    run = subprocess.run([sys.executable, "-m", "dance_keypose", "detect", "--help"], cwd=ROOT,
                         capture_output=True, text=True, timeout=120)
    return "--manifest" in run.stdout


def _run(argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """A recorded command line, ``{blender}`` = the bpy module, from another folder than the repo."""
    assert argv[0] == "{blender}"
    return subprocess.run([sys.executable, str(STANDIN), *argv[1:]], cwd=cwd,
                          capture_output=True, text=True, timeout=900)


def test_the_recorded_merge_task_runs_here(tmp_path):
    """The merge command as compiled, on shard summaries of a simulated run (one shard absent)."""
    pytest.importorskip("bpy", reason="the bpy module is not installed")
    from dance_keypose.cli import merge

    library = tmp_path / "mocap library"
    library.mkdir()
    manifest = library / "takes list.txt"
    manifest.write_text("".join(f"day {i % 2}/take {i:02d}.blend\n" for i in range(20)), encoding="utf-8")
    m = mf.read_manifest(manifest)
    out = tmp_path / "results dir"
    tasks = compile_job(_settings(manifest=str(manifest), out_dir=str(out), chunk_size=5,
                                  addon_module="dance_keypose"))["tasks"]
    for k in (1, 2, 3):  # shard 4 of 4 never ran
        rows = [{"input": t.input, "status": "ok", "ok": True, "seconds": 1.0} for t in mf.shard_takes(m.takes, k, 4)]
        merge.write_shard_summary(rows, out, manifest=m, shard=(k, 4))
    run = _run(_argv(tasks[-1]), cwd=tmp_path)
    assert run.returncode == 1, run.stdout + run.stderr  # missing takes fail the merge, even with --allow-failed
    summary = json.loads((out / mf.SUMMARY_NAME).read_text())
    assert (summary["n_ok"], summary["n_missing"]) == (15, 5) and summary["shards_absent"] == ["4/4"]
    assert "20 takes: 15 ok, 0 empty, 0 failed, 5 missing" in run.stdout


@pytest.mark.slow
def test_the_compiled_job_runs_here_and_merges_every_take_once(tmp_path):
    pytest.importorskip("bpy", reason="the bpy module is not installed")
    if not _detect_reads_manifests():
        pytest.skip("needs detect --manifest (and --shard, --skip-existing, --allow-failed-takes)")
    library = tmp_path / "mocap library"
    lines = []
    scenes = sorted((ROOT / "sample_scenes").glob("*.blend"))
    for i in range(20):  # 20 takes in folders with spaces, several sharing a file name
        scene = scenes[i % len(scenes)]
        folder = library / f"day {i % 4}" / f"dancer {i // 4}"
        folder.mkdir(parents=True)
        for source in (scene, scene.with_suffix(".flac")):
            os.symlink(source, folder / source.name)
        lines.append(f"{folder.relative_to(library).as_posix()}/{scene.name}")
    manifest = library / "takes list.txt"
    manifest.write_text("# 20 takes\n" + "\n".join(lines) + "\n", encoding="utf-8")
    out = tmp_path / "results dir"
    n_takes = _eval_setting(next(s["eval"] for s in compile_job(_settings())["job_type"]["settings"]
                                 if s["key"] == "n_takes"), manifest)
    tasks = compile_job(_settings(manifest=str(manifest), out_dir=str(out), n_takes=n_takes, chunk_size=6,
                                  addon_module="dance_keypose"))["tasks"]
    detect, merge = tasks[:-1], tasks[-1]
    order = detect + detect[:1]  # any order, one task twice (a retried task)
    random.Random(1).shuffle(order)
    seen = set()
    for task in order:
        run = _run(_argv(task), cwd=tmp_path)
        assert run.returncode == 0, f"{task['name']}: {run.stdout[-2000:]}{run.stderr[-2000:]}"
        assert ("up to date, kept" in run.stdout) == (task["name"] in seen), run.stdout  # a retry keeps them
        seen.add(task["name"])
    assert not (out / mf.SUMMARY_NAME).exists()  # only the merge task writes it
    run = _run(_argv(merge), cwd=tmp_path)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "20 takes: 20 ok, 0 empty, 0 failed, 0 missing" in run.stdout
    summary = json.loads((out / mf.SUMMARY_NAME).read_text())
    assert summary["shards_absent"] == [] and len(summary["shards"]) == len(detect)
    for entry in summary["shards"]:  # each shard's summary lists its own takes, once
        shard = json.loads((out / entry["file"]).read_text())
        k, n = mf.parse_shard(shard["shard"])
        assert sorted(r["key"] for r in shard["takes"]) == sorted(
            t.key for t in mf.shard_takes(mf.read_manifest(manifest).takes, k, n))
    keys = [row["key"] for row in summary["takes"]]
    assert sorted(keys) == sorted(t.key for t in mf.read_manifest(manifest).takes) and len(set(keys)) == 20
    assert summary["n_ok"] + summary["n_empty"] == 20 and summary["n_missing"] == summary["n_failed"] == 0
    for take in mf.read_manifest(manifest).takes:
        assert Path(mf.outputs_for(take, out)["report"]).is_file()

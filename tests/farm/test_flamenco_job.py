"""The Flamenco job type (``farm/flamenco/dance_keypose.js``) compiled under node, no farm needed.

``flamenco_stub.js`` stands in for the Manager's job compiler runtime (strict mode, a task copied
at ``addTask``, no defaults filled) and ``flamenco_sim`` for the add-on's submission, the Manager's
variables and the worker's command line (Flamenco 3.5-3.9, read in its source). Every check runs
for a job as the Blender add-on submits it and as a bare REST API submission.
"""

from __future__ import annotations

import gc
import math
import warnings
from pathlib import Path

import pytest

from dance_keypose.cli import build_parser
from dance_keypose.cli import manifest as mf
from dance_keypose.cli.jobs import manifest_jobs, options_from_args
from dance_keypose.cli.validators import UsageError
from tests.farm import flamenco_sim as sim
from tests.farm.jobtype import (
    JOB_TYPE_JS,
    NODE,
    SUBMISSIONS,
    argv_on_worker,
    command,
    compile_job,
    compile_script,
    job_type,
)

pytestmark = pytest.mark.skipif(NODE is None, reason="node is not installed (needed to run the job compiler)")

ADDON = "bl_ext.user_default.dance_keypose"
MANIFEST, OUT = "/srv/mocap library/spring takes.txt", "/srv/results/spring run"
PREFIX = ["blender", "-b", "-y", "-b", "--factory-startup", "--addons", ADDON, "--command", "dance_keypose"]


def _values(**changes) -> dict:
    return {"manifest": MANIFEST, "out_dir": OUT, "n_takes": 20, "chunk_size": 5, **changes}


@pytest.mark.parametrize("submission", SUBMISSIONS)
@pytest.mark.parametrize("chunk_size, n_detect", [(1, 20), (3, 7), (5, 4), (7, 3), (20, 1), (50, 1)])
def test_one_task_per_chunk_and_a_merge_that_waits_for_all(submission, chunk_size, n_detect):
    tasks = compile_job(_values(chunk_size=chunk_size), submission=submission)["tasks"]
    assert n_detect == math.ceil(20 / chunk_size)
    assert len(tasks) == n_detect + 1
    detect, merge = tasks[:-1], tasks[-1]
    assert [t["name"] for t in detect] == [f"detect-{k}-of-{n_detect}" for k in range(1, n_detect + 1)]
    assert all(t["type"] == "blender" and t["dependencies"] == [] for t in detect)
    assert merge["name"] == "merge-summaries" and merge["type"] == "blender"
    assert merge["dependencies"] == [t["name"] for t in detect]  # added before the merge's addTask
    # a step per take (Flamenco 3.8+): a shard holds ceil(20 / n) takes or one less
    assert [command(t)["totalStepCount"] for t in detect] == [math.ceil(20 / n_detect)] * n_detect
    assert command(merge)["totalStepCount"] == 0


@pytest.mark.parametrize("submission", SUBMISSIONS)
def test_the_command_lines_with_paths_with_spaces(submission):
    tasks = compile_job(_values(detect_args='--mode moves --tempo-hint 120 --scene "Take 1"'),
                        submission=submission)["tasks"]
    assert argv_on_worker(tasks[1], blender="blender") == [
        *PREFIX, "detect", "--manifest", MANIFEST, "--shard", "2/4", "--out-dir", OUT, "--skip-existing",
        "--progress-lines", "--allow-failed-takes", "--mode", "moves", "--tempo-hint", "120", "--scene", "Take 1"]
    assert argv_on_worker(tasks[-1], blender="blender") == [
        *PREFIX, "summary", "merge", OUT, "--manifest", MANIFEST, "--allow-failed"]


@pytest.mark.parametrize("submission", SUBMISSIONS)
def test_every_flamenco_3_worker_builds_the_same_command_line(submission):
    """3.0-3.4 workers refuse an empty blendfile and always pass it: ours is a real argument."""
    task = compile_job(_values(), submission=submission)["tasks"][0]
    assert command(task)["parameters"]["blendfile"] == "--factory-startup"
    lines = {version: argv_on_worker(task, version=version) for version in [(3, 4), (3, 5), (3, 9)]}
    assert lines[(3, 4)] == lines[(3, 5)] == lines[(3, 9)]


def test_the_farms_blender_args_are_kept():
    task = compile_job(_values())["tasks"][0]
    argv = argv_on_worker(task, blender="/opt/blender/blender", blender_args="-b -y --threads 4")
    assert argv[:7] == ["/opt/blender/blender", "-b", "-y", "--threads", "4", "-b", "--factory-startup"]


@pytest.mark.parametrize("submission", SUBMISSIONS)
def test_settings_change_the_command(submission):
    blender = "C:\\Program Files\\Blender Foundation\\Blender 4.5\\blender.exe"
    values = _values(blender=blender, addon_module="bl_ext.system.dance_keypose", skip_existing=False,
                     failed_takes_fail_job=True, figures=True, beats_file="C:\\beat files\\b.txt",
                     detect_args="--meter 3  --beat-names 'downbeats'")
    tasks = compile_job(values, submission=submission)["tasks"]
    argv = argv_on_worker(tasks[0], platform="windows")
    assert argv[0] == blender  # one argument, backslashes and spaces kept
    assert argv[5:7] == ["--addons", "bl_ext.system.dance_keypose"]
    assert "--skip-existing" not in argv and "--allow-failed-takes" not in argv
    assert "--no-skip-existing" in argv  # a manifest run keeps up-to-date takes unless told not to
    assert argv[-7:] == ["--figures", "--beats", "C:\\beat files\\b.txt", "--meter", "3", "--beat-names", "downbeats"]
    assert "--allow-failed" not in argv_on_worker(tasks[-1])


def test_an_api_job_without_defaults_gets_the_job_types_own():
    """The Manager fills nothing in: the job type's fallbacks give the add-on's command."""
    bare = compile_job({"manifest": MANIFEST, "out_dir": OUT, "n_takes": 45})
    full = compile_job({"manifest": MANIFEST, "out_dir": OUT, "n_takes": 45}, submission="addon")
    assert bare["settings"] == {"manifest": MANIFEST, "out_dir": OUT, "n_takes": 45}  # as sent
    assert len(bare["tasks"]) == 3 + 1  # chunk size 20
    assert [t["commands"] for t in bare["tasks"]] == [t["commands"] for t in full["tasks"]]
    params = command(bare["tasks"][0])["parameters"]
    assert (params["exe"], params["exeArgs"], params["args"][1]) == ("{blender}", "{blenderArgs}", ADDON)
    empty = compile_job({"manifest": MANIFEST, "out_dir": OUT, "n_takes": 45, "blender": "", "addon_module": ""})
    assert [t["commands"] for t in empty["tasks"]] == [t["commands"] for t in full["tasks"]]


@pytest.mark.parametrize("changes, message", [
    ({"n_takes": 0}, "the manifest has no takes"),
    ({"n_takes": None}, ("the manifest has no takes", "n_takes (Takes) is missing")),  # (add-on, API)
    ({"chunk_size": 0}, "chunk_size"), ({"chunk_size": 2.5}, "chunk_size"), ({"chunk_size": "5"}, "chunk_size"),
    ({"manifest": ""}, "manifest (Manifest) is empty"), ({"out_dir": None}, "out_dir (Results Folder) is empty"),
    ({"manifest": "//takes.txt"}, "relative to the submitting .blend file"),
    ({"out_dir": "results"}, "not an absolute path"), ({"beats_file": "//b.txt"}, "relative to the submitting"),
    ({"skip_existing": "false"}, "skip_existing (Keep Up-to-date Takes) must be true or false"),
    ({"addon_module": "dance_keypose"}, "bl_ext.<repository>.dance_keypose"),
    ({"addon_module": "bl_ext.user_default.other"}, "Add-on Module"),
    ({"detect_args": "--scene 'Take 1"}, "unbalanced"),
    ({"detect_args": "--beats /srv/b.txt"}, "Beats File setting"),
    ({"detect_args": "--beats=beats.txt"}, "Beats File setting"),
    ({"detect_args": "--beats audio", "beats_file": "/srv/b.txt"}, "contradict"),
    ({"detect_args": "--beat-markers //x"}, "holds a path"),
    ({"detect_args": "--scene M:\\takes"}, "holds a path"),
    ({"detect_args": "--shard 1/2"}, "--shard cannot go in detect_args"),
    ({"detect_args": "--out-dir=/x"}, "--out-dir cannot go"), ({"detect_args": "--manif x"}, "--manifest cannot"),
    ({"detect_args": "--no-skip-existing"}, "Keep Up-to-date Takes"),
])
@pytest.mark.parametrize("submission", SUBMISSIONS)
def test_bad_settings_are_refused(submission, changes, message):
    """Refused with the setting's key and label, and what to do (the add-on counts a missing manifest as 0)."""
    values = {k: v for k, v in _values(**changes).items() if v is not None}
    result = compile_job(values, submission=submission, ok=False)
    if isinstance(message, tuple):
        message = message[SUBMISSIONS.index(submission)]
    assert message in result["error"] and result["error"].startswith("dance_keypose: ")


def test_the_detect_args_refused_as_a_takes_own_are_refused_by_detect_manifest_too(tmp_path):
    """The job type refuses at submission what every task's ``detect --manifest`` would refuse."""
    manifest = tmp_path / "takes.txt"
    manifest.write_text("a.blend\n", encoding="utf-8")
    for flag, value in [("--bvh", "t.bvh"), ("--audio", "m.flac"), ("--audio-offset", "1"), ("--bvh-scale", "2"),
                        ("--truth", "t.json"), ("--output", "o.blend"), ("--report", "r.json"), ("--figure", "f.png")]:
        assert f"{flag} cannot go in detect_args" in compile_job(_values(detect_args=f"{flag} {value}"),
                                                                 ok=False)["error"]
        args = build_parser().parse_args(["detect", "--manifest", str(manifest), flag, value])
        with pytest.raises(UsageError, match=f"{flag}.* cannot go with it"):
            manifest_jobs(args, options_from_args(args))


def test_settings_metadata_is_valid_and_every_setting_can_be_set():
    schema = {"key", "type", "subtype", "choices", "propargs", "description", "label", "default", "eval",
              "evalInfo", "visible", "required", "editable"}  # pkg/api/flamenco-openapi.yaml AvailableJobSetting
    settings = job_type()["settings"]
    for s in settings:
        assert set(s) <= schema and s["type"] in {"string", "int32", "float", "bool"}, s
        assert s.get("subtype", "file_path") in {"file_path", "dir_path", "file_name", "hashed_file_path"}
        assert s["label"] and s["description"]
        assert s.get("visible") == "submission", s["key"]  # 'web' and 'hidden' cannot be set by anyone
        if "evalInfo" in s:
            assert set(s["evalInfo"]) == {"showLinkButton", "description"}  # both required
    keys = {s["key"]: s for s in settings}
    assert keys["manifest"]["subtype"] == "file_path" and keys["out_dir"]["subtype"] == "dir_path"
    assert keys["beats_file"]["subtype"] == "file_path"
    assert (keys["blender"]["default"], keys["addon_module"]["default"]) == ("{blender}", ADDON)


def test_paths_are_mapped_between_platforms_by_two_way_variables():
    """Submitted from macOS, run on Windows: the settings that are whole paths arrive as Windows paths."""
    mocap = {"mocap": {"linux": "/mnt/mocap", "windows": "M:\\mocap", "darwin": "/Volumes/mocap"}}
    sent = {"manifest": "/Volumes/mocap/spring/takes.txt", "out_dir": "/Volumes/mocap/spring/out",
            "beats_file": "/Volumes/mocap/spring/beats.txt", "n_takes": 4}
    stored = sim.two_way_at_submission(sent, mocap, "darwin")
    assert stored["manifest"] == "{mocap}/spring/takes.txt"
    task = compile_job(stored)["tasks"][0]
    argv = argv_on_worker(task, platform="windows", two_way=mocap)
    assert argv[argv.index("--manifest") + 1] == "M:\\mocap\\spring\\takes.txt"
    assert argv[argv.index("--out-dir") + 1] == "M:\\mocap\\spring\\out"
    assert argv[argv.index("--beats") + 1] == "M:\\mocap\\spring\\beats.txt"
    assert argv[argv.index("--shard") + 1] == "1/1"  # not a path: untouched


def _n_takes_eval() -> str:
    (expression,) = [s["eval"] for s in job_type()["settings"] if s["key"] == "n_takes"]
    return expression


def _eval_n_takes(manifest: str, blend_file: Path) -> int:
    settings = sim.addon_settings(job_type(), {"manifest": manifest}, blend_file=blend_file)
    return settings["n_takes"]


def test_the_take_count_eval_counts_the_manifest_like_read_manifest(tmp_path):
    manifest = tmp_path / "takes.txt"
    manifest.write_text("\ufeff# spring\n\na/t1.blend\r\n  b/t2.blend\n   # indented comment\n"
                        '{"input": "c/t3.bvh", "audio": "c/m.flac"}\n\n', encoding="utf-8")
    assert _eval_n_takes(str(manifest), tmp_path / "x.blend") == len(mf.read_manifest(manifest).takes) == 3
    assert _eval_n_takes("//takes.txt", tmp_path / "x.blend") == 3  # the add-on resolves // itself


@pytest.mark.parametrize("manifest", ["", "missing.txt", "."])
def test_the_take_count_eval_gives_0_for_no_manifest_and_closes_the_file(tmp_path, manifest):
    """Selecting the job type evaluates it with an empty Manifest; an unreadable one counts 0, no error."""
    blend = tmp_path / "x.blend"
    (tmp_path / "takes.txt").write_text("a.blend\n", encoding="utf-8")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ResourceWarning)
        assert sim.addon_eval(_n_takes_eval(), type("S", (), {"manifest": manifest}), blend_file=blend) == 0
        assert sim.addon_eval(_n_takes_eval(), type("S", (), {"manifest": "//takes.txt"}), blend_file=blend) == 1
        gc.collect()
    assert not [w for w in caught if issubclass(w.category, ResourceWarning)]


# --------------------------------------------------------------------------------------------
# The stand-in itself is as strict as the Manager


def test_the_stand_in_compiles_in_strict_mode_and_copies_a_task_at_add_task(tmp_path):
    script = tmp_path / "probe.js"
    script.write_text('const JOB_TYPE = {label: "p", settings: []};\n'
                      "function compileJob(job) {\n"
                      '  const t = author.Task("late", "misc");\n'
                      "  job.addTask(t);\n"
                      '  t.addCommand(author.Command("echo", {message: "lost"}));\n'
                      "  if (job.settings.sloppy) undeclared = 1;\n"
                      "}\n", encoding="utf-8")
    (task,) = compile_script(script, {})["tasks"]
    assert task["commands"] == []  # added after addTask: not in the Manager's copy
    assert "ReferenceError" in compile_script(script, {"sloppy": True}, ok=False)["error"]
    assert compile_script(JOB_TYPE_JS, {"manifest": MANIFEST, "out_dir": OUT, "n_takes": 2})["settings"] == {
        "manifest": MANIFEST, "out_dir": OUT, "n_takes": 2}  # no defaults filled in

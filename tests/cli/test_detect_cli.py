"""``detect`` on the command line: single take, --bvh/--audio, batch, blender --command, usage errors.

Real bpy: a synthetic dancer scene is built once (BVH + FLAC through ``blender.build``), saved
to a temporary .blend, and analysed by ``python -m dance_keypose detect`` in a subprocess and by
``cli.main`` in-process. Every path must give the same report.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT

bpy = pytest.importorskip("bpy", reason="the bpy module is not installed")

from dance_keypose.cli import EXIT_FAILED, EXIT_OK, EXIT_USAGE, batch, detect, main, take  # noqa: E402  # noqa: E402
from dance_keypose.cli import jobs as jobs_module
from dance_keypose.cli import summary as summary_module
from dance_keypose.core.body import ALL_ROLES, CM_ROLES, REQUIRED_ROLES  # noqa: E402
from dance_keypose.run_options import RunOptions  # noqa: E402
from tests.cli.takes import SCENARIO, TEMPO_TOL, _cli, _sha, build_takes  # noqa: E402

REPORT_KEYS = {"schema", "scene", "armature", "fps", "mode", "params", "bones", "tempo_bpm", "beats",
               "key_poses", "segments", "label_counts", "warnings"}


@pytest.fixture(scope="module")
def takes(tmp_path_factory):
    """take.blend (a synthetic dancer with music), its BVH + FLAC, and a scene without an armature."""
    return build_takes(tmp_path_factory.mktemp("takes"))


@pytest.fixture(scope="module")
def subprocess_report(takes):
    """``python -m dance_keypose detect take.blend --report r.json`` (default output)."""
    before = _sha(takes["take"])
    report_path = takes["folder"] / "sub_report.json"
    proc = _cli("detect", takes["take"], "--report", report_path)
    return {"proc": proc, "report_path": report_path, "input_sha_before": before}


#: Report keys that name this run's own files (paths, mtimes): left out when two runs' reports are compared.
RUN_KEYS = ("run", "input", "scripts")


def same_run(report: dict) -> dict:
    """The report without :data:`RUN_KEYS`."""
    return {k: v for k, v in report.items() if k not in RUN_KEYS}


def check_report(report: dict, *, fps: float) -> None:
    """The issue-5 report schema, and what its fields must agree on."""
    assert REPORT_KEYS <= set(report), REPORT_KEYS - set(report)
    assert "_core" not in report
    assert report["schema"] == 2
    assert isinstance(report["scene"], str) and isinstance(report["armature"], str)
    assert report["fps"] == pytest.approx(fps)
    assert report["mode"] == "paper"
    assert set(REQUIRED_ROLES) <= set(report["bones"])
    assert report["tempo_bpm"] is None or report["tempo_bpm"] > 0
    for beat in report["beats"]:
        assert isinstance(beat["frame"], float)
        assert beat["audio_s"] is None or isinstance(beat["audio_s"], float)
        assert isinstance(beat["marker"], str) and isinstance(beat["key_pose"], bool)
        assert set(beat["stopped"]) <= {"hand_l", "hand_r", "foot_l", "foot_r", "cm"}
    frames = [b["frame"] for b in report["beats"]]
    assert frames == sorted(frames)
    # a key pose is its beat's nearest frame, and its segment ends there
    assert [k["frame"] for k in report["key_poses"]] == [round(b["frame"]) for b in report["beats"] if b["key_pose"]]
    for key in report["key_poses"]:
        assert isinstance(key["frame"], int) and key["segment"][1] == key["frame"]
        assert isinstance(key["asset"], str)
        assert key["segment"] in [s["frames"] for s in report["segments"]]
    # segments: contiguous, inclusive, one more than the key poses (the motion after the last)
    segs = [s["frames"] for s in report["segments"]]
    assert len(segs) == len(report["key_poses"]) + 1
    assert all(a <= b for a, b in segs)
    assert all(nxt[0] == prev[1] + 1 for prev, nxt in zip(segs, segs[1:]))


# ----------------------------------------------------------------------------------- parser


def test_defaults_come_from_the_dataclasses():
    """No option given -> exactly RunOptions() (BeatParams() and KeyPoseParams() inside)."""
    parser = detect.add_parser(__import__("argparse").ArgumentParser().add_subparsers())
    args = parser.parse_args(["take.blend"])
    assert jobs_module.options_from_args(args) == RunOptions()


def test_options_reach_run_options():
    parser = detect.add_parser(__import__("argparse").ArgumentParser().add_subparsers())
    args = parser.parse_args(
        ["t.blend", "--mode", "no_cm", "--bone", "hand_l=Wrist.L", "--bone", "toe_r=Toe.R", "--min-speed", "0.2",
         "--max-speed", "0.9", "--foot-length", "0.1", "--sigma", "0.03", "--window", "0.2", "--cm-frame", "world",
         "--bands", "0-200,200-4000", "--tempo-min", "60", "--tempo-max", "180", "--frame-range", "5", "90",
         "--beats", "markers", "--beat-markers", "beat*", "--armature", "Dancer", "--sound-strip", "Music"])
    opts = jobs_module.options_from_args(args)
    assert opts.bones == (("hand_l", "Wrist.L"), ("toe_r", "Toe.R"))
    assert (opts.armature, opts.sound_strip, opts.frame_range) == ("Dancer", "Music", (5, 90))
    assert (opts.beat_source, opts.beat_marker_glob, opts.beat_file) == ("markers", "beat*", None)
    assert opts.beat.bands_hz == ((0.0, 200.0), (200.0, 4000.0))
    assert (opts.beat.tempo_min_bpm, opts.beat.tempo_max_bpm) == (60.0, 180.0)
    k = opts.keypose
    assert (k.mode, k.min_speed_mps, k.max_speed_mps, k.foot_length_m, k.sigma_s, k.window_fraction,
            k.thresholds, k.cm_frame) == ("no_cm", 0.2, 0.9, 0.1, 0.03, 0.2, "absolute", "world")
    args = parser.parse_args(["t.blend", "--beats", "beats.txt"])
    opts = jobs_module.options_from_args(args)
    assert opts.beat_source == "file" and opts.beat_file == os.path.abspath("beats.txt")


def test_help_lists_every_role(capsys):
    assert main(["detect", "--help"]) == EXIT_OK
    out = capsys.readouterr().out
    for role in REQUIRED_ROLES + CM_ROLES:
        assert f"    {role} " in out, role
    assert set(ALL_ROLES) == set(REQUIRED_ROLES + CM_ROLES)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["detect", "a.blend", "--bone", "hand_l"], "ROLE=BONE"),
        (["detect", "a.blend", "--bone", "tail=Tail"], "unknown role 'tail'"),
        (["detect", "a.blend", "--bone", "hand_l=A", "--bone", "hand_l=B"], "given twice"),
        (["detect", "a.blend", "--mode", "fast"], "invalid choice"),
        (["detect", "a.blend", "--min-speed", "-1"], "must be > 0 m/s"),
        (["detect", "a.blend", "--min-speed", "0.7"], "must be below --max-speed"),
        (["detect", "a.blend", "--tempo-min", "200", "--tempo-max", "100"], "must be below --tempo-max"),
        (["detect", "a.blend", "--frame-range", "10", "5"], "START 10 is after END 5"),
        (["detect", "a.blend", "--bands", "200-100"], "bad band '200-100'"),
        (["detect", "a.blend", "--jobs", "0"], "'0' is out of range: must be 1-256"),
        (["detect", "a.blend", "--window", "0.6"], "'0.6' is out of range: must be > 0 and <= 0.5"),
        (["detect", "a.blend", "--window", "nan"], "out of range"),
        (["detect", "a.blend", "--min-components", "4"], "'4' is out of range: must be 1-3"),
        (["detect", "a.blend", "--sigma", "-0.1"], "must be >= 0 s"),
        (["detect", "a.blend", "--foot-length", "x"], "not a number: 'x'"),
        (["detect", "a.blend", "--frame-range", "1", "2.5"], "not an integer: '2.5'"),
        (["detect", "a.blend", "--tempo-min", "500"], "outside 20-400 BPM"),
        (["detect", "a.blend", "--tempo-hint", "250"], "must lie in --tempo-min..--tempo-max"),
        (["detect", "a.blend", "--jobs", "2"], "are for a batch"),
        (["detect", "a.blend", "--audio", "m.wav"], "only go with --bvh"),
        (["detect", "--bvh", "t.bvh"], "--bvh needs --audio"),
        (["detect", "a.blend", "--bvh", "t.bvh", "--audio", "m.wav"], "not both"),
        (["detect", "a.blend", "b.blend", "--output", "o.blend"], "--output names one file"),
        (["detect", "a.blend", "b.blend", "--figure", "o.png"], "--figures"),
        (["detect", "take.bvh"], "not a .blend file (a BVH take goes with --bvh"),
        (["detect", "a.blend", "b.blend", "--truth", "t.json"], "--truth names one file"),
        (["detect", "a.blend", "--truth-tolerance", "0.1"], "goes with --truth"),
        (["detect", "a.blend", "--beats", "audoi"], "--beats wants audio, markers or a FILE"),
        (["detect", "a.blend", "--truth", "t.json", "--truth-tolerance", "0"], "must be > 0 s"),
        (["detect", "a.blend", "--output", "take.flac"], "must end in .blend"),
        (["detect", "a.blend", "--output", "result"], "must end in .blend"),
        (["detect", "a.blend", "--report", "a.blend"], "would overwrite an input, the scene file"),
        (["detect", "a.blend", "--output", "r.blend", "--report", "r.blend"], "name the same file"),
        (["detect", "a.blend", "--output", "r.blend", "--figure", "r.blend"], "name the same file"),
        (["detect", "a.blend", "--report", "f.png", "--figure", "f.png"], "name the same file"),
        (["detect", "a.blend", "--beats", "b.txt", "--report", "b.txt"], "the beats file"),
        (["detect", "a.blend", "--truth", "t.json", "--report", "t.json"], "the truth file"),
        (["detect", "--bvh", "t.bvh", "--audio", "m.wav", "--output", "m.wav"], "would overwrite an input, the music"),
        (["detect", "--bvh", "t.bvh", "--audio", "m.wav", "--report", "m.wav"], "the music"),
        (["detect", "--bvh", "t.bvh", "--audio", "m.wav", "--figure", "t.bvh"], "the BVH file"),
        (["nonsense"], "invalid choice"),
    ],
)
def test_bad_usage_exits_2_with_one_line(argv, message, capsys):
    assert main(argv) == EXIT_USAGE
    err = capsys.readouterr().err
    error_lines = [line for line in err.splitlines() if "error" in line]
    assert len(error_lines) == 1 and message in error_lines[0], err


def test_no_input_outside_blender_is_bad_usage():
    proc = _cli("detect")
    assert proc.returncode == EXIT_USAGE, proc.stderr
    assert proc.stderr.strip().splitlines() == [
        "error: no input: give SCENE.blend (or folders for a batch), or --bvh TAKE.bvh --audio MUSIC"]


def test_missing_file_exits_1_with_one_line(tmp_path):
    missing = tmp_path / "nowhere.blend"
    proc = _cli("detect", missing)
    assert proc.returncode == EXIT_FAILED
    assert proc.stderr.strip().splitlines() == [f"error: nowhere.blend: scene file not found: {missing}"]
    assert "Traceback" not in proc.stderr + proc.stdout


def test_figure_without_report_module_is_one_clear_error(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "dance_keypose.figures", None)  # import -> ImportError
    code = main(["detect", str(tmp_path / "a.blend"), "--figure", str(tmp_path / "f.png")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == EXIT_FAILED
    assert len(err) == 1 and "--figure needs dance_keypose.figures and matplotlib" in err[0]


# ----------------------------------------------------------------------------------- one take


def test_subprocess_writes_result_beside_input_and_keeps_input(takes, subprocess_report):
    proc = subprocess_report["proc"]
    assert proc.returncode == EXIT_OK, proc.stderr
    assert "Traceback" not in proc.stderr
    result = takes["folder"] / "take_keyposes.blend"
    assert result.exists()
    assert _sha(takes["take"]) == subprocess_report["input_sha_before"]  # input never overwritten
    report = json.loads(subprocess_report["report_path"].read_text())
    check_report(report, fps=SCENARIO["fps"])
    assert report["armature"] == "Dancer"
    assert report["key_poses"], "the clean scenario has key poses"
    truth = takes["scenario"].tempo_bpm
    assert report["tempo_bpm"] == pytest.approx(truth, rel=TEMPO_TOL)
    assert f"take.blend: {len(report['beats'])} beats" in proc.stdout

    # the saved result holds the markers the report names
    bpy.ops.wm.open_mainfile(filepath=str(result))
    names = {m.name for s in bpy.data.scenes for m in s.timeline_markers}
    assert {b["marker"] for b in report["beats"] if b["marker"]} <= names


def test_in_process_and_current_file_and_blender_command_agree(takes, subprocess_report, tmp_path, capsys):
    reference = json.loads(subprocess_report["report_path"].read_text())

    out = tmp_path / "inproc.blend"
    assert main(["detect", str(takes["take"]), "--output", str(out), "--report", str(tmp_path / "a.json")]) == 0
    assert out.exists()
    assert same_run(json.loads((tmp_path / "a.json").read_text())) == same_run(reference)

    # no SCENE.blend with bpy imported = the open file (what `blender -b take.blend --command ...` sees)
    from dance_keypose.cli import blender_command

    bpy.ops.wm.open_mainfile(filepath=str(takes["take"]))
    code = blender_command.command(
        ["detect", "--report", str(tmp_path / "b.json"), "--output", str(tmp_path / "b.blend")]
    )
    assert code == EXIT_OK
    assert same_run(json.loads((tmp_path / "b.json").read_text())) == same_run(reference)
    assert (tmp_path / "b.blend").exists()
    assert blender_command.command(["detect", "--bone", "nose=Nose"]) == EXIT_USAGE
    assert "unknown role 'nose'" in capsys.readouterr().err

    blender_command.register()
    blender_command.register()  # idempotent: one handle
    blender_command.unregister()
    assert blender_command._handle is None


def test_blender_command_help_uses_blender_prog(capsys):
    from dance_keypose.cli import blender_command

    assert blender_command.command(["detect", "--help"]) == EXIT_OK
    assert capsys.readouterr().out.startswith("usage: blender --command dance_keypose detect")


def test_bvh_and_audio_build_the_same_scene(takes, subprocess_report, tmp_path):
    """--bvh/--audio builds the scene with Blender's importer; same take -> same beats and key poses."""
    reference = json.loads(subprocess_report["report_path"].read_text())
    bvh = tmp_path / "dance.bvh"
    shutil.copy(takes["bvh"], bvh)
    report_path = tmp_path / "bvh.json"
    assert main(["detect", "--bvh", str(bvh), "--audio", str(takes["audio"]), "--report", str(report_path)]) == 0
    assert (tmp_path / "dance_keyposes.blend").exists()  # default output beside the BVH
    report = json.loads(report_path.read_text())
    check_report(report, fps=SCENARIO["fps"])
    assert [k["frame"] for k in report["key_poses"]] == [k["frame"] for k in reference["key_poses"]]
    assert [b["frame"] for b in report["beats"]] == pytest.approx([b["frame"] for b in reference["beats"]], abs=1e-3)
    # Blender's importer leaves the BVH open: a ResourceWarning is not the user's to act on
    assert not any("unclosed file" in w for w in report["warnings"]), report["warnings"]

    # music time 0.5 s at the first frame: the same beats land 0.5 s (15 frames) earlier
    shifted = tmp_path / "shifted.json"
    assert main(["detect", "--bvh", str(bvh), "--audio", str(takes["audio"]), "--audio-offset", "0.5",
                 "--output", str(tmp_path / "shifted.blend"), "--report", str(shifted)]) == 0
    beats = json.loads(shifted.read_text())["beats"]
    ref = {round(b["audio_s"], 3): b["frame"] for b in reference["beats"]}
    common = [(b["frame"], ref[round(b["audio_s"], 3)]) for b in beats if round(b["audio_s"], 3) in ref]
    assert len(common) >= 5
    for frame, ref_frame in common:
        assert frame == pytest.approx(ref_frame - 0.5 * SCENARIO["fps"], abs=1e-3)


def test_figure_is_written(takes, tmp_path, monkeypatch):
    """--figure saves the run's figure: every panel, the report's key poses on the key-pose row, the
    report's tempo in the title, and the PNG is that figure (its pixel size)."""
    import numpy as np
    from matplotlib.image import imread

    from dance_keypose.figures import run as figure_run

    drawn = []
    figure_of = figure_run.figure_of
    monkeypatch.setattr(figure_run, "figure_of", lambda *a, **k: drawn.append(figure_of(*a, **k)) or drawn[-1])
    png, rep = tmp_path / "run.png", tmp_path / "run.json"
    assert main(["detect", str(takes["take"]), "--output", str(tmp_path / "o.blend"), "--figure", str(png),
                 "--report", str(rep)]) == 0
    report = json.loads(rep.read_text())
    (fig,) = drawn
    axes = {ax.get_label(): ax for ax in fig.axes}
    assert {"wave", "spec", "onset", "hands", "feet", "CM", "moves", "keys", "ssm"} <= set(axes)
    keys_s = sorted((k["frame"] - 1.0) / report["fps"] for k in report["key_poses"])  # the take starts at frame 1
    (detected,) = [c for c in axes["keys"].collections if np.allclose(c.get_offsets()[:, 1], 1.0)]
    assert len(keys_s) > 0 and np.asarray(detected.get_offsets())[:, 0] == pytest.approx(keys_s, abs=1e-9)
    title = fig.get_suptitle()
    assert f"{len(keys_s)} key poses" in title and f"{report['tempo_bpm']:.1f} BPM" in title
    width, height = fig.get_size_inches() * fig.dpi
    assert imread(png).shape[:2] == (int(height), int(width))  # Agg truncates the pixel size


# ----------------------------------------------------------------------------------- batch


def test_batch_reports_the_failing_take_and_runs_the_others(takes, tmp_path, capsys):
    folder = tmp_path / "in"
    shutil.copytree(takes["folder"] / "media", folder / "media")  # the scene's relative sound path
    for name in ("a.blend", "b.blend"):
        shutil.copy(takes["take"], folder / name)
    shutil.copy(takes["empty"], folder / "c_empty.blend")
    (folder / "a_keyposes.blend").write_bytes(b"an old result: never an input")
    missing = tmp_path / "missing.blend"
    out_dir = tmp_path / "out"

    code = main(["detect", str(folder), str(missing), "--jobs", "2", "--out-dir", str(out_dir)])
    out = capsys.readouterr().out
    assert code == EXIT_FAILED
    progress = [line for line in out.splitlines() if line.startswith("[")]
    assert sorted(line.split("]")[0] for line in progress) == ["[1/4", "[2/4", "[3/4", "[4/4"]
    summary = json.loads((out_dir / summary_module.SUMMARY_NAME).read_text())
    assert (summary["n_takes"], summary["n_ok"], summary["n_failed"]) == (4, 2, 2)
    by_name = {Path(t["input"]).name: t for t in summary["takes"]}
    assert set(by_name) == {"a.blend", "b.blend", "c_empty.blend", "missing.blend"}
    # every take has the same keys: status, error, output paths, tempo, counts
    assert all(set(t) == set(batch.OUTCOME_KEYS) for t in summary["takes"])
    assert sorted(t["status"] for t in summary["takes"]) == ["failed", "failed", "ok", "ok"]
    for failed in (by_name["missing.blend"], by_name["c_empty.blend"]):
        assert failed["output"] is None and failed["n_key_poses"] is None and failed["error"]
    assert summary["options"]["keypose"]["mode"] == "paper" and summary["options"]["beat_source"] == "audio"
    assert "not found" in by_name["missing.blend"]["error"]
    assert not by_name["c_empty.blend"]["ok"] and "armature" in by_name["c_empty.blend"]["error"].lower()
    reference = None
    for name in ("a", "b"):
        take = by_name[f"{name}.blend"]
        assert take["ok"] and take["output"] == str(out_dir / f"{name}_keyposes.blend")
        assert Path(take["output"]).exists()
        report = json.loads(Path(take["report"]).read_text())
        check_report(report, fps=SCENARIO["fps"])
        assert take["n_key_poses"] == len(report["key_poses"]) > 0
        reference = reference or report
        assert report["key_poses"] == reference["key_poses"]
    assert any("c_empty.blend: FAILED:" in line for line in progress)


def test_batch_inside_blender_runs_in_this_process(takes, tmp_path, monkeypatch, capsys):
    """In a real Blender (bpy.app.module False) a worker could not import bpy: takes run in turn here."""
    monkeypatch.setattr(batch, "_inside_blender", lambda: True)
    import multiprocessing

    monkeypatch.setattr(multiprocessing, "get_context", None)  # no worker may be started
    code = main(["detect", str(takes["take"]), str(takes["empty"]), "--jobs", "3", "--out-dir", str(tmp_path)])
    assert code == EXIT_FAILED
    summary = json.loads((tmp_path / summary_module.SUMMARY_NAME).read_text())
    assert [t["ok"] for t in summary["takes"]] == [True, False]
    assert (tmp_path / "take_keyposes.blend").exists() and (tmp_path / "take_keyposes.json").exists()
    assert "[2/2]" in capsys.readouterr().out


# ----------------------------------------------------------------------------------- inputs never overwritten


def _jobs(argv):
    parser = detect.add_parser(__import__("argparse").ArgumentParser().add_subparsers())
    args = parser.parse_args(argv[1:])  # the sub-parser itself: without the "detect"
    return jobs_module.jobs_from_args(args, jobs_module.options_from_args(args))


def test_the_same_file_twice_is_one_take(tmp_path):
    """Named twice, through a symlinked folder, or as a file and inside its folder: one take, one result."""
    folder = tmp_path / "x"
    folder.mkdir()
    (folder / "a.blend").write_bytes(b"")
    link = tmp_path / "link"
    link.symlink_to(folder, target_is_directory=True)
    jobs, batch = _jobs(["detect", str(folder / "a.blend"), str(link / "a.blend"), str(folder)])
    assert batch and [j.blend for j in jobs] == [str(folder / "a.blend")]
    assert [j.output for j in jobs] == [str(folder / "a_keyposes.blend")]


def test_a_batch_never_overwrites_an_input_through_a_symlink(tmp_path, capsys):
    """a.blend's result a_keyposes.blend is also an input, named through a symlinked folder: refused (exit 2)."""
    folder = tmp_path / "x"
    folder.mkdir()
    for name in ("a.blend", "a_keyposes.blend"):
        (folder / name).write_bytes(b"")
    link = tmp_path / "link"
    link.symlink_to(folder, target_is_directory=True)
    argv = ["detect", str(folder / "a.blend"), str(link / "a_keyposes.blend")]
    with pytest.raises(jobs_module.UsageError, match="would overwrite an input"):
        _jobs(argv)
    assert main(argv) == EXIT_USAGE
    # --out-dir naming the input folder through the link: the results still avoid the inputs
    jobs, _ = _jobs(["detect", str(folder / "a.blend"), str(folder / "b.blend"), "--out-dir", str(link)])
    assert [Path(j.output).name for j in jobs] == ["a_keyposes.blend", "b_keyposes.blend"]


def test_a_single_take_never_overwrites_its_input_through_a_symlink(tmp_path):
    """a.blend -> a_keyposes.blend (a symlink): the default result would be the input itself."""
    target = tmp_path / "a_keyposes.blend"
    target.write_bytes(b"the user's take")
    (tmp_path / "a.blend").symlink_to(target)
    with pytest.raises(jobs_module.UsageError, match="is the input itself"):
        _jobs(["detect", str(tmp_path / "a.blend")])
    assert main(["detect", str(tmp_path / "a.blend")]) == EXIT_USAGE
    assert target.read_bytes() == b"the user's take"
    with pytest.raises(jobs_module.UsageError, match="would overwrite an input, the scene file"):  # even when asked for
        _jobs(["detect", str(tmp_path / "a.blend"), "--output", str(target)])


def test_a_batch_over_several_folders_needs_out_dir(tmp_path, capsys):
    """The summary goes into --out-dir or the inputs' one folder, never a common parent nobody named."""
    for sub in ("x", "y"):
        (tmp_path / sub).mkdir()
        (tmp_path / sub / "a.blend").write_bytes(b"")
    argv = ["detect", str(tmp_path / "x" / "a.blend"), str(tmp_path / "y" / "a.blend")]
    assert main(argv) == EXIT_USAGE
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "lie in 2 folders" in line and "give --out-dir DIR" in line
    assert summary_module.summary_path(None, [str(tmp_path / "x" / "a.blend"), str(tmp_path / "x" / "b.blend")]) \
        == str(tmp_path / "x" / summary_module.SUMMARY_NAME)
    assert summary_module.summary_path(str(tmp_path / "o"), []) == str(tmp_path / "o" / summary_module.SUMMARY_NAME)
    assert not list((tmp_path).glob("*.json")) and not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------------- --truth


def test_truth_file_errors_are_one_line_exit_1(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"key_poses": {"times": [1, 2]}}')
    for truth, message in ((tmp_path / "none.json", "truth file not found"), (bad, "key_poses.frames")):
        proc = _cli("detect", tmp_path / "a.blend", "--truth", truth)
        assert proc.returncode == EXIT_FAILED
        if message == "truth file not found":  # checked before the (missing) scene is opened
            assert "not found" in proc.stderr
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    (tmp_path / "a.blend").write_bytes(b"")
    proc = _cli("detect", tmp_path / "a.blend", "--truth", bad)
    assert proc.returncode == EXIT_FAILED
    assert proc.stderr.strip().splitlines() == [
        f"error: a.blend: truth file {bad}: wants {{\"key_poses\": {{\"frames\": [...]}}}} or key_poses.take_s"]


def test_truth_scores_the_run_and_reaches_the_figure(takes, subprocess_report, tmp_path, monkeypatch, capsys):
    """--truth adds report['accuracy'] (paper §4.2 counts) and hands the true key poses to the figure."""
    reference = json.loads(subprocess_report["report_path"].read_text())
    fps = SCENARIO["fps"]
    found = [k["frame"] for k in reference["key_poses"]]
    first = 1.0  # the take's first frame (build_scene_from_scenario starts at 1)
    known = [first + t * fps for t in takes["scenario"].key_pose_times_s]  # the dancer's true key poses
    assert len(found) == len(known) and max(abs(f - k) for f, k in zip(found, known)) <= 1.0  # ±1 frame
    drawn = {}

    class FakeFigures:
        @staticmethod
        def write_figure(result, path, **kwargs):
            drawn.update(kwargs, frame0=result.clock.frame0)

    monkeypatch.setattr(take, "figure_module", lambda: FakeFigures)
    # scene frames: every found key pose but the first, and one pose far from any beat
    truth = {"key_poses": {"frames": found[1:] + [found[-1] + 3 * fps]}}
    (tmp_path / "t.json").write_text(json.dumps(truth))
    argv = ["detect", str(takes["take"]), "--output", str(tmp_path / "o.blend"), "--report", str(tmp_path / "r.json"),
            "--truth", str(tmp_path / "t.json"), "--figure", str(tmp_path / "f.png")]
    assert main(argv) == EXIT_OK
    acc = json.loads((tmp_path / "r.json").read_text())["accuracy"]
    beat_s = (reference["beats"][1]["frame"] - reference["beats"][0]["frame"]) / fps
    assert (acc["correct"], acc["undetected"], acc["mis_detected"]) == (len(found) - 1, 1, 1)
    assert (acc["n_true"], acc["n_detected"]) == (len(found), len(found))
    assert acc["tolerance_s"] == pytest.approx(0.25 * beat_s, rel=0.05)
    assert drawn["frame0"] == first
    assert drawn["truth_key_pose_times_s"] == pytest.approx([(f - first) / fps for f in truth["key_poses"]["frames"]])
    capsys.readouterr()

    # the same truth as seconds from take_frames[0], and a fixed tolerance (> the half frame a key
    # pose's frame may lie from its beat)
    truth_s = {"take_frames": [first, 999], "key_poses": {"take_s": [(f - first) / fps for f in found]}}
    (tmp_path / "ts.json").write_text(json.dumps(truth_s))
    argv[argv.index("--truth") + 1] = str(tmp_path / "ts.json")
    assert main(argv + ["--truth-tolerance", "0.02"]) == EXIT_OK
    acc = json.loads((tmp_path / "r.json").read_text())["accuracy"]
    assert (acc["correct"], acc["undetected"], acc["mis_detected"], acc["tolerance_s"]) == (len(found), 0, 0, 0.02)
    assert f"accuracy: {len(found)} correct, 0 undetected, 0 mis-detected" in capsys.readouterr().out


def test_batch_with_jobs_from_a_fresh_interpreter(takes, tmp_path):
    """``python -m dance_keypose detect A B --jobs 2``: spawned workers import bpy themselves."""
    folder = tmp_path / "in"
    shutil.copytree(takes["folder"] / "media", folder / "media")
    shutil.copy(takes["take"], folder / "a.blend")
    shutil.copy(takes["empty"], folder / "c_empty.blend")
    proc = _cli("detect", folder, "--jobs", "2")
    assert proc.returncode == EXIT_FAILED, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    lines = proc.stdout.strip().splitlines()
    assert sorted(line.split("]")[0] for line in lines if line.startswith("[")) == ["[1/2", "[2/2"]
    assert lines[-1].startswith("1 of 2 takes done, 0 without beats, 1 failed; summary: ")
    summary = json.loads((folder / summary_module.SUMMARY_NAME).read_text())  # beside the inputs without --out-dir
    ok = [t for t in summary["takes"] if t["ok"]]
    assert [Path(t["input"]).name for t in ok] == ["a.blend"] and ok[0]["n_key_poses"] > 0
    assert Path(ok[0]["output"]) == folder / "a_keyposes.blend" and Path(ok[0]["output"]).exists()


def test_demo_scores_through_detect_truth(tmp_path, monkeypatch, capsys):
    """tools/demo.py hands the stored truth to ``detect --truth``: the report carries the accuracy and the
    figure gets the true key poses from the CLI (no patched figures.write_figure)."""
    import importlib.util

    from dance_keypose import figures

    truth = json.loads((ROOT / "sample_scenes" / "aizu_clean.truth.json").read_text())
    drawn = {}
    monkeypatch.setattr(figures, "write_figure", lambda result, path, **kw: drawn.update(kw))
    spec = importlib.util.spec_from_file_location("dkp_demo", ROOT / "tools" / "demo.py")
    demo = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(demo)
    assert demo.main(["aizu_clean", "--out", str(tmp_path), "--no-docs"]) == 0
    report = json.loads((tmp_path / "aizu_clean_report.json").read_text())
    n_true = len(truth["key_poses"]["frames"])
    assert report["accuracy"]["n_true"] == n_true
    assert report["accuracy"]["tolerance_s"] == pytest.approx(demo.match_window_s(truth), abs=1e-6)
    assert len(drawn["truth_key_pose_times_s"]) == n_true
    a = report["accuracy"]
    assert f"accuracy     {a['correct']} correct, {a['undetected']} undetected" in capsys.readouterr().out


# ----------------------------------------------------------------------------------- beat sources


def test_beats_file_from_beats_json_in_audio_time_with_and_without_a_strip(takes, subprocess_report, tmp_path):
    """``beats MUSIC --json`` feeds ``detect --beats FILE``: audio time through the strip, or, for a
    scene without one, seconds from the first frame; and ``--beats markers`` never takes our own."""
    reference = json.loads(subprocess_report["report_path"].read_text())
    proc = _cli("beats", takes["audio"], "--json")
    assert proc.returncode == EXIT_OK, proc.stderr
    beats_json = tmp_path / "beats.json"
    beats_json.write_text(proc.stdout)
    ref_frames = [b["frame"] for b in reference["beats"]]

    # with the strip: the same beats and key poses as the audio run (times mapped through the strip)
    r1 = tmp_path / "file.json"
    assert main(["detect", str(takes["take"]), "--beats", str(beats_json), "--output", str(tmp_path / "f.blend"),
                 "--report", str(r1)]) == EXIT_OK
    rep = json.loads(r1.read_text())
    assert [b["frame"] for b in rep["beats"]] == pytest.approx(ref_frames, abs=0.05)
    assert [k["frame"] for k in rep["key_poses"]] == [k["frame"] for k in reference["key_poses"]]

    # a BVH without music: the file's seconds count from the take's first frame (music time 0 played there)
    r2 = tmp_path / "bvh.json"
    assert main(["detect", "--bvh", str(takes["bvh"]), "--beats", str(beats_json), "--output",
                 str(tmp_path / "b.blend"), "--report", str(r2)]) == EXIT_OK
    rep = json.loads(r2.read_text())
    assert all(b["audio_s"] is None for b in rep["beats"])
    assert [b["frame"] for b in rep["beats"]] == pytest.approx(ref_frames, abs=0.05)

    # the saved result holds only our markers: --beats markers finds none of the user's
    assert _sha(tmp_path / "f.blend")
    proc = _cli("detect", tmp_path / "f.blend", "--beats", "markers", "--output", tmp_path / "m.blend")
    assert proc.returncode == EXIT_FAILED
    (line,) = proc.stderr.strip().splitlines()
    assert "no timeline marker matches '*'" in line, proc.stderr


def test_bvh_scale_is_honoured(takes, tmp_path):
    """--bvh-scale FACTOR multiplies the BVH's units (here metres) instead of the detected scale."""

    def thigh_length_m(scale: str) -> float:
        out = tmp_path / f"s{scale}.blend"
        assert main(["detect", "--bvh", str(takes["bvh"]), "--audio", str(takes["audio"]), "--bvh-scale", scale,
                     "--output", str(out), "--report", str(tmp_path / f"s{scale}.json")]) == EXIT_OK
        bpy.ops.wm.open_mainfile(filepath=str(out))
        arm = next(o for o in bpy.data.objects if o.type == "ARMATURE")
        report = json.loads((tmp_path / f"s{scale}.json").read_text())
        bone = arm.data.bones[report["bones"]["hip_l"]]
        return (arm.matrix_world.to_scale()[0] * bone.length) if bone.length else 0.0

    one, two = thigh_length_m("1"), thigh_length_m("2")
    assert one > 0 and two == pytest.approx(2 * one, rel=1e-4)


#: Every numeric option of ``detect`` and the unit its --help must name.
OPTION_UNITS = {"--audio-offset": "(s)", "--bvh-scale": "metres", "--frame-range": "frames", "--bands": "Hz",
                "--tempo-min": "BPM", "--tempo-max": "BPM", "--tempo-hint": "BPM", "--min-speed": "m/s",
                "--max-speed": "m/s", "--foot-length": ", m ", "--sigma": ", s ", "--window": "beat interval",
                "--coincidence-window": ", s ", "--truth-tolerance": ", s ", "--meter": "beats per bar",
                "--first-downbeat": "scene frame"}


def test_help_names_every_numeric_options_unit():
    parser = detect.add_parser(__import__("argparse").ArgumentParser().add_subparsers())
    helps = {a.option_strings[0]: a.help for a in parser._actions if a.option_strings}
    for flag, unit in OPTION_UNITS.items():
        assert unit in helps[flag] + " ", (flag, helps[flag])
    numeric = {a.option_strings[0] for a in parser._actions
               if a.option_strings and a.type not in (None, str) and a.dest not in ("jobs", "min_components")}
    assert numeric <= set(OPTION_UNITS), numeric - set(OPTION_UNITS)

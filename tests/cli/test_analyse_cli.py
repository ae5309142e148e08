"""``analyse`` on the command line: a BVH take and its music analysed without Blender (no ``bpy`` imported),
the key poses of ``detect --bvh`` on the same files, the report and the CSV, and the refusals."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from dance_keypose.cli import EXIT_FAILED, EXIT_OK, EXIT_USAGE, main
from dance_keypose_synth import make_scenario
from dance_keypose_synth.scene import write_take_files
from tests.cli.takes import _cli, _env, _sha
from tests.conftest import ROOT

#: A short take with music: 24 beats at 85 BPM, 60 fps.
SCENARIO = {"name": "clean", "seed": 0, "fps": 60.0, "sr": 16000, "n_beats": 24}


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    folder = tmp_path_factory.mktemp("analyse")
    spec = dict(SCENARIO)
    made = make_scenario(spec.pop("name"), **spec)
    bvh, audio = write_take_files(made, folder)
    return {"folder": folder, "bvh": bvh, "audio": audio, "scenario": made}


@pytest.fixture(scope="module")
def analysed(files):
    """``analyse`` in a fresh interpreter, which then tells whether ``bpy`` was imported."""
    out = files["folder"] / "out"
    script = ("import sys\nfrom dance_keypose.cli import main\n"
              f"code = main(['analyse', {str(files['bvh'])!r}, '--audio', {str(files['audio'])!r}, "
              f"'--json', {str(out / 'r.json')!r}, '--csv', {str(out / 'r.csv')!r}])\n"
              "print('bpy imported' if 'bpy' in sys.modules else 'no bpy')\nsys.exit(code)\n")
    before = _sha(files["bvh"]), _sha(files["audio"])
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=_env(), cwd=ROOT,
                          timeout=300)
    assert (_sha(files["bvh"]), _sha(files["audio"])) == before  # inputs are never written
    return {"proc": proc, "json": out / "r.json", "csv": out / "r.csv"}


def test_analyse_needs_no_blender_and_writes_the_report_and_the_csv(analysed, files):
    proc = analysed["proc"]
    assert proc.returncode == EXIT_OK, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert lines[-1] == "no bpy"
    assert len(lines) == 2 and "Dancer.bvh" in lines[0] and "24 beats at 85.0 BPM" in lines[0] \
        and "key poses" in lines[0]
    report = json.loads(analysed["json"].read_text())
    assert report["generator"] == "dance_keypose" and report["status"] == "ok" and report["schema"] == 2
    assert report["bvh"]["frames"] == files["scenario"].take.n_frames and report["bvh"]["scale"] == 1.0
    assert report["bones"]["hand_l"] == "LeftHand" and report["armature"] is None
    assert len(report["key_poses"]) >= 3 and all(k["asset"] is None for k in report["key_poses"])
    assert report["key_poses"][0]["segment"][0] == 1  # frame 1 is the file's first, as after Blender's import
    assert report["segments"] and all(s["label"] for s in report["segments"])
    assert report["beat_check"]["verdict"]
    assert analysed["csv"].read_text().splitlines()[0].startswith("kind,number,frame")


def test_key_poses_are_detects_on_the_same_take(analysed, files):
    pytest.importorskip("bpy", reason="detect needs the bpy module")
    report_path = files["folder"] / "detect.json"
    proc = _cli("detect", "--bvh", files["bvh"], "--audio", files["audio"], "--output",
                files["folder"] / "detect.blend", "--report", report_path)
    assert proc.returncode == EXIT_OK, proc.stderr
    detect, ours = json.loads(report_path.read_text()), json.loads(analysed["json"].read_text())
    theirs = [k["frame"] for k in detect["key_poses"]]
    mine = [k["frame"] for k in ours["key_poses"]]
    assert len(mine) == len(theirs) and max(abs(a - b) for a, b in zip(mine, theirs)) <= 1
    assert [b["frame"] for b in ours["beats"]] == pytest.approx([b["frame"] for b in detect["beats"]], abs=1e-3)
    assert [s["label"] for s in ours["segments"]] == [s["label"] for s in detect["segments"]]
    assert ours["beat_check"]["verdict"] == detect["beat_check"]["verdict"]
    assert ours["fps"] == pytest.approx(detect["fps"], rel=1e-6)


@pytest.mark.parametrize("mode", ["moves", "no_music"])
def test_other_modes_run(files, tmp_path, capsys, mode):
    music = [] if mode == "no_music" else ["--audio", str(files["audio"])]
    assert main(["analyse", str(files["bvh"]), *music, "--mode", mode, "--json", str(tmp_path / "m.json")]) == EXIT_OK
    report = json.loads((tmp_path / "m.json").read_text())
    assert report["mode"] == mode and report["key_poses"]
    assert "key poses" in capsys.readouterr().out


def _bad_bvh(tmp_path, frame_time: str):
    path = tmp_path / "bad.bvh"
    path.write_text("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n"
                    f" End Site\n {{\n  OFFSET 0 1 0\n }}\n}}\nMOTION\nFrames: 2\nFrame Time: {frame_time}\n"
                    "0 0 0\n0 0 0\n")
    return path


def test_bad_inputs_fail_with_one_line(files, tmp_path, capsys):
    cases = [
        (["analyse", str(tmp_path / "none.bvh"), "--mode", "no_music"], EXIT_FAILED, "BVH file not found"),
        (["analyse", str(_bad_bvh(tmp_path, "0")), "--mode", "no_music"], EXIT_FAILED, "Frame Time: 0' is refused"),
        (["analyse", str(files["bvh"]), "--audio", str(tmp_path / "none.flac")], EXIT_FAILED, "audio file not found"),
        (["analyse", str(files["bvh"]), "--mode", "paper"], EXIT_USAGE, "give --audio MUSIC"),
        (["analyse", str(files["bvh"]), "--audio", str(files["audio"]), "--json", str(files["bvh"])], EXIT_USAGE,
         "would overwrite an input"),
        (["analyse", str(files["bvh"]), "--mode", "no_music", "--bone", "hand_l=Nope"], EXIT_FAILED, "Nope"),
        (["analyse", str(files["bvh"]), "--mode", "no_music", "--bvh-scale", "0"], EXIT_USAGE, "--bvh-scale"),
    ]
    for argv, code, message in cases:
        assert main(argv) == code, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], (argv, err)


def test_a_file_not_ours_is_not_replaced(files, tmp_path, capsys):
    theirs = tmp_path / "notes.json"
    theirs.write_text('{"mine": true}\n')
    assert main(["analyse", str(files["bvh"]), "--mode", "no_music", "--json", str(theirs)]) == EXIT_USAGE
    assert "not a file dance_keypose wrote" in capsys.readouterr().err
    assert theirs.read_text() == '{"mine": true}\n'

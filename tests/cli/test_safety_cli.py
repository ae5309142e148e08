"""Issue 13: nothing the user has is ever overwritten, every check before the analysis, one line per error.

Each test reproduces one case of the issue on a short synthetic take (``tests.cli.takes``) and
asserts the known answer: the exit status, the one error line, and the inputs' hashes unchanged.
"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy", reason="the bpy module is not installed")

from dance_keypose.cli import EXIT_FAILED, EXIT_OK, EXIT_USAGE, main, outputs  # noqa: E402  # noqa: E402
from dance_keypose.cli import summary as summary_module
from dance_keypose.cli.beat_options import METHODS, TEMPO_LIMITS_BPM  # noqa: E402
from tests.cli.takes import SCENARIO, _cli, _env, _sha, build_takes, save_driver_copy  # noqa: E402
from tests.conftest import ROOT  # noqa: E402


@pytest.fixture(scope="module")
def takes(tmp_path_factory):
    """The test take, plus variants: a Python-expression driver, silent music, beat markers 2 frames apart."""
    folder = tmp_path_factory.mktemp("safety")
    made = build_takes(folder)
    import soundfile

    silent = folder / "media" / "silent.wav"
    soundfile.write(str(silent), np.zeros(16000 * 6, dtype="float32"), 16000)
    made["silent_wav"] = silent

    made["driver"] = save_driver_copy(made["take"], folder / "driver.blend")

    bpy.ops.wm.open_mainfile(filepath=str(made["take"]))
    for sound in bpy.data.sounds:
        sound.filepath = str(silent)
    made["silent"] = folder / "silent.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(made["silent"]), copy=True)

    bpy.ops.wm.open_mainfile(filepath=str(made["take"]))
    scene = bpy.context.scene
    scene.timeline_markers.new("beat_a", frame=10)
    scene.timeline_markers.new("beat_b", frame=12)
    made["markers"] = folder / "markers.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(made["markers"]), copy=True)
    made["shas"] = {p: _sha(p) for p in folder.rglob("*") if p.is_file()}
    return made


def _inputs_unchanged(takes) -> None:
    assert {p: _sha(p) for p in takes["shas"]} == takes["shas"]


def _one_error(err: str) -> str:
    lines = [line for line in err.strip().splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


# ---------------------------------------------------------------- 1, 2, 8: outputs checked before the run


def test_report_or_figure_naming_an_input_or_the_result_is_refused_before_the_run(takes, tmp_path, capsys):
    take = str(takes["take"])
    for extra in (["--output", str(tmp_path / "r.blend"), "--report", take],
                  ["--output", str(tmp_path / "r.blend"), "--report", str(tmp_path / "r.blend")],
                  ["--output", str(tmp_path / "r.blend"), "--figure", str(tmp_path / "r.blend")],
                  ["--output", str(takes["audio"])], ["--output", str(tmp_path / "result")],
                  ["--report", str(takes["audio"])]):
        assert main(["detect", take, *extra]) == EXIT_USAGE, extra
        line = _one_error(capsys.readouterr().err)
        assert line.startswith("error: ") and ("would overwrite an input" in line or "same file" in line
                                               or "must end in .blend" in line or "not a file dance_keypose wrote"
                                               in line), line
    _inputs_unchanged(takes)
    assert list(tmp_path.iterdir()) == []  # nothing created, no catalog file either


def test_a_file_the_scene_uses_is_never_an_output(takes, tmp_path, capsys):
    """An image the scene uses (a PNG, so it passes the figure's file check), named as --figure."""
    pytest.importorskip("matplotlib", reason="matplotlib is needed for --figure")
    texture = tmp_path / "texture.png"
    texture.write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 64)
    bpy.ops.wm.open_mainfile(filepath=str(takes["take"]))
    bpy.data.images.load(str(texture)).use_fake_user = True
    scene = tmp_path / "uses_texture.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(scene), copy=True)
    before = _sha(texture)
    assert main(["detect", str(scene), "--output", str(tmp_path / "o.blend"), "--figure", str(texture)]) == 1
    assert "is a file the scene uses ('texture.png')" in _one_error(capsys.readouterr().err)
    assert _sha(texture) == before and not (tmp_path / "o.blend").exists()


def test_an_existing_file_we_did_not_write_is_never_replaced(takes, tmp_path, capsys):
    notes = tmp_path / "notes.json"
    notes.write_text('{"mine": true}\n')
    picture = tmp_path / "holiday.png"
    picture.write_bytes(b"GIF89a not a png")
    text = tmp_path / "text.blend"
    text.write_text("not a blend")
    for extra in (["--report", str(notes)], ["--figure", str(picture)], ["--output", str(text)]):
        assert main(["detect", str(takes["take"]), "--output", str(tmp_path / "o.blend"), *extra]
                    if extra[0] != "--output" else ["detect", str(takes["take"]), *extra]) == EXIT_USAGE
        assert "is not a" in _one_error(capsys.readouterr().err)
    assert notes.read_text() == '{"mine": true}\n' and text.read_text() == "not a blend"
    assert not (tmp_path / "o.blend").exists()
    assert outputs.is_our_json(notes) is False


def test_an_output_that_cannot_be_written_is_found_before_the_run(takes, tmp_path, capsys):
    """A folder as --output, or a folder nobody can write (here /proc, read-only even for root)."""
    folder = tmp_path / "a_folder.blend"
    folder.mkdir()
    for target, why in ((folder, "is a folder"), (Path("/proc/dkp_result.blend"), "cannot write into /proc")):
        assert main(["detect", str(takes["take"]), "--output", str(target)]) == EXIT_USAGE
        assert why in _one_error(capsys.readouterr().err)
    assert list(folder.iterdir()) == [] and not (tmp_path / "blender_assets.cats.txt").exists()
    assert main(["detect", str(takes["take"]), "--output", str(tmp_path / "o.blend"),
                 "--report", "/proc/dkp_report.json"]) == EXIT_USAGE
    assert "cannot write into /proc" in _one_error(capsys.readouterr().err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_folder.blend"]


def test_writes_are_atomic_and_keep_the_old_file_on_failure(tmp_path):
    path = tmp_path / "r.json"
    outputs.write_json({"generator": "dance_keypose", "n": 1}, path)
    with pytest.raises(RuntimeError):
        with outputs.atomic_path(path) as temp:
            Path(temp).write_text("half")
            raise RuntimeError("killed mid-write")
    assert json.loads(path.read_text()) == {"generator": "dance_keypose", "n": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]  # no temporary file left


# ---------------------------------------------------------------- 3: --frame-range against the take


def test_frame_range_outside_the_take_is_refused_and_a_partial_one_clipped(takes, tmp_path, capsys):
    report = tmp_path / "r.json"
    assert main(["detect", str(takes["take"]), "--output", str(tmp_path / "o.blend"), "--report", str(report)]) == 0
    first, last = json.loads(report.read_text())["params"]["take_frames"]
    capsys.readouterr()

    assert main(["detect", str(takes["take"]), "--output", str(tmp_path / "x.blend"),
                 "--frame-range", str(last + 100), str(last + 5000)]) == EXIT_FAILED
    line = _one_error(capsys.readouterr().err)
    assert f"lies outside the take of 'Dancer' (frames {first}-{last})" in line
    assert not (tmp_path / "x.blend").exists()

    assert main(["detect", str(takes["take"]), "--output", str(tmp_path / "p.blend"), "--report", str(report),
                 "--frame-range", str(first + 30), str(last + 5000)]) == EXIT_OK
    rep = json.loads(report.read_text())
    assert rep["params"]["take_frames"] == [first + 30, last]
    assert rep["segments"][-1]["frames"][1] == last  # the last segment ends with the take, not at the range's end
    assert any(f"analysed frames {first + 30}-{last}" in w for w in rep["warnings"])
    assert f"analysed frames {first + 30}-{last}" in capsys.readouterr().err
    _inputs_unchanged(takes)


# ---------------------------------------------------------------- 7: ranges at parse time, in --help


def test_help_states_every_range(capsys):
    assert main(["detect", "--help"]) == EXIT_OK
    out = " ".join(capsys.readouterr().out.split())
    for text in ("(> 0 and <= 0.5; default: 0.25)", "(1-3; default: 2)", "(1-256; default: 1)",
                 "(>= 0 s; default: 0.05)", "BPM, 20-400"):
        assert text in out, text


def test_the_clis_copies_of_core_constants_agree_with_the_core():
    from dance_keypose.cli import validators
    from dance_keypose.core import beats, keyposes

    assert (TEMPO_LIMITS_BPM, METHODS) == (beats.TEMPO_LIMITS_BPM, beats.METHODS)
    assert (validators.MIN_COMPONENTS.lo, validators.MIN_COMPONENTS.hi) == (1, len(keyposes.COMPONENTS))


# ---------------------------------------------------------------- 10, 11: one line per error


def test_blender_errors_and_file_errors_are_one_line(takes, tmp_path):
    bad = tmp_path / "bad.blend"
    bad.write_bytes(b"BLENDER-v405 this is not a blend file" * 4)
    proc = _cli("detect", bad)
    assert proc.returncode == EXIT_FAILED
    line = _one_error(proc.stderr)
    assert line.startswith("error: bad.blend: cannot open") and "Error:" not in line, line
    assert not (tmp_path / "bad_keyposes.blend").exists()
    from dance_keypose.blender.scene_files import blender_error

    assert blender_error(RuntimeError("Error: Loading x failed\nError: more")) == "Loading x failed"
    assert summary_module.error_text(PermissionError(13, "Permission denied", "/x/r.json")) \
        == "Permission denied: /x/r.json"


def test_silent_music_gives_status_empty_without_a_python_warning_line(takes, tmp_path):
    """Item 14 and 10: no beats -> status "empty", nothing saved, said once; no RuntimeWarning source line."""
    report = tmp_path / "r.json"
    proc = _cli("detect", takes["silent"], "--output", tmp_path / "o.blend", "--report", report)
    assert proc.returncode == EXIT_OK, proc.stderr
    assert "RuntimeWarning" not in proc.stderr and "warn(" not in proc.stderr, proc.stderr
    assert all(line.startswith("warning: ") for line in proc.stderr.strip().splitlines()), proc.stderr
    assert "no beats found: nothing written, no result saved" in proc.stdout
    rep = json.loads(report.read_text())
    assert rep["status"] == "empty" and rep["beats"] == [] and rep["key_poses"] == []
    assert not (tmp_path / "o.blend").exists()
    _inputs_unchanged(takes)


def test_undecodable_music_with_bvh_is_found_before_the_import(takes, tmp_path):
    junk = tmp_path / "music.wav"
    junk.write_bytes(b"RIFF\x00\x00\x00\x00WAVEjunk" * 10)
    proc = _cli("detect", "--bvh", takes["bvh"], "--audio", junk, "--output", tmp_path / "o.blend")
    assert proc.returncode == EXIT_FAILED
    line = _one_error(proc.stderr)
    assert f"cannot decode the music {junk}" in line
    assert proc.stdout == "" and not (tmp_path / "o.blend").exists()


# ---------------------------------------------------------------- 15: tempo of markers / a beats file


def test_beats_two_frames_apart_are_refused(takes, tmp_path, capsys):
    assert main(["detect", str(takes["markers"]), "--beats", "markers", "--beat-markers", "beat_*",
                 "--output", str(tmp_path / "m.blend")]) == EXIT_FAILED
    line = _one_error(capsys.readouterr().err)
    fps = SCENARIO["fps"]
    assert f"tempo of {60 * fps / 2:.0f} BPM, outside 20-400 BPM" in line
    beats = tmp_path / "beats.txt"
    beats.write_text("1.00\n1.02\n1.04\n")
    assert main(["detect", str(takes["take"]), "--beats", str(beats), "--output", str(tmp_path / "f.blend")]) == 1
    assert "tempo of 3000 BPM, outside 20-400 BPM" in _one_error(capsys.readouterr().err)
    assert not list(tmp_path.glob("*.blend"))


# ---------------------------------------------------------------- 6, 16: scripts disabled, no hang at exit


def test_a_python_driver_is_blocked_said_and_the_run_ends(takes, tmp_path):
    """Opened with scripts disabled: the driver is blocked and the report says so; the process exits
    (bpy 4.5 used to hang at exit after opening such a file)."""
    report = tmp_path / "r.json"
    proc = _cli("detect", takes["driver"], "--output", tmp_path / "o.blend", "--report", report, timeout=180)
    assert proc.returncode == EXIT_OK, proc.stderr
    rep = json.loads(report.read_text())
    assert rep["scripts"]["auto_run"] is False
    assert "getpid" in rep["scripts"]["blocked"]
    assert any("scripts are disabled and Blender blocked" in w for w in rep["warnings"])
    assert "BPY_driver_exec" not in proc.stderr  # Blender's own lines are held back
    assert (tmp_path / "o.blend").exists()


# ---------------------------------------------------------------- 5, 13, 14: the batch summary


def test_batch_summary_is_ours_normalised_and_counts_empty_takes(takes, tmp_path, capsys):
    folder = tmp_path / "in"
    shutil.copytree(takes["folder"] / "media", folder / "media")
    shutil.copy(takes["take"], folder / "a.blend")
    shutil.copy(takes["silent"], folder / "s.blend")
    foreign = folder / summary_module.SUMMARY_NAME
    foreign.write_text('{"someone": "else"}\n')
    spelt = [str(folder / ".." / "in" / "a.blend"), str(folder / "s.blend")]
    assert main(["detect", *spelt]) == EXIT_USAGE
    assert "is not a file dance_keypose wrote" in _one_error(capsys.readouterr().err)
    assert foreign.read_text() == '{"someone": "else"}\n'
    foreign.unlink()

    assert main(["detect", *spelt]) == EXIT_OK
    out = capsys.readouterr().out
    assert ".." not in out
    summary = json.loads(foreign.read_text())
    assert summary["generator"] == "dance_keypose" and summary["complete"] is True
    assert (summary["n_takes"], summary["n_ok"], summary["n_empty"], summary["n_failed"]) == (2, 1, 1, 0)
    by_name = {Path(t["input"]).name: t for t in summary["takes"]}
    assert by_name["a.blend"]["input"] == str(folder / "a.blend")
    assert by_name["s.blend"]["status"] == "empty" and by_name["s.blend"]["output"] is None
    assert not (folder / "s_keyposes.blend").exists()
    assert "1 of 2 takes done, 1 without beats, 0 failed" in out

    # the same command again: both takes are up to date and kept; our summary is replaced
    assert main(["detect", *spelt]) == EXIT_OK
    summary = json.loads(foreign.read_text())
    assert [t["reused"] for t in summary["takes"]] == [True, True] and summary["n_reused"] == 2
    assert "up to date, kept" in capsys.readouterr().out



# ---------------------------------------------------------------- 4: a single take stopped


@pytest.mark.parametrize("how", [signal.SIGINT, signal.SIGTERM])
def test_a_single_take_stopped_writes_nothing_or_everything(takes, tmp_path, how):
    """Stopped during the run: exit 128 + signal, one line, no file; a run that was writing finishes."""
    out, report = tmp_path / "o.blend", tmp_path / "r.json"
    proc = subprocess.Popen([sys.executable, "-m", "dance_keypose", "detect", str(takes["take"]), "--output",
                             str(out), "--report", str(report)], cwd=ROOT, env=_env(), text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline:  # the take has begun once bpy is loaded
        try:
            if "/bpy/" in Path(f"/proc/{proc.pid}/maps").read_text():
                break
        except OSError:
            break
        time.sleep(0.05)
    time.sleep(0.3)
    proc.send_signal(how)
    stdout, stderr = proc.communicate(timeout=300)
    if proc.returncode == 0:  # it had finished (a slow machine's start-up is not the point here)
        assert out.exists() and json.loads(report.read_text())["status"] == "ok"
    else:
        assert proc.returncode == 128 + how, stderr
        assert _one_error(stderr) == f"error: take.blend: stopped before writing anything " \
                                     f"(interrupted by {signal.Signals(how).name})"
        assert sorted(tmp_path.iterdir()) == []
    _inputs_unchanged(takes)

"""The `beats` command: formats, JSON schema, exit codes, defaults from BeatParams."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import mir_eval
import numpy as np
import pytest
import soundfile

from dance_keypose.cli import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from dance_keypose.cli import beat_options as options
from dance_keypose.cli import beats as beats_cli
from dance_keypose.core import beats as beats_core
from dance_keypose.core.params import BeatParams
from dance_keypose_synth.grid import beat_grid
from dance_keypose_synth.music import render_music
from tests.conftest import ROOT

SR = 32000
TRUTH = beat_grid(tempo_bpm=100, n_beats=24)
KEYS = ["tempo_bpm", "interval_s", "start_s", "beats_s", "strength", "meter", "beat_in_bar", "warnings", "grid"]


def parser() -> argparse.ArgumentParser:
    """A parser holding only our sub-command (the dispatcher's other commands are not needed)."""
    p = argparse.ArgumentParser(prog="dkp")
    beats_cli.add_parser(p.add_subparsers(dest="command", required=True))
    return p


def run(argv, capsys):
    try:
        args = parser().parse_args(argv)
    except SystemExit as exc:
        code = int(exc.code or 0)
    else:
        code = args.run(args)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def music():
    return render_music(TRUTH, sr=SR, duration_s=TRUTH[-1] + 1.0, style="folk", seed=5)


@pytest.mark.parametrize("fmt, subtype", [("WAV", "PCM_16"), ("FLAC", "PCM_16"), ("OGG", "VORBIS"),
                                          ("MP3", "MPEG_LAYER_III")])
def test_json_for_each_format(tmp_path, capsys, music, fmt, subtype):
    if fmt not in soundfile.available_formats():
        pytest.skip(f"this libsndfile cannot write {fmt}")
    path = tmp_path / f"music.{fmt.lower()}"
    soundfile.write(path, np.stack([music, music], axis=1), SR, format=fmt, subtype=subtype)
    code, out, err = run(["beats", "--json", str(path)], capsys)
    assert code == EXIT_OK, err
    data = json.loads(out)
    assert list(data) == KEYS
    assert data["tempo_bpm"] == pytest.approx(100.0, rel=0.02)
    assert data["interval_s"] == pytest.approx(60.0 / data["tempo_bpm"], rel=1e-5)
    assert len(data["beats_s"]) == len(data["strength"])
    # MP3 encoders delay the audio a little; ±70 ms still holds
    assert mir_eval.beat.f_measure(TRUTH, np.array(data["beats_s"])) >= 0.98
    assert all(0 <= s <= 1 for s in data["strength"])


def test_text_output(tmp_path, capsys, music):
    path = tmp_path / "m.wav"
    soundfile.write(path, music, SR)
    code, out, _ = run(["beats", str(path)], capsys)
    assert code == EXIT_OK
    lines = out.splitlines()
    assert lines[0].startswith("tempo ") and "BPM" in lines[0]
    assert len(lines) == 2 + len(TRUTH)


def test_silence_gives_nulls_and_a_warning(tmp_path, capsys):
    path = tmp_path / "silence.wav"
    soundfile.write(path, np.zeros(SR * 3, np.float32), SR)
    code, out, err = run(["beats", "--json", str(path)], capsys)
    assert code == EXIT_OK and err == ""
    data = json.loads(out)
    assert data["tempo_bpm"] is None and data["interval_s"] is None and data["start_s"] is None
    assert data["beats_s"] == [] and data["strength"] == [] and data["warnings"]


def test_missing_or_unreadable_file_exits_1_with_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.wav"
    bad.write_text("not audio")
    for path in (tmp_path / "missing.wav", bad, tmp_path):
        code, out, err = run(["beats", "--json", str(path)], capsys)
        assert code == EXIT_FAILED, path
        assert out == "" and len(err.strip().splitlines()) == 1 and "Traceback" not in err
        assert str(path) in err


@pytest.mark.parametrize("argv", [
    ["--tempo-min", "10"],
    ["--tempo-max", "1000"],
    ["--tempo-min", "fast"],
    ["--tempo-min", "150", "--tempo-max", "100"],
    ["--bands", "400-100"],
    ["--bands", "low"],
    ["--bands", "20000-30000"],
    ["--method", "magic"],
    ["--no-such-option"],
])
def test_bad_options_exit_2(tmp_path, capsys, argv):
    path = tmp_path / "m.wav"
    soundfile.write(path, np.zeros(SR, np.float32), SR)
    code, out, err = run(["beats", *argv, str(path)], capsys)
    assert code == EXIT_USAGE, (argv, err)
    assert "Traceback" not in err and err.strip()


def test_defaults_come_from_beat_params():
    args = parser().parse_args(["beats", "x.wav"])
    assert options.beat_params_from_args(args) == BeatParams()
    args = parser().parse_args(["beats", "x.wav", "--bands", "0-200,200-4000", "--tempo-min", "60",
                                "--tempo-max", "180", "--tempo-hint", "90", "--method", "paper"])
    assert options.beat_params_from_args(args) == BeatParams(
        bands_hz=((0.0, 200.0), (200.0, 4000.0)), tempo_min_bpm=60.0, tempo_max_bpm=180.0,
        tempo_hint_bpm=90.0, method="paper")


def test_python_dash_m_end_to_end(tmp_path, music):
    path = tmp_path / "m.flac"
    soundfile.write(path, music, SR)
    proc = subprocess.run([sys.executable, "-m", "dance_keypose", "beats", "--json", str(path)],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == EXIT_OK, proc.stderr
    assert list(json.loads(proc.stdout)) == KEYS
    proc = subprocess.run([sys.executable, "-m", "dance_keypose", "beats", str(tmp_path / "none.wav")],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == EXIT_FAILED and len(proc.stderr.strip().splitlines()) == 1


def _choices(p: argparse.ArgumentParser, dest: str):
    for action in p._actions:
        if isinstance(action, argparse._SubParsersAction):
            return _choices(next(iter(action.choices.values())), dest)
        if action.dest == dest:
            return action.choices
    raise AssertionError(dest)


def test_beat_options_are_defined_once_and_shared():
    assert _choices(parser(), "method") is beats_core.METHODS  # not a copy in another order
    p = argparse.ArgumentParser()
    options.add_beat_options(p.add_argument_group("beats"), method_flag="--beat-method")
    args = p.parse_args(["--beat-method", "paper", "--tempo-hint", "90", "--bands", "0-300"])
    assert options.beat_params_from_args(args) == BeatParams(method="paper", tempo_hint_bpm=90.0,
                                                             bands_hz=((0.0, 300.0),))
    assert options.beat_params_from_args(p.parse_args([])) == BeatParams()


@pytest.mark.parametrize("text, want", [
    ("", ()), ("0-200", ((0.0, 200.0),)), (" 0-200 , 200-4000 ", ((0.0, 200.0), (200.0, 4000.0))),
    ("400-100", "bad band '400-100'"), ("low", "bad band 'low'"), ("5-inf", "bad band"),
])
def test_parse_bands(text, want):
    if isinstance(want, str):
        with pytest.raises(argparse.ArgumentTypeError, match=want):
            options.parse_bands(text)
    else:
        assert options.parse_bands(text) == want


@pytest.mark.parametrize("text, ok", [("20", True), ("400", True), ("19.9", False), ("401", False),
                                      ("nan", False), ("inf", False), ("fast", False)])
def test_tempo_validator_uses_the_core_limits(text, ok):
    if ok:
        assert beats_core.TEMPO_LIMITS_BPM[0] <= options.tempo_bpm(text) <= beats_core.TEMPO_LIMITS_BPM[1]
    else:
        with pytest.raises(argparse.ArgumentTypeError, match=repr(text)):
            options.tempo_bpm(text)


def test_json_meter_and_counts_and_a_forced_meter(tmp_path, capsys, music):
    """Issue 11: ``meter`` and ``beat_in_bar`` in the JSON; ``--meter 3`` forces bars of 3; the JSON reads
    back through the beats-file reader with its counts."""
    from dance_keypose.core.beat_file import read_beat_file

    path = tmp_path / "m.wav"
    soundfile.write(path, music, SR)
    code, out, _ = run(["beats", "--json", str(path)], capsys)
    data = json.loads(out)
    # the folk style accents beat 1 of 4 over the whole spectrum; over 6 bars the low band (the downbeat cue) and
    # the harmonic change do not mark it ten times more likely than any other bar: no meter, plain counts
    assert code == EXIT_OK and data["meter"] is None
    assert data["beat_in_bar"] == [0] * len(data["beats_s"])
    assert data["grid"]["alternatives"] and data["grid"]["why"].startswith("100 BPM meter unknown")
    code, out, _ = run(["beats", "--json", "--meter", "3", str(path)], capsys)
    forced = json.loads(out)
    assert forced["meter"] == 3 and set(forced["beat_in_bar"]) == {1, 2, 3}
    saved = tmp_path / "beats.json"
    saved.write_text(out)
    back = read_beat_file(saved)
    np.testing.assert_allclose(back.times_s, forced["beats_s"])
    assert back.meter == 3 and back.positions.tolist() == forced["beat_in_bar"]
    code, _, err = run(["beats", "--meter", "1", str(path)], capsys)
    assert code == EXIT_USAGE and "--meter" in err


def test_first_downbeat_in_seconds_renumbers_the_counts(tmp_path, capsys, music):
    """``--first-downbeat 2.3s``: the beat nearest 2.3 s of music is a downbeat (TRUTH's 4th beat, 2.3 s);
    an audio file has no frames, so a frame is a usage error naming the fix."""
    path = tmp_path / "m.wav"
    soundfile.write(path, music, SR)
    code, out, _ = run(["beats", "--json", "--meter", "4", "--first-downbeat", "2.3s", str(path)], capsys)
    data = json.loads(out)
    beats = np.asarray(data["beats_s"])
    i = int(np.argmin(np.abs(beats - 2.3)))
    assert code == EXIT_OK and abs(beats[i] - TRUTH[3]) < 0.07
    assert data["beat_in_bar"][i] == 1 and data["beat_in_bar"][:i] == [2, 3, 4][-i:]
    code, _, err = run(["beats", "--first-downbeat", "120", str(path)], capsys)
    assert code == EXIT_USAGE and "seconds (4.5s)" in err
    code, _, err = run(["beats", "--first-downbeat", "soon", str(path)], capsys)
    assert code == EXIT_USAGE and "--first-downbeat" in err and "'soon'" in err


def _clicks(tempo_bpm: float = 100.0, n: int = 24) -> np.ndarray:
    """Equal clicks: music that marks no bar (the tracker finds no meter)."""
    x = np.zeros(int(SR * (n * 60.0 / tempo_bpm + 1.0)), dtype=np.float32)
    for t in beat_grid(tempo_bpm=tempo_bpm, n_beats=n):
        i = int(t * SR)
        x[i:i + 200] = np.hanning(200) * 0.8
    return x


def test_first_downbeat_without_a_meter_counts_4_per_bar_as_everywhere(tmp_path, capsys):
    """The shared help promises 4 per bar when neither --meter nor the music gives one (as in Blender);
    a marked downbeat leaves no warning asking to mark it."""
    path = tmp_path / "clicks.wav"
    soundfile.write(path, _clicks(), SR)
    code, out, _ = run(["beats", "--json", str(path)], capsys)
    plain = json.loads(out)
    assert code == EXIT_OK and plain["meter"] is None  # the clicks mark no bar
    code, out, _ = run(["beats", "--json", "--first-downbeat", "3.0s", str(path)], capsys)
    data = json.loads(out)
    beats = np.asarray(data["beats_s"])
    i = int(np.argmin(np.abs(beats - 3.0)))
    want = ((np.arange(beats.size) - i) % 4 + 1).tolist()
    assert data["meter"] == 4 and data["beat_in_bar"] == want
    assert not [w for w in data["warnings"] if "downbeat" in w]
    code, out, _ = run(["beats", "--json", "--meter", "3", str(path)], capsys)
    assert [w for w in json.loads(out)["warnings"] if "--first-downbeat" in w]  # forced and unmarked: say how
    code, out, _ = run(["beats", "--json", "--meter", "3", "--first-downbeat", "3.0s", str(path)], capsys)
    data = json.loads(out)
    assert data["meter"] == 3 and data["beat_in_bar"] == ((np.arange(beats.size) - i) % 3 + 1).tolist()
    assert not [w for w in data["warnings"] if "downbeat" in w]

"""Beat tracking on seeded synthetic music with known beats; invalid and degenerate input."""

from __future__ import annotations

import dataclasses

import mir_eval
import numpy as np
import pytest
import scipy.signal

from dance_keypose.core.beats import BeatResult, track_beats
from dance_keypose.core.errors import InvalidInputError
from dance_keypose.core.params import BeatParams
from dance_keypose.core.synth.music import TRACKS, render_track

F_MIN = 0.98  # mir_eval F-measure, ±70 ms (issue 2)
TEMPO_TOL = 0.02  # ±2 % tempo
FRAME_S = 256 / 32000  # one analysis frame


def synth(bpm, n_beats, **kw):
    """(samples, sr, true beats) of a seeded track (see ``render_track``)."""
    return render_track(tempo_bpm=bpm, n_beats=n_beats, **kw)


def f_measure(truth, result: BeatResult) -> float:
    return float(mir_eval.beat.f_measure(truth, result.beat_times_s))


CASES = TRACKS


@pytest.mark.parametrize("name", list(CASES))
def test_robust_tracks_synthetic_music(name):
    y, sr, truth = render_track(**CASES[name])
    res = track_beats(y, sr=sr)
    assert f_measure(truth, res) >= F_MIN, (name, res.tempo_bpm, res.beat_times_s[:6], truth[:6])
    mean_bpm = 60.0 / np.mean(np.diff(truth))
    assert res.tempo_bpm == pytest.approx(mean_bpm, rel=TEMPO_TOL)


def test_pause_is_reported_and_bridged():
    y, sr, truth = render_track(**CASES["pause of 4 beats"])
    res = track_beats(y, sr=sr)
    assert any("pause" in w for w in res.warnings)
    in_pause = (res.beat_times_s > truth[25] - 0.05) & (res.beat_times_s < truth[29] - 0.05)
    assert in_pause.sum() == 4
    assert np.all(res.strength[in_pause] < 0.05)  # no onset there: low confidence


def test_paper_method_on_a_plain_click_track():
    y, sr, truth = synth(bpm=100, n_beats=50)
    res = track_beats(y, sr=sr, params=BeatParams(method="paper"))
    assert res.method == "paper"
    assert f_measure(truth, res) >= F_MIN
    # eq. (4) as printed: an integer lag of 8 ms frames (the paper's 0.704 s = 88 frames)
    assert (res.interval_s / FRAME_S) == pytest.approx(round(res.interval_s / FRAME_S), abs=1e-9)


def test_robust_beats_paper_where_the_paper_halves_the_tempo():
    y, sr, truth = render_track(**CASES["kick on the beat, louder hat off the beat"])
    paper = track_beats(y, sr=sr, params=BeatParams(method="paper"))
    robust = track_beats(y, sr=sr)
    assert f_measure(truth, paper) < 0.8  # the printed method locks to half the tempo here
    assert f_measure(truth, robust) >= F_MIN


def test_results_do_not_depend_on_the_sample_rate():
    y48, _, truth = synth(bpm=104, n_beats=40, sr=48000, style="folk", rubato=0.01)
    ref = track_beats(y48, sr=48000)
    for sr, (up, down) in {22050: (147, 320), 32000: (2, 3), 44100: (147, 160)}.items():
        res = track_beats(scipy.signal.resample_poly(y48, up, down), sr=sr)
        assert res.n_beats == ref.n_beats, sr
        assert np.max(np.abs(res.beat_times_s - ref.beat_times_s)) <= FRAME_S + 1e-9, sr
        assert res.tempo_bpm == pytest.approx(ref.tempo_bpm, rel=0.005), sr
        assert res.onset_fps == ref.onset_fps == 125.0


def test_stereo_int16_equals_float_mono():
    y, sr, _ = synth(bpm=90, n_beats=30)
    stereo16 = (np.stack([y, y], axis=1) * 32767).astype(np.int16)
    a = track_beats(y, sr=sr)
    b = track_beats(stereo16, sr=sr)
    np.testing.assert_allclose(a.beat_times_s, b.beat_times_s)


def test_input_is_not_modified_and_timing_is_unbiased():
    y, sr, truth = synth(bpm=100, n_beats=40)
    before = y.copy()
    res = track_beats(y, sr=sr)
    np.testing.assert_array_equal(y, before)
    err = res.beat_times_s - truth  # one beat each, in order
    assert abs(float(np.median(err))) <= FRAME_S / 2  # the half-frame convention of eq. (1)


def test_result_invariants_and_bands():
    y, sr, truth = synth(bpm=100, n_beats=40, style="folk")
    bands = ((0.0, 300.0), (300.0, 3000.0), (3000.0, 16000.0))
    calls = []
    res = track_beats(y, sr=sr, params=BeatParams(bands_hz=bands), progress=calls.append)
    assert res.bands_hz == bands
    assert res.band_onsets.shape == (3, res.onset.size)
    np.testing.assert_allclose(res.onset, res.band_onsets.sum(axis=0), rtol=1e-5)  # eq. (3)
    assert res.onset.size == pytest.approx(y.size / sr * res.onset_fps, abs=2)
    assert np.all(np.diff(res.beat_times_s) > 0)
    assert res.strength.shape == res.beat_times_s.shape
    assert np.all((res.strength >= 0) & (res.strength <= 1))
    assert res.start_s in set(np.round(res.beat_times_s, 9))
    assert not res.beat_times_s.flags.writeable
    assert calls and calls[-1] == 1.0 and calls == sorted(calls)
    assert f_measure(truth, res) >= F_MIN


def test_tempo_hint_picks_the_octave():
    y, sr, _ = synth(bpm=160, n_beats=60)  # a click track is as periodic at 80 BPM as at 160
    res = track_beats(y, sr=sr, params=BeatParams(tempo_hint_bpm=80.0))
    assert res.tempo_bpm == pytest.approx(80.0, rel=TEMPO_TOL)


def test_tempo_range_is_respected():
    y, sr, _ = synth(bpm=160, n_beats=60)
    res = track_beats(y, sr=sr, params=BeatParams(tempo_min_bpm=50.0, tempo_max_bpm=100.0))
    assert 50.0 <= res.tempo_bpm <= 100.0


BAD = [
    (dict(samples=np.array([0.0, np.nan] * 1000)), "NaN/inf"),
    (dict(samples=np.array([0.0, np.inf] * 1000)), "NaN/inf"),
    (dict(samples=np.zeros(0)), "empty"),
    (dict(samples=np.array(["a", "b"])), "dtype"),
    (dict(samples=np.zeros((2, 32000), np.float32)), r"\(channels, n\)"),
    (dict(sr=0), "sr must be > 0"),
    (dict(sr=-32000), "-32000"),
    (dict(sr=float("nan")), "nan"),
    (dict(params=BeatParams(bands_hz=((400.0, 100.0),))), "inverted"),
    (dict(params=BeatParams(bands_hz=((100.0, 100.0),))), "empty or inverted"),
    (dict(params=BeatParams(tempo_min_bpm=10.0)), "tempo_min_bpm=10.0"),
    (dict(params=BeatParams(tempo_max_bpm=500.0)), "tempo_max_bpm=500.0"),
    (dict(params=BeatParams(tempo_min_bpm=150.0, tempo_max_bpm=100.0)), "150-100"),
    (dict(params=BeatParams(tempo_hint_bpm=300.0)), "tempo_hint_bpm=300.0"),
    (dict(params=BeatParams(method="fancy")), "fancy"),
    (dict(params=BeatParams(search_fraction=0.9)), "search_fraction=0.9"),
]


@pytest.mark.parametrize("kwargs, match", BAD)
def test_invalid_input_raises_naming_the_value(kwargs, match):
    call = dict(samples=np.zeros(32000, np.float32), sr=32000, params=BeatParams())
    call.update(kwargs)
    with pytest.raises(InvalidInputError, match=match):
        track_beats(call["samples"], sr=call["sr"], params=call["params"])


def _single_hit():
    y = np.zeros(5 * 32000, np.float32)
    y[32000:32100] = 0.5
    return y


@pytest.mark.parametrize("name, samples, match", [
    ("silence", np.zeros(5 * 32000, np.float32), "silent"),
    ("single hit", _single_hit(), "onset"),
    ("shorter than two intervals", synth(bpm=100, n_beats=3)[0][int(0.45 * 32000):int(0.9 * 32000)], "shorter than two"),
])
@pytest.mark.parametrize("method", ["robust", "paper"])
def test_degenerate_input_gives_an_empty_result_with_a_warning(name, samples, match, method):
    with pytest.warns(RuntimeWarning, match=match):
        res = track_beats(samples, sr=32000, params=BeatParams(method=method))
    assert res.n_beats == 0 and res.tempo_bpm is None and res.interval_s is None and res.start_s is None
    assert res.strength.size == 0
    assert any(match in w for w in res.warnings), res.warnings


def test_empty_result_constructor():
    res = BeatResult.empty(warnings=("why",))
    assert res.beat_times_s.shape == (0,) and res.onset.shape == (0,) and res.band_onsets.shape == (0, 0)
    assert res.warnings == ("why",) and res.onset_fps == 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.tempo_bpm = 1.0  # type: ignore[misc]


@pytest.mark.parametrize("folder, audio, annotation", [
    ("ballroom_Waltz_Media-105901", "Media-105901.wav", "Media-105901.beats"),
    ("hainsworth_001", "hains001.flac", "hainsworth_001.beats"),
])
def test_real_music_with_human_annotations(folder, audio, annotation):
    from tests.conftest import shared_data

    from dance_keypose.core.audio import load_audio

    path = shared_data("music", folder)
    samples, sr = load_audio(path / audio)
    truth = np.loadtxt(path / annotation, usecols=0, ndmin=1)
    res = track_beats(samples, sr=sr)
    est = mir_eval.beat.trim_beats(res.beat_times_s)
    # librosa.beat.beat_track scores 0.955 and 0.994 here (tools/eval_beats.py); ours 0.986 and 1.000
    assert mir_eval.beat.f_measure(mir_eval.beat.trim_beats(truth), est) >= 0.95
    assert res.tempo_bpm == pytest.approx(60.0 / np.median(np.diff(truth)), rel=TEMPO_TOL)

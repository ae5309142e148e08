"""Beat tracking on seeded synthetic music with known beats; invalid and degenerate input."""

from __future__ import annotations

import dataclasses
import warnings

import mir_eval
import numpy as np
import pytest
import scipy.fft
import scipy.signal

from dance_keypose.core import beats as beats_mod
from dance_keypose.core.beat_steps import track_robust
from dance_keypose.core.beats import BeatResult, track_beats
from dance_keypose.core.errors import InvalidInputError
from dance_keypose.core.onsets import internal_rate
from dance_keypose.core.params import BeatParams
from dance_keypose_synth.music import TRACKS, render_track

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
    # the start is the first beat of the global sequence, before any backward additions
    assert res.start_s == res.beat_times_s[res.n_before_start]
    assert res.beat_times_s[0] == pytest.approx(truth[0], abs=0.07)  # the first beat is found
    assert res.n_before_start <= 1  # the start lies in the first interval of the music or the next


# which tracks start on their first beat and which had one beat added by backward tracking (the dynamic
# programme's trimming drops a first beat whose onset is weaker -- the first click rises from silence,
# the first folk note has no note before it -- and the walk back from its first beat finds it again)
START_CASES = [("click 128 BPM 22.05 kHz", 0), ("folk-like 85 BPM rubato", 1), ("click 72 BPM 32 kHz", 1),
               ("drift -3 %", 0)]


@pytest.mark.parametrize("name, n_before", START_CASES)
def test_start_is_the_first_beat_not_added_backwards(name, n_before):
    y, sr, truth = render_track(**CASES[name])
    res = track_beats(y, sr=sr)
    assert res.n_before_start == n_before
    if n_before == 0:
        assert res.start_s == res.beat_times_s[0]
    else:
        assert res.start_s == res.beat_times_s[n_before] > res.beat_times_s[0]
    assert res.start_s == pytest.approx(truth[n_before], abs=0.07)


def test_backward_tracking_adds_the_beats_before_the_start():
    d = np.zeros(1000)
    d[50::100] = 1.0  # onsets at frames 50, 150, ..., 950
    frames, n_back, coasted = track_robust(d, 350, 100.0, 15, 0.05, 50, 950)
    assert frames == list(range(50, 1000, 100))
    assert n_back == 3 and frames[n_back] == 350 and coasted == 0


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
    assert res.n_before_start == 0 and res.start_s == res.beat_times_s[0]  # forward only, as printed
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
    y48 = np.pad(y48, (0, scipy.fft.next_fast_len(y48.size, real=True) - y48.size))  # fast FFT below
    ref = track_beats(y48, sr=48000)
    for sr, factors in {22050: (147, 320), 32000: (2, 3), 44100: (147, 160),
                        44101: None, 47999: None}.items():
        if factors is None:  # an odd rate: no small polyphase factors, FFT-resample the test input
            y = scipy.signal.resample(y48, int(round(y48.size * sr / 48000)))
        else:
            y = scipy.signal.resample_poly(y48, *factors)
        res = track_beats(y, sr=sr)
        assert res.n_beats == ref.n_beats, sr
        assert np.max(np.abs(res.beat_times_s - ref.beat_times_s)) <= FRAME_S + 1e-9, sr
        assert res.tempo_bpm == pytest.approx(ref.tempo_bpm, rel=0.005), sr
        # the frame rate follows the effective internal rate exactly (a few ppm off 125 for odd rates)
        assert res.onset_fps == internal_rate(sr) / 256 == pytest.approx(125.0, rel=1e-4), sr
        assert res.onset_fps == 125.0 or factors is None


def test_stereo_int16_equals_float_mono():
    y, sr, _ = synth(bpm=90, n_beats=30)
    stereo16 = (np.stack([y, y], axis=1) * 32767).astype(np.int16)
    a = track_beats(y, sr=sr)
    b = track_beats(stereo16, sr=sr)
    np.testing.assert_allclose(a.beat_times_s, b.beat_times_s)


def test_unsigned_8_bit_is_centred():
    y, sr, truth = synth(bpm=100, n_beats=20)
    u8 = np.round(y * 127 + 128).astype(np.uint8)  # 8-bit WAV: silence at 128
    a = track_beats(y, sr=sr)
    b = track_beats(u8, sr=sr)
    assert not b.warnings, b.warnings  # no DC offset, so no spurious pause
    assert b.n_beats == a.n_beats
    assert np.max(np.abs(b.beat_times_s - a.beat_times_s)) <= FRAME_S + 1e-9
    assert f_measure(truth, b) >= F_MIN


@pytest.mark.parametrize("dtype, raw, want", [
    (np.uint8, [0, 128, 255], [-1.0, 0.0, 127 / 128]),
    (np.uint16, [0, 32768, 65535], [-1.0, 0.0, 32767 / 32768]),
    (np.int16, [-32768, 0, 32767], [-1.0, 0.0, 32767 / 32768]),
    (np.int8, [-128, 0, 127], [-1.0, 0.0, 127 / 128]),
])
def test_to_mono_scales_and_centres_integers(dtype, raw, want):
    from dance_keypose.core.audio import to_mono

    np.testing.assert_allclose(to_mono(np.array(raw, dtype=dtype)), want, rtol=0, atol=1e-7)
    stereo = np.stack([np.array(raw, dtype=dtype)] * 2, axis=1)
    np.testing.assert_allclose(to_mono(stereo), want, rtol=0, atol=1e-7)


def test_strength_is_d_at_the_beat_over_the_maximum():
    y, sr, _ = synth(bpm=100, n_beats=30, style="folk")
    res = track_beats(y, sr=sr)
    frames = np.round(res.beat_times_s * res.onset_fps - beats_mod.ONSET_OFFSET_FRAMES).astype(int)
    np.testing.assert_allclose(res.strength, res.onset[frames] / res.onset.max(), rtol=1e-6)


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
    y, sr, _ = synth(bpm=160, n_beats=60)  # 160 lies outside 50-100; its half, 80, is the answer
    res = track_beats(y, sr=sr, params=BeatParams(tempo_min_bpm=50.0, tempo_max_bpm=100.0))
    assert res.tempo_bpm == pytest.approx(80.0, rel=TEMPO_TOL)


BAD = [
    (dict(samples=np.array([0.0, np.nan] * 1000)), "NaN/inf"),
    (dict(samples=np.array([0.0, np.inf] * 1000)), "NaN/inf"),
    (dict(samples=np.zeros(0)), "empty"),
    (dict(samples=np.array(["a", "b"])), "dtype"),
    (dict(samples=np.zeros((2, 32000), np.float32)), r"\(channels, n\)"),
    (dict(sr=0), "sr must be >= 1 Hz"),
    (dict(sr=0.4), "sr must be >= 1 Hz, got 0.4"),
    (dict(sr=-32000), "-32000"),
    (dict(sr=float("nan")), "nan"),
    (dict(sr=True), "got True"),
    (dict(sr=1e12), "sr must be <= 1e"),
    (dict(sr="32000"), "'32000'"),
    (dict(params=BeatParams(bands_hz=((400.0, 100.0),))), "inverted"),
    (dict(params=BeatParams(bands_hz=((100.0, 100.0),))), "empty or inverted"),
    (dict(params=BeatParams(tempo_min_bpm=10.0)), "tempo_min_bpm=10.0"),
    (dict(params=BeatParams(tempo_max_bpm=500.0)), "tempo_max_bpm=500.0"),
    (dict(params=BeatParams(tempo_min_bpm=150.0, tempo_max_bpm=100.0)), "150-100"),
    (dict(params=BeatParams(tempo_hint_bpm=300.0)), "tempo_hint_bpm=300.0"),
    (dict(params=BeatParams(tempo_hint_bpm="x")), "tempo_hint_bpm='x'"),
    (dict(params=BeatParams(tempo_min_bpm=True)), "tempo_min_bpm=True"),
    (dict(params=BeatParams(tempo_min_bpm="60")), "tempo_min_bpm='60'"),
    (dict(params=BeatParams(search_fraction="x")), "search_fraction='x'"),
    (dict(params=BeatParams(window_s="x")), "window_s"),
    # a band the user gave is blamed by name (the robust low band never is, see below)
    (dict(params=BeatParams(window_s=1e-4, hop_s=1e-4, bands_hz=((20.0, 250.0),))), r"\(20.0, 250.0\)"),
    (dict(params=BeatParams(method="fancy")), "fancy"),
    (dict(params=BeatParams(search_fraction=0.9)), "search_fraction=0.9"),
]


@pytest.mark.parametrize("kwargs, match", BAD)
def test_invalid_input_raises_naming_the_value(kwargs, match):
    call = dict(samples=np.zeros(32000, np.float32), sr=32000, params=BeatParams())
    call.update(kwargs)
    with pytest.raises(InvalidInputError, match=match):
        track_beats(call["samples"], sr=call["sr"], params=call["params"])


@pytest.mark.parametrize("params", [
    BeatParams(tempo_min_bpm=np.int64(60), tempo_max_bpm=np.float32(180.0)),
    BeatParams(tempo_hint_bpm=np.int32(100), search_fraction=np.float64(0.2)),
])
def test_numpy_numbers_are_accepted(params):
    y, sr, truth = synth(bpm=100, n_beats=20)
    res = track_beats(y, sr=np.int64(sr), params=params)
    assert f_measure(truth, res) >= F_MIN


def test_window_too_short_for_the_low_band_skips_it_with_a_warning():
    y, sr, truth = synth(bpm=100, n_beats=20)
    res = track_beats(y, sr=sr, params=BeatParams(window_s=1e-4, hop_s=1e-4))  # bins 4 kHz apart
    assert any("low band 20-250 Hz" in w for w in res.warnings), res.warnings
    assert res.bands_hz == ((0.0, 16000.0),)


def _single_hit():
    y = np.zeros(5 * 32000, np.float32)
    y[32000:32100] = 0.5
    return y


@pytest.mark.parametrize(
    "name, samples, match",
    [
        ("silence", np.zeros(5 * 32000, np.float32), "silent"),
        ("single hit", _single_hit(), "onset"),
        (
            "shorter than two intervals",
            synth(bpm=100, n_beats=3)[0][int(0.45 * 32000) : int(0.9 * 32000)],
            "shorter than two",
        ),
    ],
)
@pytest.mark.parametrize("method", ["robust", "paper"])
def test_degenerate_input_gives_an_empty_result_with_a_warning(name, samples, match, method):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # one channel: the result's warnings, no Python warning on top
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


#: librosa.beat.beat_track's F-measure on the real files, used when librosa is not importable.
#: Source: tools/eval_beats.py run 2026-12-16, librosa 1.0.1 (.venv), mir_eval F at ±70 ms over the
#: whole recordings (issue 11: no trimming of the first seconds), full precision (ours equals it on both).
LIBROSA_F = {"ballroom_Waltz_Media-105901": 0.961038961038961, "hainsworth_001": 0.9946524064171123}


def _librosa_f(samples, sr, truth, folder) -> float:
    """librosa's F-measure on the same samples, run now, or the recorded figure without librosa."""
    try:
        import librosa
    except ImportError:
        return LIBROSA_F[folder]
    from dance_keypose.core.audio import to_mono

    _, est = librosa.beat.beat_track(y=to_mono(samples), sr=sr, units="time")
    return float(mir_eval.beat.f_measure(truth, est))


@pytest.mark.parametrize("folder, audio, annotation", [
    ("ballroom_Waltz_Media-105901", "Media-105901.wav", "Media-105901.beats"),
    ("hainsworth_001", "hains001.flac", "hainsworth_001.beats"),
])
def test_real_music_with_human_annotations(folder, audio, annotation):
    from dance_keypose.core.audio import load_audio
    from tests.conftest import shared_data

    path = shared_data("music", folder)
    samples, sr = load_audio(path / audio)
    truth = np.loadtxt(path / annotation, usecols=0, ndmin=1)
    res = track_beats(samples, sr=sr)
    ours = mir_eval.beat.f_measure(truth, res.beat_times_s)  # the whole recording, no trimming
    # issues 2 and 11: at least librosa's F-measure on every file
    assert ours >= _librosa_f(samples, sr, truth, folder)
    assert res.tempo_bpm == pytest.approx(60.0 / np.median(np.diff(truth)), rel=TEMPO_TOL)


def test_classical_excerpts_keep_the_period_of_their_beats():
    """The autocorrelation's peak on these soft classical excerpts is 2.5-5 % fast (00066: 140.1 BPM against the
    annotated 133.6, 00008: 141.4 against 136.1, the beats drifting off the music's): the interval settled on
    the period of the programme's beats (:func:`dance_keypose.core.beat_dp.settle_interval`) is at the
    annotated level and 00008's F rises from 0.418 (``docs/research/beat_accuracy_classical.md``)."""
    from dance_keypose.core.audio import load_audio
    from tests.conftest import shared_data

    f = {}
    for name in ("gtzan_classical_00066", "gtzan_classical_00008"):
        path = shared_data("music", name)
        samples, sr = load_audio(next(path.glob("*.flac")))
        truth = np.loadtxt(next(path.glob("*.beats")), usecols=0, ndmin=1)
        res = track_beats(samples, sr=sr)
        assert res.tempo_bpm == pytest.approx(60.0 / np.median(np.diff(truth)), rel=0.04), name  # the level
        f[name] = mir_eval.beat.f_measure(truth, res.beat_times_s)
    assert f["gtzan_classical_00008"] > 0.55

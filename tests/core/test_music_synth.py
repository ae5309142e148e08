"""Synthetic music: deterministic, on the grid, with the documented accents."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from dance_keypose.core.errors import InvalidInputError
from dance_keypose_synth.grid import beat_grid
from dance_keypose_synth.music import PEAK, STYLES, render_music

SR = 32000
BEATS = beat_grid(tempo_bpm=100, n_beats=16, rubato=0.02, seed=4)
DUR_S = float(BEATS[-1] + 1.0)


@pytest.mark.parametrize("style", STYLES)
def test_shape_dtype_peak_and_determinism(style):
    a = render_music(BEATS, sr=SR, duration_s=DUR_S, style=style, seed=7)
    b = render_music(BEATS, sr=SR, duration_s=DUR_S, style=style, seed=7)
    assert a.dtype == np.float32 and a.shape == (int(round(DUR_S * SR)),)
    assert np.max(np.abs(a)) == pytest.approx(PEAK, rel=1e-6)
    assert a.tobytes() == b.tobytes()


@pytest.mark.parametrize("style", ["folk", "kick_hat"])
def test_seed_changes_the_noise_and_notes(style):
    a = render_music(BEATS, sr=SR, duration_s=DUR_S, style=style, seed=1)
    b = render_music(BEATS, sr=SR, duration_s=DUR_S, style=style, seed=2)
    assert not np.array_equal(a, b)


def _band_peak(y, lo_hz, hi_hz, t_s, width_s=0.03):
    sos = scipy.signal.butter(4, [lo_hz, hi_hz], btype="band", fs=SR, output="sos")
    z = np.abs(scipy.signal.sosfilt(sos, y))
    return np.array([z[int(t * SR):int((t + width_s) * SR)].max() for t in t_s])


def test_clicks_sit_on_the_beats_and_nowhere_else():
    y = render_music(BEATS, sr=SR, duration_s=DUR_S, style="click")
    onsets = np.flatnonzero(np.abs(y) > 0.1 * PEAK)
    starts = onsets[np.concatenate([[True], np.diff(onsets) > SR * 0.05])] / SR
    np.testing.assert_allclose(starts, BEATS, atol=1e-3)


def test_kick_on_the_beat_and_a_louder_hat_off_the_beat():
    y = render_music(BEATS, sr=SR, duration_s=DUR_S, style="kick_hat")
    off = 0.5 * (BEATS[1:] + BEATS[:-1])
    low_on, low_off = _band_peak(y, 30, 200, BEATS[1:-1]), _band_peak(y, 30, 200, off[1:] - 0.02)
    high_on, high_off = _band_peak(y, 5000, 15000, BEATS[1:-1] - 0.01), _band_peak(y, 5000, 15000, off[1:])
    assert np.all(low_on > 3 * low_off)  # the kick is on the beat
    assert np.all(high_off > 3 * high_on)  # the hat is off the beat
    assert np.all(np.abs(y[(off[1:] * SR).astype(int)[:, None] + np.arange(200)]).max(axis=1)
                  > np.abs(y[(BEATS[1:-1] * SR).astype(int)[:, None] + np.arange(200)]).max(axis=1))


def test_folk_drum_on_every_beat_accented_on_downbeats():
    y = render_music(BEATS, sr=SR, duration_s=DUR_S, style="folk", seed=3)
    low = _band_peak(y, 40, 160, BEATS[:-1], width_s=0.05)
    down = np.arange(BEATS.size - 1) % 4 == 0
    assert np.all(low > 0.2 * low.max())  # a drum hit on every beat
    assert low[down].min() > low[~down].max()  # the downbeat is accented


def test_bad_arguments_raise():
    with pytest.raises(InvalidInputError, match="disco"):
        render_music(BEATS, sr=SR, duration_s=DUR_S, style="disco")
    with pytest.raises(InvalidInputError, match="sr"):
        render_music(BEATS, sr=0, duration_s=DUR_S)
    with pytest.raises(InvalidInputError, match="duration_s"):
        render_music(BEATS, sr=SR, duration_s=-1.0)


@pytest.mark.parametrize("drift", [0.03, -0.03])
def test_grid_drift_goes_out_and_back(drift):
    """The tempo factor follows half a sine: 1 at both ends, 1 + drift mid-piece (grid.py docstring)."""
    beats = beat_grid(tempo_bpm=100, n_beats=41, drift=drift)
    tempo = 60.0 / np.diff(beats)
    assert tempo[0] == pytest.approx(100.0) and tempo[-1] == pytest.approx(100.0)
    peak = tempo[np.argmax(np.abs(tempo - 100.0))]
    assert peak == pytest.approx(100.0 * (1 + drift), rel=1e-3)
    assert np.argmax(np.abs(tempo - 100.0)) in (19, 20)  # the middle of the 40 intervals


def test_waltz_bass_on_one_chords_on_two_and_three():
    y = render_music(BEATS, sr=SR, duration_s=DUR_S, style="waltz", seed=3)
    low = _band_peak(y, 40, 90, BEATS[:-1], width_s=0.05)
    mid = _band_peak(y, 400, 2000, BEATS[:-1] - 0.005, width_s=0.03)
    one = np.arange(BEATS.size - 1) % 3 == 0
    assert low[one].min() > 2 * low[~one].max()  # the bass marks beat 1 of 3
    assert mid[~one].min() > 2 * mid[one].max()  # the chords are on 2 and 3


def test_double_time_hats_on_beats_and_off_beats_kick_on_the_beats():
    y = render_music(BEATS, sr=SR, duration_s=DUR_S, style="double_time", seed=3)
    off = 0.5 * (BEATS[1:] + BEATS[:-1])
    high_on, high_off = _band_peak(y, 5000, 15000, BEATS[:-1]), _band_peak(y, 5000, 15000, off)
    assert high_off.min() > 0.5 * high_on.max()  # the strongest pulse is at twice the beat
    low_on, low_off = _band_peak(y, 30, 200, BEATS[1:-1]), _band_peak(y, 30, 200, off[1:] - 0.02)
    assert np.all(low_on > 3 * low_off)  # the kick marks the beat


def test_offbeat_stabs_louder_than_the_ticks_on_the_beats():
    y = render_music(BEATS, sr=SR, duration_s=DUR_S, style="offbeat", seed=3)
    off = 0.5 * (BEATS[1:] + BEATS[:-1])
    on_peak = np.abs(y[(BEATS[1:-1] * SR).astype(int)[:, None] + np.arange(200)]).max(axis=1)
    off_peak = np.abs(y[(off[1:] * SR).astype(int)[:, None] + np.arange(600)]).max(axis=1)
    assert np.all(off_peak > 3 * on_peak)

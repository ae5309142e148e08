"""The harmonic-change cue (core/harmony.py): chroma from our own STFT, beat-synchronous, and how much it
changes at each beat."""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core.harmony import CHROMA_RANGE_HZ, CHROMA_STEP, beat_chroma, chroma_weights, harmonic_change
from dance_keypose.core.onsets import bin_frequencies, onset_bands
from dance_keypose_synth.grooves import piano_sound


def test_chroma_weights_fold_each_bin_onto_its_pitch_class():
    freqs = bin_frequencies(1024)
    w = chroma_weights(freqs)
    inside = (freqs >= CHROMA_RANGE_HZ[0]) & (freqs < CHROMA_RANGE_HZ[1])
    np.testing.assert_allclose(w[inside].sum(axis=1), 1.0, rtol=1e-5)
    assert not w[~inside].any()
    a4 = int(np.argmin(np.abs(freqs - 440.0)))  # 437.5 Hz: pitch class 0 (A) holds most of it
    assert int(np.argmax(w[a4])) == 0


def _chords(sr=32000, beat_s=0.6, n_bars=6):
    """Bars of 4 beats, a new triad on each bar (A, F#, D, E), the same chord struck on every beat."""
    roots = (220.0, 185.0, 146.8, 164.8)
    y = np.zeros(int(sr * beat_s * 4 * n_bars + sr))
    for k in range(4 * n_bars):
        root = roots[(k // 4) % 4]
        note = sum(piano_sound(sr, root * 2 ** (s / 12)) for s in (0, 4, 7))
        i = int(k * beat_s * sr)
        y[i:i + note.size] += note[:y.size - i]
    return y.astype(np.float32), sr


def test_the_harmonic_change_is_large_where_the_chord_changes():
    y, sr = _chords()
    ob = onset_bands(y, sr=sr, window_s=0.032, hop_s=0.008, compression=1e4,
                     chroma_weights=chroma_weights(bin_frequencies(1024)))
    assert ob.chroma.shape == (12, -(-ob.band_onsets.shape[1] // CHROMA_STEP))
    beats = np.round(np.arange(24) * 0.6 * ob.fps / CHROMA_STEP).astype(int)  # chroma columns of the beats
    h = harmonic_change(ob.chroma, beats)
    k = np.arange(24)
    on_bar = h[(k % 4 == 0) & (k > 0)]
    within = h[k % 4 != 0]
    assert np.isnan(h[0]) and on_bar.min() > 2 * np.nanmax(within)  # measured: 1.28 against 0.52
    assert beat_chroma(ob.chroma, beats).shape == (24, 12)


def test_a_repeated_sound_does_not_change():
    chroma = np.tile(np.linspace(1.0, 2.0, 12)[:, None], (1, 400))
    h = harmonic_change(chroma, np.arange(0, 400, 20), width=2)
    assert np.isnan(h[:2]).all() and h[2:-1] == pytest.approx(0.0)

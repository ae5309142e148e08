"""The mel-dB view of the onsets (core/mel.py): the filters are librosa's (Slaney), the decibels floored, a quiet
passage's rises as a loud one's, and on soft classical music its tracker's grid is the one the grid decision
keeps (issue 19)."""

from __future__ import annotations

import mir_eval
import numpy as np
import pytest

from dance_keypose.core.audio import load_audio
from dance_keypose.core.beats import track_beats
from dance_keypose.core.mel import POWER_FLOOR, MelDb, hz_to_mel, mel_to_hz, mel_weights
from dance_keypose.core.onsets import bin_frequencies, onset_bands, stft_sizes

from ..conftest import shared_data


def test_the_filters_are_librosas_slaney_mel_filters():
    librosa = pytest.importorskip("librosa")  # a dev tool: not in the Blender 4.5 environment
    n_window = stft_sizes(window_s=0.032, hop_s=0.008)[0]
    ours = mel_weights(bin_frequencies(n_window), 128)
    ref = librosa.filters.mel(sr=32000, n_fft=n_window, n_mels=128, htk=False, norm="slaney").T
    np.testing.assert_allclose(ours, ref, rtol=1e-4, atol=1e-7)
    f = np.array([0.0, 440.0, 1000.0, 5000.0, 16000.0])
    np.testing.assert_allclose(mel_to_hz(hz_to_mel(f)), f, rtol=1e-12)
    np.testing.assert_allclose(hz_to_mel(f), librosa.hz_to_mel(f, htk=False), rtol=1e-12)


def test_decibels_of_the_pooled_power_with_a_floor():
    freqs = bin_frequencies(1024)
    p = np.zeros((3, freqs.size), np.float32)
    p[1] = 1.0
    db = MelDb(freqs)(p)
    assert db.shape == (3, 128) and db.dtype == np.float32
    assert np.all(db[0] == pytest.approx(10 * np.log10(POWER_FLOOR)))  # silence: the floor, not -inf
    np.testing.assert_allclose(db[1], 10 * np.log10(np.maximum(mel_weights(freqs).sum(axis=0), POWER_FLOOR)),
                               rtol=1e-5)


def test_a_quiet_passage_rises_as_much_as_a_loud_one_in_the_mel_view():
    """The point of decibels: a passage 10 dB quieter (its notes and its noise) gives the same rises in the mel
    view (above its floor, :data:`.mel.POWER_FLOOR`); the linear bins' log(1 + c p) gives it smaller ones."""
    sr = 32000
    rng = np.random.default_rng(0)
    t = np.arange(sr) / sr
    part = 0.01 * rng.standard_normal(sr).astype(np.float32)
    on = (t >= 0.4) & (t < 0.7)
    part[on] += np.sin(2 * np.pi * 440 * t[on]).astype(np.float32)
    y = np.concatenate([part, 0.3 * part])
    ob = onset_bands(y, sr=sr, window_s=0.032, hop_s=0.008, compression=1e4, mel=MelDb(bin_frequencies(1024)))

    def peak(d, s):
        return float(d[int(s * ob.fps) - 5:int(s * ob.fps) + 10].max())
    assert peak(ob.mel_onset, 1.4) == pytest.approx(peak(ob.mel_onset, 0.4), rel=0.05)
    assert peak(ob.band_onsets[0], 1.4) < 0.5 * peak(ob.band_onsets[0], 0.4)  # measured 0.38


def test_real_soft_classical_music_at_its_annotated_tempo():
    """gtzan_classical_00006 (95.7 BPM annotated): the linear view tracked 220 BPM (F 0.28); the mel view's
    grid, at 92.6 BPM, is the one chosen (F 0.75, librosa 0.68)."""
    folder = shared_data("music", "gtzan_classical_00006")
    audio = next(p for p in folder.iterdir() if p.suffix in (".wav", ".flac", ".mp3", ".au", ".ogg"))
    ref = np.loadtxt(next(folder.glob("*.beats")), ndmin=2)[:, 0]
    y, sr = load_audio(audio)
    res = track_beats(y, sr=sr)
    assert res.tempo_bpm == pytest.approx(95.7, rel=0.04)
    assert mir_eval.beat.f_measure(ref, res.beat_times_s) >= 0.7
    assert any(c.level.startswith("mel") for c in (res.candidates or ()))

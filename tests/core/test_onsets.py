"""Onset components: d(t, f) exactly as eqs. (1)-(2), per-band D(t) as eq. (3)."""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core import block_threads, onsets
from dance_keypose.core.errors import InvalidInputError
from dance_keypose.core.params import BeatParams

P = BeatParams()


def brute_force_d(p: np.ndarray) -> np.ndarray:
    """Eqs. (1)-(2) written out frame by frame, bin by bin."""
    n_t, n_f = p.shape
    d = np.zeros_like(p)
    for t in range(1, n_t - 1):
        for f in range(n_f):
            prev_pow = max(p[t - 1, g] for g in (f - 1, f, f + 1) if 0 <= g < n_f)  # eq. (2)
            if min(p[t, f], p[t + 1, f]) >= prev_pow:  # eq. (1)
                d[t, f] = max(p[t, f], p[t + 1, f]) - prev_pow
    return d


def test_d_matches_the_equations_on_random_power():
    rng = np.random.default_rng(0)
    p = rng.integers(0, 5, size=(40, 17)).astype(np.float32)  # small integers: many ties (>=)
    np.testing.assert_array_equal(onsets.onset_components(p), brute_force_d(p))


@pytest.mark.parametrize("case, p, expected", [
    # a rise that holds at t and t+1: d(t) = max(p(t), p(t+1)) - PrevPow
    ("rise holds", [[0, 1, 0], [0, 3, 0], [0, 5, 0], [0, 5, 0]], {(1, 1): 4.0, (2, 1): 2.0}),
    # the rise does not hold at t+1: nothing
    ("rise then drop", [[0, 1, 0], [0, 4, 0], [0, 0, 0], [0, 0, 0]], {}),
    # a note that slid from f-1 at t-1 to f at t is not an onset (PrevPow over f +- 1)
    ("frequency deviation", [[5, 0, 0], [0, 5, 0], [0, 5, 0], [0, 5, 0]], {}),
])
def test_d_known_cases(case, p, expected):
    d = onsets.onset_components(np.array(p, dtype=np.float32))
    want = np.zeros_like(d)
    for (t, f), v in expected.items():
        want[t, f] = v
    np.testing.assert_array_equal(d, want, err_msg=case)


def test_first_and_last_frames_have_no_onset():
    p = np.arange(30, dtype=np.float32).reshape(6, 5) ** 2  # rising everywhere
    d = onsets.onset_components(p)
    assert not d[0].any() and not d[-1].any()
    assert d[1:-1].all()


def test_paper_sizes_at_32_khz():
    assert onsets.stft_sizes(window_s=P.window_s, hop_s=P.hop_s) == (1024, 256)
    assert onsets.INTERNAL_SR == 32000


def _noise_bursts(sr=32000, seconds=3.0):
    rng = np.random.default_rng(1)
    x = np.zeros(int(sr * seconds), np.float32)
    for t in np.arange(0.25, seconds - 0.2, 0.37):
        i = int(t * sr)
        x[i:i + 800] += rng.standard_normal(800).astype(np.float32) * np.exp(-np.arange(800) / 200.0)
    return x, sr


@pytest.mark.parametrize("compression", [None, 1e4])
def test_streamed_bands_equal_the_full_spectrogram(monkeypatch, compression):
    x, sr = _noise_bursts()
    bands = ((0.0, 500.0), (300.0, 4000.0), (4000.0, 16000.0))
    monkeypatch.setattr(onsets, "BLOCK_FRAMES", 37)  # many block boundaries
    ob = onsets.onset_bands(x, sr=sr, window_s=P.window_s, hop_s=P.hop_s, bands_hz=bands,
                            compression=compression)
    scale = 1.0 / np.abs(x).max() if compression else 1.0
    p, freqs, fps = onsets.power_spectrogram(x * np.float32(scale), sr=sr, window_s=P.window_s, hop_s=P.hop_s)
    if compression:
        p = np.log1p(p * np.float32(compression))
    d = onsets.onset_components(p)
    assert ob.fps == fps == 125.0
    for k, (lo, hi) in enumerate(bands):
        sel = (freqs >= lo) & ((freqs < hi) | (hi >= freqs[-1]))
        np.testing.assert_allclose(ob.band_onsets[k], d[:, sel].sum(axis=1), rtol=2e-4, atol=1e-6)


def test_default_band_is_the_whole_spectrum_and_peaks_at_the_bursts():
    x, sr = _noise_bursts()
    ob = onsets.onset_bands(x, sr=sr, window_s=P.window_s, hop_s=P.hop_s)
    assert ob.bands_hz == ((0.0, 16000.0),)
    assert ob.band_onsets.shape == (1, int(x.size / 256) + 1)
    d = ob.band_onsets[0]
    for t in np.arange(0.25, 2.8, 0.37):
        k = int(round(t * ob.fps))
        assert d[k - 2:k + 3].max() > 0.5 * d.max()  # a peak within 2 frames (16 ms) of each burst


@pytest.mark.parametrize("bands, match", [
    (((200.0, 100.0),), "inverted"),
    (((100.0, 100.0),), "empty or inverted"),
    (((16000.0, 17000.0),), "Nyquist"),
    (((-5.0, 100.0),), ">= 0"),
    (((100.0, 110.0),), "no spectral bin"),
    ((("a", 100.0),), "lo_hz, hi_hz"),
])
def test_bad_bands_raise(bands, match):
    with pytest.raises(InvalidInputError, match=match):
        onsets.band_bins(bands, onsets.bin_frequencies(1024))


@pytest.mark.parametrize("sr, factors", [
    (32000, (1, 1)), (48000, (2, 3)), (44100, (320, 441)), (22050, (640, 441)), (8000, (4, 1)),
    (32010, (1, 1)),  # within RATE_TOLERANCE: analysed as it is
    (44101, (119, 164)), (47999, (2, 3)),  # odd: the closest small-factor fraction
])
def test_resample_factors_are_small_and_the_effective_rate_is_close(sr, factors):
    up, down = onsets.resample_factors(sr)
    assert (up, down) == factors
    assert max(up, down) <= onsets.MAX_RESAMPLE_FACTOR
    rate = onsets.internal_rate(sr)
    assert rate == sr * up / down
    assert abs(rate / onsets.INTERNAL_SR - 1) <= onsets.RATE_TOLERANCE
    assert onsets.resample_factors(rate) == (1, 1)  # the output is not resampled a second time


@pytest.mark.parametrize("sr", [1, 7.5, 8001, 44100.5, 1e7 + 1])
def test_extreme_and_fractional_rates_still_resample(sr):
    up, down = onsets.resample_factors(sr)
    assert abs(onsets.internal_rate(sr) / onsets.INTERNAL_SR - 1) <= onsets.RATE_TOLERANCE
    assert up >= 1 and down >= 1


@pytest.mark.parametrize("sr", [44101, 47999])
def test_odd_rate_keeps_onset_times(sr):
    """A burst at a known time shows at that time (within a frame) after the odd-rate resampling."""
    x = np.zeros(int(3 * sr), np.float32)
    rng = np.random.default_rng(2)
    times_s = (0.5, 1.3, 2.6)
    for t in times_s:
        i = int(round(t * sr))
        x[i:i + 400] = rng.standard_normal(400).astype(np.float32) * np.exp(-np.arange(400) / 100.0)
    y = onsets.to_internal_rate(x, sr=sr)
    assert y.dtype == np.float32 and y.size == pytest.approx(x.size * onsets.internal_rate(sr) / sr, abs=1)
    ob = onsets.onset_bands(x, sr=sr, window_s=P.window_s, hop_s=P.hop_s)
    assert ob.fps == onsets.internal_rate(sr) / 256
    d = ob.band_onsets[0]
    for t in times_s:
        k = int(round(t * ob.fps))
        assert np.argmax(d[k - 5:k + 6]) - 5 in (-1, 0, 1, 2)  # eq. (1): the rise spans t..t+1


def _all_views(x, sr):
    from dance_keypose.core.harmony import chroma_weights
    from dance_keypose.core.mel import MelDb

    n_window, _ = onsets.stft_sizes(window_s=P.window_s, hop_s=P.hop_s)
    freqs = onsets.bin_frequencies(n_window)
    return onsets.onset_bands(x, sr=sr, window_s=P.window_s, hop_s=P.hop_s, bands_hz=((0.0, 16000.0), (20.0, 250.0)),
                              compression=1e4, chroma_weights=chroma_weights(freqs), mel=MelDb(freqs))


def test_blocks_side_by_side_equal_blocks_in_turn(monkeypatch):
    """Two threads write each block's frames (bands, chroma, mel) exactly as one thread does."""
    x, sr = _noise_bursts()
    monkeypatch.setattr(onsets, "BLOCK_FRAMES", 37)
    monkeypatch.setattr(block_threads, "MAX_THREADS", 1)
    one = _all_views(x, sr)
    monkeypatch.setattr(block_threads, "MAX_THREADS", 2)
    monkeypatch.setattr(block_threads.os, "cpu_count", lambda: 2)
    two = _all_views(x, sr)
    for a, b in ((one.band_onsets, two.band_onsets), (one.chroma, two.chroma), (one.mel_onset, two.mel_onset)):
        np.testing.assert_array_equal(a, b)


def test_a_progress_that_cancels_stops_the_blocks(monkeypatch):
    """A cancel raised from the progress callback ends the work after the blocks in flight, not all of them."""
    x, sr = _noise_bursts()
    monkeypatch.setattr(onsets, "BLOCK_FRAMES", 16)
    monkeypatch.setattr(block_threads.os, "cpu_count", lambda: 2)
    done = []
    real = onsets._power_block
    monkeypatch.setattr(onsets, "_power_block", lambda *a: done.append(1) or real(*a))

    def cancel(fraction):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        onsets.onset_bands(x, sr=sr, window_s=P.window_s, hop_s=P.hop_s, progress=cancel)
    n_blocks = -(-(int(x.size / 256) - 1) // 16)
    assert len(done) <= block_threads.MAX_THREADS + 1 < n_blocks

"""D(t) of a file in blocks (issue 22): equal to the whole-file D(t), whatever the block size and the rate.

The file is a seeded synthetic piece (noise plus decaying low notes on a grid) written to FLAC;
the whole-file reference is exactly what ``track_beats`` computes (``load_audio``, ``to_mono``,
``to_internal_rate``, ``onset_bands``).
"""

from __future__ import annotations

import numpy as np
import pytest
import soundfile

from dance_keypose.core import onset_blocks
from dance_keypose.core.audio import MIN_FILE_SR_HZ, audio_info, load_audio, mono_blocks, to_mono
from dance_keypose.core.beats import ROBUST_COMPRESSION, track_beats
from dance_keypose.core.errors import AudioError, InvalidInputError
from dance_keypose.core.harmony import chroma_weights
from dance_keypose.core.mel import MelDb
from dance_keypose.core.onsets import bin_frequencies, internal_rate, onset_bands, stft_sizes, to_internal_rate
from dance_keypose.core.params import BeatParams

#: Blockwise and whole-file D(t) agree to this (relative to D's peak): float tolerance.
D_RTOL = 1e-6
BANDS = ((0.0, 16000.0), (20.0, 250.0))


def _piece(path, *, sr: int, seconds: float, channels: int = 2, seed: int = 0):
    rng = np.random.default_rng(seed)
    n = int(sr * seconds)
    y = 0.05 * rng.standard_normal((n, channels)).astype(np.float32)
    hit = np.arange(int(0.05 * sr)) / sr
    note = (0.8 * np.sin(2 * np.pi * 110 * hit) * np.exp(-30 * hit)).astype(np.float32)
    for t in np.arange(0.3, seconds - 0.1, 0.5):
        i = int(t * sr)
        y[i:i + note.size] += note[:, None]
    soundfile.write(str(path), y, sr)
    return path


@pytest.mark.parametrize("sr", [44100, 48000, 32000, 22050, 44101])
@pytest.mark.parametrize("compression", [None, ROBUST_COMPRESSION])
def test_blockwise_onsets_equal_the_whole_files(tmp_path, sr, compression):
    info = audio_info(_piece(tmp_path / "m.flac", sr=sr, seconds=20.0))
    x = to_internal_rate(to_mono(load_audio(info.path)[0]), sr=sr)
    weights = chroma_weights(bin_frequencies(stft_sizes(window_s=0.032, hop_s=0.008)[0]))
    mel = MelDb(bin_frequencies(stft_sizes(window_s=0.032, hop_s=0.008)[0]))
    whole = onset_bands(x, sr=internal_rate(sr), window_s=0.032, hop_s=0.008, bands_hz=BANDS,
                        compression=compression, chroma_weights=weights, mel=mel)
    for block_s in (2.3, 7.0):  # blocks that end anywhere in a frame, a hop, a resampler period
        parts = onset_blocks.file_onset_bands(info, window_s=0.032, hop_s=0.008, bands_hz=BANDS,
                                              compression=compression, block_s=block_s, chroma_weights=weights,
                                              mel=mel)
        assert parts.band_onsets.shape == whole.band_onsets.shape
        assert parts.fps == whole.fps and parts.bands_hz == whole.bands_hz
        np.testing.assert_allclose(parts.band_onsets, whole.band_onsets, rtol=0,
                                   atol=D_RTOL * float(whole.band_onsets.max()))
        assert parts.chroma.shape == whole.chroma.shape == (12, whole.band_onsets.shape[1])  # the harmony streamed too
        np.testing.assert_allclose(parts.chroma, whole.chroma, rtol=0, atol=D_RTOL * float(np.abs(whole.chroma).max()))
        assert parts.mel_onset.shape == (whole.band_onsets.shape[1],) and whole.mel_onset.max() > 0  # the mel view too
        np.testing.assert_allclose(parts.mel_onset, whole.mel_onset, rtol=0, atol=D_RTOL * float(whole.mel_onset.max()))


def test_resampled_blocks_equal_the_whole_resampling(tmp_path):
    info = audio_info(_piece(tmp_path / "m.flac", sr=44100, seconds=9.0, channels=1))
    whole = to_internal_rate(to_mono(load_audio(info.path)[0]), sr=44100)
    parts = list(onset_blocks.resampled_blocks(mono_blocks(info, block_frames=12345), sr=44100))
    assert len(parts) > 10
    np.testing.assert_allclose(np.concatenate(parts), whole, rtol=0, atol=1e-6)


def test_a_long_file_streamed_gives_the_beats_of_the_whole_file(tmp_path, monkeypatch):
    from dance_keypose_synth import make_scenario

    made = make_scenario("clean", seed=3, sr=44100, n_beats=40)
    path = tmp_path / "music.flac"
    soundfile.write(str(path), np.asarray(made.samples, np.float32), 44100)
    samples, sr = load_audio(path)
    whole = track_beats(samples, sr=sr, params=BeatParams())
    monkeypatch.setattr(onset_blocks, "STREAM_MIN_S", 0.0)  # this 28 s piece through the blocks
    monkeypatch.setattr(onset_blocks, "BLOCK_S", 3.1)
    streamed = onset_blocks.track_file_beats(path, params=BeatParams())
    assert streamed.n_beats == whole.n_beats > 30
    np.testing.assert_allclose(streamed.beat_times_s, whole.beat_times_s, atol=1e-9)
    assert streamed.tempo_bpm == pytest.approx(whole.tempo_bpm, rel=1e-9)
    assert streamed.meter == whole.meter
    np.testing.assert_array_equal(streamed.beat_in_bar, whole.beat_in_bar)
    # the grid decision weighed the same evidence, the harmonic change included
    assert streamed.grid_why == whole.grid_why and "harmony +0.0" not in whole.candidates[0].why
    assert [c.why for c in streamed.candidates] == [c.why for c in whole.candidates]


def test_silence_and_nan_streamed_as_the_whole_file_says(tmp_path, monkeypatch):
    monkeypatch.setattr(onset_blocks, "STREAM_MIN_S", 0.0)
    silent = tmp_path / "silent.wav"
    soundfile.write(str(silent), np.zeros(16000 * 5, np.float32), 16000)
    assert onset_blocks.track_file_beats(silent).warnings[-1] == "the audio is silent: no beat"
    bad = np.zeros(16000 * 5, np.float32)
    bad[[100, 2000]] = np.nan
    nan = tmp_path / "nan.wav"
    soundfile.write(str(nan), bad, 16000, subtype="FLOAT")
    with pytest.raises(InvalidInputError, match=r"samples hold 2 NaN/inf values \(first at index 100\)"):
        onset_blocks.track_file_beats(nan)


def test_a_rate_below_8_khz_is_refused_before_decoding(tmp_path):
    path = tmp_path / "sr1.wav"
    soundfile.write(str(path), np.zeros(100, np.float32), 1)  # 100 s "at 1 Hz": hours of noise at 32 kHz
    for read in (load_audio, audio_info, onset_blocks.track_file_beats):
        with pytest.raises(AudioError, match=f"sample rate of 1 Hz, below {MIN_FILE_SR_HZ} Hz"):
            read(path)

"""The music side of a figure: mono samples, the audio time at the take's start, the spectrogram."""

from __future__ import annotations

import numpy as np

from ..core.errors import InvalidInputError
from .style import SPECTROGRAM_MAX_HZ, SPECTROGRAM_RANGE_DB


def mono_samples(audio):
    """``(mono float samples (n,), sr)`` from ``audio``, or None.

    Accepts None, a ``(samples, sr)`` pair or an object with ``.samples`` and ``.sr``
    (``blender.read.StripAudio``, ``dance_keypose_synth.Scenario``).
    """
    if audio is None:
        return None
    if isinstance(audio, tuple):
        samples, sr = audio
    else:
        samples, sr = audio.samples, audio.sr
    if sr is None or float(sr) <= 0:
        raise InvalidInputError(f"figure audio needs a positive sample rate, got sr={sr!r}")
    x = np.asarray(samples)
    if np.issubdtype(x.dtype, np.integer):
        x = x.astype(np.float64) / float(np.iinfo(x.dtype).max)
    x = x.astype(np.float64, copy=False)
    if x.ndim == 2:
        x = x.mean(axis=1)
    return x, float(sr)


def audio_t0_s(known_s: float | None, beats, keyposes) -> float:
    """Audio time (s) that plays at take time 0 (the take's first frame).

    ``known_s`` when the caller knows it (the sound strip's mapping); otherwise the shift
    that lines up the tracker's beats with the beats the key-pose detector was given (both
    sets are the same beats on two clocks); 0 when neither is available.
    """
    if known_s is not None:
        return float(known_s)
    if beats is None or keyposes is None:
        return 0.0
    audio_beats = np.asarray(beats.beat_times_s, dtype=float)
    take_beats = np.asarray([b.time_s for b in getattr(keyposes, "beats", ())], dtype=float)
    if audio_beats.size == 0 or take_beats.size == 0:
        return 0.0
    best_shift, best_hits = 0.0, -1
    for shift in audio_beats - take_beats[0]:  # take_beats[0] is one of the audio beats, shifted
        hits = int(np.sum(np.min(np.abs(audio_beats[None, :] - shift - take_beats[:, None]), axis=1) < 1e-3))
        if hits > best_hits:
            best_shift, best_hits = float(shift), hits
    return best_shift


def spectrogram(x: np.ndarray, *, sr: float, window_s: float, hop_s: float):
    """The beat tracker's Gaussian-window power spectrogram (§2.2, §4.1) in dB, up to 8 kHz.

    Returns ``(times_s (m,), freqs_hz (k,), power_db (k, m))``; frame ``i`` is
    centred on ``i / fps`` seconds.
    """
    from ..core.onsets import power_spectrogram

    p, freqs, spec_fps = power_spectrogram(x.astype(np.float32), sr=sr, window_s=window_s, hop_s=hop_s)
    keep = freqs <= SPECTROGRAM_MAX_HZ
    power = p[:, keep].T.astype(np.float64)
    top = float(power.max()) if power.size else 1.0
    db = 10.0 * np.log10(power + 1e-12 * max(top, 1e-30))
    db = np.maximum(db, db.max() - SPECTROGRAM_RANGE_DB) if db.size else db
    return np.arange(power.shape[1]) / float(spec_fps), freqs[keep], db


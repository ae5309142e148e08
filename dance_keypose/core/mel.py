"""A second view of the onsets for the ``robust`` tracker: power pooled into mel bands, in decibels.

The paper's d(t, f) (eqs. 1-2) is computed on linear STFT bins of the (log-compressed) power. On soft
music (legato strings, piano in a hall) two things hide the onsets there: the power lets a few loud partials
outweigh the rise of quiet notes, and the linear bins give the high frequencies, where noise lives, most of
the sum. The usual onset-strength spectrum (Böck & Widmer 2013; librosa's ``onset_strength``) answers both:
power pooled into bands equally spaced in mels and expressed in decibels, where a rise of a quiet note counts
as much as the same rise of a loud one. On dance music the same property is a fault: every band's rise counts
alike, so hats on the off-beats in many high bands outweigh a kick in a few low ones, which the linear bins
get right. So the tracker follows both views (:func:`.beats.track_beats`): each tracks its own beats, and
the grid decision (:mod:`.grid_choice`) scores both trackers' grids on one evidence
(``docs/research/onset_spectrum.md`` has the measurements).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse

#: Mel bands (the common choice; 96-256 measured alike, 40-64 too few to keep neighbouring notes apart).
N_MELS = 128
#: Power floor (of the peak-normalised signal) before the decibels: -100 dB, below any note.
POWER_FLOOR = 1.0e-10
#: Slaney's mel scale (Auditory Toolbox; librosa's default): linear below 1 kHz, logarithmic above.
_F_SP = 200.0 / 3.0
_MIN_LOG_HZ = 1000.0
_MIN_LOG_MEL = _MIN_LOG_HZ / _F_SP
_LOGSTEP = np.log(6.4) / 27.0


def hz_to_mel(hz) -> np.ndarray:
    """Slaney mels of frequencies ``hz``."""
    f = np.asarray(hz, dtype=float)
    return np.where(f < _MIN_LOG_HZ, f / _F_SP,
                    _MIN_LOG_MEL + np.log(np.maximum(f, _MIN_LOG_HZ) / _MIN_LOG_HZ) / _LOGSTEP)


def mel_to_hz(mel) -> np.ndarray:
    """Frequencies (Hz) of Slaney mels ``mel``."""
    m = np.asarray(mel, dtype=float)
    return np.where(m < _MIN_LOG_MEL, m * _F_SP, _MIN_LOG_HZ * np.exp(_LOGSTEP * (m - _MIN_LOG_MEL)))


def mel_weights(freqs_hz: np.ndarray, n_mels: int = N_MELS) -> np.ndarray:
    """(n_bins, n_mels) float32 triangular filters from 0 Hz to the last bin, area-normalised (Slaney's,
    as ``librosa.filters.mel(htk=False, norm="slaney")``).

    Parameters
    ----------
    freqs_hz : np.ndarray [shape=(n_bins,)], centre frequency of each rfft bin (Hz), 0 to Nyquist
    n_mels : int >= 1
    """
    f = np.asarray(freqs_hz, dtype=float)
    edges = mel_to_hz(np.linspace(0.0, float(hz_to_mel(f[-1])), n_mels + 2))
    width = np.diff(edges)
    ramps = edges[:, None] - f[None, :]
    lower = -ramps[:-2] / width[:-1, None]
    upper = ramps[2:] / width[1:, None]
    w = np.maximum(0.0, np.minimum(lower, upper)) * (2.0 / (edges[2:] - edges[:-2]))[:, None]
    return np.ascontiguousarray(w.T, dtype=np.float32)


class MelDb:
    """The spectrum in mel bands and decibels, a block of frames at a time (:func:`.onsets.onset_bands`).

    The filters are sparse (each bin feeds at most two bands): a sparse product is cheaper than a dense one
    and never wakes BLAS's threads."""

    def __init__(self, freqs_hz: np.ndarray, n_mels: int = N_MELS):
        self._t = scipy.sparse.csr_matrix(mel_weights(freqs_hz, n_mels).T)  # (n_mels, n_bins)

    def __call__(self, p: np.ndarray) -> np.ndarray:
        """(n_frames, n_mels) float32: 10 log10 of the power ``p`` (n_frames, n_bins) pooled into the bands."""
        m = np.ascontiguousarray((self._t @ p.T).T, dtype=np.float32)  # frames in rows: eq. (1)'s loops run fast
        np.maximum(m, np.float32(POWER_FLOOR), out=m)
        np.log2(m, out=m)  # numpy's vectorised log2 is several times faster than log10
        m *= np.float32(10.0 * np.log10(2.0))
        return m


__all__ = ["MelDb", "mel_weights", "hz_to_mel", "mel_to_hz", "N_MELS", "POWER_FLOOR"]

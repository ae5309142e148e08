"""The harmonic-change cue: chroma from our own STFT, averaged between beats, and how much it changes at
each beat (chords change on downbeats more than anywhere else).

The chroma of a frame is its log-compressed power (the spectrum :mod:`.onsets` computes, block by
block) folded onto the 12 pitch classes by a fixed matrix (:func:`chroma_weights`): each bin counts for
the pitch class of its centre frequency, spread by a Gaussian over pitch classes as wide as the bin
is in semitones (a 31.25 Hz bin at 200 Hz spans 2.6 semitones), so low bins blur instead of aliasing.
Beat-synchronous chroma (Bartsch & Wakefield 2001; Ellis & Poliner 2007) then gives one vector per beat
interval, and the harmonic change at a beat is the distance between the mean chroma shape of the
beats before it and of the beats from it on (Foote 2000's novelty, with a kernel of a few beats),
relative to the size of a beat's shape: a drone or a repeated click does not change.

Frames are onset frames; nothing here knows about samples except :func:`chroma_weights`. :func:`fold_chroma`
adds a block of frames' spectrum to the chroma (:func:`.onsets.onset_bands` calls it block by block).
"""

from __future__ import annotations

import numpy as np

#: The chroma is averaged over this many frames (it is averaged over beats anyway; measured: 4 frames put
#: where a click falls between the groups into its shape, a false bar on a click track at 100 BPM).
CHROMA_STEP = 1
#: OpenBLAS runs a product of at most this many multiply-adds (m * n * k) on one thread (its
#: ``SMP_THRESHOLD_MIN * GEMM_MULTITHREAD_THRESHOLD``, 65536 * 4): see :func:`_small_products`.
BLAS_ONE_THREAD_MNK = 262_144

#: Frequencies (Hz) whose bins make the chroma: below, a bin spans many semitones (and the low band's
#: drums live there); above, harmonics and noise outweigh the notes.
CHROMA_RANGE_HZ = (100.0, 5000.0)
#: Reference pitch (Hz) of pitch class 0 (A4).
A4_HZ = 440.0


def chroma_weights(freqs_hz: np.ndarray) -> np.ndarray:
    """(n_bins, 12) float32: how much each spectral bin counts for each pitch class (rows of bins outside
    :data:`CHROMA_RANGE_HZ` are 0; each row inside sums to 1).

    Parameters
    ----------
    freqs_hz : np.ndarray [shape=(n_bins,)], centre frequency of each rfft bin (Hz), evenly spaced
    """
    f = np.asarray(freqs_hz, dtype=float)
    w = np.zeros((f.size, 12), np.float32)
    lo, hi = CHROMA_RANGE_HZ
    inside = (f >= lo) & (f < hi)
    if f.size < 2 or not inside.any():
        return w
    df = f[1] - f[0]
    semis = 12.0 * np.log2(f[inside] / A4_HZ)
    width = np.maximum(12.0 * np.log2((f[inside] + df / 2) / np.maximum(f[inside] - df / 2, 1e-9)) / 2.0, 0.5)
    diff = (np.arange(12)[None, :] - semis[:, None] + 6.0) % 12.0 - 6.0  # circular distance in semitones
    g = np.exp(-0.5 * (diff / width[:, None]) ** 2)
    w[inside] = g / g.sum(axis=1, keepdims=True)
    return w


def chroma_cumsum(chroma: np.ndarray) -> np.ndarray:
    """(12, n_frames + 1): the running sum of ``chroma`` over frames from 0 (for :func:`beat_chroma`)."""
    c = np.asarray(chroma)
    out = np.empty((c.shape[0], c.shape[1] + 1))
    out[:, 0] = 0.0
    np.cumsum(c, axis=1, dtype=np.float64, out=out[:, 1:])  # no float64 copy of the chroma first (a long file's)
    return out


def beat_chroma(chroma: np.ndarray | None, beat_frames, *, csum: np.ndarray | None = None) -> np.ndarray:
    """(n_beats, 12): the mean chroma from each beat to the next (the last beat: one median interval on).

    Parameters
    ----------
    chroma : np.ndarray [shape=(12, n_frames)], or None with ``csum``
    beat_frames : array_like of int [shape=(n_beats,)], increasing
    csum : np.ndarray [shape=(12, n_frames + 1)], optional, :func:`chroma_cumsum` of it (computed once for many grids)
    """
    csum = chroma_cumsum(chroma) if csum is None else csum
    b = np.asarray(beat_frames, dtype=int).ravel()
    n = csum.shape[1] - 1
    if b.size == 0 or n == 0:
        return np.zeros((b.size, csum.shape[0]))
    step = int(np.median(np.diff(b))) if b.size > 1 else 1
    edges = np.clip(np.append(b, b[-1] + max(step, 1)), 0, n)
    length = np.maximum(edges[1:] - edges[:-1], 1)
    return ((csum[:, edges[1:]] - csum[:, edges[:-1]]) / length).T


def harmonic_change(chroma: np.ndarray | None, beat_frames, *, width: int = 1,
                    csum: np.ndarray | None = None) -> np.ndarray:
    """(n_beats,): how much the chroma's shape changes at each beat: the distance between the mean beat
    chroma of the ``width`` beats before it and of the ``width`` beats from it on, each with its level over
    the 12 classes removed (log power: loudness out, the shape kept), over the median size of a beat's
    shape (a relative change: 0 for a click track, about 1 where the chord changes). NaN where a window
    does not fit (the first ``width`` beats and the last ``width - 1``).

    Parameters
    ----------
    chroma : np.ndarray [shape=(12, n_frames)], e.g. :attr:`.onsets.OnsetBands.chroma`
    beat_frames : array_like of int [shape=(n_beats,)], increasing
    width : int >= 1, beats in each window
    csum : np.ndarray, optional, :func:`chroma_cumsum` of ``chroma`` (then ``chroma`` may be None)
    """
    s = beat_chroma(chroma, beat_frames, csum=csum)
    n = s.shape[0]
    out = np.full(n, np.nan)
    if n < 2 * width:
        return out
    s = s - s.mean(axis=1, keepdims=True)  # log power: the level of the whole chroma (loudness) out
    size = float(np.median(np.linalg.norm(s, axis=1)))
    if size <= 0:
        return np.where(np.isnan(out), out, 0.0)
    csum = np.concatenate([np.zeros((1, s.shape[1])), np.cumsum(s, axis=0)])
    i = np.arange(width, n - width + 1)
    before = (csum[i] - csum[i - width]) / width
    after = (csum[i + width] - csum[i]) / width
    out[i] = np.linalg.norm(after - before, axis=1) / size
    return out

def fold_chroma(chroma: np.ndarray, logp: np.ndarray, weights: np.ndarray, t0: int) -> None:
    """Add the rows of ``logp`` (frames t0, t0 + 1, ...), summed by groups of :data:`CHROMA_STEP` frames and folded
    by ``weights``, to the columns ``t // CHROMA_STEP`` of ``chroma`` (a sum of frames, not a sample: a short
    sound counts wherever it falls between the sampled frames)."""
    n = logp.shape[0]
    if CHROMA_STEP == 1:
        chroma[:, t0:t0 + n] += _small_products(logp, weights).T
        return
    head = min((-t0) % CHROMA_STEP, n)  # rows before the first whole group: the end of the previous column
    if head:
        chroma[:, t0 // CHROMA_STEP] += logp[:head].sum(axis=0) @ weights
    m = (n - head) // CHROMA_STEP
    c0 = -(-t0 // CHROMA_STEP)
    if m:
        groups = logp[head:head + m * CHROMA_STEP].reshape(m, CHROMA_STEP, -1).sum(axis=1)
        chroma[:, c0:c0 + m] += _small_products(groups, weights).T
    if head + m * CHROMA_STEP < n:
        chroma[:, c0 + m] += logp[head + m * CHROMA_STEP:].sum(axis=0) @ weights


def _small_products(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` (float32) in slices of rows small enough that OpenBLAS computes each on the calling thread
    (it hands a product of more than :data:`BLAS_ONE_THREAD_MNK` multiply-adds to its threads). The chroma's
    products are thin (12 columns): on two busy cores the threads' start and spin cost more CPU than the
    product (measured: ``track_beats`` on 3 min of music 0.49 s CPU with the threads, 0.22 s without)."""
    m, k = a.shape
    n = b.shape[1]
    out = np.empty((m, n), np.result_type(a, b))
    rows = max(1, BLAS_ONE_THREAD_MNK // max(k * n, 1))
    for i in range(0, m, rows):
        np.matmul(a[i:i + rows], b, out=out[i:i + rows])
    return out

"""Globally optimal beat placement by dynamic programming (Ellis 2007, "Beat tracking by dynamic
programming", J. New Music Research 36(1)), on our own onset component D(t).

Given the interval P from eq. (4), the best beat sequence maximises

    C = sum_i L(b_i) - tightness * sum_i log(Δ_i / P)^2,      Δ_i = b_i - b_{i-1}

over all sequences, with ``L`` the D(t) normalised by its standard deviation and lightly smoothed
(Gaussian, sigma P / 32 frames). The recursion ``C*(t) = L(t) + max_Δ [C*(t - Δ) - tightness
log(Δ / P)^2]`` for ``P / 2 <= Δ <= 2 P`` is evaluated in blocks of ``P / 2`` frames at once (every
predecessor of a block lies before it), so it costs a few numpy operations per half interval. The
last beat is the last local maximum of C* above half the median of its local maxima; leading and
trailing beats whose L is at most half the RMS of L on the beats are dropped (silence, an intro
without a pulse), and a beat moves one frame later where the raw D is higher there. Unlike the §2.4 walk, no early
decision is ever kept: a wrong phase in the
first bars is repaired by the evidence of the whole piece.

The P the tracker gives the programme is not taken as final: it is re-read as the period of the beats found
(their least-squares slope) and the programme re-run until the two agree (:func:`settle_interval`): on soft
classical excerpts the autocorrelation's peak sits 2.5-5 % fast and the beats held to it drift off the music's.
"""

from __future__ import annotations

import numpy as np
import scipy.ndimage
import scipy.signal

from .beat_steps import robust_phase, walk

#: Weight of the interval-deviation penalty (librosa's default ``tightness``).
TIGHTNESS = 100.0
#: Gaussian smoothing of D as a fraction of the interval (sigma = P / 32).
SMOOTH_FRACTION = 1.0 / 32.0
#: Leading and trailing beats with L at most this fraction of the beats' RMS of L are dropped.
TRIM_FRACTION = 0.5
#: The interval settles (:func:`settle_interval`) when the beats' period moves it by less than this fraction ...
SETTLE_TOL = 0.005
#: ... after at most this many re-runs of the programme, and never beyond this fraction of the first interval.
SETTLE_RUNS = 4
SETTLE_BOUND = 0.1
#: Fewest programme beats to read a period from.
SETTLE_MIN_BEATS = 8


def local_score(d: np.ndarray, interval: float) -> np.ndarray:
    """L(t): D normalised by its standard deviation, Gaussian-smoothed with sigma ``interval / 32`` frames."""
    sd = float(np.std(d))
    x = d / sd if sd > 0 else np.asarray(d, dtype=float)
    return scipy.ndimage.gaussian_filter1d(x.astype(np.float64), max(interval * SMOOTH_FRACTION, 0.5),
                                           mode="constant")


def dp_beats(d: np.ndarray, interval: float, *, tightness: float = TIGHTNESS, trim: bool = True) -> np.ndarray:
    """Beat frames (increasing ints) of the best-scoring sequence (see the module docstring).

    Parameters
    ----------
    d : np.ndarray [shape=(n_frames,)], onset component (>= 0)
    interval : float, beat interval (frames), > 1
    tightness : float, weight of the interval-deviation penalty
    trim : bool, drop weak leading and trailing beats

    Returns
    -------
    np.ndarray [shape=(n_beats,), dtype=int]
    """
    score = local_score(d, interval)
    n = score.size
    lo, hi = max(int(round(interval / 2)), 1), max(int(round(2 * interval)), 2)
    taus = np.arange(lo, hi + 1)
    txwt = -tightness * np.log(taus / interval) ** 2
    # cum[hi:] is C*, cum[:hi] = -inf pads the predecessors before frame 0; a block of lo frames from t0 reads
    # its predecessors t - tau (lo <= tau <= hi) in the hi frames before t0. pred[t, i] is cum at t - taus[i]
    # (a strided view of cum, so it sees each block's values as they are written)
    cum = np.full(n + hi, -np.inf)
    back = np.full(n, -1, dtype=np.int64)
    cum[hi:hi + lo] = score[:lo]
    pred = np.lib.stride_tricks.sliding_window_view(cum, hi - lo + 1)[:, ::-1]
    rows = np.arange(lo)
    for t0 in range(lo, n, lo):
        m = min(lo, n - t0)
        cand = pred[t0:t0 + m] + txwt
        j = np.argmax(cand, axis=1)
        best = cand[rows[:m], j]
        if t0 >= hi:  # every predecessor is a frame of the piece: all finite
            cum[hi + t0:hi + t0 + m] = score[t0:t0 + m] + best
            back[t0:t0 + m] = t0 + rows[:m] - taus[j]
            continue
        ok = np.isfinite(best)
        cum[hi + t0:hi + t0 + m] = score[t0:t0 + m] + np.where(ok, best, 0.0)
        back[t0:t0 + m] = np.where(ok, t0 + rows[:m] - taus[j], -1)
    cum = cum[hi:]
    peaks, _ = scipy.signal.find_peaks(cum)
    if peaks.size == 0:
        return np.zeros(0, dtype=int)
    good = peaks[cum[peaks] >= 0.5 * np.median(cum[peaks])]
    beats = [int(good[-1])]
    while back[beats[-1]] >= 0:
        beats.append(int(back[beats[-1]]))
    frames = np.array(beats[::-1], dtype=int)
    frames = _snap(np.asarray(d, dtype=float), frames)
    if trim and frames.size:
        thresh = TRIM_FRACTION * np.sqrt(np.mean(score[frames] ** 2))
        strong = np.flatnonzero(score[frames] > thresh)
        frames = frames[strong[0]:strong[-1] + 1] if strong.size else frames[:0]
    return frames


def beats_period(frames: np.ndarray) -> float:
    """The least-squares period (frames) of beats ``frames``: the slope of beat time against beat number."""
    k = np.arange(frames.size, dtype=float)
    f = np.asarray(frames, dtype=float)
    kc = k - k.mean()
    return float(np.dot(kc, f - f.mean()) / np.dot(kc, kc))


def settle_interval(d: np.ndarray, interval: float) -> tuple[float, np.ndarray]:
    """``(interval, beats)``: the programme's beats (:func:`dp_beats`) at an interval that is their own period
    (:func:`beats_period`).

    The interval from the autocorrelation is the lag of its peak, which a piece's tempo changes pull off the
    period of the beats themselves (measured 2.5-5 % fast on soft classical excerpts); the programme, held to
    that interval by the tightness, then places beats that drift off the music's. So the interval is re-read as
    the period of the beats found and the programme re-run, until the period moves by less than
    :data:`SETTLE_TOL` (at most :data:`SETTLE_RUNS` re-runs); a period more than :data:`SETTLE_BOUND` off the
    first interval is not followed (the tempo level is the autocorrelation's and the grid decision's)."""
    beats = dp_beats(d, interval)
    first = interval
    for _ in range(SETTLE_RUNS):
        if beats.size < SETTLE_MIN_BEATS:
            break
        period = beats_period(beats)
        if abs(period / first - 1.0) >= SETTLE_BOUND or abs(period / interval - 1.0) < SETTLE_TOL:
            break
        interval = period
        beats = dp_beats(d, interval)
    return interval, beats


def _snap(d: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """Each beat moved one frame later when the raw ``d`` is higher there: the smoothing of L puts a
    sharp onset's peak a frame early (measured: -8 ms on clicks). A wider snap to raw maxima costs
    F on soft onsets (annotated waltz: 0.961 -> 0.935, ±1 frame), so it is one frame, forward only."""
    if frames.size == 0:
        return frames
    nxt = np.minimum(frames + 1, d.size - 1)
    return np.where(d[nxt] > d[frames], nxt, frames)


def dp_path(dt: np.ndarray, interval: float, half: int, floor: float, first: int, last: int, core=None):
    """Beats of the dynamic programme (:func:`dp_beats`; ``core``: its beats at ``interval`` when already known) on
    ``dt``, extended by the §2.4 walk before its first and after its last beat, then weak leading/trailing beats
    trimmed. Returns ``(start, frames, n_back, coasted)``."""
    core = dp_beats(dt, interval) if core is None else core
    if core.size == 0:
        return robust_phase(dt, interval, half, floor, first, last)
    bwd, c_bwd = walk(dt, int(core[0]), -1, interval, half, floor, first, last)
    fwd, c_fwd = walk(dt, int(core[-1]), +1, interval, half, floor, first, last)
    frames = np.array(bwd[::-1] + core.tolist() + fwd, dtype=int)
    frames = frames[(frames >= 0) & (frames < dt.size)]
    score = local_score(dt, interval)
    thresh = TRIM_FRACTION * np.sqrt(np.mean(score[frames] ** 2))
    strong = np.flatnonzero(score[frames] > thresh)
    lo, hi = (int(strong[0]), int(strong[-1]) + 1) if strong.size else (0, frames.size)
    n_back = max(len([f for f in bwd if 0 <= f < dt.size]) - lo, 0)
    kept = frames[lo:hi]
    peak = scipy.ndimage.maximum_filter1d(dt, 2 * half + 1, mode="constant")
    bridged = int(np.count_nonzero(peak[core] < floor))  # programme beats with no onset near them (a pause)
    return int(kept[min(n_back, kept.size - 1)]), kept.tolist(), n_back, c_bwd + c_fwd + bridged

"""The steps of the beat tracker (paper §2), on an onset component D(t) already computed:
the interval by autocorrelation (eq. 4), the start by pulse cross-correlation (eq. 5) and
the local-maximum tracking (§2.4), as printed (``"paper"``) and with the measured
improvements of ``"robust"`` (see :mod:`dance_keypose.core.beats`).

Frames are onset frames (``onset_fps``); nothing here knows about samples or rates.
"""

from __future__ import annotations

import numpy as np
import scipy.fft
import scipy.signal

#: Robust: log-normal tempo prior, centre (BPM) and width (octaves); a hint narrows it to HINT_STD.
PRIOR_CENTER_BPM = 120.0
PRIOR_STD_OCTAVES = 0.7
HINT_STD_OCTAVES = 0.3
#: Robust: Gaussian smoothing (frames, sigma) of D before the autocorrelation.
TEMPO_SMOOTH_FRAMES = 2.0
#: Robust: R_DP is taken over PHASE_INTERVALS intervals in PHASE_SEGMENTS places (start, ..., end).
PHASE_INTERVALS = 8
PHASE_SEGMENTS = 3
#: Robust: number of phase candidates per place tracked in full.
N_PHASE_CANDIDATES = 3
#: Robust: a window whose maximum is below this fraction of the piece's level holds no onset (coast).
ONSET_FLOOR_FRACTION = 0.05
#: Robust: the music is "on" where D exceeds this fraction of its level (start / end of tracking).
ACTIVE_FRACTION = 0.05
#: Robust: weight of each new measured interval in the running interval, and its allowed swing.
INTERVAL_ADAPT = 0.1
INTERVAL_SWING = 0.05
#: Robust: width of the preference for the predicted time, in window half-widths.
PREDICTION_WIDTH = 0.7


# ----------------------------------------------------------------------------- eq. (4)

def autocorrelation(d: np.ndarray, max_lag: int) -> np.ndarray:
    """R_DD(tau) = 1/T sum_t D(t) D(t + tau) for tau = 0 .. max_lag (eq. 4), by FFT."""
    n = d.size
    n_fft = scipy.fft.next_fast_len(n + max_lag + 1, real=True)
    spec = scipy.fft.rfft(d.astype(np.float64), n_fft)
    r = scipy.fft.irfft(spec.real ** 2 + spec.imag ** 2, n_fft)[:max_lag + 1]
    return r / n


def _parabolic(y: np.ndarray, i: int) -> float:
    """Sub-sample position of the peak of ``y`` at ``i`` (parabola through i-1, i, i+1)."""
    if 0 < i < y.size - 1:
        a, b, c = y[i - 1], y[i], y[i + 1]
        den = a - 2 * b + c
        if den < 0:
            return i + float(np.clip(0.5 * (a - c) / den, -0.5, 0.5))
    return float(i)


def interval_paper(d: np.ndarray, lag_lo: int, lag_hi: int) -> float:
    """Eq. (4) as printed: the highest peak of R_DD inside the lag range (integer frames)."""
    r = autocorrelation(d, lag_hi + 1)
    peaks, _ = scipy.signal.find_peaks(r[:lag_hi + 2])
    peaks = peaks[(peaks >= lag_lo) & (peaks <= lag_hi)]
    if peaks.size == 0:
        return float(lag_lo + np.argmax(r[lag_lo:lag_hi + 1]))
    return float(peaks[np.argmax(r[peaks])])


def _prior(lags: np.ndarray, fps: float, center_bpm: float, std_oct: float) -> np.ndarray:
    bpm = 60.0 * fps / np.maximum(lags, 1e-9)
    return np.exp(-0.5 * (np.log2(bpm / center_bpm) / std_oct) ** 2)


def interval_robust(d: np.ndarray, lag_lo: int, lag_hi: int, fps: float,
                     hint_bpm: float | None) -> float:
    """Eq. (4) with a mean-removed, unbiased R_DD weighted by a log-normal tempo prior (octave choice)."""
    n = d.size
    dc = d - d.mean()
    r = autocorrelation(dc, lag_hi + 1) * n
    r /= (n - np.arange(r.size))  # unbiased: each lag averages its own overlap
    center, std = (hint_bpm, HINT_STD_OCTAVES) if hint_bpm else (PRIOR_CENTER_BPM, PRIOR_STD_OCTAVES)
    peaks, _ = scipy.signal.find_peaks(r[:lag_hi + 2])
    peaks = peaks[(peaks >= lag_lo) & (peaks <= lag_hi) & (r[np.minimum(peaks, r.size - 1)] > 0)]
    if peaks.size == 0:
        return float(lag_lo + np.argmax(r[lag_lo:lag_hi + 1]))
    score = r[peaks] * _prior(peaks.astype(float), fps, center, std)
    best = int(peaks[np.argmax(score)])
    return _parabolic(r, best)


# ----------------------------------------------------------------------------- eq. (5)

def pulse_correlation(d: np.ndarray, interval: float, *, start: int = 0, stop: int | None = None) -> np.ndarray:
    """R_DP(phi) for phi = 0 .. ceil(interval)-1 (eq. 5): mean of D at ``start + phi + k * interval``.

    The paper's P(t) is a pulse train of period ``interval``; a phase ``phi``
    scores the D(t) its pulses fall on. Returned as a function of the first
    pulse's offset from ``start`` (frames).
    """
    stop = d.size if stop is None else min(stop, d.size)
    n_phase = max(int(np.ceil(interval)), 1)
    k = np.arange(int(np.ceil((stop - start) / interval)) + 1)
    pos = start + np.arange(n_phase)[:, None] + np.round(k * interval).astype(int)[None, :]
    valid = pos < stop
    vals = np.where(valid, d[np.minimum(pos, d.size - 1)], 0.0)
    return vals.sum(axis=1) / max(d.size, 1)


# ----------------------------------------------------------------------------- §2.4

def track_paper(d: np.ndarray, start: int, interval: float, half: int) -> list[int]:
    """§2.4 as printed: each next beat is the local maximum of D around previous + interval."""
    beats = [start]
    n = d.size
    while True:
        pred = int(round(beats[-1] + interval))
        if pred >= n:
            break
        lo, hi = max(pred - half, beats[-1] + 1), min(pred + half + 1, n)
        win = d[lo:hi]
        beats.append(lo + int(np.argmax(win)) if win.size and win.max() > 0 else pred)
    return beats


def walk(d: np.ndarray, t0: int, direction: int, interval: float, half: int, floor: float,
          first: int, last: int) -> tuple[list[int], int]:
    """§2.4 from beat frame ``t0``, forward (``direction=+1``) to the music's end or backward (-1)
    to its start: each next beat is the maximum of D, mildly weighted towards the predicted time,
    inside ``predicted +- half``; a window with no onset (max below ``floor``) keeps the predicted
    time (coasting over a pause). Returns the beats in walking order and how many were coasted."""
    n = d.size
    offsets = np.arange(-half, half + 1)
    pref = np.exp(-0.5 * (offsets / (PREDICTION_WIDTH * max(half, 1))) ** 2)
    out, t, ival, coasted = [], float(t0), interval, 0
    while True:
        pred = t + direction * ival
        p = int(round(pred))
        if (direction > 0 and p > last + half) or (direction < 0 and p < first - half) or not 0 <= p < n:
            break
        lo, hi = max(p - half, 0), min(p + half + 1, n)
        win = d[lo:hi]
        if hi <= lo or win.max() < floor:
            new, coasted = pred, coasted + 1
        else:
            new = float(lo + int(np.argmax(win * pref[lo - p + half:hi - p + half])))
            step = abs(new - t)
            ival = (1 - INTERVAL_ADAPT) * ival + INTERVAL_ADAPT * step  # clipped to +- INTERVAL_SWING
            ival = min(max(ival, (1 - INTERVAL_SWING) * interval), (1 + INTERVAL_SWING) * interval)
        if direction * (new - t) < 0.5 * ival:  # never fold back onto the previous beat
            new = pred
        out.append(int(round(new)))
        t = new
    return out, coasted


def track_robust(d: np.ndarray, start: int, interval: float, half: int, floor: float,
                  first: int, last: int) -> tuple[list[int], int, int]:
    """§2.4 forward from the beat start ``start`` to the music's end, then backward from it to
    the music's start for beats the start missed.

    Returns the beat frames (increasing), how many of them come from the backward
    tracking (they precede ``start``) and how many were coasted.
    """
    fwd, c_fwd = walk(d, start, +1, interval, half, floor, first, last)
    bwd, c_bwd = walk(d, start, -1, interval, half, floor, first, last)
    return bwd[::-1] + [start] + fwd, len(bwd), c_fwd + c_bwd


def active_range(d: np.ndarray, level: float) -> tuple[int, int]:
    on = np.flatnonzero(d >= ACTIVE_FRACTION * level)
    return (int(on[0]), int(on[-1])) if on.size else (0, d.size - 1)


def robust_phase(dt: np.ndarray, interval: float, half: int, floor: float,
                  first: int, last: int) -> tuple[int, list[int], int, int]:
    """Beat start (eq. 5) and the tracked path (§2.4) with the best score.

    Phase candidates come from R_DP over a few bars at the start, middle and end of
    the music. A candidate from the first bars is a beat start as eq. (5) defines it;
    one found later is carried back to the music's start along the beats (tracking
    backwards, so tempo drift is followed), and the earliest beat reached is its
    beat start. Each beat start is tracked forward to the end and backward for beats
    it missed; the path with the highest mean D wins.

    Returns ``(start, frames, n_before_start, coasted)``.
    """
    seg = int(PHASE_INTERVALS * interval) + 1
    smooth = gaussian_smooth(dt, max(half / 3.0, 1.0))
    span = max(last - first - seg, 0)
    starts = sorted({first + int(round(j * span / max(PHASE_SEGMENTS - 1, 1))) for j in range(PHASE_SEGMENTS)})
    best, tracked = None, {}
    for s0 in starts:
        r = pulse_correlation(smooth, interval, start=s0, stop=min(s0 + seg, dt.size))
        circ = np.concatenate([r[-1:], r, r[:1]])
        peaks = scipy.signal.find_peaks(circ)[0] - 1
        peaks = peaks[(peaks >= 0) & (peaks < r.size)]
        if peaks.size == 0:
            peaks = np.array([int(np.argmax(r))])
        for phi in peaks[np.argsort(r[peaks])[::-1][:N_PHASE_CANDIDATES]]:
            anchor = s0 + int(phi)
            lo, hi = max(anchor - half, 0), min(anchor + half + 1, dt.size)
            start = lo + int(np.argmax(dt[lo:hi]))  # snap the phase onto its onset
            if s0 != first:  # carry a later phase back to the music's start
                back, _ = walk(dt, start, -1, interval, half, floor, first, last)
                start = back[-1] if back else start
            if start not in tracked:  # phases that meet at one start share one path
                path, n_back, coasted = track_robust(dt, start, interval, half, floor, first, last)
                tracked[start] = (float(dt[path].mean()), start, path, n_back, coasted)
            if best is None or tracked[start][0] > best[0]:
                best = tracked[start]
    return best[1], best[2], best[3], best[4]


def gaussian_smooth(d: np.ndarray, sigma: float) -> np.ndarray:
    radius = int(np.ceil(3 * sigma))
    k = np.exp(-0.5 * (np.arange(-radius, radius + 1) / sigma) ** 2)
    return np.convolve(d, k / k.sum(), mode="same")

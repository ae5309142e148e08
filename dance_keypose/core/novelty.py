"""Where the movement changes: novelty curves of a beat-synchronous self-similarity matrix.

Two kinds of change, both measured at every beat ``b`` (a boundary at ``b``: a move starts there):

- :func:`foote_novelty` (Foote 2000, "Automatic audio segmentation using a measure of audio
  novelty"): a checkerboard kernel on the diagonal finds where a *homogeneous* stretch (a move that
  repeats a short cycle, a step on the spot) gives way to another;
- :func:`structure_novelty` (Serrà, Müller, Grosche & Arcos 2014, "Unsupervised music structure
  annotation by time series structure features and segment similarity"): which earlier and later
  beats each beat recurs at (its nearest neighbours, in time-lag form) is constant along a figure
  danced before or after, whatever its steps, and changes where the next figure starts -- the
  change a figure of distinct steps (a ballroom figure, no inner repeat) makes, which leaves no
  block on the diagonal for Foote's kernel.

:func:`robust_z` puts a curve in robust z-units, :func:`sample_track` samples a track at times.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d


def robust_z(x: np.ndarray) -> np.ndarray:
    """``(x - median) / (1.4826 MAD)``; zeros when ``x`` does not vary."""
    med = np.median(x)
    mad = 1.4826 * np.median(np.abs(x - med))
    if not np.isfinite(mad) or mad < 1e-12:
        sd = np.std(x)
        return np.zeros_like(x) if sd < 1e-12 else (x - med) / sd
    return (x - med) / mad


def sample_track(track: np.ndarray, times_s: np.ndarray, rate_hz: float) -> np.ndarray:
    """Linear interpolation of ``track`` ``(T, k)`` (sample ``i`` at ``i / rate_hz``) at ``times_s``."""
    x = np.clip(np.asarray(times_s, dtype=float).ravel() * rate_hz, 0, track.shape[0] - 1)
    i0 = np.minimum(np.floor(x).astype(int), track.shape[0] - 2)
    w = (x - i0)[:, None]
    out = track[i0] * (1 - w) + track[i0 + 1] * w
    return out.reshape(np.shape(times_s) + track.shape[1:])


def foote_novelty(ssm: np.ndarray, half_width: int) -> np.ndarray:
    """Foote's checkerboard novelty at every position of a self-similarity matrix.

    The novelty at ``b`` compares the ``half_width`` beats before ``b`` with the ``half_width``
    beats from ``b`` on: Gaussian-weighted mean similarity within the past and within the future,
    minus twice the mean across. Entries past the matrix's edges are left out (weights
    renormalised); with no past or no future it is 0.

    Parameters
    ----------
    ssm : np.ndarray [shape=(n, n)], similarities
    half_width : int >= 1, beats

    Returns
    -------
    np.ndarray [shape=(n,)]
    """
    n = ssm.shape[0]
    offsets = np.arange(-half_width, half_width)
    g = np.exp(-0.5 * ((offsets + 0.5) / max(half_width / 2.0, 0.5)) ** 2)
    past = offsets < 0
    idx = np.arange(n)[:, None] + offsets[None, :]  # (n, 2h): the beats around each beat
    ok = (idx >= 0) & (idx < n)
    safe = np.clip(idx, 0, n - 1)
    blocks = ssm[safe[:, :, None], safe[:, None, :]]  # (n, 2h, 2h)
    wp = np.where(ok & past[None, :], g[None, :], 0.0)  # weights of the past, 0 past the edges
    wf = np.where(ok & ~past[None, :], g[None, :], 0.0)
    sp, sf = wp.sum(axis=1), wf.sum(axis=1)
    has = (sp > 0) & (sf > 0)
    sp, sf = np.where(has, sp, 1.0), np.where(has, sf, 1.0)
    within_p = np.einsum("bi,bij,bj->b", wp, blocks, wp) / sp ** 2
    within_f = np.einsum("bi,bij,bj->b", wf, blocks, wf) / sf ** 2
    across = np.einsum("bi,bij,bj->b", wp, blocks, wf) / (sp * sf)
    return np.where(has, within_p + within_f - 2.0 * across, 0.0)


def recurrence(ssm: np.ndarray, neighbours: int, *, exclude: int = 1) -> np.ndarray:
    """Mutual nearest neighbours: ``R[i, j]`` when ``j`` is among the ``neighbours`` most similar
    beats of ``i`` and ``i`` among those of ``j``, beats closer than ``exclude + 1`` in time left out
    (a beat is trivially like its neighbours in time). Boolean ``(n, n)``, symmetric."""
    n = ssm.shape[0]
    s = np.array(ssm, dtype=float)
    near = np.abs(np.arange(n)[:, None] - np.arange(n)[None, :]) <= exclude
    s[near] = -np.inf
    k = int(np.clip(neighbours, 1, max(n - 2 * exclude - 1, 1)))
    thr = -np.sort(-s, axis=1)[:, k - 1]
    r = (s >= thr[:, None]) & np.isfinite(s)
    return r & r.T


def structure_novelty(ssm: np.ndarray, *, neighbours: int, half_width: int, min_lag: int = 0) -> np.ndarray:
    """Serrà et al.'s structure-feature novelty at every beat (see the module docstring).

    The recurrence :func:`recurrence` in time-lag form, ``L[b, l] = R[b, b + l]`` (lags wrap
    round), smoothed a little along the lags (a step danced a little early still recurs), lags
    shorter than the two windows left out (a figure's own inner cycle, which the windows would
    see drift as they slide along it); the
    novelty at ``b`` is the squared distance between the mean rows of the ``half_width`` beats
    before ``b`` and of the ``half_width`` beats from ``b`` on, over the rows' mean squared norm
    (0..~2; 0 where neither side recurs). At the edges the windows are cut.

    Parameters
    ----------
    ssm : np.ndarray [shape=(n, n)], similarities
    neighbours : int >= 1, nearest neighbours per beat
    half_width : int >= 1, beats

    Returns
    -------
    np.ndarray [shape=(n,)]
    """
    n = ssm.shape[0]
    if n < 4:
        return np.zeros(n)
    r = recurrence(ssm, neighbours).astype(float)
    lag = r[np.arange(n)[:, None], (np.arange(n)[:, None] + np.arange(n)[None, :]) % n]
    lag = gaussian_filter1d(lag, 0.5, axis=1, mode="wrap")
    h = int(half_width)
    lags = np.arange(n)
    lag[:, np.minimum(lags, n - lags) < max(2 * h, int(min_lag))] = 0.0  # repeats inside a move: a cycle, not a change
    csum = np.concatenate([np.zeros((1, n)), np.cumsum(lag, axis=0)], axis=0)  # csum[b] = rows 0 .. b - 1
    b = np.arange(n)
    hi, lo = np.minimum(b + h, n), np.maximum(b - h, 0)
    future = (csum[hi] - csum[b]) / np.maximum(hi - b, 1)[:, None]  # rows b .. b + h - 1
    past = (csum[b] - csum[lo]) / np.maximum(b - lo, 1)[:, None]  # rows b - h .. b - 1
    out = ((future - past) ** 2).sum(axis=1)
    out[:1] = 0.0
    return out


__all__ = ["robust_z", "sample_track", "foote_novelty", "recurrence", "structure_novelty"]

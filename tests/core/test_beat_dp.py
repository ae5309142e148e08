"""The dynamic programme of core/beat_dp.py against the recursion written out frame by frame (Ellis 2007)."""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core.beat_dp import TIGHTNESS, dp_beats, local_score


def _reference(d: np.ndarray, interval: float) -> np.ndarray:
    """C*(t) = L(t) + max over lo <= tau <= hi of C*(t - tau) - tightness log(tau / P)^2, one frame at a time;
    the last beat, the back-trace, the one-frame snap and the trimming as the module docstring says."""
    score = local_score(d, interval)
    n = score.size
    lo, hi = max(int(round(interval / 2)), 1), max(int(round(2 * interval)), 2)
    cum, back = score.copy(), np.full(n, -1)
    for t in range(lo, n):
        best, arg = -np.inf, -1
        for tau in range(lo, hi + 1):
            if t - tau >= 0:
                v = cum[t - tau] - TIGHTNESS * np.log(tau / interval) ** 2
                if v > best:
                    best, arg = v, t - tau
        if arg >= 0:
            cum[t], back[t] = score[t] + best, arg
    peaks = np.flatnonzero((cum[1:-1] > cum[:-2]) & (cum[1:-1] > cum[2:])) + 1  # strict local maxima
    good = peaks[cum[peaks] >= 0.5 * np.median(cum[peaks])]
    beats = [int(good[-1])]
    while back[beats[-1]] >= 0:
        beats.append(int(back[beats[-1]]))
    f = np.array(beats[::-1])
    f = np.where(d[np.minimum(f + 1, n - 1)] > d[f], np.minimum(f + 1, n - 1), f)
    s = score[f]
    strong = np.flatnonzero(s > 0.5 * np.sqrt(np.mean(s ** 2)))
    return f[strong[0]:strong[-1] + 1]


@pytest.mark.parametrize("seed", range(8))
def test_the_blocked_programme_is_the_recursion(seed):
    rng = np.random.default_rng(seed)
    n, interval = int(rng.integers(200, 1500)), float(rng.uniform(4.0, 60.0))
    d = rng.random(n) ** 4
    d[np.arange(int(rng.integers(0, 5)), n, max(int(interval), 1))] += 1.0  # a pulse, not only noise
    np.testing.assert_array_equal(dp_beats(d, interval), _reference(d, interval))

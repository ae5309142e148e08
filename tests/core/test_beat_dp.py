"""The dynamic programme of core/beat_dp.py against the recursion written out frame by frame (Ellis 2007)."""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core.beat_dp import SETTLE_TOL, TIGHTNESS, beats_period, dp_beats, local_score, settle_interval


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


def _clicks(period: float, n: int = 3000, seed: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Onsets ``d`` of clicks every ``period`` frames (1-frame jitter) over a little noise, and the click frames."""
    rng = np.random.default_rng(seed)
    at = np.arange(40.0, n - 40, period)
    at = np.round(at + rng.normal(0.0, 1.0, at.size)).astype(int)
    d = 0.05 * rng.random(n)
    d[at] += 1.0
    return d, at


@pytest.mark.parametrize("start", [48.0, 52.0, 53.0])
def test_the_interval_settles_on_the_period_of_the_beats(start):
    # an interval 4-6 % off the music's (the autocorrelation's peak pulled by tempo changes) is re-read from
    # the beats the programme finds: the period of the clicks, and the beats on the clicks
    d, at = _clicks(50.0)
    interval, beats = settle_interval(d, start)
    assert interval == pytest.approx(50.0, rel=SETTLE_TOL)
    assert beats_period(beats) == pytest.approx(interval, rel=SETTLE_TOL)
    assert np.isin(beats, np.concatenate([at, at + 1])).mean() > 0.95


def test_an_interval_that_is_the_beats_period_is_kept_without_a_rerun():
    d, _ = _clicks(50.0)
    interval, beats = settle_interval(d, 50.0)
    assert interval == 50.0
    np.testing.assert_array_equal(beats, dp_beats(d, 50.0))


def test_the_period_is_the_least_squares_slope():
    assert beats_period(np.array([0, 10, 21, 30, 41])) == pytest.approx(np.polyfit(np.arange(5), [0, 10, 21, 30, 41],
                                                                                   1)[0])

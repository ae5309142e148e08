"""The maximum-likelihood weights of a mixture whose components are fixed: "on the beats", "on the half-beats"
and "anywhere" (:func:`.dancer_levels.channel_support`).

Each event i has the density ratios ``on[i]`` and ``half[i]`` of the two beat components to "anywhere" (the
uniform density); the mixture's ratio is ``1 + w_on (on - 1) + w_half (half - 1)``. Its weighted mean log,
``f(w) = sum_i p_i log(1 + w . x_i)``, is concave in the weights ``w``, so its maximum over the allowed weights
(a triangle: ``0 <= w_half <= w_on`` and ``w_on + w_half <= 1``, a beat at least as likely as a half-beat;
an interval ``0 <= w_on <= 1`` without the half-beats) is found exactly: by Newton's method inside, and on
each edge by a safeguarded Newton search of the one-dimensional restriction (concave too). A grid of weights
would cost a logarithm per event and grid point; this costs a few passes over the events.
"""

from __future__ import annotations

import numpy as np

#: Newton steps at most (each a pass over the events); the search stops when a step moves a weight less
#: than :data:`TOLERANCE`.
MAX_STEPS = 60
TOLERANCE = 1e-10


def _mean_log(p: np.ndarray, mix: np.ndarray) -> float:
    return float(p @ np.log(np.maximum(mix, 1e-300)))


def _line_max(p: np.ndarray, c: np.ndarray, y: np.ndarray, lo: float, hi: float) -> float:
    """The ``u`` in ``[lo, hi]`` that maximises ``sum p log(c + u y)`` (``c + u y > 0`` on the interval's
    inside): bisection on the derivative, with Newton steps where they stay inside the bracket."""

    def slope(u):
        with np.errstate(divide="ignore", over="ignore", invalid="ignore"):  # a ratio of 0 at an end: -inf
            z = y / np.maximum(c + u * y, 1e-300)
            g, h = float(p @ z), float(-(p @ (z * z)))
        return (g if np.isfinite(g) else -np.inf), h

    g_lo, _ = slope(lo)
    if g_lo <= 0:
        return lo
    g_hi, _ = slope(hi)
    if g_hi >= 0:
        return hi
    a, b, u = lo, hi, 0.5 * (lo + hi)
    for _ in range(MAX_STEPS):
        g, h = slope(u)
        if g > 0:
            a = u
        else:
            b = u
        nxt = u - g / h if h < 0 else 0.5 * (a + b)
        if not a < nxt < b:
            nxt = 0.5 * (a + b)
        if abs(nxt - u) < TOLERANCE:
            return nxt
        u = nxt
    return u


def _inside_fraction(w: np.ndarray, d: np.ndarray) -> float:
    """The largest ``t <= 1`` that keeps ``w + t d`` strictly inside the triangle (a margin of 5 %)."""
    t = 1.0
    for rate, room in ((-d[1], w[1]), (d[1] - d[0], w[0] - w[1]), (d[0] + d[1], 1.0 - w[0] - w[1])):
        if rate > 0:  # the constraint's room shrinks at ``rate`` per unit of t
            t = min(t, 0.95 * room / rate)
    return t


def _interior(p: np.ndarray, x1: np.ndarray, x2: np.ndarray) -> tuple[float, float]:
    """Damped Newton ascent of ``f`` from the triangle's inside, never leaving it: its stationary point when that
    is inside, else a point near the edge the maximum is on (found exactly by :func:`fit_shares`' edges)."""
    w = np.array([1.0 / 3.0, 1.0 / 6.0])
    f = _mean_log(p, 1.0 + w[0] * x1 + w[1] * x2)
    for _ in range(MAX_STEPS):
        r = 1.0 + w[0] * x1 + w[1] * x2
        q = p / r
        g = np.array([q @ x1, q @ x2])
        q2 = q / r
        h11, h12, h22 = -(q2 @ (x1 * x1)), -(q2 @ (x1 * x2)), -(q2 @ (x2 * x2))
        det = h11 * h22 - h12 * h12
        if not (h11 < 0 and det > 0):
            break
        d = -np.array([h22 * g[0] - h12 * g[1], h11 * g[1] - h12 * g[0]]) / det
        t = _inside_fraction(w, d)
        for _ in range(40):  # backtrack until f does not fall
            nxt = w + t * d
            f_nxt = _mean_log(p, 1.0 + nxt[0] * x1 + nxt[1] * x2)
            if f_nxt >= f:
                break
            t *= 0.5
        else:
            break
        moved = float(np.max(np.abs(nxt - w)))
        w, f = nxt, f_nxt
        if moved < TOLERANCE:
            break
    return float(w[0]), float(w[1])


def fit_shares(on: np.ndarray, half: np.ndarray | None, p: np.ndarray) -> tuple[float, float, float]:
    """``(w_on, w_half, f)``: the weights of the beats and the half-beats (``half`` None: 0) that maximise
    the mean log ratio ``f`` of the events (weights ``p``, summing to 1) and that maximum.

    Parameters
    ----------
    on, half : np.ndarray [shape=(n,)], >= 0, each event's density ratio of a component to "anywhere"
    p : np.ndarray [shape=(n,)], >= 0, summing to 1
    """
    x1 = np.asarray(on, float) - 1.0
    one = np.ones_like(x1)
    if half is None:
        w = _line_max(p, one, x1, 0.0, 1.0)
        return w, 0.0, _mean_log(p, 1.0 + w * x1)
    x2 = np.asarray(half, float) - 1.0
    cands = [(_line_max(p, one, x1, 0.0, 1.0), 0.0)]  # w_half = 0
    s = _line_max(p, one, x1 + x2, 0.0, 0.5)  # w_half = w_on
    cands.append((s, s))
    u = _line_max(p, 1.0 + x1, x2 - x1, 0.0, 0.5)  # w_on + w_half = 1
    cands.append((1.0 - u, u))
    cands.append(_interior(p, x1, x2))
    vals = [_mean_log(p, 1.0 + a * x1 + b * x2) for a, b in cands]
    best = int(np.argmax(vals))
    return cands[best][0], cands[best][1], vals[best]


__all__ = ["fit_shares"]

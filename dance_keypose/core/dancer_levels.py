"""One channel's events under a grid (issue 19): "each beat alike", and the level question (the grid, or its
half?) with an unknown preference for one parity of the beats.

:func:`channel_support` is the mixture of :mod:`.dancer_grid` (a share of the events within
:data:`EVENT_SIGMA_S` of the beats, each beat alike; for the feet a share on the half-beats too; the rest
anywhere), fitted exactly (:mod:`.mixture_fit`) and held to the likelihood-ratio test at :data:`FIT_ALPHA`.

A dancer on a grid need not mark all its beats alike: stops on every other beat (key poses on counts 1 and 3)
are a dance at this tempo as much as one at half of it, and two stops on one parity happen by chance half the
time. So, under a grid, the share ``q`` of its on-beat events that come on its even beats (the rest on its odd
beats) is the dancer's preference, unknown: ``q ~ Uniform(0, 1)``. Each event's on-beat density ratio
(:func:`channel_support`) is split by the parity of its nearest beat, ``on = on_even + on_odd``;
under ``q`` the on-beat component is ``q on_even / f + (1 - q) on_odd / (1 - f)`` (``f`` the even beats'
share of the grid's beats): ``q = f`` is "each beat alike", the grid's own fit; ``q = 1`` and ``q = 0`` are
the grid's two halves, each of their beats alike. The channel's likelihood at ``q`` is ``L(q) = exp(n_eff
f(q))``, ``f(q)`` its mean log ratio to "anywhere" at the shares of greatest likelihood
(:func:`.mixture_fit.fit_shares`), and its marginal is ``M = integral_0^1 L(q) dq`` (Gauss-Legendre,
:data:`NODES` nodes: exact for ``q ** k`` up to ``k = 2 NODES - 1``).

The level question between a grid and its half is a Bayes factor within this one family: the halved grid
(either of its two phases, a prior of 1/2 each) is ``q`` in {0, 1}, the grid is ``q`` unknown,
``B = (L(1) + L(0)) / 2 / M`` (:attr:`ParityFamily.half_odds`). ``k`` events all on one parity give
``B ~ (k + 1) / 2`` (two stops 1.5, forty 20.5) where the "each beat alike" mixture gave ``2 ** k``; events
on both parities rule the half out through its misses (``L(1)`` and ``L(0)`` explain the other parity's
events only as "anywhere"). As the odds grow with ``log k``, events counted twice (both hands at one stop)
add at most ``log10 2``. The same family read on the grid's double tells the grid's level from the double's:
the grid and the grid shifted by half a beat are the double's halves, so this evidence is the same for both,
and which of the two phases is right is a question apart (Vuong's closeness test,
:func:`.dancer_grid.closeness`: the two grids share no beat, so their per-event ratios differ only where one
explains an event the other misses).

The feet may land on the half-beats too (``half``): their halved grid keeps its own half-beats, which are the
grid's odd beats, so for them the halved grid is the family without the grid's half-beats, ``q`` unknown
(its even or odd half, and how it weighs its beats against its half-beats), and ``B = M_plain / M``:
steps on every beat are as well explained by it, steps on the grid's half-beats rule it out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.special
import scipy.stats

from .mixture_fit import fit_shares

#: Spread (s) of a body event around its beat: the dancer's timing and the event's own width.
EVENT_SIGMA_S = 0.05
#: Level of the likelihood-ratio test a channel's fit must pass against "anywhere" to speak (the fitted
#: shares' price: twice the total log-likelihood ratio above the chi-square quantile of this level; so
#: many jitter events of a dancer standing still that a smaller price lets chance fits through).
FIT_ALPHA = 0.001
#: The price per event times the effective number of events, by "with the half-beats" (two shares fitted, else one).
PRICE_PER_EVENT = {sub: float(scipy.stats.chi2.isf(FIT_ALPHA, 2 if sub else 1)) / 2.0 for sub in (False, True)}
#: Fewest events (effective number) for a channel to speak.
MIN_EVENTS = 4

#: Gauss-Legendre nodes of the integral over the dancer's preference ``q`` (on [0, 1]).
NODES = 24
_X, _W = np.polynomial.legendre.leggauss(NODES)
#: The nodes ``q`` and their weights (summing to 1: the uniform prior's).
Q_NODES, Q_WEIGHTS = 0.5 * (_X + 1.0), 0.5 * _W

__all__ = ["ParityFamily", "channel_support", "event_terms", "parity_family", "nearest_parity", "NODES",
           "EVENT_SIGMA_S", "FIT_ALPHA", "MIN_EVENTS", "PRICE_PER_EVENT"]


def _on_beat_density(t: np.ndarray, beats: np.ndarray) -> np.ndarray:
    """Density (1/s) of an event at ``t`` under "near one of ``beats``, each beat alike"."""
    k = np.clip(np.searchsorted(beats, t), 1, beats.size - 1)
    d = np.minimum(np.abs(t - beats[k - 1]), np.abs(t - beats[k]))
    return np.exp(-0.5 * (d / EVENT_SIGMA_S) ** 2) / (EVENT_SIGMA_S * np.sqrt(2 * np.pi) * beats.size)


def event_terms(t: np.ndarray, w: np.ndarray, beats: np.ndarray, span_s: tuple, *, subdivided: bool):
    """``(inside, on, half, p, n_eff)`` of one channel's events under ``beats``: the events inside ``span_s``,
    their density ratios to "anywhere" on the beats and on the half-beats (None unless ``subdivided``), their
    weights (summing to 1) and effective number; None when the grid or the events are too few."""
    lo, hi = span_s
    inside = (t >= lo) & (t <= hi)
    wi = w[inside]
    total = float(wi.sum())
    n_eff = total ** 2 / max(float(np.sum(wi ** 2)), 1e-12)
    if beats.size < 2 or n_eff < MIN_EVENTS:
        return None
    on = _on_beat_density(t[inside], beats) * (hi - lo)  # ratio to the uniform density 1 / length
    half = _on_beat_density(t[inside], 0.5 * (beats[1:] + beats[:-1])) * (hi - lo) if subdivided else None
    return inside, on, half, wi / total, n_eff


def channel_support(t: np.ndarray, w: np.ndarray, beats: np.ndarray, span_s: tuple,
                    *, subdivided: bool) -> tuple[float, float, np.ndarray]:
    """``(support, on-beat share, per-event log-likelihood ratios)`` of one channel's events ``t``
    (weights ``w``) under ``beats``.

    The support is the mean weighted log-likelihood ratio per event of the fitted mixture (on the
    beats, on the half-beats when ``subdivided``, anywhere) against "anywhere", minus the test's price,
    >= 0; the per-event ratios (0 outside ``span_s``) are those of the fit (all 0 without evidence).
    """
    per_event = np.zeros(t.size)
    terms = event_terms(t, w, beats, span_s, subdivided=subdivided)
    if terms is None:
        return 0.0, 0.0, per_event
    inside, on, half, p, n_eff = terms
    w_on, w_half, llr = fit_shares(on, half, p)  # the fit, exact
    support = llr - PRICE_PER_EVENT[subdivided] / n_eff
    if support <= 0:  # not significant against "anywhere": no evidence, and the null's ratios (0) for the tests
        return 0.0, 0.0, per_event
    mix = w_on * on + (0.0 if half is None else w_half * half) + (1.0 - w_on - w_half)
    per_event[inside] = np.log(np.maximum(mix, 1e-300))
    return support, float(w_on), per_event


@dataclass(frozen=True)
class ParityFamily:
    """One channel's events under a grid with an unknown preference for its even or odd beats.

    Attributes
    ----------
    log_even, log_odd : float
        Log-likelihood ratio (nats, against "anywhere") of the events under the grid's even half (``q = 1``)
        and its odd half (``q = 0``).
    log_marginal : float
        ``log M``: the log-likelihood ratio integrated over ``q ~ Uniform(0, 1)``.
    log_plain : float or None
        For a channel that may land on the half-beats: ``log M`` without them (the halved grid's model: its
        beats and its half-beats are the grid's two parities, weighted as ``q`` says); else None.
    speaks : bool
        Some member of the family explains the events better than "anywhere" by more than the price of its
        fitted shares (the likelihood-ratio test of :func:`channel_support`).
    """

    log_even: float
    log_odd: float
    log_marginal: float
    log_plain: float | None
    speaks: bool

    @property
    def half_odds(self) -> float:
        """log10 of the Bayes factor of the halved grid (either phase, 1/2 each) over the grid: > 0 when the
        events keep to one parity of its beats, < 0 when they come on both (for a channel that may land on the
        half-beats: < 0 when they come on the grid's half-beats, which the halved grid does not explain)."""
        coarse = np.logaddexp(self.log_even, self.log_odd) - np.log(2.0) if self.log_plain is None else self.log_plain
        return float((coarse - self.log_marginal) / np.log(10.0))

    @property
    def even_half(self) -> bool:
        """True when the even half explains the events at least as well as the odd half."""
        return self.log_even >= self.log_odd


def nearest_parity(t: np.ndarray, beats: np.ndarray, parity: np.ndarray) -> np.ndarray:
    """The parity (True: even) of the beat nearest each time ``t`` among ``beats`` (s, increasing, >= 2)."""
    k = np.clip(np.searchsorted(beats, t), 1, beats.size - 1)
    near = np.where(np.abs(t - beats[k - 1]) <= np.abs(beats[k] - t), k - 1, k)
    return parity[near]


def parity_family(on: np.ndarray, half: np.ndarray | None, p: np.ndarray, n_eff: float, even: np.ndarray,
                  even_share: float, price: float) -> ParityFamily | None:
    """The family of one channel's events (module docstring); None when the grid has beats of one parity only.

    Parameters
    ----------
    on : np.ndarray [shape=(n,)], each event's on-beat density ratio to "anywhere" (all the grid's beats alike)
    half : np.ndarray [shape=(n,)] or None, the same on the half-beats (a channel that may land on them)
    p : np.ndarray [shape=(n,)], the events' weights, summing to 1
    n_eff : float, their effective number
    even : np.ndarray [shape=(n,), dtype=bool], the parity of each event's nearest beat
    even_share : float, the even beats' share of the grid's beats
    price : float, the log-likelihood ratio (nats) a fit must pass to speak
    """
    if not 0.0 < even_share < 1.0:
        return None
    on_even = np.where(even, on, 0.0) / even_share
    on_odd = np.where(even, 0.0, on) / (1.0 - even_share)

    def log_l(q: float, halves) -> float:
        return n_eff * fit_shares(q * on_even + (1.0 - q) * on_odd, halves, p)[2]

    nodes = np.array([log_l(float(q), half) for q in Q_NODES])
    log_even, log_odd = log_l(1.0, half), log_l(0.0, half)
    plain = None if half is None else float(scipy.special.logsumexp([log_l(float(q), None) for q in Q_NODES],
                                                                     b=Q_WEIGHTS))
    return ParityFamily(log_even, log_odd, float(scipy.special.logsumexp(nodes, b=Q_WEIGHTS)), plain,
                        bool(max(nodes.max(), log_even, log_odd) > price))


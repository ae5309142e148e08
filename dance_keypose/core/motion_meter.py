"""The bar of a dance from its motion: moves start on bar lines, so the novelty's peaks keep a phase.

When the music's meter is unknown (or the tracker is unsure of it), the dance itself says where
its bars are: a move starts on a bar line ("one") and lasts whole bars, so the peaks of the
motion's Foote novelty (:func:`.moves.foote_novelty`) fall on the beats of one phase modulo the
bar length. :func:`estimate_motion_meter` weighs every local maximum of the novelty by its
positive height and, for each bar length ``m`` of ``meters`` and phase ``p < m``, measures the
share ``F(m, p)`` of that weight on the beats ``p, p + m, p + 2m, ...``. The bar is the
``(m, p)`` of the largest concentration ``m F(m, p)`` (1 for peaks spread evenly over the
phases, ``m`` when every peak is on one phase), except that a bar holding less than
:data:`NEST_SHARE` of the weight of the shorter bar it is made of (``F(m, p) < NEST_SHARE *
F(d, p mod d)``, ``d`` dividing ``m``: moves starting on every second bar of 2, by chance more
often on one of the two) gives way to that shorter bar; its confidence is
``(F - F0) / (1 - F0)``, 0..1, where ``F0`` is the mean best share of bars of length ``m`` when
the gaps between the peaks are shuffled (seeded): peaks are never on adjacent beats, so their
spacing alone puts more than ``1/m`` on one phase, and only the share above that says the peaks
keep a phase.

:func:`choose_bars` combines this with the music's counts: the music's meter is kept unless its
confidence is below the motion's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import find_peaks

from .meter import counts_from_downbeat

#: Bar lengths (beats) the motion's bar is looked for among (those of :mod:`.meter`).
MOTION_METERS = (2, 3, 4)
#: Share of a shorter bar's weight a bar of a multiple length must hold on its phase to be chosen.
NEST_SHARE = 0.75
#: Shuffles of the gaps between the novelty's peaks that calibrate the confidence.
N_NULL = 200


@dataclass(frozen=True)
class BarEstimate:
    """Where the bars are, and how sure.

    Attributes
    ----------
    beat_in_bar : np.ndarray [shape=(n,), int] or None, 1 = downbeat; None when no bar is known
    meter : int or None, beats per bar
    confidence : float, 0..1
    source : str, ``"music"`` (the counts given), ``"motion"`` (:func:`estimate_motion_meter`) or ``"none"``
    """

    beat_in_bar: np.ndarray | None
    meter: int | None
    confidence: float
    source: str


def _best_bar(w: np.ndarray, meters: tuple) -> tuple[int, int, float]:
    """``(m, p, F(m, p))`` of the chosen bar of the peak weights ``w`` (see the module docstring)."""
    total = float(w.sum())
    share = {(m, p): float(w[p::m].sum()) / total for m in sorted(meters) for p in range(m)}
    m, p = max(share, key=lambda mp: (mp[0] * share[mp], -mp[0]))
    for d in sorted(meters):
        if d < m and m % d == 0 and share[(m, p)] < NEST_SHARE * share[(d, p % d)]:
            m, p = d, p % d
            break
    return m, p, share[(m, p)]


def _null_share(w: np.ndarray, peaks: np.ndarray, m: int) -> float:
    """Mean best share of one phase modulo ``m`` when the gaps between the peaks are shuffled
    (:data:`N_NULL` seeded draws): what the spacing of the peaks alone gives, without a phase."""
    rng = np.random.default_rng(0)
    gaps = np.diff(np.concatenate([[-1], peaks]))
    out = []
    for _ in range(N_NULL):
        order = rng.permutation(gaps.size)
        pos = np.cumsum(gaps[order]) - 1
        wn = np.bincount(pos, weights=w[peaks][order], minlength=m)
        out.append(max(float(wn[p::m].sum()) for p in range(m)) / float(wn.sum()))
    return float(np.mean(out))


def estimate_motion_meter(novelty: np.ndarray, *, meters: tuple = MOTION_METERS) -> BarEstimate:
    """The bar length and phase of the novelty's peaks (see the module docstring).

    Parameters
    ----------
    novelty : np.ndarray [shape=(n,)], novelty at each beat (any units; only its positive peaks count)
    meters : tuple of int >= 2, the bar lengths to try (beats)

    Returns
    -------
    BarEstimate (source ``"motion"``; ``"none"`` with confidence 0 when the novelty has no positive peak)
    """
    nov = np.asarray(novelty, dtype=float)
    n = nov.size
    none = BarEstimate(None, None, 0.0, "none")
    if n < 2 * max(meters):
        return none
    peaks, _ = find_peaks(np.concatenate([[-np.inf], nov, [-np.inf]]))
    peaks = peaks - 1
    w = np.zeros(n)
    w[peaks] = np.clip(nov[peaks], 0.0, None)
    total = float(w.sum())
    if total <= 0:
        return none
    m, p, share = _best_bar(w, meters)
    null = _null_share(w, peaks, m)
    conf = float(np.clip((share - null) / (1.0 - null), 0.0, 1.0)) if null < 1.0 else 0.0
    return BarEstimate(counts_from_downbeat(n, m, p), int(m), conf, "motion")


def choose_bars(novelty: np.ndarray, beat_in_bar=None, *, meter_confidence: float = 1.0) -> BarEstimate:
    """The bars the moves are cut and labelled on: the music's counts, or the motion's when surer.

    Parameters
    ----------
    novelty : np.ndarray [shape=(n,)], the motion's novelty at each beat
    beat_in_bar : array-like [shape=(n,), int] or None, the music's counts (1 = downbeat)
    meter_confidence : float, 0..1, the music's confidence in them (1: the user's or a file's)

    Returns
    -------
    BarEstimate
    """
    motion = estimate_motion_meter(novelty)
    if beat_in_bar is None:
        return motion
    bib = np.asarray(beat_in_bar).astype(int)
    conf = float(np.clip(meter_confidence, 0.0, 1.0))
    if motion.beat_in_bar is not None and motion.confidence > conf:
        return motion
    return BarEstimate(bib, int(bib.max()) if bib.size else None, conf, "music")


__all__ = ["BarEstimate", "estimate_motion_meter", "choose_bars", "MOTION_METERS"]

"""Detected against true key poses on the figure: the scoring's own matching and tolerance."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.evaluate import match_times
from ..report import MATCH_TOLERANCE_BEATS

#: The match tolerance without beats (s); with beats it is ``MATCH_TOLERANCE_BEATS`` of the interval.
MATCH_FALLBACK_S = 0.15


@dataclass(frozen=True)
class TruthMatch:
    """Which true and which detected key poses matched.

    Attributes
    ----------
    tolerance_s : float
        The match tolerance (s): :data:`MATCH_TOLERANCE_BEATS` of the median beat interval.
    true_found : np.ndarray [shape=(k_true,)] bool
    detected_true : np.ndarray [shape=(k_found,)] bool
    """

    tolerance_s: float
    true_found: np.ndarray
    detected_true: np.ndarray

    @property
    def counts(self) -> tuple[int, int, int]:
        """(correct, undetected, mis-detected), as the ``--truth`` accuracy counts them."""
        return (int(self.detected_true.sum()), int((~self.true_found).sum()), int((~self.detected_true).sum()))


def match_truth(truth_s, key_s, beat_s) -> TruthMatch:
    """Match true to detected key poses (seconds on the take clock) within a quarter beat.

    Parameters
    ----------
    truth_s, key_s : array-like [shape=(k,)], seconds
    beat_s : array-like [shape=(n,)], seconds (the beats the key poses were refined with)
    """
    truth_s, key_s, beat_s = (np.asarray(a, dtype=float) for a in (truth_s, key_s, beat_s))
    interval = float(np.median(np.diff(beat_s))) if beat_s.size > 1 else None
    tolerance_s = MATCH_TOLERANCE_BEATS * interval if interval else MATCH_FALLBACK_S
    true_found, detected_true = np.zeros(truth_s.size, bool), np.zeros(key_s.size, bool)
    for i, j in match_times(truth_s, key_s, tolerance_s=tolerance_s):
        true_found[i] = detected_true[j] = True
    return TruthMatch(tolerance_s=tolerance_s, true_found=true_found, detected_true=detected_true)

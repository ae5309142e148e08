"""Score detected key poses against the truth (paper §4.2: correct, undetected, mis-detected).

Detected and true times are matched one-to-one within a tolerance, with a maximum matching (the
same matching as ``mir_eval.util.match_events``; here by ``scipy.optimize.linear_sum_assignment``,
preferring closer pairs among the maximum matchings).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from .errors import InvalidInputError


@dataclass(frozen=True)
class KeyPoseScore:
    """Counts and rates of one comparison.

    Attributes
    ----------
    correct : int, detected key poses matched to a true one
    undetected : int, true key poses left unmatched (misses)
    mis_detected : int, detected key poses left unmatched (false alarms)
    precision, recall, f_measure : float in 0..1 (1.0 when both lists are empty)
    matches : tuple of (truth_index, detected_index)
    """

    correct: int
    undetected: int
    mis_detected: int
    precision: float
    recall: float
    f_measure: float
    matches: tuple


def match_times(truth_s, detected_s, *, tolerance_s: float) -> list[tuple[int, int]]:
    """Maximum one-to-one matching of ``truth_s`` and ``detected_s`` with ``|t - d| <= tolerance_s``.

    Returns ``[(truth_index, detected_index), ...]`` sorted by truth index.
    """
    ref = np.asarray(truth_s, dtype=float).reshape(-1)
    est = np.asarray(detected_s, dtype=float).reshape(-1)
    if not (np.isfinite(tolerance_s) and tolerance_s > 0):
        raise InvalidInputError(f"tolerance_s must be > 0, got {tolerance_s!r}")
    if ref.size == 0 or est.size == 0:
        return []
    dist = np.abs(ref[:, None] - est[None, :])
    hit = dist <= tolerance_s
    # maximise the number of hits first, then prefer small distances (ties are < 1 hit in total)
    cost = np.where(hit, -1.0 + dist / (tolerance_s * (hit.sum() + 1.0)), 0.0)
    rows, cols = linear_sum_assignment(cost)
    return sorted((int(r), int(c)) for r, c in zip(rows, cols) if hit[r, c])


def score_key_poses(truth_s, detected_s, *, tolerance_s: float) -> KeyPoseScore:
    """Correct / undetected / mis-detected counts and precision, recall, F of key poses.

    Parameters
    ----------
    truth_s : array-like [shape=(n_true,)], seconds
    detected_s : array-like [shape=(n_detected,)], seconds
    tolerance_s : float > 0, e.g. a quarter of the beat interval
    """
    matches = match_times(truth_s, detected_s, tolerance_s=tolerance_s)
    n_true = int(np.size(truth_s))
    n_det = int(np.size(detected_s))
    correct = len(matches)
    if n_true == 0 and n_det == 0:
        precision = recall = f = 1.0
    else:
        precision = correct / n_det if n_det else 0.0
        recall = correct / n_true if n_true else 0.0
        f = 2 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0
    return KeyPoseScore(correct=correct, undetected=n_true - correct, mis_detected=n_det - correct,
                        precision=precision, recall=recall, f_measure=f, matches=tuple(matches))

"""``--truth``: read a file of true key poses and score a run against it (paper §4.2).

The format is the sample scenes' ``*.truth.json``: ``key_poses.frames`` (scene frames)
or ``key_poses.take_s`` (seconds from ``take_frames[0]``, else from the first analysed
frame). :func:`accuracy` gives the report's ``accuracy`` block.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path

from ..core.errors import InvalidInputError

#: A detected and a true key pose match within this fraction of the median beat interval unless
#: ``--truth-tolerance`` is given (the sample scenes' scoring, paper §4.2).
TRUTH_TOLERANCE_BEATS = 0.25


def load_truth(path: str | os.PathLike) -> dict:
    """Read a truth file (the sample scenes' ``*.truth.json`` format).

    Raises
    ------
    InvalidInputError
        Naming the file when it is not JSON or has neither ``key_poses.frames`` nor ``key_poses.take_s``.
    """
    try:
        truth = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InvalidInputError(f"truth file {path}: not readable JSON ({exc})") from None
    key_poses = truth.get("key_poses") if isinstance(truth, Mapping) else None
    if not isinstance(key_poses, Mapping) or not ({"frames", "take_s"} & set(key_poses)):
        raise InvalidInputError(f"truth file {path}: wants {{\"key_poses\": {{\"frames\": [...]}}}} "
                                "or key_poses.take_s")
    return truth


def truth_times_s(truth: Mapping, *, frame0: float, fps: float, path=None):
    """The true key poses on the run's take clock (s, 0 = scene frame ``frame0``).

    ``key_poses.frames`` are scene frames; ``key_poses.take_s`` are seconds from
    ``take_frames[0]`` when the truth gives it, else from ``frame0``.

    Returns
    -------
    np.ndarray [shape=(k,)], seconds
    """
    import numpy as np

    kp = truth["key_poses"]
    try:
        if "frames" in kp:
            frames = np.asarray(kp["frames"], dtype=float).reshape(-1)
        else:
            first = float(truth["take_frames"][0]) if truth.get("take_frames") else frame0
            frames = first + np.asarray(kp["take_s"], dtype=float).reshape(-1) * fps  # s * frames/s
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"truth file {path}: key poses are not numbers ({exc})") from None
    if not np.all(np.isfinite(frames)):
        raise InvalidInputError(f"truth file {path}: key poses are not finite")
    return np.sort(frames - frame0) / fps  # frames / (frames/s) = s


def accuracy(report: Mapping, core: Mapping, true_s, *, tolerance_s: float | None = None) -> dict:
    """Correct / undetected / mis-detected key poses against the truth (paper §4.2).

    Parameters
    ----------
    report : mapping
        The run's report (its ``beats`` give the default tolerance).
    core : mapping
        The run's core results (``keyposes.key_pose_times_s`` on the take clock, ``fps``).
    true_s : array-like [shape=(k,)], seconds on the take clock
    tolerance_s : float > 0, optional
        Match window; default :data:`TRUTH_TOLERANCE_BEATS` of the median beat interval
        (of the run's beats; 0.1 s when it has fewer than two).

    Returns
    -------
    dict ``{correct, undetected, mis_detected, tolerance_s, n_true, n_detected}``
    """
    import numpy as np

    from ..core import evaluate

    keyposes = core.get("keyposes")
    found_s = np.zeros(0) if keyposes is None else np.asarray(keyposes.key_pose_times_s, dtype=float)
    if tolerance_s is None:
        beat_frames = np.asarray([b["frame"] for b in report.get("beats", ())], dtype=float)
        interval_s = float(np.median(np.diff(beat_frames))) / float(core["fps"]) if beat_frames.size > 1 else 0.4
        tolerance_s = TRUTH_TOLERANCE_BEATS * interval_s
    s = evaluate.score_key_poses(true_s, found_s, tolerance_s=tolerance_s)
    return {"correct": int(s.correct), "undetected": int(s.undetected), "mis_detected": int(s.mis_detected),
            "tolerance_s": float(tolerance_s), "n_true": int(np.size(true_s)), "n_detected": int(found_s.size)}

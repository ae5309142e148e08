"""``--truth``: read a file of true key poses and score a run against it (paper §4.2).

The format is the sample scenes' ``*.truth.json``: ``key_poses.frames`` (scene frames)
or ``key_poses.take_s`` (seconds from ``take_frames[0]``, else from the first analysed
frame). ``report.accuracy`` gives the report's ``accuracy`` block.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path

from ..core.errors import InvalidInputError
from ..report import MATCH_TOLERANCE_BEATS, accuracy  # noqa: F401  (accuracy: the report's --truth block)

#: A detected and a true key pose match within this fraction of the median beat interval unless
#: ``--truth-tolerance`` is given (the sample scenes' scoring, paper §4.2): the report's constant.
TRUTH_TOLERANCE_BEATS = MATCH_TOLERANCE_BEATS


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

    from ..run_result import TakeClock

    clock = TakeClock(fps=float(fps), frame0=frame0)
    kp = truth["key_poses"]
    try:
        if "frames" in kp:
            frames = np.asarray(kp["frames"], dtype=float).reshape(-1)
        else:
            first = float(truth["take_frames"][0]) if truth.get("take_frames") else frame0
            frames = TakeClock(fps=float(fps), frame0=first).frames(np.asarray(kp["take_s"], dtype=float).reshape(-1))
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"truth file {path}: key poses are not numbers ({exc})") from None
    if not np.all(np.isfinite(frames)):
        raise InvalidInputError(f"truth file {path}: key poses are not finite")
    return np.sort(clock.seconds(frames))

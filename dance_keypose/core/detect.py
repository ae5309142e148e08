"""One entry for every mode: the stop modes (:mod:`.keyposes`, §3.2) or the moves (:mod:`.moves`).

``detect`` hands ``mode == "moves"`` to :func:`.moves.detect_moves` and every other mode to
:func:`.keyposes.detect_key_poses`; both return a :class:`~.keyposes.KeyPoseResult`.
:data:`BEAT_MODES` are the modes that cannot run without beats.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from .keyposes import MUSIC_MODES, KeyPoseResult, detect_key_poses
from .move_params import MoveParams
from .moves import MODE as MOVES_MODE
from .moves import detect_moves
from .params import KeyPoseParams

#: Modes that need beats: the paper's music modes (§3.2.3) and the moves, which cut at beats.
BEAT_MODES = (*MUSIC_MODES, MOVES_MODE)


def detect(positions: Mapping[str, np.ndarray], *, fps: float, beat_times_s=None, beat_in_bar=None,
           meter_confidence: float = 1.0, params: KeyPoseParams = KeyPoseParams(), move_params: MoveParams = MoveParams(),
           progress: Callable[[float], None] | None = None) -> KeyPoseResult:
    """Key poses of a take in ``params.mode``.

    Parameters
    ----------
    positions : mapping role -> np.ndarray [shape=(n_frames, 3)], metres, z up
    fps : float, frames per second
    beat_times_s : array-like [shape=(n_beats,)], seconds, optional (required by :data:`BEAT_MODES`)
    beat_in_bar : array-like [shape=(n_beats,), int], optional, 1 = downbeat; used by ``moves`` only
    meter_confidence : float, 0..1, how sure the counts are (1: the user's, a file's); ``moves`` only:
        bars from the motion win over less sure counts
    params : KeyPoseParams, its ``mode`` chooses the detector
    move_params : MoveParams, the ``moves`` mode's parameters
    progress : callable(float), optional, fraction done 0..1

    Returns
    -------
    KeyPoseResult
    """
    if params.mode != MOVES_MODE:
        return detect_key_poses(positions, fps=fps, beat_times_s=beat_times_s, params=params, progress=progress)
    result = detect_moves(positions, fps=fps, beat_times_s=beat_times_s, beat_in_bar=beat_in_bar,
                          meter_confidence=meter_confidence, params=move_params)
    if progress:
        progress(1.0)
    return result


__all__ = ["detect", "BEAT_MODES"]

"""One entry for every mode: the stop modes (:mod:`.keyposes`, §3.2) or the moves (:mod:`.moves`).

``detect`` hands ``mode == "moves"`` to :func:`.moves.detect_moves` and every other mode to
:func:`.keyposes.detect_key_poses`; both return a :class:`~.keyposes.KeyPoseResult`.
:data:`BEAT_MODES` are the modes that cannot run without beats.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np

from .keyposes import KeyPoseResult, detect_key_poses
from .move_params import MoveParams
from .moves import MoveAnalysis, detect_moves_analysed
from .params import MODE_TRAITS, KeyPoseParams

#: Modes that need beats: the paper's music modes (§3.2.3) and the moves, which cut at beats.
BEAT_MODES = tuple(m for m, t in MODE_TRAITS.items() if t.uses_music)


def detect(positions: Mapping[str, np.ndarray], *, fps: float, beat_times_s=None, beat_in_bar=None,
           meter_confidence: float = 1.0, params: KeyPoseParams = KeyPoseParams(),
           move_params: MoveParams = MoveParams(), progress: Callable[[float], None] | None = None) -> KeyPoseResult:
    """Key poses of a take in ``params.mode`` (:func:`detect_analysed` without the moves' analysis)."""
    return detect_analysed(positions, fps=fps, beat_times_s=beat_times_s, beat_in_bar=beat_in_bar,
                           meter_confidence=meter_confidence, params=params, move_params=move_params,
                           progress=progress)[0]


def detect_analysed(positions: Mapping[str, np.ndarray], *, fps: float, beat_times_s=None, beat_in_bar=None,
                    meter_confidence: float = 1.0, params: KeyPoseParams = KeyPoseParams(),
                    move_params: MoveParams = MoveParams(),
                    progress: Callable[[float], None] | None = None) -> tuple[KeyPoseResult, MoveAnalysis | None]:
    """Key poses of a take in ``params.mode``, and the moves' analysis when the mode made one.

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
    (KeyPoseResult, MoveAnalysis or None)
        The analysis of mode ``moves`` (:func:`.moves.detect_moves_analysed`), for the labels' bars;
        None in the stop modes.
    """
    traits = MODE_TRAITS.get(params.mode)
    if traits is None or traits.uses_stops:  # an unknown mode is refused by detect_key_poses, naming it
        return detect_key_poses(positions, fps=fps, beat_times_s=beat_times_s, params=params, progress=progress), None
    result, analysis = detect_moves_analysed(positions, fps=fps, beat_times_s=beat_times_s, beat_in_bar=beat_in_bar,
                                             meter_confidence=meter_confidence, params=move_params)
    if progress:
        progress(1.0)
    return result, analysis


__all__ = ["detect", "detect_analysed", "BEAT_MODES"]

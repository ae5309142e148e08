"""The synthetic take's record (:class:`Scenario`) and the limits shared by every scenario builder
(:mod:`.scenarios`, :mod:`.flow`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dance_keypose.core.errors import InvalidInputError

from . import variants
from .dancer import SynthTake

#: Standing start (s) before the music, per scenario.
STANDING_S = {"standing": 6.0, "kinect": 4.0}
#: Largest ``|drift|`` accepted (the tempo factor ``1 + drift * sin(...)`` stays well above 0).
MAX_DRIFT = 0.5


def check_drift(drift: float) -> float:
    """``drift`` as a float, or :class:`InvalidInputError` unless finite with ``|drift| < MAX_DRIFT``."""
    if not (np.isfinite(drift) and abs(drift) < MAX_DRIFT):
        raise InvalidInputError(f"drift must be a finite fraction with |drift| < {MAX_DRIFT}, got {drift!r}")
    return float(drift)


@dataclass(frozen=True)
class Scenario:
    """A synthetic take with its music and the known answers.

    Attributes
    ----------
    name : str
    take : SynthTake
    samples : np.ndarray [shape=(n,)], float32 music (empty when rendered with ``with_music=False``)
    sr : int, Hz
    beat_times_s : np.ndarray, the true beats (s)
    key_pose_times_s : np.ndarray, the true key poses (s), a subset of the beats
    tempo_bpm : float, the starting tempo
    drift : float, peak relative tempo change of the music (``beat_grid(drift=...)``)
    capture_seed : int or None, seed of the Kinect-like capture of :meth:`positions` (``kinect``)
    """

    name: str
    take: SynthTake
    samples: np.ndarray
    sr: int
    beat_times_s: np.ndarray
    key_pose_times_s: np.ndarray
    tempo_bpm: float
    drift: float = 0.0
    capture_seed: int | None = None

    def positions(self) -> dict:
        """Positions per role as captured (``role -> (T, 3)`` m, NaN where untracked)."""
        pos = self.take.positions()
        if self.capture_seed is None:
            return pos
        return variants.kinect_capture(pos, fps=self.take.fps, seed=self.capture_seed,
                                       gaps_s=((0.0, STANDING_S["kinect"] - 0.5),))

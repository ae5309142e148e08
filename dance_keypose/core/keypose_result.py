"""What :func:`.keyposes.detect_key_poses` (and :func:`.moves.detect_moves`) return: the verdict at each beat
and the key poses with the evidence behind them, as frozen values."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from .beat_result import frozen_array
from .cleaning import Cleaning


@dataclass(frozen=True)
class BeatDecision:
    """The refinement's verdict at one beat (§3.2.3).

    ``stopped`` / ``not_stopped`` list the parts tested (:data:`~.params.PARTS`); ``components``
    the moving components (:data:`.candidates.COMPONENTS`) found stopped.
    """

    time_s: float
    key_pose: bool
    stopped: tuple
    not_stopped: tuple
    reason: str
    components: tuple = ()


@dataclass(frozen=True)
class KeyPoseResult:
    """Key poses, segments and the evidence behind them (see ``docs/ARCHITECTURE.md``).

    Every array is read-only, and ``speeds``, ``candidates`` and ``thresholds`` are read-only
    mappings.

    Attributes
    ----------
    key_pose_times_s : np.ndarray [shape=(n_key,)], seconds from frame 0
    key_pose_indices : np.ndarray [shape=(n_key,), int], nearest sample index (halves up, as
        the Blender side's ``TakeClock``)
    segments : tuple of (start, end) inclusive sample ranges covering the take, each ending at a
        key pose except the last, which ends at the last sample
    beats : tuple[BeatDecision, ...], one per beat given (empty without beats)
    speeds : mapping part -> np.ndarray [shape=(n_frames,)], smoothed speed in m/s at the frames
    candidates : mapping part -> np.ndarray, candidate times in s (feet: rise and decay points)
    thresholds : mapping name -> float, the thresholds used: ``min_speed_mps/<part>``,
        ``max_speed_mps/<part>`` (m/s), ``foot_length_m``, ``peak_mps/<part>`` (take thresholds),
        ``sigma_s/<role>`` (smoothing used), ``path_s`` (CM path frame), ``gap_frames``,
        ``outliers``, ``window_s``, ``analysis_rate_hz`` (see :func:`.keyposes.detect_key_poses`)
    fps : float
    mode : str
    cm_method : str
    warnings : tuple[str, ...]
    cleaning : :class:`~.cleaning.Cleaning` or None, what was done to the capture (gaps, outliers,
        smoothing)
    pose_times_s : np.ndarray [shape=(n_key,)], s, per key pose the instant of the pose held
        (:func:`.pose_times.held_pose_times`: the stillest of its window); None (the default) means
        ``key_pose_times_s``
    """

    key_pose_times_s: np.ndarray
    key_pose_indices: np.ndarray
    segments: tuple
    beats: tuple
    speeds: Mapping[str, np.ndarray]
    candidates: Mapping[str, np.ndarray]
    thresholds: Mapping[str, float]
    fps: float
    mode: str
    cm_method: str
    warnings: tuple = field(default_factory=tuple)
    cleaning: Cleaning | None = None
    pose_times_s: np.ndarray | None = None

    def __post_init__(self):
        object.__setattr__(self, "key_pose_times_s", frozen_array(self.key_pose_times_s, np.float64))
        pose = self.key_pose_times_s if self.pose_times_s is None else self.pose_times_s
        object.__setattr__(self, "pose_times_s", frozen_array(pose, np.float64))
        if self.pose_times_s.shape != self.key_pose_times_s.shape:
            raise ValueError(f"pose_times_s {self.pose_times_s.shape} and key_pose_times_s "
                             f"{self.key_pose_times_s.shape} differ in shape")
        object.__setattr__(self, "key_pose_indices", frozen_array(self.key_pose_indices, np.int64))
        for name in ("speeds", "candidates"):
            frozen = {k: frozen_array(v, np.float64) for k, v in getattr(self, name).items()}
            object.__setattr__(self, name, MappingProxyType(frozen))
        object.__setattr__(self, "thresholds", MappingProxyType(dict(self.thresholds)))


__all__ = ["BeatDecision", "KeyPoseResult"]

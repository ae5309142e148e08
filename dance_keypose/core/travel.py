"""The dancer's travel: the drift of the path, and the centre of mass (CM) in its frames.

A dancer who travels across the floor and holds a pose holds it relative to the path
(:func:`path_drift`). A dancer who walks between holds does not hold at each step, however much
the body slows there: the feet plant in turn and the CM moves on over the planted foot.
:class:`CmFrames` keeps the CM's velocity in the world, relative to the path's drift and relative
to its support (the stiller foot at each sample), and measures it for :func:`.body.part_speeds`
and the key-pose rules (:mod:`.keyposes`):

- :meth:`CmFrames.speed`, the CM's speed: the lower of its world speed and its speed relative to
  the drift (``min(|v|, |v - drift|)``, ``cm_frame="path"``);
- :meth:`CmFrames.net_speed`, the CM's displacement over a span per second (``|sum v dt| / span``),
  the lower of its displacement in the world and relative to its support: a dip of the CM's speed
  at a walking step passes through -- the CM travels on over the planted foot, whatever the drift
  (a walking dancer's drift follows the walk, the feet do not) -- while a hold stays in place, on
  the spot (world) or gliding with the feet (support); :mod:`.keyposes` (``_walking_steps``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy.ndimage import gaussian_filter1d, median_filter


@dataclass(frozen=True)
class CmFrames:
    """The CM's velocity ``(n, 3)`` m/s in the world, relative to the path and to its support.

    ``path`` is None when the CM is measured in the world only (``cm_frame="world"``); ``support``
    when the feet are not given.
    """

    world: np.ndarray
    path: np.ndarray | None = None
    support: np.ndarray | None = None

    @classmethod
    def of(cls, cm_velocity, *, drift=None, feet=None, foot_speeds=None) -> CmFrames:
        """From the CM's velocity, the path's drift (``(n, 3)``; None: no path frame) and the feet's
        velocities and speeds (two of each, the stiller foot at each sample is the support; None: none)."""
        cm_velocity = np.asarray(cm_velocity)
        support = None
        if feet is not None:
            left_still = np.asarray(foot_speeds[0]) <= np.asarray(foot_speeds[1])
            support = cm_velocity - np.where(left_still[:, None], feet[0], feet[1])
        return cls(cm_velocity, None if drift is None else cm_velocity - drift, support)

    def speed(self) -> np.ndarray:
        """``(n,)`` m/s: the lower of the world speed and the speed relative to the path."""
        world = np.linalg.norm(self.world, axis=1)
        return world if self.path is None else np.minimum(world, np.linalg.norm(self.path, axis=1))

    def net_speed(self, start: np.ndarray, stop: np.ndarray, rate_hz: float) -> np.ndarray:
        """The CM's displacement over the sample spans ``[start, stop)`` over their duration (m/s):
        the lower of its displacement in the world and relative to its support."""
        start, stop = np.asarray(start, dtype=np.int64), np.asarray(stop, dtype=np.int64)
        span_s = np.maximum(stop - start, 1) / rate_hz

        def moved(v):
            cum = np.concatenate([np.zeros((1, 3)), np.cumsum(v, axis=0)]) / rate_hz  # m/s * s = m
            return np.linalg.norm(cum[stop] - cum[start], axis=1) / span_s
        world = moved(self.world)
        return world if self.support is None else np.minimum(world, moved(self.support))


def path_drift(cm_velocity_mps: np.ndarray, still: np.ndarray, *, rate_hz: float,
               window_s: float) -> np.ndarray:
    """The dancer's slow drift across the floor, ``(n, 3)`` m/s.

    The running median, over ``window_s``, of the CM velocity at the samples where the dancer's
    shape is still (``still``: both hands still in the body frame) -- in a hold the CM moves only
    with the travel -- and of every sample where the window holds no still sample. Computed at
    about 10 Hz, Gaussian-smoothed over an eighth of the window and interpolated back.

    Parameters
    ----------
    cm_velocity_mps : np.ndarray [shape=(n, 3)], m/s on a grid of ``rate_hz``
    still : np.ndarray [shape=(n,), bool]
    """
    step = max(1, int(round(rate_hz / 10.0)))
    coarse, quiet = cm_velocity_mps[::step], still[::step]
    half = max(1, int(round(window_s * rate_hz / step / 2)))
    size = 2 * half + 1
    pad = np.full((half, 3), np.nan)
    masked = np.concatenate([pad, np.where(quiet[:, None], coarse, np.nan), pad])
    windows = sliding_window_view(masked, size, axis=0)  # (n, 3, size)
    has_still = np.any(np.isfinite(windows[:, 0, :]), axis=1)
    med = (median_filter(coarse, size=(size, 1), mode="nearest") if not has_still.all()
           else np.empty_like(coarse))  # the plain median where a window holds no still sample
    if has_still.any():  # median of the finite samples of each window (NaN sorts last)
        ordered = np.sort(windows[has_still], axis=-1)
        k = np.isfinite(ordered[:, :1, :]).sum(axis=-1, keepdims=True)  # (m, 1, 1), same on every axis
        lo = np.take_along_axis(ordered, np.broadcast_to((k - 1) // 2, ordered.shape[:2] + (1,)), axis=-1)
        hi = np.take_along_axis(ordered, np.broadcast_to(k // 2, ordered.shape[:2] + (1,)), axis=-1)
        med[has_still] = 0.5 * (lo + hi)[..., 0]
    med = gaussian_filter1d(med, half / 4.0, axis=0, mode="nearest")
    t = np.arange(cm_velocity_mps.shape[0])
    return np.stack([np.interp(t, t[::step], med[:, k]) for k in range(3)], axis=1)


"""The held pose of each key pose: the stillest instant of the body's rest within its window.

A key pose stays on its beat (§3.2.3: its marker, its segment boundary and its reported frame are the
beat's). The pose the dancer holds there need not be on the beat frame: real dancers often come to
rest a frame or two (40-80 ms at 25 fps) before or after the beat, so the beat frame is already in
the next movement. The pose an animator gets (the pose asset) is the one held: the stillest
instant of the window, by :func:`body_stillness`.

Where it is looked for (:func:`held_pose_times`), per key pose:

- music modes (``paper``, ``no_cm``) with take thresholds: among the samples of the beat's window
  (``[beat - half, beat + half]``, the §3.2.3 window) where the body rests as a whole
  (:func:`.candidates.body_stopped`; a key pose has at least one such sample);
- music modes with absolute thresholds: among every tracked sample of the beat's window;
- ``no_music``, ``speed_only``: among every tracked sample within ``coincidence_window_s`` of the
  key pose's time (the window the feet are tested in there, :func:`.candidates.coincidences`).

Where the window holds no such sample (only in a gap), the key pose's own time is kept. A hold
is a stretch of samples about equally still (capture noise, not the dancer, picks its lowest one):
the pose is the centre of the stillest stretch -- the samples allowed and within
:data:`TIE_TOLERANCE` of the window's lowest, contiguous with it, followed beyond the window so
that a hold centred off the beat gives its own centre; each sample weighted by how far below that
level it is, up to half the tolerance (the stretch's edges count by how deep they are, as
:func:`.candidates.stop_candidates` places a stop; within a hold the noise does not pull it) --
kept within the window. For a rest that is an instant (the speed dipping and rising again) that is
the stillest sample.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from .params import PARTS

#: Samples whose :func:`body_stillness` is within this of the window's lowest are equally still
#: (dimensionless, the sum over the five parts of speed / max speed: 0.25 is a quarter of one part's
#: max speed, or 5 % of each part's, the noise of a held pose; a part's stop lies below about 0.4).
TIE_TOLERANCE = 0.25


def body_stillness(speeds_mps: Mapping[str, np.ndarray], max_speed_mps: Mapping[str, float]) -> np.ndarray:
    """The whole body's speed measure: the sum over the parts of each part's speed over its own max speed.

    ``sum_p speed_p / max_speed_p`` over :data:`~.params.PARTS` (both hands, both feet, the CM),
    dimensionless; 0 when every part is still. Each part counts on its own scale (a hand's 0.3 m/s
    matters as much as the CM's 0.1 m/s when their max speeds differ by as much), so no part with
    large movements decides alone.

    Parameters
    ----------
    speeds_mps : mapping part -> np.ndarray [shape=(n,)], m/s
    max_speed_mps : mapping part -> float > 0, m/s (the thresholds used, ``max_speed_mps/<part>``)

    Returns
    -------
    np.ndarray [shape=(n,)], dimensionless, >= 0
    """
    return np.sum([np.asarray(speeds_mps[p], dtype=float) / float(max_speed_mps[p]) for p in PARTS], axis=0)


def held_pose_times(key_times_s, half_s, stillness: np.ndarray, grid_s: np.ndarray,
                    allowed: np.ndarray | None = None) -> np.ndarray:
    """The stillest instant of each key pose's window (s), or the key time where none is allowed.

    Parameters
    ----------
    key_times_s : array-like [shape=(k,)], s
    half_s : float or array-like [shape=(k,)], s, the half-width of each key pose's window
    stillness : np.ndarray [shape=(n_grid,)], :func:`body_stillness` on the grid
    grid_s : np.ndarray [shape=(n_grid,)], s, uniform
    allowed : np.ndarray [shape=(n_grid,), bool], optional
        The samples that may hold the pose (the body at rest, tracked); None: all.

    Returns
    -------
    np.ndarray [shape=(k,)], s: a grid time within ``half_s`` of each key time, or the key time
    """
    key_times_s = np.asarray(key_times_s, dtype=float).reshape(-1)
    half_s = np.broadcast_to(np.asarray(half_s, dtype=float), key_times_s.shape)
    out = key_times_s.copy()
    if grid_s.size < 2:
        return out
    rate = 1.0 / (grid_s[1] - grid_s[0])
    ok = np.ones(grid_s.size, dtype=bool) if allowed is None else np.asarray(allowed, dtype=bool)
    ok = ok & np.isfinite(stillness)
    for i, (t, h) in enumerate(zip(key_times_s, half_s)):
        a = max(int(np.ceil((t - h) * rate - 1e-9)), 0)
        b = min(int(np.floor((t + h) * rate + 1e-9)) + 1, grid_s.size)
        if b <= a or not ok[a:b].any():
            continue
        j = a + int(np.argmin(np.where(ok[a:b], stillness[a:b], np.inf)))
        tied = ok & (stillness <= stillness[j] + TIE_TOLERANCE)
        lo, hi = j, j  # the stillest stretch around j, beyond the window too
        while lo > 0 and tied[lo - 1]:
            lo -= 1
        while hi < tied.size - 1 and tied[hi + 1]:
            hi += 1
        depth = np.minimum(stillness[j] + TIE_TOLERANCE - stillness[lo:hi + 1], TIE_TOLERANCE / 2)  # > 0
        centre = lo + float(np.dot(depth, np.arange(depth.size)) / depth.sum())
        out[i] = grid_s[min(max(int(np.floor(centre + 0.5)), a), b - 1)]
    return out


__all__ = ["body_stillness", "held_pose_times", "TIE_TOLERANCE"]

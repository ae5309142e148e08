"""The one rounding rule of the house: a time or a fractional frame to its whole frame.

Every layer that turns seconds into a frame (the core's key-pose indices, the Blender run's markers
and key-pose frames through :class:`dance_keypose.run_result.TakeClock`, the ``--truth`` scoring)
calls these functions, so a beat and its key pose never land on two different frames:

* the nearest whole frame, **halves up** (``120.5`` -> ``121``; numpy's ``rint`` would round halves
  to even, ``120.5`` -> ``120``);
* with :data:`HALF_FRAME_SLACK`: a frame within a millionth below a half counts as the half. A beat
  on a half frame (a marker at ``120.5``) that is taken to seconds for the core and back,
  ``(120.5 - frame0) / fps * fps``, may come back as ``120.49999999999999``: it must still round as
  its marker does.

Pure numpy.
"""

from __future__ import annotations

import numpy as np

#: Float noise (frames) of a frame -> seconds -> frame round trip, far below any real timing.
HALF_FRAME_SLACK = 1e-6


def nearest_frame(frames) -> np.ndarray:
    """The nearest whole frame of each fractional frame, halves up (see the module docstring).

    Parameters
    ----------
    frames : array-like, frames (float)

    Returns
    -------
    np.ndarray [shape=(n,)] int
    """
    return np.floor(np.asarray(frames, dtype=float).reshape(-1) + (0.5 + HALF_FRAME_SLACK)).astype(int)


def frame_index(times_s, *, fps: float, n_frames: int | None = None) -> np.ndarray:
    """Sample index (frame from frame 0) nearest each time, by :func:`nearest_frame`.

    Parameters
    ----------
    times_s : array-like, seconds from frame 0
    fps : float > 0, frames per second
    n_frames : int, optional, clip the indices to ``0 .. n_frames - 1``

    Returns
    -------
    np.ndarray [shape=(n,)] int
    """
    idx = nearest_frame(np.asarray(times_s, dtype=float) * float(fps))  # s * frames/s = frames
    if n_frames is not None:
        idx = np.clip(idx, 0, max(int(n_frames) - 1, 0))
    return idx


__all__ = ["HALF_FRAME_SLACK", "nearest_frame", "frame_index"]

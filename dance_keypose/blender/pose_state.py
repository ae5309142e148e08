"""Keep the animator's pose: every frame change writes the animated values over the pose bones.

Reading a take exactly and sampling poses for assets step ``scene.frame_set``, which would throw
away a pose the animator changed without keying it; both run inside :func:`keep_pose`.
"""

from __future__ import annotations

import contextlib

import numpy as np

_POSE_PROPS = (("location", 3), ("rotation_quaternion", 4), ("rotation_euler", 3),
               ("rotation_axis_angle", 4), ("scale", 3))


@contextlib.contextmanager
def keep_pose(armature):
    """Put every pose bone's transform channels back as they were when the block ends."""
    bones = armature.pose.bones
    saved = []
    for prop, size in _POSE_PROPS:
        buf = np.empty(size * len(bones), dtype=np.float32)
        bones.foreach_get(prop, buf)
        saved.append((prop, buf))
    try:
        yield
    finally:
        for prop, buf in saved:
            bones.foreach_set(prop, buf)

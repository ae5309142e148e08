"""Step through scene frames without losing the animator's pose, and put everything back.

Reading a take exactly and sampling poses for assets step ``scene.frame_set``, which writes the
animated values over the pose bones and would throw away a pose the animator changed without
keying it: both run inside :func:`stepping_frames` (built on :func:`keep_pose`), which also
shows a rig hidden in viewports while sampling and restores the current frame.
"""

from __future__ import annotations

import contextlib

import bpy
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


def depsgraph(scene):
    """The depsgraph ``scene.frame_set`` evaluates (the window's for the context scene)."""
    return (bpy.context.evaluated_depsgraph_get() if bpy.context.scene == scene
            else scene.view_layers[0].depsgraph)


@contextlib.contextmanager
def stepping_frames(scene, armature, *, hide=()):
    """Yield ``evaluated_at(frame)``: ``scene.frame_set(frame)``, then the evaluated armature.

    While the block runs, the objects in ``hide`` are hidden in viewports (meshes that would be
    deformed for nothing) and a rig hidden in viewports is shown (it is not in the depsgraph
    otherwise). The pose bones' channels (:func:`keep_pose`), the visibility and the current
    frame and subframe are put back in ``finally``, also when sampling fails.
    """
    old_frame, old_sub = scene.frame_current, scene.frame_subframe
    shown = [armature] if armature.hide_viewport else []

    def evaluated_at(frame):
        scene.frame_set(int(frame))
        return armature.evaluated_get(depsgraph(scene))

    with keep_pose(armature):
        try:
            for obj in hide:
                obj.hide_viewport = True
            for obj in shown:
                obj.hide_viewport = False
            yield evaluated_at
        finally:
            for obj in hide:
                obj.hide_viewport = False
            for obj in shown:
                obj.hide_viewport = True
            scene.frame_set(old_frame, subframe=old_sub)

"""Sample the armature's pose at frames (channels and evaluated bone heads/tails) for assets."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..pose_state import stepping_frames


def _bone_channels(pose_bone) -> list[tuple[str, tuple[float, ...]]]:
    """(property, values) of every transform channel of a pose bone, per its rotation mode."""
    rot_path = {"QUATERNION": "rotation_quaternion", "AXIS_ANGLE": "rotation_axis_angle"}.get(
        pose_bone.rotation_mode, "rotation_euler")
    return [
        ("location", tuple(pose_bone.location)),
        (rot_path, tuple(getattr(pose_bone, rot_path))),
        ("scale", tuple(pose_bone.scale)),
    ]


@dataclass(frozen=True)
class PoseSample:
    """One sampled pose: the bones' own channels and their evaluated heads and tails."""

    channels: dict  # bone name -> [(property, values), ...]
    heads_w: np.ndarray  # (n_bones, 3) world metres (Blender units)
    tails_w: np.ndarray  # (n_bones, 3)


def sample_poses(scene, armature, frames: Sequence[int]) -> list[PoseSample]:
    """The armature's animated pose at each frame, read from its evaluated copy after ``frame_set``.

    The evaluated copy holds what Blender shows (NLA, drivers and F-curve modifiers included),
    also for a scene that is not the window's and for an armature hidden in viewports (shown while
    sampling). The channels are the pose bones' own (what a pose asset sets; constraints act on
    top of them), the heads and tails the evaluated ones. ``frame_current``, the visibility and
    the pose bones' channels (:func:`..pose_state.keep_pose`) are put back in ``finally``; nothing changes.
    """
    names = [pb.name for pb in armature.pose.bones]
    samples = []
    with stepping_frames(scene, armature) as evaluated_at:
        for frame in frames:
            ev = evaluated_at(frame)
            bones = [ev.pose.bones[name] for name in names]
            world = np.array(ev.matrix_world, dtype=float)
            heads = np.array([pb.head for pb in bones], dtype=float).reshape(-1, 3)
            tails = np.array([pb.tail for pb in bones], dtype=float).reshape(-1, 3)
            samples.append(PoseSample(
                channels={pb.name: _bone_channels(pb) for pb in bones},
                heads_w=heads @ world[:3, :3].T + world[:3, 3],
                tails_w=tails @ world[:3, :3].T + world[:3, 3],
            ))
    return samples

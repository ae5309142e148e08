"""The fast path: pose-bone channels -> local matrices -> forward kinematics in numpy -> world heads,
for the bones on the paths to the mapped role bones only."""

from __future__ import annotations

from collections.abc import Collection

import numpy as np

from ...core.rotations import axis_angle_to_matrix, euler_to_matrix, forward_kinematics, quaternion_to_matrix
from .fcurves import bone_channels, channel
from .rig import path_bones


def _basis_matrices(curves, pb, frames: np.ndarray) -> np.ndarray:
    """(T, 4, 4) local ``T(loc) @ R(rot) @ S(scale)`` of one pose bone."""
    name = pb.name
    t = frames.size
    basis = np.zeros((t, 4, 4))
    mode = pb.rotation_mode
    if mode == "QUATERNION":
        rot = quaternion_to_matrix(channel(curves, name, "rotation_quaternion", pb.rotation_quaternion, frames))
    elif mode == "AXIS_ANGLE":
        rot = axis_angle_to_matrix(channel(curves, name, "rotation_axis_angle", pb.rotation_axis_angle, frames))
    else:
        rot = euler_to_matrix(channel(curves, name, "rotation_euler", pb.rotation_euler, frames), mode)
    scale = channel(curves, name, "scale", pb.scale, frames)
    basis[:, :3, :3] = rot * scale[:, None, :]
    if not pb.bone.use_connect:  # connected bones ignore their location channels
        basis[:, :3, 3] = channel(curves, name, "location", pb.location, frames)
    basis[:, 3, 3] = 1.0
    return basis


def as_matrix(m) -> np.ndarray:
    """A mathutils matrix as a float numpy array."""
    return np.array([list(row) for row in m], dtype=float)


def object_world_matrix(obj) -> np.ndarray:
    """(4, 4) world matrix of an object from its own transform and plain object parents.

    Computed from ``matrix_basis`` (location, rotation, scale and deltas) so it is right even
    before the depsgraph has been updated.
    """
    mat = as_matrix(obj.matrix_basis)
    if obj.parent is not None:
        mat = object_world_matrix(obj.parent) @ as_matrix(obj.matrix_parent_inverse) @ mat
    return mat


def read_fast(armature, names: Collection[str], frames: np.ndarray, progress) -> dict[str, np.ndarray]:
    """World heads ``{bone: (T, 3)}`` of ``names`` at ``frames`` (animation frames), by numpy FK."""
    path = path_bones(armature, names)
    index = {bone.name: i for i, bone in enumerate(path)}
    curves = bone_channels(armature)
    world = object_world_matrix(armature)
    local = []
    for i, bone in enumerate(path):
        rest = as_matrix(bone.matrix_local)  # armature space
        offset = rest if bone.parent is None else np.linalg.inv(as_matrix(bone.parent.matrix_local)) @ rest
        local.append(offset @ _basis_matrices(curves, armature.pose.bones[bone.name], frames))
        if progress is not None:
            progress(0.95 * (i + 1) / len(path))
    pose = forward_kinematics(local, [-1 if b.parent is None else index[b.parent.name] for b in path])
    heads = {}
    for name in names:
        head_obj = pose[index[name]][:, :, 3]  # (T, 4) homogeneous head in armature space
        heads[name] = (head_obj @ world.T)[:, :3]
    return heads

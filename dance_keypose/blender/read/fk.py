"""The fast path: pose-bone channels -> local matrices -> forward kinematics in numpy -> world heads,
for the bones on the paths to the mapped role bones only."""

from __future__ import annotations

from collections.abc import Collection

import numpy as np

from ...core.rotations import (
    affine_compose,
    affine_forward_kinematics,
    axis_angle_to_matrix,
    euler_rows,
    quaternion_to_matrix,
)
from .fcurves import bone_channels, channel
from .rig import path_bones


def _basis_matrices(curves, pb, frames: np.ndarray) -> np.ndarray:
    """(3, 4, T) local ``T(loc) @ R(rot) @ S(scale)`` of one pose bone (the top rows, samples last:
    :func:`.rotations.affine_compose`)."""
    name = pb.name

    def values(prop: str) -> np.ndarray:
        return channel(curves, name, prop, getattr(pb, prop), frames)

    mode = pb.rotation_mode
    if mode == "QUATERNION":
        rot = np.moveaxis(quaternion_to_matrix(values("rotation_quaternion")), 0, -1)
    elif mode == "AXIS_ANGLE":
        rot = np.moveaxis(axis_angle_to_matrix(values("rotation_axis_angle")), 0, -1)
    else:
        rot = euler_rows(values("rotation_euler"), mode)
    basis = np.zeros((3, 4, frames.size))
    basis[:, :3] = rot * values("scale").T[None, :, :]
    if not pb.bone.use_connect:  # connected bones ignore their location channels
        basis[:, 3] = values("location").T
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


#: Frames evaluated at a time. The local and global affine transforms (3 x 4 floats each) of every path
#: bone take about 200 bytes per bone and frame (a whole hour at 120 fps: 1.7 GB for 20 bones); a block of
#: this many frames holds about 130 MB for 20 bones, whatever the take's length. Each block reads
#: the curves' keys again (no copy of them is kept): a take up to this many frames (4.5 min at 120 fps)
#: reads them once. At 16384 frames a 3-minute take at 120 fps read its keys twice: the fast read took
#: 0.50-0.56 s instead of 0.36 s (tools/bench_blender.py, 2026-12-22).
BLOCK_FRAMES = 32768


def read_fast(armature, names: Collection[str], frames: np.ndarray, progress) -> dict[str, np.ndarray]:
    """World heads ``{bone: (T, 3)}`` of ``names`` at ``frames`` (animation frames), by numpy FK,
    :data:`BLOCK_FRAMES` frames at a time (no frame's result depends on the others)."""
    path = path_bones(armature, names)
    index = {bone.name: i for i, bone in enumerate(path)}
    parents = [-1 if b.parent is None else index[b.parent.name] for b in path]
    curves = bone_channels(armature)
    world = object_world_matrix(armature)
    offsets = []
    for bone in path:
        rest = as_matrix(bone.matrix_local)  # armature space
        offsets.append(rest if bone.parent is None else np.linalg.inv(as_matrix(bone.parent.matrix_local)) @ rest)
    heads = {name: np.empty((frames.size, 3)) for name in names}
    for start in range(0, frames.size, BLOCK_FRAMES):
        block = frames[start:start + BLOCK_FRAMES]
        local = [affine_compose(offset[:3], _basis_matrices(curves, armature.pose.bones[bone.name], block))
                 for offset, bone in zip(offsets, path)]
        pose = affine_forward_kinematics(local, parents)
        for name in names:
            head_obj = pose[index[name]][:, 3]  # (3, T) head in armature space
            heads[name][start:start + block.size] = (world[:3, :3] @ head_obj + world[:3, 3:]).T
        if progress is not None:
            progress(0.95 * min(start + BLOCK_FRAMES, frames.size) / max(frames.size, 1))
    return heads

"""The world positions of a BVH take's joints, as Blender's BVH importer places the heads of their bones, read in
blocks of frames (:func:`read_bvh_positions`); the file itself is read by :mod:`.bvh` (the conventions are in its
docstring).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from .bvh import BLOCK_FRAMES, CHANNELS, BvhSkeleton, iter_motion_blocks, read_bvh_skeleton, scale_for_span
from .errors import InvalidInputError
from .rotations import euler_rows

#: y-up BVH axes -> Blender's z-up ones (the importer's default forward -Z, up Y).
Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def chain_of(skeleton: BvhSkeleton, joints: Iterable[str]) -> list[int]:
    """The indices of ``joints`` and all their ancestors, parents first."""
    index = {name: j for j, name in enumerate(skeleton.names)}
    need: set[int] = set()
    for name in joints:
        if name not in index:
            raise InvalidInputError(f"BVH joint {name!r} not found; the file's joints: {', '.join(skeleton.names)}")
        j = index[name]
        while j >= 0 and j not in need:
            need.add(j)
            j = skeleton.parents[j]
    return sorted(need)


def block_positions(skeleton: BvhSkeleton, values: np.ndarray, joints: Iterable[str], *,
                    scale: float) -> dict[str, np.ndarray]:
    """World positions (metres, z up) of ``joints`` for a block of frame values, as Blender's importer places
    the heads of their bones (see the module's docstring).

    Parameters
    ----------
    skeleton : BvhSkeleton
    values : np.ndarray [shape=(n, n_values)], one frame a row
    joints : iterable of str, joint names
    scale : float, metres per file unit

    Returns
    -------
    dict joint name -> np.ndarray [shape=(n, 3)]
    """
    joints = list(joints)
    n = values.shape[0]
    rot: dict[int, np.ndarray] = {}  # world rotations (3, 3, n), y up
    pos: dict[int, np.ndarray] = {}  # world positions (3, n), file units, y up
    for j in chain_of(skeleton, joints):
        names, first = skeleton.channels[j], skeleton.first_value[j]
        angles, order = np.zeros((n, 3)), ""
        local = skeleton.offsets[j][:, None] * np.ones(n)
        if any(CHANNELS[c][0] == "position" for c in names):
            local = np.zeros((3, n))
        for k, c in enumerate(names):
            kind, axis = CHANNELS[c]
            if kind == "position":
                local[axis] = values[:, first + k]
            else:
                angles[:, axis] = np.deg2rad(values[:, first + k])
                order = "XYZ"[axis] + order  # Blender's order: the axis applied first comes first
        r = euler_rows(angles, order) if order else np.broadcast_to(np.eye(3)[:, :, None], (3, 3, n))
        p = skeleton.parents[j]
        if p < 0:
            rot[j], pos[j] = r, local
        else:
            rot[j] = np.einsum("ij...,jk...->ik...", rot[p], r)
            pos[j] = pos[p] + np.einsum("ij...,j...->i...", rot[p], local)
    index = {name: j for j, name in enumerate(skeleton.names)}
    return {name: (Y_UP_TO_Z_UP @ pos[index[name]]).T * float(scale) for name in joints}


@dataclass(frozen=True)
class BvhTake:
    """The joint tracks of a BVH take.

    Attributes
    ----------
    positions : dict key -> np.ndarray [shape=(n_frames, 3)], metres, z up (Blender's world)
    joints : dict key -> joint name, what each track is
    fps : float, ``1 / Frame Time``
    n_frames : int
    scale : float, metres per file unit (detected or given)
    skeleton : BvhSkeleton
    """

    positions: dict[str, np.ndarray]
    joints: dict[str, str]
    fps: float
    n_frames: int
    scale: float
    skeleton: BvhSkeleton


def read_bvh_positions(path, joints: Mapping[str, str], *, scale: float | None = None,
                       block_frames: int = BLOCK_FRAMES,
                       progress: Callable[[float], None] | None = None) -> BvhTake:
    """The world positions of some joints of a BVH take, read in blocks of frames.

    Parameters
    ----------
    path : str or Path
    joints : mapping key -> joint name, e.g. body role -> joint (a role's joint is its bone's head)
    scale : float > 0, optional, metres per file unit; None = detected from the skeleton (:func:`scale_for_span`)
    block_frames : int >= 1, frames read and evaluated at once
    progress : callable(float), optional, fraction of the frames done

    Returns
    -------
    BvhTake

    Raises
    ------
    InvalidInputError
        A bad file (:func:`iter_motion_blocks`), an unknown joint, a bad ``scale``.
    """
    if scale is not None and not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
        raise InvalidInputError(f"scale must be > 0 metres per unit, got {scale!r}")
    if int(block_frames) < 1:
        raise InvalidInputError(f"block_frames must be >= 1, got {block_frames!r}")
    skeleton = read_bvh_skeleton(path)
    chain_of(skeleton, joints.values())  # unknown joints are refused before any frame is read
    scale = scale_for_span(skeleton.span) if scale is None else float(scale)
    out = {key: np.empty((skeleton.n_frames, 3)) for key in joints}
    for start, values in iter_motion_blocks(path, block_frames=int(block_frames)):
        got = block_positions(skeleton, values, set(joints.values()), scale=scale)
        for key, name in joints.items():
            out[key][start:start + values.shape[0]] = got[name]
        if progress is not None:
            progress((start + values.shape[0]) / skeleton.n_frames)
    return BvhTake(positions=out, joints=dict(joints), fps=1.0 / skeleton.frame_time, n_frames=skeleton.n_frames,
                   scale=scale, skeleton=skeleton)

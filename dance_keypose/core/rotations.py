"""Rotation maths in numpy: Euler / quaternion / axis-angle -> matrices, and forward kinematics.

Blender's conventions (so the reader's fast path agrees with Blender's pose evaluation):
Euler order ``"XYZ"`` applies X first (``R = Rz @ Ry @ Rx``) and ``angles[..., 0]`` is always
the X angle; quaternions are ``(w, x, y, z)``; axis-angle rows are ``(angle rad, x, y, z)``.
Pure numpy: the Blender reader and the synthetic dancer both use it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def euler_to_matrix(angles: np.ndarray, order: str) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of Euler angles ``(..., 3)`` in radians, Blender order.

    Parameters
    ----------
    angles : np.ndarray [shape=(..., 3)], radians, (x, y, z) whatever the order
    order : str
        A permutation of ``"XYZ"``: the axis applied first comes first.
    """
    return np.moveaxis(euler_rows(angles, order), (0, 1), (-2, -1))


def euler_rows(angles: np.ndarray, order: str) -> np.ndarray:
    """:func:`euler_to_matrix` with the samples last: ``(3, 3, ...)``."""
    angles = np.asarray(angles, dtype=float)
    lead = angles.shape[:-1]
    m = np.zeros((3, 3) + lead)  # rows first, samples last: each row update is contiguous
    m[0, 0] = m[1, 1] = m[2, 2] = 1.0
    for axis in order:  # R_axis(a) @ m mixes rows j and k only
        i = "XYZ".index(axis)
        j, k = (i + 1) % 3, (i + 2) % 3
        c, s = np.cos(angles[..., i]), np.sin(angles[..., i])
        row_j, row_k = m[j].copy(), m[k]
        m[j] = c * row_j - s * row_k
        m[k] = s * row_j + c * row_k
    return m


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(T, 3, 3)`` of quaternions ``(T, 4)`` as (w, x, y, z), normalised first.

    A zero quaternion becomes (0, 1, 0, 0) — a half turn about x — as in Blender's
    ``normalize_qt``, which the pose evaluation uses.
    """
    norm = np.linalg.norm(q, axis=1, keepdims=True)
    q = np.where(norm > 0, q / np.where(norm > 0, norm, 1.0), np.array([0.0, 1.0, 0.0, 0.0]))
    w, x, y, z = q.T
    m = np.empty((q.shape[0], 3, 3))
    m[:, 0, 0] = 1 - 2 * (y * y + z * z)
    m[:, 0, 1] = 2 * (x * y - w * z)
    m[:, 0, 2] = 2 * (x * z + w * y)
    m[:, 1, 0] = 2 * (x * y + w * z)
    m[:, 1, 1] = 1 - 2 * (x * x + z * z)
    m[:, 1, 2] = 2 * (y * z - w * x)
    m[:, 2, 0] = 2 * (x * z - w * y)
    m[:, 2, 1] = 2 * (y * z + w * x)
    m[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def axis_angle_to_matrix(aa: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(T, 3, 3)`` of (angle rad, x, y, z) rows; a zero axis gives identity."""
    angle = aa[:, 0]
    axis = aa[:, 1:4]
    norm = np.linalg.norm(axis, axis=1)
    ok = norm > 0
    unit = np.where(ok[:, None], axis / np.where(ok, norm, 1.0)[:, None], 0.0)
    half = np.where(ok, angle, 0.0) / 2.0
    q = np.column_stack([np.cos(half), unit * np.sin(half)[:, None]])
    return quaternion_to_matrix(q)


def forward_kinematics(local: Sequence[np.ndarray], parents: Sequence[int]) -> list[np.ndarray]:
    """Global transforms of a joint chain: ``G_j = G_parent(j) @ L_j`` (a root: ``G_j = L_j``).

    Parameters
    ----------
    local : sequence of np.ndarray [shape=(T, 4, 4)]
        Each joint's transform relative to its parent (rest offset @ animated basis).
    parents : sequence of int
        Parent index of each joint, -1 for a root; parents come before their children.

    Returns
    -------
    list of np.ndarray [shape=(T, 4, 4)], one per joint.
    """
    out: list[np.ndarray] = []
    for j, p in enumerate(parents):
        if p >= len(out) and p >= 0:
            raise ValueError(f"joint {j}'s parent {p} does not come before it")
        out.append(local[j] if p < 0 else out[p] @ local[j])
    return out


def affine_compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` of affine transforms stored as their top three rows with the samples last: ``a`` and ``b``
    ``(3, 4, T)`` (or ``a`` ``(3, 4)``, one transform for every sample); returns ``(3, 4, T)``.

    The same as the (T, 4, 4) matrix product, several times faster for 4 x 4 matrices: each entry is a sum of
    whole rows of samples instead of a small product per sample."""
    out = np.einsum("ij...,jk...->ik...", a[:, :3], b)
    out[:, 3] += a[:, 3] if a.ndim == 3 else a[:, 3, None]
    return out


def affine_forward_kinematics(local: Sequence[np.ndarray], parents: Sequence[int]) -> list[np.ndarray]:
    """:func:`forward_kinematics` of affine transforms ``(3, 4, T)`` (:func:`affine_compose`'s layout)."""
    out: list[np.ndarray] = []
    for j, p in enumerate(parents):
        if p >= len(out) and p >= 0:
            raise ValueError(f"joint {j}'s parent {p} does not come before it")
        out.append(local[j] if p < 0 else affine_compose(out[p], local[j]))
    return out

"""Write a :class:`~.dancer.SynthTake` as BVH text (HIERARCHY + MOTION, CMU-like).

Units are the take's **metres** (import with ``global_scale=1`` for a metre scene). The file is
y-up like every BVH file: a take point ``(x, y, z)`` (z up, facing -y) is written as
``(x, z, -y)``, which Blender's BVH importer with its default axes (forward ``-Z``, up ``Y``)
turns back into ``(x, y, z)``. Channels are CMU's: the root has ``Xposition Yposition Zposition
Zrotation Xrotation Yrotation``, every other joint ``Zrotation Xrotation Yrotation`` (degrees).
"""

from __future__ import annotations

import io

import numpy as np

from .dancer import SynthTake, euler_zxy_to_matrix

#: z-up take coordinates -> y-up BVH coordinates: (x, y, z) -> (x, z, -y).
Z_UP_TO_Y_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def matrix_to_euler_zxy(m: np.ndarray) -> np.ndarray:
    """``(..., 3, 3)`` matrices ``Rz @ Rx @ Ry`` -> ``(..., 3)`` angles (Z, X, Y) in degrees."""
    x = np.arcsin(np.clip(m[..., 2, 1], -1.0, 1.0))
    z = np.arctan2(-m[..., 0, 1], m[..., 1, 1])
    y = np.arctan2(-m[..., 2, 0], m[..., 2, 2])
    return np.rad2deg(np.stack([z, x, y], axis=-1))


def _fmt(v) -> str:
    return " ".join(f"{float(a):.6f}" for a in v)


def to_bvh(take: SynthTake) -> str:
    """BVH text of ``take`` (offsets and root positions in metres, y up, ZXY Euler degrees)."""
    if take.rotation_order != "ZXY":
        raise ValueError(f"only ZXY takes are supported, got {take.rotation_order!r}")
    c = Z_UP_TO_Y_UP
    offsets = take.offsets_m @ c.T
    local = euler_zxy_to_matrix(take.rotations_euler_deg)  # (T, J, 3, 3), z-up
    local_y = np.einsum("ab,tjbc,dc->tjad", c, local, c)  # C R C^T, y-up
    euler = matrix_to_euler_zxy(local_y)  # (T, J, 3)
    root = take.root_positions_m @ c.T

    children: dict[int, list[int]] = {}
    for j, p in enumerate(take.parents):
        children.setdefault(p, []).append(j)
    lines: list[str] = ["HIERARCHY"]

    def write(j: int, depth: int) -> None:
        ind = "\t" * depth
        name = take.joint_names[j]
        is_root = take.parents[j] < 0
        lines.append(f"{ind}{'ROOT' if is_root else 'JOINT'} {name}")
        lines.append(f"{ind}{{")
        lines.append(f"{ind}\tOFFSET {_fmt(offsets[j])}")
        if is_root:
            lines.append(f"{ind}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation")
        else:
            lines.append(f"{ind}\tCHANNELS 3 Zrotation Xrotation Yrotation")
        kids = children.get(j, [])
        for k in kids:
            write(k, depth + 1)
        if not kids:
            end = np.asarray(take.end_sites_m.get(name, (0.0, 0.0, 0.05))) @ c.T
            lines.append(f"{ind}\tEnd Site")
            lines.append(f"{ind}\t{{")
            lines.append(f"{ind}\t\tOFFSET {_fmt(end)}")
            lines.append(f"{ind}\t}}")
        lines.append(f"{ind}}}")

    order: list[int] = []

    def visit(j: int) -> None:  # channel order of the MOTION rows = hierarchy order
        order.append(j)
        for k in children.get(j, []):
            visit(k)

    for r in children.get(-1, []):
        write(r, 0)
        visit(r)
    lines.append("MOTION")
    lines.append(f"Frames: {take.n_frames}")
    lines.append(f"Frame Time: {1.0 / take.fps:.8f}")
    cols = [root] + [euler[:, j] for j in order]
    table = np.concatenate(cols, axis=1)
    buf = io.StringIO()
    np.savetxt(buf, table, fmt="%.5f", delimiter=" ")
    return "\n".join(lines) + "\n" + buf.getvalue()

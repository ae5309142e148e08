"""A pose asset's preview: a stick figure drawn in numpy (no GPU), set as the Action's preview."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

PREVIEW_SIZE_PX = 128


def stick_figure_rgba(heads_w, tails_w, parents: Sequence[int], *, lateral=None,
                      size_px: int = PREVIEW_SIZE_PX) -> np.ndarray:
    """Draw a pose as a stick figure, without a GPU.

    Parameters
    ----------
    heads_w, tails_w : np.ndarray [shape=(n_bones, 3)]
        Bone heads and tails in world space (z up).
    parents : sequence of int [len n_bones]
        Parent index of each bone, -1 for roots.
    lateral : array-like [shape=(3,)] or None
        The dancer's left-pointing direction; the figure is seen from the front (image x along
        ``lateral``, image y along z). None = world x.
    size_px : int > 0

    Returns
    -------
    np.ndarray [shape=(size_px * size_px * 4,)] float32
        RGBA rows bottom to top, as ``ImagePreview.image_pixels_float`` expects.
    """
    heads_w = np.asarray(heads_w, dtype=float).reshape(-1, 3)
    tails_w = np.asarray(tails_w, dtype=float).reshape(-1, 3)
    axis = np.array([1.0, 0.0, 0.0]) if lateral is None else np.asarray(lateral, dtype=float).copy()
    axis[2] = 0.0
    norm = float(np.linalg.norm(axis))
    axis = axis / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])
    img = np.zeros((size_px, size_px, 4), dtype=np.float32)
    img[..., :3] = (0.16, 0.17, 0.19)
    img[..., 3] = 1.0
    if heads_w.shape[0] == 0:
        return img.reshape(-1)

    def project(p):
        return np.stack([p @ axis, p[:, 2]], axis=1)

    # One segment per bone from its parent's head (joint to joint), plus leaf bones head -> tail.
    starts, ends = [], []
    has_child = np.zeros(heads_w.shape[0], dtype=bool)
    for i, parent in enumerate(parents):
        if parent >= 0:
            has_child[parent] = True
            starts.append(heads_w[parent])
            ends.append(heads_w[i])
    for i in np.flatnonzero(~has_child):
        starts.append(heads_w[i])
        ends.append(tails_w[i])
    a2, b2 = project(np.array(starts)), project(np.array(ends))
    pts = np.concatenate([a2, b2])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = float(max(hi[0] - lo[0], hi[1] - lo[1], 1e-6))
    margin = 0.1 * size_px
    scale = (size_px - 2 * margin) / span  # px per metre
    centre = (lo + hi) / 2.0

    def to_px(p):
        return (p - centre) * scale + size_px / 2.0

    a_px, b_px = to_px(a2), to_px(b2)
    lengths = np.linalg.norm(b_px - a_px, axis=1)
    n_steps = np.maximum(np.ceil(lengths).astype(int) * 2, 1) + 1
    seg = np.repeat(np.arange(len(n_steps)), n_steps)
    first = np.concatenate([[0], np.cumsum(n_steps)[:-1]])
    t = (np.arange(seg.size) - first[seg]) / (n_steps[seg] - 1.0)  # 0..1 along each segment
    line = a_px[seg] + (b_px[seg] - a_px[seg]) * t[:, None]
    radius = max(1.0, size_px / 96.0)
    r = int(np.ceil(radius))
    oy, ox = np.mgrid[-r:r + 1, -r:r + 1]
    disk = (ox ** 2 + oy ** 2) <= radius ** 2 + 0.25
    offsets = np.stack([ox[disk], oy[disk]], axis=1)
    # the line's pixels once each (two samples per pixel land on the same one), then the pen's disk around each
    centres = np.floor(line).astype(np.int64)
    span = size_px + 2 * r + 1  # a key for every centre the disk can reach the image from
    inside = ((centres >= -r) & (centres < size_px + r)).all(axis=1)
    keys = np.unique((centres[inside, 1] + r) * span + (centres[inside, 0] + r))
    centres = np.stack([keys % span - r, keys // span - r], axis=1)
    pix = (centres[:, None, :] + offsets[None, :, :]).reshape(-1, 2)
    keep = (pix >= 0).all(axis=1) & (pix < size_px).all(axis=1)
    pix = pix[keep]
    img[pix[:, 1], pix[:, 0], :3] = (0.95, 0.72, 0.25)
    return img.reshape(-1)


def set_preview(action, rgba: np.ndarray, size_px: int) -> None:
    preview = action.preview_ensure()
    preview.image_size = (size_px, size_px)
    preview.image_pixels_float.foreach_set(rgba)

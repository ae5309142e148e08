"""F-curves -> values at frames, exactly as Blender evaluates them (numpy where it can), and the
pose bones' animated channels."""

from __future__ import annotations

from collections.abc import Mapping

import bpy
import numpy as np

from .animation import channelbag

#: The pose-bone properties the fast path reads.
BONE_PROPS = ("location", "rotation_euler", "rotation_quaternion", "rotation_axis_angle", "scale")


def _key_array(kps, prop: str, n: int, width: int) -> np.ndarray:
    buf = np.empty(n * width, dtype=np.float32)
    kps.foreach_get(prop, buf)
    return buf.reshape(n, width).astype(float) if width > 1 else buf.astype(float)


#: Below this many Bezier frames per curve, ``FCurve.evaluate`` beats the numpy set-up cost.
NUMPY_BEZIER_MIN_FRAMES = 2000
_F32 = np.float32
_ROOT_MIN, _ROOT_MAX = -1e-10, 1.000001  # Blender's accepted range of the curve parameter


def _first_root(candidates) -> np.ndarray:
    """Per element, the first candidate (rounded to float32 as Blender does) in range, else NaN."""
    out = np.full(np.shape(candidates[0]), np.nan)
    for cand in reversed(candidates):  # the earliest candidate in range wins
        c = np.asarray(cand, dtype=np.float32).astype(float)
        ok = np.isfinite(c) & (c >= _ROOT_MIN) & (c <= _ROOT_MAX)
        out = np.where(ok, c, out)
    return out


def _solve_cubic(c0, c1, c2, c3) -> np.ndarray:
    """Vectorised ``solve_cubic`` of Blender's fcurve.cc: first root in [0, 1] or NaN."""
    with np.errstate(all="ignore"):
        cubic = c3 != 0.0
        c3s = np.where(cubic, c3, 1.0)
        a = c2 / c3s / 3.0
        b = c1 / c3s
        c = c0 / c3s
        p = b / 3.0 - a * a
        q = (2.0 * a * a * a - a * b + c) / 2.0
        d = q * q + p * p * p
        sq = np.sqrt(np.where(d > 0, d, 0.0))
        one = np.cbrt(-q + sq) + np.cbrt(-q - sq) - a  # d > 0: one real root
        t0 = np.cbrt(-q)
        phi = np.arccos(np.clip(-q / np.sqrt(-(p * p * p)), -1.0, 1.0))
        tt = np.sqrt(-p)
        pc = np.cos(phi / 3.0)
        qq = np.sqrt(3.0 - 3.0 * pc * pc)
        three = _first_root([2.0 * tt * pc - a, -tt * (pc + qq) - a, -tt * (pc - qq) - a])
        two = _first_root([2.0 * t0 - a, -t0 - a])
        cubic_root = np.where(d > 0, _first_root([one]), np.where(d == 0, two, three))
        # c3 == 0: quadratic, linear or constant in t (handles at 1/3 and 2/3 give a line)
        disc = c1 * c1 - 4.0 * c2 * c0
        sd = np.sqrt(np.where(disc > 0, disc, 0.0))
        c2s = np.where(c2 != 0, c2, 1.0)
        quad = np.where(disc > 0, _first_root([(-c1 - sd) / (2 * c2s), (-c1 + sd) / (2 * c2s)]),
                        np.where(disc == 0, _first_root([-c1 / (2 * c2s)]), np.nan))
        lin = _first_root([-c0 / np.where(c1 != 0, c1, 1.0)])
        flat = np.where(c0 == 0.0, 0.0, np.nan)
        low = np.where(c2 != 0, quad, np.where(c1 != 0, lin, flat))
    return np.where(cubic, cubic_root, low)


def _bezier_segments(x, y, hl, hr, seg, frames):
    """Blender's Bezier segment evaluation, vectorised (NaN where no root was found).

    Mirrors ``fcurve_eval_keyframes_interpolate``: each handle shortened to the key span as in
    ``BKE_fcurve_correct_bezpart``, ``findzero`` for the curve parameter (coefficients in
    float32, roots in float64), then the cubic in y in float32.
    """
    f32 = lambda v: np.asarray(v, dtype=np.float32)  # noqa: E731
    x1, y1, x4, y4 = f32(x[seg]), f32(y[seg]), f32(x[seg + 1]), f32(y[seg + 1])
    x2, y2 = f32(hr[seg, 0]), f32(hr[seg, 1])
    x3, y3 = f32(hl[seg + 1, 0]), f32(hl[seg + 1, 1])
    h1x, h1y, h2x, h2y = x1 - x2, y1 - y2, x4 - x3, y4 - y3
    span, len1, len2 = x4 - x1, np.abs(h1x), np.abs(h2x)
    with np.errstate(divide="ignore", invalid="ignore"):  # each handle at most one span long
        fac1 = (span / np.where(len1 > 0, len1, _F32(1))).astype(np.float32)
        fac2 = (span / np.where(len2 > 0, len2, _F32(1))).astype(np.float32)
    over1, over2 = len1 > span, len2 > span
    x2, y2 = np.where(over1, x1 - fac1 * h1x, x2), np.where(over1, y1 - fac1 * h1y, y2)
    x3, y3 = np.where(over2, x4 - fac2 * h2x, x3), np.where(over2, y4 - fac2 * h2y, y3)
    t = f32(frames)
    c0 = (x1 - t).astype(float)
    c1 = (_F32(3) * (x2 - x1)).astype(float)
    c2 = (_F32(3) * (x1 - _F32(2) * x2 + x3)).astype(float)
    c3 = (x4 - x1 + _F32(3) * (x2 - x3)).astype(float)
    u = _solve_cubic(c0, c1, c2, c3)
    u = np.asarray(u, dtype=np.float32)  # berekeny, in float32 like Blender
    d0, d1 = y1, _F32(3) * (y2 - y1)
    d2 = _F32(3) * (y1 - _F32(2) * y2 + y3)
    d3 = y4 - y1 + _F32(3) * (y2 - y3)
    with np.errstate(invalid="ignore"):
        values = (d0 + u * d1 + u * u * d2 + u * u * u * d3).astype(float)
    flat = (np.abs(y1 - y4) < np.finfo(np.float32).eps) & (np.abs(y2 - y3) < np.finfo(np.float32).eps) \
        & (np.abs(y3 - y4) < np.finfo(np.float32).eps)
    return np.where(flat, y1.astype(float), values)


class _Keys:
    """An F-curve's key arrays, read once (:func:`evaluate_fcurve` on blocks of frames reuses them)."""

    def __init__(self, fc):
        kps = fc.keyframe_points
        self.kps, self.n = kps, len(kps)
        co = _key_array(kps, "co", self.n, 2) if self.n else np.zeros((0, 2))
        self.x, self.y = co[:, 0], co[:, 1]
        self.increasing = bool(np.all(np.diff(self.x) > 0))
        self.interp = np.empty(self.n, dtype=np.int32)
        if self.n:
            kps.foreach_get("interpolation", self.interp)
            items = kps[0].bl_rna.properties["interpolation"].enum_items
            self.kinds = tuple(items[k].value for k in ("LINEAR", "CONSTANT", "BEZIER"))
        self._handles = None

    def handles(self) -> tuple[np.ndarray, np.ndarray]:
        if self._handles is None:
            self._handles = (_key_array(self.kps, "handle_left", self.n, 2),
                             _key_array(self.kps, "handle_right", self.n, 2))
        return self._handles


def evaluate_fcurve(fc, frames: np.ndarray, *, keys: _Keys | None = None) -> np.ndarray:
    """Values of one F-curve at ``frames`` (shape (T,)), exactly as Blender evaluates it.

    Constant, linear and Bezier segments are computed from the key and handle arrays in numpy
    (one key per frame, as in mocap, is read straight from the keys); other interpolations
    (sine, elastic, ...), linear extrapolation and odd handles go through ``FCurve.evaluate``.
    """
    frames = np.asarray(frames, dtype=float)
    keys = _Keys(fc) if keys is None else keys
    n = keys.n
    evaluate = fc.evaluate

    def slow(at: np.ndarray) -> np.ndarray:
        return np.fromiter((evaluate(f) for f in at.tolist()), dtype=float, count=at.size)

    if n < 2:
        return slow(frames) if n == 0 or fc.extrapolation != "CONSTANT" else np.full(frames.shape, keys.y[0])
    x, y, interp = keys.x, keys.y, keys.interp
    if not keys.increasing:
        return slow(frames)
    lin, const, bez = keys.kinds
    whole = np.all(frames == np.round(frames))
    if np.all(interp[:-1] == lin) and whole and x[0] == round(x[0]) and np.all(np.diff(x) == 1.0) \
            and (fc.extrapolation == "CONSTANT" or (frames.min() >= x[0] and frames.max() <= x[-1])):
        # one linear key per frame (mocap): the value at an integer frame is its key's value
        return y[np.clip(frames - x[0], 0, n - 1).astype(np.intp)]
    seg = np.clip(np.searchsorted(x, frames, side="right") - 1, 0, n - 2)
    kind = interp[seg]
    u = np.clip((frames - x[seg]) / (x[seg + 1] - x[seg]), 0.0, 1.0)
    values = np.where(kind == const, y[seg], y[seg] + u * (y[seg + 1] - y[seg]))
    is_bez = kind == bez
    if np.count_nonzero(is_bez) >= NUMPY_BEZIER_MIN_FRAMES:
        hl, hr = keys.handles()
        values[is_bez] = _bezier_segments(x, y, hl, hr, seg[is_bez], frames[is_bez])
    else:
        values[is_bez] = np.nan  # few frames: FCurve.evaluate is cheaper than the set-up
    other = ~np.isin(kind, (lin, const, bez))
    values[other] = np.nan
    nearest = np.clip(np.searchsorted(x, frames), 1, n - 1)
    nearest = np.where(np.abs(x[nearest - 1] - frames) <= np.abs(x[nearest] - frames), nearest - 1, nearest)
    values = np.where(np.abs(x[nearest] - frames) < 1e-4, y[nearest], values)  # Blender: on a key
    values = np.where(frames >= x[-1], y[-1], values)
    values = np.where(frames <= x[0], y[0], values)
    outside = (frames < x[0]) | (frames > x[-1])
    if fc.extrapolation != "CONSTANT":
        values[outside] = np.nan
    todo = np.isnan(values)
    if todo.any():
        values[todo] = slow(frames[todo])
    return values


def bone_channels(armature) -> dict[tuple[str, str], dict[int, object]]:
    """(bone name, property) -> {array index: F-curve} for the unmuted pose-bone curves."""
    bag = channelbag(armature)
    out: dict[tuple[str, str], dict[int, object]] = {}
    if bag is None:
        return out
    prefix_of = {f'pose.bones["{bpy.utils.escape_identifier(b.name)}"].': b.name for b in armature.data.bones}
    for fc in bag.fcurves:
        if fc.mute or not fc.is_valid:
            continue
        path = fc.data_path
        head, sep, prop = path.rpartition(".")
        bone = prefix_of.get(head + sep)
        if bone is not None and prop in BONE_PROPS:
            out.setdefault((bone, prop), {})[fc.array_index] = fc
    return out


def channel(curves: Mapping[tuple[str, str], Mapping[int, object]], bone: str, prop: str,
            default, frames: np.ndarray, *, cache: dict | None = None) -> np.ndarray:
    """(T, len(default)) values of one pose-bone property, unanimated indices from ``default``.

    ``cache``: a dict kept across calls on blocks of frames, so that each curve's keys are read once.
    """
    default = np.asarray(default, dtype=float)
    values = np.tile(default, (frames.size, 1))
    for index, fc in curves.get((bone, prop), {}).items():
        if index < default.size:
            keys = None
            if cache is not None:
                keys = cache.get((bone, prop, index))
                if keys is None:
                    keys = cache[(bone, prop, index)] = _Keys(fc)
            values[:, index] = evaluate_fcurve(fc, frames, keys=keys)
    return values

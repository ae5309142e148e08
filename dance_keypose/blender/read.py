"""Scene in: armature -> world joint positions (metres), sound strip -> samples, markers -> frames.

Two ways to read joint positions, which agree to 1e-5 m on plain rigs:

* **fast**: evaluate the action's F-curves (linear/constant keys straight from the key arrays,
  anything else with ``FCurve.evaluate``) and do the forward kinematics in numpy, only for the
  bones on the path to the mapped role bones.
* **exact**: step ``scene.frame_set`` over the range and read the evaluated depsgraph, for rigs the
  fast path cannot reproduce (constraints, drivers, IK, NLA, F-curve modifiers, unusual
  inheritance, animated or non-plain parents, a curve parent with Path Animation). Deforming
  meshes are hidden and a rig disabled in viewports is shown while sampling; everything (current
  frame, visibility) is restored in ``finally``, also when reading fails.

States in which Blender itself would not play the keyed animation (Edit Mode, Rest Position,
NLA-only animation with the NLA turned off) are refused with a :class:`SceneError` that names the
setting. Nothing here modifies the user's data.
"""

from __future__ import annotations

import fnmatch
import io
import math
import os
import tempfile
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field

import bpy
import numpy as np

from ..core.errors import AudioError, InvalidInputError, SceneError
from . import timing
from .pose_state import keep_pose

METHODS = ("auto", "fast", "exact")
_BONE_PROPS = ("location", "rotation_euler", "rotation_quaternion", "rotation_axis_angle", "scale")
_OBJECT_TRANSFORM_PROPS = {"location", "rotation_euler", "rotation_quaternion", "rotation_axis_angle",
                           "scale", "delta_location", "delta_rotation_euler",
                           "delta_rotation_quaternion", "delta_scale"}
_EXACT_CONSTRAINT_ANYWHERE = {"IK", "SPLINE_IK"}


# ----------------------------------------------------------------------------- armature


def get_armature(scene, name: str | None = None, *, active=None):
    """The armature object to read.

    Parameters
    ----------
    scene : bpy.types.Scene
    name : str, optional
        Object name. None = the active object (``active``, else the view layer's), or the
        scene's only armature when the active object is not one.
    active : bpy.types.Object, optional

    Raises
    ------
    SceneError
        Not found, not an armature, or no unique choice; the message names the candidates.
    """
    armatures = [o for o in scene.objects if o.type == "ARMATURE"]
    listed = ", ".join(repr(o.name) for o in armatures) or "(none)"
    if name:
        obj = scene.objects.get(name)
        if obj is None:
            raise SceneError(f"scene {scene.name!r} has no object {name!r}; armatures: {listed}")
        if obj.type != "ARMATURE":
            raise SceneError(f"object {name!r} is a {obj.type.lower()}, not an armature; armatures: {listed}")
        return obj
    if active is None:
        view_layer = bpy.context.view_layer if bpy.context.scene == scene else scene.view_layers[0]
        active = view_layer.objects.active
    if active is not None and active.type == "ARMATURE":
        return active
    if len(armatures) == 1:
        return armatures[0]
    what = "no active object" if active is None else f"the active object {active.name!r} is not an armature"
    raise SceneError(f"{what}; select the dancer's armature or name one (armatures in scene "
                     f"{scene.name!r}: {listed})")


def _channelbag(obj):
    ad = obj.animation_data
    if ad is None or ad.action is None:
        return None
    from bpy_extras import anim_utils

    return anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot)


def _nla_strips(obj):
    ad = obj.animation_data
    if ad is None:
        return []
    return [s for t in ad.nla_tracks if not t.mute for s in t.strips if not s.mute]


def _time_remap(scene) -> float:
    """Animation frames per scene frame under Time Stretching (``frame_map_old / frame_map_new``)."""
    return scene.render.frame_map_old / scene.render.frame_map_new


def _curve_key_range(bag) -> tuple[float, float] | None:
    """(first, last) key frame over the F-curves of one channelbag, None without keys."""
    lo, hi = math.inf, -math.inf
    for fc in bag.fcurves:
        n = len(fc.keyframe_points)
        if n:
            co = np.empty(2 * n, dtype=np.float32)
            fc.keyframe_points.foreach_get("co", co)
            lo, hi = min(lo, float(co[0::2].min())), max(hi, float(co[0::2].max()))
    return None if lo > hi else (lo, hi)


def take_frame_range(armature, *, scene=None) -> tuple[int, int]:
    """Inclusive scene frames ``(first, last)`` of the armature's animation.

    From the action's manual frame range when it has one, else from the keys of the slot
    assigned to the armature (other slots of the same action, e.g. a camera's, do not count),
    else from the unmuted NLA strips.

    Parameters
    ----------
    armature : bpy.types.Object
    scene : bpy.types.Scene, optional
        When given, Time Stretching (``render.frame_map_old/new``) is applied: animation frame
        ``a`` plays at scene frame ``a * frame_map_new / frame_map_old``.

    Raises
    ------
    SceneError
        The armature is not animated.
    """
    ad = armature.animation_data
    span = None
    if ad is not None and ad.action is not None:
        action = ad.action
        if action.use_frame_range:
            span = (float(action.frame_start), float(action.frame_end))
        else:
            bag = _channelbag(armature)
            span = _curve_key_range(bag) if bag is not None else None
            if span is None:
                span = tuple(float(v) for v in action.frame_range)
    if span is None:
        strips = _nla_strips(armature)
        if strips:
            span = (min(s.frame_start for s in strips), max(s.frame_end for s in strips))
    if span is None:
        raise SceneError(f"armature {armature.name!r} has no animation (no action, no NLA strips); "
                         f"import or key the dance first")
    remap = 1.0 if scene is None else _time_remap(scene)
    first, last = span[0] / remap, span[1] / remap  # animation frames / (anim frames per scene frame)
    return int(math.floor(first + 1e-6)), int(math.ceil(last - 1e-6))


# ----------------------------------------------------------------------------- take


@dataclass(frozen=True)
class Take:
    """Joint positions of one take.

    Attributes
    ----------
    positions : dict role -> np.ndarray [shape=(T, 3)]
        World-space metres (object transform and scene unit scale applied), z up.
    frames : np.ndarray [shape=(T,)]
        Scene frame of each row (float).
    fps : float
        Effective scene frame rate (frames per second).
    method : {"fast", "exact"}
    reason : str
        Why this method was used (which feature forced the exact path).
    bones : dict role -> bone name
    """

    positions: dict[str, np.ndarray]
    frames: np.ndarray
    fps: float
    method: str
    reason: str
    bones: dict[str, str] = field(default_factory=dict)


def _path_bones(armature, bone_names: Collection[str]) -> list:
    """Bones on the paths from the roots to ``bone_names``, parents before children."""
    bones = armature.data.bones
    chosen = {}
    for name in bone_names:
        bone = bones.get(name)
        if bone is None:
            raise SceneError(f"armature {armature.name!r} has no bone {name!r}")
        while bone is not None and bone.name not in chosen:
            chosen[bone.name] = bone
            bone = bone.parent
    return sorted(chosen.values(), key=lambda b: len(b.parent_recursive))


def _active_constraints(owner) -> list:
    return [c for c in owner.constraints if c.enabled and not getattr(c, "mute", False)
            and c.influence > 0.0]


def _object_exact_reasons(obj, *, own: bool) -> list[str]:
    """Why the object's world matrix is not a constant we can compute (empty = it is)."""
    reasons = []
    label = "the armature object" if own else f"parent object {obj.name!r}"
    if _active_constraints(obj):
        reasons.append(f"{label} has constraints ({', '.join(c.name for c in _active_constraints(obj))})")
    ad = obj.animation_data
    if ad is not None:
        if len(ad.drivers):
            reasons.append(f"{label} has drivers")
        if not own and (ad.action is not None or _nla_strips(obj)):
            reasons.append(f"{label} is animated")
    if obj.parent is not None:
        parent = obj.parent
        if obj.parent_type != "OBJECT":
            reasons.append(f"{label} has a {obj.parent_type.lower()} parent ({parent.name!r})")
        else:
            if parent.type == "CURVE" and parent.data.use_path:  # the child follows the path
                reasons.append(f"{label} is parented to the curve {parent.name!r} with Path Animation")
            reasons.extend(_object_exact_reasons(parent, own=False))
    return reasons


def exact_reasons(armature, bone_names: Collection[str]) -> list[str]:
    """Everything about the rig that the fast path cannot reproduce (empty list = fast is exact).

    Parameters
    ----------
    armature : bpy.types.Object
    bone_names : collection of str
        The bones whose heads are needed; only their ancestors matter (plus IK anywhere).
    """
    reasons = _object_exact_reasons(armature, own=True)
    ad = armature.animation_data
    if ad is None:
        return reasons
    if ad.use_nla and _nla_strips(armature):
        reasons.append("the armature has NLA strips")
    if ad.use_tweak_mode:
        reasons.append("the NLA is in tweak mode")
    if ad.action is not None and (ad.action_influence < 1.0 or ad.action_blend_type != "REPLACE"):
        reasons.append("the action is blended (influence or blend type)")
    if ad.action is not None and ad.action_extrapolation != "HOLD":
        reasons.append(f"action extrapolation is {ad.action_extrapolation}")
    if ad.action is not None and ad.action.use_frame_range and ad.action.use_cyclic:
        reasons.append("the action is cyclic")
    data_ad = armature.data.animation_data
    if data_ad is not None and (len(data_ad.drivers) or data_ad.action is not None):
        reasons.append("the armature data is animated or driven")
    path = _path_bones(armature, bone_names)
    path_names = {b.name for b in path}
    for pb in armature.pose.bones:
        for c in _active_constraints(pb):
            if pb.name in path_names or c.type in _EXACT_CONSTRAINT_ANYWHERE:
                reasons.append(f"bone {pb.name!r} has a {c.type} constraint ({c.name!r})")
    for bone in path:
        if not bone.use_inherit_rotation:
            reasons.append(f"bone {bone.name!r} does not inherit rotation")
        if bone.inherit_scale != "FULL":
            reasons.append(f"bone {bone.name!r} inherits scale as {bone.inherit_scale}")
        if not bone.use_local_location:
            reasons.append(f"bone {bone.name!r} does not use local location")
    if len(ad.drivers):
        reasons.append("the armature has drivers")
    bag = _channelbag(armature)
    if bag is not None:
        for fc in bag.fcurves:
            if len(fc.modifiers) and not fc.mute:
                reasons.append(f"F-curve {fc.data_path}[{fc.array_index}] has modifiers")
                break
        for fc in bag.fcurves:
            if fc.data_path in _OBJECT_TRANSFORM_PROPS and not fc.mute:
                reasons.append("the armature object itself is animated")
                break
    return reasons


def _check_animated(armature) -> None:
    bag = _channelbag(armature)
    ad = armature.animation_data
    if (bag is None or not len(bag.fcurves)) and not _nla_strips(armature):
        if ad is not None and ad.action is not None and bag is None:
            raise SceneError(f"armature {armature.name!r}: its action {ad.action.name!r} has no slot "
                             f"assigned, so it animates nothing; pick a slot in the Action editor")
        raise SceneError(f"armature {armature.name!r} has no animation (no keyed action, no NLA "
                         f"strips); import or key the dance first")
    if (bag is None or not len(bag.fcurves)) and not ad.use_nla:
        raise SceneError(f"armature {armature.name!r} is animated only by NLA strips, but NLA evaluation "
                         f"is turned off (animation_data.use_nla; the checkbox beside the armature in "
                         f"the NLA editor); turn it on so the strips play")


def _check_readable(armature) -> None:
    """Refuse states in which neither path sees the animation the user keyed."""
    if armature.mode == "EDIT":
        raise SceneError(f"armature {armature.name!r} is in Edit Mode, where its pose is not evaluated; "
                         f"leave Edit Mode (Tab) and run again")
    if armature.data.pose_position != "POSE":
        raise SceneError(f"armature {armature.name!r} shows its Rest Position, so the animation has no "
                         f"effect; set Armature > Pose Position to 'Pose Position' and run again")


def read_take(scene, armature, bones: Mapping[str, str], *, frame_range: tuple[int, int] | None = None,
              method: str = "auto", progress: Callable[[float], None] | None = None) -> Take:
    """World joint positions of the mapped bones for every frame of the take.

    Parameters
    ----------
    scene : bpy.types.Scene
    armature : bpy.types.Object
        An animated armature object.
    bones : mapping role -> bone name
        From :func:`dance_keypose.blender.bones.map_bones`.
    frame_range : (int, int), optional
        Inclusive scene frames. Default: :func:`take_frame_range` (Time Stretching applied).
    method : {"auto", "fast", "exact"}
        "auto" takes "fast" unless :func:`exact_reasons` finds something it cannot reproduce.
    progress : callable(float), optional
        Called with the fraction done, 0..1.

    Returns
    -------
    Take

    Raises
    ------
    SceneError
        The armature has no animation, lacks a bone, is in Edit Mode, shows its rest position,
        or (exact path) is not evaluated in the view layer.
    InvalidInputError
        Unknown method or an empty frame range.
    """
    if method not in METHODS:
        raise InvalidInputError(f"method must be one of {METHODS}, got {method!r}")
    _check_readable(armature)
    _check_animated(armature)
    if frame_range is None:
        frame_range = take_frame_range(armature, scene=scene)
    first, last = int(frame_range[0]), int(frame_range[1])
    if last < first:
        raise InvalidInputError(f"frame range {first}..{last} is empty (last < first)")
    frames = np.arange(first, last + 1, dtype=float)
    names = sorted(set(bones.values()))
    _path_bones(armature, names)  # raises on unknown bones
    reasons = exact_reasons(armature, names)
    why = "; ".join(reasons[:5]) + (f"; and {len(reasons) - 5} more" if len(reasons) > 5 else "")
    if method == "auto":
        method = "exact" if reasons else "fast"
        reason = why or "plain rig: F-curves and forward kinematics in numpy"
    elif method == "exact":
        reason = "exact requested" + (f" ({why})" if why else "")
    else:
        reason = "fast requested" + (f" although: {why}" if why else "")
    if method == "fast":
        # time remapping (Time Stretching): the animation at scene frame f is evaluated at
        # f * frame_map_old / frame_map_new (checked against the depsgraph)
        remap = _time_remap(scene)
        heads = _read_fast(armature, names, frames * remap, progress)
    else:
        heads = _read_exact(scene, armature, names, frames, progress)
    unit_m = float(scene.unit_settings.scale_length)  # Blender units -> metres
    positions = {role: heads[bone] * unit_m for role, bone in bones.items()}
    if progress is not None:
        progress(1.0)
    return Take(positions=positions, frames=frames, fps=timing.fps_eff(scene), method=method,
                reason=reason, bones=dict(bones))


# ----------------------------------------------------------------------------- fast path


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


def evaluate_fcurve(fc, frames: np.ndarray) -> np.ndarray:
    """Values of one F-curve at ``frames`` (shape (T,)), exactly as Blender evaluates it.

    Constant, linear and Bezier segments are computed from the key and handle arrays in numpy
    (one key per frame, as in mocap, is read straight from the keys); other interpolations
    (sine, elastic, ...), linear extrapolation and odd handles go through ``FCurve.evaluate``.
    """
    frames = np.asarray(frames, dtype=float)
    kps = fc.keyframe_points
    n = len(kps)
    evaluate = fc.evaluate

    def slow(at: np.ndarray) -> np.ndarray:
        return np.fromiter((evaluate(f) for f in at.tolist()), dtype=float, count=at.size)

    if n < 2:
        return slow(frames) if n == 0 or fc.extrapolation != "CONSTANT" else np.full(frames.shape, float(kps[0].co[1]))
    co = _key_array(kps, "co", n, 2)
    x, y = co[:, 0], co[:, 1]
    if not np.all(np.diff(x) > 0):
        return slow(frames)
    interp = np.empty(n, dtype=np.int32)
    kps.foreach_get("interpolation", interp)
    items = kps[0].bl_rna.properties["interpolation"].enum_items
    lin, const, bez = (items[k].value for k in ("LINEAR", "CONSTANT", "BEZIER"))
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
        hl = _key_array(kps, "handle_left", n, 2)
        hr = _key_array(kps, "handle_right", n, 2)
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


def _bone_channels(armature) -> dict[tuple[str, str], dict[int, object]]:
    """(bone name, property) -> {array index: F-curve} for the unmuted pose-bone curves."""
    bag = _channelbag(armature)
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
        if bone is not None and prop in _BONE_PROPS:
            out.setdefault((bone, prop), {})[fc.array_index] = fc
    return out


def _channel(curves: Mapping[tuple[str, str], Mapping[int, object]], bone: str, prop: str,
             default, frames: np.ndarray) -> np.ndarray:
    """(T, len(default)) values of one pose-bone property, unanimated indices from ``default``."""
    default = np.asarray(default, dtype=float)
    values = np.tile(default, (frames.size, 1))
    for index, fc in curves.get((bone, prop), {}).items():
        if index < default.size:
            values[:, index] = evaluate_fcurve(fc, frames)
    return values


def euler_to_matrix(angles: np.ndarray, order: str) -> np.ndarray:
    """Rotation matrices (T, 3, 3) of Euler angles (T, 3) in radians, Blender order.

    Order 'XYZ' applies X first: ``R = Rz @ Ry @ Rx``; angles[:, 0] is always the X angle.
    """
    t = angles.shape[0]
    m = np.zeros((3, 3, t))  # rows first, frames last: each row update is contiguous
    m[0, 0] = m[1, 1] = m[2, 2] = 1.0
    for axis in order:  # R_axis(a) @ m mixes rows j and k only
        i = "XYZ".index(axis)
        j, k = (i + 1) % 3, (i + 2) % 3
        c, s = np.cos(angles[:, i]), np.sin(angles[:, i])
        row_j, row_k = m[j].copy(), m[k]
        m[j] = c * row_j - s * row_k
        m[k] = s * row_j + c * row_k
    return np.moveaxis(m, 2, 0)


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (T, 3, 3) of quaternions (T, 4) as (w, x, y, z), normalised first.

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
    """Rotation matrices (T, 3, 3) of (angle rad, x, y, z) rows; a zero axis gives identity."""
    angle = aa[:, 0]
    axis = aa[:, 1:4]
    norm = np.linalg.norm(axis, axis=1)
    ok = norm > 0
    unit = np.where(ok[:, None], axis / np.where(ok, norm, 1.0)[:, None], 0.0)
    half = np.where(ok, angle, 0.0) / 2.0
    q = np.column_stack([np.cos(half), unit * np.sin(half)[:, None]])
    return quaternion_to_matrix(q)


def _basis_matrices(armature, curves, pb, frames: np.ndarray) -> np.ndarray:
    """(T, 4, 4) local ``T(loc) @ R(rot) @ S(scale)`` of one pose bone."""
    name = pb.name
    t = frames.size
    basis = np.zeros((t, 4, 4))
    mode = pb.rotation_mode
    if mode == "QUATERNION":
        rot = quaternion_to_matrix(_channel(curves, name, "rotation_quaternion", pb.rotation_quaternion, frames))
    elif mode == "AXIS_ANGLE":
        rot = axis_angle_to_matrix(_channel(curves, name, "rotation_axis_angle", pb.rotation_axis_angle, frames))
    else:
        rot = euler_to_matrix(_channel(curves, name, "rotation_euler", pb.rotation_euler, frames), mode)
    scale = _channel(curves, name, "scale", pb.scale, frames)
    basis[:, :3, :3] = rot * scale[:, None, :]
    if not pb.bone.use_connect:  # connected bones ignore their location channels
        basis[:, :3, 3] = _channel(curves, name, "location", pb.location, frames)
    basis[:, 3, 3] = 1.0
    return basis


def _matrix(m) -> np.ndarray:
    return np.array([list(row) for row in m], dtype=float)


def object_world_matrix(obj) -> np.ndarray:
    """(4, 4) world matrix of an object from its own transform and plain object parents.

    Computed from ``matrix_basis`` (location, rotation, scale and deltas) so it is right even
    before the depsgraph has been updated.
    """
    mat = _matrix(obj.matrix_basis)
    if obj.parent is not None:
        mat = object_world_matrix(obj.parent) @ _matrix(obj.matrix_parent_inverse) @ mat
    return mat


def _read_fast(armature, names: Collection[str], frames: np.ndarray, progress) -> dict[str, np.ndarray]:
    path = _path_bones(armature, names)
    curves = _bone_channels(armature)
    world = object_world_matrix(armature)
    pose: dict[str, np.ndarray] = {}
    for i, bone in enumerate(path):
        rest = _matrix(bone.matrix_local)  # armature space
        if bone.parent is None:
            offset = rest
            parent_pose = None
        else:
            offset = np.linalg.inv(_matrix(bone.parent.matrix_local)) @ rest
            parent_pose = pose[bone.parent.name]
        basis = _basis_matrices(armature, curves, armature.pose.bones[bone.name], frames)
        local = offset @ basis
        pose[bone.name] = local if parent_pose is None else parent_pose @ local
        if progress is not None:
            progress(0.95 * (i + 1) / len(path))
    heads = {}
    for name in names:
        head_obj = pose[name][:, :, 3]  # (T, 4) homogeneous head in armature space
        heads[name] = (head_obj @ world.T)[:, :3]
    return heads


# ----------------------------------------------------------------------------- exact path


def _deforming_meshes(scene, armature) -> list:
    """Visible meshes deformed by ``armature`` that the rig does not depend on."""
    targets = set()
    for owner in [armature, *armature.pose.bones]:
        for c in owner.constraints:
            for attr in ("target", "pole_target"):
                obj = getattr(c, attr, None)
                if obj is not None:
                    targets.add(obj.name)
            for tgt in getattr(c, "targets", ()):  # armature constraint
                if getattr(tgt, "target", None) is not None:
                    targets.add(tgt.target.name)
    meshes = []
    for obj in scene.objects:
        if obj.type != "MESH" or obj.hide_viewport or obj.name in targets:
            continue
        skinned = (obj.parent == armature and obj.parent_type == "ARMATURE") or any(
            m.type == "ARMATURE" and m.object == armature for m in obj.modifiers)
        if skinned:
            meshes.append(obj)
    return meshes


def _depsgraph(scene):
    return (bpy.context.evaluated_depsgraph_get() if bpy.context.scene == scene
            else scene.view_layers[0].depsgraph)


def _not_evaluated_error(scene, armature) -> SceneError:
    view_layer = bpy.context.view_layer if bpy.context.scene == scene else scene.view_layers[0]
    hidden = [c.name for c in armature.users_collection if c.hide_viewport]
    where = (f"its collection {hidden[0]!r} is disabled in viewports" if hidden
             else "its collection is excluded from the view layer or disabled in viewports")
    return SceneError(f"armature {armature.name!r} is not evaluated in view layer {view_layer.name!r} "
                      f"({where}), so its constraints/drivers cannot be sampled; enable the collection "
                      f"(Outliner checkbox and monitor icon) or read with method='fast'")


def _read_exact(scene, armature, names: Collection[str], frames: np.ndarray, progress) -> dict[str, np.ndarray]:
    names = list(names)
    order = {pb.name: i for i, pb in enumerate(armature.pose.bones)}
    idx = np.array([order[n] for n in names])
    n_bones = len(armature.pose.bones)
    buf = np.empty(3 * n_bones, dtype=np.float32)
    out = np.empty((frames.size, len(names), 3))
    frame0, sub0 = scene.frame_current, scene.frame_subframe
    hidden = _deforming_meshes(scene, armature)
    # a rig disabled in viewports is not in the depsgraph: show it while sampling
    shown = [armature] if armature.hide_viewport else []
    step = max(1, frames.size // 50)
    with keep_pose(armature):  # frame_set writes the animated values over an unkeyed pose
        try:
            for obj in hidden:
                obj.hide_viewport = True
            for obj in shown:
                obj.hide_viewport = False
            for i, frame in enumerate(frames.tolist()):
                scene.frame_set(int(frame))
                ev = armature.evaluated_get(_depsgraph(scene))
                if not ev.is_evaluated:
                    raise _not_evaluated_error(scene, armature)
                ev.pose.bones.foreach_get("head", buf)
                world = _matrix(ev.matrix_world)
                heads = buf.reshape(n_bones, 3)[idx].astype(float)
                out[i] = heads @ world[:3, :3].T + world[:3, 3]
                if progress is not None and i % step == 0:
                    progress(0.95 * i / frames.size)
        finally:
            for obj in hidden:
                obj.hide_viewport = False
            for obj in shown:
                obj.hide_viewport = True
            scene.frame_set(frame0, subframe=sub0)
    return {n: out[:, j] for j, n in enumerate(names)}


# ----------------------------------------------------------------------------- sound


def find_sound_strip(scene, name: str | None = None):
    """The sound strip holding the music.

    Parameters
    ----------
    scene : bpy.types.Scene
    name : str, optional
        Strip name. None = the only unmuted sound strip; unmuted Split pieces of one music
        (same sound and timing, :func:`timing.same_music`) count as one, the earliest returned.
        Strips inside meta strips count; a muted meta or channel mutes its strips.

    Raises
    ------
    SceneError
        None, several, or only muted sound strips; the message names them.
    """
    strips = timing.sound_strips(scene)
    listed = ", ".join(f"{s.name!r}{' (muted)' if timing.strip_muted(s) else ''}" for s in strips)
    if name:
        for s in strips:
            if s.name == name:
                return s
        raise SceneError(f"scene {scene.name!r} has no sound strip {name!r}; sound strips: {listed or '(none)'}")
    if not strips:
        raise SceneError(f"scene {scene.name!r} has no sound strip; add the music in the Video Sequencer "
                         f"(Add > Sound) or give an audio file")
    unmuted = [s for s in strips if not timing.strip_muted(s)]
    if not unmuted:
        raise SceneError(f"every sound strip of scene {scene.name!r} is muted: {listed}; unmute the music "
                         f"or choose a strip by name")
    if all(timing.same_music(s, unmuted[0]) for s in unmuted[1:]):
        # one music cut into pieces (Split): the earliest piece stands for all of them
        return min(unmuted, key=lambda s: int(timing.strip_value(s, "frame_final_start")))
    raise SceneError(f"scene {scene.name!r} has several unmuted sound strips: "
                     f"{', '.join(repr(s.name) for s in unmuted)}; choose one by name (sound strip "
                     f"setting) or mute the others")


@dataclass(frozen=True)
class StripAudio:
    """Samples of a sound strip's sound.

    Attributes
    ----------
    samples : np.ndarray [shape=(n, channels), dtype=float32]
        The whole sound file (time 0 = its first sample).
    sr : int
        Sample rate (Hz).
    path : str
        Absolute file path, or ``"<packed>name"`` for packed sounds.
    audible_s : (float, float)
        Audio times (s) that the strip makes heard (trims applied).
    """

    samples: np.ndarray
    sr: int
    path: str
    audible_s: tuple[float, float]


def _decode_aud(path: str) -> tuple[np.ndarray, int]:
    import aud

    sound = aud.Sound(path)
    data = np.asarray(sound.data(), dtype=np.float32)
    return data.reshape(data.shape[0], -1), int(sound.specs[0])


def read_strip_audio(scene, strip) -> StripAudio:
    """Decode a sound strip's sound (file or packed) with soundfile, Blender's ``aud`` as fallback.

    Raises
    ------
    AudioError
        No sound, missing file, or undecodable data; the message names the file.
    """
    import soundfile as sf

    sound = getattr(strip, "sound", None)
    if sound is None:
        raise AudioError(f"strip {strip.name!r} has no sound data")
    packed = sound.packed_file
    if packed is not None:
        data = bytes(packed.data)
        label = f"<packed>{sound.name}"
        try:
            samples, sr = sf.read(io.BytesIO(data), dtype="float32", always_2d=True)
        except Exception as err:  # libsndfile cannot read it: hand a temporary file to aud
            suffix = os.path.splitext(sound.filepath)[1] or ".bin"
            with tempfile.TemporaryDirectory(prefix="dkp-sound-") as tmp:
                tmp_path = os.path.join(tmp, "sound" + suffix)
                with open(tmp_path, "wb") as fh:
                    fh.write(data)
                try:
                    samples, sr = _decode_aud(tmp_path)
                except Exception as err2:
                    raise AudioError(f"cannot decode the packed sound {sound.name!r} of strip "
                                     f"{strip.name!r}: {err}; aud: {err2}") from err2
    else:
        label = bpy.path.abspath(sound.filepath, library=sound.library)
        if not os.path.isfile(label):
            raise AudioError(f"sound file of strip {strip.name!r} is missing: {label!r}")
        try:
            samples, sr = sf.read(label, dtype="float32", always_2d=True)
        except Exception as err:
            try:
                samples, sr = _decode_aud(label)
            except Exception as err2:
                raise AudioError(f"cannot decode {label!r} (strip {strip.name!r}): {err}; aud: {err2}") from err2
    if samples.size == 0:
        raise AudioError(f"sound of strip {strip.name!r} ({label}) has no samples")
    duration_s = samples.shape[0] / sr
    retiming = getattr(strip, "retiming_keys", ())
    content_frames = float(timing.strip_value(strip, "frame_duration"))
    # more than the two end keys = a speed change inside the strip, whatever its total length
    if len(retiming) > 2:
        how = f"{len(retiming)} retiming keys change its speed"
    elif len(retiming) and abs(content_frames - duration_s * timing.fps_eff(scene)) > 1.0:
        how = f"it plays {content_frames:.0f} frames of a {duration_s:.2f} s sound"
    else:
        how = ""
    if how:
        raise AudioError(f"strip {strip.name!r} is retimed ({how}): audio time cannot be mapped to "
                         f"frames; reset its retiming (Strip > Retiming > Reset) or use the original file")
    audible = timing.audible_time_range_s(scene, strip, duration_s=duration_s)
    return StripAudio(samples=np.ascontiguousarray(samples, dtype=np.float32), sr=int(sr), path=label,
                      audible_s=audible)


# ----------------------------------------------------------------------------- markers


def read_beat_markers(scene, pattern: str = "*", *, exclude_names: Collection[str] = ()) -> np.ndarray:
    """Sorted frames (float) of the timeline markers whose name matches the glob ``pattern``.

    Markers named in ``exclude_names`` (the add-on's own) are skipped. Case-sensitive
    ``fnmatch`` syntax (``beat*``, ``b_??``).
    """
    excluded = set(exclude_names)
    frames = [m.frame for m in scene.timeline_markers
              if m.name not in excluded and fnmatch.fnmatchcase(m.name, pattern)]
    return np.sort(np.asarray(frames, dtype=float))

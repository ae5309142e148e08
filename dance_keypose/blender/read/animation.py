"""The armature's animation: its action's channelbag, its NLA strips, its frame range, and the
states in which Blender would not play it (no animation, NLA off, Edit Mode, Rest Position)."""

from __future__ import annotations

import math

import numpy as np

from ...core.errors import SceneError


def channelbag(obj):
    ad = obj.animation_data
    if ad is None or ad.action is None:
        return None
    from bpy_extras import anim_utils

    return anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot)


def nla_strips(obj):
    ad = obj.animation_data
    if ad is None:
        return []
    return [s for t in ad.nla_tracks if not t.mute for s in t.strips if not s.mute]


def time_remap(scene) -> float:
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
            bag = channelbag(armature)
            span = _curve_key_range(bag) if bag is not None else None
            if span is None:
                span = tuple(float(v) for v in action.frame_range)
    if span is None:
        strips = nla_strips(armature)
        if strips:
            span = (min(s.frame_start for s in strips), max(s.frame_end for s in strips))
    if span is None:
        raise SceneError(f"armature {armature.name!r} has no animation (no action, no NLA strips); "
                         f"import or key the dance first")
    remap = 1.0 if scene is None else time_remap(scene)
    first, last = span[0] / remap, span[1] / remap  # animation frames / (anim frames per scene frame)
    return int(math.floor(first + 1e-6)), int(math.ceil(last - 1e-6))


def check_animated(armature) -> None:
    bag = channelbag(armature)
    ad = armature.animation_data
    if (bag is None or not len(bag.fcurves)) and not nla_strips(armature):
        if ad is not None and ad.action is not None and bag is None:
            raise SceneError(f"armature {armature.name!r}: its action {ad.action.name!r} has no slot "
                             f"assigned, so it animates nothing; pick a slot in the Action editor")
        raise SceneError(f"armature {armature.name!r} has no animation (no keyed action, no NLA "
                         f"strips); import or key the dance first")
    if (bag is None or not len(bag.fcurves)) and not ad.use_nla:
        raise SceneError(f"armature {armature.name!r} is animated only by NLA strips, but NLA evaluation "
                         f"is turned off (animation_data.use_nla; the checkbox beside the armature in "
                         f"the NLA editor); turn it on so the strips play")


def check_readable(armature) -> None:
    """Refuse states in which neither path sees the animation the user keyed."""
    if armature.mode == "EDIT":
        raise SceneError(f"armature {armature.name!r} is in Edit Mode, where its pose is not evaluated; "
                         f"leave Edit Mode (Tab) and run again")
    if armature.data.pose_position != "POSE":
        raise SceneError(f"armature {armature.name!r} shows its Rest Position, so the animation has no "
                         f"effect; set Armature > Pose Position to 'Pose Position' and run again")

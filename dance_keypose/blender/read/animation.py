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
    else from the unmuted NLA strips, else (a rig moved only by constraints) from the animated
    objects its constraints follow (:func:`constraint_sources`).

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
        sources = [take_frame_range(source) for source in constraint_sources(armature)]
        if sources:
            span = (min(a for a, _ in sources), max(b for _, b in sources))
    if span is None:
        raise SceneError(f"armature {armature.name!r} has no animation (no action, no NLA strips); "
                         f"import or key the dance first")
    remap = 1.0 if scene is None else time_remap(scene)
    first, last = span[0] / remap, span[1] / remap  # animation frames / (anim frames per scene frame)
    return int(math.floor(first + 1e-6)), int(math.ceil(last - 1e-6))


def _keyed(obj) -> bool:
    """The object has animation of its own: an action slot with F-curves, or unmuted NLA strips."""
    bag = channelbag(obj)
    return (bag is not None and len(bag.fcurves) > 0) or bool(nla_strips(obj))


def _targets(constraint) -> list:
    found = [getattr(constraint, "target", None)]
    found += [t.target for t in getattr(constraint, "targets", ())]  # Armature constraint
    return [t for t in found if t is not None]


def constraint_sources(obj, *, _seen=None) -> list:
    """The animated objects that move ``obj`` through its constraints or its bones' (a retarget rig:
    Copy Transforms to a mocap skeleton), followed through rigs constrained in turn; [] when none."""
    seen = set() if _seen is None else _seen
    seen.add(obj.name)
    owners = [obj, *(getattr(obj.pose, "bones", ()) if obj.pose is not None else ())]
    sources = []
    for owner in owners:
        for c in owner.constraints:
            if not c.enabled or getattr(c, "mute", False) or c.influence <= 0.0:
                continue
            for target in _targets(c):
                if target.name in seen:
                    continue
                seen.add(target.name)
                if _keyed(target):
                    sources.append(target)
                else:
                    sources += constraint_sources(target, _seen=seen)
    return sources


def check_animated(armature) -> None:
    """Refuse an armature that nothing moves (no keys, no NLA strips, no animated constraint target).

    An armature moved only by constraints is animated: the exact path reads it through the depsgraph.
    """
    bag = channelbag(armature)
    ad = armature.animation_data
    if not _keyed(armature) and (ad is None or ad.action is None) and constraint_sources(armature):
        return
    if (bag is None or not len(bag.fcurves)) and not nla_strips(armature):
        if ad is not None and ad.action is not None and bag is None:
            raise SceneError(f"armature {armature.name!r}: its action {ad.action.name!r} has no slot "
                             f"assigned, so it animates nothing; pick a slot in the Action editor")
        raise SceneError(f"armature {armature.name!r} has no animation (no keyed action, no NLA "
                         f"strips, no constraint to an animated object); import or key the dance first")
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

"""What the fast path cannot reproduce: constraints, drivers, NLA, blending, unusual inheritance,
animated or non-plain parents (:func:`exact_reasons`), and the bones on the paths to the roles."""

from __future__ import annotations

from collections.abc import Collection

from ...core.errors import SceneError
from .animation import channelbag, nla_strips

_OBJECT_TRANSFORM_PROPS = {"location", "rotation_euler", "rotation_quaternion", "rotation_axis_angle",
                           "scale", "delta_location", "delta_rotation_euler",
                           "delta_rotation_quaternion", "delta_scale"}
#: Constraints that force the exact path wherever they are (they move bones off the path too).
_EXACT_CONSTRAINT_ANYWHERE = {"IK", "SPLINE_IK"}


def path_bones(armature, bone_names: Collection[str]) -> list:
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
        if not own and (ad.action is not None or nla_strips(obj)):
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


def _bone_exact_reasons(armature, bone_names: Collection[str]) -> list[str]:
    """Constraints on the path bones (or IK anywhere) and inheritance the fast path does not reproduce."""
    reasons = []
    path = path_bones(armature, bone_names)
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
    if ad is None:  # no animation of its own: only constraints (a retarget rig) can move it
        return reasons + _bone_exact_reasons(armature, bone_names)
    if ad.use_nla and nla_strips(armature):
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
    reasons += _bone_exact_reasons(armature, bone_names)
    if len(ad.drivers):
        reasons.append("the armature has drivers")
    bag = channelbag(armature)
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

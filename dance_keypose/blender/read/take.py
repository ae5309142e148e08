"""Armature -> world joint positions of the mapped bones over the take (:func:`read_take`)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from ...core.errors import InvalidInputError, SceneError
from .. import timing
from .animation import channelbag, check_animated, check_readable, take_frame_range, time_remap
from .exact import read_exact
from .fk import read_fast
from .rig import exact_reasons, path_bones

METHODS = ("auto", "fast", "exact")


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
    check_readable(armature)
    check_animated(armature)
    if frame_range is None:
        frame_range = take_frame_range(armature, scene=scene)
    first, last = int(frame_range[0]), int(frame_range[1])
    if last < first:
        raise InvalidInputError(f"frame range {first}..{last} is empty (last < first)")
    frames = np.arange(first, last + 1, dtype=float)
    names = sorted(set(bones.values()))
    path_bones(armature, names)  # raises on unknown bones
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
        remap = time_remap(scene)
        heads = read_fast(armature, names, frames * remap, progress)
    else:
        heads = read_exact(scene, armature, names, frames, progress)
    unit_m = float(scene.unit_settings.scale_length)  # Blender units -> metres
    _check_finite(armature, heads, frames, remap=time_remap(scene))
    positions = {role: heads[bone] * unit_m for role, bone in bones.items()}
    if progress is not None:
        progress(1.0)
    return Take(positions=positions, frames=frames, fps=timing.fps_eff(scene), method=method,
                reason=reason, bones=dict(bones))


def _check_finite(armature, heads: Mapping[str, np.ndarray], frames: np.ndarray, *, remap: float) -> None:
    """Refuse a take with NaN or infinite joint positions, naming the scene frame and the F-curve.

    Raises
    ------
    SceneError
        Naming the first bone and scene frame without a finite position and the F-curve (data
        path and array index) that is not finite there, when one is.
    """
    for bone, xyz in heads.items():
        bad = ~np.all(np.isfinite(xyz), axis=1)
        if not bad.any():
            continue
        frame = float(frames[int(np.argmax(bad))])
        curve = _non_finite_curve(armature, frame * remap)
        where = (f": F-curve {curve.data_path}[{curve.array_index}] is not finite there" if curve is not None
                 else "")
        raise SceneError(f"armature {armature.name!r}: bone {bone!r} has no finite position at scene frame "
                         f"{frame:g}{where}; fix or delete the NaN/infinite keys")


def _non_finite_curve(armature, anim_frame: float):
    """The first unmuted F-curve of the armature's action whose value at ``anim_frame`` is NaN or inf."""
    bag = channelbag(armature)
    for fc in () if bag is None else bag.fcurves:
        if not fc.mute and not np.isfinite(fc.evaluate(anim_frame)):
            return fc
    return None

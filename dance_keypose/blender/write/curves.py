"""The F-curves we build (a channelbag per slot, keys in bulk) and the analysis curves object."""

from __future__ import annotations

from collections.abc import Mapping

import bpy
import numpy as np

from .owned import is_owned, mark_owned

ANALYSIS_NAME = "dkp_analysis"


def new_channelbag(action, idblock_name: str):
    """One slot (for an Object named ``idblock_name``), one layer, one keyframe strip -> (slot, channelbag)."""
    slot = action.slots.new(id_type="OBJECT", name=idblock_name)
    strip = action.layers.new("Layer").strips.new(type="KEYFRAME")
    return slot, strip.channelbag(slot, ensure=True)


def new_fcurve(channelbag, data_path: str, index: int, group):
    """``fcurves.new`` with a group: 5.0+ takes ``group_name``, 4.5 needs ``fc.group`` afterwards."""
    if bpy.app.version >= (5, 0, 0):
        return channelbag.fcurves.new(data_path, index=index, group_name=group.name)
    fcurve = channelbag.fcurves.new(data_path, index=index)
    fcurve.group = group
    return fcurve


def set_keys(fcurve, frames: np.ndarray, values: np.ndarray, *, interpolation: str) -> None:
    """Replace ``fcurve``'s keys by ``(frames[i], values[i])`` in bulk."""
    n = int(frames.size)
    points = fcurve.keyframe_points
    points.add(n)
    co = np.empty(2 * n, dtype=np.float32)
    co[0::2] = frames
    co[1::2] = values
    points.foreach_set("co", co)
    if n == 1:
        points[0].interpolation = interpolation
    else:
        enum = {"CONSTANT": 0, "LINEAR": 1, "BEZIER": 2}[interpolation]
        points.foreach_set("interpolation", np.full(n, enum, dtype=np.int32))
    fcurve.update()


def write_analysis_curves(scene, *, frames, curves: Mapping[str, np.ndarray],
                          descriptions: Mapping[str, str] | None = None) -> tuple[str, str]:
    """An Empty ``dkp_analysis`` whose custom properties are animated by the analysis curves.

    Select it and open the Graph Editor to see, next to the markers, the speed of each part
    (``speed_hand_l`` ..., m/s) and the onset component D(t) (``onset_D``, eq. (3), scaled to 0..1).

    Parameters
    ----------
    frames : array-like [shape=(n,)] float scene frames
    curves : mapping name -> np.ndarray [shape=(n,)]
        One F-curve per entry, keyed LINEAR at ``frames``.
    descriptions : mapping name -> str, optional
        Tooltips of the custom properties.

    Returns
    -------
    (object name, action name)
    """
    frames = np.asarray(frames, dtype=float).reshape(-1)
    curves = {name: np.asarray(values, dtype=float).reshape(-1) for name, values in curves.items()}
    for name, values in curves.items():
        if values.size != frames.size:
            raise ValueError(f"curve {name!r} has {values.size} values for {frames.size} frames")
    obj = bpy.data.objects.new(ANALYSIS_NAME, None)
    action = bpy.data.actions.new(ANALYSIS_NAME)
    try:
        _fill_analysis(scene, obj, action, frames, curves, descriptions or {})
    except BaseException:  # nothing half-written stays behind
        bpy.data.objects.remove(obj)
        bpy.data.actions.remove(action)
        raise
    return obj.name, action.name


def _fill_analysis(scene, obj, action, frames, curves, descriptions) -> None:
    obj.empty_display_size = 0.1
    obj.hide_render = True
    mark_owned(obj, scene)
    mark_owned(action, scene)
    scene.collection.objects.link(obj)
    for name in curves:
        obj[name] = 0.0
        try:
            obj.id_properties_ui(name).update(description=descriptions.get(name, name))
        except (AttributeError, TypeError):  # pragma: no cover - very old API
            pass
    slot, channelbag = new_channelbag(action, obj.name)
    group = channelbag.groups.new("Dance analysis")
    for name, values in curves.items():
        set_keys(new_fcurve(channelbag, f'["{name}"]', 0, group), frames, values, interpolation="LINEAR")
    obj.animation_data_create()
    obj.animation_data.action = action
    obj.animation_data.action_slot = slot


def analysis_curve_at(scene, object_name: str, name: str, frames) -> np.ndarray | None:
    """Our analysis curve ``name`` (e.g. ``onset_D``) of the object ``object_name`` at scene
    ``frames`` (0 outside its keys), or None when there is no such curve of ours.

    A run that reuses or adjusts the kept beats does not read the audio again: it carries D(t)
    over from the previous run's curve this way.
    """
    obj = bpy.data.objects.get(object_name) if object_name else None
    ad = obj.animation_data if obj is not None and is_owned(obj, scene) else None
    if ad is None or ad.action is None:
        return None
    from bpy_extras.anim_utils import action_get_channelbag_for_slot

    bag = action_get_channelbag_for_slot(ad.action, ad.action_slot)
    fcurve = None if bag is None else bag.fcurves.find(f'["{name}"]')
    if fcurve is None or not len(fcurve.keyframe_points):
        return None
    co = np.empty(2 * len(fcurve.keyframe_points), dtype=np.float32)
    fcurve.keyframe_points.foreach_get("co", co)
    return np.interp(np.asarray(frames, dtype=float), co[0::2], co[1::2], left=0.0, right=0.0)

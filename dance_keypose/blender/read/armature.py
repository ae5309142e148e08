"""Which armature is the dancer: the one named, the active one, or the scene's only one.

:func:`find_armature` is the one choice; the run raises its reason (:func:`get_armature`) and
the operators' poll shows it.
"""

from __future__ import annotations

import bpy

from ...core.errors import SceneError


def find_armature(scene, name: str | None = None, *, active=None) -> tuple[object | None, str | None]:
    """The armature object to read, or why there is none: ``(armature, None)`` or ``(None, why)``.

    Parameters
    ----------
    scene : bpy.types.Scene
    name : str, optional
        Object name. None = the active object (``active``, else the view layer's), or the
        scene's only armature when the active object is not one.
    active : bpy.types.Object, optional
    """
    armatures = [o for o in scene.objects if o.type == "ARMATURE"]
    listed = ", ".join(repr(o.name) for o in armatures) or "(none)"
    if name:
        obj = scene.objects.get(name)
        if obj is None:
            return None, f"scene {scene.name!r} has no object {name!r}; armatures: {listed}"
        if obj.type != "ARMATURE":
            return None, f"object {name!r} is a {obj.type.lower()}, not an armature; armatures: {listed}"
        return obj, None
    if active is None:
        view_layer = bpy.context.view_layer if bpy.context.scene == scene else scene.view_layers[0]
        active = view_layer.objects.active
    if active is not None and active.type == "ARMATURE":
        return active, None
    if len(armatures) == 1:
        return armatures[0], None
    if not armatures:
        return None, (f"scene {scene.name!r} has no armature: import the dancer's take (File > Import > "
                      f"Motion Capture (.bvh)) or add its rig")
    what = "no active object" if active is None else f"the active object {active.name!r} is not an armature"
    return None, (f"{what}; select the dancer's armature or name one (armatures in scene "
                  f"{scene.name!r}: {listed})")


def get_armature(scene, name: str | None = None, *, active=None):
    """The armature object to read (:func:`find_armature`).

    Raises
    ------
    SceneError
        Not found, not an armature, none in the scene, or no unique choice; the message names
        the candidates.
    """
    armature, why = find_armature(scene, name, active=active)
    if armature is None:
        raise SceneError(why)
    return armature

"""Ownership: what this add-on wrote carries our mark, and only marked, listed IDs are removed."""

from __future__ import annotations

from collections.abc import Collection

import bpy

OWNED_KEY = "dance_keypose_owned"
SCENE_KEY = "dance_keypose_scene"


def mark_owned(idblock, scene) -> None:
    idblock[OWNED_KEY] = True
    idblock[SCENE_KEY] = scene.name


def is_owned(idblock, scene=None) -> bool:
    """True when ``idblock`` was written by this add-on (for ``scene`` when given).

    Written for ``scene`` means marked with its name, or with the name of a scene that no longer
    exists (``scene`` was renamed since); a copy of the scene (Full Copy) keeps its hands off the
    original's assets.
    """
    if not bool(idblock.get(OWNED_KEY, False)):
        return False
    if scene is None:
        return True
    written_for = idblock.get(SCENE_KEY)
    return written_for == scene.name or written_for not in bpy.data.scenes


def remove_owned(scene, *, action_names: Collection[str] = (), object_names: Collection[str] = ()) -> int:
    """Remove our Actions and Objects among the listed names; return how many were removed.

    An ID is removed only when its name is listed *and* it carries our ownership mark for this
    scene, so a user's copy of one of our assets (renamed by Blender to ``.001``) or their own
    asset of the same name survives.
    """
    removed = 0
    for name in object_names:
        obj = bpy.data.objects.get(name)
        if obj is not None and is_owned(obj, scene):
            action = obj.animation_data.action if obj.animation_data else None
            bpy.data.objects.remove(obj)
            removed += 1
            if action is not None and is_owned(action, scene) and action.users == 0:
                bpy.data.actions.remove(action)
                removed += 1
    for name in action_names:
        action = bpy.data.actions.get(name)
        if action is not None and is_owned(action, scene):
            bpy.data.actions.remove(action)
            removed += 1
    return removed

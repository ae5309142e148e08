"""Register the add-on: properties, operators, panels and ``blender --command dance_keypose``."""

from __future__ import annotations

import bpy

from . import operators, panels, properties

CLASSES = operators.CLASSES + panels.CLASSES
_register_classes, _unregister_classes = bpy.utils.register_classes_factory(CLASSES)


def _blender_command():
    """``cli.blender_command`` (the ``--command`` callback) when it is part of the package."""
    try:
        from .cli import blender_command
    except ImportError:
        return None
    return blender_command


@bpy.app.handlers.persistent
def _catalogs_on_save(*args) -> None:
    """``save_pre``: pose assets made before the file had a path get their take's catalog now."""
    from .blender import write

    path = args[0] if args and isinstance(args[0], str) else bpy.data.filepath
    write.assign_missing_catalogs(path)


def register() -> None:
    # the property group first (idempotent: the command line may have registered it already)
    properties.register()
    _register_classes()
    if _catalogs_on_save not in bpy.app.handlers.save_pre:
        bpy.app.handlers.save_pre.append(_catalogs_on_save)
    command = _blender_command()
    if command is not None:
        command.register()


def unregister() -> None:
    command = _blender_command()
    if command is not None:
        command.unregister()
    if _catalogs_on_save in bpy.app.handlers.save_pre:
        bpy.app.handlers.save_pre.remove(_catalogs_on_save)
    _unregister_classes()
    properties.unregister()

"""Register the add-on: properties, operators, panels and ``blender --command dance_keypose``;
``properties_registered()``: only the properties, for the length of a script's ``with``."""

from __future__ import annotations

import contextlib

import bpy

from . import operators, panels, properties
from .blender import write

CLASSES = operators.CLASSES + panels.CLASSES
_register_classes, _unregister_classes = bpy.utils.register_classes_factory(CLASSES)


def _blender_command():
    """``cli.blender_command`` (the ``--command`` callback) when it is part of the package."""
    try:
        from .cli import blender_command
    except ImportError:
        return None
    return blender_command


def register() -> None:
    # the property group first (idempotent: the command line may have registered it already)
    properties.register()
    _register_classes()
    panels.register_headers()  # the Timeline has no sidebar: a popover in its header
    write.ensure_save_handler()  # catalogs are defined beside the .blend when it is saved
    command = _blender_command()
    if command is not None:
        command.register()


def unregister() -> None:
    command = _blender_command()
    if command is not None:
        command.unregister()
    write.remove_save_handler()
    panels.unregister_headers()
    _unregister_classes()
    properties.unregister()


@contextlib.contextmanager
def properties_registered():
    """``Scene.dance_keypose`` (and the catalog save handler) for a script or test that calls
    ``dance_keypose.blender.run`` without the add-on enabled; removed again on exit.

    A no-op when the add-on (or an outer ``with``) registered them already. The bpy module of
    Blender 4.5 can hang at exit with our properties left registered, hence the explicit scope::

        with properties_registered():
            result = run.detect_key_poses_in_scene(bpy.context.scene, RunOptions())
    """
    if hasattr(bpy.types.Scene, "dance_keypose"):
        yield
        return
    properties.register()
    write.ensure_save_handler()
    try:
        yield
    finally:
        write.remove_save_handler()
        properties.unregister()

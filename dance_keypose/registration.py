"""Register the add-on's UI: properties, operators and panels (``blender --command dance_keypose`` is
offered by the package's ``register()``: the UI never imports the command line);
``properties_registered()`` (:mod:`.blender.properties`, re-exported): only the properties, for a script's ``with``.

Registration imports no numpy/scipy analysis: the operators import it when they first run.
"""

from __future__ import annotations

import bpy

from . import grid_operator, operators, panels
from .blender import properties, write
from .blender.properties import properties_registered  # noqa: F401  (scripts and tests import it here)

CLASSES = operators.CLASSES + grid_operator.CLASSES + panels.CLASSES
_register_classes, _unregister_classes = bpy.utils.register_classes_factory(CLASSES)


def register() -> None:
    # the property group first (idempotent: the command line may have registered it already)
    properties.register()
    _register_classes()
    panels.register_headers()  # the Timeline has no sidebar: a popover in its header
    write.ensure_save_handler()  # catalogs are defined beside the .blend when it is saved


def unregister() -> None:
    write.remove_save_handler()
    panels.unregister_headers()
    _unregister_classes()
    properties.unregister()

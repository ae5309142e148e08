"""What ``detect`` needs before it starts: the bpy module, and matplotlib for ``--figure``; one line each,
naming the extra to install, before any take is read (a newcomer's ``pip install .`` has neither)."""

from __future__ import annotations

import importlib.util
import sys


def importable(name: str) -> bool:
    """True when ``import name`` would find the module (without importing it)."""
    if name in sys.modules:
        return sys.modules[name] is not None
    return importlib.util.find_spec(name) is not None


def missing(*, figure: bool) -> str | None:
    """Why ``detect`` cannot run here (one line), or None."""
    if not importable("bpy"):
        return ("detect reads Blender scenes and needs Blender's bpy module: pip install '.[blender]' "
                "(or run it inside Blender: blender -b --command dance_keypose detect ...)")
    if figure and not importable("matplotlib"):
        return "--figure needs matplotlib: pip install '.[figures]', or drop --figure"
    return None

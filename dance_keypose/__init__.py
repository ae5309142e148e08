"""dance_keypose: beats from the music, key poses from the motion (Shiratori et al. 2004).

This module imports nothing from Blender at module level, so the pure core
(`dance_keypose.core`) and the `beats` command run in plain Python.
"""

from __future__ import annotations


def register() -> None:
    """Register the add-on's properties, operators, panels and ``blender --command dance_keypose``."""
    from . import registration

    registration.register()
    command = _blender_command()
    if command is not None:
        command.register()


def unregister() -> None:
    from . import registration

    command = _blender_command()
    if command is not None:
        command.unregister()
    registration.unregister()


def _blender_command():
    """``cli.blender_command`` (the ``--command`` callback) when it is part of the package."""
    try:
        from .cli import blender_command
    except ImportError:
        return None
    return blender_command

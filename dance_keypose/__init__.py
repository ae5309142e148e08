"""dance_keypose: beats from the music, key poses from the motion (Shiratori et al. 2004).

This module imports nothing from Blender at module level, so the pure core
(`dance_keypose.core`) and the `beats` command run in plain Python.
"""

from __future__ import annotations


def register() -> None:
    """Register the add-on's properties, operators, panels and command-line command."""
    from . import registration

    registration.register()


def unregister() -> None:
    from . import registration

    registration.unregister()

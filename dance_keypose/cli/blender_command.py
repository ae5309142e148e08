"""``blender -b SCENE.blend --command dance_keypose detect ...``.

Registered by the add-on (``registration.register()``) through
``bpy.utils.register_cli_command``. Blender hands the callback every argument
after the command name, so ``detect ...`` reaches the same parser and the same
function as ``python -m dance_keypose detect ...``; with no SCENE.blend the
file Blender has open is analysed.
"""

from __future__ import annotations

from collections.abc import Sequence

from . import main

#: The command name after ``blender --command``.
COMMAND = "dance_keypose"
PROG = f"blender --command {COMMAND}"

_handle = None


def command(argv: Sequence[str]) -> int:
    """The callback: the bpy-module command line, under Blender's name for it."""
    return main(list(argv), prog=PROG)


def register() -> None:
    """Offer ``blender --command dance_keypose``."""
    global _handle
    import bpy

    if _handle is None:
        _handle = bpy.utils.register_cli_command(COMMAND, command)


def unregister() -> None:
    global _handle
    import bpy

    if _handle is not None:
        bpy.utils.unregister_cli_command(_handle)
        _handle = None

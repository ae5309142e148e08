"""Stands in for ``{blender}`` when a compiled Flamenco task runs on this machine (the bpy module).

    python blender_standin.py -b --factory-startup --addons MODULE --command dance_keypose ARGS...

Checks the arguments the way Blender reads them — ``-b`` and ``--factory-startup`` before
``--addons``, the add-on a ``bl_ext.<repository>.dance_keypose`` module (or ``dance_keypose``),
``--command`` last, taking every argument after its name — then runs the command Blender would
call: :func:`dance_keypose.cli.blender_command.command` with ARGS. Exit status: the command's,
2 for arguments Blender would not read this way.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))


def parse(argv: list[str]) -> tuple[str, list[str]]:
    """``(add-on module, command arguments)``; raises SystemExit(2) for anything else."""
    if "--command" not in argv:
        sys.exit("blender_standin: no --command")
    at = argv.index("--command")
    before, command = argv[:at], argv[at + 1:]
    if before[:2] != ["-b", "--factory-startup"] or len(before) != 4 or before[2] != "--addons":
        sys.exit(f"blender_standin: expected -b --factory-startup --addons MODULE before --command, got {before}")
    module = before[3]
    if "," in module or not (module == "dance_keypose" or
                             (module.startswith("bl_ext.") and module.endswith(".dance_keypose")
                              and module.count(".") == 2)):
        sys.exit(f"blender_standin: --addons {module!r} is not the dance_keypose extension")
    if not command or command[0] != "dance_keypose":
        sys.exit(f"blender_standin: --command {command[:1]} is not dance_keypose")
    return module, command[1:]


def main(argv: list[str]) -> int:
    _, args = parse(argv)
    import bpy  # noqa: F401 - the bpy module is the Blender here

    from dance_keypose.cli.blender_command import command

    return int(command(args) or 0)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

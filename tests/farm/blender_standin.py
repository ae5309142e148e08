"""Stands in for ``{blender}`` when a compiled Flamenco task runs on this machine (the bpy module).

    python blender_standin.py -b -y -b --factory-startup --addons MODULE --command dance_keypose ARGS...

Checks the arguments the way Blender reads them — ``-b``, ``--factory-startup`` and ``--addons``
(with ``-y`` from Flamenco's default ``{blenderArgs}``) before ``--command``, the add-on a
``bl_ext.<repository>.dance_keypose`` module (the repository's package stands in for the
installed extension), ``--command`` last, taking every argument after its name — then runs the
command Blender would call: :func:`dance_keypose.cli.blender_command.command` with ARGS. Exit status: the command's,
2 for arguments Blender would not read this way.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))


#: Blender options the farm's command line may hold before ``--command``: flag -> takes a value.
#: (``-y`` comes with Flamenco's default ``{blenderArgs}``, ``-b -y``.)
KNOWN = {"-b": False, "--background": False, "-y": False, "--enable-autoexec": False,
         "--factory-startup": False, "--addons": True}


def parse(argv: list[str]) -> tuple[str, list[str]]:
    """``(add-on module, command arguments)``; raises SystemExit(2) for anything else."""
    if "--command" not in argv:
        sys.exit("blender_standin: no --command")
    at = argv.index("--command")
    before, command = argv[:at], argv[at + 1:]
    seen, module, i = set(), None, 0
    while i < len(before):
        flag = before[i]
        if flag not in KNOWN:
            sys.exit(f"blender_standin: {flag!r} is not an option of this command line ({before})")
        if KNOWN[flag]:
            if i + 1 >= len(before):
                sys.exit(f"blender_standin: {flag} needs a value")
            module = before[i + 1]
            i += 1
        seen.add({"--background": "-b"}.get(flag, flag))
        i += 1
    if not {"-b", "--factory-startup", "--addons"} <= seen:
        sys.exit(f"blender_standin: expected -b, --factory-startup and --addons MODULE before --command, got {before}")
    if not (module.startswith("bl_ext.") and module.endswith(".dance_keypose") and module.count(".") == 2):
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

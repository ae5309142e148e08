"""Command line: ``python -m dance_keypose <command> ...`` (installed: ``dance-keypose <command> ...``).

Each sub-command lives in its own module with ``add_parser(subparsers)`` and
``run(args) -> int``. Building the parser imports neither numpy, scipy nor bpy (a
sub-command's help that needs them is built when printed); ``detect`` imports ``bpy``
and the analysis when a take runs. Exit codes: 0 success, 1 a take/file failed,
2 bad usage, 130/143 stopped by SIGINT/SIGTERM.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from ..core.errors import DanceKeyposeError

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2
#: Ctrl-C (SIGINT) outside a take: 128 + SIGINT, as shells report it.
EXIT_INTERRUPTED = 130


class _Parser(argparse.ArgumentParser):
    """argparse with bad usage reported as one line (plus where to look), exit 2, and an
    ``epilog`` that may be a function (called when the help is printed)."""

    def error(self, message: str):
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")

    def format_help(self) -> str:
        if callable(self.epilog):
            self.epilog = self.epilog()
        return super().format_help()


def build_parser(prog: str = "python -m dance_keypose") -> argparse.ArgumentParser:
    from . import beats, detect, merge

    parser = _Parser(
        prog=prog,
        description="Beats from the music and key poses from the motion (Shiratori et al., VSMM 2004).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in (beats, detect, merge):  # merge: ``summary merge``
        module.add_parser(sub)
    return parser


def program_name(argv0: str | None = None) -> str:
    """How the user called us, for help and errors: the installed ``dance-keypose`` command by its
    name, anything else (``python -m dance_keypose``, a script that calls :func:`main`) as
    ``python -m dance_keypose``."""
    path = (sys.argv[0] if sys.argv else "") if argv0 is None else argv0
    name = path.replace("\\", "/").rsplit("/", 1)[-1]  # either separator: also a Windows launcher
    for suffix in (".exe", "-script.py", ".py"):  # pip's Windows launchers
        name = name.removesuffix(suffix)
    return "dance-keypose" if name == "dance-keypose" else "python -m dance_keypose"


def main(argv: Sequence[str] | None = None, *, prog: str | None = None) -> int:
    """The command line (``prog``: the name in help and errors; default :func:`program_name`)."""
    parser = build_parser(prog or program_name())
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help (0) or bad usage (2)
        return int(exc.code or 0)
    try:
        return int(args.run(args) or 0)
    except DanceKeyposeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED

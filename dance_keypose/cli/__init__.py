"""Command line: ``python -m dance_keypose <command> ...`` (installed: ``dance-keypose <command> ...``).

Each sub-command lives in its own module with ``add_parser(subparsers)`` and
``run(args) -> int``. Building the parser imports neither numpy, scipy nor bpy (a
sub-command's help that needs them is built when printed); ``detect`` imports ``bpy``
and the analysis when a take runs (``analyse`` and ``beats`` never import it). Exit codes: 0 success,
1 a take/file failed, 2 bad usage, 129/130/143 stopped by SIGHUP/SIGINT/SIGTERM. The installed ``dance-keypose``
command and ``python -m dance_keypose`` both end through :func:`console`.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Sequence

from ..core.errors import DanceKeyposeError
from .exits import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_OK, EXIT_OUTPUT_CLOSED, EXIT_USAGE
from .stdout import say, stdout_gone

__all__ = ["EXIT_FAILED", "EXIT_INTERRUPTED", "EXIT_OK", "EXIT_OUTPUT_CLOSED", "EXIT_USAGE", "build_parser", "console",
           "main", "program_name", "say"]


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
    from . import analyse, beats, detect, merge

    parser = _Parser(
        prog=prog,
        description="Beats from the music and key poses from the motion (Shiratori et al., VSMM 2004).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in (analyse, beats, detect, merge):  # merge: ``summary merge``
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
    code = _main(argv, prog=prog)
    if argv is None and prog is None and program_name() == "dance-keypose":
        # the installed command, through a console script written before [project.scripts] named
        # console(): end as console() does (bpy 4.5's exit can hang)
        _leave(code)
    return code


def _main(argv: Sequence[str] | None, *, prog: str | None) -> int:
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
    except BrokenPipeError:  # the reader of stdout went away (`| head`): nothing more to tell it
        stdout_gone()
        return EXIT_OUTPUT_CLOSED


def console() -> None:
    """The entry of ``dance-keypose`` (``[project.scripts]``) and ``python -m dance_keypose``: run
    :func:`main`, then exit with its status.

    Late signals are ignored (the work is done and reported). On bpy 4.5 the process leaves with
    ``os._exit``: after opening a file with a Python-expression driver its exit teardown can hang for
    ever; the results and messages are written by then, as the batch workers do.
    """
    _leave(main())


def _leave(code: int) -> None:
    """Exit with ``code``: late signals ignored; ``os._exit`` on bpy < 5 (see :func:`console`)."""
    for signum in (signal.SIGINT, signal.SIGTERM, *((signal.SIGHUP,) if hasattr(signal, "SIGHUP") else ())):
        signal.signal(signum, signal.SIG_IGN)
    bpy = sys.modules.get("bpy")
    if bpy is not None and bpy.app.version < (5, 0, 0):
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except OSError:
                pass
        os._exit(code)
    sys.exit(code)

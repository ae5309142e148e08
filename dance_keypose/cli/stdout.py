"""Standard output that may go away: ``| head`` closing the pipe, a terminal closed under a batch."""

from __future__ import annotations

import os
import sys


def say(*args, **kwargs) -> None:
    """``print`` to stdout that survives its reader going away (``| head``, a closed terminal): the
    rest of the output is dropped and the run goes on (a batch still writes its summary)."""
    try:
        print(*args, **kwargs)
    except OSError:  # BrokenPipeError, or EIO from a terminal that was closed
        stdout_gone()


def stdout_gone() -> None:
    """Send the rest of stdout to the null device (Python's own flush at exit would fail again)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass

"""SIGINT/SIGTERM/SIGHUP while a take runs: stop the analysis at once, never a write half done.

:func:`catch` installs a handler that raises :class:`Interrupted` in the analysis and
only notes the signal while the take writes its files (:func:`writing`); the take then
finishes writing and ends normally. The exit status of an interrupted command is
``128 + signal`` (130 for SIGINT / Ctrl-C, 143 for SIGTERM, 129 for SIGHUP), as shells report it.
"""

from __future__ import annotations

import contextlib
import os
import signal
from collections.abc import Iterator

from .locks import release_all

#: The signals that stop a run: Ctrl-C, ``kill``, and a closed terminal or ssh session (SIGHUP,
#: where the platform has it), each with its summary.
SIGNALS = (signal.SIGINT, signal.SIGTERM, *((signal.SIGHUP,) if hasattr(signal, "SIGHUP") else ()))
_state = {"writing": 0, "pending": None, "exit_now": False, "say": None, "stderr": None}


class Interrupted(BaseException):
    """A take was stopped by a signal (a BaseException, like KeyboardInterrupt: no handler swallows it)."""

    def __init__(self, signum: int):
        super().__init__(f"interrupted by {signal.Signals(signum).name}")
        self.signum = signum


def exit_status(signum: int) -> int:
    """``128 + signum``: 130 for SIGINT, 143 for SIGTERM."""
    return 128 + int(signum)


def signal_name(signum: int) -> str:
    return signal.Signals(signum).name


def _handler(signum, frame) -> None:
    if _state["writing"]:
        _state["pending"] = signum
        return
    if _state["exit_now"]:
        if _state["say"]:  # to the real stderr: Blender's output may be held back just now
            os.write(_state["stderr"], f"{_state['say']} (interrupted by {signal_name(signum)})\n".encode())
        release_all()  # nothing was written yet: only the take's lock file to tidy
        os._exit(exit_status(signum))
    raise Interrupted(signum)


@contextlib.contextmanager
def catch(signals=SIGNALS, *, exit_now: bool = False, say: str | None = None) -> Iterator[None]:
    """Within the block, ``signals`` raise :class:`Interrupted`, deferred while :func:`writing`.

    ``exit_now``: end the process with ``128 + signal`` instead, after printing ``say`` (one line).
    """
    old = {s: signal.signal(s, _handler) for s in signals}
    _state.update(pending=None, exit_now=exit_now, say=say, stderr=os.dup(2) if say else None)
    try:
        yield
    finally:
        if _state["stderr"] is not None:
            os.close(_state["stderr"])
        _state.update(exit_now=False, say=None, stderr=None)
        for s, h in old.items():
            signal.signal(s, h)


@contextlib.contextmanager
def writing() -> Iterator[None]:
    """A block that is never cut short by :func:`catch`'s signals (the take's writes)."""
    _state["writing"] += 1
    try:
        yield
    finally:
        _state["writing"] -= 1


def pending() -> int | None:
    """The signal received while writing, if any."""
    return _state["pending"]


def release() -> None:
    """Unblock :data:`SIGNALS` (``run_batch`` returns with them blocked): a signal that came
    meanwhile is delivered now, to the handlers in place."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, set(SIGNALS))

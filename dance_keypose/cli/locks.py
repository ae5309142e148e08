"""One writer per result: a take holds a lock on its result while it runs, a second writer is refused.

Two runs into one out-dir (two batches started together, a farm re-queueing a task while the first
copy still runs) would otherwise write the same take's files at once. :func:`result_lock` takes an
exclusive, non-blocking lock on ``.<result name>.lock`` beside the result for the whole take; the
operating system drops it when the process ends, however it ends (a killed worker included), and
the file is removed when the take is done. A second writer fails that take at once with the
holder's process id, and writes nothing.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

from ..core.errors import DanceKeyposeError

try:  # POSIX
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None
    import msvcrt


#: Lock files this process holds (removed by :func:`release_all` when a signal ends it at once).
_HELD: set[str] = set()


class BusyError(DanceKeyposeError):
    """Another run is writing the same result."""


def lock_path(result: str | os.PathLike) -> Path:
    """The lock file of a result: ``.<name>.lock`` in its folder."""
    final = Path(result)
    return final.parent / f".{final.name[:200]}.lock"


def _try_lock(fd: int) -> bool:
    try:
        if fcntl is not None:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        else:  # pragma: no cover
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
    except OSError:
        return False
    return True


def _holder(path: Path) -> str:
    try:
        pid = path.read_text(encoding="utf-8").strip()
    except OSError:
        pid = ""
    return f" (process {pid})" if pid.isdigit() else ""


@contextlib.contextmanager
def result_lock(result: str | os.PathLike | None) -> Iterator[None]:
    """Hold the lock of ``result`` for the block (nothing for None).

    Raises
    ------
    BusyError
        Another process holds it.
    """
    if not result:
        yield
        return
    path = lock_path(result)
    path.parent.mkdir(parents=True, exist_ok=True)
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        if not _try_lock(fd):
            os.close(fd)
            raise BusyError(f"another dance_keypose run{_holder(path)} is writing {result}: wait for it to end, "
                            "or write into another --out-dir")
        try:  # the file may have been removed by its last holder between our open and our lock
            same = os.path.samestat(os.fstat(fd), os.stat(path))
        except OSError:
            same = False
        if same:
            break
        os.close(fd)
    _HELD.add(str(path))
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        _HELD.discard(str(path))
        with contextlib.suppress(OSError):
            os.unlink(path)  # still locked: a waiting opener sees another file and retries
        os.close(fd)


def release_all() -> None:
    """Remove the lock files this process holds (it is about to end at once: the locks go with it)."""
    for path in list(_HELD):
        with contextlib.suppress(OSError):
            os.unlink(path)
    _HELD.clear()


def remove_stale(result: str | os.PathLike | None) -> None:
    """Remove the lock file of ``result`` that a killed writer left, unless a live process holds it."""
    if not result:
        return
    path = lock_path(result)
    try:
        fd = os.open(path, os.O_RDWR)
    except OSError:
        return
    try:
        if _try_lock(fd) and os.path.samestat(os.fstat(fd), os.stat(path)):
            os.unlink(path)
    except OSError:
        pass
    finally:
        os.close(fd)

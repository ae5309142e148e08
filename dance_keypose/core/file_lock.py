"""An exclusive lock on a file shared by parallel processes (the move vocabulary of a batch's takes).

The lock is a sibling ``<name>.lock`` file (left in place: removing it would race another worker).
"""

from __future__ import annotations

import contextlib
from pathlib import Path


def lock_path(path: Path) -> Path:
    """The lock file of ``path``: ``<name>.lock`` beside it."""
    return path.with_name(path.name + ".lock")


@contextlib.contextmanager
def locked(path: Path):
    """An exclusive lock on ``<path>.lock`` (POSIX ``flock``, Windows ``msvcrt.locking``), held while the
    ``with`` block runs: the workers of a batch read, change and write one file one at a time."""
    with open(lock_path(path), "a+b") as fh:
        try:
            import fcntl
        except ImportError:  # Windows
            import msvcrt

            fh.seek(0)
            msvcrt.locking(fh.fileno(), msvcrt.LK_LOCK, 1)
            try:
                yield
            finally:
                fh.seek(0)
                msvcrt.locking(fh.fileno(), msvcrt.LK_UNLCK, 1)
        else:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
            try:
                yield
            finally:
                fcntl.flock(fh.fileno(), fcntl.LOCK_UN)

"""What the command line writes: checked before any analysis, and written atomically.

Before a take runs, :func:`check_outputs` refuses (as bad usage, exit 2, nothing created)
an output that is one of the take's inputs (scene, BVH, music, beats file, truth file; also
through a symlink or ``..``), two outputs that are one file, a result not named ``*.blend``,
an output that is a folder or lies in a folder that cannot be written, and an existing
report, figure, CSV or summary that is not ours. Reports, figures and summaries are then
written through a temporary file in the same folder and :func:`os.replace`, so a reader
(or an interrupted run) only ever sees the old file or the whole new one.
"""

from __future__ import annotations

import contextlib
import glob
import json
import math
import os
import secrets
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path

from ..report_csv import COLUMNS
from .validators import UsageError

#: The ``"generator"`` of every JSON file we write: how a later run recognises them as ours.
GENERATOR = "dance_keypose"
#: File magics of what may be replaced at ``--output`` (plain, gzip and zstd .blend) and ``--figure``.
_BLEND_MAGICS = (b"BLENDER", b"\x1f\x8b", b"\x28\xb5\x2f\xfd")
_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
#: The first line of every CSV we write (:mod:`dance_keypose.report_csv`): how a later run recognises it.
_CSV_HEADER = (",".join(COLUMNS) + "\n").encode()
#: Temporary files of :func:`atomic_path` and :func:`part_path`: ``.<final name>.<random>.part<suffix>``.
_PART = ".part"
#: At most this many characters of the final name go into a temporary name, so that a long final
#: name (up to the file system's 255) still has a temporary name that fits.
_NAME_KEPT = 120


def same_file_key(path: str | os.PathLike) -> str:
    """What makes two spellings of a path the same file: symlinks and ``..`` resolved."""
    return os.path.normcase(os.path.realpath(path))


def check_outputs(inputs: Iterable[tuple[str, str | None]], outputs: Iterable[tuple[str, str | None, str]],
                  *, advice: str = "name another file") -> None:
    """Refuse outputs that would overwrite an input or each other, or that cannot be written.

    Parameters
    ----------
    inputs : iterable of ``(what, path or None)``
        E.g. ``("scene file", ...)``, ``("music", ...)``; never written.
    outputs : iterable of ``(name, path or None, kind)``
        ``name`` as the user knows it (``"--report"``, ``"the result"``); ``kind`` is
        ``"blend"``, ``"json"``, ``"png"`` or ``"csv"``.
    advice : str
        What to do about a collision.

    Raises
    ------
    UsageError
        One line naming the option, the path and what to do instead.
    """
    named_inputs = {same_file_key(p): (what, p) for what, p in inputs if p}
    seen: dict[str, str] = {}
    for name, path, kind in outputs:
        if not path:
            continue
        key = same_file_key(path)
        if key in named_inputs:
            what, original = named_inputs[key]
            raise UsageError(f"{name} {path} would overwrite an input, the {what} {original}: "
                             f"inputs are never written; {advice}")
        if key in seen:
            raise UsageError(f"{name} and {seen[key]} name the same file {path}: {advice}")
        seen[key] = name
        if kind == "blend" and Path(path).suffix.lower() != ".blend":
            raise UsageError(f"{name} {path}: the result is a Blender file and must end in .blend")
        problem = _unwritable(path) or _not_ours(kind, path)
        if problem:
            raise UsageError(f"{name} {path}: {problem}")


def _unwritable(path: str) -> str | None:
    """Why ``path`` cannot be written (None when it can); creates nothing that stays."""
    target = Path(path)
    if target.is_dir():
        return "is a folder; name a file"
    folder = target.parent
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent  # the folders that are missing are created at write time
    if not folder.is_dir():
        return f"{folder} is not a folder"
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".dance_keypose-probe-")
    except OSError as exc:
        return f"cannot write into {folder} ({exc.strerror or exc})"
    try:
        os.write(fd, b"\0")  # an empty file needs no room: a full disk refuses only a byte (ext4, tmpfs
        # reserve the block at write time)
    except OSError as exc:
        return f"cannot write into {folder} ({exc.strerror or exc})"
    finally:
        os.close(fd)
        os.unlink(probe)
    if target.exists() and not os.access(target, os.W_OK):
        return "the existing file is read-only"
    return None


def _not_ours(kind: str, path: str) -> str | None:
    """Why an existing file at ``path`` must not be replaced (None when absent or replaceable)."""
    target = Path(path)
    if not target.is_file() or target.stat().st_size == 0:
        return None
    if kind == "json":
        return None if is_our_json(target) else "exists and is not a file dance_keypose wrote; name another file"
    if kind == "csv":
        return None if _head(target, len(_CSV_HEADER)) == _CSV_HEADER else \
            "exists and is not a CSV dance_keypose wrote; name another file"
    head = _head(target, 8)
    if kind == "blend" and not head.startswith(_BLEND_MAGICS):
        return "exists and is not a .blend file; name another file"
    if kind == "png" and head != _PNG_MAGIC:
        return "exists and is not a PNG image; name another file"
    return None


def _head(path: Path, n: int) -> bytes:
    try:
        with open(path, "rb") as f:
            return f.read(n)
    except OSError:
        return b""


def is_our_json(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a report or summary we wrote (``"generator": "dance_keypose"``, or the
    keys of a report or summary written before the generator key existed)."""
    doc = read_json(path)
    if not isinstance(doc, Mapping):
        return False
    if doc.get("generator") == GENERATOR:
        return True
    return {"schema", "beats", "key_poses"} <= set(doc) or {"schema", "n_takes", "takes"} <= set(doc)


def read_json(path: str | os.PathLike):
    """The JSON document at ``path``, or None when it is missing or not JSON."""
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, UnicodeDecodeError, ValueError):
        return None


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[str]:
    """A temporary path beside ``path`` (same suffix) that replaces ``path`` when the block succeeds.

    On an exception (an interruption included) the temporary file is removed and ``path``
    is untouched.
    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, temp = tempfile.mkstemp(dir=final.parent, prefix=_part_prefix(final), suffix=_PART + final.suffix)
    os.close(fd)
    try:
        yield temp
        os.chmod(temp, _mode_for(final))
        os.replace(temp, final)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temp)
        raise


def _part_prefix(final: Path) -> str:
    return f".{final.name[:_NAME_KEPT]}."


def part_path(path: str | os.PathLike) -> str:
    """A new temporary name beside ``path`` (not created): ``.<name>.<random>.part<suffix>``, for a
    writer that makes the file itself (Blender's save); :func:`remove_leftovers` knows it."""
    final = Path(path)
    while True:
        temp = final.parent / f"{_part_prefix(final)}{secrets.token_hex(6)}{_PART}{final.suffix}"
        if not os.path.lexists(temp):
            return str(temp)


def _mode_for(final: Path) -> int:
    """The replaced file's permissions, else what a plain ``open()`` would give (0o666 less the umask)."""
    try:
        return final.stat().st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def remove_leftovers(path: str | os.PathLike) -> None:
    """Remove what a killed writer of ``path`` may have left: our temporary files (and Blender's ``@``
    temporary of one), Blender's ``path@``."""
    final = Path(path)
    pattern = f"{glob.escape(_part_prefix(final))}*{_PART}{final.suffix}"
    parts = [*final.parent.glob(pattern), *final.parent.glob(pattern + "@")]
    for leftover in [*parts, Path(f"{final}@")]:
        with contextlib.suppress(OSError):
            leftover.unlink()


def write_json(document: Mapping, path: str | os.PathLike) -> Path:
    """Write a report or summary as JSON, atomically (numpy values converted, NaN/inf as null)."""
    text = json.dumps(jsonable(document), indent=2, allow_nan=False) + "\n"
    with atomic_path(path) as temp:
        with open(temp, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
    return Path(path)


def write_csv_file(report: dict, path: str | os.PathLike) -> None:
    """Write a report's CSV (:func:`dance_keypose.report_csv.csv_text`) to ``path`` (a temporary path of
    :func:`atomic_path`, replaced when the caller's work is done)."""
    from ..report_csv import csv_text

    with open(path, "w", encoding="utf-8", newline="") as f:
        f.write(csv_text(report))


def jsonable(value):
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return jsonable(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return str(value)

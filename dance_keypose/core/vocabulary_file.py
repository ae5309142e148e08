"""The move vocabulary as a file shared by takes (:mod:`.vocabulary`): read, matched and written back.

:func:`use_file` names one take's moves after the file's entries and writes back the figures it had not
seen, under an exclusive lock (:mod:`.file_lock`) so parallel takes of a batch share one file; the write
is atomic (a temporary file in the same folder, then ``os.replace``). A bad file (unreadable, a folder,
another kind, schema or rig) is refused with :class:`~.errors.InvalidInputError` before anything is
written, its lock file included when it had none yet.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from .errors import InvalidInputError
from .file_lock import lock_path, locked
from .labels import SegmentLabels
from .move_params import LabelParams
from .vocabulary import TakeMoves, Vocabulary, check_layout, from_json, to_json


def _refuse_folder(path: Path) -> None:
    if path.is_dir():
        raise InvalidInputError(f"the move vocabulary {path} is a folder: choose a .json file (a new name starts one)")


def read(path) -> Vocabulary | None:
    """The vocabulary in ``path``, or None when the file does not exist yet."""
    path = Path(path)
    if not path.exists():
        return None
    _refuse_folder(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InvalidInputError(f"cannot read the move vocabulary {path}: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise InvalidInputError(f"the move vocabulary {path} is not a JSON file ({exc}); it was left as it "
                                "is") from None
    try:
        return from_json(doc)
    except InvalidInputError as exc:
        raise InvalidInputError(f"the move vocabulary {path}: {exc}; it was left as it is") from None


def write(path, vocab: Vocabulary) -> None:
    """Write atomically: a temporary file beside ``path``, then ``os.replace``."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(to_json(vocab), fh, indent=1)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


@dataclass(frozen=True)
class FileUse:
    """What one take did with a vocabulary file: its ``path``, its entries now (``n_entries``), the entries the
    take ``added``, and how many of the take's segments were matched to an entry met before
    (``segments_matched``) or are figures it added (``segments_added``; a compound: when one of its parts is)."""

    path: str
    n_entries: int
    added: tuple = ()
    segments_matched: int = 0
    segments_added: int = 0

    def as_dict(self) -> dict:
        return {"file": self.path, "entries": self.n_entries, "added": list(self.added),
                "segments_matched": self.segments_matched, "segments_added": self.segments_added}


def _file_use(path: Path, before: Vocabulary | None, after: Vocabulary | None, labels: SegmentLabels) -> FileUse:
    had = set(before.names()) if before is not None else set()
    added = tuple(n for n in (after.names() if after is not None else ()) if n not in had)
    new = [any(n in added for n in ([s.entry] if not s.parts else [lab for _, lab in s.parts]))
           for s in labels.segments]
    return FileUse(str(path), len(after.entries) if after is not None else len(had), added,
                   new.count(False), new.count(True))


def use_file(path, positions, *, fps: float, labels: SegmentLabels, beat_times_s=None, source: str = "",
             params: LabelParams = LabelParams()) -> tuple[SegmentLabels, FileUse]:
    """.vocabulary.label_with_vocabulary with the vocabulary in ``path`` (made when it does not exist), written back;
    the relabelled segments and what the take did with the file (:class:`FileUse`).

    Read, matched and written under an exclusive lock, so parallel takes of a batch share one file.
    The folder must exist; an unreadable file, a folder, a file of another rig or schema is refused
    (InvalidInputError) and left alone: nothing is written.
    """
    path = Path(path)
    if not path.parent.is_dir():
        raise InvalidInputError(f"the move vocabulary's folder {path.parent} does not exist")
    _refuse_folder(path)  # before a lock file is made beside it
    moves = TakeMoves.of(positions, fps=fps, labels=labels, beat_times_s=beat_times_s, params=params)
    if path.exists() and not lock_path(path).exists():  # a bad file is refused before its lock file is made
        early = read(path)
        if moves.spans:
            check_layout(early, moves.dims, params.n_samples)
    with locked(path):
        before = read(path)
        out, vocab = labels, before
        if moves.spans:
            vocab, m = moves.apply(before, source, params)
            out = moves.renamed(labels, m)
            write(path, vocab)
    return out, _file_use(path, before, vocab, out)


def update_file(path, positions, **kwargs) -> SegmentLabels:
    """:func:`use_file`'s relabelled segments alone."""
    return use_file(path, positions, **kwargs)[0]


__all__ = ["use_file", "update_file", "FileUse", "read", "write"]

"""One take's outcome (a row) and the summaries: a batch's, a shard's and a merged one.

Every take's outcome has the keys of :data:`OUTCOME_KEYS`, whatever happened to it; its
``status`` is one of :data:`STATUSES`. The summary lists every take of the batch, also
those that failed, were interrupted or never started, and is written atomically into
``--out-dir`` or the inputs' one folder (:func:`summary_path`); an existing file of that
name is replaced only when we wrote it. One document format (:func:`summary_document`)
serves a batch, each shard of a manifest run and their merge (:mod:`.merge`, whose rows
have :data:`MERGED_STATUSES`).
"""

from __future__ import annotations

import contextlib
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

from ..core.errors import DanceKeyposeError
from .outputs import GENERATOR, check_outputs, write_json
from .validators import UsageError

#: File name of the batch summary.
SUMMARY_NAME = "dance_keypose_summary.json"
#: ``ok``: beats and key poses written; ``empty``: the run found no beats, nothing was written or
#: saved; ``failed``: an error (``error`` says which); ``interrupted``: stopped by SIGINT/SIGTERM
#: while it ran, nothing of it written; ``not_started``: the batch was stopped before it.
STATUSES = ("ok", "empty", "failed", "interrupted", "not_started")
#: A merged summary's statuses: ``missing`` = no shard finished the take (its shard did not run,
#: or stopped before or during it).
MERGED_STATUSES = ("ok", "empty", "failed", "missing")
#: Keys of one take's outcome (the progress line and the summary). ``key`` names a manifest's
#: take (None outside a manifest); ``ok`` is true for a run without error (``ok`` and ``empty``);
#: ``reused`` is true when an up-to-date result of an earlier run with the same inputs and
#: options was kept instead of running again.
OUTCOME_KEYS = ("input", "key", "status", "ok", "error", "output", "report", "figure", "scene", "armature",
                "tempo_bpm", "n_beats", "n_key_poses", "accuracy", "warnings", "seconds", "reused")


def outcome(*, input: str | None, start: float | None, error: BaseException | None = None,
            status: str | None = None, **fields) -> dict:
    """One take's outcome with every key of :data:`OUTCOME_KEYS` (None when not known).

    Parameters
    ----------
    input : str or None
        The take's source file.
    start : float or None
        ``time.perf_counter()`` when the take started (for ``seconds``); None = did not run.
    error : exception, optional
        Why the take failed; ``status`` is then ``"failed"`` and no output is listed.
    status : str, optional
        ``"ok"`` (default without error), ``"empty"``, ``"interrupted"`` or ``"not_started"``.
    **fields
        The other keys of a take that ran.
    """
    row = dict.fromkeys(OUTCOME_KEYS)
    row.update(warnings=[], input=input, reused=False)
    if error is not None:
        row.update(status="failed", ok=False, error=error_text(error))
    else:
        status = status or "ok"
        if status not in STATUSES:
            raise ValueError(f"unknown take status {status!r}")
        row.update(fields, status=status, ok=status in ("ok", "empty"))
    row["seconds"] = None if start is None else round(time.perf_counter() - start, 3)
    return row


def error_text(exc: BaseException) -> str:
    """One line: a project error as its message, a file error with its path, anything else with its type."""
    if isinstance(exc, OSError) and exc.strerror:
        where = f": {exc.filename}" if exc.filename else ""
        return f"{exc.strerror}{where}"
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if isinstance(exc, DanceKeyposeError) else f"{type(exc).__name__}: {text}"


def describe(row: Mapping) -> str:
    """The progress text of one outcome."""
    status = row["status"]
    if status == "failed":
        return f"FAILED: {row['error']}"
    if status in ("interrupted", "not_started"):
        return status.replace("_", " ")
    if status == "empty":
        return "no beats found: nothing written, no result saved"
    tempo = f" at {row['tempo_bpm']:.1f} BPM" if row.get("tempo_bpm") else ""
    where = f" -> {row['output']}" if row.get("output") else " (not saved: give --output)"
    took = "up to date, kept" if row.get("reused") else f"{row['seconds'] or 0:.1f} s"
    return f"{row['n_beats']} beats{tempo}, {row['n_key_poses']} key poses{where} ({took})"


def summary_path(out_dir: str | None, inputs: Sequence[str]) -> str:
    """``<--out-dir>/dance_keypose_summary.json``, else in the inputs' folder when they all share one.

    Raises
    ------
    UsageError
        The inputs lie in several folders and no ``--out-dir`` was given.
    """
    if out_dir:
        return os.path.join(os.path.abspath(out_dir), SUMMARY_NAME)
    folders = sorted({os.path.dirname(os.path.abspath(p)) for p in inputs})
    if len(folders) != 1:
        raise UsageError(f"the inputs lie in {len(folders)} folders ({', '.join(folders[:3])}"
                         f"{', ...' if len(folders) > 3 else ''}): give --out-dir DIR for the results "
                         f"and {SUMMARY_NAME}")
    return os.path.join(folders[0], SUMMARY_NAME)


def check_summary_path(path: str, jobs: Sequence) -> None:
    """The summary must overwrite no input and no take's output, and replace only a summary of ours.

    Raises
    ------
    UsageError
    """
    inputs = [item for job in jobs for item in job.inputs().items()]
    outputs = [(f"{job.label}'s {flag}", p, kind) for job in jobs for flag, p, kind in job.outputs()]
    check_outputs(inputs, [*outputs, ("the summary", path, "json")], advice="use --out-dir")


def counts(rows: Sequence[Mapping], statuses: Sequence[str] = STATUSES) -> dict[str, int]:
    """``{"n_takes", "n_<status>" for each of statuses, "n_reused"}``."""
    out = {"n_takes": len(rows)}
    out.update({f"n_{s}": sum(1 for r in rows if r["status"] == s) for s in statuses})
    out["n_reused"] = sum(1 for r in rows if r.get("reused"))
    return out


def summary_document(rows: Sequence[Mapping], *, kind: str = "batch", options: Mapping | None = None,
                     interrupted_by: str | None = None, complete: bool | None = None,
                     statuses: Sequence[str] = STATUSES, **fields) -> dict:
    """A summary: the counts, the settings, every take's outcome.

    ``{"generator": "dance_keypose", "schema": 1, "kind", "complete", "interrupted_by", "n_takes",
    "n_<status>"..., "n_reused", "options", **fields, "takes": [...]}``. ``kind`` is ``"batch"``,
    ``"shard"`` or ``"merged"``; ``complete`` (default: not interrupted) is false when the batch
    was stopped (``interrupted_by`` names the signal) or a merged take is missing.
    """
    return {"generator": GENERATOR, "schema": 1, "kind": kind,
            "complete": interrupted_by is None if complete is None else complete,
            "interrupted_by": interrupted_by, **counts(rows, statuses), "options": options, **fields,
            "takes": list(rows)}


def drop_summaries(paths: Sequence[str | os.PathLike]) -> None:
    """Remove an earlier run's summaries (ours: :func:`check_summary_path` checked them) as a batch starts:
    until this run writes its own, none speaks for it (a batch killed with SIGKILL, or a disk too full
    for the summary, leaves no summary rather than the last run's, whose takes may have changed since)."""
    for path in paths:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(path)


def write_summary(rows: Sequence[Mapping], path: str | os.PathLike, **document) -> Path:
    """Write :func:`summary_document` (``rows``, ``**document``) to ``path``, atomically."""
    return write_json(summary_document(rows, **document), path)

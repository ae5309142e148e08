"""Batch of ``detect`` takes: worker processes, a progress line per take, ``summary.json``.

:func:`run_batch` runs each take with the function it is given (``detect.run_job``), in a
fresh *spawned* process per take (``--jobs N`` at a time), so one take's crash or Blender
state never reaches another. A take that fails is reported and the others go on. Every
take's outcome has the same keys (see :func:`outcome`); ``summary.json`` lists them.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from ..core.errors import DanceKeyposeError

#: Keys of one take's outcome (the progress line and ``summary.json``).
OUTCOME_KEYS = ("input", "status", "ok", "error", "output", "report", "figure", "scene", "armature",
                "tempo_bpm", "n_beats", "n_key_poses", "accuracy", "warnings", "seconds")


def outcome(*, input: str | None, start: float, error: BaseException | None = None, **fields) -> dict:
    """One take's outcome with every key of :data:`OUTCOME_KEYS` (None when not known).

    Parameters
    ----------
    input : str or None
        The take's source file.
    start : float
        ``time.perf_counter()`` when the take started (for ``seconds``).
    error : exception, optional
        Why the take failed; ``status`` is then ``"failed"`` and no output is listed.
    **fields
        The other keys of a successful take.
    """
    row = dict.fromkeys(OUTCOME_KEYS)
    row.update(warnings=[], input=input)
    if error is None:
        row.update(fields, status="ok", ok=True)
    else:
        row.update(status="failed", ok=False, error=error_text(error))
    row["seconds"] = round(time.perf_counter() - start, 3)
    return row


def error_text(exc: BaseException) -> str:
    """One line: a project error as its message, anything else with its type."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if isinstance(exc, DanceKeyposeError) else f"{type(exc).__name__}: {text}"


def describe(row: Mapping) -> str:
    """The progress text of one outcome."""
    if not row["ok"]:
        return f"FAILED: {row['error']}"
    tempo = f" at {row['tempo_bpm']:.1f} BPM" if row.get("tempo_bpm") else ""
    where = f" -> {row['output']}" if row.get("output") else " (not saved: give --output)"
    return f"{row['n_beats']} beats{tempo}, {row['n_key_poses']} key poses{where} ({row['seconds']:.1f} s)"


def _worker(run_one: Callable, job, conn, python_path: Sequence[str]) -> None:
    """Worker process body (spawned): import bpy here, run one take, send its outcome back.

    ``python_path`` is the parent's ``sys.path`` without the folders an imported bpy added
    (its ``scripts/modules`` holds Blender's internal ``bpy`` package, which would shadow the
    bpy module in a fresh process).
    """
    start = time.perf_counter()
    sys.path[:] = python_path
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)  # Blender's "Read blend:" chatter would garble the progress lines
        row = run_one(job)
    except BaseException as exc:  # noqa: BLE001 - every failure is this take's, reported to the parent
        row = outcome(input=job.source, start=start, error=exc)
        if job.debug:
            import traceback

            traceback.print_exc()
    conn.send(row)
    conn.close()
    sys.stderr.flush()
    os._exit(0)  # the outcome is sent and the files are written: skip Blender's exit teardown


def run_batch(jobs: Sequence, *, n_jobs: int, run_one: Callable, check: Callable, log=print) -> list[dict]:
    """Run every take, at most ``n_jobs`` at a time, each in a fresh spawned process.

    Parameters
    ----------
    jobs : sequence of ``detect.Job``
    n_jobs : int >= 1
        Worker processes at a time.
    run_one : callable ``job -> outcome dict``
        A module-level function (it is pickled by name for the workers).
    check : callable ``job -> None``
        Raises :class:`DanceKeyposeError` for a take that cannot start (a missing file);
        such a take is reported without starting a worker.
    log : callable
        Gets one progress line per finished take.

    Inside a real Blender (not the bpy module) the takes run one after another in this
    process: a worker there could not import bpy.
    """
    rows: list[dict | None] = [None] * len(jobs)
    done = 0

    def finish(i: int, row: dict) -> None:
        nonlocal done
        done += 1
        rows[i] = row
        log(f"[{done}/{len(jobs)}] {jobs[i].label}: {describe(row)}", flush=True)

    pending = []
    for i, job in enumerate(jobs):
        start = time.perf_counter()
        try:
            check(job)
            pending.append(i)
        except DanceKeyposeError as exc:
            finish(i, outcome(input=job.source, start=start, error=exc))

    if _inside_blender():
        for i in pending:
            start = time.perf_counter()
            try:
                finish(i, run_one(jobs[i]))
            except Exception as exc:  # noqa: BLE001 - reported, the batch goes on
                finish(i, outcome(input=jobs[i].source, start=start, error=exc))
        return rows

    import multiprocessing
    from multiprocessing.connection import wait

    ctx = multiprocessing.get_context("spawn")
    python_path = _python_path_without_blender()
    running: dict = {}  # sentinel -> (index, process, connection, start)
    queue = list(pending)
    while queue or running:
        while queue and len(running) < n_jobs:
            i = queue.pop(0)
            receive, send = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_worker, args=(run_one, jobs[i], send, python_path),
                               name=f"dance_keypose-{i}")
            proc.start()
            send.close()
            running[proc.sentinel] = (i, proc, receive, time.perf_counter())
        for sentinel in wait(list(running)):
            i, proc, receive, start = running.pop(sentinel)
            row = None
            try:
                if receive.poll():
                    row = receive.recv()
            except (EOFError, OSError):
                row = None
            proc.join()
            receive.close()
            if row is None:
                died = RuntimeError(f"worker process died (exit code {proc.exitcode})")
                row = outcome(input=jobs[i].source, start=start, error=died)
            finish(i, row)
    return rows


def _python_path_without_blender() -> list[str]:
    """``sys.path`` less the script folders of an already imported bpy module."""
    bpy = sys.modules.get("bpy")
    if bpy is None:
        return list(sys.path)
    roots = [os.path.abspath(r) for r in (bpy.utils.resource_path(k) for k in ("LOCAL", "SYSTEM", "USER")) if r]

    def blender_owned(entry: str) -> bool:
        path = os.path.abspath(entry) if entry else ""
        return bool(path) and any(path == r or path.startswith(r + os.sep) for r in roots)

    return [p for p in sys.path if not blender_owned(p)]


def _inside_blender() -> bool:
    bpy = sys.modules.get("bpy")
    return bpy is not None and not getattr(bpy.app, "module", True)


def write_summary(rows: Sequence[Mapping], path: str | os.PathLike, *, options: Mapping | None = None) -> Path:
    """``summary.json``: the counts, the settings every take ran with, and every take's outcome.

    ``{"schema": 1, "n_takes", "n_ok", "n_failed", "options": {...}, "takes": [outcome, ...]}``;
    each outcome has the keys of :data:`OUTCOME_KEYS`.
    """
    n_ok = sum(1 for r in rows if r["ok"])
    summary = {"schema": 1, "n_takes": len(rows), "n_ok": n_ok, "n_failed": len(rows) - n_ok,
               "options": options, "takes": list(rows)}
    return write_json(summary, path)


def write_json(document: Mapping, path: str | os.PathLike) -> Path:
    """Write a report or summary as JSON (numpy values converted, NaN/inf as null)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(_jsonable(document), indent=2, allow_nan=False)
    path.write_text(text + "\n", encoding="utf-8")
    return path


def _jsonable(value):
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return _jsonable(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return str(value)

"""Batch of ``detect`` takes: worker processes, a progress line per take, a clean stop on a signal.

:func:`run_batch` runs each take with the function it is given (``take.run_job``), in a
fresh *spawned* process per take (``--jobs N`` at a time), so one take's crash or Blender
state never reaches another. A take that fails is reported and the others go on; a take
whose result and report are complete and up to date is kept (:mod:`.resume`).

SIGINT (Ctrl-C), SIGTERM or SIGHUP (the terminal closed) stops the batch: no new take starts, the running ones are
stopped (a take that is writing its files finishes them first, :mod:`.interrupts`), and
every take is returned with its status (``ok``, ``empty``, ``failed``, ``interrupted``,
``not_started``) so the summary lists them all. Workers start with SIGINT and SIGHUP blocked, ignore SIGINT
and SIGHUP (the parent forwards what stops them) and stop on SIGTERM without a traceback.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from collections.abc import Callable, Sequence

from ..core.errors import DanceKeyposeError
from . import interrupts
from .locks import BusyError, remove_stale, result_lock
from .outputs import remove_leftovers
from .summary import OUTCOME_KEYS, describe, outcome  # noqa: F401 - OUTCOME_KEYS: the rows' keys, read here

#: A worker that does not stop within this after SIGTERM (it is mid-way through a save) is waited
#: for this long before it is killed.
STOP_GRACE_S = 60.0
#: The signals a worker ignores (the batch decides and forwards SIGTERM): blocked from its start until
#: it ignores them, so that one that comes while the worker's Python starts does not kill it.
_IGNORED = set(interrupts.SIGNALS) - {signal.SIGTERM}


def _worker(run_one: Callable, job, conn, python_path: Sequence[str], parent: int | None = None) -> None:
    """Worker process body (spawned): import bpy here, run one take, send its outcome back.

    ``python_path`` is the parent's ``sys.path`` without the folders an imported bpy added
    (its ``scripts/modules`` holds Blender's internal ``bpy`` package, which would shadow the
    bpy module in a fresh process). A worker whose batch ``parent`` dies (SIGKILL, the OOM killer)
    gets SIGTERM (:func:`stop_with_parent`): it does not go on writing beside the next run.
    """
    start = time.perf_counter()
    for signum in interrupts.SIGNALS:  # the parent decides; it forwards SIGTERM
        if signum != signal.SIGTERM:
            signal.signal(signum, signal.SIG_IGN)
    stop_with_parent(parent)
    sys.path[:] = python_path
    try:
        with interrupts.catch((signal.SIGTERM,), exit_now=True):
            signal.pthread_sigmask(signal.SIG_UNBLOCK, _IGNORED)
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)  # Blender's "Read blend:" chatter would garble the progress lines
            try:
                row = run_one(job)
            except BaseException as exc:  # noqa: BLE001 - every failure is this take's, reported to the parent
                row = outcome(input=job.source, start=start, error=exc)
                if job.debug:
                    import traceback

                    traceback.print_exc()
            with interrupts.writing():
                try:
                    conn.send(row)
                    conn.close()
                except OSError:  # the batch is gone (killed): the take's files are whole, nobody to tell
                    pass
    finally:
        sys.stderr.flush()
    os._exit(0)  # the outcome is sent and the files are written: skip Blender's exit teardown


def stop_with_parent(parent: int | None) -> None:
    """Linux: have the kernel send this process SIGTERM when its parent ends; when ``parent`` has
    already ended (it is no longer our parent), stop at once as on SIGTERM. Elsewhere nothing."""
    if parent is None or not sys.platform.startswith("linux"):
        return
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:
        os.kill(os.getpid(), signal.SIGTERM)


def run_batch(jobs: Sequence, *, n_jobs: int, run_one: Callable, check: Callable,
              reuse: Callable | None = None, log=print,
              take_done: Callable | None = None) -> tuple[list[dict], int | None]:
    """Run every take, at most ``n_jobs`` at a time, each in a fresh spawned process.

    Parameters
    ----------
    jobs : sequence of ``jobs.Job``
    n_jobs : int >= 1
        Worker processes at a time.
    run_one : callable ``job -> outcome dict``
        A module-level function (it is pickled by name for the workers).
    check : callable ``job -> None``
        Raises :class:`DanceKeyposeError` for a take that cannot start (a missing file);
        such a take is reported without starting a worker.
    reuse : callable ``job -> outcome dict or None``, optional
        The outcome of an earlier complete and up-to-date run of the take, which is then kept.
    log : callable
        Gets one progress line per finished take.
    take_done : callable ``(job, outcome dict) -> None``, optional
        Called after each take's progress line (``--progress-lines``, :mod:`.progress_lines`).

    Returns
    -------
    (rows, signum) : (list of dict, int or None)
        Every take's outcome, in the order of ``jobs``; the signal that stopped the batch.

    The batch's own handler of SIGINT and SIGTERM is in place from the first take's check to
    the last take's end; it returns with both signals *blocked*, so that one arriving after the
    takes waits for the caller's handlers (the summary's writing) instead of killing the process:
    the caller calls :func:`.interrupts.release` once they are in place.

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
        if take_done is not None:
            take_done(jobs[i], row)

    stop = _Stop()
    old = {s: signal.signal(s, stop.on_signal) for s in interrupts.SIGNALS}
    try:
        pending = []
        for i, job in enumerate(jobs):
            if stop.signum is not None:
                break
            start = time.perf_counter()
            tidy(job)
            try:
                check(job)
            except DanceKeyposeError as exc:
                finish(i, outcome(input=job.source, start=start, error=exc))
                continue
            kept = reuse(job) if reuse else None
            if kept is not None:
                finish(i, kept)
            else:
                pending.append(i)
        if stop.signum is None:
            run = _run_here if _inside_blender() else _run_in_workers
            run(jobs, pending, n_jobs=n_jobs, run_one=run_one, finish=finish, stop=stop)
    finally:
        # from here a signal waits (blocked) until the caller's handlers are in place: the
        # default action would kill the batch before it writes its summary
        signal.pthread_sigmask(signal.SIG_BLOCK, set(interrupts.SIGNALS))
        for s, h in old.items():
            signal.signal(s, h)
    for i, row in enumerate(rows):
        if row is None:
            rows[i] = outcome(input=jobs[i].source, start=None, status="not_started")
    return rows, stop.signum


class _Stop:
    """The signal that stops the batch (the first one), when, and the workers to stop."""

    def __init__(self):
        self.signum: int | None = None
        self.at: float | None = None
        self.running: dict = {}  # sentinel -> (index, process, connection, start)

    def on_signal(self, signum, frame) -> None:
        if self.signum is None:
            self.signum, self.at = signum, time.monotonic()
        for _, proc, _, _ in list(self.running.values()):
            _terminate(proc)


def _run_here(jobs, pending, *, n_jobs, run_one, finish, stop: _Stop) -> None:
    """The takes one after another in this process (inside Blender)."""
    with interrupts.catch():
        for i in pending:
            start = time.perf_counter()
            try:
                finish(i, run_one(jobs[i]))
            except interrupts.Interrupted as exc:
                finish(i, outcome(input=jobs[i].source, start=None, status="interrupted"))
                _clean(jobs[i])
                stop.signum = exc.signum
                return
            except Exception as exc:  # noqa: BLE001 - reported, the batch goes on
                finish(i, outcome(input=jobs[i].source, start=start, error=exc))
        if interrupts.pending() is not None:
            stop.signum = interrupts.pending()


def _run_in_workers(jobs, pending, *, n_jobs, run_one, finish, stop: _Stop) -> None:
    import multiprocessing
    from multiprocessing.connection import wait

    ctx = multiprocessing.get_context("spawn")
    python_path = _python_path_without_blender()
    running = stop.running
    queue = list(pending)
    while (queue and stop.signum is None) or running:
        while queue and len(running) < n_jobs and stop.signum is None:
            i = queue.pop(0)
            receive, send = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_worker, args=(run_one, jobs[i], send, python_path, os.getpid()),
                               name=f"dance_keypose-{i}")
            old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, _IGNORED)  # inherited by the worker
            try:
                proc.start()
            finally:
                signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)
            send.close()
            running[proc.sentinel] = (i, proc, receive, time.perf_counter())
        if stop.at is not None and time.monotonic() - stop.at > STOP_GRACE_S:
            for _, proc, _, _ in running.values():
                proc.kill()
        for sentinel in wait(list(running), timeout=0.5):
            i, proc, receive, start = running.pop(sentinel)
            finish(i, _collect(jobs[i], proc, receive, start, stopped=stop.signum is not None))


def _collect(job, proc, receive, start: float, *, stopped: bool) -> dict:
    """The outcome a finished worker sent; a worker that died without one leaves nothing behind."""
    row = None
    try:
        if receive.poll():
            row = receive.recv()
    except (EOFError, OSError):
        row = None
    proc.join()
    receive.close()
    if row is not None and row.get("status") != "interrupted":
        return row
    _clean(job)
    if row is not None or stopped:
        return outcome(input=job.source, start=None, status="interrupted")
    return outcome(input=job.source, start=start,
                   error=RuntimeError(f"worker process died (exit code {proc.exitcode})"))


def tidy(job) -> None:
    """What a killed earlier run left of ``job`` (its temporaries, its lock file: a batch killed as a whole,
    SIGKILL to its process group, has no process left to remove them), unless a live run writes the take."""
    try:
        with result_lock(job.output or job.report):
            for _, path, _ in job.outputs():
                if path:
                    remove_leftovers(path)
    except BusyError:
        pass
    except OSError:  # a folder that cannot be written: the take's check or its run says so
        pass


def _clean(job) -> None:
    """Remove what a stopped take may have left half-written (temporary files, its lock file; never a
    finished file)."""
    for _, path, _ in job.outputs():
        if path:
            remove_leftovers(path)
    remove_stale(job.output or job.report)


def _terminate(proc) -> None:
    try:
        if proc.pid is not None and proc.exitcode is None:
            os.kill(proc.pid, signal.SIGTERM)
    except (OSError, ValueError):
        pass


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

"""Re-runs: what a take's report records about its run, and when a result is kept (the one skip).

Each report written by the command line carries a ``"run"`` block (:func:`fingerprint`):
the program version, every input's path, size and modification time (POSIX: and status-change time), the run's options
and its output paths, and every file the opened scene used (its sound files, linked
libraries, images: ``"used"``, known only once the scene is open, so a later run re-checks the
files the report lists). A take is kept instead of run again (:func:`reused_row`) when its
report is ours, complete (written last, atomically), records the same fingerprint (each
used file still of the same size and modification time), and its result file (and figure,
when asked for) is on disk; every other take runs again: replacing a take's music or its
linked rig redoes it.

This is ``detect``'s only skip mechanism: a batch and a ``--manifest`` run use it by default
(the same command finishes a stopped run, a retried farm task redoes only what is not done),
``--skip-existing`` asks for it explicitly (also for one take with ``--report``), and
``--no-skip-existing`` turns it off. Equal size and modification time (not merely "newer than
the result") catch an input replaced by an older copy, too.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import os
import tomllib
from pathlib import Path

from .outputs import is_our_json, jsonable, read_json
from .summary import outcome


@functools.lru_cache(maxsize=1)
def version() -> str:
    """The extension's version (``blender_manifest.toml``), or ``"unknown"``."""
    here = Path(__file__).resolve().parent.parent
    for manifest in (here / "blender_manifest.toml", here.parent / "blender_manifest.toml"):
        try:
            found = tomllib.loads(manifest.read_text(encoding="utf-8")).get("version")
        except (OSError, tomllib.TOMLDecodeError):
            continue
        if isinstance(found, str) and found:
            return found
    return "unknown"


#: POSIX: a file's status-change time is set by the system on every write (and by ``touch`` itself), never
#: put back: an input replaced by a file of the same size with its old modification time (``cp -p``, a
#: WAV of the same length, ``touch -r``) still differs there. Windows' ``st_ctime`` is the creation time.
_CTIME = os.name == "posix"


def _stat(path: str) -> dict:
    try:
        st = os.stat(path)
        found = {"path": path, "size": st.st_size, "mtime_ns": st.st_mtime_ns}
        return {**found, "ctime_ns": st.st_ctime_ns} if _CTIME else found
    except OSError:
        return {"path": path, "size": None, "mtime_ns": None}


def fingerprint(job, used=()) -> dict:
    """What makes a run the same run: version, inputs and used files (size, mtime), options, outputs.

    Parameters
    ----------
    job : :class:`dance_keypose.cli.jobs.Job`
    used : iterable of ``(what, name, path)``
        The files the opened scene reads (:func:`dance_keypose.blender.scene_files.used_files`).

    Returns
    -------
    dict (JSON-ready)
    """
    inputs = {what: _stat(path) for what, path in job.inputs().items() if path}
    files = [{"what": what, "name": name, **_stat(path)} for what, name, path in used]
    settings = {"options": dataclasses.asdict(job.options), "scene": job.scene,
                "audio_offset_s": job.audio_offset_s, "bvh_scale": job.bvh_scale,
                "truth_tolerance_s": job.truth_tolerance_s}
    outputs = {flag: path for flag, path, _ in job.outputs()}
    return jsonable({"version": version(), "inputs": inputs, "used": files, "settings": settings,
                     "outputs": outputs})


def _recorded_used(run) -> list[tuple[str, str, str]] | None:
    """The used files a report's run block lists, or None when it lists them badly (or not at all)."""
    entries = run.get("used") if isinstance(run, dict) else None
    if not isinstance(entries, list):
        return None
    found = []
    for entry in entries:
        if not isinstance(entry, dict) or not all(isinstance(entry.get(k), str) for k in ("what", "name", "path")):
            return None
        found.append((entry["what"], entry["name"], entry["path"]))
    return found


def _same(a, b) -> bool:
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def reused_row(job) -> dict | None:
    """The outcome of an earlier, identical and complete run of ``job``, or None to run it again."""
    if not job.report or not os.path.isfile(job.report) or not is_our_json(job.report):
        return None
    report = read_json(job.report)
    used = _recorded_used(report.get("run")) if isinstance(report, dict) else None
    if used is None or not _same(report.get("run"), fingerprint(job, used)):
        return None  # something changed, or a report of an older version (which did not list its files)
    status = report.get("status")
    if status == "ok":
        wanted = [job.output, job.figure, job.csv]
        if not all(p is None or (os.path.isfile(p) and os.path.getsize(p) > 0) for p in wanted):
            return None
    elif status != "empty":
        return None
    row = row_from_report(job, report, start=None, status=status)
    row["reused"] = True
    return row


def row_from_report(job, report: dict, *, start: float | None, status: str) -> dict:
    """A take's outcome from its (JSON) report."""
    tempo = report.get("tempo_bpm")
    saved = status == "ok"
    return outcome(
        input=job.source or report.get("input"), start=start, status=status,
        output=job.output if saved else None, report=job.report, figure=job.figure if saved else None,
        scene=report.get("scene"), armature=report.get("armature"), n_beats=len(report.get("beats", ())),
        n_key_poses=len(report.get("key_poses", ())), tempo_bpm=None if tempo is None else float(tempo),
        accuracy=report.get("accuracy"), warnings=[str(w) for w in report.get("warnings", ())])

"""``detect --progress-lines``: the lines a render farm reads from a batch's output.

Flamenco's ``blender-render`` command (``farm/flamenco/dance_keypose.js`` runs ``detect`` through
it) reads Blender's render output line by line: a line starting ``Time: <duration>`` is one
finished step of the task (Flamenco 3.8+, against the step count the job gave the command), and
``Saved: '<file>'`` names an output, which the worker uploads as the job's latest preview when
it is a PNG or JPEG. With ``--progress-lines`` a batch prints, after each take's progress line,

    Time: 00:12.34 (day1/take_01.blend)
    Saved: '/srv/results/day1/take_01_keyposes.png'

the ``Time:`` line for every take that finished (ok, empty, failed or kept as up to date), in
Blender's own format (``MM:SS.ss``, ``HH:MM:SS.ss`` from an hour), and the ``Saved:`` line for a
take whose figure (``--figures``) is on disk.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping

#: Outcomes that are a finished step (a stopped or never started take is not).
FINISHED_STATUSES = ("ok", "empty", "failed")


def add_progress_option(group) -> None:
    """``--progress-lines`` on ``detect``'s argument group ``group``."""
    group.add_argument("--progress-lines", action="store_true",
                       help="batch/manifest: after each take also print 'Time: MM:SS.ss' and, for its figure, "
                            "\"Saved: '<png>'\": the lines Flamenco's blender-render command reads as the task's "
                            "progress and the job's preview image")


def timecode(seconds: float) -> str:
    """A duration as Blender prints it after ``Time:``: ``MM:SS.ss``, or ``HH:MM:SS.ss`` from an hour."""
    hundredths = max(0, round(seconds * 100))
    minutes, hundredths = divmod(hundredths, 60 * 100)
    hours, minutes = divmod(minutes, 60)
    clock = f"{minutes:02d}:{hundredths // 100:02d}.{hundredths % 100:02d}"
    return f"{hours:02d}:{clock}" if hours else clock


def take_lines(label: str, row: Mapping) -> list[str]:
    """The farm's lines for one take's outcome ``row`` (none for a stopped take)."""
    if row.get("status") not in FINISHED_STATUSES:
        return []
    lines = [f"Time: {timecode(0.0 if row.get('reused') else row.get('seconds') or 0.0)} ({label})"]
    figure = row.get("figure")
    if figure and os.path.isfile(figure):
        lines.append(f"Saved: '{os.path.abspath(figure)}'")
    return lines


def progress_printer(log: Callable = print) -> Callable:
    """``(job, row) -> None`` for :func:`.batch.run_batch`'s ``take_done``: print the take's lines."""

    def take_done(job, row: Mapping) -> None:
        for line in take_lines(job.label, row):
            log(line, flush=True)

    return take_done

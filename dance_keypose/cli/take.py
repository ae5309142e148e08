"""One take of ``detect``, in Blender: open or build the scene, run, then write its files.

:func:`run_job` checks the inputs (files present, the music decodable before a BVH is
imported, the truth file readable), opens the scene with scripts disabled, checks
``--frame-range`` against the take, runs
:func:`dance_keypose.blender.run.detect_key_poses_in_scene` (read in one place,
:func:`_run`), refuses a tempo out of range from markers or a beats file, and only then
writes: figure, result ``.blend``, report last (atomically; never cut short by a signal,
:mod:`.interrupts`). Blender's own chatter and Python warnings are held back while the take
runs and while it saves: every warning reaches the report and the user as one line. The Blender
file work (open, the files a scene uses, the atomic save) is :mod:`dance_keypose.blender.scene_files`.
A take holds its result's lock while it runs (:mod:`.locks`): a second writer is refused.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
import tempfile
import time
import warnings
from collections.abc import Iterator
from pathlib import Path

from ..core.errors import AudioError, DanceKeyposeError, InvalidInputError
from ..run_options import RunOptions
from . import interrupts
from .beat_options import TEMPO_LIMITS_BPM
from .locks import result_lock
from .outputs import GENERATOR, atomic_path, part_path, remove_leftovers, write_csv_file, write_json
from .resume import fingerprint, row_from_report
from .truth import accuracy, load_truth, truth_times_s

#: The report's ``status`` of a run that found no beats (nothing written, no result saved).
EMPTY = "empty"


def check_files(job) -> None:
    """Fail early, with the path, when an input file is missing.

    Raises
    ------
    InvalidInputError
    """
    for what, path in job.inputs().items():
        if path and not os.path.isfile(path):
            problem = "is not a regular file" if os.path.exists(path) else "not found"
            raise InvalidInputError(f"{what} {problem}: {path}")
    if job.bvh:
        check_bvh_frame_time(job.bvh)


def check_bvh_frame_time(path: str) -> None:
    """Refuse a BVH whose ``Frame Time:`` is not a positive number of seconds (Blender's importer would
    keep the scene's own frame rate, and the dance would run at the wrong speed against the music).

    Raises
    ------
    InvalidInputError
    """
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            for n, line in enumerate(f, 1):
                if line.strip().lower().startswith("frame time:"):
                    text = line.split(":", 1)[1].strip()
                    try:
                        value = float(text)
                    except ValueError:
                        value = float("nan")
                    if not (value > 0 and value < float("inf")):
                        raise InvalidInputError(f"BVH file {path}, line {n}: 'Frame Time: {text}' is not a "
                                                "positive number of seconds per frame; fix the header")
                    return
                if n > 100_000:  # the header is far shorter: no Frame Time line at all
                    break
    except OSError as exc:
        raise InvalidInputError(f"cannot read the BVH file {path}: {exc.strerror or exc}") from None


def check_audio(path: str) -> None:
    """Refuse music that can be decoded neither by soundfile nor by Blender's ``aud``.

    Raises
    ------
    AudioError
    """
    import soundfile as sf

    try:
        sf.info(path)
        return
    except Exception as err:  # noqa: BLE001 - libsndfile cannot: Blender's decoder may
        first = err
    try:
        from ..blender.read.sound import decode_aud

        if decode_aud(path)[0].size == 0:
            raise ValueError("no samples")
    except Exception as err:  # noqa: BLE001
        raise AudioError(f"cannot decode the music {path}: {' '.join(str(first).split())}; aud: {err}") from None


def run_job(job) -> dict:
    """Run one take: open or build its scene, detect, then save, write report and figure.

    Returns
    -------
    dict
        The take's outcome for the progress line and the summary
        (:func:`dance_keypose.cli.summary.outcome`).

    Raises
    ------
    DanceKeyposeError
        For what the user can fix (missing file, no armature, unmappable bones, ...).
    """
    start = time.perf_counter()
    check_files(job)
    truth = load_truth(job.truth) if job.truth else None
    if job.figure:
        figure_module()
    if job.bvh and job.audio:
        check_audio(job.audio)
    from ..blender.properties import properties_registered

    with result_lock(job.output or job.report), properties_registered():
        for _, path, _ in job.outputs():  # what a killed earlier writer left (we hold the lock: none runs)
            if path:
                remove_leftovers(path)
        # properties left as found: bpy 4.5 hangs at exit with our properties registered
        with _held_output(show=job.debug), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            warnings.simplefilter("ignore", ResourceWarning)  # e.g. Blender's BVH importer's open file
            report, result, used = _analyse(job)
        known = [str(w) for w in report.get("warnings", ())]
        report["warnings"] = known + [w for w in _warning_lines(caught) if w not in known]
        return _finish(job, report, result, truth, start, used)


def _analyse(job) -> tuple[dict, object, list]:
    from ..blender import scene_files
    from ..blender.run.frame_range import checked_frame_range

    if job.blend:
        scene_files.open_scene(job.blend)
    options = job.options
    if job.bvh:
        name = scene_files.build_bvh_scene(job.bvh, audio=job.audio, audio_offset_s=job.audio_offset_s,
                                           scale=job.bvh_scale)
        options = options if options.armature is not None else dataclasses.replace(options, armature=name)
    used = scene_files.used_files()
    _check_used_files(job, used)
    scene = scene_files.pick_scene(job.scene)
    options, notes = checked_frame_range(scene, options, name="--frame-range {start} {end}")
    report, result = _run(scene, options)
    report["warnings"] = [*notes, *report.get("warnings", ())]
    blocked = scene_files.scripts_blocked()
    report["scripts"] = {"auto_run": False if (job.blend or job.bvh) else None, "blocked": blocked or None}
    if blocked:
        report["warnings"].append(f"scripts are disabled and Blender blocked {blocked}: the motion read may "
                                  "differ from what the animator sees with the file trusted")
    return report, result, used


def _run(scene, options: RunOptions) -> tuple[dict, object]:
    """The run itself, and the one place that reads its result: ``(report, RunResult)``."""
    from ..blender import run as blender_run
    from ..report import report_dict

    result = blender_run.detect_key_poses_in_scene(scene, options)
    return report_dict(result), result


def _finish(job, report: dict, result, truth, start: float, used) -> dict:
    import bpy

    status = "ok" if result.written is not None else EMPTY
    tempo = report.get("tempo_bpm")
    lo, hi = TEMPO_LIMITS_BPM
    if job.options.beat_source in ("markers", "file") and tempo is not None and not lo <= tempo <= hi:
        where = "the markers" if job.options.beat_source == "markers" else f"the beats file {job.options.beat_file}"
        raise InvalidInputError(f"the beats from {where} give a tempo of {tempo:.0f} BPM, outside {lo:g}-{hi:g} "
                                "BPM: they are not beats of a dance (check them); nothing was saved")
    true_s = None
    if truth is not None and status == "ok":
        true_s = truth_times_s(truth, frame0=float(result.clock.frame0), fps=result.clock.fps, path=job.truth)
        report["accuracy"] = accuracy(result, true_s, tolerance_s=job.truth_tolerance_s)
    report.update(generator=GENERATOR, status=status, input=job.source or bpy.data.filepath or None,
                  run=fingerprint(job, used))
    with interrupts.writing():  # the files are written whole or not at all
        _write_files(job, report, result, true_s, saved=job.output if status == "ok" else None)
    return row_from_report(job, report, start=start, status=status)


def _write_files(job, report: dict, result, true_s, *, saved: str | None) -> None:
    """Figure, result and report, or none of them: the figure is drawn to a temporary file first, the
    report names the result (status ``saving``) before it is saved, so that a run killed between
    the save and the report leaves a result a later run knows as ours; on a failed save the
    figure is dropped and the earlier report put back."""
    from ..blender import scene_files

    with contextlib.ExitStack() as stack:
        figure = None
        if job.figure and saved:
            figure = stack.enter_context(atomic_path(job.figure))  # replaces job.figure when all went well
            figure_module().write_figure(result, figure, title=job.label, truth_key_pose_times_s=true_s)
        if job.csv and saved:
            write_csv_file(report, stack.enter_context(atomic_path(job.csv)))  # replaced when all went well
        if saved:
            Path(saved).parent.mkdir(parents=True, exist_ok=True)
            earlier = _read_bytes(job.report)
            if job.report:
                write_json({**report, "status": "saving"}, job.report)
            try:
                notes = scene_files.save_copy(saved, temp_path=part_path(saved),
                                              held=lambda: _held_output(show=job.debug))
            except BaseException:
                _put_back(job.report, earlier)
                raise
            report["warnings"] = [*report.get("warnings", ()), *notes]
        if job.report:
            write_json(report, job.report)


def _read_bytes(path: str | None) -> bytes | None:
    try:
        return Path(path).read_bytes() if path else None
    except OSError:
        return None


def _put_back(path: str | None, earlier: bytes | None) -> None:
    if not path:
        return
    with contextlib.suppress(OSError):
        if earlier is None:
            os.unlink(path)
        else:
            with atomic_path(path) as temp:
                Path(temp).write_bytes(earlier)


def _check_used_files(job, used) -> None:
    """No output may be a file the open scene uses (its music, images, linked libraries).

    Raises
    ------
    InvalidInputError
    """
    from .outputs import same_file_key

    names = {same_file_key(path): name for _, name, path in used}
    for flag, path, _ in job.outputs():
        if path and same_file_key(path) in names:
            raise InvalidInputError(f"{flag} {path} is a file the scene uses ({names[same_file_key(path)]!r}): "
                                    "it is never written; name another file")


def _warning_lines(caught) -> list[str]:
    """Python warnings raised during the run, as one line each (without their source line)."""
    return [" ".join(str(w.message).split()) for w in caught]


@contextlib.contextmanager
def _held_output(*, show: bool) -> Iterator[dict]:
    """Hold back what Blender prints on fds 1 and 2 while the take runs (``show``: let it through)."""
    held: dict = {"text": ""}
    if show:
        yield held
        return
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 1)
        os.dup2(sink.fileno(), 2)
        try:
            yield held
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)
            sink.seek(0)
            held["text"] = sink.read().decode("utf-8", "replace")


def figure_module():
    """``dance_keypose.figures``, imported only for ``--figure`` (it needs matplotlib)."""
    import importlib

    try:
        return importlib.import_module("..figures", __package__)
    except ImportError as exc:
        raise DanceKeyposeError(f"--figure needs dance_keypose.figures and matplotlib, which cannot be "
                                f"imported here ({exc}); install matplotlib or drop --figure") from None

"""One take of ``detect``, in Blender: open or build the scene, run, then write its files.

:func:`run_job` checks the inputs (files present, the music decodable before a BVH is
imported, the truth file readable), opens the scene with scripts disabled, checks
``--frame-range`` against the take, runs
:func:`dance_keypose.blender.run.detect_key_poses_in_scene` (read in one place,
:func:`_run`), refuses a tempo out of range from markers or a beats file, and only then
writes: figure, result ``.blend``, report last (atomically; never cut short by a signal,
:mod:`.interrupts`). Blender's own chatter and Python warnings are held back while the take
runs: every warning reaches the report and the user as one line.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
import tempfile
import time
import warnings
from collections.abc import Iterator, Mapping
from pathlib import Path

from ..core.errors import AudioError, DanceKeyposeError, InvalidInputError, SceneError
from ..run_options import RunOptions
from . import interrupts
from .beat_options import TEMPO_LIMITS_BPM
from .outputs import GENERATOR, atomic_path, write_json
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
            raise InvalidInputError(f"{what} not found: {path}")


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
        import aud

        if aud.Sound(path).data().size == 0:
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
    import bpy

    from ..registration import properties_registered

    with properties_registered():  # left as found: bpy 4.5 hangs at exit with our properties registered
        with _held_output(show=job.debug) as held, warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            warnings.simplefilter("ignore", ResourceWarning)  # e.g. Blender's BVH importer's open file
            report, result = _analyse(job)
        known = [str(w) for w in report.get("warnings", ())]
        report["warnings"] = known + [w for w in _warning_lines(caught) if w not in known]
        return _finish(job, report, result, truth, start)


def _analyse(job) -> tuple[dict, object]:
    import bpy

    if job.blend:
        try:
            bpy.ops.wm.open_mainfile(filepath=job.blend, load_ui=False, use_scripts=False)
        except RuntimeError as exc:  # Blender's report: its first line, once
            raise InvalidInputError(f"cannot open {job.blend}: {_blender_error(exc)}") from None
    options = _build_bvh_scene(job) if job.bvh else job.options
    _check_used_files(job)
    scene = _pick_scene(job.scene)
    options, notes = _checked_frame_range(scene, options)
    report, result = _run(scene, options)
    report["warnings"] = [*notes, *report.get("warnings", ())]
    blocked = getattr(bpy.app, "autoexec_fail_message", "") if getattr(bpy.app, "autoexec_fail", False) else ""
    report["scripts"] = {"auto_run": False if (job.blend or job.bvh) else None, "blocked": blocked or None}
    if blocked:
        report["warnings"].append(f"scripts are disabled and Blender blocked {blocked}: the motion read may "
                                  "differ from what the animator sees with the file trusted")
    return report, result


def _run(scene, options: RunOptions) -> tuple[dict, object]:
    """The run itself, and the one place that reads its result: ``(report, RunResult)``."""
    from ..blender import run as blender_run
    from ..report import report_dict

    result = blender_run.detect_key_poses_in_scene(scene, options)
    return report_dict(result), result


def _finish(job, report: dict, result, truth, start: float) -> dict:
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
                  run=fingerprint(job))
    saved = job.output if status == "ok" else None
    with interrupts.writing():  # the files are written whole or not at all
        if job.figure and status == "ok":
            with atomic_path(job.figure) as temp:
                figure_module().write_figure(result, temp, title=job.label, truth_key_pose_times_s=true_s)
        if saved:
            Path(saved).parent.mkdir(parents=True, exist_ok=True)
            try:
                bpy.ops.wm.save_as_mainfile(filepath=saved, check_existing=False, copy=True)
            except RuntimeError as exc:
                raise SceneError(f"cannot save {saved}: {_blender_error(exc)}") from None
        if job.report:
            write_json(report, job.report)
    return row_from_report(job, report, start=start, status=status)


def _check_used_files(job) -> None:
    """No output may be a file the open scene uses (its music, images, linked libraries).

    Raises
    ------
    InvalidInputError
    """
    import bpy

    from .outputs import same_file_key

    used = {}
    for datablocks in (bpy.data.sounds, bpy.data.images, bpy.data.libraries, bpy.data.movieclips):
        for block in datablocks:
            path = getattr(block, "filepath", "")
            if path and not getattr(block, "packed_file", None):
                used[same_file_key(bpy.path.abspath(path, library=getattr(block, "library", None)))] = block.name
    for flag, path, _ in job.outputs():
        if path and same_file_key(path) in used:
            raise InvalidInputError(f"{flag} {path} is a file the scene uses ({used[same_file_key(path)]!r}): "
                                    "it is never written; name another file")


def _checked_frame_range(scene, options: RunOptions) -> tuple[RunOptions, list[str]]:
    """``--frame-range`` against the take: wholly outside it is an error, a partial overlap is clipped.

    Raises
    ------
    InvalidInputError
    """
    if options.frame_range is None:
        return options, []
    from ..blender import read

    armature = read.get_armature(scene, options.armature)
    first, last = (int(v) for v in read.take_frame_range(armature, scene=scene))
    start, end = (int(v) for v in options.frame_range)
    if end < first or start > last:
        raise InvalidInputError(f"--frame-range {start} {end} lies outside the take of {armature.name!r} "
                                f"(frames {first}-{last}); give frames inside it")
    clipped = (max(start, first), min(end, last))
    if clipped == (start, end):
        return options, []
    note = (f"--frame-range {start} {end} reaches beyond the take of {armature.name!r} (frames {first}-{last}): "
            f"analysed frames {clipped[0]}-{clipped[1]}")
    return dataclasses.replace(options, frame_range=clipped), [note]


def _blender_error(exc: BaseException) -> str:
    """A Blender operator error as one line, without Blender's ``Error:`` prefixes."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    text = lines[0] if lines else type(exc).__name__
    while text.lower().startswith(("error:", "error ")):
        text = text[6:].strip()
    return text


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


def _build_bvh_scene(job) -> RunOptions:
    """An empty file, the BVH imported, the music placed at the take's first frame; return the options."""
    import bpy

    from ..blender import build, read

    bpy.ops.wm.read_homefile(use_empty=True, use_factory_startup=True)
    scene = bpy.context.scene
    armature = build.import_bvh(job.bvh, scene=scene, scale=job.bvh_scale)
    if job.audio:
        first = int(read.take_frame_range(armature)[0])
        build.add_sound_strip(scene, job.audio, audio_offset_s=job.audio_offset_s, frame=first)
    if job.options.armature is None:
        return dataclasses.replace(job.options, armature=armature.name)
    return job.options


def _pick_scene(name: str | None):
    import bpy

    if name is None:
        return bpy.context.scene
    scene = bpy.data.scenes.get(name)
    if scene is None:
        raise SceneError(f"no scene named {name!r}; scenes: {', '.join(s.name for s in bpy.data.scenes)}")
    window = getattr(bpy.context, "window", None)
    if window is not None:
        window.scene = scene
    return scene


def figure_module():
    """``dance_keypose.figures``, imported only for ``--figure`` (it needs matplotlib)."""
    import importlib

    try:
        return importlib.import_module("..figures", __package__)
    except ImportError as exc:
        raise DanceKeyposeError(f"--figure needs dance_keypose.figures and matplotlib, which cannot be "
                                f"imported here ({exc}); install matplotlib or drop --figure") from None

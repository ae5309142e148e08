"""``detect``: beats and key poses of one take or a batch of takes, headless.

One take::

    python -m dance_keypose detect SCENE.blend [options]
    python -m dance_keypose detect --bvh TAKE.bvh --audio MUSIC [--audio-offset S] [--bvh-scale F] [options]
    blender -b SCENE.blend --command dance_keypose detect [options]     (the open file)

Batch: several ``.blend`` files and/or folders (every ``*.blend`` inside, our own
``*_keyposes.blend`` results excepted), run in ``--jobs`` worker processes; one
result file and one report per take plus ``summary.json``; a take that fails is
reported and the others still run.

``--truth TRUTH.json`` scores the run against known key poses (the sample scenes'
``*.truth.json``): the report gains ``accuracy`` and the figure draws the true poses.
The batch machinery (workers, progress, ``summary.json``) is :mod:`.batch`.

Every take goes through :func:`dance_keypose.blender.run.detect_key_poses_in_scene`,
the same function as the add-on's operator. ``bpy`` is imported only when a take
runs, so ``--help`` and bad usage need no Blender. Exit codes: 0 success, 1 a take
or a file failed, 2 bad usage.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

from ..core.errors import DanceKeyposeError, InvalidInputError
from ..core.params import MODES, KeyPoseParams
from ..core.keyposes import COMPONENTS
from ..options import RunOptions
from . import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from .batch import describe, outcome, run_batch, write_json, write_summary
from .options import add_beat_options, beat_params_from_args

#: Suffix of the result file and report written beside (or for) each input.
RESULT_SUFFIX = "_keyposes"
_KEY = KeyPoseParams()
_RUN = RunOptions()
#: ``--truth``: a detected and a true key pose match within this fraction of the median beat
#: interval unless ``--truth-tolerance`` is given (the sample scenes' scoring, paper §4.2).
TRUTH_TOLERANCE_BEATS = 0.25


class UsageError(Exception):
    """The command line contradicts itself or names a bad value (exit 2)."""


@dataclasses.dataclass(frozen=True)
class Job:
    """One take to run: where it comes from, what to write, and the run's options.

    Exactly one source: ``blend`` (a file to open), ``bvh`` (+ ``audio``) to build a
    scene from, or neither (the file already open in Blender).
    """

    label: str
    options: RunOptions
    blend: str | None = None
    bvh: str | None = None
    audio: str | None = None
    audio_offset_s: float = 0.0
    bvh_scale: float | None = None
    scene: str | None = None
    output: str | None = None  # .blend to save; None = do not save
    report: str | None = None  # JSON report to write
    figure: str | None = None  # PNG to draw
    truth: str | None = None  # JSON of the true key poses to score against (and draw)
    truth_tolerance_s: float | None = None  # None = TRUTH_TOLERANCE_BEATS of the beat interval
    debug: bool = False

    @property
    def source(self) -> str | None:
        """The input file (.blend or BVH); None for the file already open."""
        return self.blend or self.bvh


# --------------------------------------------------------------------------------------------
# Parser


def _roles_epilog() -> str:
    from ..core.body import CM_ROLES, REQUIRED_ROLES

    try:
        from ..blender.bones import ROLE_HELP
    except Exception:  # noqa: BLE001 - descriptions are a nicety; the names are what matter
        ROLE_HELP = {}
    width = max(len(r) for r in REQUIRED_ROLES + CM_ROLES)
    lines = ["roles for --bone ROLE=BONE (a role's joint is the HEAD of the bone):",
             "  required (mapped automatically when the names are common, else give them):"]
    lines += [f"    {r:<{width}}  {ROLE_HELP.get(r, '')}".rstrip() for r in REQUIRED_ROLES]
    lines.append("  centre of mass (mapped when found; the CM falls back to fewer segments without them):")
    lines += [f"    {r:<{width}}  {ROLE_HELP.get(r, '')}".rstrip() for r in CM_ROLES]
    lines += [
        "",
        "batch: give several .blend files and/or folders; each take writes <name>_keyposes.blend and",
        "<name>_keyposes.json (into --out-dir, else beside the input) and the batch writes summary.json.",
        "exit status: 0 success, 1 a take or a file failed, 2 bad usage.",
    ]
    return "\n".join(lines)


def _positive(text: str) -> float:
    value = _float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def _non_negative(text: str) -> float:
    value = _float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value


def _float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text!r}")
    return value


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``detect`` sub-command; every default is read from RunOptions / BeatParams / KeyPoseParams."""
    p = subparsers.add_parser(
        "detect",
        help="beats and key poses of a take (a .blend, a BVH + music, or a batch); needs bpy",
        description="Detect the beats of the music and the key poses of the dance (Shiratori et al. 2004) "
                    "in a Blender scene, write beat/key-pose markers, pose assets and segments into a copy "
                    "of the scene, and a JSON report.",
        epilog=_roles_epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    src = p.add_argument_group("input")
    src.add_argument("inputs", nargs="*", metavar="SCENE.blend",
                     help="scene file(s) or folder(s) of .blend files; several = batch; none inside Blender "
                          "(or a script that imported bpy) = the file already open")
    src.add_argument("--bvh", metavar="TAKE.bvh", help="build the scene from a BVH take (Blender's importer)")
    src.add_argument("--audio", metavar="MUSIC", help="with --bvh: the music (wav, flac, ogg, mp3)")
    src.add_argument("--audio-offset", type=_float, default=0.0, metavar="SECONDS", dest="audio_offset_s",
                     help="with --bvh: music time (s) that plays at the take's first frame (default: %(default)s)")
    src.add_argument("--bvh-scale", type=_positive, default=None, metavar="FACTOR",
                     help="with --bvh: BVH units -> metres (default: detected from the skeleton's height)")
    src.add_argument("--scene", metavar="NAME", help="scene to analyse (default: the file's active scene)")
    src.add_argument("--armature", metavar="NAME", default=_RUN.armature,
                     help="armature object (default: the active object, else the only armature)")
    src.add_argument("--sound-strip", metavar="NAME", default=_RUN.sound_strip,
                     help="sound strip with the music (default: the only unmuted sound strip)")
    src.add_argument("--bone", action="append", default=[], metavar="ROLE=BONE",
                     help="map a body role to a bone (repeatable; roles below)")
    src.add_argument("--frame-range", type=int, nargs=2, metavar=("START", "END"), default=_RUN.frame_range,
                     help="inclusive scene frames to analyse (default: the whole take)")

    beats = p.add_argument_group("beats (paper §2)")
    beats.add_argument("--beats", default=_RUN.beat_source, metavar="audio|markers|FILE",
                       help="where the beats come from: the sound strip's audio, existing timeline markers, "
                            "or a FILE of times (one second value per line, or `beats --json` output; "
                            "in the sound strip's audio time when the scene has one, else seconds from the "
                            "scene's first frame) (default: %(default)s)")
    beats.add_argument("--beat-markers", default=_RUN.beat_marker_glob, metavar="GLOB",
                       help="with --beats markers: marker names to use, never ours (default: %(default)s)")
    add_beat_options(beats, method_flag="--beat-method")  # one definition, shared with `beats`

    keys = p.add_argument_group("key poses (paper §3)")
    keys.add_argument("--mode", choices=MODES, default=_KEY.mode,
                      help="full method or one of the §4.2 comparisons (default: %(default)s)")
    keys.add_argument("--thresholds", choices=("take", "absolute"), default=None,
                      help="stop thresholds from each part's own speed peaks in the take, or the absolute "
                           f"m/s below (default: {_KEY.thresholds}; absolute when any of them is given)")
    keys.add_argument("--cm-frame", choices=("path", "world"), default=_KEY.cm_frame,
                      help="centre of mass relative to the dancer's path, or in world space as the paper "
                           "(default: %(default)s)")
    keys.add_argument("--min-speed", type=_positive, default=None, metavar="M_PER_S",
                      help="absolute: a stop's speed minimum must be below this, m/s "
                           f"(default: {_KEY.min_speed_mps})")
    keys.add_argument("--max-speed", type=_positive, default=None, metavar="M_PER_S",
                      help=f"absolute: speed maximum required between two stops, m/s (default: {_KEY.max_speed_mps})")
    keys.add_argument("--foot-length", type=_non_negative, default=None, metavar="M",
                      help=f"absolute: distance a foot must travel between two stops, m (default: {_KEY.foot_length_m})")
    keys.add_argument("--sigma", type=_positive, default=_KEY.sigma_s, metavar="S",
                      help="Gaussian smoothing of positions and speeds, s (default: %(default)s)")
    keys.add_argument("--window", type=_positive, default=_KEY.window_fraction, metavar="BEAT_FRACTION",
                      help="half-width of the window around each beat, fraction of the beat interval "
                           "(default: %(default)s)")
    keys.add_argument("--coincidence-window", type=_positive, default=_KEY.coincidence_window_s, metavar="S",
                      help="no_music/speed_only: candidates must coincide within this, s (default: %(default)s)")
    keys.add_argument("--min-components", type=int, choices=range(1, len(COMPONENTS) + 1),
                      default=_KEY.min_components,
                      metavar="N", help="moving components (left hand, right hand, feet) that must stop with "
                                        "the CM, 1-3 (default: %(default)s)")

    out = p.add_argument_group("output")
    out.add_argument("--output", metavar="OUT.blend",
                     help=f"result file (default: <input>{RESULT_SUFFIX}.blend beside the input; the input is "
                          "overwritten only when named here)")
    out.add_argument("--report", metavar="REPORT.json", help="write the JSON report")
    out.add_argument("--figure", metavar="PNG", help="draw the run (needs matplotlib)")
    out.add_argument("--truth", metavar="TRUTH.json",
                     help="true key poses to score against: a JSON with key_poses.frames (scene frames) or "
                          "key_poses.take_s (s from take_frames[0], else from the first analysed frame), as "
                          "the sample scenes' *.truth.json; adds an 'accuracy' block {correct, undetected, "
                          "mis_detected, tolerance_s} to the report and draws them in --figure")
    out.add_argument("--truth-tolerance", type=_positive, default=None, metavar="S", dest="truth_tolerance_s",
                     help=f"with --truth: match window, s (default: {TRUTH_TOLERANCE_BEATS:g} of the median "
                          "beat interval)")
    out.add_argument("--out-dir", metavar="DIR", help="batch: folder for results, reports and summary.json "
                                                      "(default: beside each input)")
    out.add_argument("--figures", action="store_true", help=f"batch: also draw <name>{RESULT_SUFFIX}.png per take")
    out.add_argument("--jobs", type=_jobs, default=1, metavar="N", help="batch: worker processes (default: 1)")
    out.add_argument("--debug", action="store_true", help="print the traceback of unexpected errors")
    p.set_defaults(run=run)
    return p


# --------------------------------------------------------------------------------------------
# Arguments -> jobs


def options_from_args(args: argparse.Namespace) -> RunOptions:
    """The :class:`RunOptions` the command line asks for.

    Raises
    ------
    UsageError
        For a malformed ``--bone``, an unknown role, contradictory thresholds or frame range.
    """
    from ..core.body import ALL_ROLES

    bones: dict[str, str] = {}
    for item in args.bone:
        role, sep, bone = item.partition("=")
        role, bone = role.strip(), bone.strip()
        if not sep or not role or not bone:
            raise UsageError(f"--bone wants ROLE=BONE, got {item!r}")
        if role not in ALL_ROLES:
            raise UsageError(f"--bone: unknown role {role!r}; roles: {', '.join(ALL_ROLES)}")
        if role in bones and bones[role] != bone:
            raise UsageError(f"--bone: role {role!r} given twice ({bones[role]!r} and {bone!r})")
        bones[role] = bone
    if args.frame_range is not None and args.frame_range[0] > args.frame_range[1]:
        raise UsageError(f"--frame-range: START {args.frame_range[0]} is after END {args.frame_range[1]}")
    if args.tempo_min >= args.tempo_max:
        raise UsageError(f"--tempo-min {args.tempo_min:g} must be below --tempo-max {args.tempo_max:g}")
    given = {k: v for k, v in (("min_speed_mps", args.min_speed), ("max_speed_mps", args.max_speed),
                               ("foot_length_m", args.foot_length)) if v is not None}
    if given and args.thresholds == "take":
        raise UsageError("--min-speed/--max-speed/--foot-length are absolute thresholds: drop them or "
                         "use --thresholds absolute")
    speeds = dataclasses.replace(_KEY, **given)
    if speeds.min_speed_mps >= speeds.max_speed_mps:
        raise UsageError(f"--min-speed {speeds.min_speed_mps:g} m/s must be below --max-speed "
                         f"{speeds.max_speed_mps:g} m/s")

    if args.beats in ("audio", "markers"):
        source, beat_file = args.beats, None
    elif not Path(args.beats).suffix and not os.path.exists(args.beats):  # a misspelt source, not a file
        raise UsageError(f"--beats wants audio, markers or a FILE of times; no file named {args.beats!r}")
    else:
        source, beat_file = "file", os.path.abspath(args.beats)
    beat = beat_params_from_args(args)
    keypose = dataclasses.replace(
        speeds, mode=args.mode, sigma_s=args.sigma, window_fraction=args.window,
        thresholds=args.thresholds or ("absolute" if given else _KEY.thresholds), cm_frame=args.cm_frame,
        coincidence_window_s=args.coincidence_window, min_components=args.min_components,
    )
    return dataclasses.replace(
        _RUN, armature=args.armature, sound_strip=args.sound_strip, beat_source=source, beat_file=beat_file,
        beat_marker_glob=args.beat_markers, bones=tuple(bones.items()),
        frame_range=tuple(args.frame_range) if args.frame_range is not None else None,
        beat=beat, keypose=keypose,
    )


def _result_path(source: str | os.PathLike, out_dir: str | None, ext: str) -> str:
    src = Path(source)
    folder = Path(out_dir) if out_dir else src.parent
    return str((folder / f"{src.stem}{RESULT_SUFFIX}{ext}").absolute())


def _same_file_key(path: str | os.PathLike) -> str:
    """What makes two spellings of a path the same file: symlinks and ``..`` resolved."""
    return os.path.normcase(os.path.realpath(path))


def expand_inputs(inputs: Sequence[str]) -> tuple[list[str], bool]:
    """Files as given, folders -> their ``*.blend`` (sorted, our results excepted).

    A file named twice (also through a symlink, or as a file and inside a folder) is one take.

    Returns
    -------
    (paths, is_batch) : tuple[list[str], bool]
        Absolute paths (missing files kept: they fail as takes); batch when more than one input or a folder.
    """
    paths: list[str] = []
    batch = len(inputs) > 1
    for item in inputs:
        path = Path(item)
        if path.is_dir():
            batch = True
            found = sorted(p for p in path.glob("*.blend") if not p.stem.endswith(RESULT_SUFFIX))
            if not found:
                raise UsageError(f"folder {item!r} holds no .blend files")
            paths += [str(p.absolute()) for p in found]
        elif path.suffix.lower() != ".blend":
            hint = " (a BVH take goes with --bvh TAKE.bvh --audio MUSIC)" if path.suffix.lower() == ".bvh" else ""
            raise UsageError(f"{item!r} is not a .blend file{hint}")
        else:
            paths.append(str(path.absolute()))
    seen: set[str] = set()
    unique = [p for p in paths if not (_same_file_key(p) in seen or seen.add(_same_file_key(p)))]
    return unique, batch


def jobs_from_args(args: argparse.Namespace, options: RunOptions) -> tuple[list[Job], bool]:
    """The takes to run and whether this is a batch.

    Raises
    ------
    UsageError
        For contradictory inputs (``--bvh`` with scene files, batch with ``--output``, ...) and
        for a batch whose results would overwrite one of its inputs.
    """
    bvh_only = [name for name, value in (("--audio", args.audio), ("--bvh-scale", args.bvh_scale)) if value]
    if args.audio_offset_s:
        bvh_only.append("--audio-offset")
    if args.truth_tolerance_s is not None and not args.truth:
        raise UsageError("--truth-tolerance goes with --truth TRUTH.json")
    common = dict(options=options, scene=args.scene, debug=args.debug)
    single = dict(report=_abs(args.report), figure=_abs(args.figure), truth=_abs(args.truth),
                  truth_tolerance_s=args.truth_tolerance_s, **common)
    if args.bvh:
        if args.inputs:
            raise UsageError("give either SCENE.blend input(s) or --bvh, not both")
        if not args.audio and options.beat_source != "file":
            raise UsageError("--bvh needs --audio MUSIC (or --beats FILE)")
        if options.beat_source == "markers":
            raise UsageError("--beats markers: a scene built from --bvh has no markers")
        _no_batch_options(args)
        job = Job(label=os.path.basename(args.bvh), bvh=os.path.abspath(args.bvh),
                  audio=os.path.abspath(args.audio) if args.audio else None, audio_offset_s=args.audio_offset_s,
                  bvh_scale=args.bvh_scale, output=_abs(args.output) or _result_path(args.bvh, None, ".blend"),
                  **single)
        return [job], False
    if bvh_only:
        raise UsageError(f"{', '.join(bvh_only)} only go with --bvh")
    if not args.inputs:
        if "bpy" not in sys.modules:
            raise UsageError("no input: give SCENE.blend (or folders for a batch), or --bvh TAKE.bvh --audio MUSIC")
        _no_batch_options(args)
        import bpy

        current = bpy.data.filepath
        output = _abs(args.output) or (_result_path(current, None, ".blend") if current else None)
        label = os.path.basename(current) if current else "(unsaved file)"
        return [Job(label=label, output=output, **single)], False

    paths, batch = expand_inputs(args.inputs)
    if not batch:
        _no_batch_options(args)
        output = _abs(args.output) or _result_path(paths[0], None, ".blend")
        if not args.output and _same_file_key(output) == _same_file_key(paths[0]):
            raise UsageError(f"the default result {output} is the input itself (a symlink): name the result "
                             "with --output")
        return [Job(label=os.path.basename(paths[0]), blend=paths[0], output=output, **single)], False

    for flag, value in (("--output", args.output), ("--report", args.report), ("--figure", args.figure),
                        ("--truth", args.truth)):
        if value:
            raise UsageError(f"{flag} names one file: a batch writes <name>{RESULT_SUFFIX}.* per take "
                             f"(use --out-dir{' and --figures' if flag == '--figure' else ''})")
    jobs, taken = [], set()
    for path in paths:
        stem = Path(path).stem
        out_dir = args.out_dir or str(Path(path).parent)
        base, n = Path(out_dir) / stem, 2
        while _same_file_key(base) in taken:  # the same name from two folders into one --out-dir
            base, n = Path(out_dir) / f"{stem}_{n}", n + 1
        taken.add(_same_file_key(base))
        target = base.with_name(base.name + ".blend")
        jobs.append(Job(
            label=os.path.basename(path), blend=path,
            output=_result_path(target, None, ".blend"), report=_result_path(target, None, ".json"),
            figure=_result_path(target, None, ".png") if args.figures else None, **common))
    inputs = {_same_file_key(p): p for p in paths}
    for job in jobs:
        for written in filter(None, (job.output, job.report, job.figure)):
            if _same_file_key(written) in inputs:
                raise UsageError(f"a result would overwrite an input: {inputs[_same_file_key(written)]} "
                                 "(rename it or use --out-dir)")
    return jobs, True


def _no_batch_options(args: argparse.Namespace) -> None:
    if args.out_dir or args.figures or args.jobs != 1:
        raise UsageError("--out-dir, --figures and --jobs are for a batch (several inputs or a folder)")


def _abs(path: str | None) -> str | None:
    return os.path.abspath(path) if path else None


# --------------------------------------------------------------------------------------------
# One take


def check_files(job: Job) -> None:
    """Fail early, with the path, when an input file is missing.

    Raises
    ------
    InvalidInputError
    """
    named = [("scene file", job.blend), ("BVH file", job.bvh), ("audio file", job.audio),
             ("beats file", job.options.beat_file), ("truth file", job.truth)]
    for what, path in named:
        if path and not os.path.isfile(path):
            raise InvalidInputError(f"{what} not found: {path}")


def run_job(job: Job) -> dict:
    """Run one take: open or build its scene, detect, save, write report and figure.

    Returns
    -------
    dict
        The take's outcome for the progress line and ``summary.json``
        (:func:`dance_keypose.cli.batch.outcome`: status, output paths, tempo, counts, accuracy, ...).

    Raises
    ------
    DanceKeyposeError
        For what the user can fix (missing file, no armature, unmappable bones, ...).
    """
    start = time.perf_counter()
    check_files(job)
    truth = load_truth(job.truth) if job.truth else None
    if job.figure:
        _figure_module()
    import bpy

    from ..blender import run as blender_run

    registered = hasattr(bpy.types.Scene, "dance_keypose")
    try:
        return _run_job(job, blender_run, start, truth)
    finally:
        if not registered:  # leave Blender as found: bpy 4.5 hangs at exit with our properties registered
            _unregister_properties()


def _run_job(job: Job, blender_run, start: float, truth: Mapping | None) -> dict:
    import bpy

    if job.blend:
        bpy.ops.wm.open_mainfile(filepath=job.blend, load_ui=False)
    options = job.options
    if job.bvh:
        options = _build_bvh_scene(job)
    scene = _pick_scene(job.scene)
    full = blender_run.detect_key_poses_in_scene(scene, options)
    report = {k: v for k, v in full.items() if k != "_core"}
    core = full.get("_core")
    if core is None and hasattr(blender_run, "last_results"):
        core = blender_run.last_results(scene)
    true_s = None
    if truth is not None:
        true_s = truth_times_s(truth, frame0=float(core["frame0"]), fps=float(core["fps"]), path=job.truth)
        report["accuracy"] = accuracy(report, core, true_s, tolerance_s=job.truth_tolerance_s)
    if job.output:
        Path(job.output).parent.mkdir(parents=True, exist_ok=True)
        bpy.ops.wm.save_as_mainfile(filepath=job.output, check_existing=False, copy=True)
    if job.report:
        write_json(report, job.report)
    if job.figure:
        _figure_module().write_figure(core, job.figure, title=job.label, truth_key_pose_times_s=true_s)
    tempo = report.get("tempo_bpm")
    return outcome(
        input=job.source or bpy.data.filepath or None, start=start, output=job.output, report=job.report,
        figure=job.figure, scene=report.get("scene"), armature=report.get("armature"),
        n_beats=len(report.get("beats", ())), n_key_poses=len(report.get("key_poses", ())),
        tempo_bpm=None if tempo is None else float(tempo), accuracy=report.get("accuracy"),
        warnings=[str(w) for w in report.get("warnings", ())],
    )


# --------------------------------------------------------------------------------------------
# --truth


def load_truth(path: str | os.PathLike) -> dict:
    """Read a truth file (the sample scenes' ``*.truth.json`` format).

    Raises
    ------
    InvalidInputError
        Naming the file when it is not JSON or has neither ``key_poses.frames`` nor ``key_poses.take_s``.
    """
    try:
        truth = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InvalidInputError(f"truth file {path}: not readable JSON ({exc})") from None
    key_poses = truth.get("key_poses") if isinstance(truth, Mapping) else None
    if not isinstance(key_poses, Mapping) or not ({"frames", "take_s"} & set(key_poses)):
        raise InvalidInputError(f"truth file {path}: wants {{\"key_poses\": {{\"frames\": [...]}}}} "
                                "or key_poses.take_s")
    return truth


def truth_times_s(truth: Mapping, *, frame0: float, fps: float, path=None):
    """The true key poses on the run's take clock (s, 0 = scene frame ``frame0``).

    ``key_poses.frames`` are scene frames; ``key_poses.take_s`` are seconds from
    ``take_frames[0]`` when the truth gives it, else from ``frame0``.

    Returns
    -------
    np.ndarray [shape=(k,)], seconds
    """
    import numpy as np

    kp = truth["key_poses"]
    try:
        if "frames" in kp:
            frames = np.asarray(kp["frames"], dtype=float).reshape(-1)
        else:
            first = float(truth["take_frames"][0]) if truth.get("take_frames") else frame0
            frames = first + np.asarray(kp["take_s"], dtype=float).reshape(-1) * fps  # s * frames/s
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"truth file {path}: key poses are not numbers ({exc})") from None
    if not np.all(np.isfinite(frames)):
        raise InvalidInputError(f"truth file {path}: key poses are not finite")
    return np.sort(frames - frame0) / fps  # frames / (frames/s) = s


def accuracy(report: Mapping, core: Mapping, true_s, *, tolerance_s: float | None = None) -> dict:
    """Correct / undetected / mis-detected key poses against the truth (paper §4.2).

    Parameters
    ----------
    report : mapping
        The run's report (its ``beats`` give the default tolerance).
    core : mapping
        The run's core results (``keyposes.key_pose_times_s`` on the take clock, ``fps``).
    true_s : array-like [shape=(k,)], seconds on the take clock
    tolerance_s : float > 0, optional
        Match window; default :data:`TRUTH_TOLERANCE_BEATS` of the median beat interval
        (of the run's beats; 0.1 s when it has fewer than two).

    Returns
    -------
    dict ``{correct, undetected, mis_detected, tolerance_s, n_true, n_detected}``
    """
    import numpy as np

    from ..core import evaluate

    keyposes = core.get("keyposes")
    found_s = np.zeros(0) if keyposes is None else np.asarray(keyposes.key_pose_times_s, dtype=float)
    if tolerance_s is None:
        beat_frames = np.asarray([b["frame"] for b in report.get("beats", ())], dtype=float)
        interval_s = float(np.median(np.diff(beat_frames))) / float(core["fps"]) if beat_frames.size > 1 else 0.4
        tolerance_s = TRUTH_TOLERANCE_BEATS * interval_s
    s = evaluate.score_key_poses(true_s, found_s, tolerance_s=tolerance_s)
    return {"correct": int(s.correct), "undetected": int(s.undetected), "mis_detected": int(s.mis_detected),
            "tolerance_s": float(tolerance_s), "n_true": int(np.size(true_s)), "n_detected": int(found_s.size)}


# --------------------------------------------------------------------------------------------
# Scene set-up


def _unregister_properties() -> None:
    """Remove ``Scene.dance_keypose`` when the run registered it (the add-on itself was not)."""
    import bpy

    if hasattr(bpy.types.Scene, "dance_keypose"):
        from .. import properties

        properties.unregister()


def _build_bvh_scene(job: Job) -> RunOptions:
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

    from ..core.errors import SceneError

    if name is None:
        return bpy.context.scene
    scene = bpy.data.scenes.get(name)
    if scene is None:
        raise SceneError(f"no scene named {name!r}; scenes: {', '.join(s.name for s in bpy.data.scenes)}")
    window = getattr(bpy.context, "window", None)
    if window is not None:
        window.scene = scene
    return scene


def _figure_module():
    """``dance_keypose.report``, imported only for ``--figure`` (it needs matplotlib)."""
    import importlib

    try:
        return importlib.import_module("..report", __package__)
    except ImportError as exc:
        raise DanceKeyposeError(f"--figure needs dance_keypose.report and matplotlib, which cannot be "
                                f"imported here ({exc}); install matplotlib or drop --figure") from None


def _summary_path(args: argparse.Namespace, jobs: Sequence[Job]) -> str:
    """``--out-dir``/summary.json, else in the inputs' common folder (the working folder when none)."""
    if args.out_dir:
        return str(Path(args.out_dir).absolute() / "summary.json")
    try:
        folder = os.path.commonpath(sorted({os.path.dirname(j.blend) for j in jobs}))
    except ValueError:  # inputs on different drives (Windows)
        folder = os.getcwd()
    return str(Path(folder) / "summary.json")


# --------------------------------------------------------------------------------------------
# Entry


def run(args: argparse.Namespace) -> int:
    """The ``detect`` sub-command. Returns the exit status (0, 1 or 2)."""
    try:
        options = options_from_args(args)
        jobs, batch = jobs_from_args(args, options)
    except UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    if any(j.figure for j in jobs):
        try:
            _figure_module()
        except DanceKeyposeError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_FAILED

    if not batch:
        job = jobs[0]
        start = time.perf_counter()
        try:
            row = run_job(job)
        except Exception as exc:  # noqa: BLE001 - one line per error; --debug shows the traceback
            if job.debug:
                raise
            print(f"error: {job.label}: {outcome(input=job.source, start=start, error=exc)['error']}",
                  file=sys.stderr)
            return EXIT_FAILED
        for warning in row["warnings"]:
            print(f"warning: {warning}", file=sys.stderr)
        print(f"{job.label}: {describe(row)}", flush=True)
        if row["accuracy"]:
            a = row["accuracy"]
            print(f"accuracy: {a['correct']} correct, {a['undetected']} undetected, {a['mis_detected']} "
                  f"mis-detected (of {a['n_true']} true, within ±{a['tolerance_s']:.3f} s)")
        if job.report:
            print(f"report: {job.report}")
        if job.figure:
            print(f"figure: {job.figure}")
        return EXIT_OK

    if args.out_dir:
        Path(args.out_dir).mkdir(parents=True, exist_ok=True)
    rows = run_batch(jobs, n_jobs=args.jobs, run_one=run_job, check=check_files)
    summary = write_summary(rows, _summary_path(args, jobs), options=dataclasses.asdict(options))
    n_failed = sum(1 for r in rows if not r["ok"])
    print(f"{len(jobs) - n_failed} of {len(jobs)} takes done, {n_failed} failed; summary: {summary}", flush=True)
    return EXIT_FAILED if n_failed else EXIT_OK

"""``detect``'s command line -> the takes to run: :class:`Job` values, with their inputs and outputs.

:func:`options_from_args` turns the parsed options into :class:`RunOptions`;
:func:`jobs_from_args` into one :class:`Job` per take (a single take, ``--bvh``, the file
open in Blender, a batch of ``.blend`` files and folders, or the takes of one shard of a
``--manifest``, :func:`manifest_jobs`), every path absolute and normalised, each take's outputs
checked against every input and each other
(:func:`dance_keypose.cli.outputs.check_outputs`) before anything runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from ..core.params import KeyPoseParams
from ..run_options import RunOptions
from .beat_options import beat_params_from_args
from .manifest import RESULT_SUFFIX  # the suffix of each input's result file and report (cli.detect uses it too)
from .outputs import check_outputs, same_file_key
from .validators import UsageError

_KEY = KeyPoseParams()
_RUN = RunOptions()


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
    csv: str | None = None  # CSV of the structure (report_csv) to write
    truth: str | None = None  # JSON of the true key poses to score against (and draw)
    truth_tolerance_s: float | None = None  # None = TRUTH_TOLERANCE_BEATS of the beat interval
    debug: bool = False
    key: str | None = None  # a manifest take's key (:mod:`.manifest`); None outside a manifest

    @property
    def source(self) -> str | None:
        """The input file (.blend or BVH); None for the file already open."""
        return self.blend or self.bvh

    def inputs(self) -> dict[str, str | None]:
        """Every file this take reads (never written): ``what -> path``."""
        return {"scene file": self.blend, "BVH file": self.bvh, "music": self.audio,
                "beats file": self.options.beat_file, "truth file": self.truth}

    def outputs(self) -> list[tuple[str, str | None, str]]:
        """Every file this take writes: ``(option, path, kind)`` for :func:`~.outputs.check_outputs`."""
        return [("--output", self.output, "blend"), ("--report", self.report, "json"),
                ("--figure", self.figure, "png"), ("--csv", self.csv, "csv")]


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
    if args.tempo_hint is not None and not args.tempo_min <= args.tempo_hint <= args.tempo_max:
        raise UsageError(f"--tempo-hint {args.tempo_hint:g} must lie in --tempo-min..--tempo-max "
                         f"({args.tempo_min:g}-{args.tempo_max:g} BPM)")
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
        beat=beat, keypose=keypose, beat_names=args.beat_names, beat_check=args.beat_check,
        write_clips=args.write_clips, first_downbeat=args.first_downbeat,
        vocabulary=os.path.abspath(args.vocabulary) if args.vocabulary else None,
    )


def result_path(source: str | os.PathLike, out_dir: str | None, ext: str) -> str:
    """``<out_dir or the source's folder>/<stem>_keyposes<ext>``, absolute and normalised."""
    src = Path(source)
    folder = Path(out_dir) if out_dir else src.parent
    return os.path.abspath(folder / f"{src.stem}{RESULT_SUFFIX}{ext}")


def expand_inputs(inputs: Sequence[str]) -> tuple[list[str], bool]:
    """Files as given, folders -> their ``*.blend`` (sorted, our results excepted).

    A file named twice (also through a symlink, or as a file and inside a folder) is one take.

    Returns
    -------
    (paths, is_batch) : tuple[list[str], bool]
        Absolute, normalised paths (missing files kept: they fail as takes); batch when more
        than one input or a folder.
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
            paths += [os.path.abspath(p) for p in found]
        elif path.suffix.lower() != ".blend":
            hint = " (a BVH take goes with --bvh TAKE.bvh --audio MUSIC)" if path.suffix.lower() == ".bvh" else ""
            raise UsageError(f"{item!r} is not a .blend file{hint}")
        else:
            paths.append(os.path.abspath(path))
    seen: set[str] = set()
    unique = [p for p in paths if not (same_file_key(p) in seen or seen.add(same_file_key(p)))]
    return unique, batch


def jobs_from_args(args: argparse.Namespace, options: RunOptions) -> tuple[list[Job], bool]:
    """The takes to run and whether this is a batch; every take's outputs checked.

    Raises
    ------
    UsageError
        For contradictory inputs (``--bvh`` with scene files, batch with ``--output``, ...),
        an output that would overwrite an input or another output, or cannot be written.
    """
    jobs, batch = _jobs(args, options)
    if not batch:
        (job,) = jobs
        check_outputs(job.inputs().items(), job.outputs())
        return jobs, False
    inputs = [item for job in jobs for item in job.inputs().items()]
    outputs = [item for job in jobs for item in job.outputs()]
    check_outputs(inputs, outputs, advice="rename the input or use --out-dir")
    for job in jobs:
        check_batch_results(job)
    return jobs, True


def _jobs(args: argparse.Namespace, options: RunOptions) -> tuple[list[Job], bool]:
    bvh_only = [name for name, value in (("--audio", args.audio), ("--bvh-scale", args.bvh_scale)) if value]
    if args.audio_offset_s:
        bvh_only.append("--audio-offset")
    if args.truth_tolerance_s is not None and not args.truth:
        raise UsageError("--truth-tolerance goes with --truth TRUTH.json")
    common = dict(options=options, scene=args.scene, debug=args.debug)
    single = dict(report=_abs(args.report), figure=_abs(args.figure), csv=_abs(args.csv), truth=_abs(args.truth),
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
                  audio=_abs(args.audio), audio_offset_s=args.audio_offset_s, bvh_scale=args.bvh_scale,
                  output=_abs(args.output) or result_path(args.bvh, None, ".blend"), **single)
        return [job], False
    if bvh_only:
        raise UsageError(f"{', '.join(bvh_only)} only go with --bvh")
    if not args.inputs:
        if "bpy" not in sys.modules:
            raise UsageError("no input: give SCENE.blend (or folders for a batch), or --bvh TAKE.bvh --audio MUSIC")
        _no_batch_options(args)
        import bpy

        current = bpy.data.filepath
        output = _abs(args.output) or (result_path(current, None, ".blend") if current else None)
        label = os.path.basename(current) if current else "(unsaved file)"
        return [Job(label=label, blend=None, output=output, **single)], False

    paths, batch = expand_inputs(args.inputs)
    if not batch:
        _no_batch_options(args)
        output = _abs(args.output) or result_path(paths[0], None, ".blend")
        if not args.output and same_file_key(output) == same_file_key(paths[0]):
            raise UsageError(f"the default result {output} is the input itself (a symlink): name the result "
                             "with --output")
        return [Job(label=os.path.basename(paths[0]), blend=paths[0], output=output, **single)], False

    for flag, value in (("--output", args.output), ("--report", args.report), ("--figure", args.figure),
                        ("--csv", args.csv), ("--truth", args.truth)):
        if value:
            also = {"--figure": " and --figures", "--csv": " and --csvs"}.get(flag, "")
            raise UsageError(f"{flag} names one file: a batch writes <name>{RESULT_SUFFIX}.* per take "
                             f"(use --out-dir{also})")
    jobs, taken = [], {}
    for path in paths:  # a take's result names depend on the take alone (and --out-dir)
        out_dir = os.path.abspath(args.out_dir) if args.out_dir else None
        output = result_path(path, out_dir, ".blend")
        if same_file_key(output) in taken:
            raise UsageError(f"{taken[same_file_key(output)]} and {path} would both write {output}: give them "
                             "separate --out-dir runs, or list them in a --manifest (its results mirror the "
                             "folders)")
        taken[same_file_key(output)] = path
        jobs.append(Job(
            label=os.path.basename(path), blend=path, output=output, report=result_path(path, out_dir, ".json"),
            figure=result_path(path, out_dir, ".png") if args.figures else None,
            csv=result_path(path, out_dir, ".csv") if args.csvs else None, **common))
    return jobs, True


def check_batch_results(job: Job) -> None:
    """A batch replaces only its own results: an existing ``<name>_keyposes.blend`` only when a report of
    ours beside it names it as this take's result, and a report only when it is this take's.

    Raises
    ------
    UsageError
    """
    from .outputs import read_json

    report = read_json(job.report) if job.report and os.path.isfile(job.report) else None
    recorded = report.get("input") if isinstance(report, dict) else None
    if recorded and job.source and same_file_key(recorded) != same_file_key(job.source):
        raise UsageError(f"{job.report} holds the result of another take ({recorded}), not of {job.source}: "
                         "use another --out-dir")
    if not job.output or not os.path.lexists(job.output) or (os.path.isfile(job.output)
                                                             and os.path.getsize(job.output) == 0):
        return  # nothing there, or an empty file (nothing of the user's to lose)
    run = report.get("run") if isinstance(report, dict) else None
    named = (run.get("outputs") or {}).get("--output") if isinstance(run, dict) else None
    if not named or same_file_key(named) != same_file_key(job.output):
        raise UsageError(f"{job.output} exists and is not a result dance_keypose wrote (no report of ours "
                         "names it): move it away or use --out-dir")


def _no_batch_options(args: argparse.Namespace) -> None:
    if args.out_dir or args.figures or args.csvs or args.jobs != 1:
        raise UsageError("--out-dir, --figures, --csvs and --jobs are for a batch (several inputs or a folder)")


def _abs(path: str | None) -> str | None:
    return os.path.abspath(path) if path else None


@dataclasses.dataclass(frozen=True)
class ManifestRun:
    """The takes of one shard of a manifest, and where its summaries go."""

    manifest: object  # manifest.Manifest
    shard: tuple[int, int]  # (K, N)
    jobs: list[Job]
    out_dir: str
    sharded: bool  # --shard given: write only the shard's summary (else also the merged one)

    def summaries(self) -> list[str]:
        """The shard's summary, and without ``--shard`` also the merged one."""
        from .manifest import SUMMARY_NAME, shard_summary_name

        own = [os.path.join(self.out_dir, shard_summary_name(*self.shard))]
        return own if self.sharded else [*own, os.path.join(self.out_dir, SUMMARY_NAME)]


def manifest_jobs(args: argparse.Namespace, options: RunOptions) -> ManifestRun:
    """The takes of ``--manifest`` FILE's shard ``--shard K/N``, one :class:`Job` each, outputs checked.

    Each take's own options (``.blend``, or ``.bvh`` with ``audio``, ``audio_offset``, ``bvh_scale``;
    ``armature``, ``scene``, ``sound_strip``, ``truth``) replace the command line's; results go to
    :func:`~.manifest.outputs_for` under ``--out-dir`` (default: the manifest's folder).

    Returns
    -------
    ManifestRun

    Raises
    ------
    UsageError
        For options that name one take's files, a bad ``--shard``, or outputs that collide.
    ManifestError
        For an unreadable or invalid manifest.
    """
    from . import manifest as mf

    given = [flag for flag, value in (("SCENE.blend inputs", args.inputs), ("--bvh", args.bvh),
                                      ("--audio", args.audio), ("--bvh-scale", args.bvh_scale),
                                      ("--audio-offset", args.audio_offset_s), ("--output", args.output),
                                      ("--report", args.report), ("--figure", args.figure),
                                      ("--csv", args.csv), ("--truth", args.truth)) if value]
    if given:
        raise UsageError(f"--manifest lists the takes and their files: {', '.join(given)} cannot go with it "
                         "(per-take options go on the manifest's JSON lines)")
    try:
        shard = mf.parse_shard(args.shard or "1/1")
    except mf.ManifestError as exc:
        raise UsageError(str(exc)) from None
    manifest = mf.read_manifest(args.manifest)
    out_dir = os.path.abspath(args.out_dir) if args.out_dir else str(manifest.folder)
    jobs = []
    for take in mf.shard_takes(manifest.takes, *shard):
        paths = mf.outputs_for(take, out_dir)
        own = {name: getattr(take, name) for name in ("armature", "sound_strip") if getattr(take, name)}
        bvh = take.is_bvh
        jobs.append(Job(
            label=take.key, key=take.key, options=dataclasses.replace(options, **own) if own else options,
            blend=None if bvh else take.input, bvh=take.input if bvh else None, audio=take.audio,
            audio_offset_s=take.audio_offset_s, bvh_scale=take.bvh_scale, scene=take.scene or args.scene,
            output=paths["output"], report=paths["report"], figure=paths["figure"] if args.figures else None,
            csv=str(Path(paths["report"]).with_suffix(".csv")) if args.csvs else None,
            truth=take.truth, truth_tolerance_s=args.truth_tolerance_s, debug=args.debug))
    inputs = [item for job in jobs for item in job.inputs().items()]
    check_outputs(inputs, [item for job in jobs for item in job.outputs()],
                  advice="rename the input or use another --out-dir")
    for job in jobs:
        check_batch_results(job)
    return ManifestRun(manifest=manifest, shard=shard, jobs=jobs, out_dir=out_dir, sharded=bool(args.shard))

"""``detect``: beats and key poses of one take or a batch of takes, headless: its options and its entry.

One take::

    python -m dance_keypose detect SCENE.blend [options]
    python -m dance_keypose detect --bvh TAKE.bvh --audio MUSIC [--audio-offset S] [--bvh-scale F] [options]
    blender -b SCENE.blend --command dance_keypose detect [options]     (the open file)

Batch: several ``.blend`` files and/or folders (every ``*.blend`` inside, our own
``*_keyposes.blend`` results excepted), or ``--manifest FILE [--shard K/N]`` (:mod:`.manifest`),
run in ``--jobs`` worker processes; one result file and one report per take plus
``dance_keypose_summary.json`` (a shard: ``dance_keypose_summary.shard-K-of-N.json``, merged by
``summary merge``, :mod:`.merge`); a take that fails is reported and the others still run; the
same command again finishes a stopped batch (up-to-date takes are kept, :mod:`.resume`).

The jobs come from :mod:`.jobs` (paths checked by :mod:`.outputs` before anything runs),
one take runs in :mod:`.take`, the batch in :mod:`.batch`, its summary in :mod:`.summary`,
``--truth`` scoring in :mod:`.truth`. ``bpy`` and the analysis modules are imported only
when a take runs, so ``--help`` and bad usage need no Blender. Exit codes: 0 success,
1 a take or a file failed, 2 bad usage, 130/143 stopped by SIGINT/SIGTERM.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

from ..core.errors import DanceKeyposeError
from ..run_options import BEAT_NAMES, RunOptions
from . import interrupts
from . import validators as v
from .beat_options import add_beat_options
from .exits import EXIT_FAILED, EXIT_OK, EXIT_USAGE
from .jobs import RESULT_SUFFIX, jobs_from_args, options_from_args
from .keypose_options import add_beat_check_option, add_keypose_options
from .progress_lines import add_progress_option, progress_printer
from .stdout import say
from .summary import (
    SUMMARY_NAME,
    check_summary_path,
    counts,
    describe,
    drop_summaries,
    outcome,
    summary_path,
    write_summary,
)
from .truth import TRUTH_TOLERANCE_BEATS
from .validators import UsageError

_RUN = RunOptions()


def _roles_epilog() -> str:
    from ..blender.bones import ROLE_HELP  # no bpy, numpy or scipy: role names from core.params
    from ..core.params import CM_ROLES, REQUIRED_ROLES

    width = max(len(r) for r in REQUIRED_ROLES + CM_ROLES)
    lines = ["roles for --bone ROLE=BONE (a role's joint is the HEAD of the bone):",
             "  required (mapped automatically when the names are common, else give them):"]
    lines += [f"    {r:<{width}}  {ROLE_HELP.get(r, '')}".rstrip() for r in REQUIRED_ROLES]
    lines.append("  centre of mass (mapped when found; the CM falls back to fewer segments without them):")
    lines += [f"    {r:<{width}}  {ROLE_HELP.get(r, '')}".rstrip() for r in CM_ROLES]
    lines += [
        "",
        "batch: give several .blend files and/or folders; each take writes <name>_keyposes.blend and",
        "<name>_keyposes.json (into --out-dir, else beside the input) and the batch writes",
        f"{SUMMARY_NAME} (into --out-dir, else into the inputs' folder when they share one). Run the",
        "same command again to finish an interrupted batch: up-to-date takes are kept (--no-skip-existing",
        "redoes them). Many takes, many machines: --manifest FILE --shard K/N, then `summary merge OUT`",
        "(Flamenco: farm/README.md).",
        "inputs (scene, BVH, music, beats and truth files) are never written; outputs are checked first.",
        "exit status: 0 success, 1 a take or a file failed, 2 bad usage, 130/143 stopped by SIGINT/SIGTERM.",
    ]
    return "\n".join(lines)


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``detect`` sub-command; every default is read from RunOptions / BeatParams / KeyPoseParams."""
    p = subparsers.add_parser(
        "detect",
        help="beats and key poses of a take (a .blend, a BVH + music, or a batch); needs bpy",
        description="Detect the beats of the music and the key poses of the dance (Shiratori et al. 2004) "
                    "in a Blender scene, write beat/key-pose markers, pose assets and segments into a copy "
                    "of the scene, and a JSON report.",
        epilog=_roles_epilog,  # built only when the help is printed (it imports the core)
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    src = p.add_argument_group("input")
    src.add_argument("inputs", nargs="*", metavar="SCENE.blend",
                     help="scene file(s) or folder(s) of .blend files; several = batch; none inside Blender "
                          "(or a script that imported bpy) = the file already open")
    src.add_argument("--bvh", metavar="TAKE.bvh", help="build the scene from a BVH take (Blender's importer)")
    src.add_argument("--audio", metavar="MUSIC", help="with --bvh: the music (wav, flac, ogg, mp3)")
    src.add_argument("--audio-offset", type=v.ANY_SECONDS, default=0.0, metavar="SECONDS", dest="audio_offset_s",
                     help=v.ranged_help("with --bvh: music time (s) that plays at the take's first frame",
                                        v.ANY_SECONDS))
    src.add_argument("--bvh-scale", type=v.POSITIVE, default=None, metavar="FACTOR",
                     help=v.ranged_help("with --bvh: BVH units -> metres", v.POSITIVE,
                                        "detected from the skeleton's height"))
    src.add_argument("--scene", metavar="NAME", help="scene to analyse (default: the file's active scene)")
    src.add_argument("--armature", metavar="NAME", default=_RUN.armature,
                     help="armature object (default: the active object, else the only armature)")
    src.add_argument("--sound-strip", metavar="NAME", default=_RUN.sound_strip,
                     help="sound strip with the music (default: the only unmuted sound strip)")
    src.add_argument("--bone", action="append", default=[], metavar="ROLE=BONE",
                     help="map a body role to a bone (repeatable; roles below)")
    src.add_argument("--frame-range", type=v.FRAME, nargs=2, metavar=("START", "END"),
                     default=_RUN.frame_range,
                     help="inclusive scene frames to analyse, START <= END, inside the take (a range reaching "
                          "beyond it is clipped, one wholly outside it refused) (default: the whole take)")

    beats = p.add_argument_group("beats (paper §2)")
    beats.add_argument("--beats", default=_RUN.beat_source, metavar="audio|markers|FILE",
                       help="where the beats come from: the sound strip's audio, existing timeline markers, "
                            "or a FILE of times (one second value per line; `time position` per line, the "
                            "beat/downbeat TSV of neural trackers such as madmom or beat_this, 1 = downbeat, "
                            "whose positions become the counts; or `beats --json` output; "
                            "in the sound strip's audio time when the scene has one, else seconds from the "
                            "scene's first frame) (default: %(default)s)")
    beats.add_argument("--beat-markers", default=_RUN.beat_marker_glob, metavar="GLOB",
                       help="with --beats markers: marker names to use, never ours (default: %(default)s)")
    add_beat_options(beats, method_flag="--beat-method")  # one definition, shared with `beats`
    beats.add_argument("--beat-names", choices=BEAT_NAMES, default=_RUN.beat_names,
                       help="beat markers' names: 'count' = bar.beat (dkp 12.1 on the downbeat of bar 12, "
                            "dkp 9.1 [5] where the 5th 8-count phrase starts), 'downbeats' = only the downbeats "
                            "named, 'plain' = dkp_beat_001, ...; without a meter always plain (default: %(default)s)")
    add_beat_check_option(beats)

    add_keypose_options(p.add_argument_group("key poses (paper §3)"))  # shared with `analyse`

    out = p.add_argument_group("output")
    out.add_argument("--output", metavar="OUT.blend",
                     help=f"result file, *.blend, never an input (default: <input>{RESULT_SUFFIX}.blend beside "
                          "the input)")
    out.add_argument("--report", metavar="REPORT.json",
                     help="write the JSON report (never over an input, the result, or a file we did not write)")
    out.add_argument("--figure", metavar="PNG", help="draw the run (needs matplotlib)")
    out.add_argument("--csv", metavar="FILE.csv",
                     help="write the structure as one CSV table for other tools: beats, bars, key poses and "
                          "moves (never over an input or a file we did not write)")
    out.add_argument("--write-clips", action=argparse.BooleanOptionalAction, default=_RUN.write_clips,
                     help="also add the segments as clips: one NLA strip per segment, named with its label, "
                          "on a new muted NLA track of the armature (default: %(default)s)")
    out.add_argument("--vocabulary", metavar="VOCAB.json", default=_RUN.vocabulary,
                     help="a move vocabulary shared by takes: read (made when absent), the labels named after its "
                          "entries, and written back with the figures it had not seen; a batch shares one file, so "
                          "the same figure in two takes gets the same label")
    out.add_argument("--truth", metavar="TRUTH.json",
                     help="true key poses to score against: a JSON with key_poses.frames (scene frames) or "
                          "key_poses.take_s (s from take_frames[0], else from the first analysed frame), as "
                          "the sample scenes' *.truth.json; adds an 'accuracy' block {correct, undetected, "
                          "mis_detected, tolerance_s} to the report and draws them in --figure")
    out.add_argument("--truth-tolerance", type=v.POSITIVE_SECONDS, default=None, metavar="S",
                     dest="truth_tolerance_s",
                     help=v.ranged_help("with --truth: match window, s", v.POSITIVE_SECONDS,
                                        f"{TRUTH_TOLERANCE_BEATS:g} of the median beat interval"))
    out.add_argument("--out-dir", metavar="DIR",
                     help=f"batch: folder for results, reports and {SUMMARY_NAME} (default: "
                          "beside each input; required when the inputs lie in several folders)")
    out.add_argument("--figures", action="store_true", help=f"batch: also draw <name>{RESULT_SUFFIX}.png per take")
    out.add_argument("--csvs", action="store_true",
                     help=f"batch: also write <name>{RESULT_SUFFIX}.csv (as --csv) beside each take's report")
    out.add_argument("--jobs", type=v.JOBS, default=1, metavar="N",
                     help=v.ranged_help("batch: worker processes", v.JOBS))
    out.add_argument("--debug", action="store_true", help="print the traceback of unexpected errors")
    _add_batch_options(p)
    p.set_defaults(run=run)
    return p


def _add_batch_options(p: argparse.ArgumentParser) -> None:
    """Manifests, shards, re-runs (``farm/README.md`` runs them on Flamenco)."""
    farm = p.add_argument_group("manifests, shards and re-runs")
    farm.add_argument("--manifest", metavar="FILE",
                      help="the takes to run, one a line: a path (relative to the manifest's folder) or a JSON "
                           'object with per-take options, e.g. {"input": "d1/t.bvh", "audio": "d1/m.flac", '
                           '"audio_offset": 0.5, "bvh_scale": 0.01, "armature": "A", "scene": "S", '
                           '"sound_strip": "M", "truth": "d1/t.truth.json"}; no SCENE.blend inputs with it. '
                           "Results mirror the inputs' relative paths under --out-dir (default: the manifest's "
                           f"folder): d1/t.bvh -> OUT/d1/t{RESULT_SUFFIX}.{{blend,json}}")
    farm.add_argument("--shard", metavar="K/N",
                      help="with --manifest: run shard K of N (1 <= K <= N; every take in exactly one shard, "
                           "by a hash of its path) and write OUT/dance_keypose_summary.shard-K-of-N.json; "
                           "`summary merge OUT` merges the shards (default: 1/1, which also writes the merged "
                           f"{SUMMARY_NAME})")
    farm.add_argument("--skip-existing", action=argparse.BooleanOptionalAction, default=None,
                      help="keep a take whose result and report are complete and up to date (the report's "
                           "'run' block: the same program version, the same options, its input files of the "
                           "same size and time) instead of running it again; --no-skip-existing redoes every "
                           "take (default: on for a batch and a manifest, so the same command finishes a "
                           "stopped run; off for one take, where it needs --report)")
    farm.add_argument("--allow-failed-takes", action="store_true",
                      help="batch/manifest: exit 0 when some takes failed (they are listed in the summary), "
                           "so that a farm does not retry the task")
    add_progress_option(farm)


def run(args: argparse.Namespace) -> int:
    """The ``detect`` sub-command. Returns the exit status (0, 1, 2, or 128 + the signal)."""
    manifest = None
    try:
        options = options_from_args(args)
        if args.manifest:
            from .jobs import manifest_jobs

            manifest = manifest_jobs(args, options)
            jobs, batch, summary = manifest.jobs, True, None
            for path in manifest.summaries():
                check_summary_path(path, jobs)
        else:
            if args.shard:
                raise UsageError("--shard K/N goes with --manifest FILE")
            jobs, batch = jobs_from_args(args, options)
            summary = summary_path(args.out_dir, [j.blend for j in jobs]) if batch else None
            if summary:
                check_summary_path(summary, jobs)
            if not batch and args.progress_lines:
                raise UsageError("--progress-lines is for a batch (several inputs, a folder or --manifest)")
            if not batch and args.skip_existing and not jobs[0].report:
                raise UsageError("--skip-existing for one take needs --report REPORT.json (it records what made "
                                 "the result)")
    except UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    from .needs import missing

    why = missing(figure=any(j.figure for j in jobs) or bool(getattr(args, "figures", False)))
    if why:
        print(f"error: {why}", file=sys.stderr)
        return EXIT_FAILED
    from . import take

    if any(j.figure for j in jobs):
        try:
            take.figure_module()
        except DanceKeyposeError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return EXIT_FAILED
    if batch:
        return _run_batch(args, jobs, summary, options, manifest)
    return _run_single(jobs[0], take, skip=bool(args.skip_existing))


def _run_single(job, take, *, skip: bool) -> int:
    start = time.perf_counter()
    if skip:
        from .resume import reused_row

        kept = reused_row(job)
        if kept is not None:
            print(f"{job.label}: {describe(kept)}", flush=True)
            return EXIT_OK
    try:  # a signal ends the run at once (128 + signal) unless the files are being written
        with interrupts.catch(exit_now=True, say=f"error: {job.label}: stopped before writing anything"):
            row = take.run_job(job)
    except Exception as exc:  # noqa: BLE001 - one line per error; --debug shows the traceback
        if job.debug:
            raise
        print(f"error: {job.label}: {outcome(input=job.source, start=start, error=exc)['error']}", file=sys.stderr)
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
    if job.figure and row["figure"]:
        print(f"figure: {job.figure}")
    if job.csv and row["status"] == "ok":
        print(f"csv: {job.csv}")
    return EXIT_OK


def _run_batch(args: argparse.Namespace, jobs, summary: str | None, options: RunOptions, manifest=None) -> int:
    """Run the takes; write the batch's summary (or the shard's, and without --shard the merged one)."""
    from .batch import run_batch
    from .resume import reused_row
    from .take import check_files, run_job

    reuse = None if args.skip_existing is False else reused_row
    take_done = progress_printer() if args.progress_lines else None
    drop_summaries([summary] if manifest is None else manifest.summaries())
    try:
        return _batch_and_summary(args, jobs, summary, options, manifest,
                                  run_batch(jobs, n_jobs=args.jobs, run_one=run_job, check=check_files, reuse=reuse,
                                            take_done=take_done, log=say))
    finally:
        interrupts.release()


def _write_summaries(rows, summary, manifest, settings, name) -> list:
    """The batch's summary, or the shard's (and without --shard the merged one); their paths."""
    if manifest is None:
        return [write_summary(rows, summary, options=settings, interrupted_by=name)]
    from .merge import write_merged, write_shard_summary

    paths = [write_shard_summary(rows, manifest.out_dir, manifest=manifest.manifest,
                                 shard=manifest.shard, options=settings, interrupted_by=name)]
    if not manifest.sharded:
        paths.append(write_merged(manifest.out_dir, manifest=manifest.manifest)[0])
    return paths


def _batch_and_summary(args, jobs, summary, options, manifest, ran) -> int:
    rows, signum = ran
    for job, row in zip(jobs, rows):
        row["key"] = job.key
    name = interrupts.signal_name(signum) if signum else None
    settings = dataclasses.asdict(options)
    # the takes are done (or stopped): a signal now waits until the summary is whole, and the summary
    # says what was done, so a late signal does not change the outcome
    with interrupts.catch(), interrupts.writing():
        interrupts.release()  # a signal since the takes ended is noted now, and the summary still written
        try:
            paths = _write_summaries(rows, summary, manifest, settings, name)
        except OSError as exc:  # a full disk, a folder gone: one line, the takes' own files are written
            where = summary or manifest.out_dir
            print(f"error: cannot write the summary in {where}: {exc.strerror or exc}; no summary is left, the "
                  "takes that ended have their results and reports: run the same command again once there is "
                  "room", file=sys.stderr)
            return EXIT_FAILED
        n = counts(rows)
        line = f"{n['n_ok']} of {len(jobs)} takes done, {n['n_empty']} without beats, {n['n_failed']} failed"
        if manifest is not None and manifest.sharded:
            line = f"shard {manifest.shard[0]}/{manifest.shard[1]}: {line}"
        if n["n_reused"]:
            line += f" ({n['n_reused']} up to date, kept)"
        if signum:
            line += f"; stopped by {name}: {n['n_interrupted']} interrupted, {n['n_not_started']} not started " \
                    "(run the same command again to finish)"
        say(f"{line}; summary: {', '.join(map(str, paths))}", flush=True)
    if signum:
        return interrupts.exit_status(signum)
    return EXIT_FAILED if n["n_failed"] and not args.allow_failed_takes else EXIT_OK

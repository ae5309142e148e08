"""``analyse``: beats and key poses of a BVH take and its music, without Blender.

::

    python -m dance_keypose analyse TAKE.bvh [--audio MUSIC] [--audio-offset S] [--bvh-scale F] [--bone ROLE=JOINT]
                                    [beat options] [--beat-check ...] [--mode ...] [key-pose options]
                                    [--json OUT.json] [--csv OUT.csv]

The take is read by :mod:`dance_keypose.core.bvh_take` in blocks of frames (only the joints the roles need,
placed where Blender's BVH importer puts the heads of their bones: ``detect --bvh`` reads the same positions),
the music is tracked from its file in blocks (:mod:`dance_keypose.core.onset_blocks`), and the pure pipeline
:func:`dance_keypose.core.analyse.analyse` runs on them: the take's keys are never held by Blender, so a long
take needs a fraction of the memory of ``detect``. No ``bpy`` is imported.

Frames are numbered as after Blender's import (the file's first frame is frame 1), so the JSON report has
``detect``'s layout (:func:`dance_keypose.report.report_dict`, schema 2) with the beats' and key poses'
frames of ``detect --bvh`` on the same files; it names no scene, asset or marker (``scene`` is the file's
name, ``armature`` null, ``bones`` role -> joint) and adds ``"bvh": {"path", "scale", "fps", "frames"}``
and ``"audio": {"path", "offset_s"}``. ``--csv`` writes the table of ``detect --csv``. The options mean
what they mean for ``detect``; the music is placed as ``detect --bvh`` places its strip: music time
``--audio-offset`` plays at the take's first frame. Exit codes as ``detect``: 0 success (also when no
beat is found: status ``empty``), 1 a file failed, 2 bad usage.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from pathlib import Path

from ..run_options import RunOptions
from . import validators as v
from .beat_options import add_beat_options
from .exits import EXIT_OK, EXIT_USAGE
from .keypose_options import add_beat_check_option, add_keypose_options
from .stdout import say
from .validators import UsageError

_RUN = RunOptions()
#: What ``options_from_args`` reads that a BVH take does not offer: detect's defaults (the beats from the audio).
NOT_OFFERED = {"armature": _RUN.armature, "sound_strip": _RUN.sound_strip, "beats": "audio",
               "beat_markers": _RUN.beat_marker_glob, "frame_range": _RUN.frame_range, "beat_names": _RUN.beat_names,
               "write_clips": _RUN.write_clips, "vocabulary": _RUN.vocabulary}


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``analyse`` sub-command; its options are ``detect``'s (cli/beat_options.py, cli/keypose_options.py)."""
    p = subparsers.add_parser(
        "analyse", help="beats and key poses of a BVH take and its music (no Blender needed, bounded memory)",
        description="Detect the beats of the music and the key poses of a BVH take (Shiratori et al. 2004) without "
                    "Blender: the take is read in blocks, the music tracked in blocks; writes a JSON report "
                    "(detect's layout) and a CSV.")
    src = p.add_argument_group("input")
    src.add_argument("take", metavar="TAKE.bvh", help="the take: a BVH file (any channel order, any units)")
    src.add_argument("--audio", metavar="MUSIC", help="the music (wav, flac, ogg, mp3); needed by modes on beats")
    src.add_argument("--audio-offset", type=v.ANY_SECONDS, default=0.0, metavar="SECONDS", dest="audio_offset_s",
                     help=v.ranged_help("music time (s) that plays at the take's first frame", v.ANY_SECONDS))
    src.add_argument("--bvh-scale", type=v.POSITIVE, default=None, metavar="FACTOR",
                     help=v.ranged_help("BVH units -> metres", v.POSITIVE, "detected from the skeleton's height"))
    src.add_argument("--bone", action="append", default=[], metavar="ROLE=JOINT",
                     help="map a body role to a BVH joint (repeatable; roles: detect --help)")
    beats = p.add_argument_group("beats (paper §2)")
    add_beat_options(beats, method_flag="--beat-method")
    add_beat_check_option(beats)
    add_keypose_options(p.add_argument_group("key poses (paper §3)"))
    out = p.add_argument_group("output")
    out.add_argument("--json", metavar="OUT.json", help="write the JSON report (never over an input or a file "
                                                        "we did not write)")
    out.add_argument("--csv", metavar="OUT.csv", help="write the structure as one CSV table (as detect --csv)")
    p.set_defaults(run=run, **NOT_OFFERED)
    return p


def _checked(args):
    """The run's options and absolute paths, checked before anything is read (UsageError: exit 2)."""
    from ..core.params import mode_traits
    from .jobs import options_from_args
    from .outputs import check_outputs

    options = options_from_args(args)
    take = os.path.abspath(args.take)
    audio = os.path.abspath(args.audio) if args.audio else None
    if audio is None and mode_traits(options.keypose.mode).uses_music:
        raise UsageError(f"--mode {options.keypose.mode} places the key poses on the music's beats: give --audio "
                         "MUSIC (or --mode no_music)")
    outputs = [(name, os.path.abspath(path) if path else None, kind)
               for name, path, kind in (("--json", args.json, "json"), ("--csv", args.csv, "csv"))]
    check_outputs([("BVH take", take), ("music", audio)], outputs)
    return options, take, audio, dict((name, path) for name, path, _ in outputs)


def _music(audio: str | None, offset_s: float):
    """The music as ``detect --bvh`` places its strip: music time ``offset_s`` at the take's first frame, heard
    from the take's start (or later, for a negative offset) to the music's end."""
    from ..core.analyse import Music
    from ..core.audio import audio_info

    if audio is None:
        return None
    info = audio_info(audio)
    return Music(None, float(info.sr), offset_s=-offset_s, audible_s=(max(0.0, -offset_s), info.duration_s - offset_s),
                 where=f"the music {audio!r}", path=audio)


def analyse_take(take: str, audio: str | None, options, *, audio_offset_s: float = 0.0,
                 scale: float | None = None) -> tuple:
    """The analysis of a BVH take and its music: ``(RunResult, BvhTake)``, no Blender involved.

    Raises
    ------
    InvalidInputError, AudioError, BoneMappingError
        A bad file, a role no joint plays.
    """
    from ..blender.bones import map_bone_names  # plain names: no bpy
    from ..core.analyse import analyse
    from ..core.bvh import read_bvh_skeleton
    from ..core.bvh_take import read_bvh_positions
    from ..run_options import analysis_options
    from ..run_result import Beats, RunResult, TakeClock, Written

    skeleton = read_bvh_skeleton(take)
    joints = map_bone_names(skeleton.names, overrides=dict(options.bones) or None, armature_name=Path(take).name)
    music = _music(audio, audio_offset_s)  # a bad music file is refused before the take is read
    bvh = read_bvh_positions(take, joints, scale=scale)
    clock = TakeClock(fps=bvh.fps, frame0=1, n_frames=bvh.n_frames)  # frame 1 = the file's first, as imported
    an = analyse(bvh.positions, fps=clock.fps, music=music, options=analysis_options(options, clock))
    beats = None
    if an.grid is not None:
        frames = clock.frames(an.grid.times)
        beats = Beats(frames=frames, audio_s=None, strength=None, tempo_bpm=None, source="audio",
                      key="").with_grid(dataclasses.replace(an.grid, times=frames, rate=clock.fps))
        beats = dataclasses.replace(beats, result=an.tracked, check=an.check)
    result = RunResult(scene=Path(take).stem, options=options, clock=clock, beats=beats, armature=None,
                       bones=joints, keyposes=an.keyposes, labels=an.labels, warnings=tuple(an.warnings),
                       audio_t0_s=audio_offset_s if audio else None)
    n_keys = len(result.key_pose_frames()) if an.keyposes is not None else 0
    result = dataclasses.replace(result, written=Written(assets=(None,) * n_keys))  # no assets: none made
    return result, bvh


def report_of(result, bvh, *, take: str, audio: str | None, audio_offset_s: float) -> dict:
    """The JSON report of :func:`analyse_take`'s result (the module docstring says what it holds)."""
    from ..report import report_dict
    from .outputs import GENERATOR

    report = report_dict(result)
    status = "ok" if result.keyposes is not None else "empty"
    report.update(generator=GENERATOR, status=status, input=take,
                  bvh={"path": take, "scale": bvh.scale, "fps": bvh.fps, "frames": bvh.n_frames},
                  audio=None if audio is None else {"path": audio, "offset_s": float(audio_offset_s)})
    return report


def run(args) -> int:
    from .outputs import atomic_path, write_csv_file, write_json

    try:
        options, take, audio, out = _checked(args)
    except UsageError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    result, bvh = analyse_take(take, audio, options, audio_offset_s=args.audio_offset_s, scale=args.bvh_scale)
    report = report_of(result, bvh, take=take, audio=audio, audio_offset_s=args.audio_offset_s)
    if out["--json"]:
        write_json(report, out["--json"])
    if out["--csv"]:
        with atomic_path(out["--csv"]) as temp:
            write_csv_file(report, temp)
    for w in report["warnings"]:
        print(f"warning: {w}", file=sys.stderr)
    say(_summary(report, bvh))
    return EXIT_OK


def _summary(report: dict, bvh) -> str:
    """The one line: the take, the beats and the grid, the key poses, the moves."""
    take = f"{Path(report['input']).name}: {bvh.n_frames} frames at {bvh.fps:.6g} fps"
    if report["status"] == "empty":
        return f"{take}: no beats found, no key poses"
    beats = report["beats"]
    tempo = report.get("tempo_bpm")
    grid = f"{len(beats)} beats" + (f" at {tempo:.1f} BPM" if tempo else "") + \
        (f" in {report['meter']}" if report.get("meter") else "")
    check = report.get("beat_check") or {}
    if check.get("corrected"):
        grid += f" ({check.get('why') or 'corrected by the dancer'})"
    labels = report.get("label_counts") or {}
    moves = f", {len(report['segments'])} segments, {len(labels)} different" if labels else ""
    return f"{take}: {grid}, {len(report['key_poses'])} key poses{moves}"

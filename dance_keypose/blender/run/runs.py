"""THE runs behind the operators, the bpy-module command line and ``blender --command``.

``detect_beats_in_scene`` / ``detect_key_poses_in_scene`` / ``adjust_beats_in_scene`` read the
scene (armature, sound strip, markers or a beats file), call the pure core, write the results
back (:mod:`dance_keypose.blender.write`) and return a frozen
:class:`~dance_keypose.run_result.RunResult` (:func:`dance_keypose.report.report_dict` makes
its JSON report).

Nothing is written before everything has been computed, so an error changes nothing. Should
writing itself fail (a bug), what it had written is removed again (:class:`.state.Rollback`):
the previous results are gone, as after Clear Results, and nothing unlisted is left. A run that
finds nothing to write (silent music, no beats) changes nothing either and says so in the
warnings (``RunResult.written`` is None). The core's key poses and segments are written as
they are; frames appear only through the run's :class:`~dance_keypose.run_result.TakeClock`.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable

import numpy as np

from ...core.errors import DanceKeyposeError, InvalidInputError, SceneError
from ...run_options import RunOptions
from ...run_result import Beats, RunResult, TakeClock, Written
from .. import bones as bone_mapping
from .. import read, timing, write
from .beat_check import check_grid
from .beats import (adjusted_beats, current_beat_key, get_beats, in_frame_range, scaled_progress, select_beats,
                    stored_beats, with_downbeat, with_first_downbeat)
from .curves import CURVE_HELP, audio_t0_s, onset_at_frames, speed_curves
from .state import Rollback, clear_results, settings, store

#: Progress fractions at the end of each stage of a full run.
_STAGES = {"take": 0.15, "beats": 0.55, "keyposes": 0.75, "write": 1.0}

Progress = Callable[[float], None]


def detect_beats_in_scene(scene, options: RunOptions, *, progress: Progress | None = None) -> RunResult:
    """Beats only: write unselected ``dkp_beat_###`` markers (and D(t) as an analysis curve).

    Replaces every result of a previous run (ours only). With no beat found nothing changes and
    the result's warnings say why.

    Returns
    -------
    RunResult : no take, no key poses, ``armature`` None.
    """
    _check_names(options)
    beats = get_beats(scene, options, scaled_progress(progress, 0.0, 0.9))
    warnings = list(beats.warnings)
    beats, marked = with_first_downbeat(beats, options)
    warnings.extend(marked)
    if beats.frames.size == 0:
        warnings.append("no beats found: nothing was written")
    result = RunResult(scene=scene.name, options=options,
                       clock=TakeClock(fps=float(timing.fps_eff(scene)), frame0=int(scene.frame_start)),
                       beats=beats, audio_t0_s=audio_t0_s(scene, beats, scene.frame_start),
                       warnings=tuple(warnings))
    if beats.frames.size:
        result = _write_beats_only(scene, result)
    if progress:
        progress(1.0)
    return result


def _write_beats_only(scene, result: RunResult) -> RunResult:
    """Replace our results by beat markers and the D(t) curve (frames around the beats and the
    scene range); store them on ``Scene.dance_keypose``; return the result with what was written."""
    beats = result.beats
    first, last = int(np.floor(beats.frames.min())), int(np.ceil(beats.frames.max()))
    frames = np.arange(min(first, scene.frame_start), max(last, scene.frame_end) + 1, dtype=float)
    onset = onset_at_frames(scene, beats, frames, result.clock.fps)
    clear_results(scene)
    with Rollback(scene) as out:
        out.markers = write.write_markers(scene, beats.frames, prefix=write.BEAT_PREFIX,
                                          names=_beat_names(beats, result.options))
        if onset is not None:
            out.analysis = write.write_analysis_curves(scene, frames=frames, curves={"onset_D": onset},
                                                       descriptions=CURVE_HELP)
        result = dataclasses.replace(result, written=Written(beat_markers=tuple(out.markers),
                                                             analysis=tuple(out.analysis)))
        store(scene, result)
    return result


def detect_key_poses_in_scene(scene, options: RunOptions, *, progress: Progress | None = None,
                              reuse_beats: bool = False) -> RunResult:
    """The whole "Detect Key Poses" run: take, beats, key poses, then write everything.

    Parameters
    ----------
    scene : bpy.types.Scene
    options : RunOptions
    progress : callable(float), optional
        Fraction done, 0..1.
    reuse_beats : bool
        Refine with the beats kept from the last run (possibly adjusted by hand) when they came
        from the same source and parameters, instead of tracking the audio again.

    Returns
    -------
    RunResult

    Raises
    ------
    DanceKeyposeError
        Before anything is written: no armature, unmappable bones, no animation, no sound strip,
        a missing beats file, contradicting thresholds, ...
    """
    beats = None
    if reuse_beats:
        stored = stored_beats(scene)
        if stored is not None and stored.frames.size and stored.key == current_beat_key(scene, options) \
                and not (options.beat_check == "none" and (stored.check or {}).get("corrected")):
            beats = stored  # (a grid the dancer corrected is not the music's grid that beat_check "none" asks for)
    return _run_key_poses(scene, options, beats=beats, fetch_beats=beats is None, progress=progress)


def adjust_beats_in_scene(scene, options: RunOptions, *, tempo: str = "keep", keep_odd: bool = False,
                          shift_ms: float = 0.0, downbeat_frame: float | None = None,
                          progress: Progress | None = None) -> RunResult:
    """Correct the last run's beat grid (halve/double the tempo, shift by ``shift_ms``) and run the
    refinement again with it, without reading the audio. After a beats-only run only the beat
    markers are rewritten.

    ``downbeat_frame`` (scene frame, e.g. the current frame: "Downbeat here"): the beat nearest it
    becomes a downbeat and the counts (and the markers' names) are renumbered from it, with
    ``options.beat.meter`` beats per bar (else the beats' meter, else 4).

    Raises
    ------
    SceneError
        No beats were detected yet.
    """
    stored = stored_beats(scene)
    if stored is None or stored.frames.size == 0:
        raise SceneError("no beats to adjust yet: run Detect Beats or Detect Key Poses first")
    fps = float(timing.fps_eff(scene))
    _check_names(options)
    beats = adjusted_beats(stored, tempo=tempo, keep_odd=keep_odd, shift_ms=shift_ms, fps=fps)
    if downbeat_frame is not None:
        beats = with_downbeat(beats, downbeat_frame=downbeat_frame, meter=options.beat.meter)
    last = json.loads(settings(scene).report_json or "{}")
    if not last.get("armature"):
        return _write_beats_only(scene, RunResult(scene=scene.name, options=options,
                                                  clock=TakeClock(fps=fps, frame0=int(scene.frame_start)),
                                                  beats=beats,
                                                  audio_t0_s=audio_t0_s(scene, beats, scene.frame_start)))
    if not options.armature:
        options = dataclasses.replace(options, armature=last["armature"])
    return _run_key_poses(scene, options, beats=beats, fetch_beats=False, progress=progress)


def _run_key_poses(scene, options: RunOptions, *, beats: Beats | None, fetch_beats: bool,
                   progress: Progress | None) -> RunResult:
    _check_names(options)
    armature = read.get_armature(scene, options.armature)
    bone_map = bone_mapping.map_bones(armature, dict(options.bones) or None)
    with write.keep_pose(armature):  # reading and writing change frames: an unkeyed pose survives
        return _key_poses_of(scene, options, armature, bone_map, beats=beats, fetch_beats=fetch_beats,
                             progress=progress)


def _fetch_beats(scene, options: RunOptions, warnings: list[str], progress) -> Beats | None:
    """The beats of ``options``; for a mode that does not use the music, None (and a warning)
    when its source fails."""
    from ...core.detect import BEAT_MODES

    if options.keypose.mode in BEAT_MODES:
        return get_beats(scene, options, progress)
    try:
        return get_beats(scene, options, progress)
    except DanceKeyposeError as err:
        warnings.append(f"mode {options.keypose.mode!r} does not use the music; beats not reported: {err}")
        return None


def _sorted_unique(beats: Beats) -> Beats:
    """The beats in frame order, a frame that markers or a file repeat kept once."""
    order = np.argsort(beats.frames, kind="stable")
    if np.any(np.diff(beats.frames[order]) <= 0):
        _, first = np.unique(beats.frames[order], return_index=True)
        order = order[first]
    if np.array_equal(order, np.arange(beats.frames.size)):
        return beats
    return select_beats(beats, order)


def _key_poses_of(scene, options: RunOptions, armature, bone_map, *, beats: Beats | None, fetch_beats: bool,
                  progress: Progress | None) -> RunResult:
    from ...core.detect import BEAT_MODES, detect
    from ...core.labels import label_segments

    warnings: list[str] = []
    take = read.read_take(scene, armature, bone_map, frame_range=options.frame_range,
                          progress=scaled_progress(progress, 0.0, _STAGES["take"]))
    clock = TakeClock(fps=float(take.fps), frame0=int(np.rint(take.frames[0])), n_frames=int(take.frames.size))
    if fetch_beats:
        beats = _fetch_beats(scene, options, warnings, scaled_progress(progress, _STAGES["take"], _STAGES["beats"]))
    if beats is not None:
        warnings.extend(beats.warnings)
        beats = _sorted_unique(beats)
        if options.keypose.mode in BEAT_MODES and beats.frames.size:
            beats, checked = check_grid(beats, take, clock, options)  # the dancer checks the grid
            warnings.extend(checked)
        beats, marked = with_first_downbeat(beats, options)  # on the final grid
        warnings.extend(marked)
        beats, dropped = in_frame_range(beats, clock, options.frame_range)
        warnings.extend(dropped)
    result = RunResult(scene=scene.name, options=options, clock=clock, beats=beats, armature=armature.name,
                       bones=dict(bone_map), take=take, audio_t0_s=audio_t0_s(scene, beats, clock.frame0))
    if options.keypose.mode in BEAT_MODES and (beats is None or beats.frames.size == 0):
        warnings.append("no beats found: no key poses can be placed on the music, nothing was written")
        if progress:
            progress(1.0)
        return dataclasses.replace(result, warnings=tuple(warnings))

    beat_s = None if beats is None else clock.seconds(beats.frames)
    counts = {"beat_in_bar": result.beat_in_bar(),
              "meter_confidence": 0.0 if beats is None else float(np.clip(beats.meter_confidence, 0.0, 1.0))}
    kp = detect(take.positions, fps=clock.fps, beat_times_s=beat_s, **counts, params=options.keypose,
                progress=scaled_progress(progress, _STAGES["beats"], _STAGES["keyposes"]))
    warnings.extend(kp.warnings)
    result = dataclasses.replace(result, keyposes=kp, warnings=tuple(warnings))
    result = dataclasses.replace(result, labels=label_segments(take.positions, fps=clock.fps,
                                                               segments=result.segment_indices(), beat_times_s=beat_s,
                                                               **counts))

    # ---- everything is known: write (only now)
    curves = speed_curves(kp.speeds, take.frames.size)
    onset = None if beats is None else onset_at_frames(scene, beats, take.frames, clock.fps)
    if onset is not None:
        curves["onset_D"] = onset
    hips = (bone_map["hip_l"], bone_map["hip_r"]) if "hip_l" in bone_map and "hip_r" in bone_map else None
    specs = key_pose_specs(result)
    clear_results(scene)
    with Rollback(scene) as out:
        if beats is not None:
            out.markers += write.write_markers(scene, beats.frames, prefix=write.BEAT_PREFIX,
                                               names=_beat_names(beats, options))
        beat_markers = list(out.markers)
        key_markers = write.write_markers(scene, [s.frame for s in specs], prefix=write.KEY_PREFIX,
                                          names=write.key_marker_names([s.label for s in specs]))
        out.markers += key_markers
        out.assets = write.write_pose_assets(scene, armature, specs, take_name=_take_name(armature),
                                             mode=options.keypose.mode, lateral_bones=hips)
        out.analysis = write.write_analysis_curves(scene, frames=take.frames, curves=curves,
                                                   descriptions=CURVE_HELP)
        if options.write_clips:
            out.clips = write.write_clips(scene, armature, result.segment_frames(), result.segment_labels())
        if progress:
            progress(0.95)
        result = dataclasses.replace(result, written=Written(
            beat_markers=tuple(beat_markers), key_markers=tuple(key_markers), assets=tuple(out.assets),
            analysis=tuple(out.analysis), clips=tuple(out.clips)))
        store(scene, result)
    if progress:
        progress(1.0)
    return result


def key_pose_specs(result: RunResult) -> list:
    """What to write per key pose: number, frame, segment (the one it ends), label and its count,
    and the frame of the pose held there (where its asset is sampled).

    The label is the segment the key pose ends in the stop modes and the move it starts in
    ``moves`` (:meth:`RunResult.key_pose_labels`).
    """
    counts = dict(result.labels.counts) if result.labels is not None else {}
    labels = result.key_pose_labels()
    return [write.KeyPoseSpec(number=n + 1, frame=int(frame), segment=segment, label=label,
                              label_count=int(counts.get(label, 0)) if label else 0, pose_frame=int(held))
            for n, (frame, segment, label, held) in enumerate(zip(result.key_pose_frames(), result.key_pose_segments(),
                                                                  labels, result.key_pose_pose_frames()))]


def _beat_names(beats: Beats, options: RunOptions) -> list[str]:
    """Our beat markers' names in the style ``options.beat_names`` asks for (:mod:`..write.beat_markers`)."""
    return write.beat_marker_names(beats.frames.size, counts=beats.counts(), bars=beats.bars(), meter=beats.meter,
                                   style=options.beat_names)


def _check_names(options: RunOptions) -> None:
    """The beat-marker style named by ``options`` is known (else nothing is run)."""
    from ...run_options import BEAT_NAMES

    if options.beat_names not in BEAT_NAMES:
        raise InvalidInputError(f"beat names must be one of {BEAT_NAMES}, got {options.beat_names!r}")


def _take_name(armature) -> str:
    ad = armature.animation_data
    if ad is not None and ad.action is not None:
        return ad.action.name
    return armature.name

"""THE runs behind the operators, the bpy-module command line and ``blender --command``.

``detect_beats_in_scene`` / ``detect_key_poses_in_scene`` / ``adjust_beats_in_scene`` / ``use_grid_in_scene``
are read ->
analyse -> write: they read the scene (the take's joint tracks, the sound strip's audio and where it
plays, markers or a beats file, the kept beats), hand the arrays to the one pure analysis
(:func:`dance_keypose.core.analyse.analyse`), write the results back
(:mod:`dance_keypose.blender.write`) and return a frozen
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

from ...core.errors import SceneError
from ...run_options import RunOptions
from ...run_result import RunResult, TakeClock
from .. import timing
from .beats import adjusted_beats, stored_beats, with_downbeat
from .beats_run import BeatsRun, write_beats_only
from .curves import audio_t0_s
from .grids import grid_beats
from .key_pose_run import KeyPoseRun, run_to_end
from .parts import check_names
from .state import settings

Progress = Callable[[float], None]


def detect_beats_in_scene(scene, options: RunOptions, *, progress: Progress | None = None) -> RunResult:
    """Beats only: write unselected ``dkp_beat_###`` markers (and D(t) as an analysis curve).

    Read the source -> the music's stages of :func:`dance_keypose.core.analyse.analyse` -> write.
    Replaces every result of a previous run (ours only). With no beat found nothing changes and
    the result's warnings say why.

    Returns
    -------
    RunResult : no take, no key poses, ``armature`` None.
    """
    return run_to_end(BeatsRun(scene, options), progress)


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
        Refine with the beats kept from the last run (possibly adjusted by hand) when they are the beats
        this run would use (:func:`.beats.reusable`: the same music, strip, options, frame range and take),
        instead of finding them again; ``RunResult.beats_reused`` says whether it did.

    Returns
    -------
    RunResult

    Raises
    ------
    DanceKeyposeError
        Before anything is written: no armature, unmappable bones, no animation, no sound strip,
        a missing beats file, contradicting thresholds, ...
    """
    return run_to_end(KeyPoseRun(scene, options, reuse=reuse_beats), progress)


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
    check_names(options)
    beats = adjusted_beats(stored, tempo=tempo, keep_odd=keep_odd, shift_ms=shift_ms, fps=fps)
    if downbeat_frame is not None:
        beats = with_downbeat(beats, downbeat_frame=downbeat_frame, meter=options.beat.meter)
    last = json.loads(settings(scene).report_json or "{}")
    if not last.get("armature"):
        return write_beats_only(scene, RunResult(scene=scene.name, options=options,
                                                  clock=TakeClock(fps=fps, frame0=int(scene.frame_start)),
                                                  beats=beats,
                                                  audio_t0_s=audio_t0_s(scene, beats, scene.frame_start)))
    if not options.armature:
        options = dataclasses.replace(options, armature=last["armature"])
    return run_to_end(KeyPoseRun(scene, options, beats=beats, fetch_beats=False), progress)


def use_grid_in_scene(scene, options: RunOptions, index: int, *, progress: Progress | None = None) -> RunResult:
    """Refine the last key-pose run again on its grid ``index`` (:mod:`.grids`: 0 = the grid it chose, 1.. its
    alternatives), without reading the audio or choosing the grid again: our markers, key poses and curves
    are replaced as by a re-run, the user's never touched; the grids stay, ``index`` in use. The last run's
    armature is refined (the grids were weighed against it); ``options`` give the rest, as Adjust Beats.

    Raises
    ------
    InvalidInputError
        No such grid (nothing is changed).
    SceneError
        No key-pose run kept its grids yet.
    """
    last = json.loads(settings(scene).report_json or "{}")
    if not last.get("armature"):
        raise SceneError("no grids to choose from: run Detect Key Poses on the music first")
    beats = grid_beats(scene, index)
    check_names(options)
    options = dataclasses.replace(options, armature=last["armature"])
    return run_to_end(KeyPoseRun(scene, options, beats=beats, fetch_beats=False, use_grid=int(index)), progress)

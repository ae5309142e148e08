"""The "Detect Key Poses" run as resumable steps: read the take -> read the music -> analyse -> write.

:class:`KeyPoseRun` yields its :class:`Step` s one at a time; whoever drives it runs each step and may
stop between two (a cancel): since the only step that writes is the last one, and it writes
all-or-nothing (:class:`.state.Rollback`), a run stopped before it leaves the scene exactly as it
was, our previous results included. :func:`run_to_end` runs every step in turn (the blocking run of
the command line, scripts and ``EXEC_DEFAULT``); :class:`.stepper.Stepper` runs them one per timer
tick for the modal operator, the analysis in a worker thread. Both run the same steps in the same
order on the same data, so they give the same result.

The analysis step is pure (arrays in, :class:`~dance_keypose.core.analyse.Analysis` out, no Blender
data touched): it is the one step that may run off Blender's main thread.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import bpy
import numpy as np

from ...run_options import RunOptions, analysis_options
from ...run_result import Beats, RunResult, TakeClock, Written
from .. import bones as bone_mapping
from .. import read, write
from .beats import current_beat_key, reusable, run_identity, scene_beats, stored_beats, take_grid
from .curves import CURVE_HELP, audio_t0_s, onset_at_frames, speed_curves
from .grids import grids_after, read_grids, store_grids
from .parts import (
    beat_names,
    check_names,
    fetch_source,
    given,
    key_pose_specs,
    marked,
    source_warnings,
    take_name,
)
from .state import Rollback, clear_results, store

Progress = Callable[[float], None]

#: The share of :func:`dance_keypose.core.analyse.analyse`'s progress its music's stages take when it
#: tracks the music (the rest is the key poses); only the status text reads it.
TRACKING_SHARE = 0.6


class RunCancelled(Exception):
    """The user cancelled the run (Esc) before it wrote anything."""


@dataclass(frozen=True)
class Step:
    """One step of a run.

    Attributes
    ----------
    name : str, ``"take"``, ``"music"``, ``"analyse"`` or ``"write"``
    run : callable(progress or None), does the step (its progress 0..1)
    span : (lo, hi), the run's fraction done at the step's start and end
    pure : bool, touches no Blender data (may run in a worker thread)
    """

    name: str
    run: Callable[[Progress | None], None]
    span: tuple[float, float]
    pure: bool = False


#: What the status bar says during each step that reads or writes.
STATUS = {"take": "Reading the take", "music": "Reading the music", "write": "Writing the results"}


class KeyPoseRun:
    """Detect Key Poses in ``scene`` with ``options``, step by step (:meth:`steps`); ``result`` once done.

    ``beats``: a grid handed in (Adjust Beats, Use), else fetched from the source (``fetch_beats``); ``reuse``:
    the kept beats when they are those this run would use (:func:`.beats.reusable`); ``use_grid``: the index
    of the kept grid ``beats`` are (:mod:`.grids`): a decided grid, refined as it is.
    """

    def __init__(self, scene, options: RunOptions, *, beats: Beats | None = None, fetch_beats: bool = True,
                 reuse: bool = False, use_grid: int | None = None):
        check_names(options)
        self.scene, self.options, self.beats, self.fetch_beats, self.reuse = scene, options, beats, fetch_beats, reuse
        self.use_grid, self.kept_grids = use_grid, read_grids(scene)  # read before our write clears them
        self.armature = read.get_armature(scene, options.armature)
        self.bone_map = bone_mapping.map_bones(self.armature, dict(options.bones) or None)
        self.warnings: list[str] = []
        self.take = self.clock = self.identity = self.source = self.analysis = None
        self.result: RunResult | None = None

    def status(self, step: str, fraction: float = 0.0) -> str:
        """What the status bar says during ``step`` (``fraction``: of the step done)."""
        if step != "analyse":
            return STATUS[step]
        tracking = self.source is not None and self.source.music is not None and self.fetch_beats
        return "Finding the beats" if tracking and fraction < TRACKING_SHARE else "Finding the key poses"

    def steps(self) -> Iterator[Step]:
        """The steps, each decided once the one before has run (reused beats need no music)."""
        yield Step("take", self._read_take, (0.0, 0.15))
        if self.fetch_beats:
            yield Step("music", self._read_music, (0.15, 0.2))
        yield Step("analyse", self._analyse, (0.2, 0.75), pure=True)
        yield Step("write", self._write, (0.75, 1.0))

    def _read_take(self, progress: Progress | None) -> None:
        with write.keep_pose(self.armature):  # reading changes frames: an unkeyed pose survives
            self.take = read.read_take(self.scene, self.armature, self.bone_map,
                                       frame_range=self.options.frame_range, progress=progress)
        take = self.take
        self.clock = TakeClock(fps=float(take.fps), frame0=int(np.rint(take.frames[0])),
                               n_frames=int(take.frames.size))
        self.identity = run_identity(self.options, take.positions)
        if self.reuse:
            beats, why = reusable(stored_beats(self.scene), current_beat_key(self.scene, self.options), self.identity)
            self.beats, self.fetch_beats = beats, beats is None
            self.warnings.extend([why] if why else [])

    def _read_music(self, progress: Progress | None) -> None:
        self.source = fetch_source(self.scene, self.options, self.clock, self.warnings, progress)

    def _like(self) -> Beats | None:
        return self.beats if not self.fetch_beats else given(self.source)

    def _analyse(self, progress: Progress | None) -> None:
        """The one pure call (:func:`dance_keypose.core.analyse.analyse`): no Blender data is touched."""
        from ...core.analyse import analyse

        like, source = self._like(), self.source
        decided = self.use_grid is not None or (self.reuse and not self.fetch_beats and not like.adjusted)  # no check
        grid = None if like is None else take_grid(like, self.clock)
        self.analysis = analyse(self.take.positions, fps=self.clock.fps,
                                music=None if source is None else source.music,
                                beats=None if decided else grid, grid=grid if decided else None,
                                options=analysis_options(self.options, self.clock), progress=progress)

    def _write(self, progress: Progress | None) -> None:
        """The result of the analysis; written when it has key poses (else nothing changes, the warnings
        say why)."""
        an, source, like, options, clock = self.analysis, self.source, self._like(), self.options, self.clock
        warnings = marked(self.warnings + list(source_warnings(source)), options) + list(an.warnings)
        beats = None if an.grid is None else dataclasses.replace(
            scene_beats(source, an.grid, clock, self.scene, like=like, tracked=an.tracked, check=an.check),
            run=self.identity)
        result = RunResult(scene=self.scene.name, options=options, clock=clock, beats=beats,
                           armature=self.armature.name, bones=dict(self.bone_map), take=self.take,
                           audio_t0_s=audio_t0_s(self.scene, beats, clock.frame0), keyposes=an.keyposes,
                           labels=an.labels, warnings=tuple(warnings), beats_reused=self.reuse and not self.fetch_beats)
        if options.vocabulary and an.labels is not None:  # the labels named after the shared vocabulary's entries
            from ...core.vocabulary_file import use_file

            labels, used = use_file(options.vocabulary, self.take.positions, fps=clock.fps, labels=an.labels,
                                    beat_times_s=None if an.grid is None else an.grid.seconds(),
                                    source=take_source(self.scene, self.armature))
            result = dataclasses.replace(result, labels=labels, vocabulary=used)
        if an.keyposes is not None:
            with write.keep_pose(self.armature):  # sampling the assets changes frames
                result = write_key_poses(self.scene, result, self.armature, self.bone_map, progress)
            store_grids(self.scene, *grids_after(check=an.check, beats=beats, clock=clock, tracked=an.tracked,
                                                 handed_in=not self.fetch_beats, kept=self.kept_grids[0],
                                                 kept_active=self.kept_grids[1], used=self.use_grid))
        self.result = result


def run_to_end(run: KeyPoseRun, progress: Progress | None = None) -> RunResult:
    """Every step of ``run`` in turn, here and now; its result."""
    from .beats import scaled_progress

    for step in run.steps():
        step.run(scaled_progress(progress, *step.span))
    if progress:
        progress(1.0)
    return run.result


def write_key_poses(scene, result: RunResult, armature, bone_map, progress) -> RunResult:
    """Replace our results by the run's markers, pose assets, curves (and clips); store them on
    ``Scene.dance_keypose``; return the result with what was written."""
    beats, options, take, kp, clock = result.beats, result.options, result.take, result.keyposes, result.clock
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
                                               names=beat_names(beats, options))
        beat_markers = list(out.markers)
        key_markers = write.write_markers(scene, [s.frame for s in specs], prefix=write.KEY_PREFIX,
                                          names=write.key_marker_names([s.label for s in specs]))
        out.markers += key_markers
        out.assets = write.write_pose_assets(scene, armature, specs, take_name=take_name(armature),
                                             mode=options.keypose.mode, lateral_bones=hips,
                                             vocabulary=None if result.vocabulary is None else result.vocabulary.path)
        out.analysis = write.write_analysis_curves(scene, frames=take.frames, curves=curves,
                                                   descriptions=CURVE_HELP)
        if options.write_clips:
            out.clips = write.write_clips(scene, armature, result.segment_frames(), result.segment_labels())
        if progress:
            progress(0.8)
        result = dataclasses.replace(result, written=Written(
            beat_markers=tuple(beat_markers), key_markers=tuple(key_markers), assets=tuple(out.assets),
            analysis=tuple(out.analysis), clips=tuple(out.clips)))
        store(scene, result)
    return result


def take_source(scene, armature) -> str:
    """The take's name in a move vocabulary: its file, scene and armature (a take run again replaces what its
    earlier run gave the vocabulary's counts; two files' "Scene/Armature" are two takes)."""
    return f"{bpy.data.filepath or '(unsaved)'}:{scene.name}/{armature.name}"

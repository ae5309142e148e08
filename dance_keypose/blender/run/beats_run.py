"""The "Detect Beats" run as resumable steps: read the music -> analyse (the music's stages) -> write.

As :class:`.key_pose_run.KeyPoseRun`: the analysis step is pure (it may run in the modal operator's
worker thread), the writing step is last and all-or-nothing, so a run stopped before it changes nothing;
:func:`.key_pose_run.run_to_end` runs it at once (scripts, the command line, ``EXEC_DEFAULT``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

import numpy as np

from ...run_options import RunOptions, analysis_options
from ...run_result import RunResult, TakeClock, Written
from .. import timing, write
from .beats import read_source, run_identity, scene_beats, take_grid
from .curves import CURVE_HELP, audio_t0_s, onset_at_frames
from .key_pose_run import STATUS, Progress, Step
from .parts import beat_names, check_names, marked, source_warnings
from .state import Rollback, clear_results, store


class BeatsRun:
    """Detect Beats in ``scene`` with ``options``, step by step (:meth:`steps`); ``result`` once done."""

    def __init__(self, scene, options: RunOptions):
        check_names(options)
        self.scene, self.options = scene, options
        self.clock = TakeClock(fps=float(timing.fps_eff(scene)), frame0=int(scene.frame_start))
        self.source = self.analysis = None
        self.result: RunResult | None = None

    def status(self, step: str, fraction: float = 0.0) -> str:
        """What the status bar says during ``step``."""
        return "Finding the beats" if step == "analyse" else STATUS[step]

    def steps(self) -> Iterator[Step]:
        yield Step("music", self._read_music, (0.0, 0.1))
        yield Step("analyse", self._analyse, (0.1, 0.9), pure=True)
        yield Step("write", self._write, (0.9, 1.0))

    def _read_music(self, progress: Progress | None) -> None:
        self.source = read_source(self.scene, self.options, self.clock, progress)

    def _analyse(self, progress: Progress | None) -> None:
        """The music's stages of :func:`dance_keypose.core.analyse.analyse` (no Blender data touched)."""
        from ...core.analyse import analyse

        source, clock = self.source, self.clock
        given = None if source.beats is None else take_grid(source.beats, clock)
        self.analysis = analyse(None, fps=clock.fps, music=source.music, beats=given,
                                options=analysis_options(self.options, clock), progress=progress)

    def _write(self, progress: Progress | None) -> None:
        scene, source, an, options = self.scene, self.source, self.analysis, self.options
        beats = dataclasses.replace(scene_beats(source, an.grid, self.clock, scene, like=source.beats,
                                                tracked=an.tracked), run=run_identity(options))
        warnings = marked(list(source_warnings(source)), options) + list(an.warnings)
        if beats.frames.size == 0:
            warnings.append("no beats found: nothing was written")
        result = RunResult(scene=scene.name, options=options, clock=self.clock, beats=beats,
                           audio_t0_s=audio_t0_s(scene, beats, scene.frame_start), warnings=tuple(warnings))
        self.result = write_beats_only(scene, result) if beats.frames.size else result


def write_beats_only(scene, result: RunResult) -> RunResult:
    """Replace our results by beat markers and the D(t) curve (frames around the beats and the
    scene range); store them on ``Scene.dance_keypose``; return the result with what was written."""
    beats = result.beats
    first, last = int(np.floor(beats.frames.min())), int(np.ceil(beats.frames.max()))
    frames = np.arange(min(first, scene.frame_start), max(last, scene.frame_end) + 1, dtype=float)
    onset = onset_at_frames(scene, beats, frames, result.clock.fps)
    clear_results(scene)
    with Rollback(scene) as out:
        out.markers = write.write_markers(scene, beats.frames, prefix=write.BEAT_PREFIX,
                                          names=beat_names(beats, result.options))
        if onset is not None:
            out.analysis = write.write_analysis_curves(scene, frames=frames, curves={"onset_D": onset},
                                                       descriptions=CURVE_HELP)
        result = dataclasses.replace(result, written=Written(beat_markers=tuple(out.markers),
                                                             analysis=tuple(out.analysis)))
        store(scene, result)
    return result

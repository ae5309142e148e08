"""The whole analysis of a take, from arrays, in ONE pure call: :func:`analyse`.

The stages, each skipped when its output is handed in (librosa's ``onset_envelope=`` pattern)::

    music (samples, sr) --track_beats--> the music's beats    (skipped: ``beats=`` or ``grid=`` given)
    beats + the dancer --decide_grid--> the grid              (skipped: ``grid=`` given)
    grid --first downbeat, the take's frames--> the final grid
    joint tracks + grid --detect (key poses or moves)--> KeyPoseResult (+ the moves' analysis, once)
    joint tracks + segments + grid (+ the moves' analysis) --label_segments--> labels

The Blender run is read -> :func:`analyse` -> write; the command line and the panel reach it
through the run, and a headless caller gets the same answer from arrays alone. Times are seconds
on the take's clock (0 = motion frame 0); the music's own clock is ``audio_s``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from . import beat_grid
from .beat_grid import BeatGrid
from .errors import InvalidInputError
from .grid_decision import decide_grid
from .move_params import LabelParams, MoveParams
from .params import BeatParams, KeyPoseParams, mode_traits
from .timebase import nearest_frame

if TYPE_CHECKING:
    from .beat_result import BeatResult
    from .keyposes import KeyPoseResult
    from .labels import SegmentLabels
    from .moves import MoveAnalysis

Progress = Callable[[float], None]


@dataclass(frozen=True)
class Music:
    """The music of a take.

    Attributes
    ----------
    samples : np.ndarray [shape=(n,) or (n, channels)], int or float; or None with ``path``
    sr : float, Hz
    offset_s : float, the take time (s) at which the music's time 0 plays
    audible_s : (lo, hi) or None, take times (s) where the music is heard, ``lo <= t < hi``: beats outside are
        dropped (a sound strip's handles)
    where : str, how the messages name it (``"strip 'Music' (frames 1..500)"``)
    path : str or None, an audio file to track instead of ``samples``: a long one is decoded and analysed
        in blocks (:func:`.onset_blocks.track_file_beats`), its memory bounded by the block, not the music
    """

    samples: np.ndarray | None
    sr: float
    offset_s: float = 0.0
    audible_s: tuple[float, float] | None = None
    where: str = "the music"
    path: str | None = None


@dataclass(frozen=True)
class Downbeat:
    """A downbeat the user marks: ``at`` on the grid's ``times`` (the take's seconds) or the music's ``audio``
    clock; ``text`` is how the user wrote it (messages)."""

    on: str
    at: float
    text: str = ""


@dataclass(frozen=True)
class AnalysisOptions:
    """What :func:`analyse` is asked, every stage's parameters.

    ``check``: :data:`.grid_decision.GRID_CHECKS`; ``first_downbeat``: renumber the final grid's counts;
    ``within_take``: keep only the beats whose frame lies in the take (a frame range was asked), and
    ``frame0`` the scene frame of motion frame 0 (the messages name scene frames).
    """

    keypose: KeyPoseParams = field(default_factory=KeyPoseParams)
    beat: BeatParams = field(default_factory=BeatParams)
    moves: MoveParams = field(default_factory=MoveParams)
    labels: LabelParams = field(default_factory=LabelParams)
    check: str = "motion"
    first_downbeat: Downbeat | None = None
    within_take: bool = False
    frame0: int = 0


@dataclass(frozen=True)
class Analysis:
    """One take analysed.

    Attributes
    ----------
    grid : BeatGrid or None, the final grid (take seconds); None without music or beats
    tracked : BeatResult or None, the tracker's result when the music was tracked here
    check : mapping or None, how the grid was decided (:class:`.grid_decision.GridDecision` ``record``);
        None when no grid stage ran (a grid handed in, a mode without music, no dancer)
    keyposes : KeyPoseResult or None, None without joint tracks or (modes on the music) without beats
    moves : MoveAnalysis or None, the moves' analysis (mode ``moves``), the one the labels used
    labels : SegmentLabels or None
    warnings : tuple of str, in the order of the stages
    """

    grid: BeatGrid | None = None
    tracked: BeatResult | None = None
    check: Mapping | None = None
    keyposes: KeyPoseResult | None = None
    moves: MoveAnalysis | None = None
    labels: SegmentLabels | None = None
    warnings: tuple[str, ...] = ()


def _scaled(progress: Progress | None, lo: float, hi: float) -> Progress | None:
    if progress is None:
        return None
    return lambda f: progress(lo + (hi - lo) * min(max(float(f), 0.0), 1.0))


def track_music(music: Music, params: BeatParams,
                progress: Progress | None = None) -> tuple[BeatGrid, BeatResult, list]:
    """The music's beats on the take's clock (``audio_s`` the music's times), the tracker's result and the
    warnings (the tracker's, and the beats dropped where the music is not heard)."""
    if music.path is not None:
        from .onset_blocks import track_file_beats

        result = track_file_beats(music.path, params=params, progress=progress)
    else:
        from .beats import track_beats

        result = track_beats(music.samples, sr=music.sr, params=params, progress=progress)
    audio_s = np.asarray(result.beat_times_s, dtype=float)
    times = audio_s + float(music.offset_s)
    keep = np.ones(times.size, dtype=bool)
    warnings = list(result.warnings)
    if music.audible_s is not None:
        lo, hi = music.audible_s
        keep = (times >= lo) & (times < hi)
        if not keep.all():
            warnings.append(f"{int((~keep).sum())} beat(s) fall outside the audible part of {music.where} "
                            "and were dropped")
    grid = BeatGrid(times=times[keep], audio_s=audio_s[keep], strength=np.asarray(result.strength, float)[keep],
                    beat_in_bar=np.asarray(result.beat_in_bar)[keep], meter=result.meter,
                    meter_confidence=float(result.meter_confidence), tempo_bpm=result.tempo_bpm,
                    bar=np.asarray(result.bar)[keep])  # the bars keep their numbers where the start is not heard
    return grid, result, warnings


def _with_first_downbeat(grid: BeatGrid, down: Downbeat | None, meter: int | None) -> tuple[BeatGrid, list]:
    if down is None or grid.size == 0:
        return grid, []
    try:
        return beat_grid.with_downbeat(grid, at=down.at, on=down.on, meter=meter), []
    except InvalidInputError:
        return grid, [f"--first-downbeat {down.text}: the beats have no music times; give a scene frame instead "
                      "(counts left as they were)"]


def _within_take(grid: BeatGrid, *, fps: float, n_frames: int, frame0: int) -> tuple[BeatGrid, list]:
    """The beats whose frame (the one rounding rule) lies in the take; a warning says how many were dropped."""
    frame = nearest_frame(grid.seconds() * fps)  # s * frames/s = frames from motion frame 0
    keep = (frame >= 0) & (frame <= n_frames - 1)
    if keep.all():
        return grid, []
    return beat_grid.select(grid, keep), [f"{int((~keep).sum())} beat(s) outside the analysed frames "
                                          f"{frame0}..{frame0 + n_frames - 1} were dropped (no marker, not reported)"]


def counts_for_detection(grid: BeatGrid | None) -> dict:
    """The counts the detector and the labels get: ``beat_in_bar`` when the meter is known for every beat
    (else None), and the meter's confidence (0..1)."""
    if grid is None:
        return {"beat_in_bar": None, "meter_confidence": 0.0}
    bib = grid.counts()
    known = grid.meter is not None and bib.size == grid.size and bib.size > 0 and not np.any(bib < 1)
    return {"beat_in_bar": bib if known else None,
            "meter_confidence": float(np.clip(grid.meter_confidence, 0.0, 1.0))}


def _the_grid(positions, *, fps, music, beats, grid, options,
              progress) -> tuple[BeatGrid | None, BeatResult | None, Mapping | None, list]:
    """The music's stages: tracking (unless beats or a grid are given), the grid decision (unless a grid is
    given), the first downbeat and the take's frames."""
    tracked, check, warnings = None, None, []
    if grid is None and beats is None and music is not None:
        beats, tracked, warnings = track_music(music, options.beat, progress)
    src = grid if grid is not None else beats
    if src is None:
        return None, tracked, None, warnings
    src = beat_grid.sorted_unique(src)
    if grid is None and positions is not None and mode_traits(options.keypose.mode).uses_music and src.size:
        onset = (tracked.onset, tracked.onset_fps) if tracked is not None else (None, 0.0)
        decision = decide_grid(src, positions, fps=fps, mode=options.keypose.mode, check=options.check,
                               meter=options.beat.meter, onset=onset[0], onset_fps=onset[1],
                               candidates=tracked.candidates if tracked is not None else ())
        src, check = decision.grid, dict(decision.record)
        warnings.extend(decision.warnings)
    src, marked = _with_first_downbeat(src, options.first_downbeat, options.beat.meter)
    if options.first_downbeat is not None:
        warnings = list(beat_grid.without_downbeat_hint(warnings))
    warnings.extend(marked)
    if options.within_take and positions is not None and src.size:
        n_frames = int(np.shape(next(iter(positions.values())))[0])
        src, dropped = _within_take(src, fps=fps, n_frames=n_frames, frame0=options.frame0)
        warnings.extend(dropped)
    return src, tracked, check, warnings


def analyse(positions: Mapping[str, np.ndarray] | None = None, *, fps: float, music: Music | None = None,
            beats: BeatGrid | None = None, grid: BeatGrid | None = None,
            options: AnalysisOptions = AnalysisOptions(), progress: Progress | None = None) -> Analysis:
    """The analysis of a take: its grid, how the grid was decided, key poses or moves, and labels.

    Parameters
    ----------
    positions : mapping role -> np.ndarray [shape=(n_frames, 3)], metres, z up, optional
        The dancer's joint tracks (:func:`.keyposes.detect_key_poses`); None: the music's stages only.
    fps : float, frames per second of ``positions``
    music : Music, optional, tracked for its beats
    beats : BeatGrid, optional, the music's beats (take seconds; markers, a file, a kept grid): no tracking
    grid : BeatGrid, optional, the decided grid (a kept run's): no tracking and no grid decision
    options : AnalysisOptions
    progress : callable(float), optional, fraction done 0..1

    Returns
    -------
    Analysis

    Raises
    ------
    InvalidInputError
        More than one of ``music``, ``beats``, ``grid``; or the stages' own errors (bad positions, params).
    """
    if sum(x is not None for x in (music, beats, grid)) > 1:
        raise InvalidInputError("give the music, its beats or a decided grid: one of them")
    traits = mode_traits(options.keypose.mode)
    tracking = grid is None and beats is None and music is not None
    final, tracked, check, warnings = _the_grid(positions, fps=fps, music=music, beats=beats, grid=grid,
                                                options=options,
                                                progress=_scaled(progress, 0.0, 0.6 if tracking else 0.0))
    out = Analysis(grid=final, tracked=tracked, check=check)
    if positions is None:
        return dataclasses.replace(out, warnings=tuple(warnings))
    if traits.uses_music and (final is None or final.size == 0):
        warnings.append("no beats found: no key poses can be placed on the music, nothing was written")
        return dataclasses.replace(out, warnings=tuple(warnings))
    from .detect import detect_analysed
    from .labels import label_segments

    beat_s = None if final is None else final.seconds()
    counts = counts_for_detection(final)
    kp, moves = detect_analysed(positions, fps=fps, beat_times_s=beat_s, **counts, params=options.keypose,
                                move_params=options.moves, progress=_scaled(progress, 0.6 if tracking else 0.0, 0.9))
    warnings.extend(kp.warnings)
    labels = label_segments(positions, fps=fps, segments=kp.segments, beat_times_s=beat_s, **counts,
                            params=options.labels, moves=moves)
    if progress:
        progress(1.0)
    return dataclasses.replace(out, keyposes=kp, moves=moves, labels=labels, warnings=tuple(warnings))


__all__ = ["Analysis", "AnalysisOptions", "Downbeat", "Music", "analyse", "counts_for_detection", "track_music"]

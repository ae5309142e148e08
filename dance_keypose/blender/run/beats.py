"""Where the beats come from: the sound strip's audio, the user's markers, a beats file, the last
run (kept on the scene, possibly corrected by hand). Nothing here writes into the scene.

Every source gives :class:`~dance_keypose.run_result.Beats` on the scene's clock; its ``key``
says what produced them, so kept beats are reused only for the same request.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass

import bpy
import numpy as np

from ...core import beat_grid
from ...core.analyse import Music
from ...core.beat_grid import MARK_DOWNBEAT_HINT, counted_from_first, file_counts
from ...core.errors import InvalidInputError, SceneError
from ...core.meter import bar_numbers
from ...run_options import BEAT_SOURCES, RunOptions
from ...run_result import HALF_FRAME_SLACK, Beats, TakeClock
from .. import read, timing
from .state import settings

#: Tempo corrections of :func:`adjusted_beats`.
TEMPO_ADJUSTMENTS = ("keep", "halve", "double")


def scaled_progress(progress, lo: float, hi: float):
    """A progress callback mapping 0..1 onto ``lo..hi`` of ``progress`` (None stays None)."""
    if progress is None:
        return None
    return lambda f: progress(lo + (hi - lo) * min(max(float(f), 0.0), 1.0))


def beat_key(options: RunOptions, scene=None, strip=None, *, state=None) -> str:
    """Identity of a beat request: the source, its inputs, the tracker's parameters, the strip's
    sound and timing when one maps the times, and ``state`` (:func:`_source_state`: the user's
    matching markers, the beats file's bytes), so moving the music, a beat marker or editing the
    file invalidates kept beats."""
    key = {"source": options.beat_source, "strip": options.sound_strip, "file": options.beat_file,
           "glob": options.beat_marker_glob, "beat": dataclasses.asdict(options.beat), "state": state}
    if strip is not None:

        sound = getattr(strip, "sound", None)
        key["strip_state"] = [strip.name, getattr(sound, "filepath", None), timing.strip_content_start(strip),
                              timing.strip_trim_start(strip), float(strip.sound_offset),
                              list(timing.audible_frames(strip)), timing.fps_eff(scene)]
    return json.dumps(key, sort_keys=True)


def _source_state(scene, options: RunOptions):
    """What beats from markers or a file were made of: the frames of the user's matching markers,
    or the SHA-1 of the beats file (None when unreadable; audio: None, the strip state says it)."""
    if options.beat_source == "markers":
        frames = _user_beat_markers(scene, options)
        return [float(f) for f in np.unique(frames)]
    if options.beat_source == "file":
        try:
            with open(bpy.path.abspath(options.beat_file or ""), "rb") as fh:
                return hashlib.sha1(fh.read()).hexdigest()
        except OSError:
            return None
    return None


def _user_beat_markers(scene, options: RunOptions) -> np.ndarray:
    """Frames of the user's markers matching the glob; ours (listed on the scene) never count."""
    owned = settings(scene).owned_markers
    return read.read_beat_markers(scene, options.beat_marker_glob, exclude_names={i.name for i in owned},
                                  exclude_markers=[(i.name, i.frame) for i in owned])


def _strip_for_beats(scene, options: RunOptions):
    """The strip mapping the beat times (audio; a file when the scene has sound), or None."""

    if options.beat_source == "audio" or (options.beat_source == "file"
                                          and (options.sound_strip or timing.sound_strips(scene))):
        return read.find_sound_strip(scene, options.sound_strip)
    return None


def current_beat_key(scene, options: RunOptions) -> str | None:
    """:func:`beat_key` of the scene as it is now, or None when the strip cannot be found."""
    try:
        strip = _strip_for_beats(scene, options)
    except SceneError:
        return None
    return beat_key(options, scene, strip, state=_source_state(scene, options))


def run_identity(options: RunOptions, positions=None) -> str:
    """What decides a run's grid beyond its source (:func:`beat_key`): the frame range, the grid's options
    (the check, the mode's evidence, the first downbeat) and the take's joint tracks (their SHA-1; None for a
    beats-only run)."""
    from ...core.params import mode_traits

    take = None
    if positions is not None:
        sha = hashlib.sha1()
        for role in sorted(positions):
            sha.update(role.encode())
            sha.update(np.ascontiguousarray(positions[role], dtype=float).tobytes())
        take = sha.hexdigest()
    traits = mode_traits(options.keypose.mode)
    cut = None if options.frame_range is None or positions is None else list(options.frame_range)  # beats only: uncut
    return json.dumps({"frame_range": cut,
                       "check": options.beat_check if traits.uses_music else None, "stops": traits.uses_stops,
                       "first_downbeat": options.first_downbeat, "take": take}, sort_keys=True)


def reusable(stored: Beats | None, source_key: str | None, identity: str) -> tuple[Beats | None, str]:
    """The kept beats when they are the beats this run would use, else None, and why not (empty when there
    were none to reuse). Beats the user adjusted by hand are theirs: reused from the same source and frame
    range (the dancer does not check them); others only when the whole grid would be decided the same."""
    if stored is None or stored.frames.size == 0 or not stored.run:
        return None, ""
    if stored.key != source_key:
        return None, "the kept beats came from other music or options: found again"
    kept, now = json.loads(stored.run), json.loads(identity)
    if stored.adjusted:  # the user's grid: any take, any check; only not cut to other frames than this run's
        cut = kept.get("frame_range")
        if cut is not None and cut != now.get("frame_range"):
            return None, f"the kept beats were cut to frames {cut[0]}..{cut[1]}: found again"
        return stored, ""
    if kept.get("take") is None:  # a beats-only run's: the dancer has not decided that grid yet
        return None, ""
    changed = [f for f in _WORDS if kept.get(f) != now.get(f)]
    changed = [_WORDS[f] for f in changed if not (f == "take" and "frame_range" in changed)]  # (other frames)
    if changed:
        return None, f"the kept beats were found with another {', '.join(changed)}: found again"
    return stored, ""


#: What :func:`run_identity` holds, in the words of the messages.
_WORDS = {"frame_range": "frame range", "check": "beat check", "stops": "mode", "first_downbeat": "first downbeat",
          "take": "take (its animation or bones)"}


def _tempo_from_frames(frames: np.ndarray, fps: float) -> float | None:
    if frames.size < 2:
        return None
    return 60.0 / float(np.median(np.diff(frames)) / fps)  # s/min / (s/beat)


def _audible(scene, strip, frames: np.ndarray) -> tuple[np.ndarray, list[str]]:

    first, end = timing.audible_frames(strip)
    keep = (frames >= first) & (frames < end)
    warnings = []
    if not keep.all():
        warnings.append(f"{int((~keep).sum())} beat(s) fall outside the audible part of strip "
                        f"{strip.name!r} (frames {first}..{end - 1}) and were dropped")
    return keep, warnings


@dataclass(frozen=True)
class BeatSource:
    """Where a run's beats come from, read from the scene: the music to track (``music``, the sound strip's
    audio) or beats (``beats``: markers, a file) on the scene's clock, with the request's ``key``."""

    key: str
    music: Music | None = None
    beats: Beats | None = None
    strip: object = None
    audio: object = None


def _audio_source(scene, options: RunOptions, clock: TakeClock, progress) -> BeatSource:
    """The sound strip's audio as :class:`~dance_keypose.core.analyse.Music` on ``clock``: where its time 0
    plays and where it is heard; a sound file by its path (never read whole here), a packed one decoded."""
    from ...core.beats import check_params

    check_params(options.beat)  # before reading the audio
    strip = read.find_sound_strip(scene, options.sound_strip)
    audio = read.read_strip_audio(scene, strip)
    if progress:
        progress(1.0)
    first, end = timing.audible_frames(strip)
    zero_s = float(clock.seconds(timing.audio_time_to_frame(scene, strip, 0.0)))  # take time of audio time 0
    # a file: its path (tracked in blocks, memory bounded by the block); a packed sound: its samples, decoded
    music = Music(samples=audio.data, sr=audio.sr, offset_s=zero_s, path=audio.file,
                  audible_s=(float(clock.seconds(first)), float(clock.seconds(end))),
                  where=f"strip {strip.name!r} (frames {first}..{end - 1})")
    return BeatSource(key=beat_key(options, scene, strip), music=music, strip=strip, audio=audio)


def read_source(scene, options: RunOptions, clock: TakeClock, progress=None) -> BeatSource:
    """The beats' source ``options.beat_source`` names, read (nothing is tracked nor written)."""
    if options.beat_source not in BEAT_SOURCES:
        raise InvalidInputError(f"beat source must be one of {BEAT_SOURCES}, got {options.beat_source!r}")
    if options.beat_source == "audio":
        return _audio_source(scene, options, clock, progress)
    markers = options.beat_source == "markers"
    beats = _beats_from_markers(scene, options) if markers else _beats_from_file(scene, options)
    return BeatSource(key=beats.key, beats=_forced_meter(beats, options))


def scene_beats(source: BeatSource, grid, clock: TakeClock, scene, *, like: Beats | None = None, tracked=None,
                check=None) -> Beats:
    """The final ``grid`` (take seconds, :class:`~dance_keypose.core.beat_grid.BeatGrid`) as :class:`Beats` on
    the scene's clock: frames from the music's times through the strip when the audio was tracked here
    (as Blender plays it), else from the take's seconds; ``like`` (the beats handed in) gives the rest."""
    if source is not None and source.strip is not None and grid.audio_s is not None:
        frames = np.asarray(timing.audio_time_to_frame(scene, source.strip, grid.audio_s), dtype=float).reshape(-1)
    else:
        frames = clock.frames(grid.times) if like is None else _snapped(clock.frames(grid.times), like.frames)
    base = like if like is not None else Beats(frames=frames, audio_s=None, strength=None, tempo_bpm=None,
                                               source="audio", key=source.key, strip=source.strip.name)
    out = base.with_grid(dataclasses.replace(grid, times=frames, rate=clock.fps))
    return dataclasses.replace(out, result=tracked if tracked is not None else out.result,
                               audio=source.audio if source is not None and source.audio is not None else out.audio,
                               check=check if check is not None else out.check, warnings=())


def _snapped(frames: np.ndarray, given: np.ndarray) -> np.ndarray:
    """``frames`` (from the take's seconds) back on the ``given`` frames they came from, where within a
    millionth of a frame: the seconds' round trip must not move a marker the user placed on frame 249."""
    given = np.sort(np.asarray(given, dtype=float))
    if given.size == 0 or frames.size == 0:
        return frames
    i = np.clip(np.searchsorted(given, frames), 1, given.size - 1) if given.size > 1 else np.zeros(frames.size, int)
    near = np.where(np.abs(given[i - 1] - frames) < np.abs(given[i] - frames), i - 1, i) if given.size > 1 else i
    return np.where(np.abs(given[near] - frames) < HALF_FRAME_SLACK, given[near], frames)


def take_grid(beats: Beats, clock: TakeClock):
    """``beats`` as a :class:`~dance_keypose.core.beat_grid.BeatGrid` in seconds on the take's clock."""
    return dataclasses.replace(beats.grid(clock.fps), times=clock.seconds(beats.frames), rate=1.0)


def _beats_from_markers(scene, options: RunOptions) -> Beats:

    ours = {item.name for item in settings(scene).owned_markers}
    frames = np.unique(_user_beat_markers(scene, options))
    if frames.size == 0:
        names = [m.name for m in scene.timeline_markers if m.name not in ours][:8]
        raise SceneError(f"no timeline marker matches {options.beat_marker_glob!r} (our own markers "
                         f"are never used); markers: {', '.join(map(repr, names)) or '(none)'}")
    return Beats(frames=frames, audio_s=None, strength=None,
                 tempo_bpm=_tempo_from_frames(frames, timing.fps_eff(scene)), source="markers",
                 key=beat_key(options, state=[float(f) for f in frames]))


def _beats_from_file(scene, options: RunOptions) -> Beats:
    """Beats of a file (:func:`dance_keypose.core.beat_file.read_beat_file`: times, and the positions in bar
    of the neural trackers' TSV or ``beats --json``, which become the counts)."""
    from ...core.beat_file import read_beat_file

    path = bpy.path.abspath(options.beat_file) if options.beat_file else ""
    beat_file = read_beat_file(path)
    times = beat_file.times_s
    counts, meter = file_counts(beat_file.positions, beat_file.meter)
    bars = None if counts is None else bar_numbers(counts)
    fps = timing.fps_eff(scene)
    strip = _strip_for_beats(scene, options)
    if strip is not None:
        frames = np.asarray(timing.audio_time_to_frame(scene, strip, times), dtype=float).reshape(-1)
        keep, warnings = _audible(scene, strip, frames)
        frames, audio_s, name = frames[keep], times[keep], strip.name
        counts, bars = (None, None) if counts is None else (counts[keep], bars[keep])
    else:  # seconds from the scene's first frame
        clock = TakeClock(fps=fps, frame0=int(scene.frame_start))
        frames, audio_s, name, warnings = clock.frames(times), None, None, []
    return Beats(frames=frames, audio_s=audio_s, strength=None, tempo_bpm=_tempo_from_frames(frames, fps),
                 source="file", key=beat_key(options, scene, strip, state=_source_state(scene, options)),
                 strip=name, warnings=tuple(warnings), beat_in_bar=counts, meter=meter,
                 meter_confidence=1.0 if meter is not None else 0.0,
                 bar=bars)


def get_beats(scene, options: RunOptions, progress=None) -> Beats:
    """Beats from the source ``options.beat_source`` names, tracked when it is the audio (nothing is written;
    the music's stages of :func:`dance_keypose.core.analyse.analyse`, on the scene's clock)."""
    from ...core.analyse import AnalysisOptions, analyse

    clock = TakeClock(fps=float(timing.fps_eff(scene)), frame0=int(scene.frame_start))
    source = read_source(scene, options, clock, scaled_progress(progress, 0.0, 0.1))
    given = None if source.beats is None else take_grid(source.beats, clock)
    an = analyse(None, fps=clock.fps, music=source.music, beats=given, options=AnalysisOptions(beat=options.beat),
                 progress=scaled_progress(progress, 0.1, 1.0))
    beats = scene_beats(source, an.grid, clock, scene, like=source.beats, tracked=an.tracked)
    return dataclasses.replace(beats, warnings=tuple(source.beats.warnings if source.beats else ()) + an.warnings)


def _forced_meter(beats: Beats, options: RunOptions) -> Beats:
    """Markers or a file without counts, and a meter the user forces (``--meter``): counted from the first
    beat (a warning says how to mark the real downbeat)."""
    meter = options.beat.meter
    if meter is None or beats.meter is not None or beats.frames.size == 0:
        return beats
    note = (f"the {beats.source} beats have no downbeats: counted in {meter} from the first beat; mark the real "
            f"one (Adjust Beats: Downbeat Here, or {MARK_DOWNBEAT_HINT})")
    return dataclasses.replace(beats.with_grid(counted_from_first(beats.grid(), meter)),
                               warnings=(*beats.warnings, note))


def stored_beats(scene) -> Beats | None:
    """The beats of the last run kept on ``Scene.dance_keypose`` (full precision), or None."""
    text = settings(scene).beats_json
    if not text:
        return None
    try:
        return Beats.from_json(text)
    except (ValueError, KeyError, TypeError):
        return None


def adjusted_beats(beats: Beats, *, tempo: str = "keep", keep_odd: bool = False, shift_ms: float = 0.0,
                   fps: float) -> Beats:
    """Correct a beat grid by hand (:mod:`dance_keypose.core.beat_grid`): halve or double the tempo, shift
    every beat by ``shift_ms``.

    ``halve`` keeps every other beat (the even ones, 0, 2, ..., or the odd ones with
    ``keep_odd``); ``double`` adds a beat half-way between each pair. Audio times follow.

    Raises
    ------
    InvalidInputError
        An unknown adjustment, a shift that is not finite, or a tempo the adjustment would take outside
        :data:`dance_keypose.core.params.TEMPO_LIMITS_BPM` (three Halve clicks); nothing is changed.
    """
    if tempo not in TEMPO_ADJUSTMENTS:
        raise InvalidInputError(f"tempo adjustment must be one of {TEMPO_ADJUSTMENTS}, got {tempo!r}")
    if not math.isfinite(shift_ms):
        raise InvalidInputError(f"beat shift must be a finite number of ms, got {shift_ms!r}")
    grid = beats.grid(fps)
    if tempo == "halve":
        grid = beat_grid.halve(grid, keep_odd=keep_odd)
    elif tempo == "double":
        grid = beat_grid.double(grid)
    grid = beat_grid.shift(grid, seconds=shift_ms / 1000.0)  # ms / (ms/s) = s
    return dataclasses.replace(beats.with_grid(grid), result=None, audio=None, warnings=())


def with_downbeat(beats: Beats, *, downbeat_frame: float, meter: int | None = None) -> Beats:
    """The counts renumbered with the beat nearest ``downbeat_frame`` (scene frame) a downbeat
    (:func:`dance_keypose.core.beat_grid.with_downbeat`): "Downbeat Here" of Adjust Beats.

    ``meter``: the user's (``--meter``, the panel's Beats per bar), else the beats' own, else
    :data:`~dance_keypose.core.beat_grid.DEFAULT_METER`.
    """
    grid = beat_grid.with_downbeat(beats.grid(), at=float(downbeat_frame), meter=meter,
                                   note=f"downbeat at frame {float(downbeat_frame):g}")
    return dataclasses.replace(beats.with_grid(grid), result=None, audio=None, warnings=())

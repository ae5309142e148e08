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

import bpy
import numpy as np

from ...core.errors import InvalidInputError, SceneError
from ...core.meter import bar_numbers
from ...run_options import BEAT_SOURCES, RunOptions
from ...run_result import Beats, TakeClock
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


def _beats_from_audio(scene, options: RunOptions, progress) -> Beats:
    from ...core.beats import track_beats

    strip = read.find_sound_strip(scene, options.sound_strip)
    audio = read.read_strip_audio(scene, strip)
    if progress:
        progress(0.1)
    result = track_beats(audio.samples, sr=audio.sr, params=options.beat, progress=scaled_progress(progress, 0.1, 1.0))
    times = np.asarray(result.beat_times_s, dtype=float)
    frames = np.asarray(timing.audio_time_to_frame(scene, strip, times), dtype=float).reshape(-1)
    keep, warnings = _audible(scene, strip, frames)
    return Beats(frames=frames[keep], audio_s=times[keep], strength=np.asarray(result.strength, float)[keep],
                 tempo_bpm=result.tempo_bpm, source="audio", key=beat_key(options, scene, strip), strip=strip.name,
                 result=result, audio=audio, warnings=tuple(result.warnings) + tuple(warnings),
                 beat_in_bar=np.asarray(result.beat_in_bar)[keep], meter=result.meter,
                 meter_confidence=float(result.meter_confidence), bar=np.asarray(result.bar)[keep])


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
    counts, meter = _file_counts(beat_file)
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


def _file_counts(beat_file) -> tuple[np.ndarray | None, int | None]:
    """The positions in bar of a beats file as the run's counts, with its meter (None, None without).
    A file whose every beat has a position (the TSV of the neural trackers, ``beats --json``) gives
    them all; positions missing before the first downbeat count back from it."""
    pos, meter = beat_file.positions, beat_file.meter
    if pos is None or meter is None or not np.any(pos == 1):
        return None, None
    pos = np.asarray(pos, dtype=int)
    first = int(np.flatnonzero(pos == 1)[0])
    pos = pos.copy()
    pos[:first] = np.where(pos[:first] > 0, pos[:first], (np.arange(first) - first) % meter + 1)
    return pos, meter


def get_beats(scene, options: RunOptions, progress=None) -> Beats:
    """Beats from the source ``options.beat_source`` names (nothing is written)."""
    if options.beat_source not in BEAT_SOURCES:
        raise InvalidInputError(f"beat source must be one of {BEAT_SOURCES}, got {options.beat_source!r}")
    if options.beat_source == "audio":
        return _beats_from_audio(scene, options, progress)
    if options.beat_source == "markers":
        return _forced_meter(_beats_from_markers(scene, options), options)
    return _forced_meter(_beats_from_file(scene, options), options)


def _forced_meter(beats: Beats, options: RunOptions) -> Beats:
    """Markers or a file without counts, and a meter the user forces (``--meter``): counted from the first
    beat (a warning says how to mark the real downbeat)."""
    from ...core.meter import counts_from_downbeat

    meter = options.beat.meter
    if meter is None or beats.meter is not None or beats.frames.size == 0:
        return beats
    counts = counts_from_downbeat(beats.frames.size, meter, 0)
    note = (f"the {beats.source} beats have no downbeats: counted in {meter} from the first beat (Adjust "
            "Beats: Downbeat here marks the real one)")
    return dataclasses.replace(beats, beat_in_bar=counts, meter=int(meter), meter_confidence=0.0,
                               bar=bar_numbers(counts), warnings=(*beats.warnings, note))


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
    """Correct a beat grid by hand: halve or double the tempo, shift every beat by ``shift_ms``.

    ``halve`` keeps every other beat (the even ones, 0, 2, ..., or the odd ones with
    ``keep_odd``); ``double`` adds a beat half-way between each pair. Audio times follow.
    """
    if tempo not in TEMPO_ADJUSTMENTS:
        raise InvalidInputError(f"tempo adjustment must be one of {TEMPO_ADJUSTMENTS}, got {tempo!r}")
    if not math.isfinite(shift_ms):
        raise InvalidInputError(f"beat shift must be a finite number of ms, got {shift_ms!r}")
    cols = {"frames": beats.frames, "audio_s": beats.audio_s, "strength": beats.strength}
    cols = {k: None if v is None else np.asarray(v, dtype=float) for k, v in cols.items()}
    tempo_bpm = beats.tempo_bpm
    notes = [beats.adjusted] if beats.adjusted else []
    if tempo == "halve":
        cols = {k: None if v is None else v[int(keep_odd)::2] for k, v in cols.items()}
        tempo_bpm = None if tempo_bpm is None else tempo_bpm / 2.0
        notes.append("halved" + (" (odd beats)" if keep_odd else ""))
    elif tempo == "double" and cols["frames"].size >= 2:
        def interleave(v, mid):
            out = np.empty(2 * v.size - 1)
            out[0::2], out[1::2] = v, mid
            return out

        f = cols["frames"]
        a = cols["audio_s"]
        cols = {"frames": interleave(f, 0.5 * (f[:-1] + f[1:])),
                "audio_s": None if a is None else interleave(a, 0.5 * (a[:-1] + a[1:])),
                "strength": None if cols["strength"] is None
                else interleave(cols["strength"], np.full(f.size - 1, np.nan))}
        tempo_bpm = None if tempo_bpm is None else tempo_bpm * 2.0
        notes.append("doubled")
    if shift_ms:
        shift_s = shift_ms / 1000.0
        cols["frames"] = cols["frames"] + shift_s * fps  # s * frames/s = frames
        if cols["audio_s"] is not None:
            cols["audio_s"] = cols["audio_s"] + shift_s
        notes.append(f"shifted {shift_ms:+g} ms")
    counts = {} if tempo == "keep" else {"beat_in_bar": None, "meter": None, "meter_confidence": 0.0, "bar": None}
    return dataclasses.replace(beats, frames=cols["frames"], audio_s=cols["audio_s"], strength=cols["strength"],
                               tempo_bpm=tempo_bpm, adjusted=", ".join(notes), result=None, audio=None,
                               warnings=(), **counts)  # a new tempo leaves the counts unknown


#: Beats per bar assumed when the user marks a downbeat and neither they nor the music gave a meter.
DEFAULT_METER = 4


def with_downbeat(beats: Beats, *, downbeat_frame: float, meter: int | None = None) -> Beats:
    """The counts renumbered with the beat nearest ``downbeat_frame`` (scene frame) a downbeat
    (:func:`dance_keypose.core.meter.renumber_from_downbeat`): "Downbeat here" of Adjust Beats.

    ``meter``: the user's (``--meter``, the panel's Beats per bar), else the beats' own, else
    :data:`DEFAULT_METER`.
    """
    from ...core.meter import renumber_from_downbeat

    meter = meter or beats.meter or DEFAULT_METER
    # nearest beat in frames: the same beat as in seconds (the frame <-> time map is increasing)
    counts = renumber_from_downbeat(beats.frames, meter=meter, downbeat_s=float(downbeat_frame))
    note = f"downbeat at frame {float(downbeat_frame):g} ({meter} per bar)"
    return dataclasses.replace(beats, beat_in_bar=counts, meter=int(meter), meter_confidence=1.0,
                               bar=bar_numbers(counts), adjusted=", ".join(filter(None, [beats.adjusted, note])),
                               result=None, audio=None, warnings=())



def with_first_downbeat(beats: Beats, options: RunOptions) -> tuple[Beats, list[str]]:
    """The counts renumbered from the downbeat ``options.first_downbeat`` marks (``--first-downbeat``): the
    beat nearest that scene frame, or nearest that time of the music (``"4.5s"``, on the beats' audio
    times), is a downbeat, as :func:`with_downbeat` (Downbeat Here) does; the grid and the rest are kept.
    Returns the beats and the warnings to add (why nothing was renumbered)."""
    from ...core.meter import parse_downbeat, renumber_from_downbeat

    if options.first_downbeat is None or beats.frames.size == 0:
        return beats, []
    unit, value = parse_downbeat(options.first_downbeat)
    if unit == "s" and beats.audio_s is None:
        return beats, [f"--first-downbeat {options.first_downbeat}: the {beats.source} beats have no music "
                       "times; give a scene frame instead (counts left as they were)"]
    meter = options.beat.meter or beats.meter or DEFAULT_METER
    on = np.asarray(beats.frames if unit == "frame" else beats.audio_s, dtype=float)
    counts = renumber_from_downbeat(on, meter=meter, downbeat_s=value)  # nearest beat on that clock
    return dataclasses.replace(beats, beat_in_bar=counts, meter=int(meter), meter_confidence=1.0,
                               bar=bar_numbers(counts)), []


def select_beats(beats: Beats, index) -> Beats:
    """The beats at ``index`` (an index array or a boolean mask), every per-beat column with them; the bars
    keep their numbers (a frame range keeps bar 12 as bar 12)."""
    def pick(v):
        return None if v is None else np.asarray(v)[index]

    bars = beats.bars() if beats.meter is not None else None
    return dataclasses.replace(beats, frames=np.asarray(beats.frames, dtype=float)[index], audio_s=pick(beats.audio_s),
                               strength=pick(beats.strength), beat_in_bar=pick(beats.beat_in_bar), bar=pick(bars))


def in_frame_range(beats: Beats, clock: TakeClock, frame_range) -> tuple[Beats, list[str]]:
    """With a frame range, only the beats whose marker frame (nearest, halves up) lies in the analysed
    frames ``clock.frame0 .. clock.last_frame``: the others are neither written nor reported (a warning
    says how many were dropped). Without one, the beats as they are."""
    if frame_range is None or beats.frames.size == 0:
        return beats, []
    marker = TakeClock.nearest(beats.frames)
    keep = (marker >= clock.frame0) & (marker <= clock.last_frame)
    if keep.all():
        return beats, []
    return select_beats(beats, keep), [f"{int((~keep).sum())} beat(s) outside the analysed frames "
                                       f"{clock.frame0}..{clock.last_frame} were dropped (no marker, not reported)"]

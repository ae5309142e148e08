"""THE run behind the operators, the bpy-module command line and ``blender --command``.

``detect_beats_in_scene`` / ``detect_key_poses_in_scene`` read the scene (armature, sound strip,
markers or a beats file), call the pure core, write the results back (:mod:`.write`) and return
the report dict of the command line's JSON schema (issue 5)::

    {"schema": 1, "scene", "armature", "fps", "mode", "params", "bones", "tempo_bpm",
     "beats": [{"frame", "audio_s", "strength", "marker", "key_pose", "stopped"}],
     "key_poses": [{"frame", "segment", "asset"}], "segments", "warnings",
     "_core": {...}}    # core results for figures; the CLI strips it before writing JSON

Nothing is written before everything has been computed, so an error changes nothing. Should
writing itself fail (a bug), what it had written is removed again (:class:`_Written`): the
previous results are gone, as after Clear Results, and nothing unlisted is left. A run that
finds nothing to write (silent music, no beats) changes nothing either and says so in the
warnings (``_core["written"]`` is False). Time conversions happen here, once: beat frames ->
seconds from the take's first frame for the core, and back.
"""

from __future__ import annotations

import atexit
import dataclasses
import hashlib
import json
import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import bpy
import numpy as np

from ..core.errors import DanceKeyposeError, InvalidInputError, SceneError
from ..options import BEAT_SOURCES, RunOptions
from . import bones as bone_mapping
from . import read, timing, write

SCHEMA = 1
#: Tempo corrections of :func:`adjust_beats_in_scene`.
TEMPO_ADJUSTMENTS = ("keep", "halve", "double")
#: Progress fractions at the end of each stage of a full run.
_STAGES = {"take": 0.15, "beats": 0.55, "keyposes": 0.75, "write": 1.0}

#: scene name -> the last run's ``_core`` dict (session only).
_LAST: dict[str, dict] = {}

Progress = Callable[[float], None]


# --------------------------------------------------------------------------- helpers


def _sub(progress: Progress | None, lo: float, hi: float) -> Progress | None:
    """A progress callback mapping 0..1 onto ``lo..hi`` of ``progress``."""
    if progress is None:
        return None
    return lambda f: progress(lo + (hi - lo) * min(max(float(f), 0.0), 1.0))


def settings(scene):
    """``scene.dance_keypose``, registering the property group when the add-on is not registered
    (the bpy-module command line and scripts call the run directly)."""
    if not hasattr(bpy.types.Scene, "dance_keypose"):
        from .. import properties

        properties.register()
        write.ensure_save_handler()
        atexit.register(_unregister_on_the_fly)  # left registered, bpy 4.5 can hang at exit
    return scene.dance_keypose


def _unregister_on_the_fly() -> None:
    from .. import properties

    try:
        write.remove_save_handler()
        properties.unregister()
    except Exception:  # noqa: BLE001 - interpreter shutdown: nothing left to report to
        pass


def _num(value) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


@dataclass(frozen=True)
class Beats:
    """Beats on the scene's clock, wherever they came from.

    Attributes
    ----------
    frames : np.ndarray [shape=(n,)] float scene frames, increasing
    audio_s : np.ndarray [shape=(n,)] or None
        Time in the sound file (NaN where unknown); None when the beats have no audio time.
    strength : np.ndarray [shape=(n,)] or None
        0..1 confidence from the tracker (NaN where unknown).
    tempo_bpm : float or None
    source : str
        ``audio``, ``markers``, ``file`` (and how it was adjusted, in ``adjusted``).
    key : str
        What produced them (source and parameters): beats are reused only for the same key.
    """

    frames: np.ndarray
    audio_s: np.ndarray | None
    strength: np.ndarray | None
    tempo_bpm: float | None
    source: str
    key: str
    strip: str | None = None
    adjusted: str = ""
    result: object = None  # BeatResult when tracked from the audio in this run
    audio: object = None  # read.StripAudio when tracked from the audio in this run
    warnings: tuple = ()

    def to_json(self) -> str:
        def arr(a):
            return None if a is None else [_num(v) for v in a]

        return json.dumps({"frames": [float(f) for f in self.frames], "audio_s": arr(self.audio_s),
                           "strength": arr(self.strength), "tempo_bpm": _num(self.tempo_bpm),
                           "source": self.source, "key": self.key, "strip": self.strip,
                           "adjusted": self.adjusted})

    @classmethod
    def from_json(cls, text: str) -> "Beats":
        d = json.loads(text)

        def arr(a):
            return None if a is None else np.array([np.nan if v is None else v for v in a], dtype=float)

        return cls(frames=np.asarray(d["frames"], dtype=float), audio_s=arr(d.get("audio_s")),
                   strength=arr(d.get("strength")), tempo_bpm=d.get("tempo_bpm"), source=d["source"],
                   key=d.get("key", ""), strip=d.get("strip"), adjusted=d.get("adjusted", ""))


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

        ours = {item.name for item in settings(scene).owned_markers}
        frames = read.read_beat_markers(scene, options.beat_marker_glob, exclude_names=ours)
        return [float(f) for f in np.unique(frames)]
    if options.beat_source == "file":
        try:
            with open(bpy.path.abspath(options.beat_file or ""), "rb") as fh:
                return hashlib.sha1(fh.read()).hexdigest()
        except OSError:
            return None
    return None


def _strip_for_beats(scene, options: RunOptions):
    """The strip mapping the beat times (audio; a file when the scene has sound), or None."""

    if options.beat_source == "audio" or (options.beat_source == "file"
                                          and (options.sound_strip or _has_sound_strips(scene))):
        return read.find_sound_strip(scene, options.sound_strip)
    return None


def _current_beat_key(scene, options: RunOptions) -> str | None:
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


# --------------------------------------------------------------------------- beats


def _has_sound_strips(scene) -> bool:
    return bool(timing.sound_strips(scene))


def _audible(scene, strip, frames: np.ndarray) -> tuple[np.ndarray, list[str]]:

    first, end = timing.audible_frames(strip)
    keep = (frames >= first) & (frames < end)
    warnings = []
    if not keep.all():
        warnings.append(f"{int((~keep).sum())} beat(s) fall outside the audible part of strip "
                        f"{strip.name!r} (frames {first}..{end - 1}) and were dropped")
    return keep, warnings


def _beats_from_audio(scene, options: RunOptions, progress) -> Beats:
    from ..core.beats import track_beats

    strip = read.find_sound_strip(scene, options.sound_strip)
    audio = read.read_strip_audio(scene, strip)
    if progress:
        progress(0.1)
    result = track_beats(audio.samples, sr=audio.sr, params=options.beat, progress=_sub(progress, 0.1, 1.0))
    times = np.asarray(result.beat_times_s, dtype=float)
    frames = np.asarray(timing.audio_time_to_frame(scene, strip, times), dtype=float).reshape(-1)
    keep, warnings = _audible(scene, strip, frames)
    return Beats(frames=frames[keep], audio_s=times[keep], strength=np.asarray(result.strength, float)[keep],
                 tempo_bpm=result.tempo_bpm, source="audio", key=beat_key(options, scene, strip), strip=strip.name,
                 result=result, audio=audio, warnings=tuple(result.warnings) + tuple(warnings))


def _beats_from_markers(scene, options: RunOptions) -> Beats:

    ours = {item.name for item in settings(scene).owned_markers}
    frames = np.unique(read.read_beat_markers(scene, options.beat_marker_glob, exclude_names=ours))
    if frames.size == 0:
        names = [m.name for m in scene.timeline_markers if m.name not in ours][:8]
        raise SceneError(f"no timeline marker matches {options.beat_marker_glob!r} (our own markers "
                         f"are never used); markers: {', '.join(map(repr, names)) or '(none)'}")
    return Beats(frames=frames, audio_s=None, strength=None,
                 tempo_bpm=_tempo_from_frames(frames, timing.fps_eff(scene)), source="markers",
                 key=beat_key(options, state=[float(f) for f in frames]))


def parse_beat_file(path: str) -> np.ndarray:
    """Beat times (s) from a file: one time per line (``#`` comments, extra columns ignored), or the
    JSON that ``beats --json`` prints (``{"beats_s": [...]}``), or a JSON list of times.

    Raises
    ------
    InvalidInputError
        Missing or unreadable file, or a line that is not a time; the message names it.
    """
    if not path:
        raise InvalidInputError("beat source 'file' needs a beats file (one time in seconds per line)")
    path = bpy.path.abspath(path)
    if not os.path.isfile(path):
        raise InvalidInputError(f"beats file not found: {path}")
    try:
        text = open(path, encoding="utf-8").read()
    except (OSError, UnicodeDecodeError) as err:
        raise InvalidInputError(f"cannot read the beats file {path}: {err}") from None
    stripped = text.lstrip()
    if stripped.startswith(("{", "[")):
        try:
            data = json.loads(text)
        except ValueError as err:
            raise InvalidInputError(f"beats file {path} is not valid JSON: {err}") from None
        if isinstance(data, dict):
            for key in ("beats_s", "beat_times_s", "beats", "times_s"):
                if key in data:
                    data = data[key]
                    break
            else:
                raise InvalidInputError(f"beats file {path}: JSON object without 'beats_s' "
                                        f"(keys: {', '.join(map(str, data))})")
        try:
            times = np.asarray([float(v["time_s"] if isinstance(v, dict) else v) for v in data], dtype=float)
        except (TypeError, ValueError, KeyError) as err:
            raise InvalidInputError(f"beats file {path}: the beats are not numbers ({err})") from None
    else:
        values = []
        for n, line in enumerate(text.splitlines(), 1):
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            first = line.replace(",", " ").replace(";", " ").split()[0]
            try:
                values.append(float(first))
            except ValueError:
                raise InvalidInputError(f"beats file {path}, line {n}: {first!r} is not a time in "
                                        f"seconds") from None
        times = np.asarray(values, dtype=float)
    if not np.all(np.isfinite(times)):
        raise InvalidInputError(f"beats file {path} holds NaN or infinite times")
    if times.size == 0:
        raise InvalidInputError(f"beats file {path} holds no beat times")
    return np.unique(times)


def _beats_from_file(scene, options: RunOptions) -> Beats:

    times = parse_beat_file(options.beat_file or "")
    fps = timing.fps_eff(scene)
    strip = _strip_for_beats(scene, options)
    if strip is not None:
        frames = np.asarray(timing.audio_time_to_frame(scene, strip, times), dtype=float).reshape(-1)
        keep, warnings = _audible(scene, strip, frames)
        frames, audio_s, name = frames[keep], times[keep], strip.name
    else:  # seconds from the scene's first frame
        frames, audio_s, name, warnings = scene.frame_start + times * fps, None, None, []
    return Beats(frames=frames, audio_s=audio_s, strength=None, tempo_bpm=_tempo_from_frames(frames, fps),
                 source="file", key=beat_key(options, scene, strip, state=_source_state(scene, options)),
                 strip=name, warnings=tuple(warnings))


def get_beats(scene, options: RunOptions, progress=None) -> Beats:
    """Beats from the source ``options.beat_source`` names (nothing is written)."""
    if options.beat_source not in BEAT_SOURCES:
        raise InvalidInputError(f"beat source must be one of {BEAT_SOURCES}, got {options.beat_source!r}")
    if options.beat_source == "audio":
        return _beats_from_audio(scene, options, progress)
    if options.beat_source == "markers":
        return _beats_from_markers(scene, options)
    return _beats_from_file(scene, options)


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
    return dataclasses.replace(beats, frames=cols["frames"], audio_s=cols["audio_s"], strength=cols["strength"],
                               tempo_bpm=tempo_bpm, adjusted=", ".join(notes), result=None, audio=None,
                               warnings=())


# --------------------------------------------------------------------------- analysis curves


def _onset_at_frames(scene, beats: Beats, frames: np.ndarray, fps: float) -> np.ndarray | None:
    """D(t) (eq. 3) at scene frames, the maximum over each frame's span, scaled to 0..1.

    Beats kept from the last run (reused or adjusted, no audio read) carry over its curve.
    """
    result = beats.result
    if result is None and beats.strip is not None:
        return write.analysis_curve_at(scene, settings(scene).analysis_object, "onset_D", frames)
    if result is None or beats.strip is None or not getattr(result, "onset_fps", 0):
        return None
    from scipy.ndimage import maximum_filter1d


    onset = np.asarray(result.onset, dtype=float)
    if onset.size == 0 or not np.max(onset) > 0:
        return None
    strip = read.find_sound_strip(scene, beats.strip)
    t_audio = np.asarray(timing.frame_to_audio_time(scene, strip, frames), dtype=float)
    span = max(1, int(round(result.onset_fps / fps)))  # onset frames per scene frame
    peak = maximum_filter1d(onset, size=span, mode="nearest")
    t_onset = np.arange(onset.size) / result.onset_fps
    return np.interp(t_audio, t_onset, peak, left=0.0, right=0.0) / float(np.max(onset))


# --------------------------------------------------------------------------- writing and storing


class _Written:
    """What a run has written so far; removed again when a later step fails, so nothing of ours is
    ever left unlisted (Clear Results and re-runs find only what ``Scene.dance_keypose`` lists)."""

    def __init__(self, scene):
        self.scene, self.markers, self.assets, self.analysis = scene, [], [], ("", "")

    def __enter__(self) -> "_Written":
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is not None:
            obj, action = self.analysis
            write.remove_markers(self.scene, self.markers)
            write.remove_owned(self.scene, action_names=[*self.assets, action] if action else self.assets,
                               object_names=[obj] if obj else [])
        return False


def clear_results(scene) -> int:
    """Remove everything our runs wrote into ``scene`` (only that); return how many items."""
    s = settings(scene)
    n = write.remove_markers(scene, [(i.name, i.frame) for i in s.owned_markers])
    n += write.remove_owned(scene, action_names=[i.name for i in s.owned_assets] + [s.analysis_action],
                            object_names=[s.analysis_object] if s.analysis_object else [])
    s.owned_markers.clear()
    s.owned_assets.clear()
    s.key_poses.clear()
    s.analysis_object = ""
    s.analysis_action = ""
    s.beats_json = ""
    s.report_json = ""
    s.tempo_bpm = 0.0
    s.n_beats = 0
    _LAST.pop(scene.name, None)
    return n


def _store(scene, *, beats: Beats | None, markers, assets, analysis, key_rows, report) -> None:
    s = settings(scene)
    for name, frame in markers:
        item = s.owned_markers.add()
        item.name, item.frame = name, frame
    for name in assets:
        s.owned_assets.add().name = name
    s.analysis_object, s.analysis_action = analysis
    for row in key_rows:
        item = s.key_poses.add()
        item.name = row["asset"] or f"f{row['frame']}"
        item.frame, item.marker, item.asset = row["frame"], row["marker"], row["asset"] or ""
        item.segment_start, item.segment_end = row["segment"]
    s.beats_json = beats.to_json() if beats is not None else ""
    s.tempo_bpm = float(beats.tempo_bpm) if beats is not None and beats.tempo_bpm else 0.0
    s.n_beats = int(beats.frames.size) if beats is not None else 0
    s.report_json = json.dumps({k: v for k, v in report.items() if k != "_core"})


def _params(options: RunOptions, beats: Beats | None, extra: Mapping | None = None) -> dict:
    out = {
        "beat_source": options.beat_source, "beat_file": options.beat_file,
        "beat_marker_glob": options.beat_marker_glob, "sound_strip": beats.strip if beats else options.sound_strip,
        "frame_range": list(options.frame_range) if options.frame_range else None,
        "beat": dataclasses.asdict(options.beat), "keypose": dataclasses.asdict(options.keypose),
        "beats_adjusted": beats.adjusted if beats else "",
    }
    out.update(extra or {})
    return out


def _beat_rows(beats: Beats | None, markers, decisions=()) -> list[dict]:
    if beats is None:
        return []
    rows = []
    for i, frame in enumerate(beats.frames):
        d = decisions[i] if i < len(decisions) else None
        rows.append({
            "frame": float(frame),
            "audio_s": None if beats.audio_s is None else _num(beats.audio_s[i]),
            "strength": None if beats.strength is None else _num(beats.strength[i]),
            "marker": markers[i][0] if i < len(markers) else "",
            "key_pose": bool(d.key_pose) if d is not None else False,
            "stopped": list(d.stopped) if d is not None else [],
        })
    return rows


def _audio_t0_s(scene, beats: Beats | None, frame0: float) -> float | None:
    if beats is None or beats.strip is None or beats.audio_s is None:
        return None

    try:
        strip = read.find_sound_strip(scene, beats.strip)
    except SceneError:
        return None
    return float(timing.frame_to_audio_time(scene, strip, frame0))


# --------------------------------------------------------------------------- the runs


def detect_beats_in_scene(scene, options: RunOptions, *, progress: Progress | None = None) -> dict:
    """Beats only: write unselected ``dkp_beat_###`` markers (and D(t) as an analysis curve).

    Replaces every result of a previous run (ours only). With no beat found nothing changes and
    the report's warnings say why.

    Returns
    -------
    dict : the report (``key_poses`` and ``segments`` empty, ``armature`` None).
    """

    beats = get_beats(scene, options, _sub(progress, 0.0, 0.9))
    warnings = list(beats.warnings)
    fps = timing.fps_eff(scene)
    written = beats.frames.size > 0
    if not written:
        warnings.append("no beats found: nothing was written")
    report = {
        "schema": SCHEMA, "scene": scene.name, "armature": None, "fps": float(fps),
        "mode": options.keypose.mode, "params": _params(options, beats), "bones": {},
        "tempo_bpm": _num(beats.tempo_bpm), "beats": [], "key_poses": [], "segments": [], "warnings": warnings,
    }
    report["_core"] = {"beats": beats.result, "keyposes": None, "frame0": float(scene.frame_start),
                       "fps": float(fps), "audio": beats.audio,
                       "audio_t0_s": _audio_t0_s(scene, beats, scene.frame_start), "written": written}
    if written:
        _write_beats_only(scene, beats, report)
    else:
        report["beats"] = _beat_rows(beats, [])
    _LAST[scene.name] = report["_core"]
    if progress:
        progress(1.0)
    return report


def _write_beats_only(scene, beats: Beats, report: dict) -> dict:
    """Replace our results by beat markers and the D(t) curve (frames around the beats and the
    scene range); fill ``report["beats"]`` and store everything on ``Scene.dance_keypose``."""

    first, last = int(np.floor(beats.frames.min())), int(np.ceil(beats.frames.max()))
    frames = np.arange(min(first, scene.frame_start), max(last, scene.frame_end) + 1, dtype=float)
    onset = _onset_at_frames(scene, beats, frames, timing.fps_eff(scene))
    clear_results(scene)
    with _Written(scene) as out:
        out.markers = write.write_markers(scene, beats.frames, prefix=write.BEAT_PREFIX)
        if onset is not None:
            out.analysis = write.write_analysis_curves(scene, frames=frames, curves={"onset_D": onset},
                                                       descriptions=_CURVE_HELP)
        report["beats"] = _beat_rows(beats, out.markers)
        _store(scene, beats=beats, markers=out.markers, assets=[], analysis=out.analysis, key_rows=[],
               report=report)
    return report


_CURVE_HELP = {
    "onset_D": "Onset component D(t) of the music (eq. 3), scaled to 0..1",
    "speed_hand_l": "Speed of the left hand relative to the body (m/s)",
    "speed_hand_r": "Speed of the right hand relative to the body (m/s)",
    "speed_foot_l": "Speed of the left foot (m/s)",
    "speed_foot_r": "Speed of the right foot (m/s)",
    "speed_cm": "Speed of the centre of mass (m/s)",
}


def detect_key_poses_in_scene(scene, options: RunOptions, *, progress: Progress | None = None,
                              reuse_beats: bool = False) -> dict:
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
    dict : the report (see the module docstring).

    Raises
    ------
    DanceKeyposeError
        Before anything is written: no armature, unmappable bones, no animation, no sound strip,
        a missing beats file, contradicting thresholds, ...
    """
    beats = None
    if reuse_beats:
        stored = stored_beats(scene)
        if stored is not None and stored.frames.size and stored.key == _current_beat_key(scene, options):
            beats = stored
    return _run_key_poses(scene, options, beats=beats, fetch_beats=beats is None, progress=progress)


def adjust_beats_in_scene(scene, options: RunOptions, *, tempo: str = "keep", keep_odd: bool = False,
                          shift_ms: float = 0.0, progress: Progress | None = None) -> dict:
    """Correct the last run's beat grid (halve/double the tempo, shift by ``shift_ms``) and run the
    refinement again with it, without reading the audio. After a beats-only run only the beat
    markers are rewritten.

    Raises
    ------
    SceneError
        No beats were detected yet.
    """

    stored = stored_beats(scene)
    if stored is None or stored.frames.size == 0:
        raise SceneError("no beats to adjust yet: run Detect Beats or Detect Key Poses first")
    beats = adjusted_beats(stored, tempo=tempo, keep_odd=keep_odd, shift_ms=shift_ms, fps=timing.fps_eff(scene))
    last = json.loads(settings(scene).report_json or "{}")
    if not last.get("armature"):
        report = {
            "schema": SCHEMA, "scene": scene.name, "armature": None, "fps": timing.fps_eff(scene),
            "mode": options.keypose.mode, "params": _params(options, beats), "bones": {},
            "tempo_bpm": _num(beats.tempo_bpm), "beats": [], "key_poses": [], "segments": [], "warnings": [],
        }
        report["_core"] = {"beats": None, "keyposes": None, "frame0": float(scene.frame_start),
                           "fps": report["fps"], "written": True}
        return _write_beats_only(scene, beats, report)
    if not options.armature:
        options = dataclasses.replace(options, armature=last["armature"])
    return _run_key_poses(scene, options, beats=beats, fetch_beats=False, progress=progress)


def _run_key_poses(scene, options: RunOptions, *, beats: Beats | None, fetch_beats: bool,
                   progress: Progress | None) -> dict:

    armature = read.get_armature(scene, options.armature)
    bone_map = bone_mapping.map_bones(armature, dict(options.bones) or None)
    with write.keep_pose(armature):  # reading and writing change frames: an unkeyed pose survives
        return _key_poses_of(scene, options, armature, bone_map, beats=beats, fetch_beats=fetch_beats,
                             progress=progress)


def _key_poses_of(scene, options: RunOptions, armature, bone_map, *, beats: Beats | None, fetch_beats: bool,
                  progress: Progress | None) -> dict:
    from ..core.keyposes import MUSIC_MODES, detect_key_poses, segments_from_keys

    mode = options.keypose.mode
    warnings: list[str] = []
    take = read.read_take(scene, armature, bone_map, frame_range=options.frame_range,
                          progress=_sub(progress, 0.0, _STAGES["take"]))
    fps, frame0 = float(take.fps), float(take.frames[0])
    if fetch_beats:
        stage = _sub(progress, _STAGES["take"], _STAGES["beats"])
        if mode in MUSIC_MODES:
            beats = get_beats(scene, options, stage)
        else:  # the music is only reported on: a missing source is no error
            try:
                beats = get_beats(scene, options, stage)
            except DanceKeyposeError as err:
                warnings.append(f"mode {mode!r} does not use the music; beats not reported: {err}")
                beats = None
    if beats is not None:
        warnings.extend(beats.warnings)
        order = np.argsort(beats.frames, kind="stable")
        if np.any(np.diff(beats.frames[order]) <= 0):  # markers/file may repeat a frame
            _, first = np.unique(beats.frames[order], return_index=True)
            order = order[first]
        if not np.array_equal(order, np.arange(beats.frames.size)):
            beats = dataclasses.replace(
                beats, frames=beats.frames[order],
                audio_s=None if beats.audio_s is None else beats.audio_s[order],
                strength=None if beats.strength is None else beats.strength[order])
    if mode in MUSIC_MODES and (beats is None or beats.frames.size == 0):
        warnings.append("no beats found: no key poses can be placed on the music, nothing was written")
        return _nothing_written(scene, options, armature, bone_map, beats, take, warnings, progress)

    beat_times_s = None if beats is None else (beats.frames - frame0) / fps  # frames / (frames/s) = s
    kp = detect_key_poses(take.positions, fps=fps, beat_times_s=beat_times_s, params=options.keypose,
                          progress=_sub(progress, _STAGES["beats"], _STAGES["keyposes"]))
    warnings.extend(kp.warnings)

    # ---- everything is known: write (only now)
    take_frames = np.rint(take.frames).astype(int)
    key_idx, segments = np.asarray(kp.key_pose_indices, dtype=int), kp.segments
    if beats is not None and mode in MUSIC_MODES and len(kp.beats) == beats.frames.size:  # on its beat's marker, rounded as the marker is
        on_beat = [d.key_pose for d in kp.beats]
        key_idx = np.unique(np.clip(write.nearest_frames(beats.frames[on_beat]) - take_frames[0], 0,
                                    take_frames.size - 1))
        segments = segments_from_keys(key_idx, take_frames.size)
    seg_frames = [(int(take_frames[a]), int(take_frames[b])) for a, b in segments]
    seg_by_end = {b: (int(take_frames[a]), int(take_frames[b])) for a, b in segments}
    specs = [write.KeyPoseSpec(number=n + 1, frame=int(take_frames[i]),
                               segment=seg_by_end.get(int(i), (int(take_frames[0]), int(take_frames[i]))))
             for n, i in enumerate(key_idx)]
    curves = {}
    for part, speed in kp.speeds.items():
        speed = np.asarray(speed, dtype=float)
        if speed.size != take.frames.size:
            speed = np.interp(np.linspace(0, 1, take.frames.size), np.linspace(0, 1, speed.size), speed)
        curves[f"speed_{part}"] = speed
    onset = None if beats is None else _onset_at_frames(scene, beats, take.frames, fps)
    if onset is not None:
        curves["onset_D"] = onset
    hips = (bone_map["hip_l"], bone_map["hip_r"]) if "hip_l" in bone_map and "hip_r" in bone_map else None
    report = {
        "schema": SCHEMA, "scene": scene.name, "armature": armature.name, "fps": fps, "mode": mode,
        "params": _params(options, beats, {"thresholds": {k: float(v) for k, v in kp.thresholds.items()},
                                           "read_method": take.method, "read_reason": take.reason,
                                           "cm_method": kp.cm_method,
                                           "take_frames": [int(take_frames[0]), int(take_frames[-1])]}),
        "bones": dict(bone_map), "tempo_bpm": None if beats is None else _num(beats.tempo_bpm),
        "beats": [], "key_poses": [], "segments": [list(s) for s in seg_frames], "warnings": warnings,
    }
    report["_core"] = {"beats": None if beats is None else beats.result, "keyposes": kp, "frame0": frame0,
                       "fps": fps, "audio": None if beats is None else beats.audio,
                       "audio_t0_s": _audio_t0_s(scene, beats, frame0), "take": take, "written": True}
    clear_results(scene)
    with _Written(scene) as out:
        if beats is not None:
            out.markers += write.write_markers(scene, beats.frames, prefix=write.BEAT_PREFIX)
        beat_markers = list(out.markers)
        key_markers = write.write_markers(scene, [s.frame for s in specs], prefix=write.KEY_PREFIX)
        out.markers += key_markers
        out.assets = assets = write.write_pose_assets(scene, armature, specs, take_name=_take_name(armature),
                                                      mode=mode, lateral_bones=hips)
        out.analysis = analysis = write.write_analysis_curves(scene, frames=take.frames, curves=curves,
                                                              descriptions=_CURVE_HELP)
        if progress:
            progress(0.95)
        key_rows = [{"frame": s.frame, "segment": [s.segment[0], s.segment[1]], "asset": a, "marker": m[0]}
                    for s, a, m in zip(specs, assets, key_markers)]
        report["beats"] = _beat_rows(beats, beat_markers, kp.beats)
        report["key_poses"] = [{k: r[k] for k in ("frame", "segment", "asset")} for r in key_rows]
        _store(scene, beats=beats, markers=out.markers, assets=assets, analysis=analysis, key_rows=key_rows,
               report=report)
    _LAST[scene.name] = report["_core"]
    if progress:
        progress(1.0)
    return report


def _nothing_written(scene, options, armature, bone_map, beats, take, warnings, progress) -> dict:
    """The report of a run that found no beats to refine with: no key poses, so the whole take
    is one primitive motion (``segments``), and nothing was written."""
    first, last = int(np.rint(take.frames[0])), int(np.rint(take.frames[-1]))
    report = {
        "schema": SCHEMA, "scene": scene.name, "armature": armature.name, "fps": float(take.fps),
        "mode": options.keypose.mode,
        "params": _params(options, beats, {"read_method": take.method, "read_reason": take.reason,
                                           "take_frames": [first, last]}),
        "bones": dict(bone_map), "tempo_bpm": None if beats is None else _num(beats.tempo_bpm), "beats": [],
        "key_poses": [], "segments": [[first, last]], "warnings": warnings,
    }
    report["_core"] = {"beats": None if beats is None else beats.result, "keyposes": None,
                       "frame0": float(take.frames[0]), "fps": float(take.fps),
                       "audio": None if beats is None else beats.audio, "written": False}
    if progress:
        progress(1.0)
    return report


def _take_name(armature) -> str:
    ad = armature.animation_data
    if ad is not None and ad.action is not None:
        return ad.action.name
    return armature.name


def last_results(scene) -> dict | None:
    """The last run's core results in this session (the ``_core`` dict), or None."""
    return _LAST.get(scene.name)


"""What one run produced: :class:`RunResult` (frozen), its :class:`TakeClock` and its beats.

Pure Python and numpy (no Blender import), so the JSON report (:mod:`dance_keypose.report`),
the figures (:mod:`dance_keypose.figures`) and the command line read a run without Blender.
``dance_keypose.blender.run`` is the only code that builds one.

Frames appear only at the Blender edge, through one :class:`TakeClock`: scene frames <->
seconds from the take's first frame, and the one rounding rule to whole frames of
:mod:`dance_keypose.core.timebase` (halves up), which the core's key-pose indices, the markers and
the ``--truth`` scoring follow alike: a run uses the core's frames as they are.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from .core.params import mode_traits
from .core.timebase import HALF_FRAME_SLACK, nearest_frame  # noqa: F401  (HALF_FRAME_SLACK: the clock's slack)
from .run_options import RunOptions

if TYPE_CHECKING:
    from .core.labels import SegmentLabels


def finite_or_none(value) -> float | None:
    """``float(value)``, or None for None, NaN and infinities (JSON has no NaN)."""
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


@dataclass(frozen=True)
class TakeClock:
    """The take's clock: scene frames <-> seconds from the take's first frame.

    Attributes
    ----------
    fps : float > 0
        Effective scene frame rate (frames per second).
    frame0 : int
        Scene frame at take time 0 (the take's first frame; the scene's start for beats only).
    n_frames : int >= 0
        Frames (samples) in the take; 0 when the run read no take.
    """

    fps: float
    frame0: int
    n_frames: int = 0

    @staticmethod
    def nearest(frames) -> np.ndarray:
        """The nearest whole frame of each (float) frame: the house's one rounding rule,
        :func:`dance_keypose.core.timebase.nearest_frame` (halves up, with its half-frame slack).
        [shape=(n,)] int."""
        return nearest_frame(frames)

    def seconds(self, frames) -> np.ndarray:
        """Scene frames -> seconds on the take clock: (frame - frame0) / fps."""
        return (np.asarray(frames, dtype=float) - self.frame0) / self.fps  # frames / (frames/s) = s

    def frames(self, seconds_s) -> np.ndarray:
        """Seconds on the take clock -> (float) scene frames: frame0 + t * fps."""
        return self.frame0 + np.asarray(seconds_s, dtype=float) * self.fps  # s * frames/s = frames

    def frame_of(self, indices) -> np.ndarray:
        """Sample index of the take -> its scene frame. [shape=(n,)] int."""
        return self.frame0 + np.asarray(indices, dtype=int).reshape(-1)

    @property
    def last_frame(self) -> int:
        """The take's last scene frame (``frame0`` without a take)."""
        return self.frame0 + max(self.n_frames - 1, 0)


def _array_json(a):
    return None if a is None else [finite_or_none(v) for v in a]


def _array_from_json(a):
    return None if a is None else np.array([np.nan if v is None else v for v in a], dtype=float)


def _ints_from_json(a):
    return None if a is None else np.asarray(a, dtype=int)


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
    strip : str or None
        The sound strip that maps audio times to frames.
    adjusted : str
        The hand corrections applied (halved, doubled, shifted), comma-separated.
    result : BeatResult or None
        The tracker's result when tracked from the audio in this run.
    audio : object or None
        ``blender.read.StripAudio`` when tracked from the audio in this run.
    warnings : tuple of str
    beat_in_bar : np.ndarray [shape=(n,)] int or None
        Count of each beat in its bar (1 = downbeat, 0 = unknown); None: all unknown.
    meter : int or None
        Beats per bar, None when unknown.
    meter_confidence : float
        0..1 (1 for counts the user or a beats file gave).
    bar : np.ndarray [shape=(n,)] int or None
        Bar of each beat when it is not the one ``beat_in_bar`` implies (a frame range kept the
        middle of the music: the bars keep their numbers); None: :func:`core.meter.bar_numbers`.
    run : str
        What else decided this grid (the frame range, the grid's options, the take's joint tracks): the
        kept beats are reused only by a run that would decide the same grid (``blender.run.beats.reusable``).
    check : dict or None
        What the dancer's check of the grid said and corrected (:mod:`dance_keypose.core.grid_decision`).
    """

    frames: np.ndarray
    audio_s: np.ndarray | None
    strength: np.ndarray | None
    tempo_bpm: float | None
    source: str
    key: str
    strip: str | None = None
    adjusted: str = ""
    result: object = None
    audio: object = None
    warnings: tuple = ()
    beat_in_bar: np.ndarray | None = None
    meter: int | None = None
    meter_confidence: float = 0.0
    bar: np.ndarray | None = None
    check: dict | None = None
    run: str = ""

    def counts(self) -> np.ndarray:
        """``beat_in_bar`` as ints, 0 (unknown) for every beat when there is none. [shape=(n,)]"""
        if self.beat_in_bar is None or self.meter is None:
            return np.zeros(np.size(self.frames), dtype=int)
        return np.asarray(self.beat_in_bar, dtype=int).reshape(-1)

    def bars(self) -> np.ndarray:
        """Bar of each beat (1 = the first downbeat's bar, 0 before it or when unknown). [shape=(n,)] int"""
        if self.bar is not None and self.meter is not None:
            return np.asarray(self.bar, dtype=int).reshape(-1)
        from .core.meter import bar_numbers

        return bar_numbers(self.counts())

    def grid(self, fps: float = 1.0):
        """These beats as a :class:`dance_keypose.core.beat_grid.BeatGrid` on the scene's clock (``times``
        the frames, ``rate`` ``fps``), for the grid functions."""
        from .core.beat_grid import BeatGrid

        return BeatGrid(times=np.asarray(self.frames, dtype=float), rate=float(fps), audio_s=self.audio_s,
                        strength=self.strength, beat_in_bar=self.beat_in_bar, meter=self.meter,
                        meter_confidence=float(self.meter_confidence), bar=self.bar, tempo_bpm=self.tempo_bpm,
                        adjusted=self.adjusted)

    def with_grid(self, grid) -> Beats:
        """These beats with the columns of ``grid`` (a :meth:`grid` on the same clock, changed)."""
        return replace(self, frames=np.asarray(grid.times, dtype=float), audio_s=grid.audio_s, strength=grid.strength,
                       beat_in_bar=grid.beat_in_bar, meter=grid.meter, meter_confidence=float(grid.meter_confidence),
                       bar=grid.bar, tempo_bpm=grid.tempo_bpm, adjusted=grid.adjusted)

    def to_json(self) -> str:
        return json.dumps({"frames": [float(f) for f in self.frames], "audio_s": _array_json(self.audio_s),
                           "strength": _array_json(self.strength), "tempo_bpm": finite_or_none(self.tempo_bpm),
                           "source": self.source, "key": self.key, "strip": self.strip,
                           "adjusted": self.adjusted, "beat_in_bar": [int(c) for c in self.counts()],
                           "meter": self.meter, "meter_confidence": float(self.meter_confidence),
                           "bar": None if self.bar is None else [int(b) for b in self.bar], "check": self.check,
                           "run": self.run})

    @classmethod
    def from_json(cls, text: str) -> Beats:
        d = json.loads(text)
        return cls(frames=np.asarray(d["frames"], dtype=float), audio_s=_array_from_json(d.get("audio_s")),
                   strength=_array_from_json(d.get("strength")), tempo_bpm=d.get("tempo_bpm"), source=d["source"],
                   key=d.get("key", ""), strip=d.get("strip"), adjusted=d.get("adjusted", ""),
                   beat_in_bar=_ints_from_json(d.get("beat_in_bar")), meter=d.get("meter"),
                   meter_confidence=float(d.get("meter_confidence", 0.0)), bar=_ints_from_json(d.get("bar")),
                   check=d.get("check"), run=d.get("run", ""))


@dataclass(frozen=True)
class Written:
    """What a run wrote into the scene (all of it ours).

    Attributes
    ----------
    beat_markers, key_markers : tuple of (name, frame)
        One per beat / key pose, in order.
    assets : tuple of str or None
        The pose asset (Action name) of each key pose, None where none could be made.
    analysis : (object name, action name)
        The analysis curves' carrier, ``("", "")`` when none was written.
    clips : (object name, NLA track name)
        The muted NLA track of the segments as clips (``write_clips``), ``("", "")`` when none.
    """

    beat_markers: tuple = ()
    key_markers: tuple = ()
    assets: tuple = ()
    analysis: tuple = ("", "")
    clips: tuple = ("", "")


@dataclass(frozen=True)
class RunResult:
    """One run of Detect Beats / Detect Key Poses / Adjust Beats.

    Attributes
    ----------
    scene : str
        Scene name.
    options : RunOptions
        What the run was asked (the armature filled in when it was chosen for the user).
    clock : TakeClock
    beats : Beats or None
        The beats on the scene clock (None: a mode that does not use the music found none).
    armature : str or None
        The dancer's armature object (None for beats only).
    bones : mapping role -> bone name
    take : object or None
        ``blender.read.Take`` (joint positions) when the run read the take.
    keyposes : KeyPoseResult or None
        The core's result, used as it is: its key poses and segments are the written ones.
    written : Written or None
        What the run wrote; None when it wrote nothing (e.g. silent music).
    audio_t0_s : float or None
        The audio time that plays at the take's first frame (``clock.frame0``), when known.
    warnings : tuple of str
    labels : SegmentLabels or None
        ``core.labels.label_segments`` of :meth:`segment_indices` (the written segments, in
        order): repeated primitive motions share a label. None without a take or key poses.
    beats_reused : bool
        The run reused the beats kept from the last run (Reuse Beats) instead of finding them again: they
        were the beats it would have found (same music, strip, frame range, options and take).
    vocabulary : core.vocabulary.FileUse or None
        What the run did with the move vocabulary file (RunOptions.vocabulary); None without one.
    """

    scene: str
    options: RunOptions
    clock: TakeClock
    beats: Beats | None = None
    armature: str | None = None
    bones: Mapping[str, str] = field(default_factory=dict)
    take: object = None
    keyposes: object = None
    written: Written | None = None
    audio_t0_s: float | None = None
    warnings: tuple[str, ...] = ()
    labels: SegmentLabels | None = None
    beats_reused: bool = False
    vocabulary: object = None

    @property
    def beat_result(self):
        """The tracker's ``BeatResult`` when the beats were tracked from the audio in this run."""
        return None if self.beats is None else self.beats.result

    @property
    def audio(self):
        """The audio the beats were tracked from in this run (``.samples``, ``.sr``), or None."""
        return None if self.beats is None else self.beats.audio

    def beat_in_bar(self) -> np.ndarray | None:
        """Position in the bar of each of the run's beats (1 = downbeat), ``Beats.beat_in_bar``, when
        the meter is known for exactly these beats; else None (the beats alone)."""
        if self.beats is None or self.beats.meter is None:
            return None
        bib = self.beats.counts()
        if bib.size != self.beats.frames.size or bib.size == 0 or np.any(bib < 1):  # 0: a beat's count unknown
            return None
        return bib

    @property
    def mode(self) -> str:
        return self.options.keypose.mode

    def _key_pose_samples(self) -> tuple[np.ndarray, np.ndarray]:
        """(take sample index of each key pose, the index into the core's key poses of the first
        one on it): the core's ``key_pose_indices`` as they are (the core rounds by the clock's rule,
        :mod:`dance_keypose.core.timebase`), within the take."""
        if self.keyposes is None:
            return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
        idx = np.asarray(self.keyposes.key_pose_indices, dtype=int).reshape(-1)
        return np.unique(np.clip(idx, 0, max(self.clock.n_frames - 1, 0)), return_index=True)

    def key_pose_indices(self) -> np.ndarray:
        """Take sample index of each key pose: the core's, as they are. [shape=(k,)] int."""
        return self._key_pose_samples()[0]

    def key_pose_frames(self) -> np.ndarray:
        """Scene frame of each key pose (where its marker is: its beat's frame). [shape=(k,)] int."""
        return self.clock.frame_of(self.key_pose_indices())

    def key_pose_pose_times_s(self) -> np.ndarray:
        """Seconds on the take clock of the pose held at each key pose (the core's ``pose_times_s``:
        the stillest instant of its window; a result without them: the key pose times), in the order
        of :meth:`key_pose_frames`. [shape=(k,)]"""
        if self.keyposes is None:
            return np.zeros(0)
        pose_s = getattr(self.keyposes, "pose_times_s", None)
        pose_s = self.keyposes.key_pose_times_s if pose_s is None else pose_s
        return np.asarray(pose_s, dtype=float).reshape(-1)[self._key_pose_samples()[1]]

    def key_pose_pose_frames(self) -> np.ndarray:
        """Scene frame of the pose held at each key pose (where its pose asset is sampled): its
        :meth:`key_pose_pose_times_s` on the clock, by the same rounding rule, within the take. In
        the order of :meth:`key_pose_frames`, which it equals where the pose is held on the beat
        (and in mode ``moves``). [shape=(k,)] int."""
        frames = self.clock.nearest(self.clock.frames(self.key_pose_pose_times_s()))
        return np.clip(frames, self.clock.frame0, self.clock.last_frame)

    def key_pose_times_s(self) -> np.ndarray:
        """Seconds on the take clock of the key poses' frames (what the markers show). [shape=(k,)]"""
        return self.clock.seconds(self.key_pose_frames())

    def segment_indices(self) -> list[tuple[int, int]]:
        """Inclusive take sample-index ranges of the primitive motions (the core's
        ``segments_from_keys`` of :meth:`key_pose_indices`): segment ``i`` ends at key pose ``i``,
        the last at the take's end; the whole take without key poses; empty without a take."""
        if not self.clock.n_frames:
            return []
        from .core.keyposes import segments_from_keys

        return [(int(a), int(b)) for a, b in segments_from_keys(self.key_pose_indices(), self.clock.n_frames)]

    def segment_frames(self) -> list[tuple[int, int]]:
        """:meth:`segment_indices` as inclusive scene-frame ranges."""
        f0 = self.clock.frame0
        return [(int(f0 + a), int(f0 + b)) for a, b in self.segment_indices()]

    def key_pose_segments(self) -> list[tuple[int, int]]:
        """The segment ending at each key pose (from the take's start when none ends there)."""
        by_end = {b: (a, b) for a, b in self.segment_frames()}
        return [by_end.get(int(f), (self.clock.frame0, int(f))) for f in self.key_pose_frames()]

    def key_pose_label_segments(self) -> list[int | None]:
        """Index into :meth:`segment_frames` of the segment whose label each key pose carries.

        In the stop modes a key pose ends its primitive motion (segment ``i`` ends at key pose
        ``i``); in ``moves`` a key pose is a move boundary and carries the move it *starts*
        (segment ``i + 1``). None where there is no such segment.
        """
        segments = self.segment_frames()
        if mode_traits(self.mode).writes_moves:
            where = {a: i for i, (a, _) in enumerate(segments)}
            return [where.get(int(f) + 1) for f in self.key_pose_frames()]
        where = {b: i for i, (_, b) in enumerate(segments)}
        return [where.get(int(f)) for f in self.key_pose_frames()]

    def segment_labels(self) -> list[str | None]:
        """The label of each segment of :meth:`segment_frames` (None without labels)."""
        n = len(self.segment_indices())
        if self.labels is None or len(self.labels.segments) != n:
            return [None] * n
        return [s.label for s in self.labels.segments]

    def key_pose_labels(self) -> list[str | None]:
        """The label of each key pose (:meth:`key_pose_label_segments`), None where unknown."""
        labels = self.segment_labels()
        return [None if i is None else labels[i] for i in self.key_pose_label_segments()]

"""``Scene.dance_keypose``: the panel's settings (mirroring RunOptions) and the last run's results.

Every setting's default is read from :class:`~dance_keypose.run_options.RunOptions`,
:class:`~dance_keypose.core.params.BeatParams` and :class:`~dance_keypose.core.params.KeyPoseParams`
(one source of defaults; ``tests/blender/test_defaults_agree.py`` checks each one), and
:func:`to_run_options` turns the settings back into a ``RunOptions``. Results: the beats in full
precision (JSON text, since Blender float properties are single precision), the tempo, the
key poses (for the panel's list), and the names of everything the add-on wrote, so a re-run or
*Clear* removes exactly those.
"""

from __future__ import annotations

import bpy
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty,
                       PointerProperty, StringProperty)
from bpy.types import PropertyGroup

from .core import bands as core_bands
from .core.beats import METHODS as BEAT_METHODS
from .core.body import ALL_ROLES, REQUIRED_ROLES
from .core.errors import InvalidInputError
from .core.params import MODES, BeatParams, KeyPoseParams
from .core.keyposes import COMPONENTS
from .run_options import BEAT_CHECKS, BEAT_NAMES, BEAT_SOURCES, RunOptions

_RUN = RunOptions()
_BEAT = BeatParams()
_KEY = KeyPoseParams()
#: Tempo hint shown when the hint is switched on (the default is no hint).
TEMPO_HINT_SHOWN_BPM = 120.0
#: Digits kept when a (single precision) property is read back as a double.
_DIGITS = 7

_BEAT_SOURCE_TEXT = {
    "audio": ("Audio", "Track the beats in the sound strip's music"),
    "markers": ("Markers", "Use your own timeline markers (matching the name pattern) as the beats"),
    "file": ("File", "Read beats from a file: one time (s) per line, the `time position` TSV of beat/downbeat "
                     "trackers, or the JSON of `beats --json`"),
}
_MODE_TEXT = {
    "paper": ("Paper", "Hands, feet, centre of mass and the music (the full method, §3.2.3)"),
    "speed_only": ("Speed only", "Hands and feet only: no music, no centre of mass (§4.2.1)"),
    "no_cm": ("No CM", "Hands, feet and the music, without the centre of mass (§4.2.2)"),
    "no_music": ("No music", "Hands, feet and centre of mass, without the music (§4.2.3)"),
    "moves": ("Moves", "Dances that never stop: cut into moves at beats where the movement changes "
                       "(self-similarity novelty of the beats, bar lines when the meter is known)"),
}
_BEAT_NAMES_TEXT = {
    "count": ("Count", "Bar and beat: dkp 12.1 on the downbeat of bar 12, dkp 12.2 ...; [n] marks the start "
                       "of the n-th 8-count phrase"),
    "downbeats": ("Downbeats", "Only the downbeats are named (dkp 12.1); the other beats' markers are unnamed"),
    "plain": ("Plain", "dkp_beat_001, dkp_beat_002, ... (no counts)"),
}
_BEAT_CHECK_TEXT = {
    "motion": ("Dancer", "Check the music's beat grid against the dancer's own tempo and phase, and correct "
                         "it (twice, half the tempo, half a beat off) before placing the key poses"),
    "none": ("Off", "Use the music's beat grid as it is"),
}
#: The beat-grid corrections (``run.TEMPO_ADJUSTMENTS``), for the panel and the operator.
TEMPO_ITEMS = [("keep", "Keep", "Keep the tempo"), ("halve", "Halve", "Keep every other beat"),
               ("double", "Double", "Add a beat half-way between each pair")]
_BEAT_METHOD_TEXT = {
    "robust": ("Robust", "Compressed power, tempo prior and path choice (recommended)"),
    "paper": ("Paper", "The tracker exactly as printed in the paper (§2)"),
}


def _items(names, text):
    return [(n, *text.get(n, (n, n))) for n in names]


def parse_bands(text: str) -> tuple[tuple[float, float], ...]:
    """The Bands field -> bands in Hz (:func:`dance_keypose.core.bands.parse_bands`)."""
    try:
        return core_bands.parse_bands(text)
    except InvalidInputError as err:
        raise InvalidInputError(f"frequency bands: {err}") from None


def _jump_to_key_pose(self, context) -> None:
    if 0 <= self.key_pose_index < len(self.key_poses):
        context.scene.frame_set(self.key_poses[self.key_pose_index].frame)


class DanceKeyposeName(PropertyGroup):
    """One name of something the add-on wrote (marker, asset); markers also keep their frame."""

    name: StringProperty(name="Name")
    frame: IntProperty(name="Frame")


class DanceKeyposeKeyPose(PropertyGroup):
    """One detected key pose, as listed in the panel."""

    name: StringProperty(name="Name")
    frame: IntProperty(name="Frame", description="Scene frame of the key pose")
    segment_start: IntProperty(name="Segment start", description="First frame of the motion ending here")
    segment_end: IntProperty(name="Segment end", description="Last frame (inclusive) of the motion ending here")
    marker: StringProperty(name="Marker")
    asset: StringProperty(name="Pose asset")
    label: StringProperty(name="Label", description="The move's label: the segment this key pose ends "
                                                    "(mode Moves: the move it starts); alike segments share it")


def _role_annotations() -> dict:
    out = {}
    for role in ALL_ROLES:
        need = "required" if role in REQUIRED_ROLES else "centre of mass, optional"
        out[role] = StringProperty(name=role, default="",
                                   description=f"Bone for role '{role}' ({need}); empty = mapped automatically")
    return out


DanceKeyposeBones = type("DanceKeyposeBones", (PropertyGroup,), {
    "__doc__": "Bone mapping overrides, one per body role (empty = automatic).",
    "__annotations__": _role_annotations(),
})


class DanceKeyposeSettings(PropertyGroup):
    """Settings of a run (defaults from RunOptions/BeatParams/KeyPoseParams) and its results."""

    # --- what to analyse
    armature: StringProperty(name="Armature", default=_RUN.armature or "",
                             description="Armature of the dancer; empty = the active object")
    sound_strip: StringProperty(name="Sound strip", default=_RUN.sound_strip or "",
                                description="Sound strip with the music; empty = the only unmuted one")
    beat_source: EnumProperty(name="Beats from", items=_items(BEAT_SOURCES, _BEAT_SOURCE_TEXT),
                              default=_RUN.beat_source)
    beat_file: StringProperty(name="Beats file", subtype="FILE_PATH", default=_RUN.beat_file or "",
                              description="One time in seconds per line, `time position` per line (the "
                                          "beat/downbeat TSV of neural trackers: 1 = downbeat), or the JSON of "
                                          "`beats --json`; in the strip's audio time when there is a sound strip")
    beat_marker_glob: StringProperty(name="Marker pattern", default=_RUN.beat_marker_glob,
                                     description="Glob over marker names (e.g. beat*); our markers never count")
    bones: PointerProperty(type=DanceKeyposeBones, name="Bone mapping")
    use_frame_range: BoolProperty(name="Frame range", default=_RUN.frame_range is not None,
                                  description="Analyse only these frames instead of the whole take")
    frame_range_start: IntProperty(name="Start", default=(_RUN.frame_range or (1, 250))[0])
    frame_range_end: IntProperty(name="End", default=(_RUN.frame_range or (1, 250))[1])

    # --- beat tracker (BeatParams)
    window_s: FloatProperty(name="Window (s)", default=_BEAT.window_s, min=0.001, soft_max=0.2, precision=4,
                            description="Gaussian STFT window (seconds)")
    hop_s: FloatProperty(name="Hop (s)", default=_BEAT.hop_s, min=0.0005, soft_max=0.05, precision=4,
                         description="STFT hop (seconds)")
    bands: StringProperty(name="Bands (Hz)", default=core_bands.bands_text(_BEAT.bands_hz),
                          description="Frequency bands LO-HI in Hz, comma separated (e.g. 0-200,200-400); "
                                      "empty = one band over the whole spectrum (eq. 3)")
    tempo_min_bpm: FloatProperty(name="Tempo min (BPM)", default=_BEAT.tempo_min_bpm, min=1.0, max=1000.0)
    tempo_max_bpm: FloatProperty(name="Tempo max (BPM)", default=_BEAT.tempo_max_bpm, min=1.0, max=1000.0)
    use_tempo_hint: BoolProperty(name="Tempo hint", default=_BEAT.tempo_hint_bpm is not None,
                                 description="Prefer tempi near the hint")
    tempo_hint_bpm: FloatProperty(name="Hint (BPM)", min=1.0, max=1000.0,
                                  default=_BEAT.tempo_hint_bpm or TEMPO_HINT_SHOWN_BPM)
    search_fraction: FloatProperty(name="Search window", default=_BEAT.search_fraction, min=0.01, max=0.5,
                                   description="Half-width of the §2.4 search around the next beat "
                                               "(fraction of the beat interval)")
    beat_method: EnumProperty(name="Tracker", items=_items(BEAT_METHODS, _BEAT_METHOD_TEXT),
                              default=_BEAT.method)
    meter: IntProperty(name="Beats per bar", default=_BEAT.meter or 0, min=0, max=12,
                       description="Beats per bar, 2-12; 0 = from the music")
    beat_names: EnumProperty(name="Beat names", items=_items(BEAT_NAMES, _BEAT_NAMES_TEXT),
                             default=_RUN.beat_names, description="How the beat markers are named")
    beat_check: EnumProperty(name="Beat check", items=_items(BEAT_CHECKS, _BEAT_CHECK_TEXT),
                             default=_RUN.beat_check)

    # --- key poses (KeyPoseParams)
    mode: EnumProperty(name="Mode", items=_items(MODES, _MODE_TEXT), default=_KEY.mode)
    sigma_s: FloatProperty(name="Smoothing (s)", default=_KEY.sigma_s, min=0.0, soft_max=0.5, precision=3,
                           description="Gaussian smoothing of positions and speeds (seconds, §3.2.1)")
    min_speed_mps: FloatProperty(name="Min speed (m/s)", default=_KEY.min_speed_mps, min=0.0, soft_max=2.0,
                                 precision=3, description="A stop's speed minimum must be below this (m/s)")
    max_speed_mps: FloatProperty(name="Max speed (m/s)", default=_KEY.max_speed_mps, min=0.0, soft_max=5.0,
                                 precision=3, description="Speed maximum required between two stops (m/s)")
    foot_length_m: FloatProperty(name="Foot travel (m)", default=_KEY.foot_length_m, min=0.0, soft_max=1.0,
                                 precision=3, description="Distance a foot must move between rise and decay (m)")
    window_fraction: FloatProperty(name="Beat window", default=_KEY.window_fraction, min=0.01, max=0.5,
                                   description="Half-width of the window around each beat (fraction of the "
                                               "beat interval, §3.2.3)")
    thresholds: EnumProperty(name="Thresholds", default=_KEY.thresholds, items=(
        ("take", "From the take", "Each part's stop thresholds from its own speed peaks in this take"),
        ("absolute", "Absolute", "The min/max speed and foot travel below, in m/s and m (the paper's)")))
    cm_frame: EnumProperty(name="Centre of mass", default=_KEY.cm_frame, items=(
        ("path", "Along the path", "Relative to the dancer's slow drift across the floor: a travelling "
                                   "dancer's hold is a stop"),
        ("world", "World", "In world space, as the paper (§3.2.1)")))
    coincidence_window_s: FloatProperty(name="Coincidence (s)", default=_KEY.coincidence_window_s, min=0.001,
                                        soft_max=1.0, precision=3,
                                        description="Without music: stops of the parts must coincide "
                                                    "within this (seconds)")
    min_components: IntProperty(name="Min components", default=_KEY.min_components, min=1, max=len(COMPONENTS),
                           description="Moving components (left hand, right hand, feet) that must stop "
                                       "with the centre of mass (§3.2.3)")

    # --- output (RunOptions)
    write_clips: BoolProperty(name="Segments as clips", default=_RUN.write_clips,
                              description="Also add one NLA strip per segment, named with its label, on a new "
                                          "muted NLA track of the armature (the take's Action, no keys copied)")

    # --- correcting the beat grid by hand
    adjust_tempo: EnumProperty(name="Tempo", default="keep", items=TEMPO_ITEMS)
    adjust_keep_odd: BoolProperty(name="Odd beats", default=False,
                                  description="When halving, keep beats 2, 4, ... instead of 1, 3, ...")
    adjust_shift_ms: FloatProperty(name="Shift (ms)", default=0.0, soft_min=-500.0, soft_max=500.0,
                                   description="Move every beat by this many milliseconds")
    reuse_beats: BoolProperty(name="Reuse beats", default=True,
                              description="Detect Key Poses refines with the beats already detected (and "
                                          "adjusted) for the same source and settings, without reading "
                                          "the audio again")

    # --- results
    beats_json: StringProperty(name="Beats", description="Beat frames/audio times in full precision (JSON)")
    report_json: StringProperty(name="Report", description="The last run's report (JSON)")
    tempo_bpm: FloatProperty(name="Tempo (BPM)", default=0.0)
    n_beats: IntProperty(name="Beats", default=0)
    key_poses: CollectionProperty(type=DanceKeyposeKeyPose)
    key_pose_index: IntProperty(name="Key pose", default=0, update=_jump_to_key_pose,
                                description="Click a key pose to jump to its frame")
    owned_markers: CollectionProperty(type=DanceKeyposeName)
    owned_assets: CollectionProperty(type=DanceKeyposeName)
    analysis_object: StringProperty(name="Analysis object")
    analysis_action: StringProperty(name="Analysis action")
    clips_object: StringProperty(name="Clips object", description="Armature holding our clips' NLA track")
    clips_track: StringProperty(name="Clips track", description="Our muted NLA track of the segments as clips")
    label_counts: StringProperty(name="Label counts", description="How many segments carry each label (JSON)")


def _f(value: float) -> float:
    """A single-precision property back as the double the user meant (``0.05``, not ``0.0500000007``)."""
    return float(f"{value:.{_DIGITS}g}")


def to_run_options(s) -> RunOptions:
    """The :class:`RunOptions` the settings ``s`` (a ``DanceKeyposeSettings``) describe."""
    beat = BeatParams(
        window_s=_f(s.window_s), hop_s=_f(s.hop_s), bands_hz=parse_bands(s.bands),
        tempo_min_bpm=_f(s.tempo_min_bpm), tempo_max_bpm=_f(s.tempo_max_bpm),
        tempo_hint_bpm=_f(s.tempo_hint_bpm) if s.use_tempo_hint else None,
        search_fraction=_f(s.search_fraction), method=s.beat_method,
        meter=s.meter or None)
    keypose = KeyPoseParams(
        mode=s.mode, sigma_s=_f(s.sigma_s), min_speed_mps=_f(s.min_speed_mps), max_speed_mps=_f(s.max_speed_mps),
        foot_length_m=_f(s.foot_length_m), window_fraction=_f(s.window_fraction),
        thresholds=s.thresholds, cm_frame=s.cm_frame, coincidence_window_s=_f(s.coincidence_window_s),
        min_components=int(s.min_components))
    bones = tuple((role, getattr(s.bones, role).strip()) for role in ALL_ROLES if getattr(s.bones, role).strip())
    return RunOptions(
        armature=s.armature or None, sound_strip=s.sound_strip or None, beat_source=s.beat_source,
        beat_file=s.beat_file or None, beat_marker_glob=s.beat_marker_glob, bones=bones,
        frame_range=(int(s.frame_range_start), int(s.frame_range_end)) if s.use_frame_range else None,
        beat=beat, keypose=keypose, beat_names=s.beat_names, beat_check=s.beat_check,
        write_clips=bool(s.write_clips))


CLASSES = (DanceKeyposeName, DanceKeyposeKeyPose, DanceKeyposeBones, DanceKeyposeSettings)


def register() -> None:
    """Register the property groups and ``Scene.dance_keypose`` (idempotent)."""
    for cls in CLASSES:
        if not getattr(cls, "is_registered", False):
            bpy.utils.register_class(cls)
    if not hasattr(bpy.types.Scene, "dance_keypose"):
        bpy.types.Scene.dance_keypose = PointerProperty(type=DanceKeyposeSettings, name="Dance Key Poses")


def unregister() -> None:
    if hasattr(bpy.types.Scene, "dance_keypose"):
        del bpy.types.Scene.dance_keypose
    for cls in reversed(CLASSES):
        if getattr(cls, "is_registered", False):
            bpy.utils.unregister_class(cls)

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

import contextlib

import bpy
from bpy.props import (
    BoolProperty,
    CollectionProperty,
    EnumProperty,
    FloatProperty,
    IntProperty,
    PointerProperty,
    StringProperty,
)
from bpy.types import PropertyGroup

from ..core import bands as core_bands
from ..core.errors import InvalidInputError
from ..core.params import (
    ALL_ROLES,
    BEAT_METHODS,
    CM_FRAMES,
    METER_LIMITS,
    MODES,
    REQUIRED_ROLES,
    TEMPO_LIMITS_BPM,
    THRESHOLDS,
    BeatParams,
    KeyPoseParams,
)
from ..run_options import BEAT_CHECKS, BEAT_NAMES, BEAT_SOURCES, RunOptions
from .file_fields import absolute_path
from .grid_properties import DanceKeyposeGrid

# Registration imports only pure-Python modules (core.params, core.bands, run_options): numpy/scipy and the
# analysis are imported when an operator first runs (tests/ui/test_startup.py times it).
_RUN = RunOptions()
_BEAT = BeatParams()
_KEY = KeyPoseParams()
#: Tempo hint shown when the hint is switched on (the default is no hint).
TEMPO_HINT_SHOWN_BPM = 120.0
#: Moving components a stop may need (left hand, right hand, feet: ``core.candidates.COMPONENTS``; a test
#: checks the two agree without importing the analysis here).
N_COMPONENTS = 3
#: Digits kept when a (single precision) property is read back as a double.
_DIGITS = 7

_BEAT_SOURCE_TEXT = {
    "audio": ("Audio", "Track the beats in the sound strip's music"),
    "markers": ("Markers", "Use your own timeline markers (matching the name pattern) as the beats"),
    "file": ("File", "Read beats from a file: one time (s) per line, the `time position` TSV of beat/downbeat "
                     "trackers, or the JSON of `beats --json`"),
}
_MODE_TEXT = {
    "paper": ("Full Method", "Key poses where hands, feet and the centre of mass stop on a beat of the music "
                             "(recommended)"),
    "speed_only": ("Speed Only", "Hands and feet only: no music, no centre of mass"),
    "no_cm": ("No Centre of Mass", "Hands, feet and the music, without the centre of mass"),
    "no_music": ("No Music", "Hands, feet and centre of mass, without the music"),
    "moves": ("Moves", "Dances that never stop: cut into moves at the beats where the movement changes "
                       "(and at bar lines when the beats per bar are known)"),
}
_BEAT_NAMES_TEXT = {
    "count": ("Count", "Bar and beat: dkp 12.1 on the downbeat of bar 12, dkp 12.2 and so on; [n] marks the "
                       "start of the n-th 8-count phrase"),
    "downbeats": ("Downbeats", "Only the downbeats are named (dkp 12.1); the other beats' markers are unnamed"),
    "plain": ("Plain", "dkp_beat_001, dkp_beat_002 and so on (no counts)"),
}
_BEAT_CHECK_TEXT = {
    "motion": ("Dancer", "Check the music's beat grid against the dancer's own tempo and phase, and correct "
                         "it (twice, half the tempo, half a beat off) before placing the key poses"),
    "none": ("Off", "Use the music's beat grid as it is"),
}
#: The beat-grid corrections (``run.TEMPO_ADJUSTMENTS``), for the Adjust Beats operator.
TEMPO_ITEMS = [("keep", "Keep", "Keep the tempo"), ("halve", "Halve", "Keep every other beat"),
               ("double", "Double", "Add a beat half-way between each pair")]
_BEAT_METHOD_TEXT = {
    "robust": ("Robust", "Compressed power, tempo prior and path choice (recommended)"),
    "paper": ("As Published", "The tracker exactly as the 2004 paper prints it"),
}
_THRESHOLDS_TEXT = {
    "take": ("From the Take", "Each part's stop thresholds from its own speed peaks in this take"),
    "absolute": ("Absolute", "The Min Speed, Max Speed and Foot Travel below, in m/s and m"),
}
_CM_FRAME_TEXT = {
    "path": ("Along the Path", "Relative to the dancer's slow drift across the floor: a travelling dancer's "
                               "hold is a stop"),
    "world": ("World", "In world space: a dancer who travels while holding a pose does not stop"),
}
#: Beats per bar: from the music (0), or forced (METER_LIMITS).
METER_ITEMS = [("0", "From the Music", "Find the beats per bar in the music")] + [
    (str(n), str(n), f"{n} beats in every bar") for n in range(METER_LIMITS[0], METER_LIMITS[1] + 1)]


def _items(names, text):
    return [(n, *text.get(n, (n, n))) for n in names]


def parse_bands(text: str) -> tuple[tuple[float, float], ...]:
    """The Bands field -> bands in Hz (:func:`dance_keypose.core.bands.parse_bands`)."""
    try:
        return core_bands.parse_bands(text)
    except InvalidInputError as err:
        raise InvalidInputError(f"Bands (Hz): {err}") from None


def _jump_to_key_pose(self, context) -> None:
    if 0 <= self.key_pose_index < len(self.key_poses):
        context.scene.frame_set(self.key_poses[self.key_pose_index].frame)


def is_armature(self, obj) -> bool:
    """The Armature field's search offers armature objects only."""
    return obj.type == "ARMATURE"


def _frame_range_from_scene(self, context) -> None:
    """Switching Frame Range on fills in the take's frames (else the scene's) while the range is untouched."""
    if not self.use_frame_range or (self.frame_range_start, self.frame_range_end) != _UNTOUCHED_RANGE:
        return
    scene = context.scene
    first, last = int(scene.frame_start), int(scene.frame_end)
    arm = self.armature
    if arm is not None and arm.animation_data is not None:
        from . import read

        try:
            first, last = (int(v) for v in read.take_frame_range(arm, scene=scene))
        except Exception:  # noqa: BLE001 - no readable take yet: the scene's range is a fine start
            pass
    self.frame_range_start, self.frame_range_end = first, last


#: The Frame Range fields before anyone touched them (filled in from the take when switched on).
_UNTOUCHED_RANGE = _RUN.frame_range or (1, 250)


class DanceKeyposeName(PropertyGroup):
    """One name of something the add-on wrote (marker, asset); markers also keep their frame."""

    name: StringProperty(name="Name", description="Name of the marker or pose asset")
    frame: IntProperty(name="Frame", description="Frame of the marker")


class DanceKeyposeKeyPose(PropertyGroup):
    """One detected key pose, as listed in the panel."""

    name: StringProperty(name="Name", description="The key pose's asset name")
    frame: IntProperty(name="Frame", description="Scene frame of the key pose")
    segment_start: IntProperty(name="Segment Start", description="First frame of the motion ending here")
    segment_end: IntProperty(name="Segment End", description="Last frame (inclusive) of the motion ending here")
    marker: StringProperty(name="Marker", description="The key pose's timeline marker")
    asset: StringProperty(name="Pose Asset", description="The key pose's pose asset (an Action)")
    label: StringProperty(name="Label", description="The move's label: the segment this key pose ends "
                                                    "(mode Moves: the move it starts); alike segments share it")


def _role_annotations() -> dict:
    from .bones import ROLE_HELP, ROLE_NAMES

    out = {}
    for role in ALL_ROLES:
        need = "required" if role in REQUIRED_ROLES else "optional, refines the centre of mass"
        help_text = ROLE_HELP[role][:1].upper() + ROLE_HELP[role][1:]
        out[role] = StringProperty(name=ROLE_NAMES[role], default="",
                                   description=f"{help_text} ({need}); empty = mapped automatically")
    return out


DanceKeyposeBones = type("DanceKeyposeBones", (PropertyGroup,), {
    "__doc__": "Bone mapping overrides, one per body role (empty = automatic).",
    "__annotations__": _role_annotations(),
})


class DanceKeyposeSettings(PropertyGroup):
    """Settings of a run (defaults from RunOptions/BeatParams/KeyPoseParams) and its results."""

    # --- what to analyse
    armature: PointerProperty(type=bpy.types.Object, name="Armature", poll=is_armature,
                              description="Armature of the dancer; empty = the active object")
    sound_strip: StringProperty(name="Sound Strip", default=_RUN.sound_strip or "",
                                description="Sound strip with the music; empty = the only unmuted one")
    sound_scene: PointerProperty(type=bpy.types.Scene, name="Music Scene",
                                 description="Scene whose sequencer holds the music; empty = the armature's scene, "
                                             "else the Sequencer Scene")
    beat_source: EnumProperty(name="Beats From", items=_items(BEAT_SOURCES, _BEAT_SOURCE_TEXT),
                              default=_RUN.beat_source, description="Where the beats come from")
    beat_file: StringProperty(name="Beats File", subtype="FILE_PATH", default=_RUN.beat_file or "",
                              options={"PATH_SUPPORTS_BLEND_RELATIVE"},
                              description="One time in seconds per line, `time position` per line (the "
                                          "beat/downbeat TSV of neural trackers: 1 = downbeat), or the JSON of "
                                          "`beats --json`; in the strip's audio time when there is a sound strip")
    beat_marker_glob: StringProperty(name="Marker Pattern", default=_RUN.beat_marker_glob,
                                     description="Pattern over marker names (e.g. beat*); our own markers never "
                                                 "count")
    bones: PointerProperty(type=DanceKeyposeBones, name="Bone Mapping", description="Bone of each body role")
    use_frame_range: BoolProperty(name="Frame Range", default=_RUN.frame_range is not None,
                                  update=_frame_range_from_scene,
                                  description="Analyse only these frames instead of the whole take")
    frame_range_start: IntProperty(name="Start", default=_UNTOUCHED_RANGE[0],
                                   description="First frame analysed (inside the take)")
    frame_range_end: IntProperty(name="End", default=_UNTOUCHED_RANGE[1],
                                 description="Last frame analysed (inclusive, inside the take)")

    # --- beat tracker (BeatParams)
    window_s: FloatProperty(name="Window (s)", default=_BEAT.window_s, min=0.001, soft_max=0.2, precision=4,
                            description="Length of the sound analysed at once when looking for note onsets")
    hop_s: FloatProperty(name="Hop (s)", default=_BEAT.hop_s, min=0.0005, soft_max=0.05, precision=4,
                         description="Time between two looks at the sound (shorter than the Window)")
    bands: StringProperty(name="Bands (Hz)", default=core_bands.bands_text(_BEAT.bands_hz),
                          description="Frequency bands LO-HI in Hz, comma separated (e.g. 0-200,200-400); "
                                      "empty = one band over the whole spectrum")
    tempo_min_bpm: FloatProperty(name="Tempo Min (BPM)", default=_BEAT.tempo_min_bpm, min=TEMPO_LIMITS_BPM[0],
                                 max=TEMPO_LIMITS_BPM[1], description="Slowest tempo the tracker considers")
    tempo_max_bpm: FloatProperty(name="Tempo Max (BPM)", default=_BEAT.tempo_max_bpm, min=TEMPO_LIMITS_BPM[0],
                                 max=TEMPO_LIMITS_BPM[1], description="Fastest tempo the tracker considers")
    use_tempo_hint: BoolProperty(name="Tempo Hint", default=_BEAT.tempo_hint_bpm is not None,
                                 description="Prefer tempi near the hint")
    tempo_hint_bpm: FloatProperty(name="Hint (BPM)", min=TEMPO_LIMITS_BPM[0], max=TEMPO_LIMITS_BPM[1],
                                  default=_BEAT.tempo_hint_bpm or TEMPO_HINT_SHOWN_BPM,
                                  description="The tempo you hear, in beats per minute")
    search_fraction: FloatProperty(name="Search Window", default=_BEAT.search_fraction, min=0.01, max=0.5,
                                   description="How far from the expected time the next beat is looked for "
                                               "(fraction of the beat interval)")
    beat_method: EnumProperty(name="Tracker", items=_items(BEAT_METHODS, _BEAT_METHOD_TEXT),
                              default=_BEAT.method, description="How the beats are tracked in the music")
    meter: EnumProperty(name="Beats per Bar", items=METER_ITEMS, default=str(_BEAT.meter or 0),
                        description="Beats in a bar: found in the music, or the number you give")
    beat_names: EnumProperty(name="Beat Names", items=_items(BEAT_NAMES, _BEAT_NAMES_TEXT),
                             default=_RUN.beat_names, description="How the beat markers are named")
    beat_check: EnumProperty(name="Beat Check", items=_items(BEAT_CHECKS, _BEAT_CHECK_TEXT),
                             default=_RUN.beat_check,
                             description="Whether the dancer's own rhythm checks the music's beat grid")

    # --- key poses (KeyPoseParams)
    mode: EnumProperty(name="Mode", items=_items(MODES, _MODE_TEXT), default=_KEY.mode,
                       description="What makes a key pose")
    sigma_s: FloatProperty(name="Smoothing (s)", default=_KEY.sigma_s, min=0.0, soft_max=0.5, precision=3,
                           description="Smoothing of the joints' positions and speeds, in seconds")
    min_speed_mps: FloatProperty(name="Min Speed (m/s)", default=_KEY.min_speed_mps, min=0.0, soft_max=2.0,
                                 precision=3, description="A stop's slowest speed must be below this (m/s)")
    max_speed_mps: FloatProperty(name="Max Speed (m/s)", default=_KEY.max_speed_mps, min=0.0, soft_max=5.0,
                                 precision=3, description="Speed a part must reach between two stops (m/s)")
    foot_length_m: FloatProperty(name="Foot Travel (m)", default=_KEY.foot_length_m, min=0.0, soft_max=1.0,
                                 precision=3, description="Distance a foot must move between two stops (m)")
    window_fraction: FloatProperty(name="Beat Window", default=_KEY.window_fraction, min=0.01, max=0.5,
                                   description="How far from a beat a stop may be (fraction of the beat "
                                               "interval)")
    thresholds: EnumProperty(name="Thresholds", default=_KEY.thresholds, items=_items(THRESHOLDS, _THRESHOLDS_TEXT),
                             description="Where the speeds that make a stop come from")
    cm_frame: EnumProperty(name="Centre of Mass", default=_KEY.cm_frame, items=_items(CM_FRAMES, _CM_FRAME_TEXT),
                           description="What the centre of mass's speed is measured against")
    coincidence_window_s: FloatProperty(name="Coincidence (s)", default=_KEY.coincidence_window_s, min=0.001,
                                        soft_max=1.0, precision=3,
                                        description="Without music: stops of the parts must coincide "
                                                    "within this (seconds)")
    min_components: IntProperty(name="Min Components", default=_KEY.min_components, min=1, max=N_COMPONENTS,
                                description="How many of left hand, right hand and feet must stop with the "
                                            "centre of mass")

    # --- output (RunOptions)
    write_clips: BoolProperty(name="Segments as Clips", default=_RUN.write_clips,
                              description="Also add one NLA strip per segment, named with its label, on a new "
                                          "muted NLA track of the armature (the take's Action, no keys copied)")
    vocabulary: StringProperty(name="Move Vocabulary", subtype="FILE_PATH", default=_RUN.vocabulary or "",
                               options={"PATH_SUPPORTS_BLEND_RELATIVE"},
                               description="A JSON file shared by takes: the moves are named after its figures, "
                                           "and figures it lacks are added to it (made when absent); empty = "
                                           "this take's own labels")

    # --- correcting the beat grid by hand (the one-shot buttons carry their own argument)
    reuse_beats: BoolProperty(name="Reuse Beats", default=True,
                              description="Detect Key Poses refines with the beats already detected (and "
                                          "adjusted) for the same source and settings, without reading "
                                          "the audio again")

    # --- results
    beats_json: StringProperty(name="Beats", description="Beat frames/audio times in full precision (JSON)")
    report_json: StringProperty(name="Report", description="The last run's report (JSON)")
    tempo_bpm: FloatProperty(name="Tempo (BPM)", default=0.0, description="Tempo of the last run's beats")
    n_beats: IntProperty(name="Beats", default=0, description="How many beats the last run marked")
    key_poses: CollectionProperty(type=DanceKeyposeKeyPose, name="Key Poses",
                                  description="The last run's key poses")
    key_pose_index: IntProperty(name="Key Pose", default=0, update=_jump_to_key_pose,
                                description="Click a key pose to jump to its frame")
    owned_markers: CollectionProperty(type=DanceKeyposeName, name="Our Markers",
                                      description="Markers the last run wrote")
    owned_assets: CollectionProperty(type=DanceKeyposeName, name="Our Assets",
                                     description="Pose assets the last run wrote")
    analysis_object: StringProperty(name="Analysis Object", description="Empty holding the analysis curves")
    analysis_action: StringProperty(name="Analysis Action", description="Action of the analysis curves")
    clips_object: StringProperty(name="Clips Object", description="Armature holding our clips' NLA track")
    clips_track: StringProperty(name="Clips Track", description="Our muted NLA track of the segments as clips")
    label_counts: StringProperty(name="Label Counts", description="How many segments carry each label (JSON)")
    music_at: StringProperty(name="Music Position", description="Where the last run's music played: its strip and "
                                                                "the frame of its first sample (JSON)")
    grids: CollectionProperty(type=DanceKeyposeGrid, name="Grids", description="The grid the last key-pose run "
                              "chose (first) and its alternatives")
    grid_index: IntProperty(name="Grid in Use", default=0, min=-1, description="Which of the grids the results "
                            "are on; -1 = the beats were adjusted by hand")


def _f(value: float) -> float:
    """A single-precision property back as the double the user meant (``0.05``, not ``0.0500000007``)."""
    return float(f"{value:.{_DIGITS}g}")


def to_run_options(s, *, vocabulary: bool = True) -> RunOptions:
    """The :class:`RunOptions` the settings ``s`` (a ``DanceKeyposeSettings``) describe (``vocabulary=False``:
    without the Move Vocabulary, for a run that has no moves to name: its path is then not checked)."""
    beat = BeatParams(
        window_s=_f(s.window_s), hop_s=_f(s.hop_s), bands_hz=parse_bands(s.bands),
        tempo_min_bpm=_f(s.tempo_min_bpm), tempo_max_bpm=_f(s.tempo_max_bpm),
        tempo_hint_bpm=_f(s.tempo_hint_bpm) if s.use_tempo_hint else None,
        search_fraction=_f(s.search_fraction), method=s.beat_method,
        meter=int(s.meter) or None)
    keypose = KeyPoseParams(
        mode=s.mode, sigma_s=_f(s.sigma_s), min_speed_mps=_f(s.min_speed_mps), max_speed_mps=_f(s.max_speed_mps),
        foot_length_m=_f(s.foot_length_m), window_fraction=_f(s.window_fraction),
        thresholds=s.thresholds, cm_frame=s.cm_frame, coincidence_window_s=_f(s.coincidence_window_s),
        min_components=int(s.min_components))
    bones = tuple((role, getattr(s.bones, role).strip()) for role in ALL_ROLES if getattr(s.bones, role).strip())
    return RunOptions(
        armature=s.armature.name if s.armature is not None else None, sound_strip=s.sound_strip or None,
        beat_source=s.beat_source,
        beat_file=(absolute_path(s.beat_file, s.bl_rna.properties["beat_file"].name) if s.beat_source == "file"
                   else s.beat_file or None), beat_marker_glob=s.beat_marker_glob, bones=bones,
        frame_range=(int(s.frame_range_start), int(s.frame_range_end)) if s.use_frame_range else None,
        beat=beat, keypose=keypose, beat_names=s.beat_names, beat_check=s.beat_check,
        write_clips=bool(s.write_clips),
        vocabulary=absolute_path(s.vocabulary, s.bl_rna.properties["vocabulary"].name) if vocabulary else None)


CLASSES = (DanceKeyposeName, DanceKeyposeKeyPose, DanceKeyposeBones, DanceKeyposeGrid, DanceKeyposeSettings)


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


@contextlib.contextmanager
def properties_registered():
    """``Scene.dance_keypose`` (and the catalog save handler) for a script, a test or the command line that
    calls ``dance_keypose.blender.run`` without the add-on enabled; removed again on exit.

    The property group is where a run keeps its results in the .blend (the adapter's storage), so it lives
    in the adapter. A no-op when the add-on (or an outer ``with``) registered it already. The bpy module of
    Blender 4.5 can hang at exit with our properties left registered, hence the explicit scope::

        with properties_registered():
            result = run.detect_key_poses_in_scene(bpy.context.scene, RunOptions())
    """
    from . import write

    if hasattr(bpy.types.Scene, "dance_keypose"):
        yield
        return
    register()
    write.ensure_save_handler()
    try:
        yield
    finally:
        write.remove_save_handler()
        unregister()

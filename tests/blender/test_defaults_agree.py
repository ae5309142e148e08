"""One source of defaults: every RunOptions/BeatParams/KeyPoseParams field has a panel property whose
default is the dataclass's, and the untouched panel gives back exactly ``RunOptions()``."""

from __future__ import annotations

import dataclasses

import bpy
import numpy as np
import pytest

from dance_keypose.core.params import MODES, BeatParams, KeyPoseParams
from dance_keypose.run_options import BEAT_CHECKS, BEAT_NAMES, BEAT_SOURCES, RunOptions

#: dataclass field -> (property on Scene.dance_keypose, how the property stores the default)
RUN_FIELDS = {
    "armature": (None, None),  # a pointer to an armature object (no default: empty = the active object), below
    "sound_strip": ("sound_strip", lambda v: v or ""),
    "beat_source": ("beat_source", lambda v: v),
    "beat_file": ("beat_file", lambda v: v or ""),
    "beat_marker_glob": ("beat_marker_glob", lambda v: v),
    "frame_range": ("use_frame_range", lambda v: v is not None),
    "bones": (None, None),  # one property per role, checked below
    "beat": (None, None),  # BeatParams, below
    "keypose": (None, None),  # KeyPoseParams, below
    "write_clips": ("write_clips", lambda v: v),
    "beat_names": ("beat_names", lambda v: v),
    "beat_check": ("beat_check", lambda v: v),
    "first_downbeat": (None, None),  # command line only: the panel marks a downbeat with Adjust Beats' Downbeat Here
    "vocabulary": ("vocabulary", lambda v: v or ""),
}
BEAT_FIELDS = {
    "window_s": ("window_s", lambda v: v),
    "hop_s": ("hop_s", lambda v: v),
    "bands_hz": ("bands", lambda v: ",".join(f"{lo:g}-{hi:g}" for lo, hi in v)),
    "tempo_min_bpm": ("tempo_min_bpm", lambda v: v),
    "tempo_max_bpm": ("tempo_max_bpm", lambda v: v),
    "tempo_hint_bpm": ("use_tempo_hint", lambda v: v is not None),
    "search_fraction": ("search_fraction", lambda v: v),
    "method": ("beat_method", lambda v: v),
    "meter": ("meter", lambda v: str(v or 0)),  # an enum: "0" = from the music, "2" .. "12"
}
KEY_FIELDS = {f.name: (f.name, lambda v: v) for f in dataclasses.fields(KeyPoseParams)}


@pytest.fixture(scope="module")
def rna():
    from dance_keypose.blender import properties

    properties.register()
    yield properties.DanceKeyposeSettings.bl_rna.properties
    properties.unregister()


@pytest.mark.parametrize("cls, table", [(RunOptions, RUN_FIELDS), (BeatParams, BEAT_FIELDS),
                                        (KeyPoseParams, KEY_FIELDS)], ids=["RunOptions", "BeatParams",
                                                                           "KeyPoseParams"])
def test_every_field_has_a_property_with_its_default(cls, table, rna):
    defaults = cls()
    assert set(table) == {f.name for f in dataclasses.fields(cls)}, "a new field needs a panel property"
    for name, (prop, stored) in table.items():
        if prop is None:
            continue
        want = stored(getattr(defaults, name))
        got = rna[prop].default
        if isinstance(want, float):
            assert got == pytest.approx(want, rel=1e-6), name
        else:
            assert got == want, name


def test_the_armature_field_offers_armatures_only(rna, fresh_blend):
    from dance_keypose.blender.properties import is_armature, to_run_options

    prop = rna["armature"]
    assert prop.type == "POINTER" and prop.fixed_type.identifier == "Object"
    s = fresh_blend.dance_keypose
    assert s.armature is None and to_run_options(s).armature is None
    arm = bpy.data.objects.new("Dancer", bpy.data.armatures.new("Dancer"))
    fresh_blend.collection.objects.link(arm)
    s.armature = arm
    assert to_run_options(s).armature == "Dancer"
    assert is_armature(s, arm) and not is_armature(s, fresh_blend.camera)  # the field's search: armatures only
    arm.name = "Renamed"
    assert to_run_options(s).armature == "Renamed"  # a pointer follows a rename, a name would not


def test_the_tempo_and_meter_fields_hold_only_what_the_run_accepts(rna):
    from dance_keypose.blender.properties import N_COMPONENTS
    from dance_keypose.core.candidates import COMPONENTS
    from dance_keypose.core.params import METER_LIMITS, TEMPO_LIMITS_BPM

    for name in ("tempo_min_bpm", "tempo_max_bpm", "tempo_hint_bpm"):
        assert (rna[name].hard_min, rna[name].hard_max) == pytest.approx(TEMPO_LIMITS_BPM), name
    meters = [i.identifier for i in rna["meter"].enum_items]
    assert meters == ["0"] + [str(n) for n in range(METER_LIMITS[0], METER_LIMITS[1] + 1)]  # no "1"
    assert rna["min_components"].hard_max == N_COMPONENTS == len(COMPONENTS)


def test_enums_list_the_same_choices(rna):
    assert [i.identifier for i in rna["mode"].enum_items] == list(MODES)
    assert [i.identifier for i in rna["beat_source"].enum_items] == list(BEAT_SOURCES)
    assert [i.identifier for i in rna["beat_names"].enum_items] == list(BEAT_NAMES)
    assert [i.identifier for i in rna["beat_check"].enum_items] == list(BEAT_CHECKS)
    from dance_keypose.core.beats import METHODS

    assert {i.identifier for i in rna["beat_method"].enum_items} == set(METHODS)


def test_bone_overrides_cover_every_role_and_default_to_automatic(rna):
    from dance_keypose.blender import properties
    from dance_keypose.core.body import ALL_ROLES

    props = properties.DanceKeyposeBones.bl_rna.properties
    assert {r for r in ALL_ROLES} <= set(props.keys())
    assert all(props[r].default == "" for r in ALL_ROLES)
    assert RunOptions().bones == ()


def test_untouched_panel_gives_back_the_default_options(rna, fresh_blend):
    from dance_keypose.blender.properties import to_run_options

    assert to_run_options(fresh_blend.dance_keypose) == RunOptions()


def test_edited_panel_values_come_back_as_typed(rna, fresh_blend):
    from dance_keypose.blender.properties import to_run_options

    s = fresh_blend.dance_keypose
    s.min_speed_mps, s.sigma_s, s.bands, s.use_tempo_hint, s.tempo_hint_bpm = 0.3, 0.07, "0-200,200-8000", True, 96.5
    s.use_frame_range, s.frame_range_start, s.frame_range_end = True, 10, 90
    s.bones.hand_l = "Wrist.L"
    options = to_run_options(s)
    assert options.keypose.min_speed_mps == 0.3 and options.keypose.sigma_s == 0.07  # not float32 noise
    assert options.beat.bands_hz == ((0.0, 200.0), (200.0, 8000.0)) and options.beat.tempo_hint_bpm == 96.5
    assert options.frame_range == (10, 90) and options.bones == (("hand_l", "Wrist.L"),)
    assert np.float32(s.min_speed_mps) == np.float32(0.3)


def test_a_relative_beats_file_is_read_beside_the_saved_blend(rna, fresh_blend, tmp_path):
    from dance_keypose.blender.properties import to_run_options
    from dance_keypose.core.errors import InvalidInputError

    s = fresh_blend.dance_keypose
    s.beat_source, s.beat_file = "file", "//beats.txt"
    assert not bpy.data.filepath
    with pytest.raises(InvalidInputError, match=r"Beats File //beats\.txt is relative to the \.blend file"):
        to_run_options(s)  # nothing to be relative to: refused before the run
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "take.blend"))
    s = bpy.context.scene.dance_keypose
    assert to_run_options(s).beat_file == str(tmp_path / "beats.txt")
    s.beat_source = "audio"
    assert to_run_options(s).beat_file == "//beats.txt"  # not read: kept as typed


def test_the_beat_grid_corrections_are_the_runs():
    import dance_keypose
    from dance_keypose.blender import properties
    from dance_keypose.blender.run import TEMPO_ADJUSTMENTS

    had_properties = hasattr(bpy.types.Scene, "dance_keypose")  # the module's fixture
    dance_keypose.register()
    try:
        settings = bpy.types.Scene.bl_rna.properties["dance_keypose"].fixed_type.properties
        assert "adjust_tempo" not in settings and "adjust_shift_ms" not in settings  # one-shot, not sticky
        operator = bpy.ops.dance_keypose.adjust_beats.get_rna_type().properties["tempo"]
        assert [i.identifier for i in operator.enum_items] == list(TEMPO_ADJUSTMENTS)
    finally:
        dance_keypose.unregister()
        if had_properties:
            properties.register()


def test_the_command_line_reaches_mode_moves_and_the_clips():
    """``--mode moves`` (choices from MODES, as the panel's enum) and ``--write-clips`` reach RunOptions;
    without them the CLI's default is the dataclass's (and so the panel's, checked above)."""
    import argparse

    from dance_keypose.cli import detect, jobs

    parser = detect.add_parser(argparse.ArgumentParser().add_subparsers())
    options = jobs.options_from_args(parser.parse_args(["t.blend", "--mode", "moves", "--write-clips"]))
    assert options.keypose.mode == "moves" and options.write_clips is True
    default = jobs.options_from_args(parser.parse_args(["t.blend"])).write_clips
    assert default is RunOptions().write_clips is False and "moves" in MODES

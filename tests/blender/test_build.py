"""Building scenes: BVH unit detection and import, sound strip placement, the synthetic dancer scene."""

from __future__ import annotations

import bpy
import numpy as np
import pytest
import soundfile as sf

from dance_keypose.blender import bones, build, read, timing
from dance_keypose.core import bvh
from dance_keypose.core.errors import InvalidInputError, SceneError
from tests.conftest import shared_data

#: Written BVH values have 5-6 decimals: positions agree with the synthetic FK this well (metres).
SYNTH_AGREE_M = 2e-4


def _bvh(scale: float, *, along_x: bool = False) -> str:
    """A 1.75 m stick figure (hips 0.95 m up), in units of ``scale`` metres, y up, 2 frames."""
    def off(x, y, z):
        if along_x:  # rest pose with every bone along x (as in the Bandai Namco files)
            x, y = y, x
        return f"OFFSET {x / scale:.6f} {y / scale:.6f} {z / scale:.6f}"
    text = f"""HIERARCHY
ROOT Hips
{{
  {off(0, 0.95, 0)}
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {{
    {off(0, 0.3, 0)}
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Head
    {{
      {off(0, 0.3, 0)}
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {{
        {off(0, 0.2, 0)}
      }}
    }}
  }}
  JOINT LeftUpLeg
  {{
    {off(0.1, 0, 0)}
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT LeftLeg
    {{
      {off(0, -0.45, 0)}
      CHANNELS 3 Zrotation Xrotation Yrotation
      JOINT LeftFoot
      {{
        {off(0, -0.45, 0)}
        CHANNELS 3 Zrotation Xrotation Yrotation
        End Site
        {{
          {off(0, -0.05, 0.1)}
        }}
      }}
    }}
  }}
}}
MOTION
Frames: 2
Frame Time: 0.04
"""
    zero = " ".join(["0"] * 21)  # 6 root channels + 5 joints x 3
    return text + f"0 {0.95 / scale:.6f} 0 " + " ".join(["0"] * 18) + "\n" + zero + "\n"


@pytest.mark.parametrize("unit, scale", [("m", 1.0), ("cm", 0.01), ("mm", 0.001), ("inch", 0.0254)])
@pytest.mark.parametrize("along_x", [False, True])
def test_detect_bvh_scale(unit, scale, along_x):
    text = _bvh(scale, along_x=along_x)
    assert bvh.detect_bvh_scale(text) == bvh.BVH_UNITS_M[unit]
    assert bvh.bvh_skeleton_span(text) * scale == pytest.approx(0.2 + 0.6 + 0.1 + 0.9 + np.hypot(0.05, 0.1),
                                                                  rel=1e-4)


def test_detect_bvh_scale_other_units_scale_to_a_human_span():
    cmu = 0.0254 / 0.45  # CMU (cgspeed) files: 1 unit = 1/0.45 inch
    text = _bvh(cmu)
    span_m = bvh.bvh_skeleton_span(text) * bvh.detect_bvh_scale(text)
    assert span_m == pytest.approx(bvh.HUMAN_HEIGHT_M)


def test_detect_bvh_scale_rejects_non_bvh():
    with pytest.raises(InvalidInputError, match="not a BVH"):
        bvh.detect_bvh_scale("hello")


def test_real_bvh_imports_in_metres(fresh_blend):
    path = shared_data("mocap", "dataset-1_dance-short_normal_001.bvh")
    assert bvh.detect_bvh_scale(path.read_text()) == 0.01
    rig = build.import_bvh(path)
    assert rig.type == "ARMATURE" and bpy.context.view_layer.objects.active == rig
    assert timing.fps_eff(fresh_blend) == pytest.approx(30.0, rel=1e-4)
    assert read.take_frame_range(rig) == (1, 1901)
    mapping = bones.map_bones(rig)
    assert mapping["hand_l"] == "Hand_L" and mapping["waist"] == "Hips" and mapping["hip_r"] == "UpperLeg_R"
    take = read.read_take(fresh_blend, rig, {"head": "Head", "foot_l": "Foot_L"}, frame_range=(1, 1))
    assert 1.2 < take.positions["head"][0, 2] - take.positions["foot_l"][0, 2] < 2.0


def test_import_bvh_honours_scale_and_unit_scale(fresh_blend, tmp_path):
    path = tmp_path / "stick.bvh"
    path.write_text(_bvh(0.01))
    fresh_blend.unit_settings.scale_length = 0.5  # 1 Blender unit = 0.5 m
    rig = build.import_bvh(path)
    take = read.read_take(fresh_blend, rig, {"head": "Head", "waist": "Hips"}, frame_range=(1, 1))
    assert take.positions["head"][0, 2] - take.positions["waist"][0, 2] == pytest.approx(0.6, abs=1e-5)
    rig2 = build.import_bvh(path, scale=0.02)  # told: the file is in units of 2 cm
    take2 = read.read_take(fresh_blend, rig2, {"head": "Head", "waist": "Hips"}, frame_range=(1, 1))
    assert take2.positions["head"][0, 2] - take2.positions["waist"][0, 2] == pytest.approx(1.2, abs=1e-5)
    with pytest.raises(InvalidInputError, match="scale must be > 0"):
        build.import_bvh(path, scale=0.0)
    with pytest.raises(InvalidInputError, match="not found"):
        build.import_bvh(tmp_path / "missing.bvh")


def test_import_bvh_into_another_scene(fresh_blend, tmp_path):
    path = tmp_path / "stick.bvh"
    path.write_text(_bvh(1.0))
    other = bpy.data.scenes.new("Other")
    rig = build.import_bvh(path, scene=other)
    assert rig.name in other.objects and rig.name not in fresh_blend.objects
    assert bpy.context.scene == fresh_blend  # the window shows the user's scene again
    assert timing.fps_eff(other) == pytest.approx(25.0, rel=1e-4)
    assert timing.fps_eff(fresh_blend) == pytest.approx(24.0)


def test_import_bvh_without_a_window_still_lands_in_the_scene(fresh_blend, tmp_path, monkeypatch):
    """``blender -b`` has no window to switch scenes: the importer works in the context scene."""
    import contextlib

    monkeypatch.setattr(build, "_scene_in_window", lambda scene: contextlib.nullcontext())
    path = tmp_path / "stick.bvh"
    path.write_text(_bvh(1.0))
    other = bpy.data.scenes.new("Other")
    other.frame_end = 1
    active = bpy.context.view_layer.objects.active
    fps0 = (fresh_blend.render.fps, fresh_blend.render.fps_base, fresh_blend.frame_end)
    rig = build.import_bvh(path, scene=other)
    assert rig.name in other.objects and rig.name not in fresh_blend.objects
    assert (fresh_blend.render.fps, fresh_blend.render.fps_base, fresh_blend.frame_end) == fps0
    assert bpy.context.view_layer.objects.active == active
    assert timing.fps_eff(other) == pytest.approx(25.0, rel=1e-4)
    assert other.frame_end == 3  # the importer's rule: frame 1 + Frames
    assert other.view_layers[0].objects.active == rig
    assert read.take_frame_range(rig) == (1, 2)


def test_malformed_bvh_is_an_invalid_input_error(fresh_blend, tmp_path):
    path = tmp_path / "broken.bvh"
    path.write_text(_bvh(1.0).rsplit("\n", 2)[0] + "\n1 2 3\n")  # a truncated frame line
    other = bpy.data.scenes.new("Other")
    objects = set(bpy.data.objects)
    with pytest.raises(InvalidInputError, match=r"cannot import .*broken.bvh.*\(\w+Error: .*complete BVH"):
        build.import_bvh(path, scene=other)
    assert bpy.context.window.scene == fresh_blend and set(bpy.data.objects) == objects


@pytest.mark.parametrize("audio_offset_s, frame, fps_base", [(0.0, None, 1.0), (1.3, 40, 1.0), (-0.45, 7, 1.001),
                                                              (0.013, 1, 1.0)])
def test_add_sound_strip_places_music_time_on_the_frame(fresh_blend, tmp_path, audio_offset_s, frame, fps_base):
    fresh_blend.render.fps_base = fps_base
    fresh_blend.frame_start = 3
    path = tmp_path / "a.wav"
    sf.write(str(path), np.zeros(16000 * 3, dtype=np.float32), 16000)
    strip = build.add_sound_strip(fresh_blend, path, audio_offset_s=audio_offset_s, frame=frame)
    want = fresh_blend.frame_start if frame is None else frame
    # sound_offset is stored as float32: 1e-4 frames is a few microseconds
    assert timing.audio_time_to_frame(fresh_blend, strip, audio_offset_s) == pytest.approx(want, abs=1e-4)
    assert strip.name == "Music" and strip.channel == 1
    second = build.add_sound_strip(fresh_blend, path, name="Other")
    assert second.channel == 2


@pytest.mark.parametrize("audio_offset_s, frame", [(0.0, 1), (0.75, 10), (-0.5, 5)])
def test_add_sound_strip_is_heard_where_it_says_in_blenders_mixdown(fresh_blend, tmp_path, audio_offset_s, frame):
    sr = 16000
    clicks_s = np.array([0.25, 1.0, 1.9])
    x = np.zeros(2 * sr, dtype=np.float32)
    for t in clicks_s:
        x[int(t * sr):int(t * sr) + 16] = 0.9
    path = tmp_path / "clicks.wav"
    sf.write(str(path), x, sr, subtype="FLOAT")
    fresh_blend.frame_start, fresh_blend.frame_end = 1, 120
    build.add_sound_strip(fresh_blend, path, audio_offset_s=audio_offset_s, frame=frame)
    out = tmp_path / "mix.wav"
    assert bpy.ops.sound.mixdown(filepath=str(out), container="WAV", codec="PCM", format="F32",
                                 mixrate=sr) == {"FINISHED"}
    y, _ = sf.read(str(out), always_2d=True)
    loud = np.flatnonzero(np.abs(y[:, 0]) > 0.3)
    heard_s = loud[np.concatenate([[True], np.diff(loud) > 1])] / sr  # after frame_start
    # music time t plays at frame + (t - audio_offset_s) * fps; only times >= 0 after the strip start
    fps = timing.fps_eff(fresh_blend)
    want = [(frame - 1) / fps + t - audio_offset_s for t in clicks_s if t - audio_offset_s >= -1e-9]
    np.testing.assert_allclose(heard_s, want, atol=2.0 / sr)


def test_set_scene_fps():
    scene = bpy.context.scene
    for fps in (120.0, 29.97, 25.0, 0.5):
        build.set_scene_fps(scene, fps)
        assert timing.fps_eff(scene) == pytest.approx(fps, rel=1e-6)


def test_synth_scene_reads_back_the_synthetic_positions(synth_dancer_scene):
    s = synth_dancer_scene
    take = s.scenario.take
    assert timing.fps_eff(s.scene) == pytest.approx(take.fps)
    assert (s.scene.frame_start, s.scene.frame_end) == (1, take.n_frames)
    assert s.armature.name == "Dancer"
    mapping = bones.map_bones(s.armature)
    assert mapping == {role: joint for role, joint in take.role_joints.items()}
    got = read.read_take(s.scene, s.armature, mapping)
    assert got.method == "fast"
    want = take.positions()
    for role in mapping:
        assert got.positions[role].shape == want[role].shape
        np.testing.assert_allclose(got.positions[role], want[role], atol=SYNTH_AGREE_M, err_msg=role)
    # music time 0 plays at the first frame, and the strip holds the scenario's samples
    assert timing.audio_time_to_frame(s.scene, s.strip, 0.0) == pytest.approx(s.scene.frame_start)
    audio = read.read_strip_audio(s.scene, s.strip)
    assert audio.sr == s.scenario.sr
    np.testing.assert_allclose(audio.samples[:, 0], s.scenario.samples, atol=1e-5)


@pytest.mark.parametrize("synth_dancer_scene", [{"name": "fast", "fps": 30.0, "n_beats": 8, "with_music": False}],
                         indirect=True)
def test_synth_scene_without_music_has_no_strip(synth_dancer_scene):
    s = synth_dancer_scene
    assert s.strip is None
    with pytest.raises(SceneError, match="no sound strip"):
        read.find_sound_strip(s.scene)
    assert timing.fps_eff(s.scene) == pytest.approx(30.0)
    assert read.take_frame_range(s.armature) == (1, s.scenario.take.n_frames)

"""Frame <-> audio time through a sound strip, checked against Blender's own mixdown."""

from __future__ import annotations

import warnings

import bpy
import numpy as np
import pytest
import soundfile as sf

from dance_keypose.blender import read, timing
from dance_keypose.core.errors import AudioError, SceneError

SR = 16000
CLICKS_S = (0.5, 1.25)  # audio times of the clicks in the test file
CLICK_TOL_S = 2.0 / SR  # mixdown is sample-exact up to resampling edges


@pytest.fixture
def click_wav(tmp_path):
    x = np.zeros(2 * SR, dtype=np.float32)
    for t in CLICKS_S:
        x[int(round(t * SR)):int(round(t * SR)) + 16] = 0.9
    path = tmp_path / "clicks.wav"
    sf.write(str(path), x, SR, subtype="FLOAT")
    return path


def _strip(scene, path, frame_start=10):
    se = scene.sequence_editor_create()
    return se.strips.new_sound("Clicks", str(path), 1, frame_start)


def test_fps_eff(fresh_blend):
    fresh_blend.render.fps = 30
    fresh_blend.render.fps_base = 1.001
    assert timing.fps_eff(fresh_blend) == pytest.approx(30 / 1.001)


def test_strip_value_uses_the_names_of_this_blender_without_warnings(fresh_blend, click_wav):
    strip = _strip(fresh_blend, click_wav)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # 5.3 warns on the old names: the helper must not use them there
        assert timing.strip_content_start(strip) == 10.0
        assert timing.strip_trim_start(strip) == 0.0
        first, end = timing.audible_frames(strip)
        assert first == 10 and end == 10 + 2 * 24  # 2 s at 24 fps
        for old in timing.STRIP_NAMES_53:
            timing.strip_value(strip, old)
        timing.set_strip_value(strip, "frame_offset_end", 3)
        assert timing.audible_frames(strip)[1] == end - 3


@pytest.mark.parametrize("sound_offset_s, trim_start, handle_start, fps, fps_base", [
    (0.0, 0, 0, 24, 1.0),
    (0.2, 0, 0, 25, 1.0),
    (-0.3, 0, 0, 30, 1.001),
    (0.1, 5, 0, 25, 1.0),      # content trim at the start
    (0.0, 0, 14, 24, 1.0),     # handle trim at the start cuts the first click
])
def test_mapping_matches_blenders_mixdown(fresh_blend, click_wav, tmp_path, sound_offset_s, trim_start, handle_start,
                                          fps, fps_base):
    scene = fresh_blend
    scene.render.fps, scene.render.fps_base = fps, fps_base
    scene.frame_start, scene.frame_end = 1, 100
    strip = _strip(scene, click_wav)
    strip.sound_offset = sound_offset_s
    if trim_start:
        timing.set_strip_value(strip, "animation_offset_start", trim_start)
    if handle_start:
        timing.set_strip_value(strip, "frame_offset_start", handle_start)
    out = tmp_path / "mix.wav"
    assert bpy.ops.sound.mixdown(filepath=str(out), container="WAV", codec="PCM", format="F32",
                                 mixrate=SR) == {"FINISHED"}
    y, sr = sf.read(str(out), always_2d=True)
    loud = np.flatnonzero(np.abs(y[:, 0]) > 0.3)
    onsets = loud[np.concatenate([[True], np.diff(loud) > 1])] / sr  # seconds after frame_start
    fps_eff = timing.fps_eff(scene)
    first, end = timing.audible_frames(strip)
    expected = []
    for t in CLICKS_S:
        frame = timing.audio_time_to_frame(scene, strip, t)
        assert timing.frame_to_audio_time(scene, strip, frame) == pytest.approx(t, abs=1e-9)
        if first <= frame < end:
            expected.append((frame - scene.frame_start) / fps_eff)
    assert len(expected) >= 1
    np.testing.assert_allclose(onsets[:len(expected)], expected, atol=CLICK_TOL_S)
    assert len(onsets) == len(expected)


def test_audible_time_range(fresh_blend, click_wav):
    strip = _strip(fresh_blend, click_wav)  # 24 fps, starts at frame 10, 2 s long
    assert timing.audible_time_range_s(fresh_blend, strip, duration_s=2.0) == pytest.approx((0.0, 2.0))
    timing.set_strip_value(strip, "frame_offset_start", 12)  # cut the first 0.5 s
    t0, t1 = timing.audible_time_range_s(fresh_blend, strip, duration_s=2.0)
    assert (t0, t1) == pytest.approx((0.5, 2.0))
    frames = timing.audio_time_to_frame(fresh_blend, strip, np.array([0.0, 1.0]))
    np.testing.assert_allclose(frames, [10.0, 34.0])


def _mixdown_onsets_s(scene, path) -> np.ndarray:
    """Seconds after ``frame_start`` at which Blender's mixdown of ``scene`` has clicks."""
    assert bpy.ops.sound.mixdown(filepath=str(path), container="WAV", codec="PCM", format="F32",
                                 mixrate=SR) == {"FINISHED"}
    y, sr = sf.read(str(path), always_2d=True)
    loud = np.flatnonzero(np.abs(y[:, 0]) > 0.3)
    if not loud.size:
        return np.zeros(0)
    return loud[np.concatenate([[True], np.diff(loud) > 1])] / sr


def _heard_clicks_s(scene, strip) -> list[float]:
    """Audio times of CLICKS_S that our mapping says are heard."""
    first, end = timing.audible_frames(strip)
    return [t for t in CLICKS_S if first <= timing.audio_time_to_frame(scene, strip, t) < end]


def _make_meta(scene, strip):
    """Wrap ``strip`` in a meta strip with Blender's own operator (as a user does with Ctrl+G)."""
    window = bpy.context.window
    area = window.screen.areas[0]
    area.type = "SEQUENCE_EDITOR"
    if hasattr(bpy.context.workspace, "sequencer_scene"):  # 5.x: the sequencer shows this scene
        bpy.context.workspace.sequencer_scene = scene
    for s in scene.sequence_editor.strips_all:
        s.select = s == strip
    region = next(r for r in area.regions if r.type == "WINDOW")
    with bpy.context.temp_override(window=window, area=area, region=region, scene=scene):
        assert bpy.ops.sequencer.meta_make() == {"FINISHED"}
    return next(s for s in scene.sequence_editor.strips if s.type == "META")


def test_meta_strip_trim_and_mutes_are_honoured(fresh_blend, click_wav, tmp_path):
    scene = fresh_blend
    scene.frame_start, scene.frame_end = 1, 100
    strip = _strip(scene, click_wav, frame_start=10)
    meta = _make_meta(scene, strip)
    assert strip.parent_meta() == meta
    timing.set_strip_value(meta, "frame_offset_start", 15)  # the meta's handle cuts the first click
    heard = _heard_clicks_s(scene, strip)
    assert heard == [1.25]
    want = [(timing.audio_time_to_frame(scene, strip, t) - scene.frame_start) / timing.fps_eff(scene) for t in heard]
    np.testing.assert_allclose(_mixdown_onsets_s(scene, tmp_path / "mix.wav"), want, atol=CLICK_TOL_S)
    assert read.read_strip_audio(scene, strip).audible_s[0] == pytest.approx((25 - 10) / 24)
    assert read.find_sound_strip(scene) == strip
    meta.mute = True  # a muted meta mutes what it holds
    assert timing.strip_muted(strip)
    with pytest.raises(SceneError, match="every sound strip .* is muted"):
        read.find_sound_strip(scene)
    meta.mute = False
    meta.channel = 3  # the strip's channel is counted in the meta's own channel list
    scene.sequence_editor.channels[strip.channel].mute = True
    assert not timing.strip_muted(strip) and read.find_sound_strip(scene) == strip
    scene.sequence_editor.channels[strip.channel].mute = False
    meta.channels[strip.channel].mute = True
    assert timing.strip_muted(strip)
    assert len(_mixdown_onsets_s(scene, tmp_path / "mix2.wav")) == 0  # and Blender agrees: silence


def test_split_music_counts_as_one_strip(fresh_blend, click_wav, tmp_path):
    scene = fresh_blend
    scene.frame_start, scene.frame_end = 1, 100
    strip = _strip(scene, click_wav, frame_start=10)
    strip.sound_offset = 0.1
    first, end = timing.audible_frames(strip)
    second = strip.split(frame=30, split_method="SOFT")  # Split (K): two pieces of one music
    assert timing.audible_frames(second) == timing.audible_frames(strip) == (first, end)
    assert read.find_sound_strip(scene) == strip  # the earliest piece, no ambiguity
    assert read.read_strip_audio(scene, second).audible_s == pytest.approx((0.0, 2.0 - 0.1), abs=1e-6)
    assert _heard_clicks_s(scene, strip) == list(CLICKS_S)
    assert len(_mixdown_onsets_s(scene, tmp_path / "mix.wav")) == len(CLICKS_S)
    second.mute = True  # a muted piece is not heard
    assert timing.audible_frames(strip) == (first, 30)
    second.mute = False
    other = scene.sequence_editor.strips.new_sound("Other", str(click_wav), 4, 50)  # different music timing
    with pytest.raises(SceneError, match="several unmuted sound strips.*choose one by name"):
        read.find_sound_strip(scene)
    assert read.find_sound_strip(scene, "Other") == other


@pytest.mark.skipif(bpy.app.version < (5, 3, 0), reason="retiming_keys.add() segfaults on Blender 4.5")
def test_retimed_strip_with_unchanged_length_is_refused(fresh_blend, click_wav, tmp_path):
    scene = fresh_blend
    strip = _strip(scene, click_wav, frame_start=1)
    read.read_strip_audio(scene, strip)  # plain: fine
    key = strip.retiming_keys.add(timeline_frame=25)
    key.timeline_frame = 31  # first second slower, the rest faster: total length unchanged
    assert timing.strip_value(strip, "frame_duration") == 48
    onsets = _mixdown_onsets_s(scene, tmp_path / "mix.wav")
    mapped = [(timing.audio_time_to_frame(scene, strip, t) - 1) / 24 for t in CLICKS_S]
    assert abs(onsets[0] - mapped[0]) > 0.05  # the mapping would be wrong...
    with pytest.raises(AudioError, match="'Clicks' is retimed.*Retiming > Reset"):
        read.read_strip_audio(scene, strip)  # ...so reading refuses

"""Frame <-> audio time through a sound strip, checked against Blender's own mixdown."""

from __future__ import annotations

import warnings

import bpy
import numpy as np
import pytest
import soundfile as sf

from dance_keypose.blender import timing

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

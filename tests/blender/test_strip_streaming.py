"""The Blender run tracks the sound strip's file by its path, in blocks (issue 22), with the beats of the
whole-read path: on the sample scenes, on a generated scene whose strip is offset and trimmed at 29.97 fps,
and through Detect Key Poses; the audio checks say the same as before.

The reference is the whole-read path kept in the run for packed sounds: :func:`whole_read` hands the run
the strip's samples decoded whole (``StripAudio.data``) instead of its file. ``STREAM_MIN_S`` set to 0
makes a song of a few seconds go through the blocks too (a longer one does by itself).
"""

from __future__ import annotations

import dataclasses

import bpy
import numpy as np
import pytest
import soundfile as sf

from dance_keypose.blender import build, read, run, timing
from dance_keypose.core import onset_blocks
from dance_keypose.core.errors import AudioError, InvalidInputError
from dance_keypose.core.params import BeatParams
from dance_keypose.run_options import RunOptions
from tests.conftest import ROOT

SAMPLES = ("aizu_clean", "aizu_misstep", "jongara_fast")
#: Beat frames and audio times of the two paths agree within this (frames; seconds).
FRAME_TOL, SECONDS_TOL = 1e-6, 1e-7


@pytest.fixture(scope="module", autouse=True)
def _properties_registered():
    """The run's property group for this module's runs (left registered, bpy 4.5 hangs at exit)."""
    from dance_keypose.registration import properties_registered

    with properties_registered():
        yield


@pytest.fixture
def streamed(monkeypatch):
    """Every file goes through the blocks (even a short one); the calls of ``file_onset_bands`` listed."""
    calls = []
    real = onset_blocks.file_onset_bands

    def spy(info, **kwargs):
        calls.append(info.path)
        return real(info, **kwargs)

    monkeypatch.setattr(onset_blocks, "STREAM_MIN_S", 0.0)
    monkeypatch.setattr(onset_blocks, "file_onset_bands", spy)
    return calls


def whole_read(monkeypatch, runner, *args, **kwargs):
    """``runner(*args, **kwargs)`` with the strip's samples decoded whole and handed in (the old path)."""
    real = read.read_strip_audio

    def whole(scene, strip):
        audio = real(scene, strip)
        return dataclasses.replace(audio, data=audio.samples, file=None)

    with monkeypatch.context() as patch:
        patch.setattr(read, "read_strip_audio", whole)
        return runner(*args, **kwargs)


def assert_same_beats(got, want):
    assert got.frames.size == want.frames.size > 0
    np.testing.assert_allclose(got.frames, want.frames, rtol=0, atol=FRAME_TOL)
    np.testing.assert_allclose(got.audio_s, want.audio_s, rtol=0, atol=SECONDS_TOL)
    assert got.tempo_bpm == pytest.approx(want.tempo_bpm, rel=1e-9)
    np.testing.assert_array_equal(got.counts(), want.counts())


def _open_sample(name):
    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "sample_scenes" / f"{name}.blend"))
    return bpy.context.scene


@pytest.mark.parametrize("name", SAMPLES)
def test_sample_scene_beats_equal_the_whole_read(name, monkeypatch, streamed):
    scene = _open_sample(name)
    strip = read.find_sound_strip(scene)
    assert read.read_strip_audio(scene, strip).data is None  # the file is not decoded by the read side
    got = run.detect_beats_in_scene(scene, RunOptions())
    assert streamed == [bpy.path.abspath(strip.sound.filepath)]  # it went through the blocks
    want = whole_read(monkeypatch, run.detect_beats_in_scene, scene, RunOptions())
    assert_same_beats(got.beats, want.beats)
    assert got.warnings == want.warnings


def test_sample_scene_key_poses_equal_the_whole_read(monkeypatch, streamed):
    scene = _open_sample("aizu_clean")
    got = run.detect_key_poses_in_scene(scene, RunOptions())
    assert len(streamed) == 1
    want = whole_read(monkeypatch, run.detect_key_poses_in_scene, scene, RunOptions())
    assert_same_beats(got.beats, want.beats)
    np.testing.assert_array_equal(got.keyposes.key_pose_indices, want.keyposes.key_pose_indices)
    assert got.warnings == want.warnings


@pytest.fixture
def offset_scene(fresh_blend, tmp_path):
    """100 s of stereo 44.1 kHz music (four blocks), its strip starting at frame 37 with a quarter second of
    sound offset, both handles trimmed, at 29.97 fps."""
    from dance_keypose_synth import make_scenario

    mono = np.asarray(make_scenario("clean", seed=3, fps=30.0, sr=44100, n_beats=142).samples, np.float32)
    mono /= max(float(np.abs(mono).max()), 1.0)
    path = tmp_path / "music.flac"
    sf.write(str(path), np.stack([mono, 0.5 * mono], axis=1), 44100, subtype="PCM_16")
    scene = fresh_blend
    scene.render.fps, scene.render.fps_base = 30, 1.001
    scene.frame_start, scene.frame_end = 1, 3300
    strip = build.add_sound_strip(scene, path, frame=37)
    strip.sound_offset = 0.25
    timing.set_strip_value(strip, "frame_offset_start", 90)  # the first 3 s not heard
    timing.set_strip_value(strip, "frame_offset_end", 300)  # nor the last 10 s
    assert mono.size / 44100 > 3 * onset_blocks.BLOCK_S
    return scene, strip


#: The tracker's options reach the blocks: the paper's method, two bands and a tempo hint, a forced meter.
BEAT_OPTIONS = {"defaults": BeatParams(), "paper": BeatParams(method="paper"),
                "bands": BeatParams(bands_hz=((0.0, 200.0), (200.0, 8000.0)), tempo_hint_bpm=160.0, meter=3)}


@pytest.mark.parametrize("beat", BEAT_OPTIONS.values(), ids=BEAT_OPTIONS)
def test_offset_trimmed_strip_beats_equal_the_whole_read(offset_scene, monkeypatch, streamed, beat):
    scene, strip = offset_scene
    options = RunOptions(beat=beat)
    got = run.detect_beats_in_scene(scene, options)
    assert len(streamed) == 1
    want = whole_read(monkeypatch, run.detect_beats_in_scene, scene, options)
    assert_same_beats(got.beats, want.beats)
    assert got.warnings == want.warnings
    assert any("outside the audible part" in w for w in got.warnings)  # the trims dropped beats
    first, end = timing.audible_frames(strip)
    assert first <= got.beats.frames.min() and got.beats.frames.max() < end
    np.testing.assert_allclose(got.beats.frames, timing.audio_time_to_frame(scene, strip, got.beats.audio_s))


def test_offset_trimmed_strip_unforced_equals_the_whole_read(offset_scene, monkeypatch):
    """Below ``STREAM_MIN_S`` the file is read whole by the core (as the ``beats`` command does)."""
    scene, _ = offset_scene
    got = run.detect_beats_in_scene(scene, RunOptions())
    want = whole_read(monkeypatch, run.detect_beats_in_scene, scene, RunOptions())
    assert_same_beats(got.beats, want.beats)


def _strip_of(scene, path, samples, sr, **kwargs):
    sf.write(str(path), samples, sr, **kwargs)
    return build.add_sound_strip(scene, path)


def test_a_sample_rate_below_8_khz_is_refused(fresh_blend, tmp_path):
    t = np.arange(4000 * 5) / 4000
    _strip_of(fresh_blend, tmp_path / "low.wav", (0.3 * np.sin(2 * np.pi * 200 * t)).astype(np.float32), 4000)
    with pytest.raises(AudioError, match="has a sample rate of 4000 Hz, below 8000 Hz: it is no music"):
        run.detect_beats_in_scene(fresh_blend, RunOptions())
    assert not fresh_blend.timeline_markers


@pytest.mark.parametrize("force", [False, True], ids=["whole", "blocks"])
def test_nan_samples_are_refused_the_same_way(fresh_blend, tmp_path, request, force):
    if force:
        request.getfixturevalue("streamed")
    x = (0.3 * np.sin(2 * np.pi * 220 * np.arange(16000 * 8) / 16000)).astype(np.float32)
    x[1234] = np.nan
    _strip_of(fresh_blend, tmp_path / "nan.wav", x, 16000, subtype="FLOAT")
    with pytest.raises(InvalidInputError, match=r"samples hold 1 NaN/inf values \(first at index 1234\)"):
        run.detect_beats_in_scene(fresh_blend, RunOptions())


def test_silent_audio_in_blocks_writes_nothing(fresh_blend, tmp_path, streamed):
    _strip_of(fresh_blend, tmp_path / "silence.flac", np.zeros(16000 * 8, np.float32), 16000)
    result = run.detect_beats_in_scene(fresh_blend, RunOptions())
    assert result.written is None and any("silent" in w for w in result.warnings)
    assert not fresh_blend.timeline_markers


def _junk_strip(scene, tmp_path):
    junk = tmp_path / "music.wav"
    sf.write(str(junk), np.zeros(16000, np.float32), 16000)
    strip = build.add_sound_strip(scene, junk)
    junk.write_bytes(b"RIFF\x00\x00\x00\x00WAVEjunk" * 10)
    return junk, strip


def test_undecodable_file_is_refused_before_the_run(fresh_blend, tmp_path):
    """On Blender 4.5 too: aud's ``data()`` on a file no reader takes ends the process there, its ``specs``
    raise in Python (asked first)."""
    _junk_strip(fresh_blend, tmp_path)
    with pytest.raises(AudioError, match=r"cannot decode .*music.wav.*'Music'"):
        run.detect_beats_in_scene(fresh_blend, RunOptions())
    assert not fresh_blend.timeline_markers


def test_missing_file_is_refused_before_the_run(fresh_blend, tmp_path):
    junk, strip = _junk_strip(fresh_blend, tmp_path)
    junk.unlink()
    with pytest.raises(AudioError, match=f"sound file of strip {strip.name!r} is missing"):
        run.detect_beats_in_scene(fresh_blend, RunOptions())


def test_progress_moves_block_by_block(offset_scene, streamed):
    """The panel's progress bar moves while the blocks are read (never backwards), not only at the end."""
    scene, _ = offset_scene
    seen = []
    run.detect_beats_in_scene(scene, RunOptions(), progress=seen.append)
    assert seen == sorted(seen) and seen[-1] == pytest.approx(1.0)
    tracking = [f for f in seen if 0.1 < f < 0.9]  # the analysis step's span (beats_run.BeatsRun.steps)
    assert len(set(tracking)) >= 2 * 4  # the scan and D(t), four blocks each

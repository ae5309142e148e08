"""run.py against the core on the same arrays, the report schema (issue 5), and the three beat sources."""

from __future__ import annotations

import dataclasses
import json

import bpy
import numpy as np
import pytest

from dance_keypose.report import report_dict
from dance_keypose.run_options import RunOptions

from .test_operators import registered, ui_context  # noqa: F401  (fixture)

REPORT_KEYS = {"schema", "scene", "armature", "fps", "mode", "params", "bones", "tempo_bpm", "beats",
               "key_poses", "segments", "label_counts", "warnings", "meter", "meter_confidence", "beat_check",
               "beats_reused"}
BEAT_KEYS = {"frame", "audio_s", "strength", "marker", "key_pose", "stopped", "bar", "beat_in_bar"}


def _core_by_hand(scene, arm, options: RunOptions):
    """The pipeline written out with the core and the read side only."""
    from dance_keypose.blender import bones, read, timing
    from dance_keypose.core.beats import track_beats
    from dance_keypose.core.keyposes import detect_key_poses

    bone_map = bones.map_bones(arm)
    take = read.read_take(scene, arm, bone_map)
    strip = read.find_sound_strip(scene)
    audio = read.read_strip_audio(scene, strip)
    beats = track_beats(audio.samples, sr=audio.sr, params=options.beat)
    frames = timing.audio_time_to_frame(scene, strip, beats.beat_times_s)
    first, end = timing.audible_frames(strip)
    frames = frames[(frames >= first) & (frames < end)]
    kp = detect_key_poses(take.positions, fps=take.fps, beat_times_s=(frames - take.frames[0]) / take.fps,
                          params=options.keypose)
    return frames, take.frames[kp.key_pose_indices].astype(int), kp


def test_operator_api_and_core_agree_on_the_same_arrays(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    scene, arm = ss.scene, ss.armature
    from dance_keypose.blender import run

    frames, key_frames, kp = _core_by_hand(scene, arm, RunOptions())
    with ui_context(arm):
        assert bpy.ops.dance_keypose.detect_key_poses() == {"FINISHED"}
    s = scene.dance_keypose
    op_report = json.loads(s.report_json)
    np.testing.assert_array_equal(json.loads(s.beats_json)["frames"], frames)
    assert [k.frame for k in s.key_poses] == key_frames.tolist()
    result = run.detect_key_poses_in_scene(scene, RunOptions(armature=arm.name))
    api = report_dict(result)
    assert json.loads(json.dumps(api)) == op_report
    assert [k["frame"] for k in api["key_poses"]] == key_frames.tolist()
    np.testing.assert_array_equal(result.keyposes.key_pose_indices, kp.key_pose_indices)
    np.testing.assert_array_equal(result.key_pose_indices(), kp.key_pose_indices)  # no half-frame beat here
    assert result.clock.frame0 == scene.frame_start
    assert result.clock.fps == pytest.approx(ss.scenario.take.fps, rel=1e-5)
    np.testing.assert_allclose(result.keyposes.speeds["cm"], kp.speeds["cm"])


def test_report_follows_the_schema(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    from dance_keypose.blender import run

    result = run.detect_key_poses_in_scene(ss.scene, RunOptions(armature=ss.armature.name))
    report = report_dict(result)
    assert set(report) == REPORT_KEYS and report["schema"] == 2
    json.dumps(report, allow_nan=False)  # plain JSON
    assert report["armature"] == ss.armature.name and report["mode"] == "paper"
    assert set(report["bones"]) >= {"waist", "hip_l", "hip_r", "hand_l", "hand_r", "foot_l", "foot_r"}
    markers = {m.name: m.frame for m in ss.scene.timeline_markers}
    for beat in report["beats"]:
        assert set(beat) == BEAT_KEYS and isinstance(beat["frame"], float)
        assert markers[beat["marker"]] == int(np.floor(beat["frame"] + 0.5))
        assert isinstance(beat["audio_s"], float) and 0 <= beat["strength"] <= 1
    key_beats = [b for b in report["beats"] if b["key_pose"]]
    assert [k["frame"] for k in report["key_poses"]] == [int(np.floor(b["frame"] + 0.5)) for b in key_beats]
    segs = [s["frames"] for s in report["segments"]]
    assert all(s["label"] for s in report["segments"])  # every segment labelled
    assert sum(report["label_counts"].values()) == len(segs)
    take_first, take_last = report["params"]["take_frames"]
    assert segs[0][0] == take_first and segs[-1][1] == take_last
    assert all(b[0] == a[1] + 1 for a, b in zip(segs, segs[1:]))  # contiguous, inclusive
    for k in report["key_poses"]:
        assert k["segment"][1] == k["frame"] and list(k["segment"]) in segs
        assert bpy.data.actions[k["asset"]]["dance_keypose_frame"] == k["frame"]
    assert result.keyposes is not None and result.beat_result is not None and result.written is not None


def test_beats_from_markers_and_files_agree_with_the_audio(registered, synth_dancer_scene, tmp_path):
    ss = synth_dancer_scene
    scene, arm = ss.scene, ss.armature
    from dance_keypose.blender import run

    base = RunOptions(armature=arm.name)
    audio = report_dict(run.detect_key_poses_in_scene(scene, base))
    audio_keys = [k["frame"] for k in audio["key_poses"]]
    audio_s = [b["audio_s"] for b in audio["beats"]]
    # a file of audio times, as text and as `beats --json`: the same beats
    text = tmp_path / "beats.txt"
    text.write_text("# beat times (s)\n" + "\n".join(f"{t!r}" for t in audio_s) + "\n")
    js = tmp_path / "beats.json"
    js.write_text(json.dumps({"tempo_bpm": 85.0, "beats_s": audio_s, "strength": []}))
    for path in (text, js):
        report = report_dict(run.detect_key_poses_in_scene(scene, dataclasses.replace(base, beat_source="file",
                                                                          beat_file=str(path))))
        np.testing.assert_allclose([b["frame"] for b in report["beats"]], [b["frame"] for b in audio["beats"]])
        assert [k["frame"] for k in report["key_poses"]] == audio_keys
        assert report["beats"][0]["strength"] is None
    # the user's own beat markers (our dkp_ markers are present and never count)
    for i, b in enumerate(audio["beats"]):
        scene.timeline_markers.new(f"beat{i}", frame=int(np.floor(b["frame"] + 0.5)))
    opts = dataclasses.replace(base, beat_source="markers", beat_marker_glob="*")
    for _ in range(2):
        report = report_dict(run.detect_key_poses_in_scene(scene, opts))
        assert len(report["beats"]) == len(audio["beats"])
        assert all(b["audio_s"] is None for b in report["beats"])
        found = np.array([k["frame"] for k in report["key_poses"]])
        assert found.size == len(audio_keys) and np.all(np.abs(found - audio_keys) <= 1)


def test_file_beats_without_a_strip_count_from_the_first_frame(registered, synth_dancer_scene, tmp_path):
    ss = synth_dancer_scene
    scene = ss.scene
    se = scene.sequence_editor
    (se.strips if hasattr(se, "strips") else se.sequences).remove(ss.strip)
    scene.frame_start = 1
    fps = scene.render.fps / scene.render.fps_base
    path = tmp_path / "b.txt"
    times = np.asarray(ss.scenario.beat_times_s)
    path.write_text("\n".join(f"{t:.6f}, extra column" for t in times))
    from dance_keypose.blender import run

    report = report_dict(run.detect_key_poses_in_scene(scene, RunOptions(armature=ss.armature.name, beat_source="file",
                                                             beat_file=str(path))))
    np.testing.assert_allclose([b["frame"] for b in report["beats"]], 1 + np.round(times, 6) * fps, atol=1e-6)
    truth = 1 + np.rint(ss.scenario.key_pose_times_s * fps)
    found = np.array([k["frame"] for k in report["key_poses"]])
    assert found.size == truth.size and np.all(np.abs(found - truth) <= 1)


def test_no_music_mode_runs_without_a_strip_and_says_so(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    se = ss.scene.sequence_editor
    (se.strips if hasattr(se, "strips") else se.sequences).remove(ss.strip)
    from dance_keypose.blender import run
    from dance_keypose.core.params import KeyPoseParams

    report = report_dict(run.detect_key_poses_in_scene(ss.scene, RunOptions(armature=ss.armature.name,
                                                                keypose=KeyPoseParams(mode="no_music"))))
    assert report["beats"] == [] and report["tempo_bpm"] is None
    assert any("beats not reported" in w for w in report["warnings"])
    assert report["key_poses"] and not [m for m in ss.scene.timeline_markers if m.name.startswith("dkp_beat_")]


def test_frame_range_limits_the_take(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    from dance_keypose.blender import run

    report = report_dict(run.detect_key_poses_in_scene(ss.scene, RunOptions(armature=ss.armature.name,
                                                                            frame_range=(100, 300))))
    assert report["segments"][0]["frames"][0] == 100 and report["segments"][-1]["frames"][1] == 300
    assert all(100 <= k["frame"] <= 300 for k in report["key_poses"])


def test_detect_beats_only(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    from dance_keypose.blender import run

    report = report_dict(run.detect_beats_in_scene(ss.scene, RunOptions()))
    assert report["armature"] is None and report["key_poses"] == []
    assert abs(report["tempo_bpm"] - ss.scenario.tempo_bpm) / ss.scenario.tempo_bpm < 0.02
    ours = [m for m in ss.scene.timeline_markers if m.name.startswith(("dkp_beat_", "dkp "))]
    assert len(ours) == len(report["beats"])
    truth = ss.scene.frame_start + np.asarray(ss.scenario.beat_times_s) * report["fps"]
    got = np.array([b["frame"] for b in report["beats"]])
    # every true beat found once and nothing else: one reported beat per true beat, each within ±70 ms
    assert got.size == truth.size, (got, truth)
    assert np.abs(np.sort(got) - truth).max() / report["fps"] <= 0.07


def test_real_bvh_end_to_end_with_a_beat_file(registered, fresh_blend, tmp_path):
    """The Bandai Namco take, imported by Blender's importer, with a steady 120 BPM grid from a file."""
    from dance_keypose.blender import build, run
    from tests.conftest import shared_data

    path = shared_data("mocap", "dataset-1_dance-short_normal_001.bvh")
    arm = build.import_bvh(path, scene=fresh_blend)
    fps = fresh_blend.render.fps / fresh_blend.render.fps_base
    first, last = 1, 600
    grid = np.arange(0.25, (last - first) / fps, 0.5)  # seconds from the first frame (no strip)
    beats = tmp_path / "grid.txt"
    beats.write_text("\n".join(f"{t:.4f}" for t in grid))
    fresh_blend.frame_start = first
    report = report_dict(run.detect_key_poses_in_scene(fresh_blend, RunOptions(
        armature=arm.name, beat_source="file", beat_file=str(beats), frame_range=(first, last))))
    assert report["bones"]["hand_l"] == "Hand_L" and report["params"]["read_method"] == "fast"
    assert len(report["beats"]) == grid.size
    assert report["segments"][0]["frames"][0] == first and report["segments"][-1]["frames"][1] == last
    assert len(report["key_poses"]) >= 1
    for k in report["key_poses"]:  # every pose asset reproduces the take's pose held there (its pose frame)
        action = bpy.data.actions[k["asset"]]
        fresh_blend.frame_set(k["pose_frame"])
        want = {pb.name: np.array(pb.matrix_basis) for pb in arm.pose.bones}
        fresh_blend.frame_set(first)
        arm.pose.apply_pose_from_action(action, evaluation_time=1.0)
        for pb in arm.pose.bones:
            np.testing.assert_allclose(np.array(pb.matrix_basis), want[pb.name], atol=1e-5)


def test_progress_goes_from_zero_to_one(registered, synth_dancer_scene):
    from dance_keypose.blender import run

    seen = []
    run.detect_key_poses_in_scene(synth_dancer_scene.scene, RunOptions(armature=synth_dancer_scene.armature.name),
                                  progress=seen.append)
    assert seen[-1] == 1.0 and all(0.0 <= f <= 1.0 for f in seen) and len(seen) > 3
    assert all(b >= a - 1e-12 for a, b in zip(seen, seen[1:]))


def test_kept_beats_are_not_reused_after_the_markers_or_the_file_changed(registered, synth_dancer_scene, tmp_path):
    """Reuse (the panel's default) must notice an edited beat marker or beats file."""
    ss = synth_dancer_scene
    scene = ss.scene
    from dance_keypose.blender import run

    fps = scene.render.fps / scene.render.fps_base
    grid = scene.frame_start + np.round(np.asarray(ss.scenario.beat_times_s) * fps)
    for i, frame in enumerate(grid):
        scene.timeline_markers.new(f"beat{i:02d}", frame=int(frame))
    opts = RunOptions(armature=ss.armature.name, beat_source="markers", beat_marker_glob="beat*")
    first = report_dict(run.detect_key_poses_in_scene(scene, opts, reuse_beats=True))
    assert [b["frame"] for b in first["beats"]] == grid.tolist()
    scene.timeline_markers["beat03"].frame += 5  # the animator corrects one beat
    again = report_dict(run.detect_key_poses_in_scene(scene, opts, reuse_beats=True))
    assert grid[3] + 5 in [b["frame"] for b in again["beats"]] and grid[3] not in [b["frame"] for b in again["beats"]]
    # unchanged markers: the kept (possibly hand-adjusted) beats are reused
    shifted = report_dict(run.adjust_beats_in_scene(scene, opts, shift_ms=1000.0 / fps))
    kept = report_dict(run.detect_key_poses_in_scene(scene, opts, reuse_beats=True))
    assert [b["frame"] for b in kept["beats"]] == [b["frame"] for b in shifted["beats"]]
    # a beats file edited in place
    path = tmp_path / "beats.txt"
    times = np.asarray(ss.scenario.beat_times_s)
    path.write_text("\n".join(f"{t:.6f}" for t in times))
    fopts = dataclasses.replace(opts, beat_source="file", beat_file=str(path))
    one = report_dict(run.detect_key_poses_in_scene(scene, fopts, reuse_beats=True))
    path.write_text("\n".join(f"{t:.6f}" for t in times[:-2]))
    two = report_dict(run.detect_key_poses_in_scene(scene, fopts, reuse_beats=True))
    assert len(two["beats"]) == len(one["beats"]) - 2


def test_a_run_on_a_constrained_rig_keeps_an_unkeyed_pose_and_its_assets_apply(registered, synth_dancer_scene):
    """Exact path (a constraint on the hips): reading steps frame_set over the take, which must not
    throw away the animator's unkeyed pose; the assets hold the bones' own channels, so applying
    one under the same constraint reproduces the pose at its pose frame."""
    ss = synth_dancer_scene
    scene, arm = ss.scene, ss.armature
    from dance_keypose.blender import bones, run

    waist = arm.pose.bones[bones.map_bones(arm)["waist"]]
    limit = waist.constraints.new("LIMIT_ROTATION")
    limit.use_limit_x, limit.min_x, limit.max_x = True, -0.05, 0.05
    scene.frame_set(scene.frame_start + 3)
    tweak = arm.pose.bones[bones.map_bones(arm)["hand_l"]]
    tweak.rotation_mode = "XYZ" if tweak.rotation_mode == "QUATERNION" else tweak.rotation_mode
    tweak.rotation_euler = (0.25, -0.5, 0.75)
    report = report_dict(run.detect_key_poses_in_scene(scene, RunOptions(armature=arm.name)))
    assert report["params"]["read_method"] == "exact" and report["key_poses"]
    assert tuple(tweak.rotation_euler) == pytest.approx((0.25, -0.5, 0.75), abs=1e-7)
    for k in report["key_poses"]:
        scene.frame_set(k["pose_frame"])
        want = {pb.name: (np.array(pb.matrix_basis), np.array(pb.matrix)) for pb in arm.pose.bones}
        scene.frame_set(scene.frame_start)
        arm.pose.apply_pose_from_action(bpy.data.actions[k["asset"]], evaluation_time=1.0)
        bpy.context.view_layer.update()
        for pb in arm.pose.bones:
            np.testing.assert_allclose(np.array(pb.matrix_basis), want[pb.name][0], atol=1e-5)
            np.testing.assert_allclose(np.array(pb.matrix), want[pb.name][1], atol=1e-5)


@pytest.mark.parametrize("frame_start", [1, 2])
def test_key_poses_on_half_frame_beats_sit_on_their_beat_markers(registered, synth_dancer_scene, tmp_path,
                                                                  frame_start):
    """A beat half-way between two frames (a doubled or shifted grid, a beats file): its key pose is
    rounded exactly as its beat marker, so the dkp_key marker sits on the dkp_beat marker."""
    ss = synth_dancer_scene
    scene = ss.scene
    se = scene.sequence_editor
    (se.strips if hasattr(se, "strips") else se.sequences).remove(ss.strip)
    scene.frame_start = frame_start
    fps = scene.render.fps / scene.render.fps_base
    times = (np.round(np.asarray(ss.scenario.beat_times_s) * fps) + 0.5) / fps  # every beat at a half frame
    path = tmp_path / "half.txt"
    path.write_text("\n".join(repr(float(t)) for t in times))
    from dance_keypose.blender import run

    report = report_dict(run.detect_key_poses_in_scene(scene, RunOptions(armature=ss.armature.name, beat_source="file",
                                                             beat_file=str(path))))
    key_beats = [b for b in report["beats"] if b["key_pose"]]
    assert key_beats and all(b["frame"] % 1 == 0.5 for b in key_beats)
    markers = {m.name: m.frame for m in scene.timeline_markers}
    assert [k["frame"] for k in report["key_poses"]] == [markers[b["marker"]] for b in key_beats]
    assert [k["frame"] for k in report["key_poses"]] == [int(np.floor(b["frame"] + 0.5)) for b in key_beats]
    segs = [s["frames"] for s in report["segments"]]
    assert all(b[0] == a[1] + 1 for a, b in zip(segs, segs[1:]))
    assert [k["segment"][1] for k in report["key_poses"]] == [k["frame"] for k in report["key_poses"]]


def test_a_run_without_beats_reports_the_whole_take_as_one_segment(registered, synth_dancer_scene, tmp_path):
    """Silent music in a music mode: nothing is written, no key poses, and ``segments`` still covers
    the take (one primitive motion), as the schema says."""
    from dance_keypose.blender import run

    from .test_operators import add_silent_strip

    ss = synth_dancer_scene
    add_silent_strip(ss.scene, tmp_path / "silence.flac", seconds=ss.scene.frame_end / 60.0)
    result = run.detect_key_poses_in_scene(ss.scene, RunOptions(armature=ss.armature.name))
    assert result.written is None and result.keyposes is None
    report = report_dict(result)
    assert set(report) == REPORT_KEYS and report["key_poses"] == [] and report["beats"] == []
    assert [s["frames"] for s in report["segments"]] == [report["params"]["take_frames"]] \
        == [[ss.scene.frame_start, ss.scene.frame_end]]
    assert report["segments"][0]["label"] is None and report["label_counts"] == {}  # no key poses, no labels

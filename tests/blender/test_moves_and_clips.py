"""Mode ``moves`` and the segment labels in Blender (markers, assets, the panel's list), and the
segments as clips: one NLA strip per segment on a muted track of ours (issue 10)."""

from __future__ import annotations

import json

import bpy
import numpy as np
import pytest

from dance_keypose.core.params import KeyPoseParams
from dance_keypose.report import report_dict
from dance_keypose.run_options import RunOptions

from .test_operators import registered, snapshot, ui_context  # noqa: F401  (fixture)
from .test_write import _take_keys


@pytest.fixture(autouse=True)
def _fresh_file_after():
    """Leave a factory-fresh file behind: later modules use the current scene as they find it."""
    yield
    bpy.ops.wm.read_homefile(use_factory_startup=True)


FLOW = {"name": "flow_salsa", "seed": 0, "fps": 60.0, "sr": 16000, "n_beats": None}
MOVES = KeyPoseParams(mode="moves")


def _take_state(armature) -> tuple:
    ad = armature.animation_data
    action = ad.action
    return (action.name, ad.action_slot.identifier, _take_keys(armature), len(action.slots), len(action.layers),
            action.use_frame_range, tuple(action.frame_range), action.get("dance_keypose_owned"))


@pytest.mark.parametrize("synth_dancer_scene", [FLOW], indirect=True)
def test_moves_mode_labels_markers_assets_and_the_panel(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    from dance_keypose.blender import run
    from dance_keypose.panels import label_counts

    result = run.detect_key_poses_in_scene(ss.scene, RunOptions(armature=ss.armature.name, keypose=MOVES))
    report = report_dict(result)
    assert report["mode"] == "moves" and report["schema"] == 2
    keys = report["key_poses"]
    assert len(keys) >= 5, "a flowing salsa of 14 moves is cut into several moves"
    segs = report["segments"]
    # a key pose in mode moves carries the move it starts: the segment after the one it ends
    for key in keys:
        i = [s["frames"] for s in segs].index(key["segment"])
        assert key["label"] == segs[i + 1]["label"] and segs[i + 1]["frames"][0] == key["frame"] + 1
    assert report["label_counts"] == {lab: [s["label"] for s in segs].count(lab) for lab in report["label_counts"]}
    assert all("novelty" in b["reason"] and "dip depth" in b["reason"] for b in report["beats"])
    # markers: dkp_key_### <label>, at the key poses' frames
    markers = {m.name: m.frame for m in ss.scene.timeline_markers if m.name.startswith("dkp_key_")}
    assert markers == {f"dkp_key_{n + 1:03d} {k['label']}": k["frame"] for n, k in enumerate(keys)}
    # assets: a "move X" tag, the label in the description and as an ID property
    for key in keys:
        data = bpy.data.actions[key["asset"]].asset_data
        assert f"move {key['label']}" in [t.name for t in data.tags]
        n = report["label_counts"][key["label"]]
        assert f"Move {key['label']} (the move this pose starts; " in data.description
        assert ("once in the take" if n == 1 else f"{n} times in the take") in data.description
        assert data["dance_keypose_label"] == key["label"]
    # the panel's list and the label counts
    s = ss.scene.dance_keypose
    assert [k.label for k in s.key_poses] == [k["label"] for k in keys]
    assert json.loads(s.label_counts) == report["label_counts"]
    counts = label_counts(s)  # the Results' moves, one label each with its count
    assert counts[0][0] == "A" and dict(counts) == report["label_counts"]


def test_stop_mode_key_poses_carry_the_segment_they_end(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    from dance_keypose.blender import run

    report = report_dict(run.detect_key_poses_in_scene(ss.scene, RunOptions(armature=ss.armature.name)))
    segs = report["segments"]
    assert report["key_poses"] and all(s["label"] for s in segs)
    for key in report["key_poses"]:
        (seg,) = [s for s in segs if s["frames"] == key["segment"]]
        assert key["label"] == seg["label"]
    assert all("reason" not in b for b in report["beats"])  # the moves' reason only in mode moves
    names = sorted(m.name for m in ss.scene.timeline_markers if m.name.startswith("dkp_key_"))
    assert names == [f"dkp_key_{n + 1:03d} {k['label']}" for n, k in enumerate(report["key_poses"])]


def test_markers_of_older_versions_without_a_label_are_replaced(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    from dance_keypose.blender import run

    scene = ss.scene
    s = scene.dance_keypose
    for name, frame in (("dkp_key_001", 50), ("dkp_beat_001", 20)):  # as a schema-1 run wrote them
        scene.timeline_markers.new(name, frame=frame)
        item = s.owned_markers.add()
        item.name, item.frame = name, frame
    user = scene.timeline_markers.new("dkp_key_002", frame=60)  # unlisted: the user's
    run.detect_key_poses_in_scene(scene, RunOptions(armature=ss.armature.name))
    names = {(m.name, m.frame) for m in scene.timeline_markers}
    assert ("dkp_key_001", 50) not in names and ("dkp_beat_001", 20) not in names
    assert (user.name, 60) in names
    assert any(n.startswith("dkp_key_001 ") for n, _ in names)


@pytest.mark.parametrize("synth_dancer_scene", [FLOW], indirect=True)
def test_clips_are_one_muted_strip_per_segment_and_leave_the_take_alone(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    from dance_keypose.blender import run

    arm, scene = ss.armature, ss.scene
    ad = arm.animation_data
    user_track = ad.nla_tracks.new()
    user_track.name = "my track"
    before = _take_state(arm)
    options = RunOptions(armature=arm.name, keypose=MOVES, write_clips=True)
    result = run.detect_key_poses_in_scene(scene, options)
    report = report_dict(result)
    assert _take_state(arm) == before, "the take's Action, keys and active slot are untouched"
    ours = [t for t in ad.nla_tracks if t.name.startswith("dkp_clips")]
    assert len(ours) == 1 and ours[0].mute and result.written.clips == (arm.name, ours[0].name)
    track_name, strips = ours[0].name, list(ours[0].strips)
    strip_names = [s.name for s in strips]
    segs = report["segments"]
    assert len(strips) == len(segs) >= 5
    for n, (strip, seg) in enumerate(zip(strips, segs), start=1):
        a, b = seg["frames"]
        assert strip.name == f"dkp {seg['label']} {n:02d}"
        assert strip.action == ad.action and strip.action_slot == ad.action_slot
        assert (strip.action_frame_start, strip.action_frame_end) == (a, b)
        assert (strip.frame_start, strip.frame_end) == (a, b)  # played where the segment was
    assert result.take.method == "fast"
    # re-run: the clips are replaced (one track of ours), and the take read is unchanged by them
    again = run.detect_key_poses_in_scene(scene, options)
    assert [t.name for t in ad.nla_tracks] == ["my track", track_name] and again.take.method == "fast"
    assert [s.name for s in ad.nla_tracks[again.written.clips[1]].strips] == strip_names
    assert report_dict(again)["segments"] == segs
    # a run without clips removes them
    run.detect_key_poses_in_scene(scene, RunOptions(armature=arm.name, keypose=MOVES))
    assert [t.name for t in ad.nla_tracks] == ["my track"]
    # Clear Results removes our track and nothing else
    run.detect_key_poses_in_scene(scene, options)
    run.clear_results(scene)
    assert [t.name for t in ad.nla_tracks] == ["my track"] and _take_state(arm) == before
    assert scene.dance_keypose.clips_track == ""


def test_clips_are_undone_with_the_run(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    scene = ss.scene
    scene.dance_keypose.write_clips = True
    name = ss.armature.name
    with ui_context(ss.armature):
        bpy.ops.ed.undo_push(message="before the run")
        before = snapshot(scene)
        assert bpy.ops.dance_keypose.detect_key_poses() == {"FINISHED"}
        bpy.ops.ed.undo_push(message="Detect Key Poses")
        assert [t.name for t in bpy.data.objects[name].animation_data.nla_tracks] == ["dkp_clips"]
        bpy.ops.ed.undo()
        scene = bpy.context.scene
        assert snapshot(scene) == before
        assert len(bpy.data.objects[name].animation_data.nla_tracks) == 0


@pytest.mark.parametrize("synth_dancer_scene", [FLOW], indirect=True)
def test_moves_prefer_bar_lines_when_the_beats_know_the_meter(registered, synth_dancer_scene):
    """Beats with ``beat_in_bar`` (kept on Scene.dance_keypose, as tracked beats with a meter are)
    reach detect_moves: every beat's reason names its bar position; halving the tempo drops the
    music's counts (the bars then come from the motion, and the reasons say so)."""
    ss = synth_dancer_scene
    from dance_keypose.blender import run
    from dance_keypose.run_result import Beats

    scene, plan = ss.scene, ss.scenario.plan
    options = RunOptions(armature=ss.armature.name, keypose=MOVES)
    run.detect_key_poses_in_scene(scene, options)
    fps = ss.scenario.take.fps
    frames = scene.frame_start + plan.beat_times_s * fps
    scene.dance_keypose.beats_json = Beats(frames=frames, audio_s=plan.beat_times_s, strength=None,
                                           tempo_bpm=ss.scenario.tempo_bpm, source="file", key="true",
                                           beat_in_bar=plan.beat_in_bar, meter=4, meter_confidence=1.0).to_json()
    result = run.adjust_beats_in_scene(scene, options, tempo="keep")
    np.testing.assert_array_equal(result.beat_in_bar(), plan.beat_in_bar)
    reasons = [b["reason"] for b in report_dict(result)["beats"]]
    downbeats = [r for r, bar in zip(reasons, plan.beat_in_bar) if bar == 1]
    assert downbeats and all("bar position 1 (downbeat)" in r for r in downbeats)
    assert all("meter unknown" not in r for r in reasons)
    halved = run.adjust_beats_in_scene(scene, options, tempo="halve")
    assert halved.beat_in_bar() is None
    halved_reasons = [b["reason"] for b in report_dict(halved)["beats"]]
    assert all("meter unknown" in r or "bar position" in r for r in halved_reasons)
    assert all("bars from the motion" in r for r in halved_reasons if "(downbeat" in r)

"""A key pose's asset holds the pose held there (its pose frame); its marker stays on the beat frame."""

from __future__ import annotations

import bpy
import numpy as np

from dance_keypose.blender import write
from dance_keypose.report import report_dict
from dance_keypose.run_options import RunOptions

from .test_operators import registered  # noqa: F401  (fixture)
from .test_write import POSE_TOL, _channels


def _applied(obj, scene, action) -> dict:
    scene.frame_set(3)
    obj.pose.apply_pose_from_action(action, evaluation_time=1.0)
    return _channels(obj)


def test_the_asset_holds_the_pose_at_its_pose_frame_and_names_both_frames(make_rig):
    obj = make_rig(n_keys=4, key_step=8)  # keys at 1, 9, 17, 25: the pose changes between 9 and 11
    scene = obj.users_scene[0]
    specs = [write.KeyPoseSpec(number=1, frame=9, segment=(1, 9), pose_frame=11),
             write.KeyPoseSpec(number=2, frame=17, segment=(10, 17))]
    names = write.write_pose_assets(scene, obj, specs, take_name="Rig", mode="paper")
    assert names == ["Rig key 01 @ f9", "Rig key 02 @ f17"]  # named for the beat frame
    scene.frame_set(11)
    at_pose = _channels(obj)
    scene.frame_set(9)
    at_beat = _channels(obj)
    got = _applied(obj, scene, bpy.data.actions[names[0]])
    for bone, values in at_pose.items():
        np.testing.assert_allclose(got[bone], values, atol=POSE_TOL, err_msg=bone)
    assert max(np.abs(got[b] - at_beat[b]).max() for b in got) > 100 * POSE_TOL  # not the beat frame's pose
    action = bpy.data.actions[names[0]]
    assert "beat frame 9, pose held at frame 11" in action.asset_data.description
    for holder in (action, action.asset_data):
        assert (holder[write.FRAME_KEY], holder[write.POSE_FRAME_KEY]) == (9, 11)
    # without a pose frame: the pose of the key pose's own frame
    plain = bpy.data.actions[names[1]]
    assert "beat frame 17, pose held at frame 17" in plain.asset_data.description
    assert plain[write.POSE_FRAME_KEY] == 17 and specs[1].held_frame == 17
    scene.frame_set(17)
    want = _channels(obj)
    got = _applied(obj, scene, plain)
    for bone, values in want.items():
        np.testing.assert_allclose(got[bone], values, atol=POSE_TOL, err_msg=bone)


def test_a_run_writes_markers_at_the_beats_and_assets_at_the_held_poses(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    from dance_keypose.blender import run

    result = run.detect_key_poses_in_scene(ss.scene, RunOptions(armature=ss.armature.name))
    report = report_dict(result)
    keys = report["key_poses"]
    assert keys
    markers = {m.name: m.frame for m in ss.scene.timeline_markers}
    key_beats = [int(np.floor(b["frame"] + 0.5)) for b in report["beats"] if b["key_pose"]]
    assert [k["frame"] for k in keys] == key_beats  # the key poses stay on their beats' frames
    assert sorted(f for n, f in markers.items() if n.startswith("dkp_key_")) == key_beats
    clock = result.clock
    want_frames = clock.nearest(clock.frames(result.keyposes.pose_times_s)).tolist()
    assert [k["pose_frame"] for k in keys] == want_frames  # the core's held poses, by the one clock
    np.testing.assert_allclose([k["pose_s"] for k in keys], result.keyposes.pose_times_s)
    # the scene's holds are centred on the beats (tests/core/test_pose_times.py): a frame or two away
    assert max(abs(k["pose_frame"] - k["frame"]) for k in keys) <= 2, [(k["frame"], k["pose_frame"]) for k in keys]
    arm = ss.armature
    for k in keys:
        action = bpy.data.actions[k["asset"]]
        assert (action[write.FRAME_KEY], action[write.POSE_FRAME_KEY]) == (k["frame"], k["pose_frame"])
        assert f"beat frame {k['frame']}, pose held at frame {k['pose_frame']}" in action.asset_data.description
        ss.scene.frame_set(k["pose_frame"])
        want = _channels(arm)
        got = _applied(arm, ss.scene, action)
        for bone, values in want.items():
            np.testing.assert_allclose(got[bone], values, atol=POSE_TOL, err_msg=bone)

"""write.py on scenes built in code: markers, pose assets (apply reproduces the pose), previews,
catalogs, analysis curves, and that nothing of the user's is touched."""

from __future__ import annotations

import uuid

import bpy
import numpy as np
import pytest

from dance_keypose.blender import write

#: Pose channels are float32 in Blender.
POSE_TOL = 1e-5


def _channels(obj) -> dict:
    """Every pose bone's (location, rotation per mode, scale) as a flat tuple."""
    out = {}
    for pb in obj.pose.bones:
        rot = {"QUATERNION": pb.rotation_quaternion, "AXIS_ANGLE": pb.rotation_axis_angle}.get(
            pb.rotation_mode, pb.rotation_euler)
        out[pb.name] = np.array([*pb.location, *rot, *pb.scale])
    return out


def _take_keys(obj) -> list:
    from bpy_extras.anim_utils import action_get_channelbag_for_slot

    ad = obj.animation_data
    bag = action_get_channelbag_for_slot(ad.action, ad.action_slot)
    out = []
    for fc in bag.fcurves:
        co = np.zeros(2 * len(fc.keyframe_points), dtype=np.float32)
        fc.keyframe_points.foreach_get("co", co)
        out.append((fc.data_path, fc.array_index, fc.group.name if fc.group else None, co.tobytes()))
    return out


def test_markers_nearest_frame_unselected_and_user_markers_untouched(fresh_blend):
    scene = fresh_blend
    cam = scene.camera
    user = scene.timeline_markers.new("verse", frame=10)
    user.camera = cam
    user.select = True
    clash = scene.timeline_markers.new("dkp_beat_002", frame=99)  # the user's, named like ours
    written = write.write_markers(scene, [1.49, 2.5, 3.51, 250.2], prefix=write.BEAT_PREFIX)
    assert [f for _, f in written] == [1, 3, 4, 250]
    assert [n for n, _ in written] == ["dkp_beat_001", "dkp_beat_002.1", "dkp_beat_003", "dkp_beat_004"]
    ours = [m for m in scene.timeline_markers if (m.name, m.frame) in set(written)]
    assert len(ours) == 4 and not any(m.select for m in ours)
    assert write.remove_markers(scene, written) == 4
    left = sorted((m.name, m.frame, m.select, m.camera) for m in scene.timeline_markers)
    assert left == sorted([("verse", 10, True, cam), ("dkp_beat_002", 99, clash.select, None)])
    # a listed name without our prefix is never removed
    assert write.remove_markers(scene, [("verse", 10)]) == 0


def test_stick_figure_draws_the_bones_without_a_gpu():
    heads = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.5]])
    tails = np.array([[0.0, 0.0, 1.5], [0.0, 0.0, 1.8]])
    rgba = write.stick_figure_rgba(heads, tails, [-1, 0], size_px=64).reshape(64, 64, 4)
    lit = rgba[..., 0] > 0.5
    cols = np.flatnonzero(lit.any(axis=0))
    rows = np.flatnonzero(lit.any(axis=1))
    assert 30 <= cols.min() and cols.max() <= 34  # a vertical stick in the middle
    assert rows.min() <= 8 and rows.max() >= 55  # spanning the height, z up = rows upward
    assert np.all(rgba[..., 3] == 1.0)


def test_pose_assets_reproduce_the_pose_and_carry_metadata(make_rig, tmp_path):
    obj = make_rig(n_keys=4, key_step=8)  # keys at 1, 9, 17, 25
    scene = obj.users_scene[0]
    user_asset = bpy.data.actions.new("Rig key 01 @ f9")  # the user's, named like ours
    user_asset.asset_mark()
    before = _take_keys(obj)
    specs = [write.KeyPoseSpec(number=1, frame=9, segment=(1, 9)),
             write.KeyPoseSpec(number=2, frame=20, segment=(10, 20))]
    scene.frame_set(5)
    names = write.write_pose_assets(scene, obj, specs, take_name="Rig", mode="paper",
                                    lateral_bones=("LeftUpLeg", "RightUpLeg"))
    assert scene.frame_current == 5
    assert _take_keys(obj) == before  # the take is never modified
    assert names[0] != user_asset.name and names[0].startswith("Rig key 01 @ f9")
    assert names[1] == "Rig key 02 @ f20"
    n_channels = sum(len(v) for v in _channels(obj).values())
    for spec, name in zip(specs, names):
        action = bpy.data.actions[name]
        assert len(action.slots) == 1 and action.slots[0].target_id_type == "OBJECT"
        assert action.slots[0].name_display == obj.name  # one slot, named for the armature
        assert len(action.layers) == 1 and len(action.layers[0].strips) == 1
        bag = action.layers[0].strips[0].channelbag(action.slots[0])
        assert len(bag.fcurves) == n_channels
        assert all(len(fc.keyframe_points) == 1 and fc.group is not None for fc in bag.fcurves)
        data = action.asset_data
        assert {t.name for t in data.tags} == {"dance_keypose", "paper", "Rig"}
        assert f"frame {spec.frame}" in data.description and "Rig" in data.description
        assert f"{spec.segment[0]}-{spec.segment[1]}" in data.description
        for holder in (action, data):
            assert list(holder["dance_keypose_segment"]) == list(spec.segment)
            assert holder["dance_keypose_frame"] == spec.frame
        assert action["dance_keypose_owned"] is True or action["dance_keypose_owned"] == 1
        assert action.use_frame_range and (action.frame_start, action.frame_end) == spec.segment
        assert tuple(action.preview.image_size) == (write.PREVIEW_SIZE_PX,) * 2
        px = np.zeros(write.PREVIEW_SIZE_PX ** 2 * 4, dtype=np.float32)
        action.preview.image_pixels_float.foreach_get(px)
        assert (px.reshape(-1, 4)[:, 0] > 0.5).sum() > 100  # a figure is drawn
        # applying the asset at another frame reproduces the pose at its frame
        scene.frame_set(spec.frame)
        want = _channels(obj)
        scene.frame_set(3)
        obj.pose.apply_pose_from_action(action, evaluation_time=1.0)
        got = _channels(obj)
        for bone, values in want.items():
            np.testing.assert_allclose(got[bone], values, atol=POSE_TOL, err_msg=bone)
    assert bpy.data.actions.get(user_asset.name) is user_asset and not user_asset.get("dance_keypose_owned")


def test_remove_owned_keeps_the_users_assets_and_copies(make_rig):
    obj = make_rig(n_keys=2)
    scene = obj.users_scene[0]
    names = write.write_pose_assets(scene, obj, [write.KeyPoseSpec(1, 5, (1, 5))], take_name="T", mode="paper")
    copy = bpy.data.actions[names[0]].copy()  # a user's duplicate carries our mark but is not listed
    mine = bpy.data.actions.new("mine")
    mine.asset_mark()
    assert write.remove_owned(scene, action_names=names + ["mine", copy.name + "x"]) == 1
    assert names[0] not in bpy.data.actions
    assert copy.name in bpy.data.actions and "mine" in bpy.data.actions


def test_catalog_per_take_keeps_the_users_catalogs(make_rig, tmp_path):
    obj = make_rig(n_keys=2)
    scene = obj.users_scene[0]
    cats = tmp_path / write.CATALOG_FILE
    user_uuid = str(uuid.uuid4())
    user_text = ("# my catalogs\nVERSION 1\n\n" f"{user_uuid}:Props/Chairs:Props-Chairs\n")
    cats.write_text(user_text)
    blend = tmp_path / "take.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    names = write.write_pose_assets(scene, obj, [write.KeyPoseSpec(1, 5, (1, 5))], take_name="Take A",
                                    mode="paper")
    assert cats.read_text() == user_text  # a run writes no file: only saving does
    assert write.write_catalogs(str(blend)) == 1  # what the save_pre handler does
    text = cats.read_text()
    assert text.startswith(user_text)
    lines = [line for line in text.splitlines() if ":" in line and not line.startswith("#")]
    by_path = {line.split(":")[1]: line.split(":")[0] for line in lines}
    assert by_path["Props/Chairs"] == user_uuid
    take_uuid = by_path[f"{write.CATALOG_ROOT}/Take A"]
    assert bpy.data.actions[names[0]].asset_data.catalog_id == take_uuid
    # a second run and a second take: the same UUID for the same take, a new one for the other
    write.write_pose_assets(scene, obj, [write.KeyPoseSpec(2, 9, (6, 9))], take_name="Take A", mode="paper")
    write.write_pose_assets(scene, obj, [write.KeyPoseSpec(1, 9, (1, 9))], take_name="Take B", mode="paper")
    write.write_catalogs(str(blend))
    text2 = cats.read_text()
    assert text2.count(f":{write.CATALOG_ROOT}/Take A:") == 1 and f":{write.CATALOG_ROOT}/Take B:" in text2
    # a catalog the user gave the take (another UUID) is followed
    edited = text2.replace(take_uuid, user_uuid.replace(user_uuid[:8], "aaaaaaaa"))
    cats.write_text(edited)
    write.write_catalogs(str(blend))
    assert bpy.data.actions[names[0]].asset_data.catalog_id == user_uuid.replace(user_uuid[:8], "aaaaaaaa")


def test_unsaved_file_gets_the_takes_catalog_id_and_no_file(make_rig):
    obj = make_rig(n_keys=2)
    assert bpy.data.filepath == ""
    names = write.write_pose_assets(obj.users_scene[0], obj, [write.KeyPoseSpec(1, 5, (1, 5))],
                                    take_name="T", mode="no_cm")
    data = bpy.data.actions[names[0]].asset_data
    assert data.catalog_id == write.catalog_for("T") != write.NO_CATALOG
    assert write.write_catalogs("") == 0
    assert {t.name for t in data.tags} == {"dance_keypose", "no_cm", "T"}


def test_analysis_curves_hold_the_values_at_scene_frames(fresh_blend):
    scene = fresh_blend
    frames = np.arange(1, 41, dtype=float)
    curves = {"speed_hand_l": np.sin(frames / 5) + 1, "onset_D": np.linspace(0, 1, frames.size)}
    obj_name, action_name = write.write_analysis_curves(scene, frames=frames, curves=curves)
    obj = bpy.data.objects[obj_name]
    assert obj_name == write.ANALYSIS_NAME and obj["dance_keypose_owned"]
    assert obj.animation_data.action.name == action_name and obj.animation_data.action_slot is not None
    from bpy_extras.anim_utils import action_get_channelbag_for_slot

    bag = action_get_channelbag_for_slot(obj.animation_data.action, obj.animation_data.action_slot)
    for fc in bag.fcurves:
        name = fc.data_path[2:-2]
        got = np.array([fc.evaluate(f) for f in frames])
        np.testing.assert_allclose(got, curves[name], atol=1e-6)
    scene.frame_set(11)
    assert obj["speed_hand_l"] == pytest.approx(curves["speed_hand_l"][10], abs=1e-6)
    assert write.remove_owned(scene, action_names=[action_name], object_names=[obj_name]) == 2
    assert obj_name not in bpy.data.objects and action_name not in bpy.data.actions


def _keyed_channels(obj, frame) -> dict:
    """Every keyed channel of the take evaluated at ``frame`` (data path, index) -> value."""
    from bpy_extras.anim_utils import action_get_channelbag_for_slot

    ad = obj.animation_data
    bag = action_get_channelbag_for_slot(ad.action, ad.action_slot)
    return {(fc.data_path, fc.array_index): fc.evaluate(frame) for fc in bag.fcurves}


def _asset_channels(action) -> dict:
    bag = action.layers[0].strips[0].channelbag(action.slots[0])
    return {(fc.data_path, fc.array_index): fc.keyframe_points[0].co[1] for fc in bag.fcurves}


def test_an_unkeyed_pose_change_survives_writing_pose_assets(make_rig):
    obj = make_rig(n_keys=4)
    scene = obj.users_scene[0]
    scene.frame_set(5)
    hand, hips = obj.pose.bones["LeftHand"], obj.pose.bones["Hips"]
    hand.location = (0.5, -0.25, 0.125)  # the animator's tweak, not keyed
    hips.rotation_quaternion = (0.0, 1.0, 0.0, 0.0)
    names = write.write_pose_assets(scene, obj, [write.KeyPoseSpec(1, 9, (1, 9))], take_name="T", mode="paper")
    assert tuple(hand.location) == (0.5, -0.25, 0.125) and tuple(hips.rotation_quaternion) == (0.0, 1.0, 0.0, 0.0)
    got, want = _asset_channels(bpy.data.actions[names[0]]), _keyed_channels(obj, 9)
    for key, value in want.items():  # the asset holds the keyed pose, not the tweak
        assert got[key] == pytest.approx(value, abs=POSE_TOL), key


def test_pose_assets_of_another_scene_and_of_a_hidden_rig_hold_the_animated_pose(make_rig):
    """The scene being written need not be the window's (the CLI's --scene), the rig may be hidden."""
    window_scene = bpy.context.scene
    other = bpy.data.scenes.new("Other")
    obj = make_rig(n_keys=4, seed=3)
    window_scene.collection.objects.unlink(obj)
    other.collection.objects.link(obj)
    want = _keyed_channels(obj, 9)
    for hide in (False, True):
        obj.hide_viewport = hide
        names = write.write_pose_assets(other, obj, [write.KeyPoseSpec(1, 9, (1, 9))], take_name=f"T{hide}",
                                        mode="paper")
        got = _asset_channels(bpy.data.actions[names[0]])
        for key, value in want.items():
            assert got[key] == pytest.approx(value, abs=POSE_TOL), (hide, key)
        assert obj.hide_viewport is hide and bpy.context.scene == window_scene


def test_asset_names_of_a_long_non_ascii_take_keep_the_key_number(make_rig):
    """Blender 4.5 limits ID names to 63 *bytes*: a take named in, e.g., German or Japanese must not
    lose the " key NN @ fF" part (nor collide into ``.001`` names)."""
    obj = make_rig(n_keys=4)
    take = "Tänzerin-Übung-ダンス" * 3  # 22 characters, 32 bytes, three times
    specs = [write.KeyPoseSpec(1, 9, (1, 9)), write.KeyPoseSpec(2, 17, (10, 17))]
    names = write.write_pose_assets(obj.users_scene[0], obj, specs, take_name=take, mode="paper")
    assert [n.rsplit(" key ", 1)[1] for n in names] == ["01 @ f9", "02 @ f17"]
    assert all(len(n.encode("utf-8")) <= write.MAX_NAME_LEN for n in names)
    assert names[0].startswith("Tänzerin-Übung-") and names == [write.pose_asset_name(take, 1, 9),
                                                                  write.pose_asset_name(take, 2, 17)]


def test_catalog_lines_are_appended_to_the_users_bytes(make_rig, tmp_path):
    """A catalog file written on Windows (CRLF, no final newline) keeps every byte of its lines."""
    obj = make_rig(n_keys=2)
    write.write_pose_assets(obj.users_scene[0], obj, [write.KeyPoseSpec(1, 5, (1, 5))], take_name="Take",
                            mode="paper")
    cats = tmp_path / write.CATALOG_FILE
    user = f"# mine\r\nVERSION 1\r\n\r\n{uuid.uuid4()}:Props:Props".encode()
    cats.write_bytes(user)
    assert write.write_catalogs(str(tmp_path / "take.blend")) == 1
    raw = cats.read_bytes()
    assert raw.startswith(user + b"\r\n") and raw.endswith(b"\r\n") and b"\n" not in raw.replace(b"\r\n", b"")
    assert raw.count(f":{write.CATALOG_ROOT}/Take:".encode()) == 1
    write.write_catalogs(str(tmp_path / "take.blend"))
    assert cats.read_bytes() == raw  # nothing to add the second time
    (tmp_path / "new").mkdir()  # no file yet: Blender's header, then ours
    write.write_catalogs(str(tmp_path / "new" / "take.blend"))
    text = (tmp_path / "new" / write.CATALOG_FILE).read_text()
    assert text.startswith("# This is an Asset Catalog Definition file") and "VERSION 1" in text

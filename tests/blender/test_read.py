"""Reading the scene: joint positions (fast vs exact), armature choice, sound strips, markers."""

from __future__ import annotations

import math

import bpy
import numpy as np
import pytest
import soundfile as sf
from bpy_extras import anim_utils

from dance_keypose.blender import bones, build, read, timing
from dance_keypose.blender.read import fcurves
from dance_keypose.core import rotations
from dance_keypose.core.errors import AudioError, InvalidInputError, SceneError
from tests.conftest import shared_data

from .conftest import add_fcurve, new_action

#: Fast and exact paths must agree this well (metres).
AGREE_M = 1e-5
REAL_BVH = ("mocap", "dataset-1_dance-short_normal_001.bvh")


def _keys(obj) -> list[np.ndarray]:
    bag = anim_utils.action_get_channelbag_for_slot(obj.animation_data.action, obj.animation_data.action_slot)
    out = []
    for fc in bag.fcurves:
        co = np.empty(2 * len(fc.keyframe_points), dtype=np.float32)
        fc.keyframe_points.foreach_get("co", co)
        hl = np.empty_like(co)
        fc.keyframe_points.foreach_get("handle_left", hl)
        out.append(np.concatenate([co, hl]))
    return out


def _max_diff(a: read.Take, b: read.Take) -> float:
    assert set(a.positions) == set(b.positions)
    return max(float(np.abs(a.positions[r] - b.positions[r]).max()) for r in a.positions)


def _all_bones(rig) -> dict[str, str]:
    return {b.name: b.name for b in rig.data.bones}


# ----------------------------------------------------------------------------- fast vs exact


def test_real_bvh_fast_and_exact_agree(fresh_blend):
    path = shared_data(*REAL_BVH)
    rig = build.import_bvh(path)
    mapping = bones.map_bones(rig)
    fast = read.read_take(fresh_blend, rig, mapping, frame_range=(1, 300))
    exact = read.read_take(fresh_blend, rig, mapping, frame_range=(1, 300), method="exact")
    assert fast.method == "fast" and exact.method == "exact"
    assert fast.positions["hand_l"].shape == (300, 3)
    np.testing.assert_array_equal(fast.frames, np.arange(1, 301))
    assert _max_diff(fast, exact) < AGREE_M
    # metres, z up: a standing dancer's head is 1.2-2 m above the feet
    height = fast.positions["head"][:, 2] - np.minimum(fast.positions["foot_l"][:, 2], fast.positions["foot_r"][:, 2])
    assert 1.2 < np.median(height) < 2.0
    assert fast.fps == pytest.approx(30.0, rel=1e-4)


def _transform_object(rig, *, unit_scale: float):
    rig.location = (1.5, -0.7, 0.3)
    rig.rotation_mode = "XYZ"
    rig.rotation_euler = (0.3, -0.2, 1.1)
    rig.scale = (1.7, 1.7, 1.7)
    rig.delta_location = (0.0, 0.2, 0.0)
    bpy.context.scene.unit_settings.scale_length = unit_scale


@pytest.mark.parametrize("interpolation", ["BEZIER", "LINEAR", "CONSTANT", "SINE"])
def test_keyed_rig_with_transformed_object_fast_and_exact_agree(make_rig, interpolation):
    rig = make_rig(interpolation=interpolation)
    scene = bpy.context.scene
    _transform_object(rig, unit_scale=0.37)
    mapping = _all_bones(rig)
    fast = read.read_take(scene, rig, mapping, frame_range=(-3, 50))  # before and after the keys
    exact = read.read_take(scene, rig, mapping, frame_range=(-3, 50), method="exact")
    assert fast.method == "fast", fast.reason
    assert _max_diff(fast, exact) < AGREE_M
    # the agreement covers a connected bone with location keys (which Blender ignores)
    assert rig.data.bones["Spine"].use_connect


def test_time_remapping(make_rig):
    rig = make_rig(n_keys=4)
    scene = bpy.context.scene
    scene.render.frame_map_old, scene.render.frame_map_new = 100, 50
    mapping = {"hand_l": "LeftHand", "waist": "Hips"}
    fast = read.read_take(scene, rig, mapping, frame_range=(1, 40))
    exact = read.read_take(scene, rig, mapping, frame_range=(1, 40), method="exact")
    assert fast.method == "fast"
    assert _max_diff(fast, exact) < AGREE_M


def test_unit_scale_and_object_scale_give_metres(make_rig):
    rig = make_rig()
    scene = bpy.context.scene
    mapping = {"waist": "Hips", "hand_l": "LeftHand"}
    base = read.read_take(scene, rig, mapping)
    scene.unit_settings.scale_length = 0.01  # 1 Blender unit = 1 cm
    cm = read.read_take(scene, rig, mapping)
    np.testing.assert_allclose(cm.positions["hand_l"], base.positions["hand_l"] * 0.01, atol=1e-12)
    rig.scale = (2.0, 2.0, 2.0)
    doubled = read.read_take(scene, rig, mapping)
    np.testing.assert_allclose(doubled.positions["hand_l"], cm.positions["hand_l"] * 2.0, atol=1e-9)


def test_linear_keys_off_integer_frames_and_linear_extrapolation(fresh_blend):
    obj = bpy.data.objects.new("Probe", None)
    fresh_blend.collection.objects.link(obj)
    bag = new_action(obj)
    fc = add_fcurve(bag, "location", 0, [1.5, 4.25, 9.0, 9.5], [0.0, 2.0, -1.0, 3.0], interpolation="LINEAR")
    fc.keyframe_points[2].interpolation = "CONSTANT"
    frames = np.arange(-2.0, 14.0, 0.5)
    want = np.array([fc.evaluate(f) for f in frames])
    np.testing.assert_allclose(read.evaluate_fcurve(fc, frames), want, atol=1e-6)
    fc.extrapolation = "LINEAR"
    want = np.array([fc.evaluate(f) for f in frames])
    np.testing.assert_allclose(read.evaluate_fcurve(fc, frames), want, atol=1e-6)


@pytest.mark.parametrize("numpy_min", [0, 10**9], ids=["numpy", "evaluate"])
@pytest.mark.parametrize("handles", ["AUTO_CLAMPED", "AUTO", "VECTOR", "FREE", "MIXED"])
def test_bezier_curves_match_blenders_evaluation(fresh_blend, handles, numpy_min, monkeypatch):
    monkeypatch.setattr(fcurves, "NUMPY_BEZIER_MIN_FRAMES", numpy_min)
    rng = np.random.default_rng(len(handles))
    obj = bpy.data.objects.new("Probe", None)
    fresh_blend.collection.objects.link(obj)
    bag = new_action(obj)
    frames = np.cumsum(rng.uniform(0.5, 12.0, 25))
    fc = add_fcurve(bag, "location", 0, frames, rng.normal(0, 2.0, 25), interpolation="BEZIER")
    types = ["AUTO_CLAMPED", "AUTO", "VECTOR", "ALIGNED", "FREE"]
    for i, kp in enumerate(fc.keyframe_points):
        kind = types[i % len(types)] if handles == "MIXED" else handles
        kp.handle_left_type = kp.handle_right_type = kind
        if kind == "FREE":  # long, overlapping and sometimes reversed handles
            kp.handle_left = (kp.co[0] - rng.uniform(-2, 15), kp.co[1] + rng.normal(0, 3))
            kp.handle_right = (kp.co[0] + rng.uniform(-2, 15), kp.co[1] + rng.normal(0, 3))
    fc.update()
    at = np.arange(frames[0] - 3, frames[-1] + 3, 0.173)
    at = np.concatenate([at, frames, np.round(at)])
    for extrapolation in ("CONSTANT", "LINEAR"):
        fc.extrapolation = extrapolation
        want = np.array([fc.evaluate(f) for f in at])
        np.testing.assert_allclose(read.evaluate_fcurve(fc, at), want, atol=1e-5, rtol=1e-6)


def _add_constraint(rig):
    c = rig.pose.bones["LeftForeArm"].constraints.new("COPY_ROTATION")
    c.target = rig
    c.subtarget = "RightForeArm"
    return "COPY_ROTATION"


def _add_ik(rig):
    c = rig.pose.bones["LeftHand"].constraints.new("IK")
    c.chain_count = 2
    return "IK"


def _add_object_constraint(rig):
    empty = bpy.data.objects.new("Target", None)
    bpy.context.scene.collection.objects.link(empty)
    c = rig.constraints.new("CHILD_OF")
    c.target = empty
    return "constraints"


def _add_driver(rig):
    fc = rig.pose.bones["LeftArm"].driver_add("location", 0)
    fc.driver.expression = "frame / 100"
    return "drivers"


def _add_nla(rig):
    action = rig.animation_data.action
    track = rig.animation_data.nla_tracks.new()
    track.strips.new("Strip", 1, action)
    return "NLA"


def _add_modifier(rig):
    bag = anim_utils.action_get_channelbag_for_slot(rig.animation_data.action, rig.animation_data.action_slot)
    bag.fcurves[0].modifiers.new("NOISE")
    return "modifiers"


def _no_inherit_rotation(rig):
    rig.data.bones["LeftForeArm"].use_inherit_rotation = False
    return "does not inherit rotation"


def _inherit_scale(rig):
    rig.data.bones["LeftHand"].inherit_scale = "NONE"
    return "inherits scale as NONE"


def _animated_parent(rig):
    parent = bpy.data.objects.new("Mover", None)
    bpy.context.scene.collection.objects.link(parent)
    rig.parent = parent
    parent.keyframe_insert("location", frame=1)
    parent.location = (1.0, 2.0, 0.0)
    parent.keyframe_insert("location", frame=30)
    return "parent object 'Mover' is animated"


def _static_parent(rig):
    other = bpy.data.objects.new("Other", bpy.data.armatures.new("Other"))
    bpy.context.scene.collection.objects.link(other)
    other.location = (0.4, -1.0, 0.2)
    other.rotation_euler = (0.3, 0.2, -0.6)
    other.scale = (1.0, 2.0, 0.5)  # non-uniform: the parent's shear reaches the joints
    rig.parent = other
    rig.parent_type = "OBJECT"
    rig.matrix_parent_inverse = ((1, 0, 0, 0.1), (0, 1, 0, 0), (0, 0, 1, -0.3), (0, 0, 0, 1))
    return None  # a static plain parent stays fast


def _curve_path_parent(rig):
    curve = bpy.data.curves.new("Path", "CURVE")
    curve.dimensions = "3D"
    spline = curve.splines.new("POLY")
    spline.points.add(1)
    spline.points[0].co = (0.0, 0.0, 0.0, 1.0)
    spline.points[1].co = (4.0, 2.0, 0.0, 1.0)
    curve.use_path = True
    curve.path_duration = 20
    curve.eval_time = 7.0  # the child rides 7/20 along the path
    path = bpy.data.objects.new("Path", curve)
    bpy.context.scene.collection.objects.link(path)
    rig.parent = path
    rig.parent_type = "OBJECT"
    return "curve 'Path' with Path Animation"


@pytest.mark.parametrize("change", [_add_constraint, _add_ik, _add_object_constraint, _add_driver, _add_nla,
                                    _add_modifier, _no_inherit_rotation, _inherit_scale, _animated_parent,
                                    _static_parent, _curve_path_parent], ids=lambda f: f.__name__.strip("_"))
def test_auto_picks_exact_when_the_rig_is_not_plain(make_rig, change):
    rig = make_rig(n_keys=3)
    scene = bpy.context.scene
    mapping = {"waist": "Hips", "hand_l": "LeftHand", "hand_r": "RightHand"}
    before = read.read_take(scene, rig, mapping, frame_range=(1, 20))
    assert before.method == "fast"
    expect = change(rig)
    take = read.read_take(scene, rig, mapping, frame_range=(1, 20))
    if expect is None:
        assert take.method == "fast", take.reason
        exact = read.read_take(scene, rig, mapping, frame_range=(1, 20), method="exact")
        assert _max_diff(take, exact) < AGREE_M
    else:
        assert take.method == "exact"
        assert expect in take.reason
    if change is _curve_path_parent:  # the fast path would be wrong here: the exact one is the depsgraph
        fast = read.read_take(scene, rig, mapping, frame_range=(1, 20), method="fast")
        assert _max_diff(take, fast) > 0.5
        scene.frame_set(9)
        want = np.array(rig.matrix_world @ rig.pose.bones["LeftHand"].head)
        np.testing.assert_allclose(take.positions["hand_l"][8], want, atol=1e-5)


def test_nla_only_armature_reads_exactly(make_rig):
    rig = make_rig(n_keys=3, key_step=10)  # keys 1, 11, 21
    scene = bpy.context.scene
    mapping = {"hand_l": "LeftHand"}
    want = read.read_take(scene, rig, mapping)
    action = rig.animation_data.action
    track = rig.animation_data.nla_tracks.new()
    track.strips.new("Take", 1, action)
    rig.animation_data.action = None
    assert read.take_frame_range(rig) == (1, 21)
    got = read.read_take(scene, rig, mapping)
    assert got.method == "exact" and "NLA" in got.reason
    assert _max_diff(got, want) < AGREE_M


def test_muted_channel_groups_still_play(make_rig):
    """Blender evaluates the curves of a muted channel group; only a curve's own mute counts."""
    rig = make_rig(n_keys=3)
    scene = bpy.context.scene
    mapping = {"hand_l": "LeftHand", "elbow_l": "LeftForeArm"}
    before = read.read_take(scene, rig, mapping, method="exact")
    bag = anim_utils.action_get_channelbag_for_slot(rig.animation_data.action, rig.animation_data.action_slot)
    group = bag.groups.new("LeftForeArm")
    for fc in bag.fcurves:
        if fc.data_path.startswith('pose.bones["LeftForeArm"]'):
            fc.group = group
    group.mute = True
    exact = read.read_take(scene, rig, mapping, method="exact")
    fast = read.read_take(scene, rig, mapping)
    assert fast.method == "fast"
    assert _max_diff(exact, before) < AGREE_M  # the group's mute changes nothing in Blender
    assert _max_diff(fast, exact) < AGREE_M


def test_zero_quaternion_is_a_half_turn_as_in_blender(make_rig):
    rig = make_rig(n_keys=3)
    scene = bpy.context.scene
    bag = anim_utils.action_get_channelbag_for_slot(rig.animation_data.action, rig.animation_data.action_slot)
    for fc in bag.fcurves:
        if fc.data_path == 'pose.bones["Hips"].rotation_quaternion':
            for kp in fc.keyframe_points:
                kp.co[1] = 0.0
                kp.handle_left[1] = kp.handle_right[1] = 0.0
            fc.update()
    mapping = {"waist": "Hips", "hand_l": "LeftHand", "foot_r": "RightFoot"}
    fast = read.read_take(scene, rig, mapping, frame_range=(1, 20))
    exact = read.read_take(scene, rig, mapping, frame_range=(1, 20), method="exact")
    assert fast.method == "fast"
    assert _max_diff(fast, exact) < AGREE_M
    np.testing.assert_allclose(rotations.quaternion_to_matrix(np.zeros((1, 4)))[0], np.diag([1.0, -1.0, -1.0]))


def test_hidden_armature_is_read_and_stays_hidden(make_rig):
    rig = make_rig(n_keys=3)
    scene = bpy.context.scene
    mapping = {"waist": "Hips", "hand_l": "LeftHand"}
    want = read.read_take(scene, rig, mapping, frame_range=(1, 20), method="exact")
    rig.hide_viewport = True  # "Disable in Viewports": not in the depsgraph
    got = read.read_take(scene, rig, mapping, frame_range=(1, 20), method="exact")
    assert rig.hide_viewport is True
    assert np.ptp(got.positions["hand_l"], axis=0).max() > 0.1
    assert _max_diff(got, want) < AGREE_M


def test_excluded_collection_exact_read_is_refused_and_changes_nothing(make_rig):
    rig = make_rig(n_keys=3)
    scene = bpy.context.scene
    col = bpy.data.collections.new("Dancers")
    scene.collection.children.link(col)
    scene.collection.objects.unlink(rig)
    col.objects.link(rig)
    bpy.context.view_layer.layer_collection.children["Dancers"].exclude = True
    scene.frame_set(7)
    mapping = {"waist": "Hips", "hand_l": "LeftHand"}
    with pytest.raises(SceneError, match="'Rig' is not evaluated.*excluded.*method='fast'"):
        read.read_take(scene, rig, mapping, frame_range=(1, 20), method="exact")
    assert scene.frame_current == 7
    assert bpy.context.view_layer.layer_collection.children["Dancers"].exclude
    assert read.read_take(scene, rig, mapping, frame_range=(1, 20)).method == "fast"  # fast needs no depsgraph


@pytest.mark.parametrize("method", ["auto", "fast", "exact"])
def test_edit_mode_is_refused_and_left_alone(make_rig, method):
    rig = make_rig(n_keys=3)
    scene = bpy.context.scene
    bpy.context.view_layer.objects.active = rig
    bpy.ops.object.mode_set(mode="EDIT")
    try:
        with pytest.raises(SceneError, match="'Rig' is in Edit Mode.*leave Edit Mode"):
            read.read_take(scene, rig, {"hand_l": "LeftHand"}, frame_range=(1, 20), method=method)
        assert rig.mode == "EDIT" and bpy.context.view_layer.objects.active == rig
    finally:
        bpy.ops.object.mode_set(mode="OBJECT")


def test_rest_position_is_refused(make_rig):
    rig = make_rig(n_keys=3)
    rig.data.pose_position = "REST"
    with pytest.raises(SceneError, match="Rest Position.*Pose Position"):
        read.read_take(bpy.context.scene, rig, {"hand_l": "LeftHand"})
    assert rig.data.pose_position == "REST"


def test_nla_only_armature_with_nla_turned_off_is_refused(make_rig):
    rig = make_rig(n_keys=3)
    track = rig.animation_data.nla_tracks.new()
    track.strips.new("Take", 1, rig.animation_data.action)
    rig.animation_data.action = None
    rig.animation_data.use_nla = False
    with pytest.raises(SceneError, match="only by NLA strips.*use_nla"):
        read.read_take(bpy.context.scene, rig, {"hand_l": "LeftHand"})


def test_muted_curves_are_not_applied(make_rig):
    rig = make_rig(n_keys=3)
    scene = bpy.context.scene
    bag = anim_utils.action_get_channelbag_for_slot(rig.animation_data.action, rig.animation_data.action_slot)
    for fc in bag.fcurves:
        if fc.data_path.startswith('pose.bones["LeftArm"]'):
            fc.mute = True
    mapping = {"hand_l": "LeftHand", "elbow_l": "LeftForeArm"}
    fast = read.read_take(scene, rig, mapping)
    exact = read.read_take(scene, rig, mapping, method="exact")
    assert fast.method == "fast"
    assert _max_diff(fast, exact) < AGREE_M


def test_exact_path_matches_the_depsgraph_with_a_constraint(make_rig):
    rig = make_rig(n_keys=3)
    scene = bpy.context.scene
    _add_constraint(rig)
    take = read.read_take(scene, rig, {"hand_l": "LeftHand"}, frame_range=(5, 5))
    scene.frame_set(5)
    want = np.array(rig.matrix_world @ rig.pose.bones["LeftHand"].head)
    np.testing.assert_allclose(take.positions["hand_l"][0], want, atol=1e-6)


# ----------------------------------------------------------------------------- read-only


@pytest.mark.parametrize("method", ["fast", "exact"])
def test_reading_modifies_nothing_and_restores_the_frame(make_rig, method):
    rig = make_rig()
    scene = bpy.context.scene
    mesh = bpy.data.objects.new("Body", bpy.data.meshes.new("Body"))
    scene.collection.objects.link(mesh)
    mod = mesh.modifiers.new("Armature", "ARMATURE")
    mod.object = rig
    unkeyed = rig.pose.bones["Head"]  # no curves: its pose is the user's, not the action's
    bag = anim_utils.action_get_channelbag_for_slot(rig.animation_data.action, rig.animation_data.action_slot)
    for fc in [fc for fc in bag.fcurves if fc.data_path.startswith('pose.bones["Head"]')]:
        bag.fcurves.remove(fc)
    unkeyed.location = (0.01, 0.02, 0.03)
    unkeyed.rotation_euler = (0.1, 0.2, 0.3)
    unkeyed.scale = (1.1, 0.9, 1.2)
    scene.frame_set(17, subframe=0.25)
    # an animator's unkeyed change to a keyed bone (before keying it): frame changes must not undo it
    keyed = rig.pose.bones["Hips"]
    keyed.location = (0.4, -0.3, 0.2)
    keys = _keys(rig)
    pose = [tuple(pb.location) + tuple(pb.rotation_euler) + tuple(pb.rotation_quaternion) + tuple(pb.scale)
            for pb in rig.pose.bones]
    active, mode, hide = bpy.context.view_layer.objects.active, rig.mode, rig.hide_get()
    seen, hidden = [], []

    def progress(fraction):
        seen.append(fraction)
        hidden.append(mesh.hide_viewport)

    take = read.read_take(scene, rig, _all_bones(rig), method=method, progress=progress)
    assert take.method == method
    if method == "exact":  # the skinned mesh is hidden while sampling, shown again after
        assert hidden[0] is True
    assert scene.frame_current == 17 and scene.frame_subframe == pytest.approx(0.25)
    assert not mesh.hide_viewport
    for a, b in zip(keys, _keys(rig)):
        np.testing.assert_array_equal(a, b)
    assert pose == [tuple(pb.location) + tuple(pb.rotation_euler) + tuple(pb.rotation_quaternion) + tuple(pb.scale)
                    for pb in rig.pose.bones]
    assert tuple(unkeyed.scale) == pytest.approx((1.1, 0.9, 1.2))
    assert tuple(keyed.location) == pytest.approx((0.4, -0.3, 0.2))
    assert (bpy.context.view_layer.objects.active, rig.mode, rig.hide_get()) == (active, mode, hide)
    assert seen and seen[-1] == 1.0 and all(0.0 <= f <= 1.0 for f in seen)
    assert all(b >= a for a, b in zip(seen, seen[1:]))


def test_an_error_while_sampling_restores_everything(make_rig):
    rig = make_rig(n_keys=3)
    scene = bpy.context.scene
    _add_constraint(rig)  # the exact path
    mesh = bpy.data.objects.new("Body", bpy.data.meshes.new("Body"))
    scene.collection.objects.link(mesh)
    mesh.modifiers.new("Armature", "ARMATURE").object = rig
    rig.hide_viewport = True
    other = bpy.data.scenes.new("Elsewhere")
    scene.frame_set(13)
    calls = []

    def progress(fraction):
        calls.append((mesh.hide_viewport, rig.hide_viewport))
        if len(calls) == 3:
            raise KeyboardInterrupt  # the user cancels mid-way

    with pytest.raises(KeyboardInterrupt):
        read.read_take(scene, rig, {"hand_l": "LeftHand"}, frame_range=(1, 300), progress=progress)
    assert calls[0] == (True, False)  # while sampling: mesh hidden, rig shown
    assert (mesh.hide_viewport, rig.hide_viewport) == (False, True)
    assert scene.frame_current == 13 and bpy.context.window.scene == scene and other.frame_current == 1
    assert bpy.context.view_layer.objects.active == rig and rig.mode == "OBJECT"


def test_take_frame_range_and_default_range(make_rig):
    rig = make_rig(n_keys=4, key_step=5)  # keys 1, 6, 11, 16
    assert read.take_frame_range(rig) == (1, 16)
    take = read.read_take(bpy.context.scene, rig, {"waist": "Hips"})
    np.testing.assert_array_equal(take.frames, np.arange(1, 17))


def test_take_frame_range_counts_only_the_armatures_slot(make_rig):
    rig = make_rig(n_keys=3, key_step=5)  # keys 1, 6, 11
    action = rig.animation_data.action
    camera = bpy.context.scene.objects["Camera"]
    slot = action.slots.new(id_type="OBJECT", name="Camera")
    add_fcurve(action.layers[0].strips[0].channelbag(slot, ensure=True), "location", 0, [1, 500], [0.0, 1.0])
    camera.animation_data_create()
    camera.animation_data.action = action
    camera.animation_data.action_slot = slot
    assert read.take_frame_range(rig) == (1, 11)
    action.use_frame_range = True  # a manual range is the user's choice
    action.frame_start, action.frame_end = 3, 9
    assert read.take_frame_range(rig) == (3, 9)


def test_time_stretching_stretches_the_default_range(make_rig):
    rig = make_rig(n_keys=4, key_step=5)  # keys 1..16
    scene = bpy.context.scene
    scene.render.frame_map_old, scene.render.frame_map_new = 100, 200  # plays at half speed
    assert read.take_frame_range(rig, scene=scene) == (2, 32)
    take = read.read_take(scene, rig, {"waist": "Hips", "hand_l": "LeftHand"})
    np.testing.assert_array_equal(take.frames, np.arange(2, 33))
    exact = read.read_take(scene, rig, {"waist": "Hips", "hand_l": "LeftHand"}, method="exact")
    assert _max_diff(take, exact) < AGREE_M


def test_armature_without_animation_is_a_scene_error(fresh_blend):
    arm = bpy.data.objects.new("Still", bpy.data.armatures.new("Still"))
    fresh_blend.collection.objects.link(arm)
    with pytest.raises(SceneError, match="'Still' has no animation"):
        read.read_take(fresh_blend, arm, {})
    with pytest.raises(SceneError, match="'Still' has no animation"):
        read.take_frame_range(arm)
    arm.animation_data_create()
    arm.animation_data.action = bpy.data.actions.new("Unslotted")
    with pytest.raises(SceneError, match="no animation|no slot"):
        read.read_take(fresh_blend, arm, {})


def test_bad_arguments(make_rig):
    rig = make_rig(n_keys=2)
    scene = bpy.context.scene
    with pytest.raises(InvalidInputError, match="'fastest'"):
        read.read_take(scene, rig, {"waist": "Hips"}, method="fastest")
    with pytest.raises(InvalidInputError, match="10..5"):
        read.read_take(scene, rig, {"waist": "Hips"}, frame_range=(10, 5))
    with pytest.raises(SceneError, match="no bone 'Tail'"):
        read.read_take(scene, rig, {"waist": "Tail"})


def test_get_armature(make_rig):
    rig = make_rig(n_keys=2)
    scene = bpy.context.scene
    assert read.get_armature(scene) == rig  # active
    assert read.get_armature(scene, "Rig") == rig
    cube = scene.objects["Cube"]
    assert read.get_armature(scene, active=cube) == rig  # the only armature
    with pytest.raises(SceneError, match=r"no object 'Dancer'; armatures: 'Rig'"):
        read.get_armature(scene, "Dancer")
    with pytest.raises(SceneError, match=r"'Cube' is a mesh, not an armature"):
        read.get_armature(scene, "Cube")
    second = bpy.data.objects.new("Rig2", bpy.data.armatures.new("Rig2"))
    scene.collection.objects.link(second)
    with pytest.raises(SceneError, match=r"active object 'Cube' is not an armature.*'Rig', 'Rig2'"):
        read.get_armature(scene, active=cube)


def test_a_scene_without_armature_says_so(fresh_blend):
    """Not "no active object": there is nothing to select (issue 13, item 12)."""
    bpy.context.view_layer.objects.active = None
    with pytest.raises(SceneError, match=r"^scene 'Scene' has no armature: import the dancer's take"):
        read.get_armature(fresh_blend)
    cube = fresh_blend.objects["Cube"]
    assert read.find_armature(fresh_blend, active=cube) == (None, read.find_armature(fresh_blend)[1])


def test_a_nan_key_names_the_scene_frame_and_the_f_curve(make_rig):
    """Issue 13, item 9: the error names the scene frame (not a 0-based sample index) and the F-curve."""
    rig = make_rig(n_keys=4)
    scene = bpy.context.scene
    fc = anim_utils.action_get_channelbag_for_slot(rig.animation_data.action, rig.animation_data.action_slot
                                                   ).fcurves.find('pose.bones["LeftHand"].location', index=1)
    for kp in fc.keyframe_points:  # (Bezier handles next to a NaN key would be NaN too)
        kp.interpolation = "CONSTANT"
    fc.keyframe_points[2].co[1] = float("nan")  # the key at frame 1 + 2 * 8 = 17
    fc.update()
    mapping = {"waist": "Hips", "hand_l": "LeftHand"}
    for method in ("fast", "exact"):
        with pytest.raises(SceneError, match=r"bone 'LeftHand' has no finite position at scene frame 17: "
                                             r"F-curve pose\.bones\[\"LeftHand\"\]\.location\[1\] is not finite"):
            read.read_take(scene, rig, mapping, frame_range=(5, 30), method=method)


# ----------------------------------------------------------------------------- sound


@pytest.fixture
def wav(tmp_path):
    sr = 16000
    t = np.arange(sr) / sr
    x = np.column_stack([0.5 * np.sin(2 * np.pi * 220 * t), 0.25 * np.sin(2 * np.pi * 330 * t)]).astype(np.float32)
    path = tmp_path / "music.wav"
    sf.write(str(path), x, sr, subtype="FLOAT")
    return path, x, sr


def test_sound_strip_selection_errors_name_the_strips(fresh_blend, wav):
    path, _, _ = wav
    with pytest.raises(SceneError, match="has no sound strip"):
        read.find_sound_strip(fresh_blend)
    a = build.add_sound_strip(fresh_blend, path, name="Song")
    assert read.find_sound_strip(fresh_blend) == a
    b = build.add_sound_strip(fresh_blend, path, name="Click", frame=30)  # the same file, other timing
    with pytest.raises(SceneError, match=r"several unmuted sound strips: 'Song', 'Click'|'Click', 'Song'"):
        read.find_sound_strip(fresh_blend)
    assert read.find_sound_strip(fresh_blend, "Click") == b
    with pytest.raises(SceneError, match=r"no sound strip 'Drums'; sound strips: .*'Song'"):
        read.find_sound_strip(fresh_blend, "Drums")
    fresh_blend.sequence_editor.channels[b.channel].mute = True  # a muted channel mutes its strips
    assert read.find_sound_strip(fresh_blend) == a
    fresh_blend.sequence_editor.channels[b.channel].mute = False
    b.mute = True
    assert read.find_sound_strip(fresh_blend) == a
    a.mute = True
    with pytest.raises(SceneError, match=r"every sound strip .* is muted: .*'Song' \(muted\)"):
        read.find_sound_strip(fresh_blend)


def test_read_strip_audio_file_and_packed(fresh_blend, wav):
    path, x, sr = wav
    strip = build.add_sound_strip(fresh_blend, path, name="Song")
    got = read.read_strip_audio(fresh_blend, strip)
    assert got.file == str(path) and got.data is None  # checked, not decoded: the run streams the file
    assert got.sr == sr and got.samples.dtype == np.float32 and got.samples.shape == x.shape
    np.testing.assert_allclose(got.samples, x, atol=1e-7)
    assert got.audible_s == pytest.approx((0.0, 1.0), abs=1.0 / 24)
    strip.sound.pack()
    path.unlink()
    packed = read.read_strip_audio(fresh_blend, strip)
    assert packed.path.startswith("<packed>") and packed.file is None  # packed: decoded whole
    np.testing.assert_allclose(packed.samples, x, atol=1e-7)


def test_read_strip_audio_missing_file(fresh_blend, wav):
    path, _, _ = wav
    strip = build.add_sound_strip(fresh_blend, path, name="Song")
    path.unlink()
    with pytest.raises(AudioError, match="missing.*music.wav"):
        read.read_strip_audio(fresh_blend, strip)


def test_read_strip_audio_refuses_a_retimed_strip(fresh_blend, wav):
    path, _, _ = wav
    strip = build.add_sound_strip(fresh_blend, path, name="Song")

    class Retimed:  # only its two end keys, the last one dragged: half speed (the real keys with a speed
        # change inside are tested in test_timing.py on 5.3; retiming_keys.add() segfaults on 4.5)
        retiming_keys = (1, 2)
        frame_duration = content_duration = 2 * timing.strip_value(strip, "frame_duration")

        def __getattr__(self, name):
            return getattr(strip, name)

    with pytest.raises(AudioError, match="'Song' is retimed .it plays 48 frames of a 1.00 s sound"):
        read.read_strip_audio(fresh_blend, Retimed())
    read.read_strip_audio(fresh_blend, strip)  # the real one is fine


def test_read_strip_audio_falls_back_to_aud(fresh_blend, wav, monkeypatch):
    path, x, sr = wav
    strip = build.add_sound_strip(fresh_blend, path, name="Song")

    def refuse(*args, **kwargs):
        raise RuntimeError("libsndfile says no")

    monkeypatch.setattr(sf, "info", refuse)  # libsndfile cannot even read the header
    monkeypatch.setattr(sf, "read", refuse)
    got = read.read_strip_audio(fresh_blend, strip)
    assert got.file is None and got.data is not None  # decoded whole by aud (it has no block reading)
    assert got.sr == sr and got.samples.shape[0] == pytest.approx(x.shape[0], abs=sr // 100)
    n = min(got.samples.shape[0], x.shape[0])
    np.testing.assert_allclose(got.samples[:n, 0], x[:n, 0], atol=1e-3)


# ----------------------------------------------------------------------------- markers


def test_read_beat_markers_pattern_and_exclusions(fresh_blend):
    for name, frame in (("beat_1", 30), ("beat_2", 10), ("dkp_beat_000", 20), ("camera", 5), ("beat_x", 40)):
        fresh_blend.timeline_markers.new(name, frame=frame)
    np.testing.assert_array_equal(read.read_beat_markers(fresh_blend, "beat_?"), [10, 30, 40])
    np.testing.assert_array_equal(read.read_beat_markers(fresh_blend, exclude_names={"dkp_beat_000"}),
                                  [5, 10, 30, 40])
    assert read.read_beat_markers(fresh_blend, "nothing*").shape == (0,)


def test_euler_orders_match_mathutils():
    from mathutils import Euler

    rng = np.random.default_rng(3)
    angles = rng.uniform(-math.pi, math.pi, (5, 3))
    for order in ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"):
        got = rotations.euler_to_matrix(angles, order)
        for a, m in zip(angles, got):
            want = np.array(Euler(a, order).to_matrix())
            np.testing.assert_allclose(m, want, atol=1e-6)

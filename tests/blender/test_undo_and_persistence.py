"""One undo step removes a whole run; save + reopen keeps markers, assets, ranges and the beats;
re-running replaces only ours (idempotent) and never touches the user's markers and assets."""

from __future__ import annotations

import json

import bpy
import numpy as np

from .test_operators import registered, snapshot, ui_context  # noqa: F401  (fixture)


def _our_state(scene) -> dict:
    s = scene.dance_keypose
    return {
        "markers": sorted(
            (m.name, m.frame, m.select) for m in scene.timeline_markers if m.name.startswith(("dkp_", "dkp "))
        ),
        "assets": sorted(
            (a.name, tuple(a["dance_keypose_segment"]), a["dance_keypose_frame"])
            for a in bpy.data.actions
            if a.get("dance_keypose_owned") and a.asset_data
        ),
        "key_poses": [(k.frame, k.segment_start, k.segment_end, k.asset) for k in s.key_poses],
        "objects": sorted(o.name for o in bpy.data.objects),
        "n_actions": len(bpy.data.actions),
        "beats_json": s.beats_json,
    }


def test_one_undo_removes_everything_a_run_wrote(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    scene = ss.scene
    with ui_context(ss.armature):
        before = snapshot(scene)
        bpy.ops.ed.undo_push(message="before the run")
        assert bpy.ops.dance_keypose.detect_key_poses() == {"FINISHED"}
        # the bpy module runs in background mode, where operators do not push undo steps themselves
        bpy.ops.ed.undo_push(message="Detect Key Poses")
        scene = bpy.context.scene
        assert snapshot(scene) != before
        bpy.ops.ed.undo()
        scene = bpy.context.scene
        assert snapshot(scene) == before
        assert not any(a.get("dance_keypose_owned") for a in bpy.data.actions)
        assert "dkp_analysis" not in bpy.data.objects
        bpy.ops.ed.redo()
        assert len(bpy.context.scene.dance_keypose.key_poses) > 0


def test_rerun_is_idempotent_and_spares_the_users_things(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    scene = ss.scene
    cam = scene.camera
    user = scene.timeline_markers.new("drop", frame=40)
    user.camera, user.select = cam, True
    own_asset = bpy.data.actions.new("My pose")
    own_asset.asset_mark()
    own_asset.asset_data.description = "mine"
    with ui_context(ss.armature):
        bpy.ops.dance_keypose.detect_key_poses()
        first = _our_state(scene)
        bpy.ops.dance_keypose.detect_key_poses()
        second = _our_state(scene)
        scene.dance_keypose.reuse_beats = False  # track the audio again: the same answer
        bpy.ops.dance_keypose.detect_key_poses()
        third = _our_state(scene)
    assert first == second == third
    assert not any(name.endswith(".001") for name, *_ in first["assets"])
    assert ("drop", 40, True) in {(m.name, m.frame, m.select) for m in scene.timeline_markers}
    assert scene.timeline_markers["drop"].camera == cam
    assert bpy.data.actions["My pose"].asset_data.description == "mine"


def test_save_and_reopen_keeps_markers_assets_ranges_and_beats(registered, synth_dancer_scene, tmp_path):
    ss = synth_dancer_scene
    path = tmp_path / "dance.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))  # saved first: the catalog file goes beside it
    with ui_context(ss.armature):
        assert bpy.ops.dance_keypose.detect_key_poses() == {"FINISHED"}
    scene = ss.scene
    state = _our_state(scene)
    beats = json.loads(scene.dance_keypose.beats_json)
    catalogs = {a.name: a.asset_data.catalog_id for a in bpy.data.actions if a.get("dance_keypose_owned")
                and a.asset_data}
    bpy.ops.wm.save_mainfile()
    bpy.ops.wm.read_homefile(use_factory_startup=True)
    assert not any(a.get("dance_keypose_owned") for a in bpy.data.actions)
    bpy.ops.wm.open_mainfile(filepath=str(path))
    scene = bpy.context.scene
    assert _our_state(scene) == state
    reopened = json.loads(scene.dance_keypose.beats_json)
    assert reopened["frames"] == beats["frames"]  # full double precision, not float32
    assert np.any(np.asarray(reopened["frames"]) % 1 != 0)
    for name, catalog_id in catalogs.items():
        action = bpy.data.actions[name]
        assert action.asset_data.catalog_id == catalog_id != "00000000-0000-0000-0000-000000000000"
        assert list(action.asset_data["dance_keypose_segment"]) == list(action["dance_keypose_segment"])
    cats = (tmp_path / "blender_assets.cats.txt").read_text()
    assert all(cid in cats for cid in catalogs.values())
    # the reopened results can still be cleared, exactly
    with ui_context():
        assert bpy.ops.dance_keypose.clear_results() == {"FINISHED"}
    assert not [m for m in bpy.context.scene.timeline_markers if m.name.startswith("dkp_")]
    assert not any(a.get("dance_keypose_owned") for a in bpy.data.actions)


def test_catalogs_are_written_beside_the_saved_file_only(registered, synth_dancer_scene, tmp_path):
    ss = synth_dancer_scene
    arm_name = ss.armature.name
    source, target = tmp_path / "in", tmp_path / "out"
    source.mkdir()
    target.mkdir()
    assert bpy.data.filepath == ""
    with ui_context(ss.armature):
        assert bpy.ops.dance_keypose.detect_key_poses() == {"FINISHED"}
    bpy.ops.wm.save_as_mainfile(filepath=str(source / "take.blend"))  # an unsaved run, saved later
    ours = [a for a in bpy.data.actions if a.get("dance_keypose_owned") and a.asset_data]
    ids = {a.asset_data.catalog_id for a in ours}
    assert len(ours) == ss.scenario.key_pose_times_s.size and len(ids) == 1  # one asset per true key pose
    take_id = ids.pop()
    cats = (source / "blender_assets.cats.txt").read_text()
    assert f"{take_id}:Dance Key Poses/{ours[0]['dance_keypose_take']}:" in cats
    (source / "blender_assets.cats.txt").unlink()
    # open the saved file, run again, save a copy elsewhere (as the command line does)
    bpy.ops.wm.open_mainfile(filepath=str(source / "take.blend"))
    from dance_keypose.blender import run
    from dance_keypose.run_options import RunOptions

    run.detect_key_poses_in_scene(bpy.context.scene, RunOptions(armature=arm_name))
    assert not (source / "blender_assets.cats.txt").exists()  # running never writes beside the input
    bpy.ops.wm.save_as_mainfile(filepath=str(target / "result.blend"), copy=True)
    assert take_id in (target / "blender_assets.cats.txt").read_text()
    assert not (source / "blender_assets.cats.txt").exists()


def test_a_renamed_scene_still_replaces_and_clears_its_results(registered, synth_dancer_scene):
    """The assets are marked with the scene's name: after a rename a re-run must still replace them
    (no ``.001`` copies left behind) and Clear Results remove them, while a copy of the scene
    never removes the original's."""
    ss = synth_dancer_scene
    scene = ss.scene
    with ui_context(ss.armature):
        assert bpy.ops.dance_keypose.detect_key_poses() == {"FINISHED"}
        first = _our_state(scene)
        scene.name = "Take 3"
        assert bpy.ops.dance_keypose.detect_key_poses() == {"FINISHED"}
    assert _our_state(scene) == first
    assert not any(a.name.endswith(".001") for a in bpy.data.actions)
    from dance_keypose.blender import run

    copy = scene.copy()  # a copy of the scene: the same lists, another scene
    run.clear_results(copy)
    assert len([a for a in bpy.data.actions if a.get("dance_keypose_owned") and a.asset_data]) == len(
        scene.dance_keypose.key_poses) > 0
    bpy.data.scenes.remove(copy)
    with ui_context(ss.armature):
        assert bpy.ops.dance_keypose.clear_results() == {"FINISHED"}
    assert not any(a.get("dance_keypose_owned") for a in bpy.data.actions)

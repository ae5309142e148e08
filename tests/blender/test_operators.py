"""Operators in real bpy: registration, poll, results, the beat-grid correction, and every error path
(which must report, cancel and change nothing)."""

from __future__ import annotations

import contextlib
import json

import bpy
import numpy as np
import pytest
import soundfile as sf

#: Frames a key pose may be off the synthetic truth (the beat's nearest frame vs the held pose).
KEY_TOLERANCE_FRAMES = 2


# --------------------------------------------------------------------------- shared helpers


@pytest.fixture
def registered():
    """The add-on registered for one test (the property group, operators and panels)."""
    import dance_keypose

    dance_keypose.register()
    yield
    dance_keypose.unregister()


@contextlib.contextmanager
def ui_context(active=None):
    """A window/screen/area override (what operators and undo need in the bpy module)."""
    window = bpy.context.window_manager.windows[0]
    screen = window.screen
    area = next(a for a in screen.areas if a.type == "VIEW_3D")
    kwargs = {"window": window, "screen": screen, "area": area}
    if active is not None:
        bpy.context.view_layer.objects.active = active
        kwargs.update(active_object=active, object=active, selected_objects=[active])
    with bpy.context.temp_override(**kwargs):
        yield


def snapshot(scene) -> dict:
    """Everything a run could change: markers (all fields), IDs, the take's keys, our settings."""
    takes = {}
    for obj in scene.objects:
        ad = obj.animation_data
        if ad is not None and ad.action is not None and obj.type == "ARMATURE":
            from bpy_extras.anim_utils import action_get_channelbag_for_slot

            bag = action_get_channelbag_for_slot(ad.action, ad.action_slot)
            keys = []
            for fc in bag.fcurves:
                co = np.zeros(2 * len(fc.keyframe_points), dtype=np.float32)
                fc.keyframe_points.foreach_get("co", co)
                keys.append((fc.data_path, fc.array_index, co.tobytes()))
            takes[obj.name] = keys
    s = getattr(scene, "dance_keypose", None)
    return {
        "markers": sorted((m.name, m.frame, m.select, m.camera.name if m.camera else None)
                          for m in scene.timeline_markers),
        "actions": sorted(a.name for a in bpy.data.actions),
        "objects": sorted(o.name for o in bpy.data.objects),
        "assets": sorted(a.name for a in bpy.data.actions if a.asset_data is not None),
        "takes": takes,
        "beats_json": s.beats_json if s is not None else None,
        "owned": sorted(i.name for i in s.owned_markers) if s is not None else None,
    }


def add_silent_strip(scene, path, *, seconds: float, sr: int = 16000):
    """A silent FLAC as a sound strip at the scene's first frame; other strips muted."""
    from dance_keypose.blender import build

    sf.write(str(path), np.zeros(int(seconds * sr), dtype=np.float32), sr)
    se = scene.sequence_editor
    if se is not None:
        for strip in (se.strips_all if hasattr(se, "strips_all") else se.sequences_all):
            strip.mute = True
    return build.add_sound_strip(scene, path, name="Silence")


def run_op(op, arm, **kwargs):
    with ui_context(arm):
        return op(**kwargs)


# --------------------------------------------------------------------------- tests


def test_register_and_unregister_twice_leaves_nothing(fresh_blend):
    import dance_keypose

    for _ in range(2):
        dance_keypose.register()
        assert hasattr(bpy.types.Scene, "dance_keypose")
        assert hasattr(bpy.ops.dance_keypose, "detect_key_poses")
        with ui_context():
            assert not bpy.ops.dance_keypose.clear_results.poll()  # registered, and nothing to clear yet
        assert "DANCE_PT_VIEW3D_main" in dir(bpy.types) and "DANCE_PT_DS_main" in dir(bpy.types)
        dance_keypose.unregister()
        assert not hasattr(bpy.types.Scene, "dance_keypose")
        assert "DANCE_PT_VIEW3D_main" not in dir(bpy.types)


POLL_MESSAGES = {
    "detect_key_poses": "Scene 'Scene' has no armature: import the dancer's take (File > Import > Motion Capture "
                        "(.bvh)) or add its rig",
    "detect_beats": "No sound strip: add the music in the Video Sequencer (Add > Sound), or take the beats from "
                    "markers or a file",
    "clear_results": "Nothing to clear: no results of Dance Key Poses in this scene",
    "adjust_beats": "No beats to adjust: run Detect Beats or Detect Key Poses first",
    "jump_to_key_pose": "No key poses yet: run Detect Key Poses first",
    "show_curves": "No analysis curves yet: run Detect Beats or Detect Key Poses first",
    "export_csv": "Nothing to export: run Detect Beats or Detect Key Poses first",
}


def test_poll_explains_why_disabled(registered, fresh_blend):
    """A greyed-out button says why (``poll_message_set``: bpy.ops puts it in the poll error)."""
    import re

    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj)
    with ui_context():
        for name, message in POLL_MESSAGES.items():
            op = getattr(bpy.ops.dance_keypose, name)
            assert not op.poll()
            pattern = rf"^Operator bpy\.ops\.dance_keypose\.{name}\.poll\(\) {re.escape(message)}$"
            with pytest.raises(RuntimeError, match=pattern):
                op()
        fresh_blend.dance_keypose.mode = "no_music"
        fresh_blend.dance_keypose.beat_source = "markers"
        fresh_blend.timeline_markers.new("beat", frame=3)
        assert bpy.ops.dance_keypose.detect_beats.poll()


def test_detect_key_poses_operator_writes_markers_assets_and_curves(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    scene, arm = ss.scene, ss.armature
    result = run_op(bpy.ops.dance_keypose.detect_key_poses, arm)
    assert result == {"FINISHED"}
    s = scene.dance_keypose
    truth = np.rint(ss.scenario.key_pose_times_s * ss.scenario.take.fps) + scene.frame_start
    found = np.array([k.frame for k in s.key_poses])
    assert found.size == truth.size and np.all(np.abs(found - truth) <= KEY_TOLERANCE_FRAMES)
    key_markers = sorted(m.frame for m in scene.timeline_markers if m.name.startswith("dkp_key_"))
    assert key_markers == sorted(found.tolist())
    beats = [m for m in scene.timeline_markers if m.name.startswith(("dkp_beat_", "dkp "))]  # plain or counts
    assert len(beats) == s.n_beats > 0 and not any(m.select for m in beats)
    assets = [bpy.data.actions[k.asset] for k in s.key_poses]
    assert all(a.asset_data is not None and a["dance_keypose_owned"] for a in assets)
    assert abs(s.tempo_bpm - ss.scenario.tempo_bpm) / ss.scenario.tempo_bpm < 0.02
    curves = bpy.data.objects[s.analysis_object]
    assert {"speed_hand_l", "speed_hand_r", "speed_foot_l", "speed_foot_r", "speed_cm", "onset_D"} <= set(curves.keys())


def test_jump_to_key_pose_and_list_click(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature)
    s = ss.scene.dance_keypose
    assert len(s.key_poses) == ss.scenario.key_pose_times_s.size  # every true key pose (the operator test above)
    with ui_context(ss.armature):
        assert bpy.ops.dance_keypose.jump_to_key_pose(index=1) == {"FINISHED"}
    assert ss.scene.frame_current == s.key_poses[1].frame
    s.key_pose_index = 0  # a click in the list
    assert ss.scene.frame_current == s.key_poses[0].frame
    with ui_context(ss.armature), pytest.raises(RuntimeError, match="No key pose 3: the list holds 3"):
        bpy.ops.dance_keypose.jump_to_key_pose(index=len(s.key_poses))  # an ERROR report raises in bpy.ops


def test_adjust_beats_halve_double_shift_without_audio(registered, synth_dancer_scene, monkeypatch):
    ss = synth_dancer_scene
    scene = ss.scene
    run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature)
    from dance_keypose.blender import read, run

    before = run.stored_beats(scene)
    fps = scene.render.fps / scene.render.fps_base

    def no_audio(*args, **kwargs):
        raise AssertionError("the audio must not be read again")

    monkeypatch.setattr(read, "read_strip_audio", no_audio)
    assert run_op(bpy.ops.dance_keypose.adjust_beats, ss.armature, tempo="halve") == {"FINISHED"}
    halved = run.stored_beats(scene)
    np.testing.assert_allclose(halved.frames, before.frames[0::2])
    assert halved.tempo_bpm == pytest.approx(before.tempo_bpm / 2)
    assert scene.dance_keypose.n_beats == halved.frames.size
    assert run_op(bpy.ops.dance_keypose.adjust_beats, ss.armature, tempo="double") == {"FINISHED"}
    doubled = run.stored_beats(scene)
    assert doubled.frames.size == 2 * halved.frames.size - 1
    np.testing.assert_allclose(doubled.frames[1::2], 0.5 * (halved.frames[:-1] + halved.frames[1:]))
    assert run_op(bpy.ops.dance_keypose.adjust_beats, ss.armature, shift_ms=50.0) == {"FINISHED"}
    shifted = run.stored_beats(scene)
    np.testing.assert_allclose(shifted.frames, doubled.frames + 0.050 * fps)
    np.testing.assert_allclose(shifted.audio_s, doubled.audio_s + 0.050)
    n_ours = len(scene.dance_keypose.owned_markers)
    assert n_ours == len([m for m in scene.timeline_markers if m.name.startswith("dkp_")])
    # detect again with reuse: refines with the adjusted beats, still without audio
    assert run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature) == {"FINISHED"}
    np.testing.assert_allclose(run.stored_beats(scene).frames, shifted.frames)


def test_clear_results_removes_only_ours(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    scene = ss.scene
    scene.timeline_markers.new("dkp_beat_001", frame=7)  # the user's, despite the name
    before = snapshot(scene)
    run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature)
    assert snapshot(scene) != before
    with ui_context(ss.armature):
        assert bpy.ops.dance_keypose.clear_results() == {"FINISHED"}
    after = snapshot(scene)
    assert {k: v for k, v in after.items() if k != "beats_json"} == {
        k: v for k, v in before.items() if k != "beats_json"}


# --------------------------------------------------------------------------- error paths


def _no_strip(ss, tmp_path):
    se = ss.scene.sequence_editor
    (se.strips if hasattr(se, "strips") else se.sequences).remove(ss.strip)
    return {}, "no sound strip", None


def _silent(ss, tmp_path):
    add_silent_strip(ss.scene, tmp_path / "silence.flac", seconds=ss.scene.frame_end / 60.0)
    return {}, None, None  # a warning, not an error


def _missing_file(ss, tmp_path):
    s = ss.scene.dance_keypose
    s.beat_source, s.beat_file = "file", str(tmp_path / "nope.txt")
    return {}, "beats file not found", "Beats File not found: "


def _no_animation(ss, tmp_path):
    ss.armature.animation_data_clear()
    return {}, "has no animation", "has no animation"


def _unmappable(ss, tmp_path):
    for i, bone in enumerate(ss.armature.data.bones):
        bone.name = f"b{i:03d}"
    return {}, "cannot map role", r"Cannot map the Waist \(.*; choose the Waist bone in Bone Mapping"


def _bad_override(ss, tmp_path):
    ss.scene.dance_keypose.bones.hand_l = "NoSuchBone"
    return {}, "NoSuchBone", "Bone Mapping's Left Hand bone 'NoSuchBone': armature 'Dancer' has no bone"


def _absurd_thresholds(ss, tmp_path):
    s = ss.scene.dance_keypose
    s.min_speed_mps, s.max_speed_mps = 3.0, 0.5
    return {}, "must exceed min_speed_mps", r"^Error: Max Speed \(m/s\) \(0\.5\) must exceed Min Speed \(m/s\) \(3\.0\)"


def _absurd_bands(ss, tmp_path):
    ss.scene.dance_keypose.bands = "400-100"
    return {}, "bad band", r"Bands \(Hz\): bad band '400-100'"


ERROR_CASES = {
    "no sound strip": _no_strip, "silent audio": _silent, "missing beats file": _missing_file,
    "armature without animation": _no_animation, "unmappable bones": _unmappable,
    "override names a missing bone": _bad_override, "absurd thresholds": _absurd_thresholds,
    "absurd bands": _absurd_bands,
}


@pytest.mark.parametrize("case", list(ERROR_CASES))
def test_error_paths_report_cancel_and_change_nothing(case, registered, synth_dancer_scene, tmp_path):
    ss = synth_dancer_scene
    scene = ss.scene
    # a previous good run and a user's marker: both must survive a failing run unchanged
    run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature)
    user = scene.timeline_markers.new("chorus", frame=33)
    user.select = True
    _, message, panel_message = ERROR_CASES[case](ss, tmp_path)  # the core's words, the panel's words
    before = snapshot(scene)
    with ui_context(ss.armature):
        enabled = bpy.ops.dance_keypose.detect_key_poses.poll()
        if case == "no sound strip":  # the poll already explains a missing strip
            assert not enabled
        elif message is None:  # silence: a warning, nothing written, cancelled
            assert bpy.ops.dance_keypose.detect_key_poses() == {"CANCELLED"}
        else:  # bpy.ops raises the operator's ERROR report (after CANCELLED)
            with pytest.raises(RuntimeError, match=panel_message):
                bpy.ops.dance_keypose.detect_key_poses()
    assert snapshot(scene) == before
    from dance_keypose.blender import run
    from dance_keypose.blender.properties import to_run_options
    from dance_keypose.core.errors import DanceKeyposeError

    if message is not None:  # the run API raises the same message (the CLI prints it)
        with pytest.raises(DanceKeyposeError, match=message):
            run.detect_key_poses_in_scene(scene, to_run_options(scene.dance_keypose))
    else:
        result = run.detect_key_poses_in_scene(scene, to_run_options(scene.dance_keypose))
        assert result.written is None and any("silent" in w for w in result.warnings)
    assert snapshot(scene) == before


def test_unexpected_exception_cancels(registered, synth_dancer_scene, monkeypatch, capsys):
    from dance_keypose.blender import run

    def boom(*args, **kwargs):
        raise ZeroDivisionError("bug")

    monkeypatch.setattr(run, "detect_key_poses_in_scene", boom)
    with pytest.raises(RuntimeError, match="Unexpected error .ZeroDivisionError: bug"):
        run_op(bpy.ops.dance_keypose.detect_key_poses, synth_dancer_scene.armature)
    assert "Traceback" in capsys.readouterr().err


class RecordingLayout:
    """Stands in for ``UILayout``: checks every property, operator and list the panels name."""

    def __init__(self, calls):
        self.calls = calls
        self.use_property_split = self.use_property_decorate = False
        self.active = True

    def row(self, **kwargs):
        return RecordingLayout(self.calls)

    column = box = grid_flow = row

    def separator(self, **kwargs):
        pass

    def prop(self, data, name, **kwargs):
        assert name in data.bl_rna.properties, name
        self.calls.append(("prop", name))

    def prop_search(self, data, name, search_data, search_prop, **kwargs):
        assert name in data.bl_rna.properties, name
        assert search_prop in search_data.bl_rna.properties, search_prop
        self.calls.append(("prop_search", name))

    def operator(self, idname, **kwargs):
        module, op = idname.split(".")
        assert op in dir(getattr(bpy.ops, module)), idname
        self.calls.append(("operator", idname))
        return type("OperatorProperties", (), {})()  # the draw code may set the operator's properties

    def label(self, **kwargs):
        self.calls.append(("label", kwargs.get("text", "")))

    def popover(self, panel, **kwargs):
        assert isinstance(getattr(bpy.types, panel, None), type) and issubclass(getattr(bpy.types, panel),
                                                                              bpy.types.Panel), panel
        self.calls.append(("popover", panel))

    def template_list(self, list_type, list_id, data, prop, active_data, active_prop, **kwargs):
        assert list_type in dir(bpy.types), list_type
        assert prop in data.bl_rna.properties and active_prop in active_data.bl_rna.properties
        self.calls.append(("list", prop))


def test_panels_draw_every_setting_and_the_key_pose_list(registered, synth_dancer_scene):
    from types import SimpleNamespace

    from dance_keypose import panels

    ss = synth_dancer_scene
    context = SimpleNamespace(scene=ss.scene, active_object=ss.armature)
    run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature)
    calls = []
    panel_classes = [c for c in panels.CLASSES if issubclass(c, bpy.types.Panel)]
    assert {c.bl_space_type for c in panel_classes} == {"DOPESHEET_EDITOR", "GRAPH_EDITOR", "VIEW_3D"}
    assert all(c.bl_category == "Dance" and c.bl_region_type == "UI" for c in panel_classes)
    for cls in panel_classes:
        cls.draw(SimpleNamespace(layout=RecordingLayout(calls)), context)
    drawn = {name for kind, name in calls if kind in ("prop", "prop_search")}
    from dance_keypose.blender.properties import DanceKeyposeSettings

    settings = {"armature", "sound_strip", "beat_source", "mode", "bands", "tempo_min_bpm", "tempo_max_bpm",
                "min_speed_mps", "max_speed_mps", "foot_length_m", "sigma_s", "window_fraction",
                "reuse_beats", "hand_l", "waist", "write_clips", "use_frame_range", "frame_range_start",
                "frame_range_end", "meter"}
    assert settings <= drawn and settings - {"hand_l", "waist"} <= set(DanceKeyposeSettings.bl_rna.properties.keys())
    assert {name for kind, name in calls if kind == "operator"} == {
        "dance_keypose.detect_beats", "dance_keypose.detect_key_poses", "dance_keypose.clear_results",
        "dance_keypose.adjust_beats", "dance_keypose.jump_to_key_pose", "dance_keypose.show_curves",
        "dance_keypose.follow_music", "dance_keypose.use_grid"}
    assert ("list", "key_poses") in calls and any("BPM" in name for kind, name in calls if kind == "label")
    counts = json.loads(ss.scene.dance_keypose.label_counts)
    assert ("label", f"A \u00d7{counts['A']}") in calls  # one label per move with its count, not one long line
    row_calls = []
    item = ss.scene.dance_keypose.key_poses[0]
    panels.DANCE_UL_key_poses.draw_item(None, context, RecordingLayout(row_calls), ss.scene.dance_keypose, item,
                                        0, None, "key_pose_index")
    assert row_calls == [("label", f"{item.frame}"), ("label", item.label),
                         ("label", f"{item.segment_start}-{item.segment_end}")] and item.label


@pytest.mark.parametrize("failing, nth", [("write_analysis_curves", 1), ("pose_assets.stick_figure_rgba", 2),
                                          ("write_markers", 2)])
def test_a_failure_while_writing_leaves_nothing_unlisted(failing, nth, registered, synth_dancer_scene, monkeypatch):
    """A bug half-way through writing: what was written is removed again, the operator cancels, and
    nothing of ours is left that Clear Results or a re-run could not find."""
    ss = synth_dancer_scene
    scene = ss.scene
    run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature)
    user = scene.timeline_markers.new("chorus", frame=33)
    user.select = True
    from dance_keypose.blender import write

    *inner, failing = failing.split(".")  # the module that calls it (the package for the run's own calls)
    owner = getattr(write, inner[0]) if inner else write
    real, calls = getattr(owner, failing), []

    def fail_late(*args, **kwargs):  # the nth call fails (the curves, the 2nd preview, the key markers)
        calls.append(1)
        if len(calls) >= nth:
            raise MemoryError("out of memory")
        return real(*args, **kwargs)

    monkeypatch.setattr(owner, failing, fail_late)
    with pytest.raises(RuntimeError, match="Unexpected error .MemoryError"):
        run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature)
    s = scene.dance_keypose
    assert not [m.name for m in scene.timeline_markers if m.name.startswith("dkp_")]
    assert not [a.name for a in bpy.data.actions if a.get("dance_keypose_owned")]
    assert not [o.name for o in bpy.data.objects if o.get("dance_keypose_owned")]
    assert not (len(s.owned_markers) or len(s.owned_assets) or s.analysis_object or len(s.key_poses))
    assert [(m.name, m.frame, m.select) for m in scene.timeline_markers] == [("chorus", 33, True)]
    monkeypatch.undo()
    assert run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature) == {"FINISHED"}
    assert not any(a.name.endswith(".001") for a in bpy.data.actions)


def test_the_timeline_without_a_sidebar_gets_a_header_popover(registered, fresh_blend):
    """Blender 4.5's and 5.x's Timeline (a Dope Sheet in TIMELINE mode) offers no sidebar, so the
    "Dance" panels are reached there through a popover in its header; the Dope Sheet, the Graph
    Editor (where the analysis curves are) and the 3D View show the sidebar tab."""
    from types import SimpleNamespace

    from dance_keypose import panels

    timeline = next(a for a in bpy.context.window_manager.windows[0].screen.areas
                    if a.type == "DOPESHEET_EDITOR" and a.spaces.active.mode == "TIMELINE")
    view_menu = bpy.types.TIME_MT_view if hasattr(bpy.types, "TIME_MT_view") else None
    calls = []
    if view_menu is not None:  # the Timeline's own View menu: no "Sidebar" toggle to be found
        class Probe(RecordingLayout):
            def prop(self, data, name, **kwargs):
                self.calls.append(("prop", name))

            def operator(self, idname, **kwargs):
                self.calls.append(("operator", idname))

            def menu(self, *args, **kwargs):
                pass

            def separator(self, **kwargs):
                pass

        context = SimpleNamespace(scene=fresh_blend, space_data=timeline.spaces.active)
        view_menu.draw(SimpleNamespace(layout=Probe(calls)), context)
        assert ("prop", "show_region_hud") in calls and ("prop", "show_region_ui") not in calls
    draws = bpy.types.DOPESHEET_HT_header._dyn_ui_initialize()
    assert draws.count(panels.draw_timeline_header) == 1
    for mode, want in (("TIMELINE", [("popover", "DANCE_PT_DS_main")]), ("DOPESHEET", [])):
        calls = []
        context = SimpleNamespace(scene=fresh_blend, space_data=SimpleNamespace(mode=mode))
        panels.draw_timeline_header(SimpleNamespace(layout=RecordingLayout(calls)), context)
        assert calls == want, mode
    for space in ("DOPESHEET_EDITOR", "GRAPH_EDITOR", "VIEW_3D"):
        main = [c for c in panels.CLASSES if getattr(c, "bl_space_type", "") == space and not
                getattr(c, "bl_parent_id", "")]
        assert len(main) == 1 and main[0].bl_region_type == "UI" and main[0].bl_category == "Dance"
    import dance_keypose

    dance_keypose.unregister()
    try:
        assert panels.draw_timeline_header not in bpy.types.DOPESHEET_HT_header._dyn_ui_initialize()
    finally:
        dance_keypose.register()


def test_poll_finds_the_armature_the_run_would_find(registered, fresh_blend, make_rig):
    """The button is enabled exactly when the run can pick an armature, and says why not."""
    from dance_keypose.blender import read

    first = make_rig(name="A")
    s = fresh_blend.dance_keypose
    s.mode, s.beat_source = "no_music", "markers"
    fresh_blend.timeline_markers.new("beat", frame=3)
    camera = fresh_blend.camera

    def poll(active):
        bpy.context.view_layer.objects.active = active
        with ui_context():
            with bpy.context.temp_override(active_object=active):
                return bpy.ops.dance_keypose.detect_key_poses.poll()

    assert poll(camera)  # the scene's only armature
    make_rig(name="B")
    assert not poll(camera)  # two armatures, the active object is neither
    with pytest.raises(Exception, match="select the dancer"):
        read.get_armature(fresh_blend, None, active=camera)
    assert poll(first)
    s.armature = camera  # a script can set any object; the field's own search offers armatures only
    assert not poll(first)  # named, but not an armature
    s.armature = bpy.data.objects["B"]
    assert poll(camera)
    bpy.data.objects["B"].name = "Renamed"  # the field follows a rename
    assert poll(camera)


def test_reused_and_adjusted_beats_keep_the_onset_curve(registered, synth_dancer_scene):
    """Detect Beats then Detect Key Poses (reusing the beats) and Adjust Beats do not read the audio
    again, and must not lose the D(t) curve the animator looks at next to the markers."""
    ss = synth_dancer_scene
    scene = ss.scene
    from bpy_extras.anim_utils import action_get_channelbag_for_slot

    def onset_curve():
        obj = bpy.data.objects[scene.dance_keypose.analysis_object]
        ad = obj.animation_data
        fc = action_get_channelbag_for_slot(ad.action, ad.action_slot).fcurves.find('["onset_D"]')
        assert fc is not None, "no onset_D curve"
        return {int(round(k.co[0])): k.co[1] for k in fc.keyframe_points}

    assert run_op(bpy.ops.dance_keypose.detect_beats, ss.armature) == {"FINISHED"}
    tracked = onset_curve()
    assert 0.5 < max(tracked.values()) <= 1.0
    for step in ({"op": bpy.ops.dance_keypose.detect_key_poses},
                 {"op": bpy.ops.dance_keypose.adjust_beats, "tempo": "double"}):
        assert run_op(step.pop("op"), ss.armature, **step) == {"FINISHED"}
        curve = onset_curve()
        assert len(curve) > 100 and curve == pytest.approx({f: tracked[f] for f in curve}, abs=1e-6)
    with ui_context(ss.armature):
        assert bpy.ops.dance_keypose.clear_results() == {"FINISHED"}
    assert run_op(bpy.ops.dance_keypose.detect_beats, ss.armature) == {"FINISHED"}
    scene.dance_keypose.armature = None
    scene.dance_keypose.report_json = ""  # as after a beats-only run: adjusting rewrites markers only
    assert run_op(bpy.ops.dance_keypose.adjust_beats, ss.armature, shift_ms=10.0) == {"FINISHED"}
    assert onset_curve() == pytest.approx(tracked)


# --------------------------------------------------------------------------- issue 21: the animator's afternoon


def _correct_beats_buttons(scene) -> dict:
    """The Correct Beats panel's buttons as drawn: label -> the operator properties the button carries."""
    from types import SimpleNamespace

    from dance_keypose import panels
    from tests.ui import harness

    cls = next(c for c in panels.CLASSES if c.__name__ == "DANCE_PT_VIEW3D_adjust")
    lines = []
    rec = harness.Recorder(lines)
    with harness.ui_context():
        cls.draw(SimpleNamespace(layout=rec), bpy.context)
        harness.flush()
    labels = [line.split('"')[1] for line in lines if line.lstrip().startswith("button")]
    return {label: props for label, (_, props) in zip(labels, rec.operator_calls)}


def test_adjust_buttons_act_once_and_carry_their_argument(registered, synth_dancer_scene):
    """Each click does what its button says, once: Halve halves, a later +10 ms does not halve again (the tempo
    was a sticky setting that acted on every click), and the operator's own properties (what the redo panel
    shows) hold the argument: nothing is read from the panel's settings."""
    from dance_keypose.blender import run

    ss = synth_dancer_scene
    scene = ss.scene
    run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature)
    buttons = _correct_beats_buttons(scene)
    assert buttons == {"Halve": {"tempo": "halve"}, "Double": {"tempo": "double"}, "-10 ms": {"shift_ms": -10.0},
                       "+10 ms": {"shift_ms": 10.0}, "Downbeat Here": {"downbeat_here": True}}
    settings = scene.dance_keypose.bl_rna.properties.keys()
    assert not [k for k in settings if k.startswith("adjust_")]  # no sticky panel value left to act again
    before = run.stored_beats(scene)
    assert run_op(bpy.ops.dance_keypose.adjust_beats, ss.armature, **buttons["Halve"]) == {"FINISHED"}
    halved = run.stored_beats(scene)
    np.testing.assert_allclose(halved.frames, before.frames[0::2])
    fps = scene.render.fps / scene.render.fps_base
    for n in (1, 2):
        assert run_op(bpy.ops.dance_keypose.adjust_beats, ss.armature, **buttons["+10 ms"]) == {"FINISHED"}
        shifted = run.stored_beats(scene)
        assert shifted.frames.size == halved.frames.size  # not halved again
        np.testing.assert_allclose(shifted.frames, halved.frames + n * 0.010 * fps)


def test_show_curves_selects_the_analysis_object_and_frames_it(registered, synth_dancer_scene, capfd):
    ss = synth_dancer_scene
    run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature)
    obj = bpy.data.objects[ss.scene.dance_keypose.analysis_object]
    assert not obj.select_get()  # written unselected: invisible in the Graph Editor until selected
    window = bpy.context.window_manager.windows[0]
    area = next(a for a in window.screen.areas if a.type != "VIEW_3D")
    area.type = "GRAPH_EDITOR"
    capfd.readouterr()
    assert run_op(bpy.ops.dance_keypose.show_curves, ss.armature) == {"FINISHED"}
    assert obj.select_get()
    want = f"Info: Dance: analysis curves of {obj.name!r} selected; framed in the Graph Editor"
    assert want in capfd.readouterr().out
    from bpy_extras.anim_utils import action_get_channelbag_for_slot

    ad = obj.animation_data
    keys = np.array([k.co[:] for fc in action_get_channelbag_for_slot(ad.action, ad.action_slot).fcurves
                     for k in fc.keyframe_points])
    region = next(r for r in area.regions if r.type == "WINDOW")
    (left, bottom), (right, top) = (region.view2d.region_to_view(0, 0),
                                    region.view2d.region_to_view(region.width, region.height))
    lo, hi = keys.min(axis=0), keys.max(axis=0)
    assert left <= lo[0] and right >= hi[0] and bottom <= lo[1] and top >= hi[1]  # every key in view
    assert (right - left) < 1.2 * (hi[0] - lo[0]) and (top - bottom) < 1.5 * (hi[1] - lo[1])  # and framed
    area.type = "PROPERTIES"
    assert run_op(bpy.ops.dance_keypose.show_curves, ss.armature) == {"FINISHED"}
    assert "open a Graph Editor to see them" in capfd.readouterr().out


def test_the_panels_frame_range_is_checked_against_the_take(registered, synth_dancer_scene, capfd):
    """As the command line's: wholly outside is refused (nothing changes), beyond the take is clipped with a
    warning; switching the range on fills in the take's frames."""
    from dance_keypose.blender import read

    ss = synth_dancer_scene
    s = ss.scene.dance_keypose
    first, last = read.take_frame_range(ss.armature, scene=ss.scene)
    s.armature = ss.armature
    s.use_frame_range = True
    assert (s.frame_range_start, s.frame_range_end) == (first, last)  # the take's, not 1-250
    run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature)
    before = snapshot(ss.scene)
    s.frame_range_start, s.frame_range_end = last + 100, last + 500
    with pytest.raises(RuntimeError, match=rf"Frame Range {last + 100}-{last + 500} lies outside the take of "
                                           rf"'Dancer' \(frames {first}-{last}\)"):
        run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature)
    assert snapshot(ss.scene) == before
    s.frame_range_start, s.frame_range_end = last // 2, last + 500
    capfd.readouterr()
    assert run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature) == {"FINISHED"}
    assert (f"Frame Range {last // 2}-{last + 500} reaches beyond the take of 'Dancer' (frames {first}-{last}): "
            f"analysed frames {last // 2}-{last}") in capfd.readouterr().out
    import json

    assert json.loads(s.report_json)["params"]["frame_range"] == [last // 2, last]


def test_beats_from_markers_is_disabled_when_the_only_markers_are_ours(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    run_op(bpy.ops.dance_keypose.detect_beats, ss.armature)
    s = ss.scene.dance_keypose
    assert len(s.owned_markers) and len(ss.scene.timeline_markers) == len(s.owned_markers)
    s.beat_source = "markers"
    with ui_context(ss.armature):
        assert not bpy.ops.dance_keypose.detect_beats.poll()
        with pytest.raises(RuntimeError, match="No timeline markers of yours"):
            bpy.ops.dance_keypose.detect_beats()
    ss.scene.timeline_markers.new("beat", frame=40)
    with ui_context(ss.armature):
        assert bpy.ops.dance_keypose.detect_beats.poll()


def _move_music_to(ss, other):
    """The synthetic scene's sound strip re-created in scene ``other``'s sequencer (same frames)."""
    from dance_keypose.blender import timing

    strip = ss.strip
    se = other.sequence_editor or other.sequence_editor_create()
    new = timing.top_strips(se).new_sound("Music", strip.sound.filepath, 1,
                                          int(timing.strip_value(strip, "frame_start")))
    new.sound_offset = strip.sound_offset
    old = ss.scene.sequence_editor
    timing.top_strips(old).remove(strip)
    return new


def test_the_music_is_found_in_the_sequencer_scene_or_the_chosen_scene(registered, synth_dancer_scene):
    """Blender 5.x keeps the edit in a Sequencer Scene: a take's scene without music uses its strip; the panel's
    Music Scene names the scene when several hold music (the same beats as with the strip beside the take)."""
    from dance_keypose.blender.read import sound

    ss = synth_dancer_scene
    run_op(bpy.ops.dance_keypose.detect_beats, ss.armature)
    want = json.loads(ss.scene.dance_keypose.beats_json)["frames"]
    run_op(bpy.ops.dance_keypose.clear_results, ss.armature)
    edit = bpy.data.scenes.new("Edit")
    edit.render.fps, edit.render.fps_base = ss.scene.render.fps, ss.scene.render.fps_base
    _move_music_to(ss, edit)
    assert sound.music_scene(ss.scene) == ss.scene and not sound.music_strips(ss.scene)
    workspace = bpy.context.window_manager.windows[0].workspace
    if hasattr(workspace, "sequencer_scene"):  # Blender 5.x
        workspace.sequencer_scene = edit
        with ui_context(ss.armature):
            assert bpy.context.sequencer_scene == edit
            assert sound.music_scene(ss.scene) == edit
            assert run_op(bpy.ops.dance_keypose.detect_beats, ss.armature) == {"FINISHED"}
        assert json.loads(ss.scene.dance_keypose.beats_json)["frames"] == want
        workspace.sequencer_scene = None
        run_op(bpy.ops.dance_keypose.clear_results, ss.armature)
    ss.scene.dance_keypose.sound_scene = edit  # the picker (shown when several scenes hold music)
    assert run_op(bpy.ops.dance_keypose.detect_beats, ss.armature) == {"FINISHED"}
    assert json.loads(ss.scene.dance_keypose.beats_json)["frames"] == want

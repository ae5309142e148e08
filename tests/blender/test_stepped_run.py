"""Detect Key Poses and Detect Beats in steps (the modal operators' runs): the same result as the blocking
run, and a cancel at any stage leaves the scene as it was (markers, assets, actions, our previous results)."""

from __future__ import annotations

import json
import time
from types import SimpleNamespace

import bpy
import pytest

from dance_keypose.report import report_dict
from dance_keypose.run_options import RunOptions

from .test_operators import registered, run_op, snapshot, ui_context  # noqa: F401  (fixture)

#: Seconds a test waits for the stepped run before it fails.
STEPPED_TIMEOUT_S = 120.0


def _state(scene) -> dict:
    """:func:`snapshot` and the rest of what we keep on the scene (the report, the key-pose list)."""
    s = scene.dance_keypose
    return {**snapshot(scene), "report": s.report_json, "n_beats": s.n_beats,
            "key_poses": [(k.name, k.frame, k.marker, k.asset, k.label) for k in s.key_poses],
            "analysis": (s.analysis_object, s.analysis_action)}


def _stepper(scene, options, *, beats_only=False, **kwargs):
    from dance_keypose.blender.run.beats_run import BeatsRun
    from dance_keypose.blender.run.key_pose_run import KeyPoseRun
    from dance_keypose.blender.run.stepper import Stepper

    return Stepper(BeatsRun(scene, options) if beats_only else KeyPoseRun(scene, options, **kwargs))


def _tick_until(stepper, stop) -> None:
    end = time.monotonic() + STEPPED_TIMEOUT_S
    while not stop(stepper):
        assert time.monotonic() < end, f"the stepped run did not get there (stage {stepper.stage})"
        stepper.tick()
        time.sleep(0.001)


def test_the_stepped_run_gives_the_blocking_runs_result(registered, synth_dancer_scene):
    from dance_keypose.blender import run

    ss = synth_dancer_scene
    options = RunOptions(armature=ss.armature.name)
    blocking = report_dict(run.detect_key_poses_in_scene(ss.scene, options))
    after_blocking = _state(ss.scene)
    stepper = _stepper(ss.scene, options)
    seen = []
    _tick_until(stepper, lambda st: (seen.append((st.stage, st.text)) or st.done))
    assert stepper.error is None and not stepper.cancelled and stepper.result.written is not None
    assert json.loads(json.dumps(report_dict(stepper.result))) == json.loads(json.dumps(blocking))
    assert _state(ss.scene) == after_blocking  # the same markers, assets, curves and list, by name
    stages = [s for s, _ in seen if s]
    assert list(dict.fromkeys(stages)) == ["take", "music", "analyse", "write"]
    texts = {t for s, t in seen if s == "analyse"}
    assert texts <= {"Finding the beats", "Finding the key poses"} and "Finding the beats" in texts


def test_the_stepped_beats_run_gives_the_blocking_runs_result(registered, synth_dancer_scene):
    from dance_keypose.blender import run

    ss = synth_dancer_scene
    options = RunOptions(beat_names="plain")
    blocking = report_dict(run.detect_beats_in_scene(ss.scene, options))
    after_blocking = _state(ss.scene)
    stepper = _stepper(ss.scene, options, beats_only=True)
    seen = []
    _tick_until(stepper, lambda st: (seen.append((st.stage, st.text)) or st.done))
    assert stepper.error is None and stepper.result.written is not None
    assert json.loads(json.dumps(report_dict(stepper.result))) == json.loads(json.dumps(blocking))
    assert _state(ss.scene) == after_blocking
    assert list(dict.fromkeys(s for s, _ in seen if s)) == ["music", "analyse", "write"]
    assert {t for s, t in seen if s == "analyse"} == {"Finding the beats"}


@pytest.mark.parametrize("beats_only, stage", [(False, "take"), (False, "music"), (False, "analyse"),
                                               (True, "music"), (True, "analyse")])
def test_a_cancel_at_any_stage_leaves_the_scene_as_it_was(beats_only, stage, registered, synth_dancer_scene):
    """Our previous results, the user's marker and everything else stay; nothing new is left anywhere."""
    ss = synth_dancer_scene
    scene = ss.scene
    assert run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature) == {"FINISHED"}
    user = scene.timeline_markers.new("chorus", frame=33)
    user.select = True
    before = _state(scene)
    n_ids = (len(bpy.data.actions), len(bpy.data.objects))
    options = RunOptions(armature=ss.armature.name, write_clips=True, beat_names="plain")
    stepper = _stepper(scene, options, beats_only=beats_only)
    _tick_until(stepper, lambda st: st.stage == stage)
    stepper.cancel()
    assert stepper.text == "Cancelling"
    _tick_until(stepper, lambda st: st.done)
    assert stepper.cancelled and stepper.error is None and stepper.result is None
    if stage == "analyse":  # stopped inside the analysis (at its next progress call), in the worker thread
        assert stepper.run.analysis is None
    assert _state(scene) == before
    assert (len(bpy.data.actions), len(bpy.data.objects)) == n_ids


def test_a_cancel_after_the_writing_started_is_too_late(registered, synth_dancer_scene):
    """The writing step is never cut short: the run finishes, written whole."""
    ss = synth_dancer_scene
    stepper = _stepper(ss.scene, RunOptions(armature=ss.armature.name))
    _tick_until(stepper, lambda st: st.stage == "write")
    stepper.cancel()
    _tick_until(stepper, lambda st: st.done)
    assert not stepper.cancelled and stepper.result.written is not None
    assert len(ss.scene.dance_keypose.key_poses) == stepper.result.key_pose_frames().size > 0


def test_an_error_in_a_step_is_handed_to_the_operator(registered, synth_dancer_scene, tmp_path):
    from dance_keypose.core.errors import DanceKeyposeError

    ss = synth_dancer_scene
    before = _state(ss.scene)
    ss.strip.sound.filepath = str(tmp_path / "gone.flac")
    stepper = _stepper(ss.scene, RunOptions(armature=ss.armature.name))
    _tick_until(stepper, lambda st: st.done)
    assert isinstance(stepper.error, DanceKeyposeError) and stepper.stage == "music"
    assert not stepper.cancelled and stepper.result is None
    assert _state(ss.scene) == before


def test_invoke_without_an_event_loop_runs_the_blocking_run(registered, synth_dancer_scene):
    """Background Blender has no event loop for a modal run: a click (INVOKE_DEFAULT) runs it at once."""
    ss = synth_dancer_scene
    with ui_context(ss.armature):
        assert bpy.ops.dance_keypose.detect_beats("INVOKE_DEFAULT") == {"FINISHED"}
        assert ss.scene.dance_keypose.n_beats > 0 and not len(ss.scene.dance_keypose.key_poses)
        assert bpy.ops.dance_keypose.detect_key_poses("INVOKE_DEFAULT") == {"FINISHED"}
    assert len(ss.scene.dance_keypose.key_poses) > 0


def _modal_op(stepper):
    """The modal operator's logic (:class:`dance_keypose.modal_run.ModalRunMixin`) outside Blender's event
    loop, which the bpy module does not run: its reports are recorded."""
    from dance_keypose.modal_run import ModalRunMixin

    class ModalOp(ModalRunMixin):
        def __init__(self):
            self.reports, self._stepper, self._notes, self._timer = [], stepper, (), None

        def report(self, level, text):
            self.reports.append((set(level), text))

    return ModalOp()


def _modal_until_done(op, context, events=()):
    end, events = time.monotonic() + STEPPED_TIMEOUT_S, list(events)
    while True:
        event = events.pop(0) if events else SimpleNamespace(type="TIMER", value="NOTHING")
        outcome = op.modal(context, event)
        if outcome != {"RUNNING_MODAL"}:
            return outcome
        assert time.monotonic() < end
        time.sleep(0.001)


def test_the_modal_operator_reports_once_and_esc_cancels(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    options = RunOptions(armature=ss.armature.name)
    context = SimpleNamespace(window_manager=bpy.context.window_manager, workspace=bpy.context.workspace)
    op = _modal_op(_stepper(ss.scene, options))
    assert _modal_until_done(op, context) == {"FINISHED"}
    assert len(op.reports) == 1 and op.reports[0][1].startswith("Dance: ") and "key poses" in op.reports[0][1]
    before = _state(ss.scene)
    esc = SimpleNamespace(type="ESC", value="PRESS")
    op = _modal_op(_stepper(ss.scene, options))
    assert _modal_until_done(op, context, [SimpleNamespace(type="TIMER", value="NOTHING"), esc]) == {"CANCELLED"}
    assert op.reports == [({"WARNING"}, "Dance: cancelled; nothing was written")]
    assert _state(ss.scene) == before

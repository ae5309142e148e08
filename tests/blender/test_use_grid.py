"""Alternatives, not silence (issue 19): after Detect Key Poses the Results draw the grid in use and why,
and the run's other grids as buttons; ``dance_keypose.use_grid`` refines again on one of them (no audio
read, the grid not chosen again), replaces only ours, is one undo step, and a bad index changes nothing."""

from __future__ import annotations

import json
import re

import bpy
import numpy as np
import pytest

from tests.ui import harness

from .test_operators import registered, snapshot, ui_context  # noqa: F401  (fixture)


def _beat_frames(scene) -> np.ndarray:
    ours = {i.name for i in scene.dance_keypose.owned_markers}
    return np.sort([m.frame for m in scene.timeline_markers if m.name in ours and not m.name.startswith("dkp_key")])


def _detect(ss) -> dict:
    with ui_context(ss.armature):
        assert bpy.ops.dance_keypose.detect_key_poses() == {"FINISHED"}
    return json.loads(ss.scene.dance_keypose.report_json)


def _results_panel(scene) -> str:
    text = harness.draw_state("test")
    return text.split('== Panel "Results"', 1)[1].split("== Timeline header", 1)[0]


def _state(scene) -> dict:
    s = scene.dance_keypose
    return {**snapshot(scene), "grid_index": s.grid_index, "report": s.report_json,
            "key_poses": [(k.frame, k.label) for k in s.key_poses],
            "grids": [(g.tempo_bpm, g.meter, g.how, g.beats_json) for g in s.grids]}


def test_the_run_keeps_its_grid_and_alternatives_and_the_results_draw_them(registered, synth_dancer_scene):
    from dance_keypose.blender.run.grids import MAX_SHOWN

    ss = synth_dancer_scene
    report = _detect(ss)
    s = ss.scene.dance_keypose
    record = report["beat_check"]["alternatives"]
    assert 2 <= len(s.grids) <= 1 + MAX_SHOWN and s.grid_index == 0
    assert s.grids[0].how == "chosen" and s.grids[0].beats_json == s.beats_json
    for g in list(s.grids)[1:]:  # each one of the decision's alternatives, with its own beats
        assert any(abs(g.tempo_bpm / a["tempo_bpm"] - 1.0) < 0.02 and g.meter == (a["meter"] or 0) for a in record)
        beats = json.loads(g.beats_json)
        assert len(beats["frames"]) >= 2 and beats["check"]["decided_by"] == "you"
    assert {g.how for g in s.grids} >= {"chosen", "doubled"}
    drawn = _results_panel(ss.scene)
    line = re.search(r'label "(\d+ BPM[^"]*)"  \(TIME\)', drawn)
    assert line and line[1].startswith(f"{s.grids[0].tempo_bpm:.0f} BPM") and len(line[1]) <= 44
    buttons = re.findall(r'button "([^"]+)" -> dance_keypose\.use_grid index=(\d+) \[enabled\]', drawn)
    assert [int(i) for _, i in buttons] == list(range(1, len(s.grids)))
    assert all(text.startswith("Use ") for text, _ in buttons) and len({t for t, _ in buttons}) == len(buttons)


def test_use_grid_refines_on_another_tempo_in_one_undo_step_and_spares_the_user(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    scene = ss.scene
    scene.timeline_markers.new("drop", frame=40)
    before_report = _detect(ss)
    s = scene.dance_keypose
    index = next(i for i, g in enumerate(s.grids) if g.how == "doubled")
    chosen_frames, after_detect = _beat_frames(scene), _state(scene)
    fps = scene.render.fps / scene.render.fps_base
    with ui_context(ss.armature):
        bpy.ops.ed.undo_push(message="before Use")
        assert bpy.ops.dance_keypose.use_grid(index=index) == {"FINISHED"}
        bpy.ops.ed.undo_push(message="Use Grid")  # background mode: operators push no undo step
        scene = bpy.context.scene
        s = scene.dance_keypose
        frames, report = _beat_frames(scene), json.loads(s.report_json)
        # the beat markers follow the other tempo: twice the beats, half the interval, plainly named
        assert frames.size == 2 * chosen_frames.size - 1
        assert np.median(np.diff(frames)) == pytest.approx(60.0 * fps / s.grids[index].tempo_bpm, abs=1.0)
        assert report["tempo_bpm"] == pytest.approx(2 * before_report["tempo_bpm"], rel=1e-6)
        assert report["meter"] is None and report["beat_check"]["decided_by"] == "you"
        beat_names = [i.name for i in s.owned_markers if not i.name.startswith("dkp_key")]
        assert len(beat_names) == frames.size and all(re.fullmatch(r"dkp_beat_\d{3}", n) for n in beat_names)
        # the key poses were refined on the new grid: every beat decided again, each key pose on one of its beats
        assert len(report["beats"]) == frames.size != len(before_report["beats"])
        assert {k["frame"] for k in report["key_poses"]} <= {round(b["frame"]) for b in report["beats"]}
        # the user's marker and Action untouched; the grids stay, this one in use, the run's choice a button
        assert ("drop", 40) in {(m.name, m.frame) for m in scene.timeline_markers}
        assert snapshot(scene)["takes"] == after_detect["takes"]
        assert [g.beats_json for g in s.grids] == [g for *_, g in after_detect["grids"]] and s.grid_index == index
        drawn = _results_panel(scene)
        assert re.search(r'button "Back to [^"]+" -> dance_keypose\.use_grid index=0 \[enabled\]', drawn)
        assert f"use_grid index={index} " not in drawn and "your choice" in drawn
        bpy.ops.ed.undo()
        assert _state(bpy.context.scene) == after_detect
        bpy.ops.ed.redo()
        assert bpy.context.scene.dance_keypose.grid_index == index
        assert bpy.ops.dance_keypose.use_grid(index=0) == {"FINISHED"}  # back to the run's own choice
    s = bpy.context.scene.dance_keypose
    back = json.loads(s.report_json)
    assert s.grid_index == 0 and np.array_equal(_beat_frames(bpy.context.scene), chosen_frames)
    assert [k["frame"] for k in back["key_poses"]] == [k["frame"] for k in before_report["key_poses"]]
    assert back["beat_check"]["grid_why"] == before_report["beat_check"]["grid_why"]


def test_a_bad_index_is_refused_with_a_clear_error_and_changes_nothing(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    _detect(ss)
    before = _state(ss.scene)
    n = len(ss.scene.dance_keypose.grids)
    with ui_context(ss.armature):
        for bad in (n, -1):
            with pytest.raises(RuntimeError, match=rf"No grid {bad}: the last run kept {n} .*nothing was changed"):
                bpy.ops.dance_keypose.use_grid(index=bad)
    assert _state(ss.scene) == before


def test_without_kept_grids_the_button_is_disabled_and_says_why(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    with ui_context(ss.armature):
        assert not bpy.ops.dance_keypose.use_grid.poll()
        _detect(ss)
        assert bpy.ops.dance_keypose.use_grid.poll()
        assert bpy.ops.dance_keypose.clear_results() == {"FINISHED"}
        assert not bpy.ops.dance_keypose.use_grid.poll() and not len(ss.scene.dance_keypose.grids)

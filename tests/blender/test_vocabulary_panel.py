"""The panel's Move Vocabulary (issue 20): two takes through the operator share one file, a ``//`` path is the
.blend's, the Results say what the take did with the file, and a bad file is refused with nothing changed."""

from __future__ import annotations

import dataclasses
import json
from collections import Counter
from types import SimpleNamespace

import bpy
import numpy as np
import pytest

from .test_operators import RecordingLayout, registered, run_op, snapshot, ui_context  # noqa: F401  (fixture)

FLOW = {"name": "flow_salsa", "seed": 0, "fps": 60.0, "sr": 16000, "n_beats": None}
#: The first take: 20 % to 90 % of the dance, so its figures come in another order than the whole take's
#: (its own labels would name them otherwise) and it lacks the lead-in and lead-out.
FIRST_PART = (0.2, 0.9)


@pytest.fixture(autouse=True)
def _fresh_file_after():
    yield
    bpy.ops.wm.read_homefile(use_factory_startup=True)


def _moves_settings(scene, armature, *, part=None, clips=True):
    s = scene.dance_keypose
    s.mode, s.write_clips, s.armature = "moves", clips, armature
    if part is not None:
        s.use_frame_range = True  # filled in with the take's frames
        first, last = s.frame_range_start, s.frame_range_end
        s.frame_range_start, s.frame_range_end = (int(first + f * (last - first)) for f in part)
    return s


def _figures(report, scenario, frame0) -> dict:
    """The true figure (move) of each segment's middle -> the label the run gave it (one label per figure)."""
    plan, fps = scenario.plan, scenario.take.fps
    seen = {}
    for seg in report["segments"]:
        mid = (sum(seg["frames"]) / 2 - frame0) / fps
        k = int(np.searchsorted(plan.boundary_times_s, mid)) - 1
        figure = int(plan.move_order[k]) if 0 <= k < len(plan.move_order) else -1  # -1: lead-in or lead-out
        seen.setdefault(figure, Counter())[seg["label"]] += 1
    return {figure: labels.most_common(1)[0][0] for figure, labels in seen.items()}


def _another_dancer(tmp_path):
    """The same dance by a dancer of another build, at 50 fps with more noise: the whole take, in a new file."""
    from dance_keypose_synth import variants
    from dance_keypose_synth.flow import make_flow_scenario
    from dance_keypose_synth.scene import build_scene_from_scenario

    bpy.ops.wm.read_homefile(use_factory_startup=True)
    sc = make_flow_scenario("flow_salsa", seed=0, fps=50.0, sr=16000, noise_deg=2.5)
    sc = dataclasses.replace(sc, take=variants.reproportion(sc.take, arms=0.95, legs=1.06, trunk=0.94))
    arm, _ = build_scene_from_scenario(sc, workdir=tmp_path / "second", scene=bpy.context.scene)
    return bpy.context.scene, arm, sc


def _results_lines(scene, armature) -> list[str]:
    from dance_keypose import panels

    calls = []

    class Labels(RecordingLayout):
        def label(self, text="", **kwargs):
            calls.append(("label", text))

        def row(self, **kwargs):
            return Labels(self.calls)

        column = box = grid_flow = row

    panels._draw_results(SimpleNamespace(layout=Labels(calls)), SimpleNamespace(scene=scene, active_object=armature))
    return [text for kind, text in calls if kind == "label"]


@pytest.mark.parametrize("synth_dancer_scene", [FLOW], indirect=True)
def test_two_takes_through_the_panel_name_each_figure_alike_and_the_file_grows(registered, synth_dancer_scene,
                                                                              tmp_path):
    from dance_keypose.vocabulary_panel import vocabulary_line

    ss = synth_dancer_scene
    path = tmp_path / "moves.json"
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "first.blend"))
    s = _moves_settings(ss.scene, ss.armature, part=FIRST_PART)
    s.vocabulary = "//moves.json"  # beside the saved .blend
    assert run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature) == {"FINISHED"}
    first = json.loads(s.report_json)
    doc = json.loads(path.read_text())
    names = [e["name"] for e in doc["entries"]]
    n1 = len(first["segments"])
    assert first["vocabulary"] == {"file": str(path), "entries": len(names), "added": names,
                                   "segments_matched": 0, "segments_added": n1}  # a new file: every figure new
    assert sorted(first["label_counts"]) == names
    line = vocabulary_line(first)
    assert line == f"moves.json: {len(names)} entries, 0 matched, {n1} new" and len(line) <= 44
    assert line in _results_lines(ss.scene, ss.armature)
    named = _figures(first, ss.scenario, ss.scene.frame_start)
    assert -1 not in named and len(set(named.values())) == len(named) >= 4  # one name per figure

    scene, arm, sc = _another_dancer(tmp_path)
    s = _moves_settings(scene, arm)
    s.vocabulary = str(path)  # the same file, named in full this time
    assert run_op(bpy.ops.dance_keypose.detect_key_poses, arm) == {"FINISHED"}
    second = json.loads(s.report_json)
    again = _figures(second, sc, scene.frame_start)
    assert {f: again[f] for f in named} == named  # the same figure, the same name in both takes
    assert second["segments"][0]["label"] != "A"  # its own labels would start at A (the lead-in, new here)
    doc2 = json.loads(path.read_text())
    names2 = [e["name"] for e in doc2["entries"]]
    use = second["vocabulary"]
    assert names2[:len(names)] == names and use["added"] == names2[len(names):] == [again[-1]]  # the lead-in
    assert use["entries"] == len(names2) == len(names) + 1
    matched = sum(seg["label"] in names for seg in second["segments"])
    assert (use["segments_matched"], use["segments_added"]) == (matched, len(second["segments"]) - matched)
    assert matched >= len(second["segments"]) - 3 > 0
    old = {e["name"]: e["count"] for e in doc["entries"]}
    assert all(e["count"] > old[e["name"]] for e in doc2["entries"] if e["name"] in old)  # seen again
    # what the run wrote carries the vocabulary's names: key markers, pose assets' move tags, clips
    labels = [k["label"] for k in second["key_poses"]]
    markers = sorted(m.name for m in scene.timeline_markers if m.name.startswith("dkp_key_"))
    assert [m.split(" ", 1)[1] for m in markers] == labels
    tags = {t.name for a in bpy.data.actions if a.asset_data is not None for t in a.asset_data.tags}
    assert {t for t in tags if t.startswith("move ")} == {f"move {lab}" for lab in labels if lab}
    clips = [st.name for st in arm.animation_data.nla_tracks[s.clips_track].strips]
    assert [c.split()[1] for c in clips] == [seg["label"] for seg in second["segments"]]


@pytest.mark.parametrize("synth_dancer_scene", [FLOW], indirect=True)
def test_a_relative_path_in_an_unsaved_file_is_refused_and_detect_beats_ignores_it(registered, synth_dancer_scene,
                                                                                  tmp_path):
    ss = synth_dancer_scene
    assert not bpy.data.filepath
    s = _moves_settings(ss.scene, ss.armature)
    s.vocabulary = "//moves.json"
    before = snapshot(ss.scene)
    with pytest.raises(RuntimeError, match=r"Error: Move Vocabulary //moves\.json is relative to the \.blend file "
                                           r"\(//\), which is not saved yet: save the file first"):
        run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature)
    assert snapshot(ss.scene) == before
    from dance_keypose.blender.properties import to_run_options

    assert to_run_options(s, vocabulary=False).vocabulary is None
    assert run_op(bpy.ops.dance_keypose.detect_beats, ss.armature) == {"FINISHED"}  # names no moves
    s.vocabulary = ""
    assert to_run_options(s).vocabulary is None  # empty: the take's own labels, as before


def _corrupt(path, doc):
    path.write_text(json.dumps(doc)[:200])
    return r"The Move Vocabulary .*moves\.json is not a JSON file \(.*\); it was left as it is"


def _folder(path, doc):
    path.mkdir()
    return r"The Move Vocabulary .*moves\.json is a folder: choose a \.json file"


def _other_kind(path, doc):
    path.write_text(json.dumps({**doc, "kind": "something.else"}))
    return r"The Move Vocabulary .*moves\.json: not a dance_keypose move vocabulary"


def _other_schema(path, doc):
    path.write_text(json.dumps({**doc, "schema": 99}))
    return r"move vocabulary schema 99 is not 1: rebuild it with this version \(a new Move Vocabulary file\)"


def _other_rig(path, doc):
    path.write_text(json.dumps({**doc, "dims": ["x"] * len(doc["dims"])}))
    return r"The Move Vocabulary was built from takes with other joints or samples"


def _no_folder(path, doc):
    return r"The Move Vocabulary's folder .*nowhere does not exist"


BAD_FILES = {"corrupt": _corrupt, "a folder": _folder, "another kind": _other_kind,
             "another schema": _other_schema, "another rig": _other_rig, "no folder": _no_folder}


@pytest.mark.parametrize("case", list(BAD_FILES))
@pytest.mark.parametrize("synth_dancer_scene", [FLOW], indirect=True)
def test_a_bad_vocabulary_is_refused_in_the_panels_words_and_nothing_changes(case, registered, synth_dancer_scene,
                                                                            tmp_path):
    ss = synth_dancer_scene
    s = _moves_settings(ss.scene, ss.armature, clips=False)
    good = tmp_path / "good.json"
    s.vocabulary = str(good)
    assert run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature) == {"FINISHED"}  # our previous results
    ss.scene.timeline_markers.new("chorus", frame=33)  # and a marker of the user's
    folder = tmp_path / ("nowhere" if case == "no folder" else "bad")
    if case != "no folder":
        folder.mkdir()
    path = folder / "moves.json"
    message = BAD_FILES[case](path, json.loads(good.read_text()))
    files = {p: (p.read_bytes() if p.is_file() else None) for p in tmp_path.rglob("*")}
    s.vocabulary = str(path)
    before = snapshot(ss.scene)
    with pytest.raises(RuntimeError, match=message):
        run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature)
    assert snapshot(ss.scene) == before
    assert {p: (p.read_bytes() if p.is_file() else None) for p in tmp_path.rglob("*")} == files  # nothing written


def test_the_results_line_fits_a_sidebar_and_says_nothing_without_a_vocabulary():
    from dance_keypose.vocabulary_panel import LINE_CHARS, vocabulary_line

    use = {"file": "/takes/" + "salsa_festival_2026_all_dancers_" * 3 + ".json", "entries": 1,
           "segments_matched": 12, "segments_added": 3}
    line = vocabulary_line({"vocabulary": use})
    assert len(line) == LINE_CHARS and line.startswith("salsa_fe") and "\u2026" in line
    assert line.endswith("_.json: 1 entry, 12 matched, 3 new")
    assert vocabulary_line({}) == vocabulary_line({"vocabulary": None}) == ""


@pytest.mark.parametrize("synth_dancer_scene", [FLOW], indirect=True)
def test_running_the_same_take_again_does_not_count_its_moves_twice(registered, synth_dancer_scene, tmp_path):
    ss = synth_dancer_scene
    path = tmp_path / "moves.json"
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "take.blend"))
    s = _moves_settings(ss.scene, ss.armature)
    s.vocabulary = str(path)
    assert run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature) == {"FINISHED"}
    first = json.loads(path.read_text())
    assert run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature) == {"FINISHED"}  # the take again
    again = json.loads(path.read_text())
    counts = [(e["name"], e["count"], len(e["vectors"])) for e in first["entries"]]
    assert [(e["name"], e["count"], len(e["vectors"])) for e in again["entries"]] == counts
    take = f"{tmp_path / 'take.blend'}:{ss.scene.name}/{ss.armature.name}"
    assert all(e["per_source"] == {take: e["count"]} for e in again["entries"])

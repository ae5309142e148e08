"""The structure as CSV for other tools: the pure writer from the report dict, and File > Export."""

from __future__ import annotations

import csv
import json

import bpy

from dance_keypose.report_csv import COLUMNS, csv_rows, csv_text
from tests.ui.harness import ui_context

REPORT = {
    "beats": [{"frame": 10.4, "audio_s": 0.5, "bar": 1, "beat_in_bar": 1, "marker": "dkp 1.1 [1]"},
              {"frame": 20.0, "audio_s": 0.9, "bar": 1, "beat_in_bar": 2, "marker": "dkp 1.2"},
              {"frame": 30.0, "audio_s": 1.3, "bar": None, "beat_in_bar": 0, "marker": "dkp_beat_003"}],
    "key_poses": [{"frame": 20, "label": "A", "asset": "Rig key 01 @ f20"}],
    "segments": [{"frames": [1, 20], "label": "A"}, {"frames": [21, 40], "label": "B"}],
}


def test_the_rows_of_a_known_report():
    assert csv_text(REPORT).splitlines() == [
        ",".join(COLUMNS),
        "beat,1,10.4,,0.5,1,1,,dkp 1.1 [1]",
        "beat,2,20.0,,0.9,1,2,,dkp 1.2",
        "beat,3,30.0,,1.3,,,,dkp_beat_003",
        "bar,1,10.4,,0.5,1,1,,dkp 1.1 [1]",
        "key_pose,1,20,,,,,A,Rig key 01 @ f20",
        "move,1,1,20,,,,A,",
        "move,2,21,40,,,,B,",
    ]
    assert csv_rows({}) == []


def test_file_export_writes_the_last_runs_structure(registered, synth_dancer_scene, tmp_path):
    ss = synth_dancer_scene
    ss.scene.dance_keypose.meter = "4"  # bars to export: 12 beats are too few for the meter to be heard
    with ui_context(ss.armature):
        assert not bpy.ops.dance_keypose.export_csv.poll()  # nothing to export yet
        assert bpy.ops.dance_keypose.detect_key_poses() == {"FINISHED"}
        path = tmp_path / "take.csv"
        assert bpy.ops.dance_keypose.export_csv(filepath=str(path)) == {"FINISHED"}
    report = json.loads(ss.scene.dance_keypose.report_json)
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    by_kind = {k: [r for r in rows if r["kind"] == k] for k in ("beat", "bar", "key_pose", "move")}
    assert [float(r["frame"]) for r in by_kind["beat"]] == [b["frame"] for b in report["beats"]]
    assert [(int(r["frame"]), r["label"]) for r in by_kind["key_pose"]] == [
        (k["frame"], k["label"]) for k in report["key_poses"]]
    moves = [[int(r["frame"]), int(r["end_frame"])] for r in by_kind["move"]]
    assert moves == [s["frames"] for s in report["segments"]]
    assert len(by_kind["bar"]) == sum(b["beat_in_bar"] == 1 for b in report["beats"]) > 0
    assert len(rows) == sum(len(v) for v in by_kind.values())
    menu = bpy.types.TOPBAR_MT_file_export._dyn_ui_initialize()
    from dance_keypose import panels

    assert menu.count(panels.draw_export_menu) == 1

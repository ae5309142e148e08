"""A move vocabulary file through the real run (RunOptions.vocabulary, ``--vocabulary``): issue 20."""

from __future__ import annotations

import json

import bpy
import pytest

from dance_keypose.core.params import KeyPoseParams
from dance_keypose.report import report_dict
from dance_keypose.run_options import RunOptions

from .test_operators import registered  # noqa: F401  (fixture)

FLOW = {"name": "flow_salsa", "seed": 0, "fps": 60.0, "sr": 16000, "n_beats": None}


@pytest.fixture(autouse=True)
def _fresh_file_after():
    yield
    bpy.ops.wm.read_homefile(use_factory_startup=True)


@pytest.mark.parametrize("synth_dancer_scene", [FLOW], indirect=True)
def test_two_runs_share_one_vocabulary_and_the_report_names_each_entry(registered, synth_dancer_scene, tmp_path):
    from dance_keypose.blender import run

    ss = synth_dancer_scene
    path = tmp_path / "vocab.json"
    options = RunOptions(armature=ss.armature.name, keypose=KeyPoseParams(mode="moves"), vocabulary=str(path))
    first = report_dict(run.detect_key_poses_in_scene(ss.scene, options))
    doc = json.loads(path.read_text())
    names = [e["name"] for e in doc["entries"]]
    assert doc["kind"] == "dance_keypose.vocabulary" and doc["schema"] == 1
    moves = [s for s in first["segments"] if "parts" not in s]
    assert moves and all(s["vocabulary"]["entry"] == s["label"] and s["vocabulary"]["entry"] in names
                         for s in moves)
    again = report_dict(run.detect_key_poses_in_scene(ss.scene, options))
    assert [s["label"] for s in again["segments"]] == [s["label"] for s in first["segments"]]
    assert [e["name"] for e in json.loads(path.read_text())["entries"]] == names  # nothing new the second time
    markers = sorted(m.name for m in ss.scene.timeline_markers if m.name.startswith("dkp_key_"))
    assert [m.split(" ", 1)[1] for m in markers] == [k["label"] for k in again["key_poses"]]

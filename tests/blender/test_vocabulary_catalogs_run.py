"""Two takes sharing one move vocabulary through the real run (issue 20): their pose assets fill one catalog
per entry in the library folder's catalog file, their clips carry the entries' names; another vocabulary or
none moves the assets on, leaving no stale catalog assigned."""

from __future__ import annotations

import json

import bpy
import pytest

from dance_keypose.blender import write
from dance_keypose.blender.write.catalogs import catalog_path
from dance_keypose.blender.write.pose_assets import vocabulary_entry
from dance_keypose.core.params import KeyPoseParams
from dance_keypose.report import report_dict
from dance_keypose.run_options import RunOptions
from dance_keypose_synth.scene import build_scene_from_scenario

from .test_operators import registered  # noqa: F401  (fixture)

FLOW = {"name": "flow_salsa", "seed": 0, "fps": 60.0, "sr": 16000, "n_beats": None}


@pytest.fixture(autouse=True)
def _fresh_file_after():
    yield
    bpy.ops.wm.read_homefile(use_factory_startup=True)


def _run(armature, vocabulary=None) -> dict:
    from dance_keypose.blender import run

    options = RunOptions(
        armature=armature.name,
        keypose=KeyPoseParams(mode="moves"),
        write_clips=True,
        vocabulary=None if vocabulary is None else str(vocabulary),
    )
    return report_dict(run.detect_key_poses_in_scene(bpy.context.scene, options))


def _catalogs(folder) -> dict[str, str]:
    """UUID -> catalog path of the catalog file in ``folder`` (each UUID defined once)."""
    rows = [
        line.split(":")
        for line in (folder / write.CATALOG_FILE).read_text().splitlines()
        if ":" in line and not line.startswith("#")
    ]
    assert len({r[0] for r in rows}) == len(rows)
    return {r[0]: r[1] for r in rows}


def _assets(report) -> list[tuple[str, str | None, str]]:
    """(take, label, catalog UUID) of each key pose's asset."""
    out = []
    for key in report["key_poses"]:
        action = bpy.data.actions[key["asset"]]
        assert action["dance_keypose_take"] in {t.name for t in action.asset_data.tags}  # the take stays findable
        out.append((action["dance_keypose_take"], key["label"], action.asset_data.catalog_id))
    return out


def _clip_names(armature) -> list[str]:
    return [s.name for s in armature.animation_data.nla_tracks[write.TRACK_PREFIX].strips]


def _check_clips(report, armature, entries) -> list[str]:
    """The clips are named after the segments' labels, which are the vocabulary's entries."""
    names = _clip_names(armature)
    assert names == [write.clip_name(s["label"], n + 1) for n, s in enumerate(report["segments"])]
    assert all(set(s["label"].split("+")) <= set(entries) for s in report["segments"])
    return names


def _second_take(scenario, workdir):
    """The same dance in a new file, its take named otherwise (a second take of the same figures)."""
    bpy.ops.wm.read_homefile(use_factory_startup=True)
    armature, _ = build_scene_from_scenario(scenario, workdir=workdir, scene=bpy.context.scene)
    armature.animation_data.action.name = "second take"
    return armature


@pytest.mark.parametrize("synth_dancer_scene", [FLOW], indirect=True)
def test_two_takes_fill_one_catalog_per_entry_and_name_their_clips_after_it(registered, synth_dancer_scene, tmp_path):
    ss = synth_dancer_scene
    lib, vocab = tmp_path / "library", tmp_path / "salsa.json"
    lib.mkdir()
    bpy.ops.wm.save_as_mainfile(filepath=str(lib / "take1.blend"))
    first = _run(ss.armature, vocab)
    entries = [e["name"] for e in json.loads(vocab.read_text())["entries"]]
    clips = _check_clips(first, ss.armature, entries)
    bpy.ops.wm.save_mainfile()  # save_pre defines the catalogs beside it
    one = _assets(first)
    assert any(label for _, label, _ in one)

    armature = _second_take(ss.scenario, tmp_path / "two")
    bpy.ops.wm.save_as_mainfile(filepath=str(lib / "take2.blend"))
    second = _run(armature, vocab)
    assert [e["name"] for e in json.loads(vocab.read_text())["entries"]] == entries  # the same figures
    assert _check_clips(second, armature, entries) == clips  # the same figure, the same clip name
    bpy.ops.wm.save_mainfile()
    two = _assets(second)

    cats = _catalogs(lib)
    for take, label, catalog_id in one + two:
        want = catalog_path(take, vocabulary="salsa", entry=vocabulary_entry(label, "moves"))
        assert cats[catalog_id] == want
        assert want.startswith(f"{write.CATALOG_ROOT}/salsa moves/") == bool(label)
    # one catalog per entry, holding the key poses of both takes
    labelled = {(label, cid) for _, label, cid in one + two if label}
    assert len({cid for _, cid in labelled}) == len({vocabulary_entry(lab, "moves") for lab, _ in labelled})
    assert {(lab, cid) for _, lab, cid in one if lab} == {(lab, cid) for _, lab, cid in two if lab}

    # run again with another vocabulary, then with none: no asset keeps a catalog of the one before
    third = _run(armature, tmp_path / "tango.json")
    bpy.ops.wm.save_mainfile()
    cats = _catalogs(lib)
    paths = [cats[cid] for _, _, cid in _assets(third)]
    assert paths and not any(p.startswith(f"{write.CATALOG_ROOT}/salsa moves/") for p in paths)
    tango, take = f"{write.CATALOG_ROOT}/tango moves/", f"{write.CATALOG_ROOT}/second take"
    assert all(p.startswith(tango) or p == take for p in paths)
    _check_clips(third, armature, [e["name"] for e in json.loads((tmp_path / "tango.json").read_text())["entries"]])
    plain = _run(armature)
    bpy.ops.wm.save_mainfile()
    cats = _catalogs(lib)
    assert {cats[cid] for _, _, cid in _assets(plain)} == {f"{write.CATALOG_ROOT}/second take"}
    ours = [a for a in bpy.data.actions if a.get("dance_keypose_owned") and a.asset_data]
    assert ours and not any("dance_keypose_entry" in a or "dance_keypose_vocabulary" in a for a in ours)

"""Pose-asset catalogs that follow a move vocabulary (issue 20): one catalog per entry, shared by every
take of the vocabulary (``Dance Key Poses/<vocabulary> moves/<entry>``); the take stays in the tags."""

from __future__ import annotations

import uuid

import bpy
import pytest

from dance_keypose.blender import write
from dance_keypose.blender.write.catalogs import (
    ENTRY_KEY,
    VOCABULARY_KEY,
    asset_catalog_path,
    catalog_path,
    take_problems,
    vocabulary_name,
)
from dance_keypose.blender.write.pose_assets import vocabulary_entry

ROOT = write.CATALOG_ROOT


@pytest.fixture(autouse=True)
def _fresh_file_after():
    yield
    bpy.ops.wm.read_homefile(use_factory_startup=True)


def _specs(labels):
    return [
        write.KeyPoseSpec(n + 1, 5 + 4 * n, (1 + 4 * n, 5 + 4 * n), label=lab, label_count=1 if lab else 0)
        for n, lab in enumerate(labels)
    ]


def _cats(folder) -> dict[str, str]:
    """catalog path -> UUID of the catalog file in ``folder``."""
    text = (folder / write.CATALOG_FILE).read_text()
    rows = [line.split(":") for line in text.splitlines() if ":" in line and not line.startswith("#")]
    return {row[1]: row[0] for row in rows}


def test_entry_names_and_paths():
    assert vocabulary_name("/x/moves/salsa.json") == "salsa" and vocabulary_name("salsa") == "salsa"
    assert catalog_path("Take") == f"{ROOT}/Take"
    assert catalog_path("Take", vocabulary="salsa", entry="B") == f"{ROOT}/salsa moves/B"
    assert catalog_path("Take", vocabulary="salsa") == f"{ROOT}/Take"  # no entry: the take's
    # a take named like the vocabulary file keeps its catalog beside the figures' folder, not above it
    assert not catalog_path("T", vocabulary="salsa", entry="A").startswith(catalog_path("salsa") + "/")
    # a renamed entry keeps to one path component, as Blender's catalog paths want
    assert catalog_path("T", vocabulary="a:b", entry=" cross/body ") == f"{ROOT}/a-b moves/cross-body"
    assert vocabulary_entry("C", "moves") == "C" and vocabulary_entry(None, "moves") is None
    assert vocabulary_entry("A+B", "moves") == "A" and vocabulary_entry("A+B", "paper") == "B"


def test_two_takes_share_the_entrys_catalog_and_keep_their_take_tag(make_rig):
    obj = make_rig(n_keys=4)
    scene = obj.users_scene[0]
    one = write.write_pose_assets(
        scene, obj, _specs(["A", "B", None]), take_name="Take 1", mode="moves", vocabulary="/v/salsa.json"
    )
    two = write.write_pose_assets(
        scene, obj, _specs(["B", "A+C"]), take_name="Take 2", mode="moves", vocabulary="/elsewhere/salsa.json"
    )
    data = {n: bpy.data.actions[n].asset_data for n in one + two}
    ids = {n: d.catalog_id for n, d in data.items()}
    want = {
        lab: str(uuid.uuid5(uuid.UUID("6d1b7f5e-2b0a-4c57-9a4e-0d4e1b3c9a11"), f"{ROOT}/salsa moves/{lab}"))
        for lab in "AB"
    }
    assert ids[one[0]] == ids[two[1]] == want["A"] == write.catalog_for("x", vocabulary="salsa", entry="A")
    assert ids[one[1]] == ids[two[0]] == want["B"]
    assert ids[one[2]] == write.catalog_for("Take 1")  # no label: the take's catalog
    assert len(set(ids.values())) == 3
    for names, take in ((one, "Take 1"), (two, "Take 2")):
        for n in names:
            assert take in {t.name for t in data[n].tags} and f"take '{take}'" in data[n].description
    action = bpy.data.actions[two[1]]
    assert action[VOCABULARY_KEY] == data[two[1]][VOCABULARY_KEY] == "salsa"
    assert action[ENTRY_KEY] == data[two[1]][ENTRY_KEY] == "A" and action["dance_keypose_label"] == "A+C"
    assert "Entry A of the move vocabulary 'salsa'." in data[two[1]].description
    assert ENTRY_KEY not in bpy.data.actions[one[2]] and VOCABULARY_KEY not in bpy.data.actions[one[2]]
    assert asset_catalog_path(bpy.data.actions[one[2]]) == f"{ROOT}/Take 1"


def test_without_a_vocabulary_nothing_changes(make_rig):
    obj = make_rig(n_keys=3)
    names = write.write_pose_assets(obj.users_scene[0], obj, _specs(["A", "B"]), take_name="T", mode="moves")
    for n in names:
        action = bpy.data.actions[n]
        assert action.asset_data.catalog_id == write.catalog_for("T")
        assert VOCABULARY_KEY not in action and ENTRY_KEY not in action
        assert "vocabulary" not in action.asset_data.description


def test_saving_defines_the_entry_catalogs_and_their_parents(make_rig, tmp_path):
    obj = make_rig(n_keys=4)
    scene = obj.users_scene[0]
    user = f"# mine\nVERSION 1\n\n{uuid.uuid4()}:Props:Props\n"
    (tmp_path / write.CATALOG_FILE).write_text(user)
    blend = tmp_path / "take.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))  # the save_pre handler is not registered here
    names = write.write_pose_assets(
        scene, obj, _specs(["A", "B", None]), take_name="Take", mode="moves", vocabulary=str(tmp_path / "salsa.json")
    )
    assert write.write_catalogs(str(blend)) == 3
    text = (tmp_path / write.CATALOG_FILE).read_text()
    assert text.startswith(user)
    by_path = _cats(tmp_path)
    folder = f"{ROOT}/salsa moves"
    assert {ROOT, folder, f"{folder}/A", f"{folder}/B", f"{ROOT}/Take"} <= set(by_path)
    assert [bpy.data.actions[n].asset_data.catalog_id for n in names] == [
        by_path[f"{ROOT}/salsa moves/A"],
        by_path[f"{ROOT}/salsa moves/B"],
        by_path[f"{ROOT}/Take"],
    ]
    write.write_catalogs(str(blend))
    assert (tmp_path / write.CATALOG_FILE).read_text() == text  # nothing twice
    # the user moved the entry's catalog (a new UUID for its path): the assets follow it
    mine = str(uuid.uuid4())
    (tmp_path / write.CATALOG_FILE).write_text(text.replace(by_path[f"{ROOT}/salsa moves/A"], mine))
    write.write_catalogs(str(blend))
    assert bpy.data.actions[names[0]].asset_data.catalog_id == mine
    assert write.catalog_for("Take", blend_path=str(blend), vocabulary="salsa", entry="A") == mine


def test_a_symlinked_catalog_file_is_a_warning_naming_the_entrys_catalog(make_rig, tmp_path):
    obj = make_rig(n_keys=2)
    target = tmp_path / "library.cats.txt"
    target.write_text("VERSION 1\n")
    (tmp_path / "shot").mkdir()
    (tmp_path / "shot" / write.CATALOG_FILE).symlink_to(target)
    take_problems()
    write.write_pose_assets(obj.users_scene[0], obj, _specs(["A"]), take_name="T", mode="moves", vocabulary="v")
    assert write.write_catalogs(str(tmp_path / "shot" / "take.blend")) == 0
    problems = take_problems()
    assert len(problems) == 1 and "symlink" in problems[0] and f"'{ROOT}/v moves/A'" in problems[0]
    assert target.read_text() == "VERSION 1\n"

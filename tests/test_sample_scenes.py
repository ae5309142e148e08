"""The committed sample scenes match what sample_scenes/make_scenes.py generates, and open here.

The scenes are rebuilt once into a temporary folder (with the running ``bpy``,
4.5 or 5.3) and compared with the committed files (saved from 4.5): the truth
JSON exactly, the music within a tolerance, and every joint position read
from both .blend files within 1e-5 m.
"""

from __future__ import annotations

import importlib.util
import json
import sys

import numpy as np
import pytest
import soundfile as sf

from tests.conftest import ROOT

bpy = pytest.importorskip("bpy")

SCENES_DIR = ROOT / "sample_scenes"
#: Joint positions of the committed and the rebuilt scene agree within this (m).
POSITION_TOL_M = 1e-5
#: Music of the committed and the rebuilt file, and of the synthesised samples, agree within
#: one 16-bit step (full scale 1.0).
AUDIO_TOL = 1.0 / 32768 + 1e-7
#: What to do when the committed scenes no longer match the generator.
REBUILD = "the generator changed since the scenes were committed: run `make scenes` and commit sample_scenes/"
#: All committed sample files together stay below this (bytes).
MAX_TOTAL_BYTES = 9_000_000


def _load_make_scenes():
    spec = importlib.util.spec_from_file_location("make_scenes", SCENES_DIR / "make_scenes.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("make_scenes", module)  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


make_scenes = _load_make_scenes()
NAMES = [s.name for s in make_scenes.SCENES]


@pytest.fixture(scope="module", autouse=True)
def _properties_registered():
    """The run's property group for this module's runs (left registered, bpy 4.5 hangs at exit)."""
    from dance_keypose.registration import properties_registered

    with properties_registered():
        yield


@pytest.fixture(scope="module")
def rebuilt(tmp_path_factory):
    """Every scene generated afresh: name -> {"blend", "audio", "truth"} paths."""
    out = tmp_path_factory.mktemp("scenes")
    return {spec.name: make_scenes.build_scene(spec, out) for spec in make_scenes.SCENES}


def _committed(name: str) -> dict:
    return {"blend": SCENES_DIR / f"{name}.blend", "audio": SCENES_DIR / f"{name}.flac",
            "truth": SCENES_DIR / f"{name}.truth.json"}


def _open_and_read(blend_path):
    """Open a scene and read every mapped joint of its armature: role -> (T, 3) m."""
    from dance_keypose.blender import bones, read

    bpy.ops.wm.open_mainfile(filepath=str(blend_path), load_ui=False)
    scene = bpy.context.scene
    armature = read.get_armature(scene, make_scenes.ARMATURE_NAME)
    take = read.read_take(scene, armature, bones.map_bones(armature), method="fast")
    return scene, take


@pytest.mark.parametrize("name", NAMES)
def test_committed_scenes_come_from_this_generator_version(name):
    """Cheap first check (no rebuild): the committed truth names the current generator and layout."""
    from dance_keypose_synth import GENERATOR_VERSION

    truth = json.loads(_committed(name)["truth"].read_text(encoding="utf-8"))
    committed = (truth.get("generator_version"), truth.get("layout_version"))
    assert committed == (GENERATOR_VERSION, make_scenes.LAYOUT_VERSION), (
        f"{name}: committed generator/layout version {committed}, current "
        f"{(GENERATOR_VERSION, make_scenes.LAYOUT_VERSION)}: {REBUILD}")


@pytest.mark.parametrize("name", NAMES)
def test_music_drifts_slightly(name):
    """Issue 6: every scene's music drifts slightly in tempo, as live folk music does."""
    truth = json.loads(_committed(name)["truth"].read_text(encoding="utf-8"))
    iv = np.diff(truth["beats"]["audio_s"])
    swing = (iv.max() - iv.min()) / iv.mean()
    assert 0.015 < swing < 0.04 and 0.015 <= truth["tempo_drift"] <= 0.035, (swing, truth["tempo_drift"])


def test_committed_files_are_small():
    total = sum(p.stat().st_size for name in NAMES for p in _committed(name).values())
    assert total < MAX_TOTAL_BYTES, f"sample scenes take {total / 1e6:.1f} MB"


@pytest.mark.parametrize("name", NAMES)
def test_truth_matches_exactly(name, rebuilt):
    committed = json.loads(_committed(name)["truth"].read_text(encoding="utf-8"))
    fresh = json.loads(rebuilt[name]["truth"].read_text(encoding="utf-8"))
    assert committed == fresh, REBUILD
    # every true key pose sits on a true beat (within a frame) inside the take
    first, last = committed["take_frames"]
    beat_frames = np.asarray(committed["beats"]["frames"])
    for frame in committed["key_poses"]["frames"]:
        assert first <= frame <= last
        assert np.min(np.abs(beat_frames - frame)) <= 1.0


@pytest.mark.parametrize("name", NAMES)
def test_music_matches(name, rebuilt):
    ours, sr = sf.read(str(_committed(name)["audio"]), dtype="float32")
    fresh, sr_fresh = sf.read(str(rebuilt[name]["audio"]), dtype="float32")
    assert sr == sr_fresh
    assert ours.shape == fresh.shape
    assert float(np.max(np.abs(ours - fresh))) < AUDIO_TOL, REBUILD
    spec = next(s for s in make_scenes.SCENES if s.name == name)
    from dance_keypose_synth import make_scenario

    synth = np.asarray(make_scenario(spec.scenario, seed=spec.seed, fps=spec.fps, sr=spec.sr,
                                     drift=spec.drift).samples)
    assert ours.shape == synth.shape
    assert float(np.max(np.abs(ours - synth))) < AUDIO_TOL


@pytest.mark.parametrize("name", NAMES)
def test_scene_opens_and_joints_match(name, rebuilt):
    truth = json.loads(_committed(name)["truth"].read_text(encoding="utf-8"))
    scene, ours = _open_and_read(_committed(name)["blend"])
    # the committed scene opens in this Blender, plays its own music through a relative path
    from dance_keypose.blender import read, timing

    strip = read.find_sound_strip(scene)
    assert strip.sound.filepath == "//" + truth["audio"]
    assert abs(timing.fps_eff(scene) - truth["fps"]) < 1e-6
    audio = read.read_strip_audio(scene, strip)
    assert audio.sr == truth["sr"]
    beat_frames = timing.audio_time_to_frame(scene, strip, np.asarray(truth["beats"]["audio_s"]))
    # audio_s is rounded to TRUTH_DECIMALS: the frames agree to that many seconds times fps
    rounding_frames = 10.0 ** -make_scenes.TRUTH_DECIMALS * truth["fps"]
    np.testing.assert_allclose(beat_frames, truth["beats"]["frames"], atol=rounding_frames + 1e-6)

    _, fresh = _open_and_read(rebuilt[name]["blend"])
    assert set(ours.positions) == set(fresh.positions)
    np.testing.assert_array_equal(ours.frames, fresh.frames)
    for role, xyz in ours.positions.items():
        assert np.max(np.abs(xyz - fresh.positions[role])) < POSITION_TOL_M, f"{role}: {REBUILD}"


@pytest.mark.parametrize("name", NAMES)
def test_full_method_finds_the_stored_key_poses(name, tmp_path):
    """Detect Key Poses (paper mode) on a copy of the scene finds every stored true key pose."""
    import shutil

    from dance_keypose.blender import run
    from dance_keypose.core.evaluate import score_key_poses
    from dance_keypose.report import report_dict
    from dance_keypose.run_options import RunOptions

    truth = json.loads(_committed(name)["truth"].read_text(encoding="utf-8"))
    for path in (_committed(name)["blend"], _committed(name)["audio"]):  # a run writes beside the .blend
        shutil.copy(path, tmp_path / path.name)
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / f"{name}.blend"), load_ui=False)
    report = report_dict(run.detect_key_poses_in_scene(bpy.context.scene, RunOptions(armature=truth["armature"])))
    fps, first = truth["fps"], truth["take_frames"][0]
    found_s = (np.asarray([kp["frame"] for kp in report["key_poses"]], dtype=float) - first) / fps
    true = np.asarray(truth["key_poses"]["take_s"], dtype=float)
    score = score_key_poses(true, found_s, tolerance_s=1.0 / fps)  # on the key pose's frame
    assert (score.correct, score.undetected, score.mis_detected) == (true.size, 0, 0)

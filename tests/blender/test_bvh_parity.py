"""core/bvh_take.py places the joints where Blender's own BVH importer (through build.import_bvh: its scale, its
axes, its unit detection) puts the heads of the mapped pose bones, in world space, on a synthetic take and on
the shared real one (every joint with position channels, centimetres)."""

from __future__ import annotations

import bpy
import numpy as np
import pytest

from dance_keypose.blender import bones, build
from dance_keypose.core.bvh_take import read_bvh_positions
from dance_keypose_synth import make_scenario
from dance_keypose_synth.scene import write_take_files
from tests.conftest import shared_data

#: Positions agree this well (metres): Blender keys float32 angles and locations.
PARITY_M = 1e-5


def _blender_heads(scene, rig, mapping, frames):
    """``role -> (len(frames), 3)`` world heads of the mapped pose bones at those scene frames."""
    out = {role: [] for role in mapping}
    for frame in frames:
        scene.frame_set(int(frame))
        for role, name in mapping.items():
            out[role].append(np.array(rig.matrix_world @ rig.pose.bones[name].head))
    return {role: np.array(v) * scene.unit_settings.scale_length for role, v in out.items()}


def _check(scene, path, *, scale):
    rig = build.import_bvh(path, scene=scene, scale=scale)
    mapping = bones.map_bones(rig)
    take = read_bvh_positions(path, mapping, scale=scale)
    assert take.fps == pytest.approx(scene.render.fps / scene.render.fps_base, rel=1e-5)
    motion = np.unique(np.linspace(0, take.n_frames - 1, 7).round().astype(int))
    got = _blender_heads(scene, rig, mapping, scene.frame_start + motion)  # scene frame 1 = motion frame 0
    worst = max(float(np.abs(got[role] - take.positions[role][motion]).max()) for role in mapping)
    assert worst < PARITY_M, f"largest difference to Blender's bone heads: {worst:.2e} m"
    return worst


def test_synthetic_take_matches_blenders_importer(fresh_blend, tmp_path):
    made = make_scenario("clean", seed=2, fps=60.0, sr=8000, n_beats=8, with_music=False)
    path, _ = write_take_files(made, tmp_path)
    fresh_blend.frame_start = 1
    _check(fresh_blend, path, scale=1.0)


def test_detected_units_and_scene_unit_scale_match_too(fresh_blend, tmp_path):
    made = make_scenario("clean", seed=3, fps=30.0, sr=8000, n_beats=6, with_music=False)
    text, _ = write_take_files(made, tmp_path)
    fresh_blend.unit_settings.scale_length = 0.5  # build.import_bvh divides the importer's scale by it
    _check(fresh_blend, text, scale=None)


def test_real_take_matches_blenders_importer(fresh_blend):
    path = shared_data("mocap", "dataset-1_dance-short_normal_001.bvh")
    assert bpy.context.scene == fresh_blend
    _check(fresh_blend, path, scale=None)

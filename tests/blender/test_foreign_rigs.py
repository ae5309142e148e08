"""A take from elsewhere in Blender (issue 9): a Mixamo-named rig in centimetres, its object scaled
0.01 (as a BVH in cm arrives), or also rotated 90 degrees about X (as a Mixamo FBX arrives: y-up
data under a +90 degree X rotation), run through ``detect_key_poses_in_scene`` with the automatic
bone mapping and the defaults.

Known answers: every role maps to its ``mixamorig:`` bone; the world positions read equal the
generator's ``take.positions()`` (metres, z up) within :data:`POSITION_TOLERANCE_M`; the key
poses are the core's on those positions (the run adds nothing), and their F against the truth is
the level measured in ``tests/core/test_takes_from_elsewhere.py`` for ``other`` (seed 0, 1x,
the true beats from a beat file: :data:`F_MIN`).
"""

from __future__ import annotations

import dataclasses
import math

import bpy  # noqa: E402  (both venvs ship the bpy module)
import numpy as np
import pytest

from dance_keypose.blender import run
from dance_keypose.core.evaluate import score_key_poses
from dance_keypose.core.keyposes import detect_key_poses
from dance_keypose.registration import properties_registered
from dance_keypose.run_options import RunOptions
from dance_keypose_synth import make_scenario
from dance_keypose_synth.bvh import matrix_to_euler_zxy
from dance_keypose_synth.dancer import euler_zxy_to_matrix
from dance_keypose_synth.scene import build_scene_from_scenario

POSITION_TOLERANCE_M = 1e-4
#: ``other``, seed 0, 1x, true beats: measured 0.96 (tests/core/test_takes_from_elsewhere.py -s
#: prints it at 120 fps; the analysis grid makes 60 fps the same).
F_MIN = 0.95
FPS = 60.0
#: Take coordinates -> the rig's local ones under a +90 degree X object rotation: (x, y, z) -> (x, z, -y).
UNDO_X90 = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def _as_arrived(take, *, rotated: bool):
    """The take in centimetres, and (``rotated``) turned by -90 degrees about X at the root, so that
    an object scaled 0.01 (and rotated +90 degrees about X) shows it in metres, z up."""
    root_rot = take.rotations_euler_deg.copy()
    root_pos = take.root_positions_m
    if rotated:
        root_rot[:, 0] = matrix_to_euler_zxy(UNDO_X90 @ euler_zxy_to_matrix(root_rot[:, 0]))
        root_pos = root_pos @ UNDO_X90.T
    return dataclasses.replace(take, offsets_m=take.offsets_m * 100.0, root_positions_m=root_pos * 100.0,
                               rotations_euler_deg=root_rot,
                               end_sites_m={j: np.asarray(o) * 100.0 for j, o in take.end_sites_m.items()})


@pytest.fixture
def scene_left_fresh(fresh_blend):
    """``fresh_blend``, and a fresh file again afterwards: the run's results do not outlive the test."""
    yield fresh_blend
    bpy.ops.wm.read_homefile(use_factory_startup=True)


@pytest.mark.parametrize("rotated", [False, True], ids=["bvh_cm_scaled", "fbx_like_scaled_rotated"])
def test_a_mixamo_rig_in_centimetres_under_an_object_transform(scene_left_fresh, tmp_path, rotated):
    fresh_blend = scene_left_fresh
    sc = make_scenario("other", seed=0, fps=FPS, with_music=False)
    arrived = dataclasses.replace(sc, take=_as_arrived(sc.take, rotated=rotated))
    armature, _strip = build_scene_from_scenario(arrived, workdir=tmp_path, scene=fresh_blend)
    armature.scale = (0.01, 0.01, 0.01)
    armature.rotation_euler = (math.pi / 2 if rotated else 0.0, 0.0, 0.0)
    beat_file = tmp_path / "beats.txt"
    beat_file.write_text("".join(f"{t:.9f}\n" for t in sc.beat_times_s))
    options = RunOptions(armature=armature.name, beat_source="file", beat_file=str(beat_file))
    with properties_registered():
        result = run.detect_key_poses_in_scene(fresh_blend, options)

    truth = sc.take.positions()
    assert result.bones == {role: sc.take.role_joints[role] for role in result.bones}
    assert all(bone.startswith("mixamorig:") for bone in result.bones.values())
    for role, got in result.take.positions.items():
        np.testing.assert_allclose(got, truth[role], rtol=0, atol=POSITION_TOLERANCE_M, err_msg=role)

    core = detect_key_poses(truth, fps=FPS, beat_times_s=sc.beat_times_s)
    np.testing.assert_allclose(result.keyposes.key_pose_times_s, core.key_pose_times_s, atol=1e-9)
    tol = 0.25 * float(np.median(np.diff(sc.beat_times_s)))
    f = score_key_poses(sc.key_pose_times_s, result.key_pose_times_s(), tolerance_s=tol).f_measure
    assert f >= F_MIN, f

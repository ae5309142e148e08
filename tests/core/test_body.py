"""Body roles, validation, the waist frame, the de Leva centre of mass and speeds."""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core import body
from dance_keypose.core.errors import InvalidInputError
from dance_keypose_synth import make_scenario

FPS = 60.0


def _standing(n=10):
    """A symmetric standing pose (metres, z up, facing -y), constant over ``n`` frames."""
    pts = {
        "waist": (0, 0, 0.95), "hip_l": (0.09, 0, 0.90), "hip_r": (-0.09, 0, 0.90),
        "knee_l": (0.09, 0, 0.48), "knee_r": (-0.09, 0, 0.48),
        "foot_l": (0.09, 0, 0.08), "foot_r": (-0.09, 0, 0.08),
        "toe_l": (0.09, -0.12, 0.02), "toe_r": (-0.09, -0.12, 0.02),
        "chest": (0, 0, 1.27), "neck": (0, 0, 1.47), "head": (0, 0, 1.57),
        "shoulder_l": (0.18, 0, 1.44), "shoulder_r": (-0.18, 0, 1.44),
        "elbow_l": (0.2, 0, 1.16), "elbow_r": (-0.2, 0, 1.16),
        "hand_l": (0.2, 0, 0.91), "hand_r": (-0.2, 0, 0.91),
    }
    return {k: np.tile(np.asarray(v, float), (n, 1)) for k, v in pts.items()}


def test_role_lists():
    assert body.REQUIRED_ROLES == ("waist", "hip_l", "hip_r", "hand_l", "hand_r", "foot_l", "foot_r")
    assert set(body.CM_ROLES) == {"head", "neck", "chest", "shoulder_l", "shoulder_r", "elbow_l",
                                  "elbow_r", "knee_l", "knee_r", "toe_l", "toe_r"}
    assert body.ALL_ROLES == body.REQUIRED_ROLES + body.CM_ROLES


def _drop(role):
    def f(p):
        del p[role]
    return f


def _set(role, value):
    def f(p):
        p[role] = value
    return f


def _inf(p):
    p["hand_r"][3, 1] = np.inf


@pytest.mark.parametrize("mutate, fps, match", [
    (_drop("hand_l"), FPS, r"lack the required role\(s\) \['hand_l'\]"),
    (_inf, FPS, r"positions\['hand_r'\] contains inf \(first at frame 3\)"),
    (_set("foot_l", np.zeros((10, 2))), FPS, r"positions\['foot_l'\] must have shape \(n_frames, 3\), got \(10, 2\)"),
    (_set("head", np.zeros((9, 3))), FPS, r"positions\['head'\] has 9 frames, other roles have 10"),
    (None, 0.0, r"fps must be a finite number > 0, got 0.0"),
    (None, float("nan"), r"fps must be a finite number > 0"),
    (None, "fast", r"fps must be a number > 0, got 'fast'"),
])
def test_invalid_positions_raise_naming_the_problem(mutate, fps, match):
    pos = _standing()
    if mutate:
        mutate(pos)
    with pytest.raises(InvalidInputError, match=match):
        body.validate_positions(pos, fps=fps)


def test_fewer_than_two_frames_raises():
    with pytest.raises(InvalidInputError, match="at least two frames, got 1"):
        body.validate_positions(_standing(1), fps=FPS)


def test_de_leva_masses_sum_to_one_and_cm_of_standing_pose():
    assert sum(s[1] for s in body.DE_LEVA_1996_MALE) == pytest.approx(1.0, abs=1e-9)
    arrays, _ = body.validate_positions(_standing(), fps=FPS)
    cm, method = body.centre_of_mass(arrays)
    assert method == "de Leva 1996 (male), 14 segments"
    assert cm[0, 0] == pytest.approx(0.0, abs=1e-12)  # left-right symmetric
    assert 0.95 < cm[0, 2] < 1.15  # a standing adult's CM sits just above the hips (~55-58 % of height)


def test_cm_fallbacks_are_reported_and_close():
    arrays, _ = body.validate_positions(_standing(), fps=FPS)
    full, _ = body.centre_of_mass(arrays)
    partial = {k: v for k, v in arrays.items() if k not in ("elbow_l", "elbow_r", "knee_l", "neck")}
    cm, method = body.centre_of_mass(partial)
    assert "stand-ins:" in method
    for note in ("elbow_l=mid(shoulder_l,hand_l)", "knee_l=mid(hip_l,foot_l)", "neck=chest"):
        assert note in method
    assert np.linalg.norm(cm - full, axis=1).max() < 0.06  # neck=chest lowers the trunk CM by ~5 cm
    minimal = {k: arrays[k] for k in body.REQUIRED_ROLES}
    cm_min, method_min = body.centre_of_mass(minimal)
    assert "neck=waist" in method_min and "elbow_l=mid(shoulder_l,hand_l)" in method_min
    assert np.all(np.isfinite(cm_min))


def test_body_frame_axes():
    arrays, _ = body.validate_positions(_standing(), fps=FPS)
    rot = body.body_frame(arrays["waist"], arrays["hip_l"], arrays["hip_r"])
    np.testing.assert_allclose(rot[0] @ rot[0].T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(rot[0][:, 0], [-1, 0, 0])  # x along the waist (left hip -> right hip)
    np.testing.assert_allclose(rot[0][:, 2], [0, 0, 1])  # z vertical
    local = body.to_local(arrays["hand_l"], arrays["waist"], rot)
    np.testing.assert_allclose(local[0], [-0.2, 0.0, -0.04], atol=1e-12)


def _rigid_motion(pos, n):
    """Turn the whole body about z and carry it along x, as a rigid body."""
    t = np.arange(n) / FPS
    yaw = 0.8 * t  # rad
    c, s = np.cos(yaw), np.sin(yaw)
    shift = np.stack([0.9 * t, 0.2 * t, 0 * t], axis=1)
    out = {}
    for k, p in pos.items():
        x, y, z = p[:, 0], p[:, 1], p[:, 2]
        out[k] = np.stack([c * x - s * y, s * x + c * y, z], axis=1) + shift
    return out


def test_hands_are_still_in_the_body_frame_when_the_body_moves_rigidly():
    n = 120
    pos = _rigid_motion(_standing(n), n)
    arrays, _ = body.validate_positions(pos, fps=FPS)
    speeds, grid_s, _ = body.part_speeds(arrays, fps=FPS, sigma_s=0.05)
    assert grid_s.size == (n - 1) * 2 + 1  # 60 fps onto the 120 Hz analysis grid
    inner = slice(40, -40)  # away from the smoothing's edge effects
    assert speeds["hand_l"][inner].max() < 1e-6 and speeds["hand_r"][inner].max() < 1e-6
    assert speeds["foot_l"][inner].min() > 0.8  # feet and CM: world space
    assert speeds["cm"][inner].min() == pytest.approx(np.hypot(0.9, 0.2), rel=1e-3)


def test_speed_of_a_straight_line_on_the_analysis_grid():
    n = 60
    pos = _standing(n)
    t = np.arange(n) / FPS
    pos["hand_l"] = pos["hand_l"] + np.stack([0 * t, 1.5 * t, 0 * t], axis=1)  # 1.5 m/s forward
    arrays, _ = body.validate_positions(pos, fps=FPS)
    speeds, grid_s, _ = body.part_speeds(arrays, fps=FPS, sigma_s=0.05)
    np.testing.assert_allclose(grid_s, np.arange((n - 1) * 2 + 1) / body.ANALYSIS_RATE_HZ, atol=1e-12)
    assert speeds["hand_l"][30:-30] == pytest.approx(1.5, rel=1e-6)
    at = body.at_frames(speeds["hand_l"], grid_s, n_frames=n, fps=FPS)
    np.testing.assert_allclose(at, speeds["hand_l"][::2], atol=1e-12)  # frame k is grid sample 2k


@pytest.mark.parametrize("fps, n, n_grid", [
    (120.0, 100, 100),  # the grid is the frames
    (240.0, 101, 51),
    (29.97, 31, int(30 / 29.97 * 120) + 1),
    (30.0, 3, 9),  # 3 frames at 30 fps: 2/30 s -> 9 grid samples, not 1
    (30.0, 2, 5),
    (500.0, 2, 2),  # shorter than one grid step: analysed at its own frames
])
def test_analysis_grid_is_fixed_and_short_takes_keep_their_samples(fps, n, n_grid):
    grid_s = body.analysis_grid(n, fps=fps)
    assert grid_s.size == n_grid and grid_s[0] == 0.0 and grid_s[-1] <= (n - 1) / fps + 1e-12
    arrays, _ = body.validate_positions(_standing(n), fps=fps)
    speeds, got_grid, _ = body.part_speeds(arrays, fps=fps, sigma_s=0.05)
    np.testing.assert_array_equal(got_grid, grid_s)
    assert all(s.shape == (n_grid,) for s in speeds.values())


def test_fps_below_the_minimum_raises():
    with pytest.raises(InvalidInputError, match=r"fps must be >= 1 frame per second, got 0.001"):
        body.validate_positions(_standing(), fps=1e-3)


def test_missing_head_and_neck_stand_in_by_the_chest():
    arrays, _ = body.validate_positions(_standing(), fps=FPS)
    full, _ = body.centre_of_mass(arrays)
    cm, method = body.centre_of_mass({k: v for k, v in arrays.items() if k not in ("head", "neck")})
    assert "head=chest" in method and "neck=chest" in method and "waist" not in method
    err_chest = np.linalg.norm(cm - full, axis=1).max()
    no_upper = {k: v for k, v in arrays.items() if k not in ("head", "neck", "chest")}
    cm_w, method_w = body.centre_of_mass(no_upper)
    assert "head=waist" in method_w or "neck=waist" in method_w
    err_waist = np.linalg.norm(cm_w - full, axis=1).max()
    # the chest (20 cm below the neck) lowers the CM by ~7 cm; the waist by over twice that
    assert err_chest < 0.08 and err_waist > 2 * err_chest, (err_chest, err_waist)
    cm_h, method_h = body.centre_of_mass({k: v for k, v in arrays.items() if k != "head"})
    assert "head=neck" in method_h and np.linalg.norm(cm_h - full, axis=1).max() < 0.01


def test_left_right_swap_swaps_the_speeds():
    sc = make_scenario("clean", seed=1, fps=30.0, with_music=False, n_beats=12)
    pos = sc.take.positions()
    swapped = {}
    for k, v in pos.items():
        if k.endswith("_l"):
            swapped[k[:-2] + "_r"] = v
        elif k.endswith("_r"):
            swapped[k[:-2] + "_l"] = v
        else:
            swapped[k] = v
    a, _, _ = body.part_speeds(body.validate_positions(pos, fps=30.0)[0], fps=30.0, sigma_s=0.05)
    b, _, _ = body.part_speeds(body.validate_positions(swapped, fps=30.0)[0], fps=30.0, sigma_s=0.05)
    for side in ("hand", "foot"):
        np.testing.assert_allclose(a[f"{side}_l"], b[f"{side}_r"], atol=1e-9)
    np.testing.assert_allclose(a["cm"], b["cm"], atol=1e-9)


def test_feet_gliding_with_the_travel_are_still_relative_to_the_path():
    """A standing body carried across the floor at 0.4 m/s (feet gliding with it, hands still):
    with ``path_s`` the feet and the CM are still; in world space (the paper's) they move at 0.4 m/s.
    Standing in place, the feet's speeds are the world's (no drift to subtract)."""
    fps = 120.0
    n = 1200
    pos = _standing(n)
    carried = {k: v + np.outer(np.arange(n) / fps, [0.4, 0.0, 0.0]) for k, v in pos.items()}  # m/s * s = m
    world, _, _ = body.part_speeds(carried, fps=fps, sigma_s=0.05)
    path, _, _ = body.part_speeds(carried, fps=fps, sigma_s=0.05, path_s=4.0)
    inner = slice(120, -120)  # the first and last second: the smoothing meets the ends of the take
    for part in ("foot_l", "foot_r", "cm"):
        np.testing.assert_allclose(world[part][inner], 0.4, atol=1e-6)
        assert np.max(path[part][inner]) < 0.01, part
    rng = np.random.default_rng(0)
    shuffled = {k: v + 0.02 * np.sin(np.arange(n)[:, None] / fps * [3.0, 5.0, 2.0] + rng.uniform(0, 6, 3))
                for k, v in pos.items()}  # sways in place, no travel
    world, _, _ = body.part_speeds(shuffled, fps=fps, sigma_s=0.05)
    path, _, _ = body.part_speeds(shuffled, fps=fps, sigma_s=0.05, path_s=4.0)
    for part in ("foot_l", "foot_r"):
        np.testing.assert_allclose(path[part], world[part], atol=1e-12)

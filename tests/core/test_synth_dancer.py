"""The synthetic dancer: FK, determinism, frame-rate independence, holds, BVH text."""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter1d
from scipy.spatial.transform import Rotation

from dance_keypose.core.errors import InvalidInputError
from dance_keypose.core.params import KeyPoseParams
from dance_keypose_synth import DEFAULT_DRIFT, SCENARIOS, Scenario, SynthTake, beat_grid, make_scenario
from dance_keypose_synth.bvh import Z_UP_TO_Y_UP, matrix_to_euler_zxy, to_bvh
from dance_keypose_synth.dancer import SKELETON, euler_zxy_to_matrix, forward_kinematics
from dance_keypose_synth.scenarios import STANDING_S

SMALL = dict(with_music=False, n_beats=16)
POS_TOL_M = 1e-4  # BVH text keeps 5-6 decimals


@pytest.fixture(scope="module")
def clean():
    return make_scenario("clean", seed=3, fps=60.0, **SMALL)


def test_euler_zxy_matches_scipy_intrinsic_zxy():
    rng = np.random.default_rng(0)
    angles = rng.uniform(-170, 170, size=(50, 3))  # (Z, X, Y)
    ours = euler_zxy_to_matrix(angles)
    ref = Rotation.from_euler("ZXY", angles, degrees=True).as_matrix()
    np.testing.assert_allclose(ours, ref, atol=1e-12)
    back = matrix_to_euler_zxy(ours)
    np.testing.assert_allclose(euler_zxy_to_matrix(back), ours, atol=1e-12)


def test_rest_pose_fk_is_the_sum_of_offsets():
    names = [s[0] for s in SKELETON]
    parents = [-1 if s[1] is None else names.index(s[1]) for s in SKELETON]
    offsets = np.array([s[2] for s in SKELETON])
    root = np.array([[1.0, 2.0, 0.95]])
    pos = forward_kinematics(offsets, parents, np.zeros((1, len(names), 3)), root)
    hand = names.index("LeftHand")
    expected = root[0] + offsets[names.index("LeftHand")] + offsets[names.index("LeftForeArm")] \
        + offsets[names.index("LeftArm")] + offsets[names.index("LeftShoulder")] \
        + offsets[names.index("Spine1")] + offsets[names.index("Spine")]
    np.testing.assert_allclose(pos[0, hand], expected)


def test_take_shape_roles_and_constant_bone_lengths(clean):
    take = clean.take
    assert isinstance(take, SynthTake) and isinstance(clean, Scenario)
    assert list(take.joint_names) == [name for name, _parent, _offset in SKELETON] and len(SKELETON) == 25
    assert take.rotation_order == "ZXY"
    assert take.rotations_euler_deg.shape == (take.n_frames, len(take.joint_names), 3)
    pos = take.joint_positions()
    for j, p in enumerate(take.parents):
        if p >= 0:
            length = np.linalg.norm(pos[:, j] - pos[:, p], axis=1)
            np.testing.assert_allclose(length, np.linalg.norm(take.offsets_m[j]), atol=1e-9)
    roles = take.positions()
    from dance_keypose.core.body import ALL_ROLES
    assert set(roles) == set(ALL_ROLES)
    assert all(a.shape == (take.n_frames, 3) for a in roles.values())
    # z up: head above hips above feet
    assert np.all(roles["head"][:, 2] > roles["waist"][:, 2])
    assert np.all(roles["waist"][:, 2] > roles["foot_l"][:, 2])


def test_same_seed_same_bytes_other_seed_differs():
    a = make_scenario("misstep", seed=5, fps=30.0, **SMALL)
    b = make_scenario("misstep", seed=5, fps=30.0, **SMALL)
    c = make_scenario("misstep", seed=6, fps=30.0, **SMALL)
    assert to_bvh(a.take) == to_bvh(b.take)
    np.testing.assert_array_equal(a.key_pose_times_s, b.key_pose_times_s)
    assert not np.array_equal(a.take.rotations_euler_deg, c.take.rotations_euler_deg)


@pytest.mark.parametrize("coarse", [24.0, 30.0, 60.0])
def test_every_fps_samples_the_same_motion(coarse):
    fine = make_scenario("fast", seed=1, fps=240.0, **SMALL).take.positions()
    low = make_scenario("fast", seed=1, fps=coarse, **SMALL).take.positions()
    step = int(round(240.0 / coarse))
    n = min(len(low["hand_l"]), len(fine["hand_l"][::step]))
    for role in ("hand_l", "foot_r", "waist"):
        np.testing.assert_allclose(low[role][:n], fine[role][::step][:n], atol=1e-9)


def _speed(x, fps):
    """Speed (m/s) after the detector's default Gaussian smoothing (sigma 0.05 s)."""
    x = gaussian_filter1d(x, KeyPoseParams().sigma_s * fps, axis=0, mode="nearest")
    return np.linalg.norm(np.gradient(x, axis=0), axis=1) * fps


@pytest.mark.parametrize("name", ["clean", "drift", "fast"])
def test_dancer_holds_still_on_the_key_poses_and_moves_between(name):
    sc = make_scenario(name, seed=2, fps=120.0, **SMALL)
    pos = sc.take.positions()
    fps = sc.take.fps
    still = KeyPoseParams().min_speed_mps / 2
    for t in sc.key_pose_times_s:
        i = int(round(t * fps))
        for role in ("waist", "hand_l", "hand_r", "foot_l", "foot_r"):
            if name == "fast":  # staggered short stops: each part stops near (not exactly on) the beat
                w = slice(i - int(0.1 * fps), i + int(0.1 * fps))
                assert np.min(_speed(pos[role], fps)[w]) < still, (t, role)
            else:
                assert _speed(pos[role], fps)[i - 3:i + 4].max() < still, (t, role)
    key_set = set(np.round(sc.key_pose_times_s, 6))
    other = [t for t in sc.beat_times_s if round(t, 6) not in key_set and 0.5 < t < sc.take.duration_s - 0.5]
    assert other
    for t in other:
        i = int(round(t * fps))
        assert _speed(pos["waist"], fps)[i] > 0.3, t  # the root travels through non-key beats


@pytest.mark.parametrize("name", ["clean", "fast", "misstep"])
def test_motion_between_successive_stops_peaks_above_max_speed(name):
    """Paper §3.2.2, criterion 2: between two key poses every part the dancer stops at both moves
    faster than ``max_speed_mps`` (hands in the body frame, CM ~ root in the world)."""
    sc = make_scenario(name, seed=1, fps=120.0, with_music=False)
    from dance_keypose.core.body import body_frame, centre_of_mass, to_local
    from dance_keypose_synth.scenarios import _plan

    plan, _ = _plan(name, 1, None)
    pos = sc.take.positions()
    fps = sc.take.fps
    rot = body_frame(pos["waist"], pos["hip_l"], pos["hip_r"])
    speeds = {r: _speed(to_local(pos[r], pos["waist"], rot), fps) for r in ("hand_l", "hand_r")}
    speeds["cm"] = _speed(centre_of_mass(pos)[0], fps)
    drifting = {"hand_l": {k for k, g in plan.drift.items() if g == "arm_l"},
                "hand_r": {k for k, g in plan.drift.items() if g == "arm_r"}, "cm": set()}
    keys = sc.key_pose_times_s
    for part, v in speeds.items():
        peaks = [v[int(a * fps):int(b * fps)].max() for k, (a, b) in enumerate(zip(keys[:-1], keys[1:]))
                 if k not in drifting[part] and k + 1 not in drifting[part]]
        assert min(peaks) > KeyPoseParams().max_speed_mps, (part, min(peaks))


def test_feet_stops_hold_feet_and_cm_while_the_hands_move():
    from dance_keypose.core.body import body_frame, centre_of_mass, to_local
    from dance_keypose_synth.dancer import DancePlan, dance

    beats = beat_grid(tempo_bpm=85.0, n_beats=12, start_s=0.6)
    plan = DancePlan(beat_times_s=beats, key_beats=np.array([2, 8]), hold_s=0.42,
                     duration_s=float(beats[-1] + 0.7), feet_stops={5: 0.42})
    take = dance(plan, fps=120.0, seed=4)
    pos = take.positions()
    i = int(round(beats[5] * 120.0))
    rot = body_frame(pos["waist"], pos["hip_l"], pos["hip_r"])
    still = KeyPoseParams().min_speed_mps / 2
    for role in ("foot_l", "foot_r"):
        assert _speed(pos[role], 120.0)[i - 3:i + 4].max() < still, role
    assert _speed(centre_of_mass(pos)[0], 120.0)[i] < KeyPoseParams().min_speed_mps
    for role in ("hand_l", "hand_r"):
        assert _speed(to_local(pos[role], pos["waist"], rot), 120.0)[i] > 0.3, role


def test_misstep_has_drifting_parts_and_false_stops():
    sc = make_scenario("misstep", seed=0, fps=120.0, with_music=False)
    pos = sc.take.positions()
    fps = sc.take.fps
    from dance_keypose.core.body import body_frame, to_local
    rot = body_frame(pos["waist"], pos["hip_l"], pos["hip_r"])
    speeds = {r: _speed(pos[r], fps) for r in ("foot_l", "foot_r", "waist")}
    for r in ("hand_l", "hand_r"):
        speeds[r] = _speed(to_local(pos[r], pos["waist"], rot), fps)
    drifting = 0
    for t in sc.key_pose_times_s:
        i = int(round(t * fps))
        assert speeds["waist"][i] < 0.05  # the body stops
        if max(speeds[r][i] for r in ("hand_l", "hand_r", "foot_l", "foot_r")) > 0.3:
            drifting += 1
    assert drifting >= 3
    # non-key beats where both hands stop (in the body frame) while the body travels on
    key_set = set(np.round(sc.key_pose_times_s, 6))
    false_stops = [t for t in sc.beat_times_s if round(t, 6) not in key_set
                   and speeds["hand_l"][int(round(t * fps))] < 0.1 and speeds["hand_r"][int(round(t * fps))] < 0.1]
    assert len(false_stops) >= 3
    assert all(speeds["waist"][int(round(t * fps))] > 0.3 for t in false_stops)


def test_scenario_tempi_and_drift():
    fast = make_scenario("fast", seed=0, **SMALL)
    assert fast.tempo_bpm >= 104 and fast.drift == DEFAULT_DRIFT["fast"] == 0.0
    np.testing.assert_allclose(np.median(np.diff(fast.beat_times_s)), 60 / fast.tempo_bpm, rtol=1e-6)
    # tempo_bpm is the starting tempo: drifting music speeds up from there towards mid-piece
    live = make_scenario("fast", seed=0, drift=0.02, **SMALL)
    np.testing.assert_allclose(np.diff(live.beat_times_s)[0], 60 / live.tempo_bpm, rtol=1e-6)
    assert np.diff(live.beat_times_s).min() < 60 / live.tempo_bpm / 1.015
    drift = make_scenario("drift", seed=0, with_music=False)
    iv = np.diff(drift.beat_times_s)
    assert 0.025 < (iv.max() - iv.min()) / iv.mean() < 0.04  # ±3 % swing of the tempo
    clean = make_scenario("clean", seed=0, with_music=False)
    np.testing.assert_allclose(clean.beat_times_s, beat_grid(tempo_bpm=85.0, n_beats=40, start_s=0.6))
    assert np.all(np.isin(clean.key_pose_times_s, clean.beat_times_s))
    assert clean.samples.size == 0


@pytest.mark.parametrize("name", SCENARIOS)
def test_drift_keyword_sets_the_music_tempo_drift(name):
    """``drift=None`` is the scenario's own; any other value goes to ``beat_grid`` unchanged."""
    n = 16
    own = make_scenario(name, seed=1, **SMALL)
    assert own.drift == DEFAULT_DRIFT[name]
    for drift in (0.0, 0.03, -0.02):
        sc = make_scenario(name, seed=1, drift=drift, **SMALL)
        tempo = 108.0 if name == "fast" else 85.0
        start_s = 0.6 + STANDING_S.get(name, 0.0)
        np.testing.assert_allclose(sc.beat_times_s, beat_grid(tempo_bpm=tempo, n_beats=n, drift=drift,
                                                              start_s=start_s, seed=1), rtol=0, atol=1e-12)
        assert sc.drift == drift and np.all(np.isin(sc.key_pose_times_s, sc.beat_times_s))
    # the same key beats whatever the drift: only their times move
    steady = make_scenario(name, seed=1, drift=0.0, **SMALL)
    fast_mid = make_scenario(name, seed=1, drift=0.03, **SMALL)
    key_idx = np.searchsorted(steady.beat_times_s, steady.key_pose_times_s)
    np.testing.assert_array_equal(key_idx, np.searchsorted(fast_mid.beat_times_s, fast_mid.key_pose_times_s))
    assert fast_mid.beat_times_s[-1] < steady.beat_times_s[-1]  # 3 % faster mid-piece: ends earlier


def test_only_the_drift_scenario_drifts_by_default():
    for name in SCENARIOS:
        iv = np.diff(make_scenario(name, seed=0, with_music=False).beat_times_s)
        swing = (iv.max() - iv.min()) / iv.mean()
        if name == "drift":
            assert 0.025 < swing < 0.04, swing
        else:
            assert swing < 1e-9, (name, swing)


@pytest.mark.parametrize("drift", [float("nan"), 0.5, -0.7, float("inf")])
def test_bad_drift_raises(drift):
    with pytest.raises(InvalidInputError, match="drift"):
        make_scenario("clean", drift=drift, **SMALL)


def test_unknown_scenario_and_bad_fps_raise():
    with pytest.raises(InvalidInputError, match="unknown scenario 'tango'"):
        make_scenario("tango")
    with pytest.raises(InvalidInputError, match="fps"):
        make_scenario("clean", fps=0.0)
    assert set(SCENARIOS) >= {"clean", "misstep", "fast", "drift"}


def test_scenario_with_music_renders_the_whole_take():
    sc = make_scenario("fast", seed=0, fps=30.0, sr=8000, n_beats=8)
    assert sc.sr == 8000
    assert abs(sc.samples.shape[0] / sc.sr - sc.take.duration_s) < 0.05
    assert np.all(np.isfinite(sc.samples)) and np.max(np.abs(sc.samples)) > 0


def _parse_bvh(text):
    """Minimal BVH reader: joint names, parents, offsets, channels and the motion table."""
    names, parents, offsets, channels, stack = [], [], [], [], []
    lines = iter(text.splitlines())
    for line in lines:
        tok = line.split()
        if not tok:
            continue
        if tok[0] in ("ROOT", "JOINT"):
            names.append(tok[1])
            parents.append(stack[-1] if stack else -1)
            stack.append(len(names) - 1)
        elif tok[0] == "End":
            stack.append(None)
        elif tok[0] == "OFFSET" and stack[-1] is not None:
            offsets.append([float(v) for v in tok[1:4]])
        elif tok[0] == "CHANNELS":
            channels.append(tok[2:])
        elif tok[0] == "}":
            stack.pop()
        elif tok[0] == "MOTION":
            break
    n_frames = int(next(lines).split()[1])
    frame_time = float(next(lines).split()[2])
    table = np.array([[float(v) for v in ln.split()] for ln in lines if ln.strip()])
    assert table.shape[0] == n_frames
    return names, parents, np.array(offsets), channels, frame_time, table


def test_bvh_text_round_trips_to_the_same_positions(clean):
    take = clean.take
    text = to_bvh(take)
    assert text.startswith("HIERARCHY\nROOT Hips") and "\nMOTION\n" in text
    assert re.search(r"Frame Time: 0\.01666667", text)
    names, parents, offsets, channels, frame_time, table = _parse_bvh(text)
    assert channels[0] == ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"]
    assert all(c == ["Zrotation", "Xrotation", "Yrotation"] for c in channels[1:])
    assert len(names) == len(take.joint_names) and table.shape[1] == 3 + 3 * len(names)
    root = table[:, :3]
    euler = table[:, 3:].reshape(len(table), len(names), 3)
    pos_y = forward_kinematics(offsets, parents, euler, root)  # y-up
    pos_z = pos_y @ Z_UP_TO_Y_UP  # back to z-up: C^T p
    order = [take.joint_names.index(n) for n in names]
    np.testing.assert_allclose(pos_z, take.joint_positions()[:, order], atol=POS_TOL_M)


def test_minimum_jerk_dancer_holds_still_on_its_key_beats_and_moves_between():
    """``minjerk`` (synth/minjerk.py): every joint still during each hold around a key beat, one
    minimum-jerk movement between holds (zero velocity at its ends, moving in the middle)."""
    from dance_keypose_synth.minjerk import minimum_jerk

    tau = np.linspace(0, 1, 101)
    s = minimum_jerk(tau)
    assert s[0] == 0 and s[-1] == 1 and np.all(np.diff(s) >= 0)
    assert np.gradient(s, tau)[50] == pytest.approx(1.875, rel=1e-3)  # peak speed 15/8 of the mean
    sc = make_scenario("minjerk", seed=3, fps=60.0, with_music=False)
    again = make_scenario("minjerk", seed=3, fps=60.0, with_music=False)
    np.testing.assert_array_equal(sc.take.rotations_euler_deg, again.take.rotations_euler_deg)
    pos = sc.take.positions()
    t = np.arange(sc.take.n_frames) / 60.0
    speed = np.linalg.norm(np.gradient(pos["hand_l"], axis=0) * 60.0, axis=1)  # m/frame * frames/s
    hold = max(speed[np.abs(t - k) <= 0.1].max() for k in sc.key_pose_times_s)  # holds last >= 0.25 s
    mids = 0.5 * (sc.key_pose_times_s[:-1] + sc.key_pose_times_s[1:])
    moving = np.median([speed[np.argmin(np.abs(t - m))] for m in mids])
    assert hold < 0.25 and moving > 0.5 and hold < 0.3 * moving, (hold, moving)  # tremor vs movement

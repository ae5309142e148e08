"""The held pose of a key pose (core/pose_times.py): the stillest instant of the body's rest in the
beat's window, while the key pose itself stays on the beat."""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core.keyposes import KeyPoseResult, detect_key_poses
from dance_keypose.core.params import KeyPoseParams
from dance_keypose.core.pose_times import TIE_TOLERANCE, body_stillness, held_pose_times
from dance_keypose_synth import make_scenario
from tests.conftest import make_scenes_module
from tests.core.real_takes import REAL_RATE_MIN

RATE = 120.0  # the analysis grid (body.ANALYSIS_RATE_HZ)
PERIOD_S = 0.48  # the built dancer stops every 0.48 s (12 frames at 25 fps)


def _stopping_take(n, fps):
    """A dancer whose whole body stops at once at k * PERIOD_S exactly: every role travels along x
    at 1.2 sin^2(pi t / PERIOD_S) m/s, and the hands also move up and down (relative to the body)
    at 1.0 sin|sin|(pi t / PERIOD_S) m/s; both speeds touch 0 only there."""
    t = np.arange(n) / fps
    u = np.pi * t / PERIOD_S
    x = 1.2 * (t / 2 - np.sin(2 * u) * PERIOD_S / (4 * np.pi))  # integral of 1.2 sin^2(u)
    # integral of sin(u)|sin(u)|: each half period alternately up and down by PERIOD_S / 2
    half, frac = np.divmod(u, np.pi)
    z_hand = 1.0 * np.where(half % 2 == 0, 1.0, -1.0) * (frac / 2 - np.sin(2 * frac) / 4) * PERIOD_S / np.pi
    z_hand += np.where(half % 2 == 0, 0.0, 1.0) * PERIOD_S / 2 * 1.0  # continuous at the turns
    base = {"waist": (0, 0, 1.0), "hip_l": (-0.1, 0, 1.0), "hip_r": (0.1, 0, 1.0), "foot_l": (-0.1, 0, 0.05),
            "foot_r": (0.1, 0, 0.05), "hand_l": (-0.3, 0.2, 1.2), "hand_r": (0.3, 0.2, 1.2)}
    return {r: np.stack([x + bx, np.full(n, by), bz + (z_hand if r.startswith("hand") else np.zeros(n))], axis=1)
            for r, (bx, by, bz) in base.items()}


def test_body_stillness_sums_each_parts_speed_over_its_own_max_speed():
    speeds = {"hand_l": np.array([0.0, 1.0]), "hand_r": np.array([0.0, 0.5]), "foot_l": np.array([0.1, 0.0]),
              "foot_r": np.array([0.0, 0.0]), "cm": np.array([0.05, 0.2])}
    hi = {"hand_l": 2.0, "hand_r": 1.0, "foot_l": 0.5, "foot_r": 0.5, "cm": 0.5}
    np.testing.assert_allclose(body_stillness(speeds, hi), [0.2 + 0.1, 0.5 + 0.5 + 0.4])


def test_the_stillest_allowed_sample_of_each_window():
    grid = np.arange(100) / RATE
    still = np.abs(np.arange(100) - 40.0) * 0.5  # a V with its tip at sample 40, steeper than the tolerance
    # window of the key at sample 36, +-6 samples: 40 is in it
    assert held_pose_times([36 / RATE], 6 / RATE, still, grid) * RATE == pytest.approx([40])
    # +-3 samples (33..39): the window's own stillest, its edge nearest the tip
    assert held_pose_times([36 / RATE], 3 / RATE, still, grid) * RATE == pytest.approx([39])
    allowed = np.zeros(100, dtype=bool)
    allowed[30:38] = True  # only 30..37 may hold the pose: 37
    assert held_pose_times([36 / RATE], 6 / RATE, still, grid, allowed) * RATE == pytest.approx([37])
    # nothing allowed in the window: the key time is kept; a window past the end is clipped
    assert held_pose_times([80 / RATE], 6 / RATE, still, grid, allowed) * RATE == pytest.approx([80])
    assert held_pose_times([99 / RATE], 6 / RATE, still, grid) * RATE == pytest.approx([93])
    assert held_pose_times(np.zeros(0), 0.1, still, grid).shape == (0,)


def test_a_hold_gives_the_centre_of_its_stillest_stretch_also_beyond_the_window():
    grid = np.arange(100) / RATE
    still = np.ones(100)
    still[44:53] = 0.1 * TIE_TOLERANCE * np.random.default_rng(0).random(9)  # 44..52: noise, equally still
    assert held_pose_times([40 / RATE], 15 / RATE, still, grid) * RATE == pytest.approx([48])
    # a window ending inside the hold (40 +- 6: up to 46): the hold's centre, kept in the window
    assert held_pose_times([40 / RATE], 6 / RATE, still, grid) * RATE == pytest.approx([46])
    # a shallow V (slope 0.05 per sample: 5 samples each side within the tolerance): its tip
    vee = np.abs(np.arange(100) - 60.0) * 0.05
    assert held_pose_times([58 / RATE], 10 / RATE, vee, grid) * RATE == pytest.approx([60])


@pytest.mark.parametrize("fps", [25.0, 120.0])
@pytest.mark.parametrize("fields", [{}, {"cm_frame": "world", "thresholds": "absolute"}, {"mode": "no_cm"}],
                         ids=["take", "absolute", "no_cm"])
def test_holds_two_frames_after_the_beats_give_the_pose_there_and_the_key_pose_on_the_beat(fps, fields):
    n = int(10.0 * fps)
    stops_s = PERIOD_S * np.arange(1, 20)
    beats = stops_s - 2.0 / fps  # the dancer rests 2 frames after every beat
    res = detect_key_poses(_stopping_take(n, fps), fps=fps, beat_times_s=beats, params=KeyPoseParams(**fields))
    np.testing.assert_allclose(res.key_pose_times_s, beats)  # the key poses stay on the beats
    assert res.pose_times_s.shape == res.key_pose_times_s.shape
    # the held poses at the stops, to one sample of the analysis grid (the stops fall between its samples)
    np.testing.assert_allclose(res.pose_times_s, stops_s, atol=1.0 / RATE + 1e-9)
    pose_frames = np.floor(res.pose_times_s * fps + 0.5).astype(int)
    assert np.all(pose_frames - res.key_pose_indices == 2), pose_frames - res.key_pose_indices


def test_without_music_the_pose_is_the_stillest_near_the_coinciding_stops():
    fps = 25.0
    res = detect_key_poses(_stopping_take(250, fps), fps=fps, params=KeyPoseParams(mode="no_music"))
    window_s = KeyPoseParams().coincidence_window_s
    inner = (res.key_pose_times_s > window_s) & (res.key_pose_times_s < 249 / fps - window_s)  # whole windows
    assert inner.sum() >= 15
    err = np.abs(res.pose_times_s[inner, None] - PERIOD_S * np.arange(21)[None, :]).min(axis=1)
    assert np.all(err <= 1.0 / RATE + 1e-9), err
    assert np.all(np.abs(res.pose_times_s - res.key_pose_times_s) <= window_s + 1e-9)


def test_a_result_built_without_pose_times_holds_its_key_times():
    res = KeyPoseResult(key_pose_times_s=[1.0, 2.0], key_pose_indices=[120, 240], segments=(), beats=(),
                        speeds={}, candidates={}, thresholds={}, fps=120.0, mode="moves", cm_method="")
    assert res.pose_times_s.tolist() == [1.0, 2.0] and not res.pose_times_s.flags.writeable
    with pytest.raises(ValueError, match="shape"):
        KeyPoseResult(key_pose_times_s=[1.0], key_pose_indices=[120], segments=(), beats=(), speeds={},
                      candidates={}, thresholds={}, fps=120.0, mode="paper", cm_method="", pose_times_s=[1.0, 2.0])


#: The generator's holds (dance_keypose_synth/scenarios.py): duration (s) and how far each joint group's
#: stop is shifted at random (``stagger_s``) per scenario of the sample scenes.
HOLD_S = {"clean": 0.42, "misstep": 0.42, "fast": 0.16}
STAGGER_S = {"clean": 0.0, "misstep": 0.0, "fast": 0.09}


@pytest.mark.parametrize("spec", make_scenes_module().SCENES, ids=lambda s: s.name)
def test_sample_scene_holds_are_on_their_beats(spec):
    """The sample scenes' holds are centred on the beats: the key poses are the true ones, on their
    beats, and each held pose lies in its hold (within its half and the stagger of its groups), a
    frame or two from the beat in the median; in ``clean`` it is the beat's pose within 3 mm."""
    sc = make_scenario(spec.scenario, seed=spec.seed, fps=spec.fps, with_music=False, drift=spec.drift)
    pos = sc.take.positions()
    res = detect_key_poses(pos, fps=sc.take.fps, beat_times_s=sc.beat_times_s)
    np.testing.assert_allclose(res.key_pose_times_s, sc.key_pose_times_s)
    offset_s = res.pose_times_s - res.key_pose_times_s
    assert np.abs(offset_s).max() <= HOLD_S[spec.scenario] / 2 + STAGGER_S[spec.scenario], offset_s
    pose_frames = np.floor(res.pose_times_s * sc.take.fps + 0.5).astype(int)
    assert np.median(np.abs(pose_frames - res.key_pose_indices)) <= 2, pose_frames - res.key_pose_indices
    if spec.scenario == "clean":
        moved_m = max(float(np.max(np.linalg.norm(pos[r][pose_frames] - pos[r][res.key_pose_indices], axis=1)))
                      for r in pos)
        assert moved_m <= 0.003, moved_m


#: Issue 9's stillness target on the Dance-with-Melody takes, read at the held pose (README "Key poses
#: on real takes"; measured 0.38 on the cha-cha, 0.18 on the waltz, 0.62 and 0.29 at the beat frames;
#: 0.33, 0.25, 0.64 and 0.37 before a dip of the CM at a walking step was no stop, issue 20).
HELD_STILLNESS_MAX = 0.6


@pytest.mark.parametrize("take", ["DANCE_C_8", "DANCE_W_14"])
def test_dance_with_melody_held_poses_are_still(take):
    from tests.conftest import shared_data

    folder = shared_data("dance", take)
    tool = _eval_real()
    pos, offset_s, n = tool.load_take(folder)
    beats, _ = tool.beats_for(folder, offset_s, n / tool.MOTION_FPS)
    res = detect_key_poses(pos, fps=tool.MOTION_FPS, beat_times_s=beats)
    at_pose, _ = tool.stillness(res, at="pose")
    at_beat, _ = tool.stillness(res, at="beat")
    assert REAL_RATE_MIN[take] <= res.key_pose_times_s.size / (n / tool.MOTION_FPS / 60.0) <= 90.0
    assert at_pose <= HELD_STILLNESS_MAX and at_pose < at_beat, (at_pose, at_beat)
    offsets = np.floor(res.pose_times_s * tool.MOTION_FPS + 0.5) - res.key_pose_indices
    assert np.all(np.abs(offsets) <= np.ceil(res.thresholds["window_s"] * tool.MOTION_FPS) + 1), offsets


def _eval_real():
    """tools/eval_real.py as a module (it loads the takes and measures the stillness)."""
    import importlib.util

    from tests.conftest import ROOT

    spec = importlib.util.spec_from_file_location("eval_real", ROOT / "tools" / "eval_real.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    return tool

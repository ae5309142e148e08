"""Issue 20: a dancer who walks between whole-body holds. The feet plant in turn and the body
slows at each step, with the hands swinging or carried: those steps are no key poses (a stop of
the CM stays in place over the beat's window; core/travel.py, core/keyposes.py).

Measured (``travel_holds`` at 1x, seeds 0-11, ``paper``): before, 9 extra key poses on walking
beats (mean F 0.958, precision 0.92, worst 0.89); with the rule none (F 1.0 on every seed); recall
1.0 both. ``no_music`` 0.704 -> 0.804; ``no_cm`` 0.708 and ``speed_only`` 0.427 (no CM) unchanged.
"""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core import body
from dance_keypose.core.evaluate import score_key_poses
from dance_keypose.core.keyposes import detect_key_poses
from dance_keypose.core.params import KeyPoseParams
from dance_keypose.core.travel import CmFrames
from dance_keypose_synth import make_scenario

SEEDS = tuple(range(12))


def _scores(mode="paper"):
    out = []
    for seed in SEEDS:
        sc = make_scenario("travel_holds", seed=seed, fps=120.0, with_music=False)
        res = detect_key_poses(sc.positions(), fps=120.0, beat_times_s=sc.beat_times_s,
                               params=KeyPoseParams(mode=mode))
        tol = 0.25 * float(np.median(np.diff(sc.beat_times_s)))
        out.append(score_key_poses(sc.key_pose_times_s, res.key_pose_times_s, tolerance_s=tol))
    return out


def test_walking_between_holds_gives_the_holds_and_not_the_steps():
    scores = _scores()
    f = [s.f_measure for s in scores]
    print("\n| travel_holds | paper | " + " / ".join(f"{x:.2f}" for x in f) + f" | {np.mean(f):.3f} |")
    assert np.mean(f) >= 0.97 and min(f) >= 0.9, f
    assert np.mean([s.precision for s in scores]) >= 0.95 and all(s.recall == 1.0 for s in scores)


@pytest.mark.parametrize("mode", ["no_music", "no_cm", "speed_only"])
def test_the_comparison_modes_run_on_the_walking_dancer(mode):
    sc = make_scenario("travel_holds", seed=0, fps=120.0, with_music=False)
    res = detect_key_poses(sc.positions(), fps=120.0, beat_times_s=sc.beat_times_s, params=KeyPoseParams(mode=mode))
    assert res.mode == mode and res.key_pose_times_s.size >= 1


def _walker(n=1200, fps=120.0, v_mps=0.3, glide=False):
    """A body moving at ``v_mps`` along x, the speed dipping to 5 % every 0.5 s; the feet glide with
    it (``glide``) or plant in turn (each foot still for 0.5 s, then 0.5 s at twice the speed)."""
    t = np.arange(n) / fps
    speed = v_mps * (1 - 0.95 * np.exp(-0.5 * ((t % 0.5 - 0.25) / 0.05) ** 2))
    x = np.cumsum(speed) / fps
    if glide:
        feet = [x, x]
    else:
        phase = (t // 0.5) % 2
        step = [np.where(phase == k, 2 * speed, 0.0) for k in (0, 1)]
        feet = [np.cumsum(s) / fps for s in step]
    z = np.zeros((n, 3))
    cm = np.stack([x, np.zeros(n), np.ones(n)], axis=1)
    return cm, [z + np.stack([f, np.zeros(n), np.zeros(n)], axis=1) for f in feet]


@pytest.mark.parametrize("glide", [False, True])
def test_the_cm_stays_in_place_only_when_it_does_not_travel_on_over_its_support(glide):
    fps = 120.0
    cm, feet = _walker(glide=glide)
    vel = body.velocity(cm, fps=fps)
    fv = [body.velocity(f, fps=fps) for f in feet]
    frames = CmFrames.of(vel, drift=np.zeros_like(vel), feet=fv, foot_speeds=[np.linalg.norm(v, axis=1) for v in fv])
    dips = np.arange(30, 1170, 60)  # the speed's minima, 0.25 s past every half second
    h = 15  # a window of +-0.125 s, a quarter of a 0.5 s beat
    net = frames.net_speed(dips - h, dips + h + 1, fps)
    instant = frames.speed()[dips]
    assert np.all(instant < 0.02)  # at each dip the CM all but stops, in the world
    if glide:  # the whole body glides: still over its feet
        assert np.all(net < 1e-6)
    else:  # walking: it moves on over the planted foot at about half its speed
        assert np.all(net > 0.1)
        np.testing.assert_allclose(net, CmFrames.of(vel).net_speed(dips - h, dips + h + 1, fps))

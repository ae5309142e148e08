"""The paper's §4.2 comparison on the synthetic scenarios: all four modes on every scenario.

Targets (issue 3): the full method F = 1.0 on ``clean`` and ``misstep``, >= 0.9 on ``fast``; each
baseline visibly worse on the scenario that defeats it (``speed_only`` over-segments ``clean``,
``no_cm`` mis-detects on ``misstep``, ``no_music`` misses on ``fast``). Matching: one-to-one within
a quarter beat, cross-checked against ``mir_eval.util.match_events``.

Run with ``-s`` to see the table.
"""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core.evaluate import match_times, score_key_poses
from dance_keypose.core.keyposes import detect_key_poses
from dance_keypose.core.params import MODES, KeyPoseParams
from dance_keypose.core.synth import make_scenario

mir_eval = pytest.importorskip("mir_eval")

SCENARIO_NAMES = ("clean", "misstep", "fast", "drift")
SEEDS = (0, 1, 2)
TOLERANCE_BEATS = 0.25  # a quarter of the beat interval


def _table(seed):
    rows = {}
    for name in SCENARIO_NAMES:
        sc = make_scenario(name, seed=seed, fps=120.0, with_music=False)
        pos = sc.take.positions()
        tol = TOLERANCE_BEATS * float(np.median(np.diff(sc.beat_times_s)))
        for mode in MODES:
            res = detect_key_poses(pos, fps=sc.take.fps, beat_times_s=sc.beat_times_s,
                                   params=KeyPoseParams(mode=mode))
            score = score_key_poses(sc.key_pose_times_s, res.key_pose_times_s, tolerance_s=tol)
            ref = mir_eval.util.match_events(sc.key_pose_times_s, res.key_pose_times_s, tol)
            assert len(ref) == score.correct, (name, mode)
            rows[name, mode] = score
    return rows


@pytest.fixture(scope="module", params=SEEDS, ids=[f"seed{s}" for s in SEEDS])
def table(request):
    rows = _table(request.param)
    print(f"\nseed {request.param}: correct / undetected / mis-detected, P / R / F")
    print("| scenario | " + " | ".join(MODES) + " |")
    print("| --- |" + " --- |" * len(MODES))
    for name in SCENARIO_NAMES:
        cells = [f"{s.correct}/{s.undetected}/{s.mis_detected} {s.precision:.2f}/{s.recall:.2f}/{s.f_measure:.2f}"
                 for s in (rows[name, m] for m in MODES)]
        print(f"| {name} | " + " | ".join(cells) + " |")
    return rows


def test_full_method_meets_the_targets(table):
    assert table["clean", "paper"].f_measure == 1.0
    assert table["misstep", "paper"].f_measure == 1.0
    assert table["fast", "paper"].f_measure >= 0.9
    assert table["drift", "paper"].f_measure >= 0.9


def test_speed_only_over_segments_clean(table):
    s = table["clean", "speed_only"]
    assert s.mis_detected >= 1 and s.f_measure <= table["clean", "paper"].f_measure - 0.05


def test_no_cm_mis_detects_on_misstep(table):
    s = table["misstep", "no_cm"]
    assert s.mis_detected >= 5 and s.f_measure <= 0.85
    assert s.undetected == 0  # the beats still find every true stop: the CM rule removes the false ones


def test_no_music_misses_on_fast(table):
    # staggered short stops: the parts' candidates do not all coincide within coincidence_window_s
    s = table["fast", "no_music"]
    assert s.undetected >= 3 and s.f_measure <= table["fast", "paper"].f_measure - 0.08


def test_every_baseline_is_worse_somewhere(table):
    for mode in ("speed_only", "no_cm", "no_music"):
        assert min(table[n, mode].f_measure - table[n, "paper"].f_measure for n in SCENARIO_NAMES) <= -0.08, mode


@pytest.mark.parametrize("seed", range(20))
def test_matching_agrees_with_mir_eval(seed):
    rng = np.random.default_rng(seed)
    truth = np.sort(rng.uniform(0, 20, rng.integers(0, 15)))
    kept = truth[rng.random(truth.size) < 0.7]
    det = np.sort(np.concatenate([kept + rng.normal(0, 0.12, kept.size), rng.uniform(0, 20, rng.integers(0, 6))]))
    tol = 0.176
    ours = match_times(truth, det, tolerance_s=tol)
    ref = mir_eval.util.match_events(truth, det, tol)
    assert len(ours) == len(ref)
    assert all(abs(truth[i] - det[j]) <= tol for i, j in ours)
    assert len({i for i, _ in ours}) == len(ours) == len({j for _, j in ours})
    s = score_key_poses(truth, det, tolerance_s=tol)
    assert s.correct + s.undetected == truth.size and s.correct + s.mis_detected == det.size
    if truth.size and det.size:
        p, r = len(ref) / det.size, len(ref) / truth.size
        assert s.precision == pytest.approx(p) and s.recall == pytest.approx(r)

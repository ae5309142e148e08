"""The paper's §4.2 comparison on the synthetic scenarios: all four modes on every scenario.

Scenarios: the four named ones, plus ``misstep~`` and ``fast~``: ``misstep`` and ``fast`` with the
slight tempo drift their sample scenes ask for (issue 6), so the scenes' music is covered too.

Targets (issue 3; defaults, except the §4.2.3 row with the paper's world-space CM and absolute
thresholds): the full method F = 1.0 on ``clean`` and ``misstep``, >= 0.9 on ``fast``; each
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
from dance_keypose.core.params import STOP_MODES as MODES  # the paper's §4.2 comparisons
from dance_keypose.core.params import KeyPoseParams
from dance_keypose_synth import make_scenario
from tests.conftest import make_scenes_module

mir_eval = pytest.importorskip("mir_eval")


def _sample_scene_drifts() -> dict:
    """scenario -> the tempo drift its sample scene asks for (``sample_scenes/make_scenes.py``)."""
    return {s.scenario: s.drift for s in make_scenes_module().SCENES}


#: label -> (scenario, drift): the named scenarios with their own drift, and ``misstep`` and
#: ``fast`` with the slight tempo drift of their sample scenes (``drift`` is ``clean`` drifting).
SCENARIO_NAMES = ("clean", "misstep", "fast", "drift", "misstep~", "fast~")
_DRIFTS = _sample_scene_drifts()
CONFIGS = {name: (name, None) for name in SCENARIO_NAMES[:4]}
CONFIGS.update({"misstep~": ("misstep", _DRIFTS["misstep"]), "fast~": ("fast", _DRIFTS["fast"])})
SEEDS = (0, 1, 2)
TOLERANCE_BEATS = 0.25  # a quarter of the beat interval
#: The paper's settings (§3.2): world-space CM and absolute thresholds.
PAPER_SETTINGS = dict(cm_frame="world", thresholds="absolute")


def _table(seed):
    rows = {}
    for label in SCENARIO_NAMES:
        name, drift = CONFIGS[label]
        sc = make_scenario(name, seed=seed, fps=120.0, with_music=False, drift=drift)
        pos = sc.take.positions()
        tol = TOLERANCE_BEATS * float(np.median(np.diff(sc.beat_times_s)))
        for mode in MODES:
            res = detect_key_poses(pos, fps=sc.take.fps, beat_times_s=sc.beat_times_s,
                                   params=KeyPoseParams(mode=mode))
            score = score_key_poses(sc.key_pose_times_s, res.key_pose_times_s, tolerance_s=tol)
            ref = mir_eval.util.match_events(sc.key_pose_times_s, res.key_pose_times_s, tol)
            assert len(ref) == score.correct, (label, mode)
            rows[label, mode] = score
        # the paper's own settings (world-space CM, absolute m/s) for the §4.2.3 comparison
        res = detect_key_poses(pos, fps=sc.take.fps, beat_times_s=sc.beat_times_s,
                               params=KeyPoseParams(mode="no_music", **PAPER_SETTINGS))
        rows[label, "no_music/paper"] = score_key_poses(sc.key_pose_times_s, res.key_pose_times_s, tolerance_s=tol)
    return rows


def test_sample_scene_music_drifts_slightly():
    """Issue 6: every sample scene's music drifts slightly (2-3 %), so the table covers it."""
    assert set(_DRIFTS) == {"clean", "misstep", "fast"}
    assert all(0.015 <= abs(d) <= 0.035 for d in _DRIFTS.values()), _DRIFTS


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
    for label in ("clean", "misstep", "drift", "misstep~"):
        assert table[label, "paper"].f_measure == 1.0, label
    for label in ("fast", "fast~"):
        assert table[label, "paper"].f_measure >= 0.9, label


@pytest.mark.parametrize("label", ["clean", "drift"])
def test_speed_only_over_segments_clean(table, label):
    s = table[label, "speed_only"]
    assert s.mis_detected >= 1 and s.f_measure <= table[label, "paper"].f_measure - 0.05


@pytest.mark.parametrize("label", ["misstep", "misstep~"])
def test_no_cm_mis_detects_on_misstep(table, label):
    s = table[label, "no_cm"]
    assert s.mis_detected >= 5 and s.f_measure <= 0.85
    assert s.undetected == 0  # the beats still find every true stop: the CM rule removes the false ones


@pytest.mark.parametrize("label", ["fast", "fast~"])
def test_no_music_misses_on_fast(table, label):
    """§4.2.3 with the paper's settings: staggered short stops, the parts' candidates do not all
    coincide within coincidence_window_s. (With the defaults the path-relative CM lets ``no_music``
    find a few more of them; the paper's world-space CM reproduces its comparison.)"""
    s = table[label, "no_music/paper"]
    assert s.undetected >= 3 and s.f_measure <= table[label, "paper"].f_measure - 0.08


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


def test_mode_traits_are_the_one_table_of_what_a_mode_means():
    """Every mode has its traits; the beat modes, the music modes and the stop modes all derive from it."""
    from dance_keypose.core.detect import BEAT_MODES
    from dance_keypose.core.keyposes import MUSIC_MODES
    from dance_keypose.core.params import MODE_TRAITS, MODES, STOP_MODES, mode_traits

    assert tuple(MODE_TRAITS) == MODES
    assert BEAT_MODES == ("paper", "no_cm", "moves")
    assert MUSIC_MODES == ("paper", "no_cm")
    assert tuple(m for m in MODES if mode_traits(m).uses_stops) == STOP_MODES
    assert [m for m in MODES if mode_traits(m).writes_moves] == ["moves"]
    assert [m for m in MODES if mode_traits(m).uses_cm] == ["paper", "no_music", "moves"]
    with pytest.raises(KeyError, match="mode must be one of"):
        mode_traits("dance")

"""The dancer's side of the grid decision (issue 19): eighth-note feet do not double a right grid, a dancer on
every beat of 180 doubles music whose loud pulse is 90, a silent dancer says nothing, real takes keep theirs."""

from __future__ import annotations

import importlib.util
import sys
from fractions import Fraction
from pathlib import Path

import mir_eval
import numpy as np
import pytest

from dance_keypose.core.beat_check import candidate_grids, check_beats
from dance_keypose.core.beats import track_beats
from dance_keypose.core.dancer_grid import MAX_EVIDENCE, DancerSupport, dancer_support
from dance_keypose.core.detect import detect
from dance_keypose.core.errors import InvalidInputError
from dance_keypose.core.params import KeyPoseParams
from dance_keypose_synth import SCENARIOS, make_scenario
from dance_keypose_synth.eighths import eighths_scenario, half_time_scenario
from tests.conftest import shared_data

ROOT = Path(__file__).resolve().parents[2]
#: Beat and boundary match window (beats).
QUARTER_BEAT = 0.25
#: Takes varied: (seed, noise, speed, travel m/s).
VARIED = [(0, 1.0, 1.0, 0.15), (1, 3.0, 1.0, 0.15), (2, 1.0, 0.7, 0.15), (3, 1.0, 1.0, 0.4), (4, 2.0, 1.3, 0.0),
          (5, 1.0, 0.15, 0.15)]  # the last: arms and hips barely move (a ballroom hold), the feet step on
#: The same for the stopping dancer (travel: its root's speed between holds, m/s).
HALF_TIME_VARIED = [(0, 1.0, 1.0, 1.0), (1, 3.0, 1.0, 1.0), (2, 1.0, 0.7, 1.0), (3, 1.0, 1.0, 1.6), (4, 2.0, 1.3, 0.6)]


def _f(ref_s, est_s, tempo_bpm):
    return mir_eval.onset.f_measure(np.asarray(ref_s), np.asarray(est_s), window=QUARTER_BEAT * 60.0 / tempo_bpm)[0]


@pytest.mark.parametrize("seed, noise, speed, travel", VARIED)
def test_feet_on_the_eighths_keep_the_music_grid(seed, noise, speed, travel):
    """A flowing dance stepping on every eighth note over 118 BPM music: the grid stays at 118 (the feet cannot
    double it: they are as well explained by the beat as by its double) and the moves come out whole."""
    sc = eighths_scenario(seed=seed, fps=60.0, noise=noise, speed=speed, travel_mps=travel)
    r = track_beats(sc.samples, sr=sc.sr)
    assert r.tempo_bpm == pytest.approx(118.0, rel=0.02)
    check = check_beats(r.beat_times_s, sc.take.positions(), fps=sc.take.fps, evidence="steps", corrected=True)
    assert check.verdict == "agree" and check.ratio == 1 and not check.corrects and check.corrected_beats_s is None
    counts = np.asarray(r.beat_in_bar) if r.meter is not None else None
    res = detect(sc.take.positions(), fps=sc.take.fps, beat_times_s=r.beat_times_s, beat_in_bar=counts,
                 params=KeyPoseParams(mode="moves"))
    assert _f(sc.key_pose_times_s, res.key_pose_times_s, sc.tempo_bpm) >= 0.9


def test_the_feet_alone_support_the_beat_and_its_double_alike():
    sc = eighths_scenario(seed=0, fps=60.0, with_music=False)
    support = dancer_support(sc.take.positions(), sc.take.fps, evidence="steps")
    beats = np.asarray(sc.beat_times_s)
    one, double = support(beats), support(candidate_grids(beats)[0][2])
    assert isinstance(one, DancerSupport) and one.score > double.score
    assert one.channels["hands"] > double.channels["hands"] and one.channels["cm"] > double.channels["cm"]
    assert one.channels["feet"] == pytest.approx(double.channels["feet"], abs=0.05)


@pytest.mark.parametrize("seed, noise, speed, travel", HALF_TIME_VARIED)
def test_a_dancer_on_every_beat_of_180_doubles_music_of_90(seed, noise, speed, travel):
    sc = half_time_scenario(seed=seed, fps=60.0, noise=noise, speed=speed, travel_mps=travel)
    r = track_beats(sc.samples, sr=sc.sr)
    assert r.tempo_bpm == pytest.approx(90.0, rel=0.02)  # the music alone says 90
    check = check_beats(r.beat_times_s, sc.take.positions(), fps=sc.take.fps, corrected=True)
    assert check.verdict == "double" and check.ratio == Fraction(2) and check.phase_offset_beats == 0.0
    assert mir_eval.beat.f_measure(sc.beat_times_s, check.corrected_beats_s) >= 0.9
    res = detect(sc.take.positions(), fps=sc.take.fps, beat_times_s=check.corrected_beats_s,
                 params=KeyPoseParams(mode="paper"))
    assert _f(sc.key_pose_times_s, res.key_pose_times_s, sc.tempo_bpm) >= 0.9


@pytest.mark.parametrize("evidence", ["stillness", "steps"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_silent_dancer_says_nothing_about_any_grid(evidence, seed):
    """Standing still with random jitter (2 mm, 1 cm, 2 cm like a depth camera): every candidate's support is 0;
    the check keeps the grid."""
    rng = np.random.default_rng(seed)
    sc = half_time_scenario(seed=seed, fps=60.0, with_music=False)
    still = {role: np.repeat(p[:1], p.shape[0], axis=0) for role, p in sc.take.positions().items()}
    jitter = {role: p + rng.normal(0.0, (0.002, 0.01, 0.02)[seed], p.shape) for role, p in still.items()}
    support = dancer_support(jitter, sc.take.fps, evidence=evidence)
    beats = np.asarray(sc.beat_times_s)[::2]
    scores = [support(times).score for _, _, times in candidate_grids(beats)]
    assert scores == [0.0] * len(scores)
    check = check_beats(beats, jitter, fps=sc.take.fps, evidence=evidence)
    assert not check.corrects and check.verdict == "unsure"


@pytest.mark.parametrize("make, evidence, music_bpm, true_bpm", [
    (eighths_scenario, "steps", 118.0, 118.0), (half_time_scenario, "stillness", 90.0, 180.0)])
def test_music_and_dancer_together_choose_the_true_grid(make, evidence, music_bpm, true_bpm):
    """The grid decision's sum (a stand-in music score: its own grid clearly ahead, +2 log10 odds; the others 0)
    plus the dancer's support chooses the dancer's tempo in both held-out cases: the dancer's grid supported
    best, the grids half a beat off overwhelmingly not (-3 in a channel at least); a grid against its double or
    half by the level's odds (weak where the events keep to one parity of the double's beats: dancer_levels)."""
    sc = make(seed=7, fps=60.0, with_music=False)
    truth = np.asarray(sc.beat_times_s)
    music_grid = truth if music_bpm == true_bpm else truth[::2]
    support = dancer_support(sc.take.positions(), sc.take.fps, evidence=evidence)
    cands = candidate_grids(music_grid)
    scores = [support(times).score for _, _, times in cands]
    totals = [(2.0 if (r == 1 and off == 0) else 0.0) + score for (r, off, _), score in zip(cands, scores)]
    best = int(np.argmax(totals))
    chosen = cands[best][2]
    assert scores[best] == max(scores) > 0 and all(score < scores[best] for i, score in enumerate(scores) if i != best)
    off = [score for (r, o, _), score in zip(cands, scores) if (r == 1 and o == 0.5) or (r == 2 and o == 0.25)]
    assert off and all(score <= -MAX_EVIDENCE for score in off)  # the phase: overwhelming
    assert support(chosen).why.startswith(f"the dancer agrees ({evidence} +")
    if music_bpm != true_bpm:
        assert support(music_grid).why.startswith(f"the dancer follows x2 ({evidence} -")
    assert 60.0 / np.median(np.diff(chosen)) == pytest.approx(true_bpm, rel=0.02)
    assert mir_eval.beat.f_measure(truth, chosen) > 0.98


@pytest.mark.parametrize("name", SCENARIOS)
def test_no_named_scenario_has_its_true_grid_corrected(name):
    """Every named take (stops every 1-4 beats, travel, a standing start, a gappy depth-camera capture, another
    dancer, minimum-jerk moves) on its true beats: nothing corrected."""
    sc = make_scenario(name, fps=60.0, with_music=False)
    check = check_beats(sc.beat_times_s, sc.positions(), fps=sc.take.fps, corrected=True)
    assert not check.corrects and check.verdict in ("agree", "unsure") and check.corrected_beats_s is None


def test_bad_candidates_are_refused():
    sc = half_time_scenario(seed=0, fps=30.0, n_beats=20, with_music=False)
    support = dancer_support(sc.take.positions(), sc.take.fps, evidence="stillness")
    with pytest.raises(InvalidInputError, match="finite and increasing"):
        support([1.0, 0.5, 2.0])
    with pytest.raises(InvalidInputError, match="evidence must be one of"):
        dancer_support(sc.take.positions(), sc.take.fps, evidence="bounce")


@pytest.fixture(scope="module")
def real_takes():
    shared_data("dance", "DANCE_W_14")
    shared_data("dance", "DANCE_C_8")
    shared_data("dance", "salsa_3dlife_bertrand_c3_t1")
    tools = ROOT / "tools"
    sys.path.insert(0, str(tools))  # the tool imports its sibling loaders (eval_real, eval_moves)
    spec = importlib.util.spec_from_file_location("eval_dancer_grid", tools / "eval_dancer_grid.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return list(mod.real_takes())


@pytest.mark.parametrize("evidence", ["stillness", "steps"])
def test_real_takes_keep_their_right_grid(real_takes, evidence):
    """DWM waltz W_14 and cha-cha C_8 (beats tracked from their music) and the salsa (human beats): no flip."""
    for label, pos, fps, beats, _source in real_takes:
        check = check_beats(beats, pos, fps=fps, evidence=evidence)
        assert not check.corrects, (label, check)

"""core/analyse.py: one pure call from arrays; each stage skipped when its output is handed in; no stage twice."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from dance_keypose.core import analyse as pipeline
from dance_keypose.core import beat_check, beats, body, dancer_grid, grid_decision, labels, moves, segment_features
from dance_keypose.core.analyse import AnalysisOptions, Music, analyse
from dance_keypose.core.beat_grid import BeatGrid
from dance_keypose.core.detect import detect
from dance_keypose.core.labels import label_segments
from dance_keypose.core.params import KeyPoseParams
from dance_keypose_synth import make_scenario


@pytest.fixture(scope="module")
def flow():
    """A flowing dance with its music (mode moves: the moves' analysis feeds the labels)."""
    return make_scenario("flow", seed=0)


@pytest.fixture
def calls(monkeypatch):
    """Count every stage's calls, by the arguments that make two calls the same work (the smoothing)."""
    seen: Counter = Counter()

    def counting(name, fn, key=lambda *a, **k: ()):
        def wrapper(*a, **k):
            seen[(name, *key(*a, **k))] += 1
            return fn(*a, **k)
        return wrapper

    def sigma(*a, **k):
        return (repr(k.get("sigma_s")),)

    speeds = counting("part_speeds", body.part_speeds, sigma)
    tracks = counting("pose_tracks", moves.pose_tracks, sigma)
    analysis = counting("analyse_moves", moves.analyse_moves)
    for mod in (body, dancer_grid):  # the dancer's check reads its speeds in core/dancer_grid.py
        monkeypatch.setattr(mod, "part_speeds", speeds)
    for mod in (moves, segment_features):  # the labels' tracks come from core/segment_features.py
        monkeypatch.setattr(mod, "pose_tracks", tracks)
    for mod in (moves, labels):
        monkeypatch.setattr(mod, "analyse_moves", analysis)
    monkeypatch.setattr(beats, "track_beats", counting("track_beats", beats.track_beats))
    monkeypatch.setattr(beat_check, "check_beats", counting("check_beats", beat_check.check_beats))
    monkeypatch.setattr(grid_decision, "joint_choice", counting("joint_choice", grid_decision.joint_choice))
    return seen


@pytest.mark.parametrize("mode", ["moves", "paper"])
def test_no_stage_runs_twice(flow, calls, mode):
    """Mode moves hands its analysis to the labels (they ran analyse_moves and pose_tracks again); in the stop
    modes the labels make the one analysis of the bars. Every smoothing of the speeds and tracks once."""
    an = analyse(flow.positions(), fps=flow.take.fps, music=Music(flow.samples, flow.sr),
                 options=AnalysisOptions(keypose=KeyPoseParams(mode=mode)))
    assert (an.moves is not None) == (mode == "moves") and (an.labels.units == "bars") == (mode == "moves")
    # the robust tracker's candidates: the music and the dancer choose once, the dancer's own check not at all
    assert calls[("track_beats",)] == 1 and calls[("joint_choice",)] == 1 and calls[("check_beats",)] == 0
    assert calls[("analyse_moves",)] == (mode == "moves")  # the stop modes' segments here are shorter than a bar
    assert max(calls.values()) == 1, calls
    assert an.check["method"] == "motion" and an.tracked is not None


def test_beats_given_skip_the_tracking_and_a_grid_given_skips_the_check(flow, calls):
    fps, pos = flow.take.fps, flow.positions()
    grid = BeatGrid(times=np.asarray(flow.beat_times_s, float))
    checked = analyse(pos, fps=fps, beats=grid, options=AnalysisOptions(keypose=KeyPoseParams(mode="moves")))
    assert calls[("track_beats",)] == 0 and calls[("check_beats",)] == 1 and checked.tracked is None
    kept = analyse(pos, fps=fps, grid=checked.grid, options=AnalysisOptions(keypose=KeyPoseParams(mode="moves")))
    assert calls[("check_beats",)] == 1 and kept.check is None
    np.testing.assert_array_equal(kept.keyposes.key_pose_indices, checked.keyposes.key_pose_indices)
    assert [s.label for s in kept.labels.segments] == [s.label for s in checked.labels.segments]
    with pytest.raises(Exception, match="one of them"):
        analyse(pos, fps=fps, beats=grid, grid=grid)


@pytest.mark.parametrize("mode", ["paper", "moves"])
def test_analyse_is_the_core_stages_in_order(mode):
    """The same answer as the stages called by hand (the true beats, no check)."""
    sc = make_scenario("clean" if mode == "paper" else "flow", seed=1, with_music=False)
    fps, pos, beat_s = sc.take.fps, sc.positions(), np.asarray(sc.beat_times_s, float)
    params = KeyPoseParams(mode=mode)
    an = analyse(pos, fps=fps, beats=BeatGrid(times=beat_s), options=AnalysisOptions(keypose=params, check="none"))
    kp = detect(pos, fps=fps, beat_times_s=beat_s, params=params)
    lab = label_segments(pos, fps=fps, segments=kp.segments, beat_times_s=beat_s, meter_confidence=0.0)
    np.testing.assert_array_equal(an.keyposes.key_pose_indices, kp.key_pose_indices)
    assert an.keyposes.segments == kp.segments
    assert [s.label for s in an.labels.segments] == [s.label for s in lab.segments]
    assert an.check == {"method": "none"}


def test_music_only_gives_the_grid_and_silence_gives_a_reason():
    sc = make_scenario("clean", seed=0)
    an = analyse(None, fps=sc.take.fps, music=Music(sc.samples, sc.sr))
    assert an.keyposes is None and an.grid.size == an.tracked.n_beats > 8
    silent = analyse(sc.positions(), fps=sc.take.fps, music=Music(np.zeros(sc.sr * 5, np.float32), sc.sr))
    assert silent.keyposes is None and silent.grid.size == 0
    assert silent.warnings[-1].startswith("no beats found")


def test_the_music_is_placed_on_the_take_and_cut_where_it_is_not_heard():
    sc = make_scenario("clean", seed=0)
    full = analyse(None, fps=sc.take.fps, music=Music(sc.samples, sc.sr))
    late = analyse(None, fps=sc.take.fps, music=Music(sc.samples, sc.sr, offset_s=2.0, audible_s=(3.0, 1e9),
                                                      where="strip 'M'"))
    keep = full.grid.times + 2.0 >= 3.0
    np.testing.assert_allclose(late.grid.times, full.grid.times[keep] + 2.0)
    np.testing.assert_array_equal(late.grid.audio_s, full.grid.audio_s[keep])
    assert f"{int((~keep).sum())} beat(s) fall outside the audible part of strip 'M'" in late.warnings[-1]


def test_within_take_keeps_the_beats_on_the_take_s_frames():
    sc = make_scenario("clean", seed=0, with_music=False)
    n = next(iter(sc.positions().values())).shape[0]
    fps = sc.take.fps
    times = np.r_[-1.0, -0.5 / fps, np.asarray(sc.beat_times_s, float), (n - 0.5) / fps]
    an = analyse(sc.positions(), fps=fps, beats=BeatGrid(times=times),
                 options=AnalysisOptions(check="none", within_take=True, frame0=10))
    assert an.grid.size == times.size - 2  # -1 s and the half frame after the last are out; -0.5 frame rounds to 0
    assert f"2 beat(s) outside the analysed frames 10..{10 + n - 1} were dropped" in an.warnings[0]


def test_the_counts_reach_the_detector_only_when_known_for_every_beat():
    assert pipeline.counts_for_detection(BeatGrid(times=np.arange(3.0), beat_in_bar=np.array([1, 2, 0]), meter=2)) \
        == {"beat_in_bar": None, "meter_confidence": 0.0}
    got = pipeline.counts_for_detection(BeatGrid(times=np.arange(3.0), beat_in_bar=np.array([2, 1, 2]), meter=2,
                                                 meter_confidence=1.5))
    assert got["beat_in_bar"].tolist() == [2, 1, 2] and got["meter_confidence"] == 1.0

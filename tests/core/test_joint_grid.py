"""The grid the music and the dancer choose together (core/joint_grid.py, issue 19): the music's candidate
grids with the dancer's support, through the one pipeline (core/analyse.py) from audio and joint tracks."""

from __future__ import annotations

import mir_eval
import numpy as np
import pytest

from dance_keypose.core.analyse import AnalysisOptions, Music, analyse
from dance_keypose.core.params import KeyPoseParams
from dance_keypose_synth import make_scenario
from dance_keypose_synth.eighths import eighths_scenario, half_time_scenario


def _analyse(sc, mode: str, check: str = "motion"):
    return analyse(sc.take.positions(), fps=60.0, music=Music(samples=sc.samples, sr=sc.sr),
                   options=AnalysisOptions(keypose=KeyPoseParams(mode=mode), check=check))


def _beat_f(sc, a) -> float:
    return float(mir_eval.beat.f_measure(np.asarray(sc.beat_times_s), a.grid.seconds()))


@pytest.mark.parametrize("seed", [0, 3])
def test_steps_on_the_eighths_keep_the_music_grid(seed):
    """Feet on every eighth of 118 BPM music (mode moves): the music's 118 stays, the dancer agrees."""
    sc = eighths_scenario(seed=seed, fps=60.0)
    a = _analyse(sc, "moves")
    assert a.check["decided_by"] == "music and dancer" and a.check["verdict"] == "agree"
    assert not a.check["corrected"] and a.grid.tempo_bpm == pytest.approx(118.0, rel=0.01)
    assert _beat_f(sc, a) == pytest.approx(1.0)


@pytest.mark.parametrize("seed", [0, 3])
def test_a_dancer_on_every_beat_of_180_doubles_music_whose_pulse_is_90(seed):
    """The music alone says 90 (--beat-check none); with the dancer the grid is the dance's 180."""
    sc = half_time_scenario(seed=seed, fps=60.0)
    music_only = _analyse(sc, "paper", check="none")
    assert music_only.grid.tempo_bpm == pytest.approx(90.0, rel=0.02)
    a = _analyse(sc, "paper")
    assert a.check["verdict"] == "double" and a.check["corrected"]
    assert a.grid.tempo_bpm == pytest.approx(180.0, rel=0.02) and _beat_f(sc, a) >= 0.99
    assert a.check["tempo_before_bpm"] == pytest.approx(90.0, rel=0.02)
    assert any("the dancer and the music agree on 181 BPM rather than the music's 90" in w for w in a.warnings)
    # the key poses are placed on the dancer's grid: every true key pose found within a quarter beat
    truth = np.asarray(sc.key_pose_times_s)
    found = np.asarray(a.keyposes.key_pose_times_s)
    hits = mir_eval.util.match_events(truth, found, 60.0 / 180.0 / 4)
    assert len(hits) / max(truth.size, found.size) >= 0.95


@pytest.mark.parametrize("name, verdict, tempo", [("offbeat", "half_beat_off", 100.0), ("clean", "unsure", 85.0)])
def test_the_named_grid_cases(name, verdict, tempo):
    sc = make_scenario(name, fps=60.0)
    a = _analyse(sc, "paper")
    assert a.check["verdict"] == verdict and a.grid.tempo_bpm == pytest.approx(tempo, rel=0.02)
    assert _beat_f(sc, a) >= 0.99


def test_stops_on_every_other_beat_of_a_hi_hat_are_weak_evidence_of_half_its_tempo():
    """double_time: a 132 BPM hi-hat over a dance stopping on every beat of 66. Stops on every other beat of 132
    make 66 only about (k + 1) / 2 times as likely (the dancer may prefer one parity: core/dancer_levels.py),
    short of the music's case for its loudest pulse: the grid stays at 132, every beat of the dance one of its
    beats, and 66 is the runner-up (the dancer's own check, without the music's candidates, halves it: below)."""
    sc = make_scenario("double_time", fps=60.0)
    a = _analyse(sc, "paper")
    assert not a.check["corrected"] and a.grid.tempo_bpm == pytest.approx(132.0, rel=0.02)
    grid, truth = a.grid.seconds(), np.asarray(sc.beat_times_s)
    assert np.all(np.min(np.abs(truth[:, None] - grid[None, :]), axis=1) <= 0.07)
    assert a.check["alternatives"][0]["tempo_bpm"] == pytest.approx(66.0, rel=0.02)
    # the dancer prefers 66 ("unsure"); the confidence is the kept grid's against 66 on both together, not how
    # strongly the dancer disagrees (it read 0.9999988 beside "unsure")
    kept = a.check["music_score"] + a.check["dancer_score"]
    assert a.check["verdict"] == "unsure" and 0.5 < a.check["confidence"] < 0.99
    assert a.check["confidence"] < 1.0 / (1.0 + 10.0 ** -kept)


@pytest.mark.parametrize("seed, n_beats", [(1, 6), (1, 8), (2, 8), (2, 10), (2, 12)])
def test_a_short_clip_keeps_the_music_grid(seed, n_beats):
    """The fast dancer (108 BPM) cut to a few beats, its 2-4 key poses all on even beats: stops on one parity
    happen by chance (2 of them half the time), so they are weak evidence of half the tempo (about (k + 1) / 2,
    core/dancer_levels.py) and the music's right grid stays (it was halved to 54: issue 19)."""
    sc = make_scenario("fast", seed=seed, fps=60.0, n_beats=n_beats)
    a = _analyse(sc, "paper")
    assert a.check["decided_by"] == "music and dancer" and not a.check["corrected"]
    assert a.grid.tempo_bpm == pytest.approx(108.0, rel=0.02) and _beat_f(sc, a) == pytest.approx(1.0)


def test_the_record_lists_the_alternatives_best_first():
    """The report's beat_check names the runner-up grids with their tempo, meter, phase, total score and why."""
    sc = half_time_scenario(seed=0, fps=60.0)
    alts = _analyse(sc, "paper").check["alternatives"]
    assert alts and set(alts[0]) == {"tempo_bpm", "meter", "phase", "level", "score", "why", "first_beat_s"}
    scores = [a["score"] for a in alts]
    assert scores == sorted(scores, reverse=True)
    assert any(a["tempo_bpm"] == pytest.approx(90.0, rel=0.02) for a in alts)  # the music's own grid is one


def test_beats_without_candidates_fall_back_to_the_dancer_check():
    """Beats handed in (a file, markers) carry no candidates: the dancer's check of that grid decides."""
    sc = make_scenario("double_time", fps=60.0)
    from dance_keypose.core.beat_grid import BeatGrid

    music_only = _analyse(sc, "paper", check="none")
    given = BeatGrid(times=music_only.grid.seconds(), tempo_bpm=music_only.grid.tempo_bpm)
    a = analyse(sc.take.positions(), fps=60.0, beats=given, options=AnalysisOptions())
    assert "decided_by" not in a.check and a.check["verdict"] == "halve"

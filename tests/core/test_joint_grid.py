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


@pytest.mark.parametrize("name, verdict, tempo", [("double_time", "halve", 66.0), ("offbeat", "half_beat_off", 100.0),
                                                  ("clean", "unsure", 85.0)])
def test_the_named_grid_cases(name, verdict, tempo):
    sc = make_scenario(name, fps=60.0)
    a = _analyse(sc, "paper")
    assert a.check["verdict"] == verdict and a.grid.tempo_bpm == pytest.approx(tempo, rel=0.02)
    assert _beat_f(sc, a) >= 0.99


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

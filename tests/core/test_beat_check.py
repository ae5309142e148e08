"""The dancer checks the beat grid (issue 11): 2x, 1/2x and half-a-beat-off grids found and corrected."""

from __future__ import annotations

from fractions import Fraction

import mir_eval
import numpy as np
import pytest

from dance_keypose.core.beat_check import check_beats
from dance_keypose.core.beats import track_beats
from dance_keypose.core.errors import InvalidInputError
from dance_keypose.core.params import BeatParams
from dance_keypose_synth.flow import FLOW_SCENARIOS
from dance_keypose_synth.scenarios import make_scenario

#: The music alone misleads the tracker; ``click_180`` (equal clicks: since the octave check of
#: core/beat_octave.py the tracker finds 180 by itself) misleads it through a user's wrong tempo hint.
MISLEADING_PARAMS = {"click_180": BeatParams(tempo_hint_bpm=90.0)}


@pytest.fixture(scope="module")
def tracked():
    out = {}
    for name in ("double_time", "click_180", "offbeat", "clean"):
        sc = make_scenario(name)
        params = MISLEADING_PARAMS.get(name, BeatParams())
        out[name] = (sc, track_beats(sc.samples, sr=sc.sr, params=params).beat_times_s)
    return out


def test_a_180_click_track_is_tracked_at_180_by_the_music_alone():
    sc = make_scenario("click_180")
    res = track_beats(sc.samples, sr=sc.sr)
    assert res.tempo_bpm == pytest.approx(180.0, rel=0.01) and res.meter is None
    assert mir_eval.beat.f_measure(sc.beat_times_s, res.beat_times_s) > 0.98
    assert any("tracked at 180.0 BPM" in w for w in res.warnings)


@pytest.mark.parametrize("name, tracked_bpm, verdict, ratio, offset, fix", [
    ("double_time", 132.0, "halve", Fraction(1, 2), 0.0, "halve the tempo"),
    ("click_180", 90.0, "double", Fraction(2), 0.0, "double the tempo"),
    ("offbeat", 100.0, "half_beat_off", Fraction(1), 0.5, "shift the beats by half a beat"),
])
def test_the_dancer_corrects_a_misleading_grid(tracked, name, tracked_bpm, verdict, ratio, offset, fix):
    sc, beats = tracked[name]
    assert 60.0 / np.median(np.diff(beats)) == pytest.approx(tracked_bpm, rel=0.01)  # the music alone is wrong
    assert mir_eval.beat.f_measure(sc.beat_times_s, beats) < 0.7
    check = check_beats(beats, sc.take.positions(), fps=sc.take.fps, corrected=True)
    assert check.verdict == verdict and check.ratio == ratio and check.phase_offset_beats == offset
    assert check.corrects and check.confidence > 0.5 and fix in check.warning
    assert check.motion_tempo_bpm == pytest.approx(sc.tempo_bpm, rel=0.01)
    assert mir_eval.beat.f_measure(sc.beat_times_s, check.corrected_beats_s) > 0.98


@pytest.mark.parametrize("name", ["double_time", "click_180", "offbeat"])
def test_the_true_grid_is_confirmed(tracked, name):
    sc, _ = tracked[name]
    check = check_beats(sc.beat_times_s, sc.take.positions(), fps=sc.take.fps, corrected=True)
    assert check.verdict == "agree" and check.ratio == 1 and not check.warning
    assert check.corrected_beats_s is None and not check.corrects


def test_a_dancer_without_a_beat_period_corrects_nothing(tracked):
    """``clean`` stops every 2-4 beats and pauses its hands between beats: no clear period, no correction."""
    sc, beats = tracked["clean"]
    check = check_beats(beats, sc.take.positions(), fps=sc.take.fps, corrected=True)
    assert check.verdict == "unsure" and not check.warning and check.corrected_beats_s is None


def test_motion_start_moves_the_motion_on_the_music_clock(tracked):
    sc, _ = tracked["offbeat"]
    shift = 0.3  # half of the 0.6 s interval: the true grid, seen with the motion starting 0.3 s later
    check = check_beats(sc.beat_times_s, sc.take.positions(), fps=sc.take.fps, motion_start_s=shift)
    assert check.verdict == "half_beat_off"


def test_bad_input_and_too_few_beats(tracked):
    sc, _ = tracked["offbeat"]
    with pytest.raises(InvalidInputError, match="increasing"):
        check_beats([1.0, 0.5, 2.0], sc.take.positions(), fps=sc.take.fps)
    with pytest.raises(InvalidInputError, match="motion_start_s"):
        check_beats(sc.beat_times_s, sc.take.positions(), fps=sc.take.fps, motion_start_s=float("nan"))
    few = check_beats(sc.beat_times_s[:4], sc.take.positions(), fps=sc.take.fps)
    assert few.verdict == "unsure" and few.ratio is None and "only 4 beats" in few.warning


@pytest.fixture(scope="module")
def flows():
    return {name: make_scenario(name, fps=60.0, with_music=False) for name in FLOW_SCENARIOS}


@pytest.mark.parametrize("name", FLOW_SCENARIOS)
def test_a_flowing_dancers_steps_check_the_grid(flows, name):
    """A flowing dance never stops: its steps (evidence="steps") confirm the true grid, double a grid at half
    its tempo and shift one half a beat off, on every flowing style."""
    sc = flows[name]
    truth, pos, fps = np.asarray(sc.beat_times_s), sc.take.positions(), sc.take.fps
    agree = check_beats(truth, pos, fps=fps, evidence="steps")
    assert agree.verdict == "agree" and agree.motion_tempo_bpm == pytest.approx(sc.tempo_bpm, rel=0.05)
    half = check_beats(truth[::2], pos, fps=fps, evidence="steps", corrected=True)
    assert half.verdict == "double" and "double the tempo" in half.warning
    assert mir_eval.beat.f_measure(truth, half.corrected_beats_s) > 0.98
    off = check_beats((truth[:-1] + truth[1:]) / 2, pos, fps=fps, evidence="steps", corrected=True)
    assert off.verdict == "half_beat_off" and mir_eval.beat.f_measure(truth, off.corrected_beats_s) > 0.98


def test_the_stops_of_a_flowing_dance_also_mark_its_beats(flows):
    """A flowing dance never stops, but its parts' slowest instants (the turns of a hand, a foot, the CM) are on
    its beats: the stillness evidence doubles a grid at half its tempo too."""
    sc = flows["flow_salsa"]
    truth = np.asarray(sc.beat_times_s)
    check = check_beats(truth[::2], sc.take.positions(), fps=sc.take.fps, corrected=True)
    assert check.verdict == "double" and mir_eval.beat.f_measure(truth, check.corrected_beats_s) > 0.98
    with pytest.raises(InvalidInputError, match="evidence must be one of"):
        check_beats(sc.beat_times_s, sc.take.positions(), fps=sc.take.fps, evidence="bounce")

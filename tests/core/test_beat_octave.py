"""The tempo octave from the beats' accents (core/beat_octave.py) and the meter of steady click grids:
fast dances tracked at their own tempo, not at half of it by the tempo prior (issue 10/11 leftovers)."""

from __future__ import annotations

import mir_eval
import numpy as np
import pytest

from dance_keypose.core.beats import track_beats
from dance_keypose.core.meter import estimate_meter, offbeat_alternation, offbeat_ratio
from dance_keypose.core.params import BeatParams
from dance_keypose.core.synth.music import render_track
from dance_keypose.core.synth.scenarios import make_scenario

#: Tempo within 1 %, beats F (±70 ms) at least this.
TEMPO_REL = 0.01
MIN_F = 0.98


@pytest.mark.parametrize("bpm, style, meter", [
    (180, "click", None),  # equal clicks: no bar (it was a false 3 from where the clicks fall between frames)
    (180, "waltz", 3),  # bars of 3 whose places between frames also repeat every 3 beats: the music's bar kept
    (176, "kick_hat", None),
    (200, "kick_hat", None),
])
def test_fast_music_is_tracked_at_its_own_tempo(bpm, style, meter):
    y, sr, truth = render_track(tempo_bpm=bpm, n_beats=90, style=style)
    res = track_beats(y, sr=sr)
    assert res.tempo_bpm == pytest.approx(bpm, rel=TEMPO_REL)
    assert mir_eval.beat.f_measure(truth, res.beat_times_s) >= MIN_F
    assert res.meter == meter
    assert any(f"at {bpm / 2:.1f} BPM have onsets as strong" in w for w in res.warnings)
    if meter:
        down = res.beat_times_s[res.beat_in_bar == 1]
        assert mir_eval.beat.f_measure(truth[::meter], down) >= MIN_F
    # a tempo hint at the slower octave is the user's choice: kept, no doubling
    slow = track_beats(y, sr=sr, params=BeatParams(tempo_hint_bpm=bpm / 2))
    assert slow.tempo_bpm == pytest.approx(bpm / 2, rel=TEMPO_REL) and not slow.warnings


def test_flow_salsa_music_is_tracked_at_176_also_with_a_forced_meter():
    sc = make_scenario("flow_salsa", fps=30.0, sr=16000)
    for params in (BeatParams(), BeatParams(meter=4)):
        res = track_beats(sc.samples, sr=sc.sr, params=params)
        assert res.tempo_bpm == pytest.approx(176.0, rel=TEMPO_REL)
        assert mir_eval.beat.f_measure(sc.beat_times_s, res.beat_times_s) >= MIN_F


@pytest.mark.parametrize("bpm, style", [(87, "waltz"), (90, "kick_hat"), (90, "folk"), (60, "click"), (120, "kick_hat")])
def test_music_with_weaker_ands_is_not_doubled(bpm, style):
    """A right grid: the "and"s are weaker (or louder, off-beat hats) than the beats, so the grid of beats and
    midpoints alternates and the octave stays."""
    y, sr, truth = render_track(tempo_bpm=bpm, n_beats=60, style=style)
    res = track_beats(y, sr=sr)
    assert res.tempo_bpm == pytest.approx(bpm, rel=TEMPO_REL) and not res.warnings
    frames = np.round(res.beat_times_s * res.onset_fps - 0.5).astype(int)
    assert offbeat_ratio(frames, onset=res.onset) < 0.75 or style == "kick_hat"  # kick_hat: louder off-beat hats
    assert offbeat_alternation(frames, onset=res.onset) > 10.0


def test_offbeat_ratio_and_alternation_of_equal_midpoints_and_too_few_beats():
    onset = np.zeros(1000)
    onset[::20] = 1.0  # a pulse every 20 frames
    half = np.arange(0, 1000, 40)  # a grid at half its rate
    assert offbeat_ratio(half, onset=onset) == pytest.approx(1.0) and offbeat_alternation(half, onset=onset) == 0.0
    pulse = np.arange(0, 1000, 20)  # the pulse itself: empty "and"s
    assert offbeat_ratio(pulse, onset=onset) == 0.0 and offbeat_alternation(pulse, onset=onset) > 10.0
    few = np.arange(0, 100, 20)
    assert offbeat_ratio(few, onset=onset) == 0.0 and offbeat_alternation(few, onset=onset) == float("inf")


def test_a_grid_falling_at_three_places_between_frames_makes_no_bar():
    """Accents that repeat with where the beats fall between frames (every 3 beats at 41.67 frames a beat)
    are the sampling's; the same spread on a grid that drifts through the frames is the music's."""
    k = np.arange(60)
    jitter = 1.0 + 0.02 * np.random.default_rng(0).standard_normal(k.size)
    onset = np.zeros(2600)
    frames = np.round(k * 125.0 / 3.0).astype(int) + 5  # three places between frames, repeating
    onset[frames] = np.array([1.0, 1.3, 0.94])[k % 3] * jitter
    assert estimate_meter(frames, onset=onset).meter is None
    drifting = np.round(k * 43.3).astype(int) + 5  # the place drifts: a 1.3 accent every 3 beats is a bar
    onset2 = np.zeros(2700)
    onset2[drifting] = np.array([1.0, 1.3, 0.94])[k % 3] * jitter
    m = estimate_meter(drifting, onset=onset2)
    assert m.meter == 3 and list(m.beat_in_bar[:3]) == [3, 1, 2]

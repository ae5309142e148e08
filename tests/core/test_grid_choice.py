"""The grid decision (core/grid_choice.py): tempo level, phase and meter from the music's evidence, the
runner-ups, the dancer's support; fast dances tracked at their own tempo (issue 10/11/19)."""

from __future__ import annotations

import mir_eval
import numpy as np
import pytest

from dance_keypose.core.beats import track_beats
from dance_keypose.core.grid_choice import (
    GridCandidate,
    MusicEvidence,
    choose,
    music_candidates,
)
from dance_keypose.core.log_evidence import evidence, paired_evidence, tempo_prior
from dance_keypose.core.meter import estimate_meter
from dance_keypose.core.params import BeatParams
from dance_keypose_synth.grid import beat_grid
from dance_keypose_synth.music import render_music, render_track
from dance_keypose_synth.scenarios import make_scenario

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
    if meter:
        down = res.beat_times_s[res.beat_in_bar == 1]
        assert mir_eval.beat.f_measure(truth[::meter], down) >= MIN_F
    # a tempo hint at the slower level is the user's choice: kept, no other level
    slow = track_beats(y, sr=sr, params=BeatParams(tempo_hint_bpm=bpm / 2))
    assert slow.tempo_bpm == pytest.approx(bpm / 2, rel=TEMPO_REL)
    assert all(c.level.split()[-1] in ("tracker", "shifted") for c in slow.alternatives)  # either tracker's
    assert all(c.tempo_bpm == pytest.approx(bpm / 2, rel=0.02) for c in slow.alternatives)


def test_flow_salsa_music_is_tracked_at_176_also_with_a_forced_meter():
    """The flowing salsa's music, a kick alike on every beat at 176 BPM under louder off-beat hats, with the
    dance's rubato: the tracker's 88 BPM grid has "and"s (the other kicks) as accented as its beats, so
    they are beats: 176 BPM, with 88 among the alternatives; the same with a forced meter."""
    sc = make_scenario("flow_salsa", fps=30.0, sr=16000)
    for params in (BeatParams(), BeatParams(meter=4)):
        res = track_beats(sc.samples, sr=sc.sr, params=params)
        assert res.tempo_bpm == pytest.approx(176.0, rel=TEMPO_REL)
        assert mir_eval.beat.f_measure(sc.beat_times_s, res.beat_times_s) >= MIN_F
        assert any(c.tempo_bpm == pytest.approx(88.0, rel=TEMPO_REL) for c in res.alternatives)


@pytest.mark.parametrize("bpm, style", [(87, "waltz"), (90, "kick_hat"), (90, "folk"), (60, "click"),
                                        (120, "kick_hat")])
def test_music_with_weaker_ands_is_not_doubled(bpm, style):
    """A right grid: the "and"s are weaker (or louder, off-beat hats: the low band marks the beat) than the
    beats, so the grid at twice the tempo loses, and the tracker's grid is kept with no warning."""
    y, sr, truth = render_track(tempo_bpm=bpm, n_beats=60, style=style)
    res = track_beats(y, sr=sr)
    assert res.tempo_bpm == pytest.approx(bpm, rel=TEMPO_REL) and not res.warnings
    assert mir_eval.beat.f_measure(truth, res.beat_times_s) >= MIN_F
    assert res.alternatives and " BPM " in res.grid_why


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


@pytest.mark.parametrize("seed", [1, 2])
def test_a_short_clip_of_beats_alike_gets_no_confident_bar(seed):
    """Kick on every beat alike, louder hats on the "and"s, 5 s at 120 BPM (62.5 frames a beat): the grid on
    the kicks falls between frames at midpoints of the tracked beats, and rounding those halves to even made a
    pattern of 4 beats read as bars of 2 at confidence 1 (fails on the old code)."""
    truth = beat_grid(tempo_bpm=120, n_beats=9)  # 0.5 .. 4.5 s
    sr = 44100
    res = track_beats(render_music(truth, sr=sr, duration_s=5.0, style="kick_hat", seed=seed), sr=sr)
    assert mir_eval.beat.f_measure(truth, res.beat_times_s) >= 0.9
    assert res.meter is None or res.meter_confidence < 0.5


def test_evidence_units():
    """Log10 Bayes factors: clearly different means give a large positive value, equal ones a negative one
    (the data favour equality), the other way round a large negative one; too few values give 0."""
    rng = np.random.default_rng(1)
    a, b = 2.0 + 0.1 * rng.standard_normal(40), 1.0 + 0.1 * rng.standard_normal(40)
    assert evidence(a, b) == 3.0 and evidence(b, a) == -3.0
    same = evidence(1.0 + 0.1 * rng.standard_normal(40), 1.0 + 0.1 * rng.standard_normal(40))
    assert -1.0 < same < 0.0
    assert evidence(a[:1], b) == 0.0 and paired_evidence(a[:2], b[:2]) == 0.0
    assert paired_evidence(np.ones(50), np.ones(50)) == pytest.approx(-0.5 * np.log10(50))
    assert tempo_prior(60.0 / 0.55) == 0.0 and tempo_prior(120.0 / 0.55) == pytest.approx(tempo_prior(30.0 / 0.55))


def _pulse_evidence(n_beats: int, interval: int, accent_every: int):
    """Onsets on a grid of ``interval`` frames, every ``accent_every``-th beat twice as strong, a weaker onset on
    every "and"."""
    onset = np.zeros(n_beats * interval + 20)
    frames = 10 + interval * np.arange(n_beats)
    onset[frames] = np.where(np.arange(n_beats) % accent_every == 0, 2.0, 1.0)
    onset[frames[:-1] + interval // 2] = 0.3
    return MusicEvidence(onset=onset, fps=125.0), frames


def test_candidates_and_the_choice_with_a_dancer():
    """Bars of 4 accented on the first beat: the tracker's grid in 4 from its first beat wins; the doubled
    grid, the halved grids and the shifted grid are runner-ups. A dancer's support for another candidate
    of enough evidence overrules the music; a silent dancer (score 0) changes nothing."""
    ev, frames = _pulse_evidence(64, 68, 4)  # 110.3 BPM at 125 fps
    cands = music_candidates(ev, frames)
    assert {c.level for c in cands} == {"tracker", "shifted", "x2", "x1/2"}
    assert all(isinstance(c, GridCandidate) and c.why for c in cands)
    music = choose(cands)
    assert (music.chosen.level, music.chosen.meter, music.chosen.phase) == ("tracker", 4, 0)
    assert len(music.scores) == len(music.alternatives) + 1 and music.scores[0] >= max(music.scores[1:])
    assert music.why.startswith("110 BPM in 4")

    class Support:
        def __init__(self, score, why):
            self.score, self.why = score, why

    silent = choose(cands, dancer=lambda times, counts: Support(0.0, ""))
    assert silent.chosen is music.chosen
    fast = next(c for c in cands if c.level == "x2" and c.meter is None)
    gap = music.scores[0] - fast.music_score

    def likes_fast(times, counts):
        return Support(gap + 1.0 if times.size == fast.times_s.size else 0.0, "the dancer steps on every eighth")

    over = choose(cands, dancer=likes_fast)
    assert over.chosen.level == "x2" and "the dancer steps on every eighth" in over.why
    with pytest.raises(ValueError, match="at least one"):
        choose([])

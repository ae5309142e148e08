"""The grid decision on synthetic music with known answers (dance_keypose_synth/grooves.py): a pop groove,
half-time, soft piano in 4 and in 3; and bad input (a 5-s excerpt, a long break, a tempo change, a click
track, silence): a grid or a clear "no beat", never a confident wrong meter (issue 19)."""

from __future__ import annotations

import mir_eval
import numpy as np
import pytest

from dance_keypose.core.beats import track_beats
from dance_keypose_synth.grooves import GROOVES, render_groove_track
from dance_keypose_synth.music import render_track

#: Tempo within 2 %; beats F (±70 ms) at least this; downbeats all found.
TEMPO_REL = 0.02
MIN_F = 0.95


def _downbeat_f(truth, counts, res) -> float:
    return float(mir_eval.beat.f_measure(truth[counts == 1], res.beat_times_s[res.beat_in_bar == 1]))


@pytest.mark.parametrize("name", list(GROOVES))
def test_the_grid_of_each_groove(name):
    """Tempo at the piece's level, its meter, every downbeat on a downbeat (the excerpts start mid-bar)."""
    y, sr, truth, counts, meter = render_groove_track(name)
    res = track_beats(y, sr=sr)
    assert res.tempo_bpm == pytest.approx(GROOVES[name].tempo_bpm, rel=TEMPO_REL)
    assert res.meter == meter
    assert _downbeat_f(truth, counts, res) == 1.0
    assert mir_eval.beat.f_measure(truth, res.beat_times_s) >= (0.85 if "piano 84" in name else MIN_F)


def test_the_half_time_groove_comes_down_from_the_hats_pulse():
    """The tracker follows the even hi-hats to 140 BPM; the decision brings the grid down to 70 and says so."""
    y, sr, truth, counts, meter = render_groove_track("half-time 70")
    res = track_beats(y, sr=sr)
    assert any("tracked at 70." in w and "(x1/2;" in w for w in res.warnings)
    assert any(c.level == "tracker" and c.tempo_bpm == pytest.approx(140.0, rel=TEMPO_REL) for c in res.alternatives)


def _confident_meter_is_right(res, truth, counts, meter=4):
    """No meter, or a bar that puts a downbeat on every true one: the true meter or one dividing it (bars of
    2 in a 4/4 groove too short to tell beat 1 from 3). A meter on wrong downbeats is the outcome not allowed."""
    if res.meter is None:
        return np.all(res.beat_in_bar == 0) and res.meter_confidence == 0.0
    found = res.beat_times_s[res.beat_in_bar == 1]
    true_down = truth[counts == 1]
    recall = np.mean([np.min(np.abs(found - t)) <= 0.07 for t in true_down])
    return meter % res.meter == 0 and recall >= 0.9


def test_five_seconds_of_a_groove():
    y, sr, truth, counts, _ = render_groove_track("pop groove 100")
    n = int(5.0 * sr)
    res = track_beats(y[:n], sr=sr)
    keep = truth < 5.0
    assert res.tempo_bpm == pytest.approx(100.0, rel=TEMPO_REL)
    assert mir_eval.beat.f_measure(truth[keep], res.beat_times_s) >= MIN_F
    assert _confident_meter_is_right(res, truth[keep], counts[keep])


def test_a_long_break_in_a_groove():
    """Eight seconds of silence in the middle: the grid coasts through (the pulse goes on) and the bar holds."""
    y, sr, truth, counts, _ = render_groove_track("pop groove 100")
    gap = (truth > 12.0) & (truth < 20.0)
    y = y.copy()
    y[int(12.0 * sr):int(20.0 * sr)] = 0.0
    res = track_beats(y, sr=sr)
    outside = (res.beat_times_s < 12.0) | (res.beat_times_s > 20.0)
    assert mir_eval.beat.f_measure(truth[~gap], res.beat_times_s[outside]) >= MIN_F
    assert _confident_meter_is_right(res, truth, counts)


@pytest.mark.xfail(strict=True, reason="one global tempo: the tracker keeps 100 BPM over the 120 BPM half (beats F "
                   "0.23 there) and the bar of 4 found in the first half is named for the whole piece")
def test_a_tempo_change_halfway():
    """100 BPM, then 120 BPM: one grid cannot fit both; whatever it is, no confident wrong meter."""
    y1, sr, t1, c1, _ = render_groove_track("pop groove 100")
    cut = int(round((t1[32] - 0.05) * sr))
    fast = render_track(tempo_bpm=120, n_beats=48, style="folk", seed=4)
    y = np.concatenate([y1[:cut], fast[0][int(round((fast[2][0] - 0.05) * sr)):]])
    truth = np.concatenate([t1[:32], fast[2] - fast[2][0] + t1[32]])
    counts = np.concatenate([c1[:32], np.arange(48) % 4 + 1])  # folk: the accented one on its first beat
    res = track_beats(y, sr=sr)
    assert res.n_beats > 0 and res.tempo_bpm is not None
    assert _confident_meter_is_right(res, truth, counts)


@pytest.mark.parametrize("bpm", [72, 100, 128, 160])
def test_a_click_track_has_no_meter(bpm):
    y, sr, truth = render_track(tempo_bpm=bpm, n_beats=60)
    res = track_beats(y, sr=sr)
    assert res.meter is None and np.all(res.beat_in_bar == 0)
    assert mir_eval.beat.f_measure(truth, res.beat_times_s) >= 0.98


def test_silence_says_no_beat():
    res = track_beats(np.zeros(32000 * 5, np.float32), sr=32000)
    assert res.n_beats == 0 and res.alternatives == () and any("no beat" in w for w in res.warnings)

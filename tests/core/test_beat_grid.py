"""Beat grids as values (core/beat_grid.py): each correction's known answer, and what it refuses."""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core import beat_grid as bg
from dance_keypose.core.errors import InvalidInputError
from dance_keypose.core.params import TEMPO_LIMITS_BPM

FPS = 30.0


def grid(n=40, tempo=86.0, first=10.0) -> bg.BeatGrid:
    """A steady grid on scene frames with music times and counts in 4 (downbeat on beat 1)."""
    frames = first + np.arange(n) * FPS * 60.0 / tempo
    counts = (np.arange(n) - 1) % 4 + 1
    return bg.BeatGrid(times=frames, rate=FPS, audio_s=(frames - 4.0) / FPS, strength=np.linspace(0, 1, n),
                       beat_in_bar=counts, meter=4, meter_confidence=0.8, tempo_bpm=tempo)


def test_halve_twice_then_refuses_below_the_tempo_floor():
    """Three Halve clicks gave 10.8 BPM: the third is refused, naming the floor, and nothing changes."""
    g = grid(tempo=86.0)
    once = bg.halve(g)
    assert once.size == 20 and once.tempo_bpm == 43.0 and once.meter is None and once.adjusted == "halved"
    np.testing.assert_array_equal(once.times, g.times[0::2])
    np.testing.assert_array_equal(once.audio_s, g.audio_s[0::2])
    twice = bg.halve(once, keep_odd=True)
    assert twice.tempo_bpm == 21.5 and twice.adjusted == "halved, halved (odd beats)"
    np.testing.assert_array_equal(twice.times, g.times[2::4])
    with pytest.raises(InvalidInputError, match=f"10.8 BPM, outside {TEMPO_LIMITS_BPM[0]:g}-"):
        bg.halve(twice)


def test_halve_without_a_tempo_reads_it_from_the_intervals():
    g = bg.BeatGrid(times=np.arange(10) * 2.5)  # 24 BPM in seconds
    with pytest.raises(InvalidInputError, match="12.0 BPM"):
        bg.halve(g)


def test_double_puts_a_beat_half_way_and_refuses_above_the_ceiling():
    g = grid(n=3, tempo=100.0)
    d = bg.double(g)
    np.testing.assert_allclose(d.times, [g.times[0], g.times[:2].mean(), g.times[1], g.times[1:].mean(), g.times[2]])
    np.testing.assert_allclose(d.audio_s[1], g.audio_s[:2].mean())
    assert np.isnan(d.strength[1]) and d.strength[2] == g.strength[1]
    assert d.tempo_bpm == 200.0 and d.meter is None
    with pytest.raises(InvalidInputError, match="800.0 BPM"):
        bg.double(bg.double(bg.double(g)))


def test_shift_moves_frames_and_music_times_and_keeps_the_counts():
    g = grid()
    s = bg.shift(g, seconds=0.010)
    np.testing.assert_allclose(s.times, g.times + 0.3)  # 10 ms at 30 fps = 0.3 frames
    np.testing.assert_allclose(s.audio_s, g.audio_s + 0.010)
    np.testing.assert_array_equal(s.counts(), g.counts())
    assert s.adjusted == "shifted +10 ms" and bg.shift(g, seconds=0.0) is g
    with pytest.raises(InvalidInputError, match="finite"):
        bg.shift(g, seconds=float("nan"))


@pytest.mark.parametrize("on", ["times", "audio"])
def test_downbeat_on_either_clock_renumbers_from_the_nearest_beat(on):
    g = grid()
    at = g.times[6] + 2.0 if on == "times" else g.audio_s[6] + 0.05
    r = bg.with_downbeat(g, at=at, on=on, meter=3)
    assert r.meter == 3 and r.meter_confidence == 1.0 and r.adjusted == ""
    assert r.counts().tolist() == ((np.arange(40) - 6) % 3 + 1).tolist()
    assert r.bars()[[0, 3, 6]].tolist() == [1, 2, 3]


def test_downbeat_meter_defaults_to_the_grids_then_4():
    g = grid()
    assert bg.with_downbeat(g, at=g.times[2]).meter == 4
    unknown = bg.halve(g)
    r = bg.with_downbeat(unknown, at=unknown.times[1], note="downbeat at frame 12")
    assert r.meter == bg.DEFAULT_METER and r.counts()[:3].tolist() == [4, 1, 2]
    assert r.adjusted == "halved, downbeat at frame 12 (4 per bar)"
    with pytest.raises(InvalidInputError, match="no music times"):
        bg.with_downbeat(bg.BeatGrid(times=np.arange(5.0)), at=1.0, on="audio")


def test_select_keeps_the_bar_numbers_and_sorted_unique_drops_repeats():
    g = grid()
    cut = bg.select(g, np.arange(9, 20))
    assert cut.bars().tolist() == g.bars()[9:20].tolist() and cut.bars()[0] == 3
    messy = bg.BeatGrid(times=np.array([3.0, 1.0, 2.0, 1.0]), strength=np.array([0.3, 0.1, 0.2, 0.9]))
    tidy = bg.sorted_unique(messy)
    assert tidy.times.tolist() == [1.0, 2.0, 3.0] and tidy.strength.tolist() == [0.1, 0.2, 0.3]


def test_file_counts_fill_the_pickup_back_from_the_first_downbeat():
    counts, meter = bg.file_counts(np.array([0, 0, 1, 2, 3, 1, 2, 3]), 3)
    assert meter == 3 and counts.tolist() == [2, 3, 1, 2, 3, 1, 2, 3]
    assert bg.file_counts(np.array([2, 3, 2]), 3) == (None, None)
    assert bg.file_counts(None, None) == (None, None)


def test_counted_from_first_is_a_guess():
    r = bg.counted_from_first(bg.BeatGrid(times=np.arange(6.0)), 3)
    assert r.counts().tolist() == [1, 2, 3, 1, 2, 3] and r.meter_confidence == 0.0


def test_regrid_without_onsets_renumbers_a_forced_meter_from_the_old_downbeat():
    g = grid(n=8)
    new = g.times[0] + np.arange(15) * (g.times[1] - g.times[0]) / 2  # the doubled grid
    r = bg.regrid(g, new, tempo_bpm=172.0, meter=4)
    np.testing.assert_allclose(r.audio_s[::2], g.audio_s[:8])
    assert r.tempo_bpm == 172.0 and r.strength is None and r.meter == 4
    assert r.counts()[:3].tolist() == [3, 4, 1]  # the old first downbeat (beat 1) is at the new beat 2
    unknown = bg.regrid(g, new, tempo_bpm=172.0)
    assert unknown.meter is None and unknown.counts().tolist() == [0] * 15


def test_regrid_with_onsets_reads_strength_and_meter_there():
    fps_on = 100.0
    onset = np.zeros(2000)
    g = bg.BeatGrid(times=np.arange(32) * 0.5 + 0.1, audio_s=np.arange(32) * 0.5 + 0.1)
    idx = np.rint(g.audio_s * fps_on - 0.5).astype(int)
    onset[idx] = 1.0
    onset[idx[::3]] = 3.0  # accents every 3 beats
    r = bg.regrid(g, g.times, tempo_bpm=120.0, onset=onset, onset_fps=fps_on)
    assert r.meter == 3 and r.counts()[0] == 1 and r.strength[0] == 1.0 and r.strength[1] == pytest.approx(1 / 3)


def test_the_hint_to_mark_a_downbeat_is_dropped_once_marked():
    warnings = ("tempo at the edge", f"mark the first downbeat by hand ({bg.MARK_DOWNBEAT_HINT})")
    assert bg.without_downbeat_hint(warnings) == ("tempo at the edge",)

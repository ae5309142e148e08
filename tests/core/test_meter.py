"""Meter and downbeats (issue 11): beats per bar, downbeats, forced meter, counts from a chosen downbeat."""

from __future__ import annotations

import mir_eval
import numpy as np
import pytest

from dance_keypose.core.beats import track_beats, track_beats_from_onsets
from dance_keypose.core.errors import InvalidInputError
from dance_keypose.core.meter import bar_numbers, counts_from_downbeat, estimate_meter, renumber_from_downbeat
from dance_keypose.core.params import BeatParams
from dance_keypose_synth.music import TRACKS, render_track
from tests.conftest import shared_data


def test_a_synthetic_waltz_is_in_three_with_its_downbeats():
    y, sr, truth = render_track(tempo_bpm=87, n_beats=60, style="waltz", rubato=0.01)
    res = track_beats(y, sr=sr)
    assert res.meter == 3 and res.meter_confidence > 0.8
    assert mir_eval.beat.f_measure(truth[::3], res.beat_times_s[res.beat_in_bar == 1]) == 1.0
    assert set(res.beat_in_bar) == {1, 2, 3}


def test_folk_with_an_accented_one_is_in_four():
    y, sr, truth = render_track(**TRACKS["folk-like 96 BPM rubato"])
    res = track_beats(y, sr=sr)
    assert res.meter == 4
    assert mir_eval.beat.f_measure(truth[::4], res.beat_times_s[res.beat_in_bar == 1]) == 1.0
    np.testing.assert_array_equal(res.bar[:9], [1, 1, 1, 1, 2, 2, 2, 2, 3])


@pytest.mark.parametrize("name", ["click 72 BPM 32 kHz", "click 160 BPM 48 kHz",
                                  "kick on the beat, louder hat off the beat"])
def test_equal_beats_have_no_meter(name):
    y, sr, _ = render_track(**TRACKS[name])
    res = track_beats(y, sr=sr)
    assert res.meter is None and not res.beat_in_bar.any() and not res.bar.any()


def test_a_forced_meter_keeps_the_music_s_downbeat():
    y, sr, truth = render_track(tempo_bpm=87, n_beats=60, style="waltz")
    res = track_beats(y, sr=sr, params=BeatParams(meter=6))
    assert res.meter == 6 and set(res.beat_in_bar) == set(range(1, 7))
    down = res.beat_times_s[res.beat_in_bar == 1]
    assert mir_eval.beat.f_measure(truth[::3], down) == pytest.approx(2 * 10 / (20 + 10))  # every other "one"


def test_first_downbeat_renumbers_the_counts():
    y, sr, truth = render_track(tempo_bpm=87, n_beats=60, style="waltz")
    res = track_beats(y, sr=sr, first_downbeat_s=float(truth[1]) + 0.03)
    assert res.meter == 3 and res.meter_confidence == 1.0
    assert res.beat_in_bar[0] == 3 and res.beat_in_bar[1] == 1


def test_renumber_from_downbeat_is_pure_and_counts_back():
    beats = np.arange(10) * 0.5
    np.testing.assert_array_equal(renumber_from_downbeat(beats, meter=4, downbeat_s=1.1),
                                  [3, 4, 1, 2, 3, 4, 1, 2, 3, 4])
    np.testing.assert_array_equal(counts_from_downbeat(5, 3, 0), [1, 2, 3, 1, 2])
    np.testing.assert_array_equal(bar_numbers([3, 4, 1, 2, 3, 4, 1]), [0, 0, 1, 1, 1, 1, 2])
    assert renumber_from_downbeat([], meter=3, downbeat_s=0.0).size == 0


@pytest.mark.parametrize("bad", [1, 13, 2.0, True, "3"])
def test_a_bad_meter_is_refused(bad):
    with pytest.raises(InvalidInputError, match="meter"):
        renumber_from_downbeat([0.0, 0.5], meter=bad, downbeat_s=0.0)
    with pytest.raises(InvalidInputError, match="meter"):
        track_beats(np.zeros(32000, np.float32), sr=32000, params=BeatParams(meter=bad))


def test_too_few_bars_give_no_meter():
    m = estimate_meter([10, 50, 90, 130], onset=np.ones(200))
    assert m.meter is None and m.beat_in_bar.tolist() == [0, 0, 0, 0]


def test_from_onsets_matches_the_samples_entry_point():
    y, sr, truth = render_track(tempo_bpm=87, n_beats=60, style="waltz")
    res = track_beats(y, sr=sr, params=BeatParams(method="paper"))
    again = track_beats_from_onsets(res.band_onsets, onset_fps=res.onset_fps, params=BeatParams(method="paper"))
    np.testing.assert_array_equal(again.beat_times_s, res.beat_times_s)
    np.testing.assert_array_equal(again.beat_in_bar, res.beat_in_bar)
    with pytest.raises(InvalidInputError, match="onset_fps"):
        track_beats_from_onsets(res.onset, onset_fps=0.0)
    with pytest.raises(InvalidInputError, match="finite"):
        track_beats_from_onsets(np.full(100, np.nan), onset_fps=100.0)
    empty = track_beats_from_onsets(np.zeros(500), onset_fps=100.0)
    assert empty.n_beats == 0 and empty.warnings


def test_the_annotated_waltz_and_hainsworth_bars():
    """Real music with human downbeats: waltz in 3, hainsworth in 4, downbeat F >= 0.8 (±70 ms)."""
    from dance_keypose.core.audio import load_audio

    for folder, audio, ann, meter in [("ballroom_Waltz_Media-105901", "Media-105901.wav", "Media-105901.beats", 3),
                                      ("hainsworth_001", "hains001.flac", "hainsworth_001.beats", 4)]:
        y, sr = load_audio(shared_data("music", folder, audio))
        ref = np.loadtxt(shared_data("music", folder, ann))
        res = track_beats(y, sr=sr)
        assert res.meter == meter, folder
        down_f = mir_eval.beat.f_measure(ref[ref[:, 1] == 1, 0], res.beat_times_s[res.beat_in_bar == 1])
        assert down_f >= 0.8, (folder, down_f)


def test_a_waltz_tracked_at_twice_its_tempo_is_halved_by_its_meter():
    """Dance-with-Melody DANCE_W_14: the tracker alone finds 174 BPM (strong-weak pairs); the grid decision
    keeps 88 BPM in bars of 3, inside the waltz's 84-90 BPM. A tempo hint of 174 keeps the fast grid, whose
    strong-weak pairs are not ten times as likely a bar of 2 as anything else: no meter."""
    from dance_keypose.core.audio import load_audio

    folder = shared_data("dance", "DANCE_W_14")
    y, sr = load_audio(folder / "audio.mp3")
    seg = y[:int(1225 / 25 * sr)]  # the motion segment (config.json: start 0)
    res = track_beats(seg, sr=sr)
    assert 84.0 <= res.tempo_bpm <= 90.0 and res.meter == 3
    assert any("x1/2" in w and "bars of 3" in w for w in res.warnings)
    fast = track_beats(seg, sr=sr, params=BeatParams(tempo_hint_bpm=174.0))
    assert fast.tempo_bpm == pytest.approx(174.3, abs=1.0) and fast.meter is None


@pytest.mark.parametrize("name", ["flow_salsa", "flow", "flow_waltz"])
def test_a_forced_meter_on_music_without_bar_accents_counts_from_the_first_beat(name):
    """The flowing dances' music (a kick alike on every beat) marks no bar: with the meter forced, the phase is
    not guessed from noise; the first beat is one (as the dances start on a bar line), with a confidence of
    0 and a warning naming the fix."""
    from dance_keypose.core.params import BeatParams
    from dance_keypose_synth.scenarios import make_scenario

    sc = make_scenario(name, fps=30.0, sr=32000)
    meter = int(sc.plan.style.beats_per_bar)
    res = track_beats(sc.samples, sr=sc.sr, params=BeatParams(meter=meter))
    assert res.meter == meter and res.meter_confidence == 0.0
    assert res.beat_in_bar[0] == 1 and sc.plan.beat_in_bar[0] == 1
    found = res.beat_times_s[res.beat_in_bar == 1]
    assert mir_eval.beat.f_measure(sc.beat_times_s[sc.plan.beat_in_bar == 1], found) > 0.95  # flow: 3 beats missed
    assert any("does not mark the bars" in w and "--first-downbeat" in w for w in res.warnings)


@pytest.mark.parametrize("text, want", [("120", ("frame", 120.0)), (" 12.5 ", ("frame", 12.5)), ("-3", ("frame", -3.0)),
                                        ("4.5s", ("s", 4.5)), ("0S", ("s", 0.0)), ("4.5", ("frame", 4.5)),
                                        ("-1s", None), ("s", None), ("nan", None), ("inf s", None), ("", None)])
def test_parse_downbeat(text, want):
    from dance_keypose.core.meter import parse_downbeat

    if want is None:
        with pytest.raises(InvalidInputError, match="scene frame .* or a time of the music"):
            parse_downbeat(text)
    else:
        assert parse_downbeat(text) == want


@pytest.mark.xfail(strict=True, reason="issue 19: the grid decision's evidence for the cha-cha's bar (low-band accents "
                   "+0.5, harmonic change -1.0 for bars of 2; bars of 4 weaker) is below 'no bar': meter unknown")
def test_a_steady_studio_grid_keeps_its_bar():
    """The Dance-with-Melody cha-cha is on a studio grid (60.58 onset frames a beat, steady to 0.4 frame), whose
    beats fall at the same place between frames every 12 beats: the bar is still found (4/4 heard in 2)."""
    import json

    from dance_keypose.core.audio import load_audio

    folder = shared_data("dance", "DANCE_C_8")
    start_s = json.loads((folder / "config.json").read_text())["start_position"] / 25.0  # 25 fps music frames
    y, sr = load_audio(folder / "audio.mp3")
    res = track_beats(y[int(start_s * sr):int((start_s + 1271 / 25.0) * sr)], sr=sr)
    assert res.tempo_bpm == pytest.approx(123.9, abs=1.0) and res.meter in (2, 4)

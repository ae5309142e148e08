"""Music whose tempo changes is tracked in sections, each at its own tempo (core/tempo_sections.py)."""

from __future__ import annotations

import mir_eval
import numpy as np
import pytest

from dance_keypose.core.beat_steps import TEMPO_SMOOTH_FRAMES, gaussian_smooth, interval_robust
from dance_keypose.core.beats import track_beats
from dance_keypose.core.log_evidence import tempo_prior
from dance_keypose.core.tempo_sections import folded_ratio, tempo_sections
from dance_keypose_synth.music import TRACKS, render_tempo_change, render_track


@pytest.mark.parametrize("before, after, style", [(100, 130, "waltz"), (130, 100, "click"), (100, 80, "folk"),
                                                  (90, 120, "kick_hat")])
def test_a_tempo_change_is_tracked_at_both_tempi(before, after, style):
    """One interval for the whole piece left one part's beats between its onsets (F 0.57-0.69 on these); each
    section is tracked over its own range widened by a window, joined where the beats stand on onsets."""
    y, sr, truth = render_tempo_change(before, after, style=style)
    res = track_beats(y, sr=sr)
    assert mir_eval.beat.f_measure(truth, res.beat_times_s) >= 0.95
    change = [w for w in res.warnings if w.startswith("the tempo changes at")]
    assert len(change) == 1 and f"{before} -> {after} BPM" in change[0]
    said_s = float(change[0].split("at ")[1].split(" s")[0])
    assert abs(said_s - truth[39]) <= 60.0 / max(before, after)  # where the last beat of the old tempo is
    assert not any("no onset" in w for w in res.warnings)  # the beats of the other tempo in a margin are not kept


def test_a_click_track_that_changes_tempo_names_no_meter():
    """Clicks alike have no bar; tracked at one tempo, the misplaced half's beats were read as bars of 3
    (confidence 0.99)."""
    y, sr, _ = render_tempo_change(130, 100, style="click")
    res = track_beats(y, sr=sr)
    assert res.meter is None or res.meter_confidence < 0.5


@pytest.mark.parametrize("name", ["drift +3 %", "drift -3 %", "folk-like 96 BPM rubato", "folk-like 85 BPM rubato",
                                  "pause of 4 beats"])
def test_music_of_one_tempo_is_one_section(name):
    """Drift and rubato are followed by the tracker itself: no cut."""
    y, sr, _ = render_track(**TRACKS[name])
    res = track_beats(y, sr=sr)
    d = gaussian_smooth(res.onset / res.onset.mean(), TEMPO_SMOOTH_FRAMES)
    fps = res.onset_fps
    lag_lo, lag_hi = int(fps * 60 / 400), min(int(np.ceil(fps * 60 / 20)), (d.size - 3) // 2)
    interval = interval_robust(d, lag_lo, lag_hi, fps, None)
    assert tempo_sections(d, interval, lag_lo, lag_hi, fps) == [(0, d.size)]
    assert not any(w.startswith("the tempo changes") for w in res.warnings)


def test_octaves_fold_to_the_same_tempo():
    r = folded_ratio(np.array([50.0, 100.0, 200.0, 130.0, 77.0]), 100.0)
    assert np.allclose(r[:3], 0.0)
    assert r[3] == pytest.approx(np.log2(1.3)) and r[4] == pytest.approx(np.log2(1.54) - 1.0)


def test_the_tempo_prior_of_one_tempo_beat_by_beat_is_that_tempo_s():
    assert tempo_prior(np.full(7, 140.0)) == pytest.approx(tempo_prior(140.0), abs=1e-12)
    assert tempo_prior(np.array([100.0, 200.0])) == pytest.approx(0.5 * (tempo_prior(100.0) + tempo_prior(200.0)))

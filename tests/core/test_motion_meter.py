"""The bar from the motion (core/motion_meter.py): the novelty's peaks keep a phase modulo the bar."""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core.meter import counts_from_downbeat as counts
from dance_keypose.core.motion_meter import choose_bars, estimate_motion_meter


def _novelty(n, starts, rng, noise=0.3):
    nov = noise * rng.normal(size=n)
    nov[starts] += 3.0
    return nov


@pytest.mark.parametrize("meter,phase", [(4, 1), (3, 2), (2, 0)])
def test_peaks_on_one_phase_give_the_bar(meter, phase):
    rng = np.random.default_rng(meter)
    n = 60
    # moves of 1..3 bars: every start on the phase, not every bar line a start
    starts = [phase]
    while True:
        nxt = starts[-1] + meter * int(
            rng.integers(1, 4 if meter > 2 else 2)
        )  # meter 2: every bar (else 4 fits as well)
        if nxt >= n:
            break
        starts.append(nxt)
    est = estimate_motion_meter(_novelty(n, starts, rng))
    assert (est.meter, est.source) == (meter, "motion")
    np.testing.assert_array_equal(np.flatnonzero(est.beat_in_bar == 1) % meter, phase)
    assert est.confidence > 0.6


def test_peaks_on_every_phase_give_little_confidence():
    rng = np.random.default_rng(5)
    nov = rng.normal(size=80)
    est = estimate_motion_meter(nov)
    assert est.confidence < 0.35
    assert estimate_motion_meter(-np.ones(40)).source == "none"  # no positive peak
    assert estimate_motion_meter(np.ones(5)).beat_in_bar is None  # too short for a bar of 4


def test_counts_and_the_music_kept_when_surer():
    np.testing.assert_array_equal(counts(7, 3, 1), [3, 1, 2, 3, 1, 2, 3])
    rng = np.random.default_rng(1)
    nov = _novelty(48, list(range(1, 48, 4)), rng)
    music = counts(48, 4, 0)
    assert choose_bars(nov, music).source == "music"  # meter_confidence 1: the user's or a file's
    motion = choose_bars(nov, music, meter_confidence=0.1)
    assert motion.source == "motion" and motion.meter == 4 and motion.beat_in_bar[1] == 1
    assert motion.confidence > 0.8
    kept = choose_bars(nov, music, meter_confidence=motion.confidence)  # as sure as the motion: the music's
    assert kept.source == "music" and kept.confidence == pytest.approx(motion.confidence)

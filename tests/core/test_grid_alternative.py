"""An alternative grid of the grid decision laid on the chosen grid (issue 19): the chosen grid doubled,
halved (either beats), shifted by half a beat or only counted again, as the candidates were built."""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core.beat_grid import BeatGrid
from dance_keypose.core.errors import InvalidInputError
from dance_keypose.core.grid_alternative import alternative_grid

#: The chosen grid: 24 beats at 120 BPM from 1.0 s (take seconds), counted in 4, with music times.
T = 1.0 + 0.5 * np.arange(24)


def _chosen(rate: float = 1.0) -> BeatGrid:
    counts = (np.arange(24) % 4) + 1
    return BeatGrid(times=T * rate, rate=rate, audio_s=T + 3.0, strength=np.full(24, 0.5), beat_in_bar=counts,
                    meter=4, meter_confidence=0.9, tempo_bpm=120.0)


@pytest.mark.parametrize("rate", [1.0, 60.0])
def test_twice_the_tempo_is_the_beats_and_their_midpoints_in_plain_counts(rate):
    grid, how = alternative_grid(_chosen(rate), tempo_bpm=240.0, meter=None, beat_s=1.0)
    assert how == "doubled"
    assert np.allclose(grid.seconds(), 1.0 + 0.25 * np.arange(47))
    assert np.allclose(grid.audio_s, grid.seconds() + 3.0)
    assert grid.meter is None and not grid.counts().any() and grid.tempo_bpm == 240.0


def test_half_the_tempo_keeps_the_beats_of_its_phase_and_counts_in_its_meter():
    grid, how = alternative_grid(_chosen(), tempo_bpm=60.0, meter=3, beat_s=1.5, downbeat_s=2.5)
    assert how == "halved, other beats"
    assert np.allclose(grid.seconds(), T[1::2])
    assert grid.meter == 3 and grid.counts()[grid.seconds() == 2.5][0] == 1
    assert list(grid.counts()[:4]) == [3, 1, 2, 3]
    even, how = alternative_grid(_chosen(), tempo_bpm=60.0, meter=None, beat_s=0.0)  # before the grid: moved on
    assert how == "halved" and np.allclose(even.seconds(), T[0::2])


def test_half_a_beat_off_is_the_midpoints_and_the_same_beats_only_recount():
    grid, how = alternative_grid(_chosen(), tempo_bpm=119.0, meter=None, beat_s=1.25)
    assert how == "off-beats" and np.allclose(grid.seconds(), T[:-1] + 0.25)
    same, how = alternative_grid(_chosen(), tempo_bpm=120.0, meter=3, beat_s=1.0, downbeat_s=1.0)
    assert how == "same beats" and np.allclose(same.seconds(), T)
    assert list(same.counts()[:4]) == [1, 2, 3, 1] and same.meter_confidence == 0.0


def test_a_tempo_that_is_no_octave_of_the_chosen_one_or_outside_the_limits_is_refused():
    with pytest.raises(InvalidInputError, match="not twice, half"):
        alternative_grid(_chosen(), tempo_bpm=90.0, meter=None, beat_s=1.0)
    with pytest.raises(InvalidInputError, match="outside"):
        alternative_grid(_chosen(), tempo_bpm=15.0, meter=None, beat_s=1.0)
    with pytest.raises(InvalidInputError):
        alternative_grid(BeatGrid(times=np.array([1.0])), tempo_bpm=120.0, meter=None, beat_s=1.0)

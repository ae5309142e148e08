"""The ballroom-like generator (dance_keypose_synth/ballroom.py): known figures, mirrored instances, two dancers."""

import numpy as np
import pytest

from dance_keypose.core.errors import InvalidInputError
from dance_keypose_synth.ballroom import (
    BALLROOM_SCENARIOS,
    BALLROOM_STYLES,
    ballroom_plan,
    make_ballroom_pair,
    make_ballroom_scenario,
)


@pytest.mark.parametrize("name", BALLROOM_SCENARIOS)
def test_figures_start_on_their_beats_and_six_beat_figures_leave_the_bar(name):
    style = BALLROOM_STYLES[name]
    plan = ballroom_plan(style, seed=0)
    lengths = np.diff(plan.move_start_beats)
    assert set(lengths) <= set(style.figure_beats)
    assert plan.move_start_beats[0] == style.beats_per_bar  # one bar of lead-in
    if 6 in style.figure_beats and style.beats_per_bar == 4:
        assert np.any(plan.beat_in_bar[plan.move_start_beats[:-1]] != 1)  # a figure that starts off the bar line


def test_the_same_seed_gives_the_same_take_and_another_seed_another():
    a = make_ballroom_scenario("ballroom_tango", seed=3, fps=30.0)
    b = make_ballroom_scenario("ballroom_tango", seed=3, fps=30.0)
    c = make_ballroom_scenario("ballroom_tango", seed=4, fps=30.0)
    np.testing.assert_array_equal(a.take.root_positions_m, b.take.root_positions_m)
    assert not np.array_equal(a.take.root_positions_m[:100], c.take.root_positions_m[:100])


def test_the_dancer_travels_round_the_room_with_the_arms_in_a_frame():
    sc = make_ballroom_scenario("ballroom_tango", seed=0, fps=30.0)
    pos = sc.take.positions()
    travel = np.ptp(pos["waist"][:, :2], axis=0)
    assert np.all(travel > 2.0)  # metres in both directions of the floor
    arm = np.linalg.norm(pos["hand_l"] - pos["shoulder_l"], axis=1).std()
    leg = np.linalg.norm(pos["foot_l"] - pos["hip_l"], axis=1).std()
    assert arm < leg  # the frame keeps the arms stiller than the legs


def test_half_the_mirror_scenario_is_mirrored_and_the_pair_has_its_notes():
    plan = make_ballroom_scenario("ballroom_mirror", seed=0, fps=30.0).plan
    assert 0 < sum(plan.mirrored) < len(plan.mirrored)
    a, b = make_ballroom_pair("ballroom_latin", seed=0, fps=30.0)
    assert sorted(n for n in b.plan.dancer_notes if n) == ["different", "larger", "late"]
    np.testing.assert_array_equal(a.plan.beat_times_s, b.plan.beat_times_s)
    assert a.plan.move_order == b.plan.move_order
    with pytest.raises(InvalidInputError, match="unknown ballroom scenario"):
        make_ballroom_scenario("foxtrot")

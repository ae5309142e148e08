"""Segment labels (core/labels.py): repeated moves share a label, in every mode."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from dance_keypose.core.errors import InvalidInputError
from dance_keypose.core.labels import SEGMENTS_SCHEMA, choose_cut, label_name, label_segments, schema2_segments
from dance_keypose.core.move_params import LabelParams
from dance_keypose_synth import make_scenario


def _true_segments(sc):
    idx = np.rint(sc.plan.boundary_times_s * sc.take.fps).astype(int)
    return [(int(a), int(b) - 1) for a, b in zip(idx[:-1], idx[1:])]


def _same_partition(a, b) -> bool:
    return all((a[i] == a[j]) == (b[i] == b[j]) for i in range(len(a)) for j in range(len(a)))


@pytest.mark.parametrize("name,bar_units", [("flow", True), ("flow_waltz", True), ("flow_mixed", True),
                                            ("flow", False), ("flow_waltz", False), ("flow_mixed", False)])
def test_true_segments_get_the_true_labels(name, bar_units):
    sc = make_scenario(name, seed=0, with_music=False)
    segs = _true_segments(sc)
    out = label_segments(sc.take.positions(), fps=sc.take.fps, segments=segs, beat_times_s=sc.plan.beat_times_s,
                         params=replace(LabelParams(), bar_units=bar_units))
    assert out.units == ("bars" if bar_units else "segments")
    assert _same_partition(out.labels, sc.plan.labels)
    assert not any(s.parts for s in out.segments)  # true moves: no compound
    # the nearest other segment is the same move danced again
    for i, seg in enumerate(out.segments):
        assert seg.frames == segs[i]
        assert sc.plan.labels[seg.similar_to] == sc.plan.labels[i] and seg.similar_to != i
        if not bar_units:  # the cut is between segments (with bars, between bars)
            assert seg.distance < out.cut_distance
    assert out.labels[0] == "A" and sorted(set(out.labels)) == [label_name(k) for k in range(len(set(out.labels)))]
    assert dict(out.counts) == {lab: out.labels.count(lab) for lab in set(out.labels)}
    assert sum(out.counts.values()) == len(segs)


def test_a_move_danced_at_a_drifting_tempo_keeps_its_label():
    sc = make_scenario("flow", seed=1, with_music=False, drift=0.12)  # up to 12 % faster mid-take
    out = label_segments(sc.take.positions(), fps=sc.take.fps, segments=_true_segments(sc),
                         beat_times_s=sc.plan.beat_times_s)
    assert _same_partition(out.labels, sc.plan.labels)


def test_label_names_and_the_cut():
    assert [label_name(k) for k in (0, 1, 25, 26, 27, 52)] == ["A", "B", "Z", "AA", "AB", "BA"]
    # merges at 0.1, 0.12, 0.15 (same moves) then 0.8, 0.9: the widest gap is 0.15 .. 0.8
    assert choose_cut(np.array([0.1, 0.12, 0.15, 0.8, 0.9]), 1.0, (0.05, 0.95)) == pytest.approx(0.475)
    assert choose_cut(np.array([2.0, 3.0]), 1.0, (0.3, 0.9)) == pytest.approx(0.9)  # no gap inside


def test_few_segments_and_bad_segments():
    sc = make_scenario("flow", seed=0, with_music=False)
    pos, fps = sc.take.positions(), sc.take.fps
    one = label_segments(pos, fps=fps, segments=[(0, sc.take.n_frames - 1)])
    assert one.labels == ("A",) and one.segments[0].similar_to is None and dict(one.counts) == {"A": 1}
    two = label_segments(pos, fps=fps, segments=[(0, 99), (100, 199)])
    assert two.labels == ("A", "B") and two.segments[0].similar_to == 1
    with pytest.raises(InvalidInputError, match="outside"):
        label_segments(pos, fps=fps, segments=[(0, sc.take.n_frames)])
    with pytest.raises(InvalidInputError, match="pair"):
        label_segments(pos, fps=fps, segments=[(0,)])


def test_schema2_objects_from_either_schema():
    assert SEGMENTS_SCHEMA == 2
    old = [[0, 10], (11, 20)]
    assert schema2_segments(old) == [{"frames": [0, 10], "label": None, "similar_to": None, "distance": None},
                                     {"frames": [11, 20], "label": None, "similar_to": None, "distance": None}]
    sc = make_scenario("flow", seed=0, with_music=False)
    out = label_segments(sc.take.positions(), fps=sc.take.fps, segments=_true_segments(sc)[:4])
    new = [s.as_dict() for s in out.segments]
    assert schema2_segments(new) == new and new[0]["label"] == "A"


def _merge(segs, i):
    """Segments with segment ``i`` and ``i + 1`` as one (a missed boundary)."""
    return segs[:i] + [(segs[i][0], segs[i + 1][1])] + segs[i + 2:]


@pytest.mark.parametrize("name,meter", [("flow", True), ("flow", False), ("flow_salsa", True), ("flow_mixed", False)])
def test_a_missed_boundary_gives_a_compound_of_the_two_moves(name, meter):
    sc = make_scenario(name, seed=0, with_music=False)
    segs, truth = _true_segments(sc), list(sc.plan.labels)
    pos, fps, plan = sc.take.positions(), sc.take.fps, sc.plan
    i = 3
    out = label_segments(pos, fps=fps, segments=_merge(segs, i), beat_times_s=plan.beat_times_s,
                         beat_in_bar=plan.beat_in_bar if meter else None)
    assert out.units == "bars" and out.bar_source == ("music" if meter else "motion")
    merged = out.segments[i]
    assert merged.label == "+".join(lab for _, lab in merged.parts) and len(merged.parts) == 2
    # the parts are the two true moves, split at the true boundary, and named as those moves elsewhere
    assert [f for f, _ in merged.parts] == [segs[i], segs[i + 1]]
    moves = [sp for s in out.segments for sp in s.spans()]
    assert [f for f, _ in moves] == segs
    assert _same_partition([lab for _, lab in moves], truth)
    d = merged.as_dict()
    assert d["parts"] == [{"frames": list(segs[i]), "label": merged.parts[0][1]},
                          {"frames": list(segs[i + 1]), "label": merged.parts[1][1]}]
    assert schema2_segments([d]) == [d]


def test_an_extra_boundary_inside_a_move_leaves_the_other_labels_alone():
    sc = make_scenario("flow", seed=1, with_music=False)  # moves of two bars, each bar the same cycle
    segs, truth = _true_segments(sc), list(sc.plan.labels)
    plan = sc.plan
    a, b = segs[4]
    mid = int(np.rint(plan.beat_times_s[plan.move_start_beats[4] + 4] * sc.take.fps))  # the move's second bar
    split = segs[:4] + [(a, mid - 1), (mid, b)] + segs[5:]
    out = label_segments(sc.take.positions(), fps=sc.take.fps, segments=split, beat_times_s=plan.beat_times_s,
                         beat_in_bar=plan.beat_in_bar)
    labels = list(out.labels)
    assert labels[4] == labels[5]  # both halves are the move's one-bar cycle: its label
    assert _same_partition(labels[:5] + labels[6:], truth)


def test_short_segments_keep_the_segment_units():
    """Segments shorter than a bar (the stop modes' key poses on every beat) are compared as segments."""
    sc = make_scenario("flow", seed=0, with_music=False)
    plan = sc.plan
    idx = np.rint(plan.beat_times_s * sc.take.fps).astype(int)
    segs = [(int(x), int(y) - 1) for x, y in zip(idx[:-1], idx[1:])]
    out = label_segments(sc.take.positions(), fps=sc.take.fps, segments=segs, beat_times_s=plan.beat_times_s,
                         beat_in_bar=plan.beat_in_bar)
    assert out.units == "segments" and out.bar_source == "none" and not any(s.parts for s in out.segments)


def test_silhouette_of_a_clear_clustering():
    from dance_keypose.core.labels import silhouette

    x = np.array([0.0, 0.1, 5.0, 5.1])
    d = np.abs(x[:, None] - x[None, :])
    # a = 0.1, b = mean distance to the other pair: 5.05 (items 0 and 3), 4.95 (items 1 and 2)
    expected = np.mean([(5.05 - 0.1) / 5.05, (4.95 - 0.1) / 4.95, (4.95 - 0.1) / 4.95, (5.05 - 0.1) / 5.05])
    assert silhouette(d, np.array([1, 1, 2, 2])) == pytest.approx(expected)
    # singletons count 0; items 2 and 3: b = the nearer singleton, 4.9 and 5.0
    assert silhouette(d, np.array([1, 2, 3, 3])) == pytest.approx(np.mean([0, 0, (4.9 - 0.1) / 4.9, (5.0 - 0.1) / 5.0]))


def test_a_waltz_move_cut_at_its_inner_bar_line_keeps_its_label_on_both_halves():
    """A waltz move is two different bars: cut in two, each half is no move seen elsewhere, together
    they are the move danced whole twice elsewhere: both halves take its label."""
    sc = make_scenario("flow_waltz", seed=0, with_music=False)
    segs, truth, plan = _true_segments(sc), list(sc.plan.labels), sc.plan
    i = 2
    a, b = segs[i]
    mid = int(np.rint(plan.beat_times_s[plan.move_start_beats[i] + 3] * sc.take.fps))  # its second bar
    split = segs[:i] + [(a, mid - 1), (mid, b)] + segs[i + 1:]
    assert truth.count(truth[i]) >= 3
    out = label_segments(sc.take.positions(), fps=sc.take.fps, segments=split, beat_times_s=plan.beat_times_s,
                         beat_in_bar=plan.beat_in_bar)
    labels = list(out.labels)
    assert labels[i] == labels[i + 1] and not out.segments[i].parts
    assert _same_partition(labels[:i + 1] + labels[i + 2:], truth)


@pytest.mark.parametrize("share", [0.5, 0.8])
@pytest.mark.parametrize("skeleton", ["full", "required roles"])
def test_the_lower_and_upper_body_share_the_distance_whatever_joints_they_have(share, skeleton):
    """The lower body (knees, feet, toes, the waist's travel) carries ``lower_body_share`` of the
    tracks' variance, the upper body the rest, however many joints each has; the hips are left out."""
    from dance_keypose.core.params import ALL_ROLES, REQUIRED_ROLES
    from dance_keypose.core.segment_features import LOWER_ROLES, standard_tracks

    sc = make_scenario("flow", seed=0, with_music=False)
    pos = sc.take.positions()
    if skeleton != "full":
        pos = {r: pos[r] for r in REQUIRED_ROLES}
    tracks = standard_tracks(pos, fps=sc.take.fps, params=replace(LabelParams(), lower_body_share=share)).values
    kept = [r for r in ALL_ROLES if r in pos and r not in ("waist", "hip_l", "hip_r")]
    lower = np.array([r in LOWER_ROLES for r in kept for _ in range(3)] + [True] * 3)
    assert tracks.shape[1] == lower.size  # three columns per role but the waist and hips, and the waist's velocity
    var = tracks.var(axis=0)
    assert var.sum() == pytest.approx(lower.size)
    assert var[lower].sum() / var.sum() == pytest.approx(share)

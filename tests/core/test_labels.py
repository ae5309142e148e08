"""Segment labels (core/labels.py): repeated moves share a label, in every mode."""

from __future__ import annotations

import numpy as np
import pytest

from dance_keypose.core.errors import InvalidInputError
from dance_keypose.core.labels import (SEGMENTS_SCHEMA, choose_cut, label_name, label_segments,
                                       schema2_segments)
from dance_keypose.core.synth import make_scenario


def _true_segments(sc):
    idx = np.rint(sc.plan.boundary_times_s * sc.take.fps).astype(int)
    return [(int(a), int(b) - 1) for a, b in zip(idx[:-1], idx[1:])]


def _same_partition(a, b) -> bool:
    return all((a[i] == a[j]) == (b[i] == b[j]) for i in range(len(a)) for j in range(len(a)))


@pytest.mark.parametrize("name", ["flow", "flow_waltz", "flow_mixed"])
def test_true_segments_get_the_true_labels(name):
    sc = make_scenario(name, seed=0, with_music=False)
    segs = _true_segments(sc)
    out = label_segments(sc.take.positions(), fps=sc.take.fps, segments=segs, beat_times_s=sc.plan.beat_times_s)
    assert _same_partition(out.labels, sc.plan.labels)
    # the nearest other segment is the same move danced again
    for i, seg in enumerate(out.segments):
        assert seg.frames == segs[i]
        assert sc.plan.labels[seg.similar_to] == sc.plan.labels[i] and seg.similar_to != i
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

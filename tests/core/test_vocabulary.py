"""The move vocabulary: one name per figure across takes (core/vocabulary.py)."""

import json

import numpy as np
import pytest

from dance_keypose.core import vocabulary as voc
from dance_keypose.core import vocabulary_file as vf
from dance_keypose.core.errors import InvalidInputError
from dance_keypose.core.labels import label_segments
from dance_keypose_synth import make_scenario

#: The vocabulary file keeps 6 decimals of each vector: a distance of 1e-5 at most.
FILE_ROUNDING = 1e-4


def _take(mirror=False):
    sc = make_scenario("flow", seed=1, with_music=False)
    pos, plan = sc.take.positions(), sc.plan
    if mirror:  # the same dance left-right swapped: world x negated, left and right roles exchanged
        swap = {r: r[:-2] + ("_r" if r.endswith("_l") else "_l") if r.endswith(("_l", "_r")) else r for r in pos}
        pos = {swap[r]: p * np.array([-1.0, 1.0, 1.0]) for r, p in pos.items()}
    idx = np.rint(plan.boundary_times_s * sc.take.fps).astype(int)
    segs = [(int(a), int(b) - 1) for a, b in zip(idx[:-1], idx[1:])]
    lab = label_segments(pos, fps=sc.take.fps, segments=segs, beat_times_s=plan.beat_times_s,
                         beat_in_bar=plan.beat_in_bar)
    return pos, sc.take.fps, plan, lab


def test_the_same_take_twice_reuses_every_entry(tmp_path):
    pos, fps, plan, lab = _take()
    first, vocab = voc.label_with_vocabulary(pos, fps=fps, labels=lab, beat_times_s=plan.beat_times_s, source="a")
    path = tmp_path / "vocab.json"
    vf.write(path, vocab)
    again, vocab2 = voc.label_with_vocabulary(pos, fps=fps, labels=lab, beat_times_s=plan.beat_times_s,
                                              vocabulary=vf.read(path), source="b")
    assert again.labels == first.labels
    assert vocab2.names() == vocab.names()
    assert all(e.sources == ("a", "b") for e in vocab2.entries)
    assert all(s.entry == s.label for s in again.segments)
    # each segment met before: distance 0 but for the file's 6 decimals
    assert [s.entry_distance for s in again.segments] == pytest.approx([0.0] * len(again.segments), abs=FILE_ROUNDING)
    assert again.segments[0].as_dict()["vocabulary"]["entry"] == again.labels[0]


def test_a_mirrored_dancer_gets_the_same_names_and_is_marked_mirrored():
    pos, fps, plan, lab = _take()
    first, vocab = voc.label_with_vocabulary(pos, fps=fps, labels=lab, beat_times_s=plan.beat_times_s)
    mpos, _, _, mlab = _take(mirror=True)
    second, vocab2 = voc.label_with_vocabulary(mpos, fps=fps, labels=mlab, beat_times_s=plan.beat_times_s,
                                               vocabulary=vocab)
    assert second.labels == first.labels
    assert vocab2.names() == vocab.names()
    assert all(s.entry_mirrored for s in second.segments)


def test_the_file_round_trips_and_bad_files_are_refused(tmp_path):
    pos, fps, plan, lab = _take()
    _, vocab = voc.label_with_vocabulary(pos, fps=fps, labels=lab, beat_times_s=plan.beat_times_s)
    path = tmp_path / "v.json"
    vf.write(path, vocab)
    back = vf.read(path)
    assert back.names() == vocab.names() and back.dims == vocab.dims
    np.testing.assert_allclose(back.entries[0].vectors, vocab.entries[0].vectors, atol=1e-5)
    assert list(tmp_path.iterdir()) == [path]  # no temporary file left
    assert vf.read(tmp_path / "absent.json") is None
    doc = json.loads(path.read_text())
    for change, match in [({"kind": "other"}, "not a dance_keypose"), ({"schema": 99}, "schema 99"),
                          ({"n_samples": 3}, "malformed")]:
        path.write_text(json.dumps({**doc, **change}))
        with pytest.raises(InvalidInputError, match=match):
            vf.read(path)
    other = voc.Vocabulary(("hand_l.x",), 32)
    with pytest.raises(InvalidInputError, match="other joints"):
        voc.merge(other, vocab)


def test_merge_adds_only_unseen_figures():
    pos, fps, plan, lab = _take()
    _, vocab = voc.label_with_vocabulary(pos, fps=fps, labels=lab, beat_times_s=plan.beat_times_s)
    assert voc.merge(vocab, vocab).names() == vocab.names()
    half = voc.Vocabulary(vocab.dims, vocab.n_samples, vocab.entries[:1])
    assert voc.merge(half, vocab).names() == vocab.names()


def test_a_take_run_again_replaces_its_own_counts_and_adds_no_exemplars(tmp_path):
    pos, fps, plan, lab = _take()
    path = tmp_path / "vocab.json"
    _, once = voc.label_with_vocabulary(pos, fps=fps, labels=lab, beat_times_s=plan.beat_times_s, source="a")
    vf.write(path, once)
    _, twice = voc.label_with_vocabulary(pos, fps=fps, labels=lab, beat_times_s=plan.beat_times_s,
                                         vocabulary=vf.read(path), source="a")  # the same take again
    assert [e.count for e in twice.entries] == [e.count for e in once.entries]
    assert [len(e.vectors) for e in twice.entries] == [len(e.vectors) for e in once.entries]
    assert all(dict(e.per_source) == {"a": e.count} for e in twice.entries)
    _, other = voc.label_with_vocabulary(pos, fps=fps, labels=lab, beat_times_s=plan.beat_times_s,
                                         vocabulary=twice, source="b")  # another take: its segments add
    assert [e.count for e in other.entries] == [2 * e.count for e in once.entries]
    assert all(dict(e.per_source) == {"a": e.count // 2, "b": e.count // 2} for e in other.entries)
    vf.write(path, other)
    assert [dict(e.per_source) for e in vf.read(path).entries] == [dict(e.per_source) for e in other.entries]


def test_a_file_without_per_take_counts_keeps_them_and_adds():
    pos, fps, plan, lab = _take()
    _, vocab = voc.label_with_vocabulary(pos, fps=fps, labels=lab, beat_times_s=plan.beat_times_s, source="a")
    doc = voc.to_json(vocab)
    for e in doc["entries"]:
        del e["per_source"]  # as files written before per-take counts
    old = voc.from_json(doc)
    _, again = voc.label_with_vocabulary(pos, fps=fps, labels=lab, beat_times_s=plan.beat_times_s, vocabulary=old,
                                         source="a")
    assert [e.count for e in again.entries] == [2 * e.count for e in vocab.entries]  # nothing to tell a re-run by

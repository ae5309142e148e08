"""The run's figure shows the segments: a label ribbon under the speed panels and the beats'
self-similarity matrix with the key poses and the labels, read back from the Axes' artists."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from dance_keypose.core.labels import label_segments  # noqa: E402
from dance_keypose.core.moves import detect_moves  # noqa: E402
from dance_keypose.core.params import KeyPoseParams  # noqa: E402
from dance_keypose.figures.moves import GID_BOUNDARY, GID_LABEL, GID_RIBBON  # noqa: E402
from dance_keypose.figures.run import figure_of, write_figure  # noqa: E402
from dance_keypose.run_options import RunOptions  # noqa: E402
from dance_keypose.run_result import Beats, RunResult, TakeClock  # noqa: E402
from dance_keypose_synth import make_scenario  # noqa: E402

FPS = 60.0


@pytest.fixture(scope="module")
def moves_run():
    """A RunResult of mode moves on a flowing dance (no Blender: the take's positions as the run reads them)."""
    sc = make_scenario("flow", seed=0, fps=FPS, with_music=False)
    pos = sc.take.positions()
    n = next(iter(pos.values())).shape[0]
    clock = TakeClock(fps=FPS, frame0=1, n_frames=n)
    kp = detect_moves(pos, fps=FPS, beat_times_s=sc.beat_times_s)
    beats = Beats(frames=clock.frames(sc.beat_times_s), audio_s=None, strength=None, tempo_bpm=sc.tempo_bpm,
                  source="file", key="k")
    result = RunResult(scene="S", options=RunOptions(keypose=KeyPoseParams(mode="moves")), clock=clock, beats=beats,
                       armature="Dancer", take=SimpleNamespace(positions=pos, method="fast", reason=""), keyposes=kp)
    labels = label_segments(pos, fps=FPS, segments=result.segment_indices(), beat_times_s=sc.beat_times_s)
    return RunResult(**{**result.__dict__, "labels": labels})


def _axes(fig, label):
    (ax,) = [a for a in fig.axes if a.get_label() == label]
    return ax


def test_the_ribbon_under_the_speeds_writes_each_segments_label(moves_run):
    fig = figure_of(moves_run)
    ribbon = _axes(fig, "moves")
    labels = moves_run.segment_labels()
    assert len(labels) >= 5 and len(set(labels)) < len(labels)  # moves repeat
    spans = [((a) / FPS, (b + 1) / FPS) for a, b in moves_run.segment_indices()]
    texts = [(t.get_position()[0], t.get_text()) for t in ribbon.texts if t.get_gid() == GID_LABEL]
    assert texts == [(pytest.approx(0.5 * (t0 + t1)), lab) for (t0, t1), lab in zip(spans, labels)]
    bars = [p for p in ribbon.patches if p.get_gid() == GID_RIBBON]
    assert [(b.get_x(), b.get_width()) for b in bars] == [(pytest.approx(t0), pytest.approx(t1 - t0))
                                                         for t0, t1 in spans]
    names = [a.get_label() for a in fig.axes]
    assert names.index("CM") < names.index("moves") < names.index("keys")  # under the speed panels
    assert ribbon.get_shared_x_axes().joined(ribbon, _axes(fig, "CM"))


def test_the_self_similarity_matrix_shows_the_boundaries_and_labels(moves_run):
    fig = figure_of(moves_run)
    ssm = _axes(fig, "ssm")
    assert ssm.images and ssm.images[0].get_array().shape[0] == ssm.images[0].get_array().shape[1] >= 4
    vertical = sorted(ln.get_xdata()[0] for ln in ssm.lines
                      if ln.get_gid() == GID_BOUNDARY and ln.get_xdata()[0] == ln.get_xdata()[1])
    np.testing.assert_allclose(vertical, moves_run.key_pose_times_s())
    drawn = [t.get_text() for t in ssm.texts if t.get_gid() == GID_LABEL]
    assert drawn == moves_run.segment_labels()[:len(drawn)] and len(drawn) >= len(moves_run.segment_labels()) - 1


def test_a_run_without_labels_says_so_and_has_no_matrix_without_beats(moves_run, tmp_path):
    bare = RunResult(**{**moves_run.__dict__, "labels": None, "beats": None})
    fig = figure_of(bare)
    assert "ssm" not in [a.get_label() for a in fig.axes]
    assert [t.get_text() for t in _axes(fig, "moves").texts] == ["no segment labels in this run"]
    assert write_figure(moves_run, tmp_path / "f.png").stat().st_size > 0

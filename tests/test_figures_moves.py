"""Figures of the moves (dance_keypose/figures/moves.py): what is drawn where, read back from the Axes."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from matplotlib.figure import Figure  # noqa: E402

from dance_keypose.figures.moves import (  # noqa: E402
    GID_BOUNDARY,
    GID_LABEL,
    GID_RIBBON,
    label_colour,
    plot_label_ribbon,
    plot_self_similarity,
    segment_times,
)


def test_self_similarity_draws_the_matrix_boundaries_and_labels():
    beats = np.arange(12) * 0.5 + 1.0
    lab = np.repeat([0, 1, 0], 4)
    ssm = (lab[:, None] == lab[None, :]).astype(float)
    ax = Figure().add_subplot()
    image = plot_self_similarity(ax, ssm, beats, boundary_times_s=[3.0, 5.0],
                                 segment_times_s=[(1.0, 3.0), (3.0, 5.0), (5.0, 7.0)], labels=["A", "B", "A"])
    np.testing.assert_array_equal(image.get_array(), ssm)
    assert image.get_extent() == pytest.approx([1.0, 7.0, 1.0, 7.0])
    lines = [ln for ln in ax.lines if ln.get_gid() == GID_BOUNDARY]
    vertical = sorted(ln.get_xdata()[0] for ln in lines if ln.get_xdata()[0] == ln.get_xdata()[1])
    horizontal = sorted(ln.get_ydata()[0] for ln in lines if ln.get_ydata()[0] == ln.get_ydata()[1])
    assert vertical == [3.0, 5.0] and horizontal == [3.0, 5.0]
    texts = [(t.get_position()[0], t.get_text()) for t in ax.texts if t.get_gid() == GID_LABEL]
    assert texts == [(2.0, "A"), (4.0, "B"), (6.0, "A")]
    with pytest.raises(ValueError, match="ssm must be"):
        plot_self_similarity(ax, ssm[:3], beats)


def test_label_ribbon_has_one_bar_per_segment_coloured_by_label():
    segs = segment_times([(0, 119), (120, 239), (240, 479)], fps=120.0)
    assert segs == [(0.0, 1.0), (1.0, 2.0), (2.0, 4.0)]
    ax = Figure().add_subplot()
    bars = plot_label_ribbon(ax, segs, ["A", "B", "A"])
    drawn = [p for p in ax.patches if p.get_gid() == GID_RIBBON]
    assert drawn == bars
    assert [(b.get_x(), b.get_width()) for b in bars] == [(0.0, 1.0), (1.0, 1.0), (2.0, 2.0)]
    assert bars[0].get_facecolor() == bars[2].get_facecolor() != bars[1].get_facecolor()
    assert bars[0].get_facecolor() == pytest.approx(matplotlib.colors.to_rgba(label_colour("A")))
    assert [(t.get_position()[0], t.get_text()) for t in ax.texts] == [(0.5, "A"), (1.5, "B"), (3.0, "A")]
    assert ax.get_xlim() == (0.0, 4.0)
    with pytest.raises(ValueError, match="labels for"):
        plot_label_ribbon(ax, segs, ["A"])

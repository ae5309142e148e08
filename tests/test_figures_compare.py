"""The comparison figure is drawn from a comparison (figures/compare.py)."""

import pytest

pytest.importorskip("matplotlib")

from dance_keypose.core.compare import Performance, compare  # noqa: E402
from dance_keypose.figures.compare import GID_COMPARE_BAR, figure_of, write_comparison_figure  # noqa: E402
from dance_keypose_synth.ballroom import make_ballroom_pair  # noqa: E402


def test_one_distance_bar_per_aligned_pair(tmp_path):
    a, b = make_ballroom_pair("ballroom_latin", seed=0)
    c = compare(*(Performance(s.take.positions(), s.take.fps, s.plan.beat_times_s, s.plan.beat_in_bar) for s in (a, b)))
    fig = figure_of(c)
    bars = [p for ax in fig.axes for p in ax.patches if p.get_gid() == GID_COMPARE_BAR]
    assert len(bars) == len(c.pairs)
    out = write_comparison_figure(c, tmp_path / "c.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

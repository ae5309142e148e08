"""Figure of two performances compared bar by bar (:mod:`dance_keypose.core.compare`), like the paper's Fig. 11.

Top: both dancers' label ribbons, bar by bar on the aligned bars' axis (the second dancer's bar
drawn under the first dancer's bar it is aligned with); middle: the per-bar distance, a bar
coloured by its flag (different, late/early, larger/smaller); bottom: the lag (beats) and the
amplitude ratio per bar. Command line and tools only (matplotlib imported inside).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .moves import label_colour
from .style import FIGURE_WIDTH_IN, canvas, save

#: Colour of a bar by its first flag word.
FLAG_COLOURS = {"": "#9e9e9e", "different": "#d62728", "late": "#ff7f0e", "early": "#ff7f0e",
                "larger": "#1f77b4", "smaller": "#1f77b4"}
GID_COMPARE_BAR = "dkp_compare_bar"


def _ribbon(ax, labels, y: float, name: str):
    from matplotlib.patches import Rectangle

    for k, lab in enumerate(labels):
        text = "-" if lab is None else lab
        ax.add_patch(Rectangle((k, y), 1.0, 0.9, facecolor=label_colour(text) if lab else "#eeeeee",
                               edgecolor="white", lw=0.8))
        ax.text(k + 0.5, y + 0.45, text, ha="center", va="center", fontsize=7, clip_on=True)
    ax.text(-0.3, y + 0.45, name, ha="right", va="center", fontsize=9)


def figure_of(comparison, *, names=("dancer A", "dancer B")):
    """The comparison's figure (a matplotlib Figure on its own canvas)."""
    c = comparison
    k = len(c.pairs)
    fig = canvas(FIGURE_WIDTH_IN, 7.0)
    top, mid, low = (fig.add_axes(r) for r in ((0.13, 0.72, 0.85, 0.22), (0.13, 0.40, 0.85, 0.28),
                                                (0.13, 0.08, 0.85, 0.28)))
    _ribbon(top, [c.labels_a[i] for i, _ in c.pairs], 1.0, names[0])
    _ribbon(top, [c.labels_b[j] for _, j in c.pairs], 0.0, names[1])
    top.set_xlim(0, k)
    top.set_ylim(0, 2)
    top.set_axis_off()
    top.set_title("two performances bar by bar: labels, distance, lag and size", fontsize=10)
    colours = [FLAG_COLOURS.get(f.split(" ")[0] if f else "", "#9e9e9e") for f in c.flags]
    mid.bar(np.arange(k) + 0.5, c.distance, width=0.9, color=colours, gid=GID_COMPARE_BAR)
    for x, f in enumerate(c.flags):
        if f:
            mid.text(x + 0.5, float(c.distance[x]), f, ha="center", va="bottom", fontsize=7, rotation=90)
    mid.set_xlim(0, k)
    mid.set_ylabel("distance")
    low.axhline(0.0, color="#9e9e9e", lw=0.8)
    low.step(np.arange(k) + 0.5, c.lag_beats, where="mid", color=FLAG_COLOURS["late"], label="lag (beats, + late)")
    low.set_ylabel("lag (beats)")
    low.set_xlim(0, k)
    low.set_xlabel(f"aligned bars ({names[0]}'s bar number)")
    low.set_xticks(np.arange(k) + 0.5, [str(int(i) + 1) for i, _ in c.pairs], fontsize=7)
    amp = low.twinx()
    amp.plot(np.arange(k) + 0.5, c.amplitude, "o-", color=FLAG_COLOURS["larger"], ms=3, label="size ratio")
    amp.set_ylabel("size ratio (B / A)")
    low.legend(loc="upper left", fontsize=8)
    amp.legend(loc="upper right", fontsize=8)
    return fig


def write_comparison_figure(comparison, png, *, names=("dancer A", "dancer B")) -> Path:
    """Draw :func:`figure_of` into ``png``."""
    return save(figure_of(comparison, names=names), png)


__all__ = ["figure_of", "write_comparison_figure", "FLAG_COLOURS"]

"""Shared look of the figures: sizes, colours, an Agg canvas of its own, saving, line helpers."""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: Figure width (inches) and resolution; 16 in x 110 dpi = 1760 px wide.
FIGURE_WIDTH_IN = 16.0
FIGURE_DPI = 110
#: Highest frequency shown in the spectrogram (Hz); the folk-music energy lives below.
SPECTROGRAM_MAX_HZ = 8000.0
#: Dynamic range of the spectrogram (dB below its maximum).
SPECTROGRAM_RANGE_DB = 70.0
#: Waveform drawn as a min/max envelope over this many columns.
WAVEFORM_COLUMNS = 2400
#: Width of the band that marks a detected key pose (s).
KEY_SPAN_S = 0.2

PART_STYLE = {
    "hand_l": ("left hand", "#1f77b4"),
    "hand_r": ("right hand", "#d62728"),
    "foot_l": ("left foot", "#1f77b4"),
    "foot_r": ("right foot", "#d62728"),
    "cm": ("centre of mass", "#2ca02c"),
}
PANEL_PARTS = (("hands", ("hand_l", "hand_r")), ("feet", ("foot_l", "foot_r")), ("CM", ("cm",)))
BEAT_COLOR = "#7f7f7f"
KEY_COLOR = "#2ca02c"
TRUE_COLOR = "#000000"
MISS_COLOR = "#ff7f0e"
FALSE_COLOR = "#d62728"


def canvas(width_in: float, height_in: float):
    """A Figure on its own Agg canvas (no pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), dpi=FIGURE_DPI)
    FigureCanvasAgg(fig)
    return fig


def save(fig, path) -> Path:
    path = Path(path)
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png", dpi=FIGURE_DPI)
    return path


def vlines(ax, times, **style):
    times = np.asarray(times, dtype=float)
    if times.size:
        ax.vlines(times, 0, 1, transform=ax.get_xaxis_transform(), **style)


def key_spans(ax, key_s: np.ndarray) -> None:
    """Detected key poses as pale bands ``KEY_SPAN_S`` wide, behind the curves."""
    for t in key_s:
        ax.axvspan(t - KEY_SPAN_S / 2, t + KEY_SPAN_S / 2, color=KEY_COLOR, alpha=0.25, linewidth=0, zorder=0)


"""Figures of the moves: the beat-synchronous self-similarity matrix and a label ribbon (matplotlib).

Pure drawing functions on a given ``matplotlib.axes.Axes`` (no bpy, no figure management):
:func:`plot_self_similarity` draws :attr:`dance_keypose.core.moves.MoveAnalysis.ssm` with the move
boundaries and the segment labels; :func:`plot_label_ribbon` draws one coloured bar per segment with
its label, to sit under the speed panels (same time axis, seconds). matplotlib is imported inside
the functions, so importing this module costs nothing (the add-on never draws).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: Artist ``gid`` of the boundary lines, the label texts and the ribbon bars (tests and callers find
#: them by it).
GID_BOUNDARY = "dkp_move_boundary"
GID_LABEL = "dkp_move_label"
GID_RIBBON = "dkp_move_ribbon"


def label_colour(label: str, palette: str = "tab20"):
    """A stable colour per label (``"A"`` -> the palette's first colour, ...)."""
    import matplotlib

    cmap = matplotlib.colormaps[palette]
    k = 0
    for ch in label:
        k = 26 * k + (ord(ch) - ord("A") + 1)
    return cmap((k - 1) % cmap.N)


def plot_self_similarity(ax, ssm: np.ndarray, beat_times_s: Sequence[float], *, boundary_times_s=(),
                         segment_times_s: Sequence | None = None, labels: Sequence[str] | None = None,
                         cmap: str = "magma"):
    """Draw the beats' self-similarity matrix with the move boundaries and labels.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    ssm : np.ndarray [shape=(n_beats, n_beats)], similarities 0..1
    beat_times_s : sequence [shape=(n_beats,)], seconds; both axes are in seconds (beat ``i`` covers
        ``beat_times_s[i] .. beat_times_s[i + 1]``)
    boundary_times_s : sequence, seconds: a vertical and a horizontal line each
    segment_times_s : sequence of (start_s, end_s), optional: where each label is written (above
        the matrix, at the segment's middle)
    labels : sequence of str, optional, one per segment
    cmap : str, matplotlib colormap

    Returns
    -------
    matplotlib.image.AxesImage
    """
    beats = np.asarray(beat_times_s, dtype=float)
    if ssm.shape != (beats.size, beats.size):
        raise ValueError(f"ssm must be ({beats.size}, {beats.size}) for {beats.size} beats, got {ssm.shape}")
    last = beats[-1] + (beats[-1] - beats[-2] if beats.size > 1 else 1.0)
    image = ax.imshow(ssm, origin="lower", cmap=cmap, vmin=0.0, vmax=1.0, interpolation="nearest",
                      extent=(beats[0], last, beats[0], last), aspect="equal")
    for t in boundary_times_s:
        ax.axvline(float(t), color="cyan", lw=0.8, gid=GID_BOUNDARY)
        ax.axhline(float(t), color="cyan", lw=0.8, gid=GID_BOUNDARY)
    if labels is not None and segment_times_s is not None:
        if len(labels) != len(segment_times_s):
            raise ValueError(f"{len(labels)} labels for {len(segment_times_s)} segments")
        for (t0, t1), lab in zip(segment_times_s, labels):
            mid = 0.5 * (float(t0) + float(t1))
            if beats[0] <= mid <= last:
                ax.text(mid, last, lab, ha="center", va="bottom", fontsize=8, color=label_colour(lab),
                        fontweight="bold", gid=GID_LABEL, clip_on=False)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("time (s)")
    ax.set_title("self-similarity of the beats", pad=14)
    return image


def plot_label_ribbon(ax, segment_times_s: Sequence, labels: Sequence[str], *, y: float = 0.0,
                      height: float = 1.0):
    """Draw one bar per segment in its label's colour, with the label written on it.

    Parameters
    ----------
    ax : matplotlib.axes.Axes, sharing the time axis (seconds) of the speed panels
    segment_times_s : sequence of (start_s, end_s)
    labels : sequence of str, one per segment
    y, height : float, vertical placement of the bars (data units)

    Returns
    -------
    list of matplotlib.patches.Rectangle, one per segment
    """
    from matplotlib.patches import Rectangle

    if len(labels) != len(segment_times_s):
        raise ValueError(f"{len(labels)} labels for {len(segment_times_s)} segments")
    bars = []
    for (t0, t1), lab in zip(segment_times_s, labels):
        t0, t1 = float(t0), float(t1)
        bar = Rectangle((t0, y), t1 - t0, height, facecolor=label_colour(lab), edgecolor="white", lw=0.8,
                        gid=GID_RIBBON)
        ax.add_patch(bar)
        bars.append(bar)
        ax.text(0.5 * (t0 + t1), y + 0.5 * height, lab, ha="center", va="center", fontsize=8, gid=GID_LABEL,
                clip_on=True)
    if segment_times_s:
        ax.set_xlim(min(float(s[0]) for s in segment_times_s), max(float(s[1]) for s in segment_times_s))
    ax.set_ylim(y, y + height)
    ax.set_yticks([])
    ax.set_ylabel("moves", rotation=0, ha="right", va="center")
    return bars


def segment_times(segments: Sequence, *, fps: float) -> list:
    """Inclusive sample ranges ``(start, end)`` as ``(start_s, end_s)`` spans (end = ``(end + 1) / fps``)."""
    return [(int(a) / fps, (int(b) + 1) / fps) for a, b in segments]


__all__ = ["plot_self_similarity", "plot_label_ribbon", "segment_times", "label_colour", "GID_BOUNDARY",
           "GID_LABEL", "GID_RIBBON"]

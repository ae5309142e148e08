"""The run's segments on its figure: the label ribbon under the speed panels and the beats'
self-similarity matrix with the key poses (the moves' boundaries) and the labels.

Drawn with :mod:`.moves` (``plot_label_ribbon``, ``plot_self_similarity``) from a
:class:`~dance_keypose.run_result.RunResult`: its segments (:meth:`RunResult.segment_indices`) and
labels (``RunResult.labels``), and, for the matrix, ``core.moves.analyse_moves`` of the take's
positions at the run's beats (a few tens of milliseconds; the run itself does not keep it).
"""

from __future__ import annotations

from ..core.params import mode_traits
from ..run_result import RunResult
from .moves import plot_label_ribbon, plot_self_similarity, segment_times

#: Fewest beats inside the take for a self-similarity matrix (``analyse_moves`` needs 4).
MIN_SSM_BEATS = 4


def labelled_segments(result: RunResult) -> tuple[list, list] | None:
    """``(segment spans in take seconds, labels)`` of the run, or None without labels."""
    labels = result.segment_labels()
    if not labels or any(lab is None for lab in labels):
        return None
    return segment_times(result.segment_indices(), fps=float(result.clock.fps)), labels


def move_analysis(result: RunResult):
    """``core.moves.analyse_moves`` of the run's take at its beats (with the meter when the tracker
    gave one), or None without a take, positions or enough beats."""
    positions = getattr(result.take, "positions", None)
    if positions is None or result.beats is None or result.clock.n_frames < 2:
        return None
    from ..core.moves import analyse_moves

    beat_s = result.clock.seconds(result.beats.frames)
    inside = (beat_s >= 0) & (beat_s <= (result.clock.n_frames - 1) / result.clock.fps)
    if int(inside.sum()) < MIN_SSM_BEATS:
        return None
    return analyse_moves(positions, fps=float(result.clock.fps), beat_times_s=beat_s,
                         beat_in_bar=result.beat_in_bar())


def draw_ribbon(ax, result: RunResult) -> list:
    """The label ribbon (one bar per segment, its label written on it) on ``ax``; [] without labels."""
    found = labelled_segments(result)
    if found is None:
        ax.set_yticks([])
        ax.set_ylabel("moves", rotation=0, ha="right", va="center")
        ax.text(0.5, 0.5, "no segment labels in this run", transform=ax.transAxes, ha="center", va="center",
                color="#777777")
        return []
    spans, labels = found
    return plot_label_ribbon(ax, spans, labels)


def draw_self_similarity(ax, result: RunResult, analysis) -> None:
    """The beats' self-similarity matrix with the key poses as boundaries and the segment labels."""
    found = labelled_segments(result)
    spans, labels = found if found is not None else (None, None)
    plot_self_similarity(ax, analysis.ssm, analysis.beat_times_s, boundary_times_s=result.key_pose_times_s(),
                         segment_times_s=spans, labels=labels)
    what = "move boundaries" if mode_traits(result.mode).writes_moves else "key poses"
    ax.set_title(f"self-similarity of the beats, {what} and segment labels", pad=14, fontsize=10)

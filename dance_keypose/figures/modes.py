"""The four-mode comparison of the paper's §4.2 as grouped bars, one panel per scene."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ..core.errors import InvalidInputError
from .style import FALSE_COLOR, KEY_COLOR, MISS_COLOR, canvas, save


def write_modes_figure(table: Sequence[Mapping], path, *, title: str | None = None) -> Path:
    """Draw the four-mode comparison (§4.2) as grouped bars, one panel per scene.

    Parameters
    ----------
    table : sequence of mappings
        One row per (scene, mode): ``"scenario"`` (str), ``"mode"`` (str),
        ``"correct"``, ``"undetected"``, ``"mis_detected"`` (int counts
        against the true key poses). Rows keep their order; scenes and modes
        appear in order of first appearance.
    path : str or Path
    title : str, optional

    Returns
    -------
    Path of the PNG.
    """
    rows = list(table)
    if not rows:
        raise InvalidInputError("write_modes_figure needs at least one row, got an empty table")
    for row in rows:
        missing = [k for k in ("scenario", "mode", "correct", "undetected", "mis_detected") if k not in row]
        if missing:
            raise InvalidInputError(f"modes table row {dict(row)!r} lacks {', '.join(missing)}")
    scenes = list(dict.fromkeys(r["scenario"] for r in rows))
    modes = list(dict.fromkeys(r["mode"] for r in rows))
    cell = {(r["scenario"], r["mode"]): r for r in rows}
    fig = canvas(max(8.0, 3.6 * len(scenes)), 4.6)
    axes = fig.subplots(1, len(scenes), squeeze=False)[0]
    x = np.arange(len(modes))
    w = 0.38
    for ax, scene in zip(axes, scenes):
        here = [cell[(scene, m)] for m in modes if (scene, m) in cell]
        top = max(max(int(r["correct"]) + int(r["undetected"]), int(r["mis_detected"])) for r in here)
        n_true = {int(r["correct"]) + int(r["undetected"]) for r in here}
        for k, mode in enumerate(modes):
            r = cell.get((scene, mode))
            if r is None:
                continue
            c, u, m = int(r["correct"]), int(r["undetected"]), int(r["mis_detected"])
            ax.bar(x[k] - w / 2, c, w, color=KEY_COLOR)
            ax.bar(x[k] - w / 2, u, w, bottom=c, color="white", edgecolor=MISS_COLOR, hatch="///")
            ax.bar(x[k] + w / 2, m, w, color=FALSE_COLOR)
            acc = 100.0 * c / (c + u) if c + u else 0.0
            ax.text(x[k] - w / 2, c + u + 0.02 * top, f"{acc:.0f}%", ha="center", va="bottom", fontsize=9,
                    fontweight="bold")
            if m:
                ax.text(x[k] + w / 2, m + 0.02 * top, str(m), ha="center", va="bottom", fontsize=9,
                        color=FALSE_COLOR)
        ax.set_xticks(x)
        ax.set_xticklabels(modes, rotation=20, fontsize=9)
        label = f"{n_true.pop()} true key poses" if len(n_true) == 1 else "true key poses vary"
        ax.set_title(f"{scene}  ({label})", fontsize=11)
        ax.set_ylim(0, top * 1.15 + 0.5)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("key poses")
    from matplotlib.patches import Patch

    fig.legend(handles=[Patch(color=KEY_COLOR, label="correct"),
                        Patch(facecolor="white", edgecolor=MISS_COLOR, hatch="///", label="undetected"),
                        Patch(color=FALSE_COLOR, label="mis-detected")],
               loc="upper right", ncol=3, fontsize=9, frameon=False)
    fig.suptitle(title or "Key poses per mode (paper §4.2): accuracy = correct / true",
                 x=0.01, ha="left", fontsize=12)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.16, top=0.83, wspace=0.15)
    return save(fig, path)

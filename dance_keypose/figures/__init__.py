"""Figures of what the analysis saw (matplotlib; command line and tools only).

Never imported by the add-on's UI: matplotlib is a dependency of the project's environment,
not of the extension. Everything here draws on an Agg canvas of its own (no ``pyplot``, no
global backend switch), so it is safe to call from inside a running Blender as well.

:func:`write_figure` draws one run (:mod:`.run`); :func:`write_modes_figure` the four-mode
comparison of §4.2 (:mod:`.modes`).
"""

from .modes import write_modes_figure
from .run import write_figure
from .style import FIGURE_DPI, FIGURE_WIDTH_IN

__all__ = ["write_figure", "write_modes_figure", "FIGURE_DPI", "FIGURE_WIDTH_IN"]

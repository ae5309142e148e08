"""Timeline markers -> beat frames (the user's own markers, matched by name)."""

from __future__ import annotations

import fnmatch
from collections.abc import Collection

import numpy as np


def read_beat_markers(scene, pattern: str = "*", *, exclude_names: Collection[str] = ()) -> np.ndarray:
    """Sorted frames (float) of the timeline markers whose name matches the glob ``pattern``.

    Markers named in ``exclude_names`` (the add-on's own) are skipped. Case-sensitive
    ``fnmatch`` syntax (``beat*``, ``b_??``).
    """
    excluded = set(exclude_names)
    frames = [m.frame for m in scene.timeline_markers
              if m.name not in excluded and fnmatch.fnmatchcase(m.name, pattern)]
    return np.sort(np.asarray(frames, dtype=float))

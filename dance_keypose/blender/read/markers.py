"""Timeline markers -> beat frames (the user's own markers, matched by name)."""

from __future__ import annotations

import fnmatch
from collections.abc import Collection

import numpy as np


def read_beat_markers(scene, pattern: str = "*", *, exclude_names: Collection[str] = (),
                      exclude_markers: Collection[tuple[str, int]] = ()) -> np.ndarray:
    """Sorted frames (float) of the timeline markers whose name matches the glob ``pattern``.

    Markers named in ``exclude_names`` (the add-on's own), and those listed as ``(name, frame)`` in
    ``exclude_markers`` (our unnamed beat markers), are skipped. Case-sensitive ``fnmatch`` syntax
    (``beat*``, ``b_??``).
    """
    excluded = set(exclude_names) - {""}
    listed = {(str(name), int(frame)) for name, frame in exclude_markers}
    frames = [m.frame for m in scene.timeline_markers
              if m.name not in excluded and (m.name, int(m.frame)) not in listed
              and fnmatch.fnmatchcase(m.name, pattern)]
    return np.sort(np.asarray(frames, dtype=float))

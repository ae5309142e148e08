"""Our timeline markers: ``dkp_beat_###`` / ``dkp_key_###`` (beats also ``dkp 12.1`` or unnamed,
:mod:`.beat_markers`; key poses with their segment label, ``dkp_key_004 B``), at the clock's nearest frame."""

from __future__ import annotations

from collections import Counter
from collections.abc import Collection

from ...run_result import TakeClock
from .beat_markers import COUNT_PREFIX

BEAT_PREFIX = "dkp_beat_"
KEY_PREFIX = "dkp_key_"


def marker_names(prefix: str, n: int) -> list[str]:
    """``n`` names ``<prefix>001, <prefix>002, ...`` (more digits past 999)."""
    return [f"{prefix}{i + 1:03d}" for i in range(n)]


def key_marker_names(labels) -> list[str]:
    """``dkp_key_001 B, dkp_key_002 A, ...``: a key pose's marker with its label (none when None)."""
    names = marker_names(KEY_PREFIX, len(labels))
    return [f"{name} {label}" if label else name for name, label in zip(names, labels)]


# --------------------------------------------------------------------------- markers


def write_markers(scene, frames, *, prefix: str, names=None) -> list[tuple[str, int]]:
    """Add one unselected timeline marker per frame, at the nearest whole frame.

    A name already used by a marker (a user's marker named like ours) gets a suffix, so ours
    stay distinguishable.

    Parameters
    ----------
    scene : bpy.types.Scene
    frames : array-like [shape=(n,)] float scene frames
    prefix : str
        ``BEAT_PREFIX`` or ``KEY_PREFIX``.
    names : list of str, optional
        The markers' names (:func:`.beat_markers.beat_marker_names`); default ``<prefix>001, ...``.
        An empty name stays empty (an unnamed beat marker, recognised by its listed frame).

    Returns
    -------
    list of (name, frame) : the markers written.
    """
    frames = TakeClock.nearest(frames)  # the one rounding rule (halves up)
    taken = {m.name for m in scene.timeline_markers}
    out = []
    try:
        for name, frame in zip(marker_names(prefix, frames.size) if names is None else names, frames):
            unique, n = name, 1
            while unique and unique in taken:
                unique, n = f"{name}.{n}", n + 1
            taken.add(unique)
            marker = scene.timeline_markers.new(unique, frame=int(frame))
            marker.select = False
            out.append((marker.name, int(marker.frame)))
    except BaseException:  # nothing half-written stays behind
        remove_markers(scene, out)
        raise
    return out


def remove_markers(scene, owned: Collection[tuple[str, int]]) -> int:
    """Remove the markers listed as ``(name, frame)`` whose name has one of our prefixes (or is empty:
    an unnamed beat marker), at most one marker per listed entry.

    A user's marker of the same name elsewhere, or one of ours the user moved (it is theirs now),
    stays; so does a user's unnamed marker beside one of ours on the same frame. Returns how many
    were removed.
    """
    left = Counter((str(name), int(frame)) for name, frame in owned)
    ours = []
    for m in scene.timeline_markers:
        key = (m.name, int(m.frame))
        if left[key] > 0 and (not m.name or m.name.startswith((BEAT_PREFIX, KEY_PREFIX, COUNT_PREFIX))):
            left[key] -= 1
            ours.append(m)
    for marker in ours:
        scene.timeline_markers.remove(marker)
    return len(ours)

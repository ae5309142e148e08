"""Our timeline markers: ``dkp_beat_###`` / ``dkp_key_###`` (a key pose's with its segment label,
``dkp_key_004 B``), at the clock's nearest frame."""

from __future__ import annotations

from collections.abc import Collection

from ...run_result import TakeClock

BEAT_PREFIX = "dkp_beat_"
KEY_PREFIX = "dkp_key_"


def marker_names(prefix: str, n: int) -> list[str]:
    """``n`` names ``<prefix>001, <prefix>002, ...`` (more digits past 999)."""
    return [f"{prefix}{i + 1:03d}" for i in range(n)]


# --------------------------------------------------------------------------- markers


def write_markers(scene, frames, *, prefix: str, labels=None) -> list[tuple[str, int]]:
    """Add one unselected timeline marker per frame, at the nearest whole frame.

    A name already used by a marker (a user's marker named like ours) gets a suffix, so ours
    stay distinguishable.

    Parameters
    ----------
    scene : bpy.types.Scene
    frames : array-like [shape=(n,)] float scene frames
    prefix : str
        ``BEAT_PREFIX`` or ``KEY_PREFIX``.
    labels : sequence of (str or None), optional
        One per frame: written after the number (``dkp_key_004 B``); None or empty: none.

    Returns
    -------
    list of (name, frame) : the markers written.
    """
    frames = TakeClock.nearest(frames)  # the one rounding rule (halves up)
    taken = {m.name for m in scene.timeline_markers}
    out = []
    names = marker_names(prefix, frames.size)
    if labels is not None:
        names = [f"{name} {label}" if label else name for name, label in zip(names, labels)]
    try:
        for name, frame in zip(names, frames):
            unique, n = name, 1
            while unique in taken:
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
    """Remove the markers listed as ``(name, frame)`` whose name has one of our prefixes.

    A user's marker of the same name elsewhere, or one of ours the user moved (it is theirs now),
    stays. Returns how many were removed.
    """
    owned = {(str(name), int(frame)) for name, frame in owned}
    ours = [m for m in scene.timeline_markers
            if (m.name, int(m.frame)) in owned and m.name.startswith((BEAT_PREFIX, KEY_PREFIX))]
    for marker in ours:
        scene.timeline_markers.remove(marker)
    return len(ours)

"""Names of our beat markers: the dance count on the timeline (``dkp 12.1``), or ``dkp_beat_###``.

Styles (``RunOptions.beat_names``, panel "Beat names", ``--beat-names``):

- ``count`` (default): ``dkp <bar>.<beat>``, e.g. ``dkp 12.1`` for the downbeat of bar 12 and
  ``dkp 12.2`` ... for the beats after it; beats before the first downbeat (a pick-up) are in
  bar 0 (``dkp 0.4``). The downbeat that opens an 8-count phrase carries the phrase number in
  brackets: ``dkp 9.1 [5]`` is the start of the fifth eight (phrases of :data:`PHRASE_BEATS`
  beats: :func:`bars_per_phrase` bars, i.e. 2 bars of 4, 4 bars of 2; a waltz's 2 bars of 3).
- ``downbeats``: only the downbeats are named (as in ``count``); the other beats' markers have
  an empty name, so the bars stand out on the timeline. They are still ours: listed with their
  frame on ``Scene.dance_keypose`` (as every marker we write), and only listed markers are removed.
- ``plain``: ``dkp_beat_001``, ``dkp_beat_002``, ... (the names before issue 11).

When the meter is unknown (or a beat's count is), the ``plain`` name is used for it, whatever the
style. Pure: no Blender import.
"""

from __future__ import annotations

import numpy as np

#: Prefix of the count-style beat markers (``dkp 12.1``); ``markers.BEAT_PREFIX`` is the plain one.
COUNT_PREFIX = "dkp "
#: Beats of a dancer's phrase ("5, 6, 7, 8").
PHRASE_BEATS = 8


def bars_per_phrase(meter: int) -> int:
    """Bars in one 8-count phrase: ``PHRASE_BEATS // meter`` (2 bars of 4, 4 of 2, 2 of 3), at least 1."""
    return max(1, PHRASE_BEATS // int(meter))


def beat_marker_names(n: int, *, counts=None, bars=None, meter: int | None = None, style: str = "count",
                      plain_prefix: str = "dkp_beat_") -> list[str]:
    """The name of each of ``n`` beat markers.

    Parameters
    ----------
    n : int
        Number of beats.
    counts : array_like [shape=(n,)] int, optional
        Count of each beat in its bar (1 = downbeat, 0 = unknown).
    bars : array_like [shape=(n,)] int, optional
        Bar number of each beat (0 before the first downbeat).
    meter : int or None
        Beats per bar; None: every beat gets its plain name.
    style : {"count", "downbeats", "plain"}
    plain_prefix : str
        Prefix of the plain names (``dkp_beat_``), numbered from 001 (more digits past 999).

    Returns
    -------
    list of str [len n]
    """
    plain = [f"{plain_prefix}{i + 1:03d}" for i in range(n)]
    if style == "plain" or meter is None or counts is None or bars is None:
        return plain
    counts = np.asarray(counts, dtype=int).reshape(-1)
    bars = np.asarray(bars, dtype=int).reshape(-1)
    per_phrase = bars_per_phrase(meter)
    out = []
    for i, (count, bar) in enumerate(zip(counts, bars)):
        if count <= 0:
            out.append(plain[i])
            continue
        if style == "downbeats" and count != 1:
            out.append("")
            continue
        name = f"{COUNT_PREFIX}{bar}.{count}"
        if count == 1 and bar >= 1 and (bar - 1) % per_phrase == 0:
            name += f" [{(bar - 1) // per_phrase + 1}]"
        out.append(name)
    return out

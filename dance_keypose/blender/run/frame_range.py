"""A frame range asked for (the panel's Frame Range, ``--frame-range``) against the take: the one check both
front ends make before a run."""

from __future__ import annotations

import dataclasses

from ...core.errors import InvalidInputError
from ...run_options import RunOptions

#: How the panel names a range; the command line passes its own (``"--frame-range {start} {end}"``).
PANEL_NAME = "Frame Range {start}-{end}"


def checked_frame_range(scene, options: RunOptions, *, name: str = PANEL_NAME) -> tuple[RunOptions, list[str]]:
    """``options.frame_range`` against the take of ``options.armature``: wholly outside it, or ending before
    it starts, is an error; a partial overlap is clipped to the take with a warning.

    Parameters
    ----------
    name : str
        How the messages name the range, with ``{start}`` and ``{end}``.

    Returns
    -------
    (RunOptions, list of str) : the options (the range clipped) and the warnings.

    Raises
    ------
    InvalidInputError
        Nothing is run.
    """
    if options.frame_range is None:
        return options, []
    from .. import read

    armature = read.get_armature(scene, options.armature)
    first, last = (int(v) for v in read.take_frame_range(armature, scene=scene))
    start, end = (int(v) for v in options.frame_range)
    asked = name.format(start=start, end=end)
    if end < start:
        raise InvalidInputError(f"{asked} ends before it starts: give a start before its end")
    if end < first or start > last:
        raise InvalidInputError(f"{asked} lies outside the take of {armature.name!r} (frames {first}-{last}): "
                                "give frames inside it")
    clipped = (max(start, first), min(end, last))
    if clipped == (start, end):
        return options, []
    note = (f"{asked} reaches beyond the take of {armature.name!r} (frames {first}-{last}): "
            f"analysed frames {clipped[0]}-{clipped[1]}")
    return dataclasses.replace(options, frame_range=clipped), [note]

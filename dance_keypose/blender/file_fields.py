"""A file field of the panel as the run reads it: ``//`` is relative to the saved .blend (``bpy.path.abspath``)."""

from __future__ import annotations

import os

import bpy

from ..core.errors import InvalidInputError


def absolute_path(text: str, field: str) -> str | None:
    """``text`` (a FILE_PATH setting labelled ``field``) as an absolute path; None when empty.

    A ``//`` path in a file never saved has nothing to be relative to: InvalidInputError in the panel's
    words (the run does not start, nothing changes). Any other relative path is the command line's: from
    the working folder.
    """
    text = text.strip()
    if not text:
        return None
    if text.startswith("//") and not bpy.data.filepath:
        raise InvalidInputError(f"{field} {text} is relative to the .blend file (//), which is not saved yet: "
                                "save the file first, or choose an absolute path")
    return os.path.abspath(bpy.path.abspath(text))

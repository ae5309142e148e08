"""One exception family for the whole add-on.

Every error a user can cause is a :class:`DanceKeyposeError` whose message
names the bad value and says what to do. Operators turn these into
``self.report({'ERROR'}, str(err))`` and CANCELLED; the command line prints
them as one line.
"""

from __future__ import annotations


class DanceKeyposeError(Exception):
    """Base class of every error the add-on raises on purpose."""


class InvalidInputError(DanceKeyposeError, ValueError):
    """An argument is out of range, NaN, empty or contradicts another one."""


class AudioError(DanceKeyposeError):
    """Audio is missing, unreadable or cannot be used."""


class SceneError(DanceKeyposeError):
    """The Blender scene lacks something the run needs (armature, animation, strip)."""


class BoneMappingError(SceneError):
    """A body role cannot be mapped to a bone of the armature."""

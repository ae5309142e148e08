"""``DanceKeyposeGrid``: one beat grid a key-pose run weighed, kept on ``Scene.dance_keypose.grids`` so the
Results draw the grid chosen and its alternatives as buttons without running anything (issue 19).

Row 0 is the grid the run chose, the others its runner-ups (best first, at most
:data:`dance_keypose.blender.run.grids.MAX_SHOWN`), each with its beats in full precision (the
:class:`~dance_keypose.run_result.Beats` JSON, as ``beats_json``): *Use* hands them to the refinement.
"""

from __future__ import annotations

from bpy.props import FloatProperty, IntProperty, StringProperty
from bpy.types import PropertyGroup


class DanceKeyposeGrid(PropertyGroup):
    """One grid of the last key-pose run: the one it chose (row 0) or an alternative."""

    tempo_bpm: FloatProperty(name="Tempo (BPM)", description="The grid's tempo")
    meter: IntProperty(name="Beats per Bar", min=0, description="Beats in a bar; 0 = unknown (plain counts)")
    how: StringProperty(name="How", description="How its beats lie on the chosen grid's: same beats, doubled, "
                                                "halved, halved other beats, off-beats; chosen for row 0")
    why: StringProperty(name="Why", description="Why the run weighed it so (the grid decision's words)")
    score: FloatProperty(name="Score", description="The grid decision's total for it: music and dancer "
                                                   "(log10 odds, higher is likelier)")
    beats_json: StringProperty(name="Beats", description="Its beat frames, music times and counts in full "
                                                         "precision (JSON)")


CLASSES = (DanceKeyposeGrid,)

"""``dance_keypose.use_grid``: the Results' alternative grid buttons (issue 19). Refines the key poses again
on one of the grids the last key-pose run kept (:func:`dance_keypose.blender.run.use_grid_in_scene`: no
audio read, no grid chosen again), as one undo step, and says in one status-bar line what it did."""

from __future__ import annotations

import bpy
from bpy.props import IntProperty


class DANCE_KEYPOSE_OT_use_grid(bpy.types.Operator):
    """Refine the key poses again on another beat grid the last run weighed, without reading the audio"""

    bl_idname = "dance_keypose.use_grid"
    bl_label = "Use Grid"
    bl_options = {"REGISTER", "UNDO"}

    index: IntProperty(name="Grid", default=1,
                       description="Which of the last run's grids: 0 = the one it chose, 1 and on its alternatives")

    @classmethod
    def poll(cls, context):
        s = getattr(context.scene, "dance_keypose", None) if context.scene else None
        if s is None or not len(s.grids):
            cls.poll_message_set("No other beat grids: run Detect Key Poses on the music first")
            return False
        return True

    @classmethod
    def description(cls, context, properties):
        from .grid_panel import grid_name, likelihood

        grids = context.scene.dance_keypose.grids
        if not 0 <= properties.index < len(grids):
            return "Refine the key poses again on another beat grid the last run weighed, without reading the audio"
        g, chosen = grids[properties.index], grids[0]
        if properties.index == 0:
            return f"Go back to the grid the run chose ({grid_name(g)}) and refine the key poses again on it"
        return (f"Refine the key poses again on {grid_name(g)} instead of {grid_name(chosen)}, without reading "
                f"the audio; {likelihood(chosen.score, g.score)}")

    def execute(self, context):
        from .blender import run
        from .blender.properties import to_run_options
        from .grid_panel import grid_name
        from .messages import grid_message
        from .modal_run import PROGRESS_STEPS, report_error

        scene, s = context.scene, context.scene.dance_keypose
        was = grid_name(s.grids[s.grid_index]) if 0 <= s.grid_index < len(s.grids) else "the beats adjusted by hand"
        wm = context.window_manager
        wm.progress_begin(0, PROGRESS_STEPS)
        try:
            result = run.use_grid_in_scene(scene, to_run_options(s), self.index,
                                           progress=lambda f: wm.progress_update(int(round(PROGRESS_STEPS * f))))
        except Exception as err:  # noqa: BLE001 - a bad index, or a bug: shown, never finished after a failure
            return report_error(self, err)
        finally:
            wm.progress_end()
        level, text = grid_message(result, now=grid_name(s.grids[self.index]), was=was)
        self.report({level}, text)
        return {"CANCELLED"} if result.written is None else {"FINISHED"}


CLASSES = (DANCE_KEYPOSE_OT_use_grid,)

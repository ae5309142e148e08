"""A run's outcome as the operator's one report, and Detect Key Poses / Detect Beats as modal operators.

A click on Detect Key Poses or Detect Beats (``invoke``) starts the run in steps
(:class:`.blender.run.stepper.Stepper`): a timer ticks it, the window manager's progress and a status-bar
text follow each stage (reading the take, the music, finding the beats, the key poses, writing the
results), and Esc cancels with nothing written.
While it runs, the run holds every other event back, so the scene it reads cannot change under it.
Scripts, the command line, ``EXEC_DEFAULT`` and background Blender keep the blocking ``execute``; both
run the same steps (:func:`.blender.run.key_pose_run.run_to_end`), so they give the same result.
"""

from __future__ import annotations

import dataclasses
import traceback

import bpy

from .core.errors import DanceKeyposeError

#: Seconds between two timer ticks of the modal run.
TIMER_S = 0.05
#: The progress bar's steps (``progress_begin(0, PROGRESS_STEPS)``).
PROGRESS_STEPS = 1000


def report_error(op, err: BaseException) -> set[str]:
    """A failed run: a :class:`DanceKeyposeError` in the panel's words, a bug with its traceback; CANCELLED."""
    from .messages import panel_words

    if isinstance(err, DanceKeyposeError):
        op.report({"ERROR"}, panel_words(str(err)))
    else:
        traceback.print_exception(type(err), err, err.__traceback__)
        op.report({"ERROR"}, f"Unexpected error ({type(err).__name__}: {err}); see the system console")
    return {"CANCELLED"}


def report_result(op, result, notes=()) -> set[str]:
    """The run's one message (:func:`.messages.run_message`); CANCELLED when it wrote nothing."""
    from .messages import run_message

    if notes:
        result = dataclasses.replace(result, warnings=(*notes, *result.warnings))
    level, text = run_message(result)
    op.report({level}, text)
    return {"CANCELLED"} if result.written is None else {"FINISHED"}


def interactive(context) -> bool:
    """Whether a modal run can be driven here (a window and an event loop: not background Blender)."""
    return not bpy.app.background and getattr(context, "window", None) is not None


class ModalRunMixin:
    """``invoke_stepped(context, make_run)`` from ``invoke``; ``modal`` ticks the run until it is over."""

    def invoke_stepped(self, context, make_run) -> set[str]:
        """``make_run() -> (run, notes)`` run in steps where Blender has an event loop; else ``execute``."""
        if not interactive(context):
            return self.execute(context)
        try:
            run, notes = make_run()
        except Exception as err:  # noqa: BLE001 - reported, never finished after a failure
            return report_error(self, err)
        return self.start_modal(context, run, notes)

    def start_modal(self, context, run, notes=()) -> set[str]:
        from .blender.run.stepper import Stepper

        wm = context.window_manager
        self._stepper, self._notes = Stepper(run), tuple(notes)
        self._timer = wm.event_timer_add(TIMER_S, window=context.window)
        wm.progress_begin(0, PROGRESS_STEPS)
        wm.modal_handler_add(self)
        self._show(context)
        return {"RUNNING_MODAL"}

    def _show(self, context) -> None:
        stepper = self._stepper
        context.window_manager.progress_update(int(round(PROGRESS_STEPS * stepper.fraction)))
        workspace = getattr(context, "workspace", None)
        if workspace is not None:
            workspace.status_text_set(f"Dance: {stepper.text}… {100 * stepper.fraction:.0f}%  (Esc to cancel)")

    def _stop(self, context) -> None:
        wm = context.window_manager
        if getattr(self, "_timer", None) is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        wm.progress_end()
        workspace = getattr(context, "workspace", None)
        if workspace is not None:
            workspace.status_text_set(None)

    def modal(self, context, event):
        stepper = self._stepper
        if event.type == "ESC" and event.value == "PRESS":
            stepper.cancel()
        if event.type != "TIMER":
            return {"RUNNING_MODAL"}  # the scene the run reads holds still until it is over
        if not stepper.tick():
            self._show(context)
            return {"RUNNING_MODAL"}
        self._stop(context)
        if stepper.cancelled:
            self.report({"WARNING"}, "Dance: cancelled; nothing was written")
            return {"CANCELLED"}
        if stepper.error is not None:
            return report_error(self, stepper.error)
        return report_result(self, stepper.result, self._notes)

    def cancel(self, context):
        """Blender ends the operator (the window closes): stop the run, wait for its worker, clean up."""
        stepper = getattr(self, "_stepper", None)
        if stepper is not None:
            stepper.cancel()
            stepper.wait()
        self._stop(context)

"""Drive a run in steps (:class:`.key_pose_run.KeyPoseRun`, :class:`.beats_run.BeatsRun`) one step per
call, so Blender can redraw between steps.

The modal Detect Key Poses and Detect Beats call :meth:`Stepper.tick` on every timer event and
:meth:`Stepper.cancel` on Esc. A step that touches Blender data runs in the tick; the pure analysis runs
in a worker thread (it reads only the arrays read before it), so the status bar and the progress keep
moving and Esc is heard while the music is tracked. A cancel is honoured before the next step starts,
and inside the analysis at its next progress call; the writing step is never cut short (it writes all or
nothing), so a cancelled run has written nothing and the scene is as it was, our previous results
included.
"""

from __future__ import annotations

import threading

from .key_pose_run import RunCancelled, Step


class Stepper:
    """Step through ``run``: :meth:`tick` until it returns True, then read ``result`` / ``error`` /
    ``cancelled``.

    Attributes
    ----------
    run : KeyPoseRun or BeatsRun, anything with ``steps()``, ``status(step, fraction)`` and ``result``
    result : RunResult or None, once the run finished (``result.written`` None: nothing to write)
    error : Exception or None, what stopped the run (a :class:`DanceKeyposeError`, or a bug)
    cancelled : bool, the user cancelled before anything was written
    """

    def __init__(self, run):
        self.run = run
        self._steps = run.steps()
        self._step: Step | None = None
        self._step_done = 0.0  # fraction of the current step, written by the worker thread
        self._thread: threading.Thread | None = None
        self._cancel = threading.Event()
        self.error: BaseException | None = None
        self.cancelled = False
        self.done = False

    @property
    def result(self):
        """The run's :class:`~dance_keypose.run_result.RunResult` once it finished, else None."""
        return self.run.result

    @property
    def stage(self) -> str | None:
        """The step running or last run (``"take"``, ``"music"``, ``"analyse"``, ``"write"``), None before."""
        return None if self._step is None else self._step.name

    @property
    def fraction(self) -> float:
        """The run's fraction done, 0..1."""
        if self.done:
            return 1.0
        if self._step is None:
            return 0.0
        lo, hi = self._step.span
        return lo + (hi - lo) * self._step_done

    @property
    def text(self) -> str:
        """What the status bar says now."""
        if self._cancel.is_set() and not self.done:
            return "Cancelling"
        if self._step is None:
            return "Starting"
        return self.run.status(self._step.name, self._step_done)

    def cancel(self) -> None:
        """Stop before the next step (or inside the analysis); nothing is written."""
        self._cancel.set()

    def wait(self) -> None:
        """Wait for a step running in the worker thread to end (e.g. when Blender closes the operator)."""
        if self._thread is not None:
            self._thread.join()

    def tick(self) -> bool:
        """Collect a finished worker step, else start the next step. True once the run is over."""
        if self.done:
            return True
        if self._thread is not None:
            if self._thread.is_alive():
                return False
            self._thread.join()
            self._thread = None
        if self.error is not None or self.run.result is not None:
            return self._end()
        if self._cancel.is_set():
            self.cancelled = True
            return self._end()
        step = next(self._steps, None)
        if step is None:
            return self._end()
        self._step, self._step_done = step, 0.0
        if step.pure:
            self._thread = threading.Thread(target=self._run_step, args=(step,), name="dance_keypose-analysis",
                                            daemon=True)
            self._thread.start()
            return False
        self._run_step(step)
        return self.tick() if self.error is not None or self.run.result is not None else False

    def _progress(self, fraction: float, *, may_stop: bool) -> None:
        self._step_done = min(max(float(fraction), 0.0), 1.0)
        if may_stop and self._cancel.is_set():
            raise RunCancelled("cancelled")

    def _run_step(self, step: Step) -> None:
        try:
            step.run(lambda f: self._progress(f, may_stop=step.pure))  # the writing step is never cut short
            self._step_done = 1.0
        except RunCancelled:
            self.cancelled = True
        except BaseException as err:  # noqa: BLE001 - handed to the operator, which reports it
            self.error = err

    def _end(self) -> bool:
        self.done = True
        if self.cancelled:
            self.error = None
        return True

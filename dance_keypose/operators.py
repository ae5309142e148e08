"""Operators (``dance_keypose.*``): thin wrappers over :mod:`dance_keypose.blender.run` (the function
scripts and the CLI call).

Each one: ``poll`` explains why it is disabled, gathers :class:`RunOptions` from
``Scene.dance_keypose``, calls the run with the window manager's progress, and tells the user in one
message (:func:`dance_keypose.messages.run_message`: Blender's status bar shows only the last report,
so the warnings ride in it). A :class:`DanceKeyposeError` becomes an ERROR message in the panel's
words and CANCELLED; an unexpected exception prints its traceback and also cancels; a run that wrote
nothing (e.g. silent music) shows its warnings and cancels. numpy/scipy and the analysis are imported
when an operator first runs, never at registration.
"""

from __future__ import annotations

import dataclasses

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper

from .blender.properties import TEMPO_ITEMS
from .modal_run import ModalRunMixin


def _settings(context):
    return getattr(context.scene, "dance_keypose", None) if context.scene else None


def _options(context, *, vocabulary: bool = True):
    """RunOptions from the panel; an empty armature field means the active armature (``vocabulary=False``:
    Detect Beats, which names no moves, neither reads nor checks the Move Vocabulary)."""
    from .blender.properties import to_run_options

    options = to_run_options(context.scene.dance_keypose, vocabulary=vocabulary)
    obj = getattr(context, "active_object", None)
    if options.armature is None and obj is not None and obj.type == "ARMATURE":
        options = dataclasses.replace(options, armature=obj.name)
    return options


def armature_poll_message(context) -> str | None:
    """Why no armature would be found (the run's own choice, ``read.find_armature``), or None."""
    from .blender import read
    from .messages import panel_words

    s = _settings(context)
    arm = s.armature if s is not None else None
    _, why = read.find_armature(context.scene, arm.name if arm is not None else None,
                                active=getattr(context, "active_object", None))
    return None if why is None else panel_words(why)


def user_markers(scene) -> list:
    """The scene's timeline markers that are not ours (our beat and key-pose markers never count as beats)."""
    owned = {(i.name, i.frame) for i in scene.dance_keypose.owned_markers}
    return [m for m in scene.timeline_markers if (m.name, m.frame) not in owned]


def beats_poll_message(context) -> str | None:
    """Why beats cannot be had from the chosen source, or None."""
    from .blender.read import sound

    s = context.scene.dance_keypose
    if s.beat_source == "audio":
        if not sound.music_strips(context.scene):
            return ("No sound strip: add the music in the Video Sequencer (Add > Sound), "
                    "or take the beats from markers or a file")
    elif s.beat_source == "markers":
        if not user_markers(context.scene):
            return "No timeline markers of yours to use as beats (the add-on's own never count)"
    elif not s.beat_file:
        return "Choose a beats file in the Dance panel"
    return None


class _PollMixin:
    """``poll`` says why the operator is disabled: subclasses give :meth:`why_disabled`."""

    @classmethod
    def poll(cls, context):
        message = "No scene" if _settings(context) is None else cls.why_disabled(context)
        if message:
            cls.poll_message_set(message)
            return False
        return True

    @classmethod
    def why_disabled(cls, context) -> str | None:
        return None


class _RunMixin(_PollMixin):
    """Shared execute body: progress, error handling, the one report."""

    def _run(self, context, call, *, notes=()) -> set[str]:
        from .modal_run import PROGRESS_STEPS, report_error, report_result

        wm = context.window_manager
        wm.progress_begin(0, PROGRESS_STEPS)
        try:
            result = call(lambda f: wm.progress_update(int(round(PROGRESS_STEPS * f))))
        except Exception as err:  # noqa: BLE001 - a bug too: show it, never finish after a failure
            return report_error(self, err)
        finally:
            wm.progress_end()
        return report_result(self, result, notes)


class _DetectMixin(ModalRunMixin, _RunMixin):
    """Detect Beats and Detect Key Poses: a click runs in steps (``invoke``), a script blocks (``execute``).

    Subclasses give ``_prepared(context) -> (options, notes)`` (the panel's options; raises when bad),
    ``_stepped(scene, options)`` (the run in steps, :mod:`.blender.run.stepper`) and
    ``_blocking(scene, options, progress)`` (the blocking run: its ``RunResult``).
    """

    bl_options = {"REGISTER", "UNDO"}

    def invoke(self, context, event):
        """A click: the run in steps, with progress and Esc (:mod:`.modal_run`)."""

        def make():
            options, notes = self._prepared(context)
            return self._stepped(context.scene, options), notes

        return self.invoke_stepped(context, make)

    def execute(self, context):
        from .modal_run import report_error

        scene = context.scene
        try:
            options, notes = self._prepared(context)
        except Exception as err:  # noqa: BLE001
            return report_error(self, err)
        return self._run(context, lambda progress: self._blocking(scene, options, progress), notes=notes)


class DANCE_KEYPOSE_OT_detect_beats(_DetectMixin, bpy.types.Operator):
    """Detect the beats of the music and mark them on the timeline"""

    bl_idname = "dance_keypose.detect_beats"
    bl_label = "Detect Beats"

    @classmethod
    def why_disabled(cls, context):
        return beats_poll_message(context)

    def _prepared(self, context):
        return _options(context, vocabulary=False), ()

    def _stepped(self, scene, options):
        from .blender.run.beats_run import BeatsRun

        return BeatsRun(scene, options)

    def _blocking(self, scene, options, progress):
        from .blender import run

        return run.detect_beats_in_scene(scene, options, progress=progress)


class DANCE_KEYPOSE_OT_detect_key_poses(_DetectMixin, bpy.types.Operator):
    """Detect the dancer's key poses on the beats: markers, pose assets and analysis curves"""

    bl_idname = "dance_keypose.detect_key_poses"
    bl_label = "Detect Key Poses"

    @classmethod
    def why_disabled(cls, context):
        from .core.params import mode_traits

        message = armature_poll_message(context)
        if message:
            return message
        if mode_traits(context.scene.dance_keypose.mode).uses_music:
            message = beats_poll_message(context)
            if message:
                return message + "; or use a mode without music"
        return None

    def _prepared(self, context):
        """``(options, notes)`` of the panel, the Frame Range checked against the take (raises when bad)."""
        from .blender.run.frame_range import checked_frame_range

        return checked_frame_range(context.scene, _options(context))

    def _stepped(self, scene, options):
        from .blender.run.key_pose_run import KeyPoseRun

        return KeyPoseRun(scene, options, reuse=scene.dance_keypose.reuse_beats)

    def _blocking(self, scene, options, progress):
        from .blender import run

        return run.detect_key_poses_in_scene(scene, options, progress=progress,
                                             reuse_beats=scene.dance_keypose.reuse_beats)


class DANCE_KEYPOSE_OT_adjust_beats(_RunMixin, bpy.types.Operator):
    """Correct the beat grid and refine the key poses again, without reading the audio"""

    bl_idname = "dance_keypose.adjust_beats"
    bl_label = "Adjust Beats"
    bl_options = {"REGISTER", "UNDO"}

    tempo: EnumProperty(name="Tempo", items=TEMPO_ITEMS, default="keep",
                        description="Halve or double the tempo of the beat grid, once")
    keep_odd: BoolProperty(name="Odd Beats", default=False,
                           description="When halving, keep beats 2, 4, 6 and so on instead of 1, 3, 5")
    shift_ms: FloatProperty(name="Shift (ms)", default=0.0, soft_min=-500.0, soft_max=500.0,
                            description="Move every beat by this many milliseconds, once")
    downbeat_here: BoolProperty(name="Downbeat Here", default=False,
                                description="The beat nearest the current frame is a downbeat: renumber the "
                                            "counts (and the beat markers' names) from it")

    @classmethod
    def description(cls, context, properties):
        if properties.downbeat_here:
            return ("Make the beat nearest the current frame a downbeat and renumber the counts (and the beat "
                    "markers' names) from it")
        what = {"halve": "Halve the tempo (keep every other beat)",
                "double": "Double the tempo (add a beat half-way between each pair)"}.get(properties.tempo)
        if what is None and properties.shift_ms:
            what = f"Move every beat by {properties.shift_ms:+g} ms"
        return f"{what or 'Correct the beat grid'}, then refine the key poses again without reading the audio"

    @classmethod
    def why_disabled(cls, context):
        if not context.scene.dance_keypose.beats_json:
            return "No beats to adjust: run Detect Beats or Detect Key Poses first"
        return None

    def execute(self, context):
        from .blender import run

        scene = context.scene
        downbeat = float(scene.frame_current) if self.downbeat_here else None
        return self._run(context, lambda progress: run.adjust_beats_in_scene(
            scene, _options(context), tempo=self.tempo, keep_odd=self.keep_odd, shift_ms=float(self.shift_ms),
            downbeat_frame=downbeat, progress=progress))


class DANCE_KEYPOSE_OT_clear_results(_PollMixin, bpy.types.Operator):
    """Remove every marker, pose asset and curve Dance Key Poses wrote into this scene (nothing else)"""

    bl_idname = "dance_keypose.clear_results"
    bl_label = "Clear Results"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def why_disabled(cls, context):
        s = context.scene.dance_keypose
        if not (len(s.owned_markers) or len(s.owned_assets) or s.analysis_object or s.beats_json):
            return "Nothing to clear: no results of Dance Key Poses in this scene"
        return None

    def execute(self, context):
        from .blender import run

        n = run.clear_results(context.scene)
        self.report({"INFO"}, f"Dance: removed {n} item{'' if n == 1 else 's'}")
        return {"FINISHED"}


class DANCE_KEYPOSE_OT_follow_music(_PollMixin, bpy.types.Operator):
    """Move the beat markers with the music after its sound strip was moved (the key poses stay on the take)"""

    bl_idname = "dance_keypose.follow_music"
    bl_label = "Follow Music"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def why_disabled(cls, context):
        from .blender.run.follow import cannot_follow

        return cannot_follow(context.scene)

    def execute(self, context):
        from .blender.run.follow import follow_music, followed_message
        from .modal_run import report_error

        try:
            done = follow_music(context.scene)
        except Exception as err:  # noqa: BLE001 - reported, never finished after a failure
            return report_error(self, err)
        level, text = followed_message(done)
        self.report({level}, text)
        return {"FINISHED"}


class DANCE_KEYPOSE_OT_jump_to_key_pose(_PollMixin, bpy.types.Operator):
    """Jump to a detected key pose's frame"""

    bl_idname = "dance_keypose.jump_to_key_pose"
    bl_label = "Jump to Key Pose"
    bl_options = {"REGISTER"}

    index: IntProperty(name="Index", default=-1, min=-1,
                       description="Key pose in the list (0 = first); -1 = the one selected in the list")

    @classmethod
    def why_disabled(cls, context):
        if not len(context.scene.dance_keypose.key_poses):
            return "No key poses yet: run Detect Key Poses first"
        return None

    def execute(self, context):
        s = context.scene.dance_keypose
        index = s.key_pose_index if self.index < 0 else self.index
        if not 0 <= index < len(s.key_poses):
            self.report({"ERROR"}, f"No key pose {index}: the list holds {len(s.key_poses)}")
            return {"CANCELLED"}
        context.scene.frame_set(s.key_poses[index].frame)
        return {"FINISHED"}


class DANCE_KEYPOSE_OT_show_curves(_PollMixin, bpy.types.Operator):
    """Select the analysis curves' object and frame its curves in the Graph Editor"""

    bl_idname = "dance_keypose.show_curves"
    bl_label = "Show Curves"
    bl_options = {"REGISTER"}

    @classmethod
    def why_disabled(cls, context):
        name = context.scene.dance_keypose.analysis_object
        if not name or context.scene.objects.get(name) is None:
            return "No analysis curves yet: run Detect Beats or Detect Key Poses first"
        return None

    def execute(self, context):
        obj = context.scene.objects[context.scene.dance_keypose.analysis_object]
        view_layer = context.view_layer
        if obj.name not in view_layer.objects:
            self.report({"ERROR"}, f"The analysis object {obj.name!r} is not in this view layer")
            return {"CANCELLED"}
        obj.hide_set(False)
        obj.select_set(True)  # the Graph Editor lists the channels of selected objects only
        framed = 0
        screen = getattr(context, "screen", None)
        for area in (screen.areas if screen is not None else ()):
            region = next((r for r in area.regions if r.type == "WINDOW"), None)
            if area.type != "GRAPH_EDITOR" or region is None:
                continue
            with context.temp_override(area=area, region=region):
                bpy.ops.graph.view_all()
            framed += 1
        where = "framed in the Graph Editor" if framed else "open a Graph Editor to see them"
        self.report({"INFO"}, f"Dance: analysis curves of {obj.name!r} selected; {where}")
        return {"FINISHED"}


class DANCE_KEYPOSE_OT_export_csv(_PollMixin, bpy.types.Operator, ExportHelper):
    """Export the last run's beats, bars, key poses and moves as a CSV table for other tools"""

    bl_idname = "dance_keypose.export_csv"
    bl_label = "Export Dance Structure"
    bl_options = {"REGISTER"}

    filename_ext = ".csv"
    filter_glob: StringProperty(name="Filter", default="*.csv", options={"HIDDEN"},
                                description="Files the browser lists")

    @classmethod
    def why_disabled(cls, context):
        if not context.scene.dance_keypose.report_json:
            return "Nothing to export: run Detect Beats or Detect Key Poses first"
        return None

    def execute(self, context):
        import json

        from .report_csv import write_csv

        try:
            path = write_csv(json.loads(context.scene.dance_keypose.report_json), self.filepath)
        except OSError as err:
            self.report({"ERROR"}, f"Cannot write {self.filepath}: {err.strerror or err}")
            return {"CANCELLED"}
        self.report({"INFO"}, f"Dance: wrote {path}")
        return {"FINISHED"}


CLASSES = (DANCE_KEYPOSE_OT_detect_beats, DANCE_KEYPOSE_OT_detect_key_poses, DANCE_KEYPOSE_OT_adjust_beats,
           DANCE_KEYPOSE_OT_clear_results, DANCE_KEYPOSE_OT_follow_music, DANCE_KEYPOSE_OT_jump_to_key_pose,
           DANCE_KEYPOSE_OT_show_curves, DANCE_KEYPOSE_OT_export_csv)

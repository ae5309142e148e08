"""Operators: thin wrappers over :mod:`dance_keypose.blender.run` (the function scripts and the CLI call).

Each one: ``poll`` explains why it is disabled, gathers :class:`RunOptions` from
``Scene.dance_keypose``, calls the run with the window manager's progress, and tells the user
(``Operator.report``). A :class:`DanceKeyposeError` becomes an ERROR message and CANCELLED; an
unexpected exception prints its traceback and also cancels; a run that wrote nothing (e.g. silent
music) shows its warnings and cancels; warnings of a run that wrote something are shown and it
finishes (one undo step).
"""

from __future__ import annotations

import dataclasses
import traceback

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty

from .blender import read, timing
from .core.errors import DanceKeyposeError
from .properties import TEMPO_ITEMS



def _settings(context):
    return getattr(context.scene, "dance_keypose", None) if context.scene else None


def _options(context):
    """RunOptions from the panel; an empty armature field means the active armature."""
    from .properties import to_run_options

    options = to_run_options(context.scene.dance_keypose)
    obj = getattr(context, "active_object", None)
    if options.armature is None and obj is not None and obj.type == "ARMATURE":
        options = dataclasses.replace(options, armature=obj.name)
    return options


def _armature_poll_message(context) -> str | None:
    """Why no armature would be found (the run's own choice, ``read.find_armature``), or None."""
    s = _settings(context)
    _, why = read.find_armature(context.scene, (s.armature if s is not None else "") or None,
                                active=getattr(context, "active_object", None))
    return None if why is None else why[:1].upper() + why[1:]


def _beats_poll_message(context) -> str | None:
    """Why beats cannot be had from the chosen source, or None."""
    s = context.scene.dance_keypose
    if s.beat_source == "audio":
        if not timing.sound_strips(context.scene):
            return ("No sound strip: add the music in the Video Sequencer (Add > Sound), "
                    "or take the beats from markers or a file")
    elif s.beat_source == "markers":
        if not len(context.scene.timeline_markers):
            return "No timeline markers to use as beats"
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
    """Shared execute body: progress, error handling, reports."""

    def _run(self, context, call) -> set[str]:
        wm = context.window_manager
        wm.progress_begin(0, 1000)
        try:
            result = call(lambda f: wm.progress_update(int(round(1000 * f))))
        except DanceKeyposeError as err:
            self.report({"ERROR"}, str(err))
            return {"CANCELLED"}
        except Exception as err:  # noqa: BLE001 - a bug: show it, never finish after a failure
            traceback.print_exc()
            self.report({"ERROR"}, f"Unexpected error ({type(err).__name__}: {err}); see the system console")
            return {"CANCELLED"}
        finally:
            wm.progress_end()
        for warning in result.warnings:
            self.report({"WARNING"}, warning)
        if result.written is None:
            return {"CANCELLED"}
        beats = result.beats
        tempo = f" at {beats.tempo_bpm:.1f} BPM" if beats is not None and beats.tempo_bpm else ""
        what = f"{0 if beats is None else beats.frames.size} beats{tempo}"
        if result.armature:
            what += f", {result.key_pose_frames().size} key poses"
        self.report({"INFO"}, f"Dance: {what}")
        return {"FINISHED"}


class DANCE_OT_detect_beats(_RunMixin, bpy.types.Operator):
    """Detect the beats of the music and mark them on the timeline"""

    bl_idname = "dance.detect_beats"
    bl_label = "Detect Beats"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def why_disabled(cls, context):
        return _beats_poll_message(context)

    def execute(self, context):
        from .blender import run

        scene = context.scene
        return self._run(context, lambda progress: run.detect_beats_in_scene(scene, _options(context),
                                                                            progress=progress))


class DANCE_OT_detect_key_poses(_RunMixin, bpy.types.Operator):
    """Detect the dancer's key poses on the beats: markers, pose assets and analysis curves"""

    bl_idname = "dance.detect_key_poses"
    bl_label = "Detect Key Poses"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def why_disabled(cls, context):
        from .core.detect import BEAT_MODES

        message = _armature_poll_message(context)
        if message:
            return message
        if context.scene.dance_keypose.mode in BEAT_MODES:
            message = _beats_poll_message(context)
            if message:
                return message + "; or use a mode without music"
        return None

    def execute(self, context):
        from .blender import run

        scene, reuse = context.scene, context.scene.dance_keypose.reuse_beats
        return self._run(context, lambda progress: run.detect_key_poses_in_scene(
            scene, _options(context), progress=progress, reuse_beats=reuse))


class DANCE_OT_adjust_beats(_RunMixin, bpy.types.Operator):
    """Correct the beat grid (halve or double the tempo, shift every beat) and refine the key poses
    again, without reading the audio"""

    bl_idname = "dance.adjust_beats"
    bl_label = "Adjust Beats"
    bl_options = {"REGISTER", "UNDO"}

    tempo: EnumProperty(name="Tempo", items=TEMPO_ITEMS, default="keep")
    keep_odd: BoolProperty(name="Odd beats", default=False, description="When halving, keep beats 2, 4, ...")
    shift_ms: FloatProperty(name="Shift (ms)", default=0.0, description="Move every beat by this many ms")
    downbeat_here: BoolProperty(name="Downbeat here", default=False,
                                description="The beat nearest the current frame is a downbeat: renumber the "
                                            "counts (and the beat markers' names) from it")

    @classmethod
    def why_disabled(cls, context):
        if not context.scene.dance_keypose.beats_json:
            return "No beats to adjust: run Detect Beats or Detect Key Poses first"
        return None

    def execute(self, context):
        from .blender import run

        s = context.scene.dance_keypose
        # unset operator properties take the panel's values
        tempo = self.tempo if self.properties.is_property_set("tempo") else s.adjust_tempo
        keep_odd = self.keep_odd if self.properties.is_property_set("keep_odd") else s.adjust_keep_odd
        shift_ms = self.shift_ms if self.properties.is_property_set("shift_ms") else s.adjust_shift_ms
        scene = context.scene
        downbeat = float(scene.frame_current) if self.downbeat_here else None
        return self._run(context, lambda progress: run.adjust_beats_in_scene(
            scene, _options(context), tempo=tempo, keep_odd=keep_odd, shift_ms=float(shift_ms),
            downbeat_frame=downbeat, progress=progress))


class DANCE_OT_clear_results(_PollMixin, bpy.types.Operator):
    """Remove every marker, pose asset and curve Dance Key Poses wrote into this scene (nothing else)"""

    bl_idname = "dance.clear_results"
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
        self.report({"INFO"}, f"Dance: removed {n} item(s)")
        return {"FINISHED"}


class DANCE_OT_jump_to_key_pose(_PollMixin, bpy.types.Operator):
    """Jump to a detected key pose's frame"""

    bl_idname = "dance.jump_to_key_pose"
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
            self.report({"ERROR"}, f"no key pose {index}: the list holds {len(s.key_poses)}")
            return {"CANCELLED"}
        context.scene.frame_set(s.key_poses[index].frame)
        return {"FINISHED"}


CLASSES = (DANCE_OT_detect_beats, DANCE_OT_detect_key_poses, DANCE_OT_adjust_beats, DANCE_OT_clear_results,
           DANCE_OT_jump_to_key_pose)

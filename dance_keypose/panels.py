"""The "Dance" sidebar tab in the Dope Sheet, the Graph Editor and the 3D View, and a "Dance"
popover in the Timeline's header (the Timeline has no sidebar in Blender 4.5 or 5.x: its View
menu offers none, so a sidebar panel alone would never be seen there).

Main panel (headings Dancer, Music, Output): armature, mode, frame range, beat source, sound strip, beat
check, clips and the Move Vocabulary file, and the buttons; sub-panels (closed by default): bone mapping (the
automatic mapping previewed, required and optional roles), beat tracking (bands, tempo range), thresholds with
their units (and, after a run, the thresholds it used per part: :func:`used_thresholds`), correcting the beat
grid (one-shot buttons that carry their argument); and the open results: the grid, the grid in use and why
with the other grids as buttons (:mod:`.grid_panel`), the warnings, the moves with their counts (and the move
vocabulary's line, :mod:`.vocabulary_panel`), *Show Curves*, and the key poses (click one to jump to it).
"""

from __future__ import annotations

import json
import textwrap

import bpy

from .core.params import ALL_ROLES, REQUIRED_ROLES, mode_traits
from .grid_panel import draw_grids
from .vocabulary_panel import draw_vocabulary

#: Editors whose sidebar (region ``UI``) gets the "Dance" tab -> the panels' id infix.
SPACES = {"DOPESHEET_EDITOR": "DS", "GRAPH_EDITOR": "GRAPH", "VIEW_3D": "VIEW3D"}
CATEGORY = "Dance"
#: The panel the Timeline's header popover shows (with its sub-panels).
TIMELINE_POPOVER = "DANCE_PT_DS_main"
#: Labels per row in the Results' list of moves (fits a 300-px sidebar).
MOVES_PER_ROW = 4
#: Characters per line of a long hint or warning in a 300-px sidebar (Blender's labels do not wrap).
WRAP_CHARS = 44


def wrapped(layout, text: str, icon: str = "NONE") -> None:
    """``text`` as labels of at most :data:`WRAP_CHARS` characters, the icon on the first."""
    col = layout.column(align=True)
    for n, line in enumerate(textwrap.wrap(text, WRAP_CHARS) or [""]):
        col.label(text=line, icon=icon if n == 0 else "NONE")


def _report(s) -> dict:
    try:
        return json.loads(s.report_json) if s.report_json else {}
    except ValueError:
        return {}


def _writes_moves(s) -> bool:
    return mode_traits(_report(s).get("mode") or s.mode).writes_moves


class DANCE_UL_key_poses(bpy.types.UIList):
    """Detected key poses: frame, move label and the frames of that move."""

    bl_idname = "DANCE_UL_key_poses"

    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index=0):
        row = layout.row(align=True)
        row.label(text=f"{item.frame}", icon="POSE_HLT")
        row.label(text=item.label or "-")
        start, end = move_frames(data, index)
        row.label(text=f"{start}-{end}")


def move_frames(s, index: int) -> tuple[int, int]:
    """Frames of the move the list's row ``index`` names: the segment the key pose ends (stop modes), or
    in mode Moves the move it starts (up to the next key pose, or the take's end)."""
    item = s.key_poses[index]
    if not _writes_moves(s):
        return item.segment_start, item.segment_end
    if index + 1 < len(s.key_poses):
        nxt = s.key_poses[index + 1]
        return nxt.segment_start, nxt.segment_end
    segments = _report(s).get("segments") or []
    last = segments[-1]["frames"][1] if segments and segments[-1].get("frames") else item.frame
    return item.frame + 1, int(last)


def label_counts(s) -> list[tuple[str, int]]:
    """``[("A", 3), ("B", 2), ...]``: how many segments carry each label (the last run's)."""
    counts = json.loads(s.label_counts) if s.label_counts else {}
    return sorted(counts.items(), key=lambda kv: (len(kv[0]), kv[0]))


#: Parts of the thresholds' rows in the panel: (report key suffix, label).
THRESHOLD_PARTS = (("hand_l", "Left Hand"), ("hand_r", "Right Hand"), ("foot_l", "Left Foot"),
                   ("foot_r", "Right Foot"), ("cm", "Centre of Mass"))


def used_thresholds(s) -> tuple[str, list[str]]:
    """The thresholds the last run actually used, from its stored report (``params.thresholds``).

    Returns
    -------
    heading : str, ``"Used (From the Take): Min-Max Speed"``; ``""`` before a key-pose run
    rows : list of str, one per part of :data:`THRESHOLD_PARTS` (``"Left Hand: 0.25-0.60 m/s"``: min
        speed - max speed, m/s), then the foot travel (m)
    """
    params = _report(s).get("params") or {}
    thr = params.get("thresholds") or {}
    if "foot_length_m" not in thr:
        return "", []
    source = (params.get("keypose") or {}).get("thresholds", "")
    rows = [f"{label}: {thr[f'min_speed_mps/{part}']:.2f}-{thr[f'max_speed_mps/{part}']:.2f} m/s"
            for part, label in THRESHOLD_PARTS if f"min_speed_mps/{part}" in thr]
    rows.append(f"Foot Travel: {thr['foot_length_m']:.3f} m")
    shown = _enum_name(s, "thresholds", source) if source else ""
    return f"Used ({shown}): Min-Max Speed" if shown else "Used: Min-Max Speed", rows


def _enum_name(s, prop: str, identifier: str) -> str:
    items = s.bl_rna.properties[prop].enum_items
    return items[identifier].name if identifier in items else identifier


def _armature(context, s):
    """The armature a run would read (``read.find_armature``), or None."""
    from .blender import read

    arm = s.armature
    return read.find_armature(context.scene, arm.name if arm is not None else None,
                              active=getattr(context, "active_object", None))[0]


class _Base:
    bl_region_type = "UI"
    bl_category = CATEGORY

    @classmethod
    def poll(cls, context):
        return getattr(context.scene, "dance_keypose", None) is not None


def _draw_music(layout, context, s) -> None:
    from .blender import timing
    from .blender.read import sound

    layout.label(text="Music")
    layout.prop(s, "beat_source")
    if s.beat_source == "audio":
        if len(sound.scenes_with_music()) > 1 or s.sound_scene is not None:
            layout.prop(s, "sound_scene", icon="SCENE_DATA")
        if sound.music_strips(context.scene):
            se = sound.music_scene(context.scene).sequence_editor
            layout.prop_search(s, "sound_strip", se, timing.all_strips_attr(se), icon="SOUND")
        else:
            wrapped(layout, "No sound strip: add the music in the Video Sequencer (Add > Sound)", icon="INFO")
    elif s.beat_source == "markers":
        layout.prop(s, "beat_marker_glob")
    else:
        layout.prop(s, "beat_file")
    row = layout.row()
    row.active = mode_traits(s.mode).uses_music
    row.prop(s, "beat_check")


def _draw_main(self, context):
    from .operators import armature_poll_message

    s = context.scene.dance_keypose
    layout = self.layout
    layout.use_property_split = True
    layout.use_property_decorate = False
    layout.label(text="Dancer")
    layout.prop(s, "armature", icon="ARMATURE_DATA")
    why = armature_poll_message(context)
    if why:
        wrapped(layout, why, icon="INFO")
    layout.prop(s, "mode")
    col = layout.column(heading="Frame Range")
    col.prop(s, "use_frame_range", text="Part of the Take")
    sub = col.column(align=True)
    sub.active = s.use_frame_range
    sub.prop(s, "frame_range_start")
    sub.prop(s, "frame_range_end")
    _draw_music(layout, context, s)
    layout.label(text="Output")
    layout.prop(s, "write_clips")
    layout.prop(s, "vocabulary")
    col = layout.column(align=True)
    col.operator("dance_keypose.detect_beats", icon="SOUND")
    col.operator("dance_keypose.detect_key_poses", icon="POSE_HLT")
    layout.operator("dance_keypose.clear_results", icon="TRASH")


def _draw_bones(self, context):
    from .blender.bones import ROLE_NAMES, preview_bones

    s = context.scene.dance_keypose
    layout = self.layout
    layout.use_property_split = True
    arm = _armature(context, s)
    if arm is None:
        layout.label(text="Select the dancer's armature to see its bones", icon="INFO")
        mapped = {}
    else:
        overrides = {r: getattr(s.bones, r).strip() for r in ALL_ROLES if getattr(s.bones, r).strip()}
        mapped = preview_bones(arm, overrides)
    for heading, roles in (("Required", REQUIRED_ROLES),
                           ("Optional (Centre of Mass)", [r for r in ALL_ROLES if r not in REQUIRED_ROLES])):
        layout.label(text=heading)
        col = layout.column(align=True)
        for role in roles:
            row = col.row(align=True)
            if arm is not None:
                row.prop_search(s.bones, role, arm.data, "bones", text=ROLE_NAMES[role])
            else:
                row.prop(s.bones, role, text=ROLE_NAMES[role])
            if arm is not None and not getattr(s.bones, role).strip():
                row.label(text=mapped.get(role, "not found" if role in REQUIRED_ROLES else "-"))


def _column(layout, s, *names) -> None:
    col = layout.column(align=True)
    for name in names:
        col.prop(s, name)


def _draw_beat_tracking(self, context):
    s = context.scene.dance_keypose
    layout = self.layout
    layout.use_property_split = True
    layout.prop(s, "bands")
    _column(layout, s, "tempo_min_bpm", "tempo_max_bpm")
    col = layout.column(heading="Tempo Hint")
    col.prop(s, "use_tempo_hint", text="Use")
    sub = col.row()
    sub.active = s.use_tempo_hint
    sub.prop(s, "tempo_hint_bpm")
    layout.prop(s, "beat_method")
    _column(layout, s, "window_s", "hop_s", "search_fraction")
    _column(layout, s, "meter", "beat_names")


def _draw_thresholds(self, context):
    s = context.scene.dance_keypose
    layout = self.layout
    layout.use_property_split = True
    layout.active = mode_traits(s.mode).uses_stops
    layout.prop(s, "thresholds")
    col = layout.column(align=True)
    col.active = s.thresholds == "absolute"  # take thresholds: the report lists those used per part
    for name in ("min_speed_mps", "max_speed_mps", "foot_length_m"):
        col.prop(s, name)
    layout.prop(s, "cm_frame")
    _column(layout, s, "sigma_s", "window_fraction", "min_components")
    row = layout.row()
    row.active = not mode_traits(s.mode).uses_music
    row.prop(s, "coincidence_window_s")
    heading, rows = used_thresholds(s)
    if rows:  # what the last run used, per part (take thresholds differ per part and per take)
        box = layout.column(align=True)
        box.label(text=heading)
        for row in rows:
            box.label(text=row)


def _adjust_button(layout, text, icon="NONE", **props):
    op = layout.operator("dance_keypose.adjust_beats", text=text, icon=icon)
    for name, value in props.items():
        setattr(op, name, value)


def _draw_adjust(self, context):
    s = context.scene.dance_keypose
    layout = self.layout
    layout.label(text="Tempo (once per click)")
    row = layout.row(align=True)
    _adjust_button(row, "Halve", tempo="halve")
    _adjust_button(row, "Double", tempo="double")
    layout.label(text="Shift Every Beat")
    row = layout.row(align=True)
    _adjust_button(row, "-10 ms", shift_ms=-10.0)
    _adjust_button(row, "+10 ms", shift_ms=10.0)
    _adjust_button(layout, "Downbeat Here", icon="MARKER_HLT", downbeat_here=True)
    layout.separator()
    layout.use_property_split = True
    layout.prop(s, "reuse_beats")


def _draw_results(self, context):
    s = context.scene.dance_keypose
    layout = self.layout
    if not s.beats_json:
        layout.label(text="No results yet")
        return
    report = _report(s)
    col = layout.column(align=True)
    col.label(text=f"Tempo: {s.tempo_bpm:.1f} BPM" if s.tempo_bpm else "Tempo: unknown")
    col.label(text=f"Beats: {s.n_beats}" + (" (reused from the last run)" if report.get("beats_reused") else ""))
    for line in grid_lines(report):
        col.label(text=line)
    if report.get("armature"):
        col.label(text=f"Key Poses: {len(s.key_poses)}")
    draw_grids(layout, s, report)  # the grid in use and why; the other grids as buttons
    _draw_warnings(layout, report)
    counts = label_counts(s)
    if counts:
        box = layout.box()
        box.label(text=f"Moves: {sum(n for _, n in counts)} segments, {len(counts)} different", icon="SEQUENCE")
        grid = box.grid_flow(row_major=True, columns=MOVES_PER_ROW, even_columns=True, align=True)
        for label, n in counts:
            grid.label(text=f"{label} \u00d7{n}")
        draw_vocabulary(box, report)  # the file the labels are named after, and what this take did to it
    if s.clips_track:
        layout.label(text=f"Clips: NLA track {s.clips_track} of {s.clips_object} (muted)", icon="NLA")
    if s.analysis_object:
        layout.operator("dance_keypose.show_curves", icon="GRAPH")
    if s.music_at:
        layout.operator("dance_keypose.follow_music", icon="SOUND")
    if report.get("armature"):
        head = layout.row(align=True)
        for text in ("Frame", "Move", "Move Starts" if _writes_moves(s) else "Frames"):
            head.label(text=text)
        layout.template_list("DANCE_UL_key_poses", "", s, "key_poses", s, "key_pose_index", rows=5)
        layout.operator("dance_keypose.jump_to_key_pose", icon="TIME")


def _draw_warnings(layout, report) -> None:
    from .messages import shown_warnings

    check = report.get("beat_check") or {}
    warnings = shown_warnings(report.get("warnings") or (), {check.get("why") or ""} if check.get("corrected")
                              else set())
    if warnings:
        box = layout.box()
        box.label(text=f"Warnings: {len(warnings)}", icon="ERROR")
        for text in warnings:
            wrapped(box, text)


def grid_lines(report: dict) -> list[str]:
    """The beat grid's lines: beats per bar with its confidence named, and what the dancer's check did."""
    if not report:
        return []
    check = report.get("beat_check") or {}
    lines = []
    if report.get("meter"):
        lines.append(f"Beats per Bar: {report['meter']} (confidence {report.get('meter_confidence') or 0:.2f})")
    else:
        lines.append("Beats per Bar: unknown")
    if check.get("corrected"):
        lines.append(f"Beat Check: {check.get('correction')}")
    return lines


_PANELS = (
    # (suffix, label, draw, sub-panel)
    ("main", "Dance Key Poses", _draw_main, False),
    ("bones", "Bone Mapping", _draw_bones, True),
    ("beats", "Beat Tracking", _draw_beat_tracking, True),
    ("thresholds", "Thresholds", _draw_thresholds, True),
    ("adjust", "Correct Beats", _draw_adjust, True),
    ("results", "Results", _draw_results, True),
)


def _make_panels() -> tuple:
    classes = []
    for space, short in SPACES.items():
        parent_id = f"DANCE_PT_{short}_main"
        for suffix, label, draw, is_sub in _PANELS:
            attrs = {"bl_idname": f"DANCE_PT_{short}_{suffix}", "bl_label": label, "bl_space_type": space,
                     "draw": draw, "__doc__": label}
            if is_sub:
                attrs["bl_parent_id"] = parent_id
                attrs["bl_options"] = {"DEFAULT_CLOSED"} if suffix != "results" else set()
            classes.append(type(attrs["bl_idname"], (_Base, bpy.types.Panel), attrs))
    return tuple(classes)


CLASSES = (DANCE_UL_key_poses,) + _make_panels()


def draw_timeline_header(self, context) -> None:
    """Appended to ``DOPESHEET_HT_header``: a "Dance" popover when the editor is the Timeline."""
    if getattr(context.space_data, "mode", None) == "TIMELINE" and _Base.poll(context):
        self.layout.popover(panel=TIMELINE_POPOVER, text="Dance", icon="POSE_HLT")


def draw_export_menu(self, context) -> None:
    """Appended to *File > Export*: the last run's structure as CSV."""
    self.layout.operator("dance_keypose.export_csv", text="Dance Structure (.csv)")


def register_headers() -> None:
    """Add the Timeline's popover and the *File > Export* entry (idempotent)."""
    unregister_headers()
    bpy.types.DOPESHEET_HT_header.append(draw_timeline_header)
    bpy.types.TOPBAR_MT_file_export.append(draw_export_menu)


def unregister_headers() -> None:
    bpy.types.DOPESHEET_HT_header.remove(draw_timeline_header)
    bpy.types.TOPBAR_MT_file_export.remove(draw_export_menu)

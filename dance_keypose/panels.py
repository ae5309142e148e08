"""The "Dance" sidebar tab in the Dope Sheet, the Graph Editor and the 3D View, and a "Dance"
popover in the Timeline's header (the Timeline has no sidebar in Blender 4.5 or 5.x: its View
menu offers none, so a sidebar panel alone would never be seen there).

Main panel: armature, sound strip, beat source, mode and the three buttons; sub-panels (closed
by default): bone mapping, beat tracking (bands, tempo range), thresholds with their units (and,
after a run, the thresholds it used per part: :func:`used_thresholds`), correcting the beat grid, and the results with a list of key poses with their move labels
(click one to jump to it) and how many times each label occurs.
"""

from __future__ import annotations

import bpy

from .blender import read, timing
from .core.body import ALL_ROLES, REQUIRED_ROLES

#: Editors whose sidebar (region ``UI``) gets the "Dance" tab -> the panels' id infix.
SPACES = {"DOPESHEET_EDITOR": "DS", "GRAPH_EDITOR": "GRAPH", "VIEW_3D": "VIEW3D"}
CATEGORY = "Dance"
#: The panel the Timeline's header popover shows (with its sub-panels).
TIMELINE_POPOVER = "DANCE_PT_DS_main"


class DANCE_UL_key_poses(bpy.types.UIList):
    """Detected key poses: frame, move label, segment and pose asset."""

    bl_idname = "DANCE_UL_key_poses"

    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index=0):
        row = layout.row(align=True)
        row.label(text=f"f{item.frame}", icon="POSE_HLT")
        row.label(text=item.label or "-")
        row.label(text=f"{item.segment_start}-{item.segment_end}")
        row.label(text=item.asset or item.marker)


def label_counts_text(s) -> str:
    """``"A x3, B x2, C x1"``: how many segments carry each label (the last run's), or ``""``."""
    import json

    counts = json.loads(s.label_counts) if s.label_counts else {}
    return ", ".join(f"{label} x{n}" for label, n in sorted(counts.items(), key=lambda kv: (len(kv[0]), kv[0])))


#: Parts of the thresholds' rows in the panel: (report key suffix, label).
THRESHOLD_PARTS = (("hand_l", "L hand"), ("hand_r", "R hand"), ("foot_l", "L foot"), ("foot_r", "R foot"),
                   ("cm", "CM"))


def used_thresholds(s) -> tuple[str, list[str]]:
    """The thresholds the last run actually used, from its stored report (``params.thresholds``).

    Returns
    -------
    heading : str, ``"Used (take): ..."`` with the source (``take`` or ``absolute``); ``""`` before a
        key-pose run
    rows : list of str, one per part of :data:`THRESHOLD_PARTS` (``"L hand: 0.25-0.60 m/s"``: min
        speed - max speed, m/s), then the foot length (m)
    """
    import json

    report = json.loads(s.report_json) if s.report_json else {}
    params = report.get("params") or {}
    thr = params.get("thresholds") or {}
    if "foot_length_m" not in thr:
        return "", []
    source = (params.get("keypose") or {}).get("thresholds", "")
    rows = [f"{label}: {thr[f'min_speed_mps/{part}']:.2f}-{thr[f'max_speed_mps/{part}']:.2f} m/s"
            for part, label in THRESHOLD_PARTS if f"min_speed_mps/{part}" in thr]
    rows.append(f"Foot length: {thr['foot_length_m']:.3f} m")
    return f"Used ({source}): min-max speed" if source else "Used: min-max speed", rows


def _strips_owner(scene):
    se = scene.sequence_editor
    if se is None:
        return None, None
    return se, timing.all_strips_attr(se)


def _armature(context, s):
    """The armature a run would read (``read.find_armature``), or None."""
    return read.find_armature(context.scene, s.armature or None, active=getattr(context, "active_object", None))[0]


class _Base:
    bl_region_type = "UI"
    bl_category = CATEGORY

    @classmethod
    def poll(cls, context):
        return getattr(context.scene, "dance_keypose", None) is not None


def _draw_main(self, context):
    s = context.scene.dance_keypose
    layout = self.layout
    layout.use_property_split = True
    layout.use_property_decorate = False
    layout.prop_search(s, "armature", context.scene, "objects", icon="ARMATURE_DATA")
    layout.prop(s, "beat_source")
    if s.beat_source == "audio":
        owner, prop = _strips_owner(context.scene)
        if owner is not None:
            layout.prop_search(s, "sound_strip", owner, prop, icon="SOUND")
        else:
            layout.label(text="No sound strip: add the music in the Sequencer", icon="INFO")
    elif s.beat_source == "markers":
        layout.prop(s, "beat_marker_glob")
    else:
        layout.prop(s, "beat_file")
    layout.prop(s, "mode")
    layout.prop(s, "write_clips")
    layout.prop(s, "beat_check")
    row = layout.row(align=True)
    row.prop(s, "use_frame_range")
    sub = row.row(align=True)
    sub.active = s.use_frame_range
    sub.prop(s, "frame_range_start", text="")
    sub.prop(s, "frame_range_end", text="")
    col = layout.column(align=True)
    col.operator("dance.detect_beats", icon="SOUND")
    col.operator("dance.detect_key_poses", icon="POSE_HLT")
    col.operator("dance.clear_results", icon="TRASH")


def _draw_bones(self, context):
    s = context.scene.dance_keypose
    layout = self.layout
    layout.use_property_split = True
    arm = _armature(context, s)
    mapped = {}
    if s.report_json:
        import json

        mapped = json.loads(s.report_json).get("bones", {}) or {}
    if arm is None:
        layout.label(text="Select the dancer's armature", icon="INFO")
    col = layout.column(align=True)
    for role in ALL_ROLES:
        row = col.row(align=True)
        if arm is not None:
            row.prop_search(s.bones, role, arm.data, "bones", text=role)
        else:
            row.prop(s.bones, role, text=role)
        if not getattr(s.bones, role) and role in mapped:
            row.label(text=mapped[role])
        elif not getattr(s.bones, role) and role in REQUIRED_ROLES:
            row.label(text="auto")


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
    row = layout.row(align=True)
    row.prop(s, "use_tempo_hint")
    sub = row.row()
    sub.active = s.use_tempo_hint
    sub.prop(s, "tempo_hint_bpm", text="")
    layout.prop(s, "beat_method")
    _column(layout, s, "window_s", "hop_s", "search_fraction")
    _column(layout, s, "meter", "beat_names")


def _draw_thresholds(self, context):
    s = context.scene.dance_keypose
    layout = self.layout
    layout.use_property_split = True
    layout.prop(s, "thresholds")
    col = layout.column(align=True)
    col.active = s.thresholds == "absolute"  # take thresholds: the report lists those used per part
    for name in ("min_speed_mps", "max_speed_mps", "foot_length_m"):
        col.prop(s, name)
    layout.prop(s, "cm_frame")
    _column(layout, s, "sigma_s", "window_fraction", "coincidence_window_s", "min_components")
    heading, rows = used_thresholds(s)
    if rows:  # what the last run used, per part (take thresholds differ per part and per take)
        box = layout.column(align=True)
        box.label(text=heading)
        for row in rows:
            box.label(text=row)


def _draw_adjust(self, context):
    s = context.scene.dance_keypose
    layout = self.layout
    layout.use_property_split = True
    layout.prop(s, "adjust_tempo", expand=True)
    if s.adjust_tempo == "halve":
        layout.prop(s, "adjust_keep_odd")
    layout.prop(s, "adjust_shift_ms")
    layout.prop(s, "reuse_beats")
    layout.operator("dance.adjust_beats", icon="FILE_REFRESH")
    op = layout.operator("dance.adjust_beats", text="Downbeat Here", icon="MARKER_HLT")
    op.downbeat_here, op.tempo, op.shift_ms = True, "keep", 0.0  # only the counts change


def _draw_results(self, context):
    s = context.scene.dance_keypose
    layout = self.layout
    if not s.beats_json:
        layout.label(text="No results yet")
        return
    col = layout.column(align=True)
    col.label(text=f"Tempo: {s.tempo_bpm:.1f} BPM" if s.tempo_bpm else "Tempo: -")
    col.label(text=f"Beats: {s.n_beats}")
    meter = _meter_text(s)
    if meter:
        col.label(text=meter)
    col.label(text=f"Key poses: {len(s.key_poses)}")
    counts = label_counts_text(s)
    if counts:
        col.label(text=f"Moves: {counts}", icon="SEQUENCE")
    if s.clips_track:
        col.label(text=f"Clips: NLA track {s.clips_track} of {s.clips_object} (muted)", icon="NLA")
    if s.analysis_object:
        col.label(text=f"Curves: {s.analysis_object} (Graph Editor)", icon="GRAPH")
    layout.template_list("DANCE_UL_key_poses", "", s, "key_poses", s, "key_pose_index", rows=5)
    layout.operator("dance.jump_to_key_pose", icon="TIME")


def _meter_text(s) -> str:
    """"Meter: 4 per bar (confidence 0.83)" from the last report, "" when there is none; and what the dancer's
    check of the grid did."""
    import json

    try:
        report = json.loads(s.report_json or "{}")
    except ValueError:
        return ""
    check = report.get("beat_check") or {}
    fixed = f"; beat check: {check.get('correction')}" if check.get("corrected") else ""
    if report.get("meter"):
        return f"Meter: {report['meter']} per bar ({report.get('meter_confidence') or 0:.2f}){fixed}"
    return f"Meter: unknown{fixed}" if report else ""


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


def register_headers() -> None:
    """Add the Timeline's popover (idempotent)."""
    unregister_headers()
    bpy.types.DOPESHEET_HT_header.append(draw_timeline_header)


def unregister_headers() -> None:
    bpy.types.DOPESHEET_HT_header.remove(draw_timeline_header)

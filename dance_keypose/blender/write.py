"""Write a run's results into the scene: markers, pose assets, analysis curves; clear them again.

Everything written here is marked as ours and nothing else is ever touched:

- timeline markers named ``dkp_beat_###`` / ``dkp_key_###`` (the caller keeps their names on
  ``Scene.dance_keypose`` and only markers with our prefix *and* a listed name are removed);
- pose-asset Actions and the analysis object/Action carry the ID property
  ``dance_keypose_owned = True`` and the scene's name in ``dance_keypose_scene``; they are removed
  only when their name is also listed by the caller.

The take's Action, its keys and bones, the user's markers and the user's own assets are read-only.
Frames here are scene frames; the conversion from seconds happens in :mod:`.run`.
"""

from __future__ import annotations

import re
import uuid
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import bpy
import numpy as np

from ..run_result import TakeClock
from .pose_state import keep_pose

BEAT_PREFIX = "dkp_beat_"
KEY_PREFIX = "dkp_key_"
ANALYSIS_NAME = "dkp_analysis"
OWNED_KEY = "dance_keypose_owned"
SCENE_KEY = "dance_keypose_scene"
SEGMENT_KEY = "dance_keypose_segment"
FRAME_KEY = "dance_keypose_frame"
TAKE_KEY = "dance_keypose_take"
NO_CATALOG = "00000000-0000-0000-0000-000000000000"
TAG = "dance_keypose"
CATALOG_FILE = "blender_assets.cats.txt"
CATALOG_ROOT = "Dance Key Poses"
PREVIEW_SIZE_PX = 128
#: Blender's ID name limit (bytes, without the 2-letter type code) in 4.5.
MAX_NAME_LEN = 63
_CATALOG_NAMESPACE = uuid.UUID("6d1b7f5e-2b0a-4c57-9a4e-0d4e1b3c9a11")
_CATALOG_HEADER = (
    "# This is an Asset Catalog Definition file for Blender.\n"
    "#\n"
    "# Empty lines and lines starting with `#` will be ignored.\n"
    "# The first non-ignored line should be the version indicator.\n"
    '# Other lines are of the format "UUID:catalog/path/for/assets:simple catalog name"\n'
    "\n"
    "VERSION 1\n"
    "\n"
)


@dataclass(frozen=True)
class KeyPoseSpec:
    """One key pose to write.

    Attributes
    ----------
    number : int >= 1
        Its rank in the take (1 = first key pose).
    frame : int
        Scene frame of the key pose.
    segment : (int, int)
        Inclusive scene-frame range of the primitive motion that ends in this key pose.
    """

    number: int
    frame: int
    segment: tuple[int, int]


def marker_names(prefix: str, n: int) -> list[str]:
    """``n`` names ``<prefix>001, <prefix>002, ...`` (more digits past 999)."""
    return [f"{prefix}{i + 1:03d}" for i in range(n)]


# --------------------------------------------------------------------------- markers


def write_markers(scene, frames, *, prefix: str) -> list[tuple[str, int]]:
    """Add one unselected timeline marker per frame, at the nearest whole frame.

    A name already used by a marker (a user's marker named like ours) gets a suffix, so ours
    stay distinguishable.

    Parameters
    ----------
    scene : bpy.types.Scene
    frames : array-like [shape=(n,)] float scene frames
    prefix : str
        ``BEAT_PREFIX`` or ``KEY_PREFIX``.

    Returns
    -------
    list of (name, frame) : the markers written.
    """
    frames = TakeClock.nearest(frames)  # the one rounding rule (halves up)
    taken = {m.name for m in scene.timeline_markers}
    out = []
    try:
        for name, frame in zip(marker_names(prefix, frames.size), frames):
            unique, n = name, 1
            while unique in taken:
                unique, n = f"{name}.{n}", n + 1
            taken.add(unique)
            marker = scene.timeline_markers.new(unique, frame=int(frame))
            marker.select = False
            out.append((marker.name, int(marker.frame)))
    except BaseException:  # nothing half-written stays behind
        remove_markers(scene, out)
        raise
    return out


def remove_markers(scene, owned: Collection[tuple[str, int]]) -> int:
    """Remove the markers listed as ``(name, frame)`` whose name has one of our prefixes.

    A user's marker of the same name elsewhere, or one of ours the user moved (it is theirs now),
    stays. Returns how many were removed.
    """
    owned = {(str(name), int(frame)) for name, frame in owned}
    ours = [m for m in scene.timeline_markers
            if (m.name, int(m.frame)) in owned and m.name.startswith((BEAT_PREFIX, KEY_PREFIX))]
    for marker in ours:
        scene.timeline_markers.remove(marker)
    return len(ours)


# --------------------------------------------------------------------------- ownership


def _mark_owned(idblock, scene) -> None:
    idblock[OWNED_KEY] = True
    idblock[SCENE_KEY] = scene.name


def is_owned(idblock, scene=None) -> bool:
    """True when ``idblock`` was written by this add-on (for ``scene`` when given).

    Written for ``scene`` means marked with its name, or with the name of a scene that no longer
    exists (``scene`` was renamed since); a copy of the scene (Full Copy) keeps its hands off the
    original's assets.
    """
    if not bool(idblock.get(OWNED_KEY, False)):
        return False
    if scene is None:
        return True
    written_for = idblock.get(SCENE_KEY)
    return written_for == scene.name or written_for not in bpy.data.scenes


def remove_owned(scene, *, action_names: Collection[str] = (), object_names: Collection[str] = ()) -> int:
    """Remove our Actions and Objects among the listed names; return how many were removed.

    An ID is removed only when its name is listed *and* it carries our ownership mark for this
    scene, so a user's copy of one of our assets (renamed by Blender to ``.001``) or their own
    asset of the same name survives.
    """
    removed = 0
    for name in object_names:
        obj = bpy.data.objects.get(name)
        if obj is not None and is_owned(obj, scene):
            action = obj.animation_data.action if obj.animation_data else None
            bpy.data.objects.remove(obj)
            removed += 1
            if action is not None and is_owned(action, scene) and action.users == 0:
                bpy.data.actions.remove(action)
                removed += 1
    for name in action_names:
        action = bpy.data.actions.get(name)
        if action is not None and is_owned(action, scene):
            bpy.data.actions.remove(action)
            removed += 1
    return removed


# --------------------------------------------------------------------------- action building


def _new_channelbag(action, idblock_name: str):
    """One slot (for an Object named ``idblock_name``), one layer, one keyframe strip -> (slot, channelbag)."""
    slot = action.slots.new(id_type="OBJECT", name=idblock_name)
    strip = action.layers.new("Layer").strips.new(type="KEYFRAME")
    return slot, strip.channelbag(slot, ensure=True)


def _new_fcurve(channelbag, data_path: str, index: int, group):
    """``fcurves.new`` with a group: 5.0+ takes ``group_name``, 4.5 needs ``fc.group`` afterwards."""
    if bpy.app.version >= (5, 0, 0):
        return channelbag.fcurves.new(data_path, index=index, group_name=group.name)
    fcurve = channelbag.fcurves.new(data_path, index=index)
    fcurve.group = group
    return fcurve


def _set_keys(fcurve, frames: np.ndarray, values: np.ndarray, *, interpolation: str) -> None:
    """Replace ``fcurve``'s keys by ``(frames[i], values[i])`` in bulk."""
    n = int(frames.size)
    points = fcurve.keyframe_points
    points.add(n)
    co = np.empty(2 * n, dtype=np.float32)
    co[0::2] = frames
    co[1::2] = values
    points.foreach_set("co", co)
    if n == 1:
        points[0].interpolation = interpolation
    else:
        enum = {"CONSTANT": 0, "LINEAR": 1, "BEZIER": 2}[interpolation]
        points.foreach_set("interpolation", np.full(n, enum, dtype=np.int32))
    fcurve.update()


def _bone_channels(pose_bone) -> list[tuple[str, tuple[float, ...]]]:
    """(property, values) of every transform channel of a pose bone, per its rotation mode."""
    rot_path = {"QUATERNION": "rotation_quaternion", "AXIS_ANGLE": "rotation_axis_angle"}.get(
        pose_bone.rotation_mode, "rotation_euler")
    return [
        ("location", tuple(pose_bone.location)),
        (rot_path, tuple(getattr(pose_bone, rot_path))),
        ("scale", tuple(pose_bone.scale)),
    ]


@dataclass(frozen=True)
class _PoseSample:
    channels: dict  # bone name -> [(property, values), ...]
    heads_w: np.ndarray  # (n_bones, 3) world metres (Blender units)
    tails_w: np.ndarray  # (n_bones, 3)


#: Pose-bone transform channels and their sizes (all of them, whatever the rotation mode).
def _depsgraph(scene):
    """The depsgraph ``scene.frame_set`` evaluates (the window's for the context scene)."""
    return (bpy.context.evaluated_depsgraph_get() if bpy.context.scene == scene
            else scene.view_layers[0].depsgraph)


def sample_poses(scene, armature, frames: Sequence[int]) -> list[_PoseSample]:
    """The armature's animated pose at each frame, read from its evaluated copy after ``frame_set``.

    The evaluated copy holds what Blender shows (NLA, drivers and F-curve modifiers included),
    also for a scene that is not the window's and for an armature hidden in viewports (shown while
    sampling). The channels are the pose bones' own (what a pose asset sets; constraints act on
    top of them), the heads and tails the evaluated ones. ``frame_current``, the visibility and
    the pose bones' channels (:func:`keep_pose`) are put back in ``finally``; nothing changes.
    """
    names = [pb.name for pb in armature.pose.bones]
    old_frame, old_sub = scene.frame_current, scene.frame_subframe
    hidden = armature.hide_viewport
    samples = []
    with keep_pose(armature):
        try:
            if hidden:  # not in the depsgraph otherwise
                armature.hide_viewport = False
            for frame in frames:
                scene.frame_set(int(frame))
                ev = armature.evaluated_get(_depsgraph(scene))
                bones = [ev.pose.bones[name] for name in names]
                world = np.array(ev.matrix_world, dtype=float)
                heads = np.array([pb.head for pb in bones], dtype=float).reshape(-1, 3)
                tails = np.array([pb.tail for pb in bones], dtype=float).reshape(-1, 3)
                samples.append(_PoseSample(
                    channels={pb.name: _bone_channels(pb) for pb in bones},
                    heads_w=heads @ world[:3, :3].T + world[:3, 3],
                    tails_w=tails @ world[:3, :3].T + world[:3, 3],
                ))
        finally:
            if hidden:
                armature.hide_viewport = True
            scene.frame_set(old_frame, subframe=old_sub)
    return samples


# --------------------------------------------------------------------------- previews


def stick_figure_rgba(heads_w, tails_w, parents: Sequence[int], *, lateral=None,
                      size_px: int = PREVIEW_SIZE_PX) -> np.ndarray:
    """Draw a pose as a stick figure, without a GPU.

    Parameters
    ----------
    heads_w, tails_w : np.ndarray [shape=(n_bones, 3)]
        Bone heads and tails in world space (z up).
    parents : sequence of int [len n_bones]
        Parent index of each bone, -1 for roots.
    lateral : array-like [shape=(3,)] or None
        The dancer's left-pointing direction; the figure is seen from the front (image x along
        ``lateral``, image y along z). None = world x.
    size_px : int > 0

    Returns
    -------
    np.ndarray [shape=(size_px * size_px * 4,)] float32
        RGBA rows bottom to top, as ``ImagePreview.image_pixels_float`` expects.
    """
    heads_w = np.asarray(heads_w, dtype=float).reshape(-1, 3)
    tails_w = np.asarray(tails_w, dtype=float).reshape(-1, 3)
    axis = np.array([1.0, 0.0, 0.0]) if lateral is None else np.asarray(lateral, dtype=float).copy()
    axis[2] = 0.0
    norm = float(np.linalg.norm(axis))
    axis = axis / norm if norm > 1e-9 else np.array([1.0, 0.0, 0.0])
    img = np.zeros((size_px, size_px, 4), dtype=np.float32)
    img[..., :3] = (0.16, 0.17, 0.19)
    img[..., 3] = 1.0
    if heads_w.shape[0] == 0:
        return img.reshape(-1)

    def project(p):
        return np.stack([p @ axis, p[:, 2]], axis=1)

    # One segment per bone from its parent's head (joint to joint), plus leaf bones head -> tail.
    starts, ends = [], []
    has_child = np.zeros(heads_w.shape[0], dtype=bool)
    for i, parent in enumerate(parents):
        if parent >= 0:
            has_child[parent] = True
            starts.append(heads_w[parent])
            ends.append(heads_w[i])
    for i in np.flatnonzero(~has_child):
        starts.append(heads_w[i])
        ends.append(tails_w[i])
    a2, b2 = project(np.array(starts)), project(np.array(ends))
    pts = np.concatenate([a2, b2])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = float(max(hi[0] - lo[0], hi[1] - lo[1], 1e-6))
    margin = 0.1 * size_px
    scale = (size_px - 2 * margin) / span  # px per metre
    centre = (lo + hi) / 2.0

    def to_px(p):
        return (p - centre) * scale + size_px / 2.0

    a_px, b_px = to_px(a2), to_px(b2)
    lengths = np.linalg.norm(b_px - a_px, axis=1)
    n_steps = np.maximum(np.ceil(lengths).astype(int) * 2, 1) + 1
    seg = np.repeat(np.arange(len(n_steps)), n_steps)
    first = np.concatenate([[0], np.cumsum(n_steps)[:-1]])
    t = (np.arange(seg.size) - first[seg]) / (n_steps[seg] - 1.0)  # 0..1 along each segment
    line = a_px[seg] + (b_px[seg] - a_px[seg]) * t[:, None]
    radius = max(1.0, size_px / 96.0)
    r = int(np.ceil(radius))
    oy, ox = np.mgrid[-r:r + 1, -r:r + 1]
    disk = (ox ** 2 + oy ** 2) <= radius ** 2 + 0.25
    offsets = np.stack([ox[disk], oy[disk]], axis=1)
    pix = (np.floor(line)[:, None, :] + offsets[None, :, :]).reshape(-1, 2).astype(int)
    keep = (pix >= 0).all(axis=1) & (pix < size_px).all(axis=1)
    pix = pix[keep]
    img[pix[:, 1], pix[:, 0], :3] = (0.95, 0.72, 0.25)
    return img.reshape(-1)


def _set_preview(action, rgba: np.ndarray, size_px: int) -> None:
    preview = action.preview_ensure()
    preview.image_size = (size_px, size_px)
    preview.image_pixels_float.foreach_set(rgba)


# --------------------------------------------------------------------------- catalogs


def _clean(text: str) -> str:
    return re.sub(r"[:/\\\n\r]+", "-", text).strip() or "take"


def _catalog_path(take_name: str) -> str:
    return f"{CATALOG_ROOT}/{_clean(take_name)}"


def _read_catalogs(cats: Path) -> tuple[str, dict[str, str]]:
    """(text, catalog path -> UUID) of a catalog definition file (the header when it is absent)."""
    text = cats.read_text(encoding="utf-8") if cats.exists() else _CATALOG_HEADER
    by_path = {}
    for line in text.splitlines():
        line = line.strip()
        if not line or line.startswith("#") or line.startswith("VERSION"):
            continue
        parts = line.split(":", 2)
        if len(parts) >= 2:
            by_path[parts[1]] = parts[0]
    return text, by_path


def catalog_for(take_name: str, *, blend_path: str = "") -> str:
    """The catalog UUID of a take, without writing anything.

    The UUID an existing ``blender_assets.cats.txt`` beside ``blend_path`` gives the take's catalog
    path, else one derived from the path (so every run and every file agree).
    """
    path = _catalog_path(take_name)
    if blend_path:
        _, by_path = _read_catalogs(Path(blend_path).resolve().parent / CATALOG_FILE)
        if path in by_path:
            return by_path[path]
    return str(uuid.uuid5(_CATALOG_NAMESPACE, path))


def ensure_catalog(take_name: str, *, blend_path: str) -> str | None:
    """Define the take's catalog in ``blender_assets.cats.txt`` beside ``blend_path``; return its UUID.

    Returns None without a path. The file's existing bytes (the user's catalogs, their line
    endings) are kept as they are: missing lines are appended; a catalog already defined for the
    take's path is reused.
    """
    if not blend_path:
        return None
    cats = Path(blend_path).resolve().parent / CATALOG_FILE
    _, by_path = _read_catalogs(cats)
    wanted = [CATALOG_ROOT, _catalog_path(take_name)]
    additions = []
    for path in wanted:
        if path not in by_path:
            by_path[path] = str(uuid.uuid5(_CATALOG_NAMESPACE, path))
            additions.append(f"{by_path[path]}:{path}:{path.replace('/', '-')}")
    if additions:
        raw = cats.read_bytes() if cats.exists() else b""
        newline = b"\r\n" if b"\r\n" in raw else b"\n"
        head = _CATALOG_HEADER.encode("utf-8") if not raw else (b"" if raw.endswith(b"\n") else newline)
        with open(cats, "ab") as fh:
            fh.write(head + b"".join(line.encode("utf-8") + newline for line in additions))
    return by_path[wanted[-1]]


def write_catalogs(blend_path: str) -> int:
    """Define the catalog of every take our pose assets belong to beside ``blend_path``.

    Called when the file is saved (``save_pre``, with the path being written), so the catalog
    file lands beside the saved .blend and never beside a file that is only read. Assets follow
    the UUID that file defines. Returns how many assets were checked; nothing is written when the
    file holds none of ours.
    """
    if not blend_path:
        return 0
    n = 0
    for action in bpy.data.actions:
        data = action.asset_data
        take = action.get(TAKE_KEY)
        if data is None or not action.get(OWNED_KEY) or not take:
            continue
        catalog_id = ensure_catalog(str(take), blend_path=blend_path)
        if data.catalog_id != catalog_id:
            data.catalog_id = catalog_id
        n += 1
    return n


@bpy.app.handlers.persistent
def _write_catalogs_on_save(*args) -> None:
    path = args[0] if args and isinstance(args[0], str) else bpy.data.filepath
    write_catalogs(path)


def ensure_save_handler() -> None:
    """Write our catalogs whenever a file is saved (idempotent)."""
    if _write_catalogs_on_save not in bpy.app.handlers.save_pre:
        bpy.app.handlers.save_pre.append(_write_catalogs_on_save)


def remove_save_handler() -> None:
    while _write_catalogs_on_save in bpy.app.handlers.save_pre:
        bpy.app.handlers.save_pre.remove(_write_catalogs_on_save)


# --------------------------------------------------------------------------- pose assets


def _fit(text: str, max_bytes: int) -> str:
    """``text`` cut to at most ``max_bytes`` of UTF-8 (Blender's limits count bytes), whole characters."""
    return text.encode("utf-8")[:max(0, max_bytes)].decode("utf-8", errors="ignore")


def pose_asset_name(take_name: str, number: int, frame: int) -> str:
    """Readable asset name, ``"<take> key 03 @ f120"``, within Blender's name limit (bytes)."""
    tail = f" key {number:02d} @ f{frame}"
    return _fit(take_name, MAX_NAME_LEN - len(tail)) + tail


def write_pose_assets(scene, armature, specs: Sequence[KeyPoseSpec], *, take_name: str, mode: str,
                      lateral_bones: tuple[str, str] | None = None) -> list[str]:
    """One pose asset (an Action marked as an asset) per key pose; return their names.

    Each Action has one slot for ``armature``, one layer and strip, and one constant key per bone
    channel (location, rotation per the bone's rotation mode, scale) at the key pose's frame
    holding the pose Blender shows there, so ``pose.apply_pose_from_action`` at any evaluation
    time reproduces it. Metadata: description (take, frame, segment), tags (``dance_keypose``,
    mode, take), a catalog per take (defined beside the .blend when it is saved, see
    :func:`write_catalogs`), ``dance_keypose_segment`` (inclusive
    [start, end] frames) and ``dance_keypose_frame`` on the Action and its asset data, the manual
    frame range set to the segment, and a stick-figure preview.

    Parameters
    ----------
    lateral_bones : (left_bone, right_bone) or None
        Bones whose heads give the dancer's left direction for the preview (the hips).
    """
    if not specs:
        return []
    samples = sample_poses(scene, armature, [s.frame for s in specs])
    bones = list(armature.pose.bones)
    index = {pb.name: i for i, pb in enumerate(bones)}
    parents = [index[pb.parent.name] if pb.parent is not None else -1 for pb in bones]
    catalog_id = catalog_for(take_name, blend_path=bpy.data.filepath)
    # One template with every channel; each asset is a copy (made in C) whose keys are then set.
    template = _pose_template(scene, armature, samples[0])
    names, made = [], []
    try:
        for spec, sample in zip(specs, samples):
            action = template.copy()
            made.append(action)
            action.name = pose_asset_name(take_name, spec.number, spec.frame)
            channelbag = action.layers[0].strips[0].channelbag(action.slots[0])
            values = [v for _, channels in sample.channels.items() for _, vals in channels for v in vals]
            frame = float(spec.frame)
            for fcurve, value in zip(channelbag.fcurves, values):
                fcurve.keyframe_points[0].co = (frame, value)
            _describe_asset(action, spec, take_name=take_name, mode=mode, catalog_id=catalog_id)
            lateral = None
            if lateral_bones and all(b in index for b in lateral_bones):
                lateral = sample.heads_w[index[lateral_bones[0]]] - sample.heads_w[index[lateral_bones[1]]]
            _set_preview(action, stick_figure_rgba(sample.heads_w, sample.tails_w, parents, lateral=lateral),
                         PREVIEW_SIZE_PX)
            names.append(action.name)
    except BaseException:  # nothing half-written stays behind
        for action in made:
            bpy.data.actions.remove(action)
        raise
    finally:
        bpy.data.actions.remove(template)
    return names


def _pose_template(scene, armature, sample: _PoseSample):
    """An Action with one slot for ``armature`` and one CONSTANT key per bone channel (sample order)."""
    action = bpy.data.actions.new("dkp_pose_template")
    _mark_owned(action, scene)
    _, channelbag = _new_channelbag(action, armature.name)
    one = np.zeros(1)
    for bone_name, channels in sample.channels.items():
        group = channelbag.groups.new(bone_name)
        for prop, values in channels:
            path = f'pose.bones["{bpy.utils.escape_identifier(bone_name)}"].{prop}'
            for i in range(len(values)):
                _set_keys(_new_fcurve(channelbag, path, i, group), one, one, interpolation="CONSTANT")
    return action


def _describe_asset(action, spec: KeyPoseSpec, *, take_name: str, mode: str, catalog_id: str) -> None:
    """Frame range, ID properties and asset metadata of one pose asset."""
    start, end = int(spec.segment[0]), int(spec.segment[1])
    action.use_frame_range = True
    action.frame_start = start
    action.frame_end = end
    action[SEGMENT_KEY] = [start, end]
    action[FRAME_KEY] = int(spec.frame)
    action[TAKE_KEY] = take_name
    action.asset_mark()
    data = action.asset_data
    data.description = (
        f"Key pose {spec.number} of take '{take_name}' at frame {spec.frame}; "
        f"segment {start}-{end} (the primitive motion ending in this pose). "
        f"Detected by dance_keypose, mode '{mode}'."
    )
    data.author = "dance_keypose"
    for tag in (TAG, mode, take_name):
        data.tags.new(_fit(tag, MAX_NAME_LEN), skip_if_exists=True)
    data[SEGMENT_KEY] = [start, end]
    data[FRAME_KEY] = int(spec.frame)
    data[OWNED_KEY] = True
    data.catalog_id = catalog_id


# --------------------------------------------------------------------------- analysis curves


def write_analysis_curves(scene, *, frames, curves: Mapping[str, np.ndarray],
                          descriptions: Mapping[str, str] | None = None) -> tuple[str, str]:
    """An Empty ``dkp_analysis`` whose custom properties are animated by the analysis curves.

    Select it and open the Graph Editor to see, next to the markers, the speed of each part
    (``speed_hand_l`` ..., m/s) and the onset component D(t) (``onset_D``, eq. (3), scaled to 0..1).

    Parameters
    ----------
    frames : array-like [shape=(n,)] float scene frames
    curves : mapping name -> np.ndarray [shape=(n,)]
        One F-curve per entry, keyed LINEAR at ``frames``.
    descriptions : mapping name -> str, optional
        Tooltips of the custom properties.

    Returns
    -------
    (object name, action name)
    """
    frames = np.asarray(frames, dtype=float).reshape(-1)
    curves = {name: np.asarray(values, dtype=float).reshape(-1) for name, values in curves.items()}
    for name, values in curves.items():
        if values.size != frames.size:
            raise ValueError(f"curve {name!r} has {values.size} values for {frames.size} frames")
    obj = bpy.data.objects.new(ANALYSIS_NAME, None)
    action = bpy.data.actions.new(ANALYSIS_NAME)
    try:
        _fill_analysis(scene, obj, action, frames, curves, descriptions or {})
    except BaseException:  # nothing half-written stays behind
        bpy.data.objects.remove(obj)
        bpy.data.actions.remove(action)
        raise
    return obj.name, action.name


def _fill_analysis(scene, obj, action, frames, curves, descriptions) -> None:
    obj.empty_display_size = 0.1
    obj.hide_render = True
    _mark_owned(obj, scene)
    _mark_owned(action, scene)
    scene.collection.objects.link(obj)
    for name in curves:
        obj[name] = 0.0
        try:
            obj.id_properties_ui(name).update(description=descriptions.get(name, name))
        except (AttributeError, TypeError):  # pragma: no cover - very old API
            pass
    slot, channelbag = _new_channelbag(action, obj.name)
    group = channelbag.groups.new("Dance analysis")
    for name, values in curves.items():
        _set_keys(_new_fcurve(channelbag, f'["{name}"]', 0, group), frames, values, interpolation="LINEAR")
    obj.animation_data_create()
    obj.animation_data.action = action
    obj.animation_data.action_slot = slot


def analysis_curve_at(scene, object_name: str, name: str, frames) -> np.ndarray | None:
    """Our analysis curve ``name`` (e.g. ``onset_D``) of the object ``object_name`` at scene
    ``frames`` (0 outside its keys), or None when there is no such curve of ours.

    A run that reuses or adjusts the kept beats does not read the audio again: it carries D(t)
    over from the previous run's curve this way.
    """
    obj = bpy.data.objects.get(object_name) if object_name else None
    ad = obj.animation_data if obj is not None and is_owned(obj, scene) else None
    if ad is None or ad.action is None:
        return None
    from bpy_extras.anim_utils import action_get_channelbag_for_slot

    bag = action_get_channelbag_for_slot(ad.action, ad.action_slot)
    fcurve = None if bag is None else bag.fcurves.find(f'["{name}"]')
    if fcurve is None or not len(fcurve.keyframe_points):
        return None
    co = np.empty(2 * len(fcurve.keyframe_points), dtype=np.float32)
    fcurve.keyframe_points.foreach_get("co", co)
    return np.interp(np.asarray(frames, dtype=float), co[0::2], co[1::2], left=0.0, right=0.0)

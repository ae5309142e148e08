"""One pose asset per key pose: an Action with the pose held there, metadata, catalog and preview."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import bpy
import numpy as np

from ...core.params import mode_traits
from .catalogs import ENTRY_KEY, TAKE_KEY, VOCABULARY_KEY, catalog_for, vocabulary_name
from .curves import new_channelbag, new_fcurve, set_keys
from .owned import OWNED_KEY, mark_owned
from .poses import PoseSample, sample_poses
from .preview import PREVIEW_SIZE_PX, set_preview, stick_figure_rgba

SEGMENT_KEY = "dance_keypose_segment"
FRAME_KEY = "dance_keypose_frame"
POSE_FRAME_KEY = "dance_keypose_pose_frame"
LABEL_KEY = "dance_keypose_label"
TAG = "dance_keypose"
#: Blender's ID name limit (bytes, without the 2-letter type code) in 4.5.
MAX_NAME_LEN = 63


@dataclass(frozen=True)
class KeyPoseSpec:
    """One key pose to write.

    Attributes
    ----------
    number : int >= 1
        Its rank in the take (1 = first key pose).
    frame : int
        Scene frame of the key pose (its beat's: its marker and the end of its segment).
    segment : (int, int)
        Inclusive scene-frame range of the primitive motion that ends in this key pose.
    label : str or None
        The label of its segment (``core.labels``): the one it ends, in mode ``moves`` the move
        it starts; None when unknown.
    label_count : int
        How many segments of the take carry ``label``.
    pose_frame : int or None
        Scene frame of the pose held there (``RunResult.key_pose_pose_frames``: the stillest
        instant of the beat's window), where the pose is sampled; None: ``frame``.
    """

    number: int
    frame: int
    segment: tuple[int, int]
    label: str | None = None
    label_count: int = 0
    pose_frame: int | None = None

    @property
    def held_frame(self) -> int:
        """The frame the pose is sampled at: ``pose_frame``, else ``frame``."""
        return int(self.frame if self.pose_frame is None else self.pose_frame)

def fit_bytes(text: str, max_bytes: int) -> str:
    """``text`` cut to at most ``max_bytes`` of UTF-8 (Blender's limits count bytes), whole characters."""
    return text.encode("utf-8")[:max(0, max_bytes)].decode("utf-8", errors="ignore")


def pose_asset_name(take_name: str, number: int, frame: int) -> str:
    """Readable asset name, ``"<take> key 03 @ f120"``, within Blender's name limit (bytes)."""
    tail = f" key {number:02d} @ f{frame}"
    return fit_bytes(take_name, MAX_NAME_LEN - len(tail)) + tail


def write_pose_assets(scene, armature, specs: Sequence[KeyPoseSpec], *, take_name: str, mode: str,
                      lateral_bones: tuple[str, str] | None = None, vocabulary: str | None = None) -> list[str]:
    """One pose asset (an Action marked as an asset) per key pose; return their names.

    Each Action has one slot for ``armature``, one layer and strip, and one constant key per bone
    channel (location, rotation per the bone's rotation mode, scale) at the key pose's frame
    holding the pose Blender shows at its held frame (:attr:`KeyPoseSpec.held_frame`), so
    ``pose.apply_pose_from_action`` at any evaluation time reproduces the pose held. Metadata:
    description (take, beat frame, held frame, segment), tags (``dance_keypose``,
    mode, take), a catalog per take (defined beside the .blend when it is saved, see
    :func:`write_catalogs`) or, with ``vocabulary``, per entry, ``dance_keypose_segment`` (inclusive
    [start, end] frames), ``dance_keypose_frame`` (the beat's) and ``dance_keypose_pose_frame``
    (the held pose's) on the Action and its asset data, the manual
    frame range set to the segment, and a stick-figure preview.

    Parameters
    ----------
    lateral_bones : (left_bone, right_bone) or None
        Bones whose heads give the dancer's left direction for the preview (the hips).
    vocabulary : str or None
        The move vocabulary file the labels were named after (``RunOptions.vocabulary``), or its name:
        each labelled key pose goes in its entry's catalog ``Dance Key Poses/<file stem> moves/<entry>``
        (:func:`vocabulary_entry`), shared by every take of that vocabulary, with ``dance_keypose_vocabulary``
        and ``dance_keypose_entry`` ID properties; one with no label stays in the take's catalog.
    """
    if not specs:
        return []
    samples = sample_poses(scene, armature, [s.held_frame for s in specs])
    bones = list(armature.pose.bones)
    index = {pb.name: i for i, pb in enumerate(bones)}
    parents = [index[pb.parent.name] if pb.parent is not None else -1 for pb in bones]
    vocab = vocabulary_name(vocabulary) if vocabulary else None
    catalog_ids: dict = {}  # entry -> catalog UUID: the catalog file beside the .blend read once per catalog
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
            entry = vocabulary_entry(spec.label, mode) if vocab else None
            if entry not in catalog_ids:
                catalog_ids[entry] = catalog_for(take_name, blend_path=bpy.data.filepath, vocabulary=vocab,
                                                 entry=entry)
            _describe_asset(action, spec, take_name=take_name, mode=mode, vocabulary=vocab, entry=entry,
                            catalog_id=catalog_ids[entry])
            lateral = None
            if lateral_bones and all(b in index for b in lateral_bones):
                lateral = sample.heads_w[index[lateral_bones[0]]] - sample.heads_w[index[lateral_bones[1]]]
            set_preview(action, stick_figure_rgba(sample.heads_w, sample.tails_w, parents, lateral=lateral),
                         PREVIEW_SIZE_PX)
            names.append(action.name)
    except BaseException:  # nothing half-written stays behind
        for action in made:
            bpy.data.actions.remove(action)
        raise
    finally:
        bpy.data.actions.remove(template)
    return names


def _pose_template(scene, armature, sample: PoseSample):
    """An Action with one slot for ``armature`` and one CONSTANT key per bone channel (sample order)."""
    action = bpy.data.actions.new("dkp_pose_template")
    mark_owned(action, scene)
    _, channelbag = new_channelbag(action, armature.name)
    one = np.zeros(1)
    for bone_name, channels in sample.channels.items():
        group = channelbag.groups.new(bone_name)
        for prop, values in channels:
            path = f'pose.bones["{bpy.utils.escape_identifier(bone_name)}"].{prop}'
            for i in range(len(values)):
                set_keys(new_fcurve(channelbag, path, i, group), one, one, interpolation="CONSTANT")
    return action


def label_tag(label: str) -> str:
    """The asset tag of a segment label: ``"move B"``."""
    return f"move {label}"


def _label_text(spec: KeyPoseSpec, mode: str) -> str:
    which = "the move this pose starts" if mode_traits(mode).writes_moves else "the primitive motion ending here"
    times = "once in the take" if spec.label_count <= 1 else f"{spec.label_count} times in the take"
    return f"Move {spec.label} ({which}; {times}). "


def vocabulary_entry(label: str | None, mode: str) -> str | None:
    """The vocabulary entry whose catalog a key pose labelled ``label`` goes in (None: no label).

    A move's label is its entry's name; a compound (``"A+B"``) is the figure next to the key pose: the
    first, which it starts, in mode ``moves``; the last, which it ends, in the stop modes.
    """
    if not label:
        return None
    parts = [p for p in label.split("+") if p] or [label]
    return parts[0] if mode_traits(mode).writes_moves else parts[-1]


def _describe_asset(action, spec: KeyPoseSpec, *, take_name: str, mode: str, catalog_id: str,
                    vocabulary: str | None = None, entry: str | None = None) -> None:
    """Frame range, ID properties and asset metadata of one pose asset."""
    start, end = int(spec.segment[0]), int(spec.segment[1])
    action.use_frame_range = True
    action.frame_start = start
    action.frame_end = end
    action[SEGMENT_KEY] = [start, end]
    action[FRAME_KEY] = int(spec.frame)
    action[POSE_FRAME_KEY] = spec.held_frame
    action[TAKE_KEY] = take_name
    action.asset_mark()
    data = action.asset_data
    data.description = (
        f"Key pose {spec.number} of take '{take_name}': beat frame {spec.frame}, pose held at frame "
        f"{spec.held_frame}; "
        f"segment {start}-{end} (the primitive motion ending in this pose). "
        + (_label_text(spec, mode) if spec.label else "")
        + (f"Entry {entry} of the move vocabulary '{vocabulary}'. " if vocabulary and entry else "")
        + f"Detected by dance_keypose, mode '{mode}'."
    )
    data.author = "dance_keypose"
    for tag in (TAG, mode, take_name, *((label_tag(spec.label),) if spec.label else ())):
        data.tags.new(fit_bytes(tag, MAX_NAME_LEN), skip_if_exists=True)
    data[SEGMENT_KEY] = [start, end]
    data[FRAME_KEY] = int(spec.frame)
    data[POSE_FRAME_KEY] = spec.held_frame
    if spec.label:
        action[LABEL_KEY] = data[LABEL_KEY] = spec.label
    if vocabulary and entry:
        action[VOCABULARY_KEY] = data[VOCABULARY_KEY] = vocabulary
        action[ENTRY_KEY] = data[ENTRY_KEY] = entry
    data[OWNED_KEY] = True
    data.catalog_id = catalog_id

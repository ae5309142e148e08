"""BVH files without Blender: the skeleton, its units, the MOTION section in blocks, and the joints' world
positions as Blender's BVH importer places them.

What Blender's importer (``bpy.ops.import_anim.bvh``, default axes, as :func:`dance_keypose.blender.build.
import_bvh` calls it) gives as the world heads of the pose bones, this module computes from the file alone:

- every length (OFFSET, the position channels) is multiplied by the scale (metres per file unit:
  :func:`detect_bvh_scale`, or given);
- a joint's rotation is the product of its rotation channels in the file's order (``Zrotation Xrotation
  Yrotation`` is ``Rz @ Rx @ Ry``, degrees), its world rotation the product down from the root;
- a joint without position channels sits at its OFFSET in its parent's rotated frame; a joint with
  position channels (the root, or every joint in Bandai Namco's files) sits at those values instead (a
  missing one reads 0): the importer keys ``position - OFFSET`` as the bone's location;
- the file's y-up axes become Blender's z-up ones: ``(x, y, z) -> (x, -z, y)``.

The MOTION section is read in blocks of frames (:func:`iter_motion_blocks`), so memory grows with the
joints asked for (:mod:`.bvh_take`), not with the channels of the whole take; a frame is one line of values, as the
importer reads it. Motion frame 0 is the file's first line of values (scene frame 1 after the import).
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InvalidInputError

#: Typical standing height of a human (metres) that unit detection aims at.
HUMAN_HEIGHT_M = 1.7
#: Candidate BVH units -> metres per unit.
BVH_UNITS_M = {"m": 1.0, "dm": 0.1, "cm": 0.01, "mm": 0.001, "inch": 0.0254, "foot": 0.3048}
#: Longest joint-to-joint path (head to foot, hand to hand) a standard unit may give, metres.
PLAUSIBLE_SPAN_M = (1.0, 2.6)
#: Frames read and evaluated at once (about 1 MB of values per 16 channels).
BLOCK_FRAMES = 8192
#: The channels a BVH may name, and what they are: (kind, axis index).
CHANNELS = {f"{a}{kind}": (kind, i) for i, a in enumerate("XYZ") for kind in ("position", "rotation")}


@dataclass(frozen=True)
class BvhSkeleton:
    """The HIERARCHY and the MOTION header of a BVH file.

    Attributes
    ----------
    names : tuple of str, the joints (end sites excluded) in file order; spaces become ``_`` as in Blender
    parents : tuple of int, each joint's parent index (-1 for a root); parents come first
    offsets : np.ndarray [shape=(n_joints, 3)], file units, y up
    channels : tuple of tuple of str, each joint's channel names in the file's order
    first_value : tuple of int, where each joint's channels start in a frame's values
    n_values : int, values per frame
    span : float, the longest joint-to-joint path (end sites included), file units (:func:`bvh_skeleton_span`)
    n_frames : int or None, the header's ``Frames:``
    frame_time : float or None, the header's ``Frame Time:`` (s)
    """

    names: tuple[str, ...]
    parents: tuple[int, ...]
    offsets: np.ndarray
    channels: tuple[tuple[str, ...], ...]
    first_value: tuple[int, ...]
    n_values: int
    span: float
    n_frames: int | None = None
    frame_time: float | None = None


def _tree_span(parents: list[int], lengths: list[float]) -> float:
    """The longest path through a tree whose node ``j`` hangs ``lengths[j]`` below ``parents[j]``."""
    best_down = [0.0] * len(parents)
    diameter = 0.0
    for j in range(len(parents) - 1, -1, -1):  # children come after parents in file order
        p = parents[j]
        if p >= 0:
            through = best_down[j] + lengths[j]
            diameter = max(diameter, best_down[p] + through)
            best_down[p] = max(best_down[p], through)
    return diameter


def _number(word: str, what: str) -> float:
    try:
        value = float(word)
    except ValueError:
        raise InvalidInputError(f"BVH {what}: {word!r} is not a number") from None
    if not math.isfinite(value):
        raise InvalidInputError(f"BVH {what}: {word!r} is not a finite number; fix the file")
    return value


def parse_hierarchy(lines: Iterable[str], *, where: str = "the BVH text") -> BvhSkeleton:
    """The skeleton of a BVH's HIERARCHY lines (reading stops at ``MOTION``; the header is not read).

    Raises
    ------
    InvalidInputError
        No ROOT/JOINT, a CHANNELS line with an unknown channel or the wrong count, a bad OFFSET.
    """
    nodes: list[tuple[str | None, int]] = []  # (joint name or None for an end site, parent node)
    offsets: list[list[float]] = []
    channels: dict[int, tuple[str, ...]] = {}
    stack: list[int] = []
    pending = False
    for raw in lines:
        words = raw.split()
        if not words:
            continue
        word = words[0].upper()
        if word == "MOTION":
            break
        if word in ("ROOT", "JOINT", "END"):
            name = None if word == "END" else "_".join(words[1:]) or f"joint{len(nodes)}"
            nodes.append((name, stack[-1] if stack else -1))
            offsets.append([0.0, 0.0, 0.0])
            pending = True
        elif word == "{":
            if pending:
                stack.append(len(nodes) - 1)
                pending = False
        elif word == "}":
            if stack:
                stack.pop()
        elif word == "OFFSET" and nodes:
            if len(words) < 4:
                raise InvalidInputError(f"{where}: OFFSET needs 3 values, got {raw.strip()!r}")
            offsets[-1] = [_number(v, f"OFFSET of {nodes[-1][0] or 'an End Site'}") for v in words[1:4]]
        elif word == "CHANNELS" and nodes:
            names = tuple(words[2:])
            bad = [c for c in names if c not in CHANNELS]
            if not words[1].isdigit() or int(words[1]) != len(names) or bad or len(set(names)) != len(names):
                raise InvalidInputError(f"{where}: bad CHANNELS line of {nodes[-1][0]!r}: {raw.strip()!r} (a count, "
                                        f"then that many distinct names of {', '.join(CHANNELS)})")
            channels[len(nodes) - 1] = names
    if not nodes:
        raise InvalidInputError(f"not a BVH file: no ROOT/JOINT found in the HIERARCHY section of {where}")
    lengths = [math.sqrt(sum(v * v for v in off)) for off in offsets]
    span = _tree_span([p for _, p in nodes], lengths)
    joint_of: dict[int, int] = {}
    for node, (name, _) in enumerate(nodes):
        if name is not None:
            joint_of[node] = len(joint_of)
    first, at = [], 0
    for node in joint_of:
        first.append(at)
        at += len(channels.get(node, ()))
    return BvhSkeleton(names=tuple(nodes[n][0] for n in joint_of),
                       parents=tuple(joint_of.get(nodes[n][1], -1) for n in joint_of),
                       offsets=np.array([offsets[n] for n in joint_of], dtype=float).reshape(-1, 3),
                       channels=tuple(channels.get(n, ()) for n in joint_of), first_value=tuple(first),
                       n_values=at, span=span)


def bvh_skeleton_span(text: str) -> float:
    """Longest joint-to-joint path through a BVH hierarchy, in the file's units.

    The path length (sum of bone lengths) between the two farthest joints — head to foot or
    hand to hand — is about a person's height whatever the rest pose (T-pose, bones along
    x, ...). End sites count as joints.

    Parameters
    ----------
    text : str
        BVH file content (only the HIERARCHY part is read).
    """
    return parse_hierarchy(text.split("MOTION", 1)[0].splitlines()).span


def scale_for_span(span: float) -> float:
    """Metres per unit for a skeleton of ``span`` units (:func:`detect_bvh_scale`)."""
    if not span > 0:
        raise InvalidInputError("BVH skeleton has zero size: cannot detect its units; give scale=")
    unit = min(BVH_UNITS_M.values(), key=lambda m: abs(math.log(span * m / HUMAN_HEIGHT_M)))
    low, high = PLAUSIBLE_SPAN_M
    if low <= span * unit <= high:
        return unit
    return HUMAN_HEIGHT_M / span


def detect_bvh_scale(text: str) -> float:
    """Metres per BVH unit that make the skeleton human-sized.

    The standard unit (:data:`BVH_UNITS_M`: m, cm, mm, inches, ...) nearest to a 1.7 m span on a
    log scale, when it gives a plausible span (:data:`PLAUSIBLE_SPAN_M`); otherwise a file in
    some other unit (CMU's cgspeed files use 1/0.45 inch) is scaled to a 1.7 m span exactly.
    """
    return scale_for_span(bvh_skeleton_span(text))


def bvh_motion_header(text: str) -> tuple[int | None, float | None]:
    """``(Frames, Frame Time)`` of a BVH file's MOTION section (None where absent)."""
    motion = text.split("MOTION", 1)[-1] if "MOTION" in text else ""
    frames = re.search(r"Frames:\s*(\d+)", motion)
    frame_time = re.search(r"Frame\s+Time:\s*([-+0-9.eE]+)", motion)
    return (int(frames.group(1)) if frames else None,
            float(frame_time.group(1)) if frame_time else None)


def _hierarchy_lines(f, where: str) -> Iterator[str]:
    """The lines of an open BVH file up to and including ``MOTION``, after checking ``HIERARCHY`` leads."""
    for raw in f:
        if raw.strip():
            if raw.split()[0].upper() != "HIERARCHY":
                raise InvalidInputError(f"{where} is not a BVH file: it must start with HIERARCHY, it starts with "
                                        f"{raw.strip()[:40]!r}")
            break
    else:
        raise InvalidInputError(f"{where} is empty: a BVH file starts with HIERARCHY")
    for raw in f:
        yield raw
        if raw.split()[:1] == ["MOTION"]:
            return
    raise InvalidInputError(f"{where} has no MOTION section: the file is cut short or not a BVH file")


def _motion_header(f, where: str) -> tuple[int, float]:
    """Read ``Frames:`` and ``Frame Time:`` from an open file just after ``MOTION``; check them."""
    values: dict[str, str] = {}
    for raw in f:
        line = raw.strip()
        if not line:
            continue
        key, _, value = line.partition(":")
        key = " ".join(key.split()).lower()
        if key not in ("frames", "frame time"):
            raise InvalidInputError(f"{where}: expected 'Frames:' and 'Frame Time:' after MOTION, got {line[:40]!r}")
        values[key] = value.strip()
        if len(values) == 2:
            break
    if len(values) < 2:
        raise InvalidInputError(f"{where}: the MOTION section lacks 'Frames:' or 'Frame Time:'")
    if not values["frames"].isdigit():
        raise InvalidInputError(f"{where}: 'Frames: {values['frames']}' is not a whole number of frames")
    n_frames = int(values["frames"])
    frame_time = _number(values["frame time"], f"'Frame Time:' of {where}")
    if not frame_time > 0:
        raise InvalidInputError(f"{where}: 'Frame Time: {values['frame time']}' is refused: the time between frames "
                                "must be > 0 s (0.0083333 for 120 fps); fix the file's header")
    if n_frames < 2:
        raise InvalidInputError(f"{where} has {n_frames} frame(s): at least 2 are needed to measure motion")
    return n_frames, frame_time


def open_bvh(path) -> tuple[BvhSkeleton, object]:
    """Open a BVH file: its skeleton (with the MOTION header) and the open text file, at the first frame.

    The caller closes the file.

    Raises
    ------
    InvalidInputError
        Missing file, no HIERARCHY or MOTION, a bad header (``Frame Time`` <= 0, fewer than 2 frames).
    """
    path = Path(path)
    where = repr(str(path))
    if not path.is_file():
        raise InvalidInputError(f"BVH file not found: {where}")
    f = open(path, encoding="utf-8", errors="replace")  # noqa: SIM115  (handed to the caller)
    try:
        skeleton = parse_hierarchy(_hierarchy_lines(f, where), where=where)
        n_frames, frame_time = _motion_header(f, where)
    except BaseException:
        f.close()
        raise
    return dataclasses.replace(skeleton, n_frames=n_frames, frame_time=frame_time), f


def read_bvh_skeleton(path) -> BvhSkeleton:
    """The skeleton and MOTION header of a BVH file (the frames are not read); see :func:`open_bvh`."""
    skeleton, f = open_bvh(path)
    f.close()
    return skeleton


def _parse_block(lines: list[str], n_values: int, first_frame: int, where: str) -> np.ndarray:
    """``(len(lines), n_values)`` float64 values of frame lines, checked (count, numbers, finite)."""
    try:
        block = np.loadtxt(lines, dtype=np.float64, ndmin=2, comments=None)
    except ValueError:
        block = None
    if block is None or block.shape[1] != n_values:
        for i, line in enumerate(lines):
            words = line.split()
            if len(words) != n_values:
                raise InvalidInputError(f"{where}: frame {first_frame + i} has {len(words)} values, the "
                                        f"HIERARCHY's channels need {n_values}; the file is damaged or cut short")
            for w in words:
                _number(w, f"{where}: frame {first_frame + i}")
        raise InvalidInputError(f"{where}: cannot read frames {first_frame}..{first_frame + len(lines) - 1}")
    bad = ~np.isfinite(block)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise InvalidInputError(f"{where}: frame {first_frame + int(row)} holds {block[row, col]} (value "
                                f"{int(col) + 1} of the line): a take must be finite numbers; fix the file")
    return block


def iter_motion_blocks(path, *, block_frames: int = BLOCK_FRAMES) -> Iterator[tuple[int, np.ndarray]]:
    """The MOTION section of a BVH file in blocks: ``(first frame, values [shape=(n, n_values)])``.

    Raises
    ------
    InvalidInputError
        :func:`open_bvh`'s errors; a frame with the wrong number of values, a value that is not a finite
        number, fewer or more frames than the header's ``Frames:``.
    """
    skeleton, f = open_bvh(path)
    where = repr(str(path))
    done = 0
    with f:
        lines: list[str] = []
        for raw in f:
            if not raw.strip():
                continue
            if done + len(lines) >= skeleton.n_frames:
                raise InvalidInputError(f"{where} holds more lines of values than its 'Frames: {skeleton.n_frames}'"
                                        "; fix the header or the file")
            lines.append(raw)
            if len(lines) == block_frames:
                yield done, _parse_block(lines, skeleton.n_values, done, where)
                done, lines = done + len(lines), []
        if lines:
            yield done, _parse_block(lines, skeleton.n_values, done, where)
            done += len(lines)
    if done < skeleton.n_frames:
        raise InvalidInputError(f"{where} ends after {done} frame(s), its header says 'Frames: {skeleton.n_frames}'"
                                ": the file is cut short")

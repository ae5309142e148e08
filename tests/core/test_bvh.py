"""BVH files without Blender (core/bvh.py, core/bvh_take.py): the skeleton, the header, the frames in blocks,
forward kinematics in any channel order, and the refusals. Parity with Blender's importer:
tests/blender/test_bvh_parity.py."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from dance_keypose.blender.bones import map_bone_names
from dance_keypose.core import bvh
from dance_keypose.core.bvh_take import read_bvh_positions
from dance_keypose.core.errors import InvalidInputError
from dance_keypose_synth import make_scenario
from dance_keypose_synth.scene import write_take_files
from tests.conftest import shared_data

#: z-up world of Blender's importer from the file's y-up axes.
TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
#: The OFFSETs of the chain root -> a -> b -> c.
OFFSETS = [(1.0, 2.0, 3.0), (0.0, 10.0, 0.0), (5.0, 0.0, 1.0), (0.0, 0.0, 7.0)]


def _chain_bvh(orders: list[str], *, values: np.ndarray, child_positions: bool = False,
               frame_time: str = "0.01", frames: int | None = None) -> str:
    """A chain root -> a -> b -> c (End Site), one rotation order per joint; ``values`` one frame a row.

    The root has ``Xposition Yposition Zposition`` first; with ``child_positions`` joint ``a`` has position
    channels too (as every joint of Bandai Namco's files)."""
    names = ["root", "a", "b", "c"]
    lines = ["HIERARCHY"]
    for j, (name, order) in enumerate(zip(names, orders)):
        rot = " ".join(f"{axis}rotation" for axis in order)
        pos = "Xposition Yposition Zposition " if j == 0 or (child_positions and j == 1) else ""
        n = len(pos.split()) + len(order)
        lines += [f"{'ROOT' if j == 0 else 'JOINT'} {name}", "{", "OFFSET " + " ".join(f"{v:g}" for v in OFFSETS[j]),
                  f"CHANNELS {n} {pos}{rot}"]
    lines += ["End Site", "{", "OFFSET 0 4 0", "}"] + ["}"] * 4
    lines += ["MOTION", f"Frames: {len(values) if frames is None else frames}", f"Frame Time: {frame_time}"]
    lines += [" ".join(f"{v:.9f}" for v in row) for row in values]
    return "\n".join(lines) + "\n"


def _reference(orders, values, *, child_positions=False):
    """Positions (z up) of root, a, b, c by scipy's intrinsic Euler rotations (independent of core/rotations)."""
    offsets = np.array(OFFSETS)
    out = []
    for row in values:
        r, pos, col = np.eye(3), None, 0
        frame = []
        for j, order in enumerate(orders):
            has_pos = j == 0 or (child_positions and j == 1)
            local = row[col:col + 3] if has_pos else offsets[j]
            col += 3 if has_pos else 0
            rot = Rotation.from_euler(order.upper(), row[col:col + len(order)], degrees=True).as_matrix()
            col += len(order)
            pos = local if pos is None else pos + r @ local
            r = r @ rot
            frame.append(TO_Z_UP @ pos)
        out.append(frame)
    return np.array(out)  # (T, 4, 3)


ORDERS = [["ZXY", "ZXY", "ZXY", "ZXY"], ["XYZ", "YZX", "ZYX", "XZY"], ["YXZ", "ZX", "Y", "XYZ"]]


@pytest.mark.parametrize("orders", ORDERS)
@pytest.mark.parametrize("child_positions", [False, True])
def test_any_channel_order_gives_the_intrinsic_euler_product(tmp_path, orders, child_positions):
    rng = np.random.default_rng(3)
    n_cols = 3 + 3 * child_positions + sum(len(o) for o in orders)
    values = rng.uniform(-170, 170, size=(9, n_cols))
    path = tmp_path / "chain.bvh"
    path.write_text(_chain_bvh(orders, values=values, child_positions=child_positions))
    take = read_bvh_positions(path, {n: n for n in ("root", "a", "b", "c")}, scale=0.5, block_frames=4)
    ref = _reference(orders, values, child_positions=child_positions) * 0.5
    for j, name in enumerate(("root", "a", "b", "c")):
        np.testing.assert_allclose(take.positions[name], ref[:, j], atol=1e-9)
    assert take.fps == pytest.approx(100.0) and take.n_frames == 9


def test_synthetic_take_matches_the_generators_forward_kinematics(tmp_path):
    made = make_scenario("clean", seed=0, fps=60.0, sr=8000, n_beats=8, with_music=False)
    path, _ = write_take_files(made, tmp_path)
    skeleton = bvh.read_bvh_skeleton(path)
    roles = map_bone_names(skeleton.names)
    take = read_bvh_positions(path, roles)  # the units detected: metres
    assert take.scale == 1.0 and take.fps == pytest.approx(60.0) and take.n_frames == made.take.n_frames
    truth = made.take.positions()
    for role, track in truth.items():
        np.testing.assert_allclose(take.positions[role], track, atol=2e-5, err_msg=role)


@pytest.mark.parametrize("block_frames", [1, 5, 64, 100_000])
def test_blocks_of_any_size_read_the_same_frames(tmp_path, block_frames):
    made = make_scenario("clean", seed=1, fps=30.0, sr=8000, n_beats=6, with_music=False)
    path, _ = write_take_files(made, tmp_path)
    whole = np.loadtxt(path.read_text().split("Frame Time:", 1)[1].splitlines()[1:], ndmin=2)
    blocks = list(bvh.iter_motion_blocks(path, block_frames=block_frames))
    assert [s for s, _ in blocks] == list(range(0, whole.shape[0], block_frames))
    np.testing.assert_array_equal(np.concatenate([b for _, b in blocks]), whole)
    roles = map_bone_names(bvh.read_bvh_skeleton(path).names)
    one = read_bvh_positions(path, roles, block_frames=block_frames)
    ref = read_bvh_positions(path, roles, block_frames=1_000_000)
    for role in roles:
        np.testing.assert_array_equal(one.positions[role], ref.positions[role])


def test_text_helpers_agree_with_the_reader(tmp_path):
    made = make_scenario("clean", seed=0, fps=50.0, sr=8000, n_beats=4, with_music=False)
    path, _ = write_take_files(made, tmp_path)
    text = path.read_text()
    skeleton = bvh.read_bvh_skeleton(path)
    assert bvh.bvh_motion_header(text) == (skeleton.n_frames, skeleton.frame_time)
    assert bvh.bvh_skeleton_span(text) == skeleton.span and bvh.detect_bvh_scale(text) == 1.0
    assert skeleton.names[0] == "Hips" and skeleton.parents[0] == -1
    assert skeleton.n_values == sum(len(c) for c in skeleton.channels)


def test_the_real_take_reads_in_centimetres_with_every_joints_position_channels():
    path = shared_data("mocap", "dataset-1_dance-short_normal_001.bvh")
    skeleton = bvh.read_bvh_skeleton(path)
    assert skeleton.n_frames == 1901 and skeleton.frame_time == pytest.approx(1 / 30, rel=1e-5)
    assert all(len(c) == 6 for c in skeleton.channels)
    roles = map_bone_names(skeleton.names)
    take = read_bvh_positions(path, roles)
    assert take.scale == 0.01
    height = take.positions["head"][:, 2] - np.minimum(take.positions["foot_l"][:, 2], take.positions["foot_r"][:, 2])
    assert 1.2 < np.median(height) < 2.0


GOOD_HEAD = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Spine
  {
    OFFSET 0 10 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 10 0
    }
  }
}
MOTION
"""
ROW = "0 90 0 0 0 0 0 0 0"


@pytest.mark.parametrize("text, message", [
    ("ROOT Hips\n{\n}\n", "must start with HIERARCHY"),
    ("", "is empty"),
    (GOOD_HEAD.split("MOTION")[0], "no MOTION section"),
    (GOOD_HEAD + f"Frames: 2\nFrame Time: 0\n{ROW}\n{ROW}\n", "Frame Time: 0' is refused"),
    (GOOD_HEAD + f"Frames: 2\nFrame Time: -0.01\n{ROW}\n{ROW}\n", "must be > 0 s"),
    (GOOD_HEAD + f"Frames: 1\nFrame Time: 0.01\n{ROW}\n", "at least 2"),
    (GOOD_HEAD + f"Frame Time: 0.01\n{ROW}\n{ROW}\n", "expected 'Frames:'"),
    (GOOD_HEAD + f"Frames: 3\nFrame Time: 0.01\n{ROW}\n{ROW}\n", "ends after 2 frame"),
    (GOOD_HEAD + f"Frames: 2\nFrame Time: 0.01\n{ROW}\n{ROW}\n{ROW}\n", "more lines of values"),
    (GOOD_HEAD + f"Frames: 2\nFrame Time: 0.01\n{ROW}\n{ROW} 1\n", "frame 1 has 10 values"),
    (GOOD_HEAD + f"Frames: 2\nFrame Time: 0.01\n{ROW}\n0 90 nan 0 0 0 0 0 0\n", "frame 1 holds nan"),
    (GOOD_HEAD + f"Frames: 2\nFrame Time: 0.01\n0 90 x 0 0 0 0 0 0\n{ROW}\n", "'x' is not a number"),
    (GOOD_HEAD.replace("CHANNELS 3 Zrotation", "CHANNELS 3 Wrotation") + "Frames: 2\nFrame Time: 0.01\n",
     "bad CHANNELS line"),
    ("HIERARCHY\nMOTION\nFrames: 2\nFrame Time: 0.01\n", "no ROOT/JOINT"),
])
def test_bad_files_are_refused_with_what_to_fix(tmp_path, text, message):
    path = tmp_path / "bad.bvh"
    path.write_text(text)
    with pytest.raises(InvalidInputError, match=message.replace("(", r"\(")):
        read_bvh_positions(path, {"waist": "Hips"}, scale=0.01)


def test_missing_file_unknown_joint_and_bad_scale_are_refused(tmp_path):
    with pytest.raises(InvalidInputError, match="BVH file not found"):
        read_bvh_positions(tmp_path / "none.bvh", {"waist": "Hips"})
    path = tmp_path / "ok.bvh"
    path.write_text(GOOD_HEAD + f"Frames: 2\nFrame Time: 0.01\n{ROW}\n{ROW}\n")
    with pytest.raises(InvalidInputError, match="joint 'Head' not found.*Hips, Spine"):
        read_bvh_positions(path, {"head": "Head"})
    for scale in (0.0, -1.0, float("nan")):
        with pytest.raises(InvalidInputError, match="scale must be > 0"):
            read_bvh_positions(path, {"waist": "Hips"}, scale=scale)
    take = read_bvh_positions(path, {"top": "Spine"}, scale=0.01)  # root at y = 90 cm, spine 10 cm above it
    np.testing.assert_allclose(take.positions["top"], [[0.0, 0.0, 1.0]] * 2, atol=1e-12)

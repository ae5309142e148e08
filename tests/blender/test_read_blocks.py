"""The fast path reads a long take in blocks of frames (issue 22: memory bounded by the block): the heads
are the same whatever the block size, and agree with the exact path."""

from __future__ import annotations

import numpy as np

from dance_keypose.blender import bones, build, read
from dance_keypose.blender.read import fk
from tests.conftest import shared_data

from .test_read import AGREE_M, REAL_BVH, _max_diff


def test_blocks_of_frames_give_the_whole_takes_positions(fresh_blend, monkeypatch):
    rig = build.import_bvh(shared_data(*REAL_BVH))
    mapping = bones.map_bones(rig)
    whole = read.read_take(fresh_blend, rig, mapping, frame_range=(1, 400))
    monkeypatch.setattr(fk, "BLOCK_FRAMES", 37)  # 11 blocks, the last one short
    blocks = read.read_take(fresh_blend, rig, mapping, frame_range=(1, 400))
    for role in whole.positions:
        np.testing.assert_array_equal(blocks.positions[role], whole.positions[role])
    exact = read.read_take(fresh_blend, rig, mapping, frame_range=(1, 400), method="exact")
    assert _max_diff(blocks, exact) < AGREE_M

"""A figure danced mirrored is the same figure (LabelParams.mirror, core/segment_features.py)."""

from dataclasses import replace

import numpy as np

from dance_keypose.core.labels import segment_distances
from dance_keypose.core.move_params import LabelParams
from dance_keypose_synth.ballroom import make_ballroom_scenario


def test_mirrored_instances_of_a_figure_are_as_near_as_plain_ones():
    sc = make_ballroom_scenario("ballroom_mirror", seed=0, fps=30.0)
    plan, fps = sc.plan, sc.take.fps
    idx = np.rint(plan.boundary_times_s * fps).astype(int)
    segs = [(int(a), int(b) - 1) for a, b in zip(idx[:-1], idx[1:])]
    kw = dict(fps=fps, segments=segs, beat_times_s=plan.beat_times_s)
    with_mirror = segment_distances(sc.take.positions(), **kw)
    without = segment_distances(sc.take.positions(), **kw, params=replace(LabelParams(), mirror=False))
    same = [
        (i, j) for i in range(len(segs)) for j in range(i + 1, len(segs)) if plan.move_order[i] == plan.move_order[j]
    ]
    crossed = [(i, j) for i, j in same if plan.mirrored[i] != plan.mirrored[j]]
    plain = [(i, j) for i, j in same if plan.mirrored[i] == plan.mirrored[j]]
    assert crossed and plain
    # without the mirror a mirrored instance is far; with it, nearer than any instance of another figure
    other = min(with_mirror[i, j] for i in range(len(segs)) for j in range(i + 1, len(segs))
                if plan.move_order[i] != plan.move_order[j])
    assert all(with_mirror[i, j] < without[i, j] for i, j in crossed)
    assert max(with_mirror[i, j] for i, j in crossed) < other

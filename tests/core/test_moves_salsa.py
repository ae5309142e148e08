"""The moves mode and the labels on the real salsa take with human move annotations (skips without ../shared).

Figures of ``tools/eval_moves.py --only salsa`` (human beats, and their downbeats as the meter): the
boundaries beat chance by far; with the meter the same-move pairs reach the recall target (>= 0.5)
and the precision target (>= 0.3; README, issue 10)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import shared_data

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def salsa():
    folder = shared_data("dance", "salsa_3dlife_bertrand_c3_t1")
    pytest.importorskip("mir_eval")
    spec = importlib.util.spec_from_file_location("eval_moves", ROOT / "tools" / "eval_moves.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("eval_moves", mod)
    spec.loader.exec_module(mod)
    return mod, mod.load_salsa(folder)


def test_salsa_with_the_human_meter(salsa):
    mod, take = salsa
    r = mod.run_take(take["positions"], take["fps"], take["beats"], take["beat_in_bar"], take["bounds_s"],
                     take["labels"], np.random.default_rng(0))
    assert r["label_units"] == "bars"
    assert r["f_beat"] >= 0.6 and r["f_beat"] >= 1.5 * r["chance_f_beat"]
    assert r["pair_recall"] >= 0.5
    # random labels: about 0.03; 0.41 measured without the mirror, 0.32 with it (LabelParams.mirror: a figure
    # danced left-right swapped is the same figure, and some of this dancer's different moves are mirror-alike)
    assert r["pair_precision"] >= 0.3
    # the first forward basic step (its bar's end after our boundary) is named as the other three
    assert r["our_labels"][0] == r["our_labels"][2] == r["our_labels"][6] == r["our_labels"][10]


def test_salsa_without_the_meter(salsa):
    """The salsa's novelty keeps no bar phase (motion confidence 0): segment units, few boundaries."""
    mod, take = salsa
    r = mod.run_take(take["positions"], take["fps"], take["beats"], None, take["bounds_s"], take["labels"],
                     np.random.default_rng(0))
    assert r["label_units"] == "segments"
    assert r["f_beat"] > r["chance_f_beat"]

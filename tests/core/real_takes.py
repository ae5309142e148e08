"""The Dance-with-Melody takes as ``tools/eval_real.py`` loads them, for the tests on real motion capture."""

from __future__ import annotations

import importlib.util

from tests.conftest import ROOT, shared_data

#: Least key poses per minute (``paper``, defaults) on the Dance-with-Melody takes: issue 9's 6 (its
#: target 6-90 per minute), but 4.5 on the waltz, measured 4.9 since a dip of the CM at a walking step
#: is no stop (issue 20; 7.3 before; tests/core/test_keyposes_rest.py); the cha-cha 7.1 (8.3 before).
REAL_RATE_MIN = {"DANCE_C_8": 6.0, "DANCE_W_14": 4.5}


def eval_real():
    """``tools/eval_real.py`` as a module (it loads the takes and measures the stillness)."""
    spec = importlib.util.spec_from_file_location("eval_real", ROOT / "tools" / "eval_real.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    return tool


def real_take(take: str):
    """``(tool, positions, n_frames, beat_times_s)`` of the take ``take`` (``../shared/data/dance/<take>``, its
    music's beats over the motion segment); skips the test when the take is absent."""
    folder = shared_data("dance", take)
    tool = eval_real()
    pos, offset_s, n = tool.load_take(folder)
    beats, _ = tool.beats_for(folder, offset_s, n / tool.MOTION_FPS)
    return tool, pos, n, beats

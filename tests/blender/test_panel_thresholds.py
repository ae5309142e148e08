"""Issue 9: after a run the Thresholds panel shows the thresholds actually used, per part, in m/s and m.

The panel reads them from the stored last result (``Scene.dance_keypose.report_json``, the report's
``params.thresholds``); drawn with the recording layout of ``test_operators`` (real bpy properties,
operators and panels are checked there).
"""

from __future__ import annotations

import json
from types import SimpleNamespace

import pytest

from tests.blender.test_operators import RecordingLayout, registered, run_op  # noqa: F401 (fixture)

bpy = pytest.importorskip("bpy")


def _thresholds_panel_labels(context) -> list[str]:
    from dance_keypose import panels

    cls = next(c for c in panels.CLASSES if c.__name__ == "DANCE_PT_DS_thresholds")
    calls = []
    cls.draw(SimpleNamespace(layout=RecordingLayout(calls)), context)
    return [text for kind, text in calls if kind == "label"]


@pytest.mark.parametrize("source", ["take", "absolute"])
def test_the_thresholds_panel_shows_what_the_last_run_used(source, registered, synth_dancer_scene):
    ss = synth_dancer_scene
    s = ss.scene.dance_keypose
    context = SimpleNamespace(scene=ss.scene, active_object=ss.armature)
    assert not [t for t in _thresholds_panel_labels(context) if t.startswith("Used")]  # no run yet
    s.thresholds = source
    assert run_op(bpy.ops.dance_keypose.detect_key_poses, ss.armature) == {"FINISHED"}
    used = json.loads(s.report_json)["params"]["thresholds"]
    labels = _thresholds_panel_labels(context)
    shown = {"take": "From the Take", "absolute": "Absolute"}[source]  # the Thresholds item's label
    assert f"Used ({shown}): Min-Max Speed" in labels
    for part, name in (("hand_l", "Left Hand"), ("hand_r", "Right Hand"), ("foot_l", "Left Foot"),
                       ("foot_r", "Right Foot"), ("cm", "Centre of Mass")):
        lo, hi = used[f"min_speed_mps/{part}"], used[f"max_speed_mps/{part}"]
        assert f"{name}: {lo:.2f}-{hi:.2f} m/s" in labels
        if source == "absolute":  # the paper's m/s for every part, as set in the panel
            assert (lo, hi) == pytest.approx((s.min_speed_mps, s.max_speed_mps))
    assert f"Foot Travel: {used['foot_length_m']:.3f} m" in labels  # named as its setting, Foot Travel (m)
    if source == "take":  # from this take's speed peaks: per part, not the absolute settings
        assert "peak_mps/hand_l" in used and used["min_speed_mps/hand_l"] != pytest.approx(s.min_speed_mps)
    else:
        assert used["foot_length_m"] == pytest.approx(s.foot_length_m)
    run_op(bpy.ops.dance_keypose.clear_results, ss.armature)
    assert not [t for t in _thresholds_panel_labels(context) if t.startswith("Used")]  # cleared with the results

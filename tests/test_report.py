"""The JSON report of a RunResult, the TakeClock's one rounding rule, and --truth scoring (no Blender)."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from dance_keypose.core.labels import LabelledSegment, SegmentLabels, schema2_segments
from dance_keypose.core.params import KeyPoseParams
from dance_keypose.report import MATCH_TOLERANCE_BEATS, SCHEMA, accuracy, report_dict
from dance_keypose.run_options import RunOptions
from dance_keypose.run_result import Beats, RunResult, TakeClock, Written

FPS = 60.0


def test_clock_rounds_halves_up_and_converts_both_ways():
    clock = TakeClock(fps=FPS, frame0=11, n_frames=100)
    assert TakeClock.nearest([12.5, 12.49, -0.5, 3.0]).tolist() == [13, 12, 0, 3]
    assert clock.seconds([11, 71]).tolist() == [0.0, 1.0]
    assert clock.frames([0.0, 0.5]).tolist() == [11.0, 41.0]
    assert clock.frame_of([0, 99]).tolist() == [11, 110] and clock.last_frame == 110
    # a half frame taken to seconds and back (fps 59.999988, as a BVH import sets) still rounds up
    odd = TakeClock(fps=59.999988, frame0=2, n_frames=500)
    half = 2 + np.arange(100) + 0.5
    assert TakeClock.nearest(odd.frames(odd.seconds(half))).tolist() == TakeClock.nearest(half).tolist()


def _keyposes(times_s, n_frames):
    """A KeyPoseResult-shaped stand-in (report_dict reads only these attributes); its indices are the core's,
    by the one rounding rule (core/timebase.py)."""
    from dance_keypose.core.timebase import frame_index

    return SimpleNamespace(key_pose_times_s=np.asarray(times_s, float), thresholds={"min_speed_mps": 0.25},
                           key_pose_indices=frame_index(times_s, fps=FPS, n_frames=n_frames),
                           cm_method="de Leva", beats=(), segments=None, n_frames=n_frames)


def _result(*, key_s=(), beat_frames=(), n_frames=120, written=True, mode="paper", labels=None) -> RunResult:
    clock = TakeClock(fps=FPS, frame0=1, n_frames=n_frames)
    beats = Beats(frames=np.asarray(beat_frames, float), audio_s=None, strength=None, tempo_bpm=120.0,
                  source="markers", key="k")
    take = SimpleNamespace(method="fast", reason="plain rig")
    k = len(key_s)
    out = Written(beat_markers=tuple((f"dkp_beat_{i + 1:03d}", int(np.floor(f + 0.5)))
                                     for i, f in enumerate(beat_frames)),
                  key_markers=tuple((f"dkp_key_{i + 1:03d}", 0) for i in range(k)),
                  assets=tuple(f"take key {i + 1:02d}" for i in range(k))) if written else None
    return RunResult(scene="S", options=RunOptions(armature="Dancer", keypose=KeyPoseParams(mode=mode)), clock=clock,
                     beats=beats, armature="Dancer", bones={"waist": "Hips"}, take=take,
                     keyposes=_keyposes(key_s, n_frames), written=out, warnings=("w",), labels=labels)


def test_report_of_a_run_is_the_documented_json():
    # key poses at 0.5 s and 1.0083 s (frame 61.5 -> 62, halves up as the markers)
    r = report_dict(_result(key_s=[0.5, 60.5 / FPS], beat_frames=[31.0, 61.5, 91.0]))
    assert list(r) == ["schema", "scene", "armature", "fps", "mode", "params", "bones", "tempo_bpm", "meter",
                       "meter_confidence", "beat_check", "beats_reused", "beats", "key_poses", "segments",
                       "label_counts", "warnings"]
    assert (r["schema"], r["scene"], r["armature"], r["fps"], r["tempo_bpm"]) == (2, "S", "Dancer", FPS, 120.0)
    assert SCHEMA == 2
    assert r["key_poses"] == [{"frame": 31, "segment": [1, 31], "asset": "take key 01", "label": None,
                               "pose_frame": 31, "pose_s": 0.5},
                              {"frame": 62, "segment": [32, 62], "asset": "take key 02", "label": None,
                               "pose_frame": 62, "pose_s": 60.5 / FPS}]
    assert [s["frames"] for s in r["segments"]] == [[1, 31], [32, 62], [63, 120]]
    assert all(s["label"] is None and s["similar_to"] is None for s in r["segments"]) and r["label_counts"] == {}
    assert [b["frame"] for b in r["beats"]] == [31.0, 61.5, 91.0]
    assert [b["marker"] for b in r["beats"]] == ["dkp_beat_001", "dkp_beat_002", "dkp_beat_003"]
    assert r["params"]["take_frames"] == [1, 120] and r["params"]["read_method"] == "fast"
    assert r["params"]["thresholds"] == {"min_speed_mps": 0.25} and r["params"]["cm_method"] == "de Leva"
    assert r["warnings"] == ["w"]
    json.dumps(r, allow_nan=False)


def test_a_run_that_wrote_nothing_reports_the_whole_take_as_one_segment():
    r = report_dict(_result(key_s=[], beat_frames=[], written=False))
    assert r["key_poses"] == [] and r["beats"] == [] and [s["frames"] for s in r["segments"]] == [[1, 120]]


def test_accuracy_scores_the_markers_frames_with_a_quarter_beat():
    result = _result(key_s=[0.5, 60.5 / FPS], beat_frames=[31.0, 61.0, 91.0])
    # truth on the key poses' frames (31 and 62): half a frame from the core's 1.0083 s, 0 from the frames
    true_s = result.clock.seconds([31, 62])
    acc = accuracy(result, true_s, tolerance_s=1e-9)
    assert (acc["correct"], acc["undetected"], acc["mis_detected"]) == (2, 0, 0)
    acc = accuracy(result, [0.5 + 0.2])  # 0.2 s late, beyond a quarter of the 0.5 s beat
    assert acc["tolerance_s"] == pytest.approx(MATCH_TOLERANCE_BEATS * 30 / FPS)
    assert (acc["correct"], acc["undetected"], acc["mis_detected"], acc["n_true"]) == (0, 1, 2, 1)


def _labels(names, frames):
    """SegmentLabels over sample-index ranges ``frames`` labelled ``names`` (nearest: the next one)."""
    segs = tuple(
        LabelledSegment(tuple(f), n, (i + 1) % len(names), 0.5 + i) for i, (n, f) in enumerate(zip(names, frames))
    )
    counts = {n: names.count(n) for n in dict.fromkeys(names)}
    return SegmentLabels(segs, counts, 1.0, np.zeros((len(names), len(names))))


@pytest.mark.parametrize("mode, key_labels", [("paper", ["A", "B"]), ("moves", ["B", "A"])])
def test_schema2_labels_segments_and_key_poses(mode, key_labels):
    """Segments carry their labels on scene frames; a key pose carries the segment it ends (stop modes)
    or the move it starts (moves); the counts; the moves' reason per beat."""
    labels = _labels(["A", "B", "A"], [(0, 30), (31, 61), (62, 119)])
    result = _result(key_s=[0.5, 60.5 / FPS], beat_frames=[31.0, 61.5, 91.0], mode=mode, labels=labels)
    result = RunResult(**{**result.__dict__, "keyposes": SimpleNamespace(
        **{**result.keyposes.__dict__, "beats": tuple(SimpleNamespace(key_pose=i < 2, stopped=(), reason=f"novelty {i}")
                                                     for i in range(3))})})
    r = report_dict(result)
    assert r["segments"] == [{"frames": [1, 31], "label": "A", "similar_to": 1, "distance": 0.5},
                             {"frames": [32, 62], "label": "B", "similar_to": 2, "distance": 1.5},
                             {"frames": [63, 120], "label": "A", "similar_to": 0, "distance": 2.5}]
    assert r["label_counts"] == {"A": 2, "B": 1}
    assert [k["label"] for k in r["key_poses"]] == key_labels
    assert [b.get("reason") for b in r["beats"]] == (["novelty 0", "novelty 1", "novelty 2"] if mode == "moves"
                                                     else [None] * 3)
    assert schema2_segments(r["segments"]) == r["segments"]  # a schema-2 reader reads it back
    json.dumps(r, allow_nan=False)


def test_a_compound_segment_reports_its_parts_on_scene_frames():
    labels = _labels(["A", "A+B"], [(0, 30), (31, 119)])
    compound = LabelledSegment((31, 119), "A+B", 0, 1.5, (((31, 61), "A"), ((62, 119), "B")))
    labels = SegmentLabels((labels.segments[0], compound), {"A": 1, "A+B": 1}, 1.0, np.zeros((2, 2)))
    r = report_dict(_result(key_s=[0.5], beat_frames=[31.0], labels=labels))
    assert "parts" not in r["segments"][0]
    assert r["segments"][1] == {"frames": [32, 120], "label": "A+B", "similar_to": 0, "distance": 1.5,
                                "parts": [{"frames": [32, 62], "label": "A"}, {"frames": [63, 120], "label": "B"}]}
    assert schema2_segments(r["segments"]) == r["segments"]  # a schema-2 reader keeps the parts
    json.dumps(r, allow_nan=False)


def test_labels_of_other_segments_are_not_reported_as_these():
    """Labels made for other segments (a stale result) are not attached to these."""
    r = report_dict(
        _result(key_s=[0.5], beat_frames=[31.0], labels=_labels(["A", "B", "A"], [(0, 9), (10, 19), (20, 119)]))
    )
    assert [s["label"] for s in r["segments"]] == [None, None]


def test_the_meter_is_used_only_when_known_for_these_beats():
    result = _result(beat_frames=[31.0, 61.0, 91.0])
    assert result.beat_in_bar() is None
    with_meter = RunResult(**{**result.__dict__, "beats": Beats(**{**result.beats.__dict__, "meter": 3,
                                                                     "beat_in_bar": np.array([1, 2, 3])})})
    assert with_meter.beat_in_bar().tolist() == [1, 2, 3]
    assert Beats.from_json(with_meter.beats.to_json()).beat_in_bar.tolist() == [1, 2, 3]
    unknown = RunResult(**{**result.__dict__, "beats": Beats(**{**result.beats.__dict__, "meter": 3,
                                                                  "beat_in_bar": np.array([0, 1, 2])})})
    no_meter = RunResult(**{**result.__dict__, "beats": Beats(**{**result.beats.__dict__,
                                                                   "beat_in_bar": np.array([1, 2, 3])})})
    other = RunResult(**{**result.__dict__, "beats": Beats(**{**result.beats.__dict__, "meter": 2,
                                                                "beat_in_bar": np.array([1, 2])})})
    # a count unknown (a pick-up), no meter, counts of other beats: the beats alone
    assert unknown.beat_in_bar() is None and no_meter.beat_in_bar() is None and other.beat_in_bar() is None

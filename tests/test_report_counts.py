"""Bars and counts without Blender (issue 11): the beat markers' names, the report's bar/beat_in_bar/meter
rows, the counts kept through the scene's JSON, and the beats dropped outside a frame range."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dance_keypose.blender.write.beat_markers import bars_per_phrase, beat_marker_names
from dance_keypose.core.meter import counts_from_downbeat
from dance_keypose.report import report_dict
from dance_keypose.run_options import RunOptions
from dance_keypose.run_result import Beats, RunResult, TakeClock, Written

#: 10 beats in 4/4 with a pick-up of two beats (counts 3, 4, then bar 1).
COUNTS = counts_from_downbeat(10, 4, 2)


@pytest.mark.parametrize("style, meter, want", [
    ("count", 4, ["dkp 0.3", "dkp 0.4", "dkp 1.1 [1]", "dkp 1.2", "dkp 1.3", "dkp 1.4", "dkp 2.1", "dkp 2.2",
                  "dkp 2.3", "dkp 2.4"]),
    ("downbeats", 4, ["", "", "dkp 1.1 [1]", "", "", "", "dkp 2.1", "", "", ""]),
    ("plain", 4, [f"dkp_beat_{i:03d}" for i in range(1, 11)]),
    ("count", None, [f"dkp_beat_{i:03d}" for i in range(1, 11)]),  # meter unknown: the plain names
])
def test_beat_marker_names(style, meter, want):
    bars = np.cumsum(COUNTS == 1)
    assert beat_marker_names(10, counts=COUNTS, bars=bars, meter=meter, style=style) == want


def test_phrases_are_eight_counts():
    assert [bars_per_phrase(m) for m in (2, 3, 4, 6, 8, 12)] == [4, 2, 2, 1, 1, 1]
    counts = counts_from_downbeat(24, 4, 0)
    names = beat_marker_names(24, counts=counts, bars=np.cumsum(counts == 1), meter=4)
    assert [n for n in names if "[" in n] == ["dkp 1.1 [1]", "dkp 3.1 [2]", "dkp 5.1 [3]"]
    # a beat whose count is unknown in a known meter keeps its plain name
    assert beat_marker_names(2, counts=[1, 0], bars=[1, 1], meter=4) == ["dkp 1.1 [1]", "dkp_beat_002"]


def _beats(**kw) -> Beats:
    return Beats(frames=np.arange(10.0) * 30 + 1, audio_s=None, strength=None, tempo_bpm=120.0, source="file",
                 key="k", **kw)


def _report(beats: Beats) -> dict:
    clock = TakeClock(fps=60.0, frame0=1, n_frames=300)
    names = beat_marker_names(10, counts=beats.counts(), bars=beats.bars(), meter=beats.meter)
    written = Written(beat_markers=tuple(zip(names, TakeClock.nearest(beats.frames).tolist())))
    return report_dict(RunResult(scene="S", options=RunOptions(), clock=clock, beats=beats, written=written))


def test_report_rows_carry_bar_and_count():
    r = _report(_beats(beat_in_bar=COUNTS, meter=4, meter_confidence=0.8))
    assert (r["meter"], r["meter_confidence"], r["beat_check"]) == (4, 0.8, None)
    assert [b["beat_in_bar"] for b in r["beats"]] == COUNTS.tolist()
    assert [b["bar"] for b in r["beats"]] == [0, 0, 1, 1, 1, 1, 2, 2, 2, 2]
    assert r["beats"][2]["marker"] == "dkp 1.1 [1]"
    assert r["params"]["beat_names"] == "count" and r["params"]["beat_check"] == "motion"
    json.dumps(r, allow_nan=False)


def test_unknown_meter_reports_null_bars_and_zero_counts():
    r = _report(_beats())
    assert r["meter"] is None
    assert {b["bar"] for b in r["beats"]} == {None} and {b["beat_in_bar"] for b in r["beats"]} == {0}


def test_counts_survive_the_scenes_json_and_bars_keep_their_numbers():
    beats = _beats(beat_in_bar=COUNTS, meter=4, meter_confidence=0.8, bar=np.cumsum(COUNTS == 1) + 11,
                   check={"method": "motion", "verdict": "agree"})
    back = Beats.from_json(beats.to_json())
    assert back.counts().tolist() == COUNTS.tolist() and back.meter == 4 and back.meter_confidence == 0.8
    assert back.bars().tolist() == (np.cumsum(COUNTS == 1) + 11).tolist()
    assert back.check == {"method": "motion", "verdict": "agree"}
    # a JSON of an older version (no counts) reads as unknown counts
    old = json.loads(beats.to_json())
    for k in ("beat_in_bar", "meter", "meter_confidence", "bar", "check"):
        del old[k]
    older = Beats.from_json(json.dumps(old))
    assert older.meter is None and older.counts().tolist() == [0] * 10 and older.bars().tolist() == [0] * 10

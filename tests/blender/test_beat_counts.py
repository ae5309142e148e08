"""Bars and counts in Blender (issue 11): beat markers named by the count (``dkp 12.1``), downbeats-only
names, old ``dkp_beat_###`` markers replaced, counts from a beats file, a forced meter, Downbeat Here
(one undo step), and beats outside a frame range neither written nor reported."""

from __future__ import annotations

import dataclasses

import bpy
import numpy as np
import pytest

from dance_keypose.core.params import BeatParams
from dance_keypose.report import report_dict
from dance_keypose.run_options import RunOptions

from .test_operators import registered, run_op, ui_context  # noqa: F401  (fixture)

#: The synthetic folk music: 4 beats per bar, its first beat a downbeat (dance_keypose_synth.music).
SCENE = {"name": "clean", "seed": 0, "fps": 60.0, "sr": 16000, "n_beats": 24}
#: A beat is the true beat within ±70 ms.
BEAT_TOLERANCE_S = 0.07


def _true_index(ss, report) -> np.ndarray:
    """The index of the true beat each reported beat is (asserting it is within ±70 ms)."""
    got_s = (np.array([b["frame"] for b in report["beats"]]) - ss.scene.frame_start) / report["fps"]
    truth = np.asarray(ss.scenario.beat_times_s)
    idx = np.argmin(np.abs(got_s[:, None] - truth[None, :]), axis=1)
    assert np.all(np.abs(got_s - truth[idx]) <= BEAT_TOLERANCE_S)
    return idx


def _markers(scene) -> dict:
    return {(m.name, m.frame) for m in scene.timeline_markers}


@pytest.mark.parametrize("synth_dancer_scene", [SCENE], indirect=True)
def test_beat_markers_read_the_count(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    from dance_keypose.blender import run

    report = report_dict(run.detect_key_poses_in_scene(ss.scene, RunOptions(armature=ss.armature.name)))
    assert report["meter"] == 4 and report["meter_confidence"] >= 0.5
    i = _true_index(ss, report)
    assert [b["beat_in_bar"] for b in report["beats"]] == (i % 4 + 1).tolist()
    assert [b["bar"] for b in report["beats"]] == (i // 4 + 1).tolist()
    want = [f"dkp {k // 4 + 1}.{k % 4 + 1}" + (f" [{k // 8 + 1}]" if k % 8 == 0 else "") for k in i]
    assert [b["marker"] for b in report["beats"]] == want  # "dkp 1.1 [1]", "dkp 1.2", ..., "dkp 3.1 [2]"
    markers = _markers(ss.scene)
    assert all((b["marker"], int(np.floor(b["frame"] + 0.5))) in markers for b in report["beats"])


@pytest.mark.parametrize("synth_dancer_scene", [SCENE], indirect=True)
def test_old_plain_markers_are_replaced_and_clear_removes_counts(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    scene = ss.scene
    from dance_keypose.blender import run

    user = scene.timeline_markers.new("dkp 1.1", frame=3)  # the user's, despite the name
    base = RunOptions(armature=ss.armature.name)
    old = report_dict(run.detect_key_poses_in_scene(scene, dataclasses.replace(base, beat_names="plain")))
    assert {b["marker"] for b in old["beats"]} == {f"dkp_beat_{n:03d}" for n in range(1, len(old["beats"]) + 1)}
    new = report_dict(run.detect_key_poses_in_scene(scene, base))  # a newer version's re-run
    assert not [m for m in scene.timeline_markers if m.name.startswith("dkp_beat_")]
    assert {b["marker"] for b in new["beats"]} <= {m.name for m in scene.timeline_markers}
    assert len(new["beats"]) == len(old["beats"])
    with ui_context(ss.armature):
        assert bpy.ops.dance_keypose.clear_results() == {"FINISHED"}
    assert [(m.name, m.frame) for m in scene.timeline_markers] == [("dkp 1.1", 3)] and user.name == "dkp 1.1"


@pytest.mark.parametrize("synth_dancer_scene", [SCENE], indirect=True)
def test_downbeats_only_names_the_downbeats_and_keeps_the_others_ours(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    scene = ss.scene
    from dance_keypose.blender import run

    opts = RunOptions(armature=ss.armature.name, beat_names="downbeats")
    report = report_dict(run.detect_key_poses_in_scene(scene, opts))
    counts = np.array([b["beat_in_bar"] for b in report["beats"]])
    names = [b["marker"] for b in report["beats"]]
    assert all(n.startswith("dkp ") and n.split()[1].endswith(".1") for n, c in zip(names, counts) if c == 1)
    assert all(n == "" for n, c in zip(names, counts) if c != 1) and np.count_nonzero(counts != 1) > 10
    unnamed = [int(np.floor(b["frame"] + 0.5)) for b in report["beats"] if b["marker"] == ""]
    assert 2 not in unnamed
    scene.timeline_markers.new("", frame=2)  # the user's own unnamed markers: one elsewhere,
    scene.timeline_markers.new("", frame=unnamed[0])  # one on the frame of one of ours
    from dance_keypose.blender.run.beats import get_beats

    # our unnamed markers never count as the user's beats (the one on our frame is taken for ours)
    beats = get_beats(scene, dataclasses.replace(opts, beat_source="markers", beat_marker_glob="*"))
    assert beats.frames.tolist() == [2.0]
    run.clear_results(scene)  # removes ours, one per listed (name, frame): the user's two stay
    assert sorted((m.name, m.frame) for m in scene.timeline_markers) == [("", 2), ("", unnamed[0])]


@pytest.mark.parametrize("synth_dancer_scene", [SCENE], indirect=True)
def test_a_beats_files_positions_become_the_counts(registered, synth_dancer_scene, tmp_path):
    """The beat/downbeat TSV of the neural trackers (``time position``): its positions are the counts, its
    largest position the meter; a times-only file has none (plain names) unless a meter is forced."""
    ss = synth_dancer_scene
    from dance_keypose.blender import run

    truth = np.asarray(ss.scenario.beat_times_s)
    positions = (np.arange(truth.size) - 1) % 3 + 1  # in 3, the second beat a downbeat: 3, 1, 2, 3, 1, ...
    tsv = tmp_path / "beats.tsv"
    tsv.write_text("".join(f"{t:.4f}\t{p}\n" for t, p in zip(truth, positions)))
    opts = RunOptions(armature=ss.armature.name, beat_source="file", beat_file=str(tsv), beat_check="none")
    report = report_dict(run.detect_key_poses_in_scene(ss.scene, opts))
    assert report["meter"] == 3 and report["meter_confidence"] == 1.0
    assert [b["beat_in_bar"] for b in report["beats"]] == positions.tolist()
    assert [b["marker"] for b in report["beats"][:5]] == ["dkp 0.3", "dkp 1.1 [1]", "dkp 1.2", "dkp 1.3", "dkp 2.1"]
    times = tmp_path / "times.txt"
    times.write_text("".join(f"{t:.4f}\n" for t in truth))
    plain = report_dict(run.detect_key_poses_in_scene(ss.scene, dataclasses.replace(opts, beat_file=str(times))))
    assert plain["meter"] is None and {b["beat_in_bar"] for b in plain["beats"]} == {0}
    assert plain["beats"][0]["marker"] == "dkp_beat_001"
    forced = run.detect_key_poses_in_scene(ss.scene, dataclasses.replace(opts, beat_file=str(times),
                                                                         beat=BeatParams(meter=2)))
    rows = report_dict(forced)["beats"]
    assert [r["marker"] for r in rows[:3]] == ["dkp 1.1 [1]", "dkp 1.2", "dkp 2.1"]
    assert any("counted in 2 from the first beat" in w for w in forced.warnings)


@pytest.mark.parametrize("synth_dancer_scene", [SCENE], indirect=True)
def test_a_forced_meter_reaches_the_counts_and_names(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    from dance_keypose.blender import run

    report = report_dict(run.detect_key_poses_in_scene(ss.scene, RunOptions(armature=ss.armature.name,
                                                                            beat=BeatParams(meter=3))))
    assert report["meter"] == 3 and {b["beat_in_bar"] for b in report["beats"]} == {1, 2, 3}
    assert all(b["marker"].split()[1].split(".")[1] == str(b["beat_in_bar"]) for b in report["beats"])


@pytest.mark.parametrize("synth_dancer_scene", [SCENE], indirect=True)
def test_downbeat_here_renumbers_the_counts_in_one_undo_step(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    scene = ss.scene
    from dance_keypose.blender import run

    with ui_context(ss.armature):
        assert bpy.ops.dance_keypose.detect_key_poses() == {"FINISHED"}
        before = sorted(_markers(scene))
        keys_before = [k.frame for k in scene.dance_keypose.key_poses]
        beats = run.stored_beats(scene)
        scene.frame_current = int(np.floor(beats.frames[2] + 0.5)) + 1  # a frame near the third beat
        bpy.ops.ed.undo_push(message="before Downbeat Here")
        assert bpy.ops.dance_keypose.adjust_beats(downbeat_here=True) == {"FINISHED"}
        bpy.ops.ed.undo_push(message="Downbeat Here")  # background mode: operators push no undo step
        scene = bpy.context.scene
        after = run.stored_beats(scene)
        assert after.counts()[:6].tolist() == [3, 4, 1, 2, 3, 4] and after.meter == 4
        np.testing.assert_array_equal(after.frames, beats.frames)  # only the counts changed
        names = [m.name for m in sorted(scene.timeline_markers, key=lambda m: m.frame)
                 if m.name.startswith("dkp ")][:3]
        assert names == ["dkp 0.3", "dkp 0.4", "dkp 1.1 [1]"]
        assert [k.frame for k in scene.dance_keypose.key_poses] == keys_before
        bpy.ops.ed.undo()
        assert sorted(_markers(bpy.context.scene)) == before


@pytest.mark.parametrize("synth_dancer_scene", [SCENE], indirect=True)
def test_beats_outside_the_frame_range_are_neither_written_nor_reported(registered, synth_dancer_scene):
    ss = synth_dancer_scene
    scene = ss.scene
    from dance_keypose.blender import run

    full = report_dict(run.detect_key_poses_in_scene(scene, RunOptions(armature=ss.armature.name)))
    result = run.detect_key_poses_in_scene(scene, RunOptions(armature=ss.armature.name, frame_range=(200, 700)))
    report = report_dict(result)
    marker_frames = [int(np.floor(b["frame"] + 0.5)) for b in full["beats"]]
    inside = [b for b, f in zip(full["beats"], marker_frames) if 200 <= f <= 700]
    assert 0 < len(inside) < len(full["beats"])
    assert [b["frame"] for b in report["beats"]] == [b["frame"] for b in inside]
    assert [(b["bar"], b["beat_in_bar"], b["marker"]) for b in report["beats"]] == \
        [(b["bar"], b["beat_in_bar"], b["marker"]) for b in inside]  # bar 3 stays bar 3
    n_out = len(full["beats"]) - len(inside)
    assert f"{n_out} beat(s) outside the analysed frames 200..700 were dropped (no marker, not reported)" \
        in result.warnings
    ours = [m.frame for m in scene.timeline_markers if m.name.startswith(("dkp ", "dkp_beat_"))]
    assert sorted(ours) == sorted(f for f in marker_frames if 200 <= f <= 700)


@pytest.mark.parametrize("synth_dancer_scene", [SCENE], indirect=True)
def test_first_downbeat_option_renumbers_from_a_frame_or_a_music_time(registered, synth_dancer_scene):
    """``--first-downbeat FRAME|Ns`` (RunOptions.first_downbeat): the counts renumbered from the beat nearest a
    scene frame or a time of the music, as Downbeat Here does, in Detect Beats and Detect Key Poses; beats
    from markers have no music times (a warning, counts kept)."""
    ss = synth_dancer_scene
    from dance_keypose.blender import run

    base = RunOptions(armature=ss.armature.name)
    found = report_dict(run.detect_key_poses_in_scene(ss.scene, base))
    third = found["beats"][2]
    for mark in (str(third["frame"] + 2), f"{third['audio_s'] + 0.05:.3f}s"):
        opts = dataclasses.replace(base, first_downbeat=mark)
        for result in (run.detect_key_poses_in_scene(ss.scene, opts), run.detect_beats_in_scene(ss.scene, opts)):
            rows = report_dict(result)["beats"]
            assert [r["beat_in_bar"] for r in rows[:6]] == [3, 4, 1, 2, 3, 4], mark
            assert rows[2]["marker"].startswith("dkp 1.1") and rows[0]["marker"] == "dkp 0.3"
    for b in found["beats"]:  # beats from the user's markers: frames only, no music times
        ss.scene.timeline_markers.new(f"beat{b['frame']}", frame=int(b["frame"]))
    opts = dataclasses.replace(base, beat_source="markers", beat_marker_glob="beat*", first_downbeat="1.0s",
                               beat=BeatParams(meter=4))
    result = run.detect_key_poses_in_scene(ss.scene, opts)
    assert any("have no music times; give a scene frame" in w for w in result.warnings)
    assert report_dict(result)["beats"][0]["beat_in_bar"] == 1  # counted from the first beat, as before


@pytest.mark.parametrize("synth_dancer_scene", [SCENE], indirect=True)
def test_a_marked_downbeat_leaves_no_warning_asking_to_mark_it(registered, synth_dancer_scene):
    """Markers with a forced meter are counted from the first beat and the warning says how to mark the real
    downbeat; once marked (--first-downbeat) the counts start there, 4 per bar without a meter, and no warning
    asks for it."""
    ss = synth_dancer_scene
    from dance_keypose.blender import run

    found = report_dict(run.detect_beats_in_scene(ss.scene, RunOptions(armature=ss.armature.name)))
    for b in found["beats"]:
        ss.scene.timeline_markers.new(f"beat{b['frame']}", frame=int(np.floor(b["frame"] + 0.5)))
    base = RunOptions(armature=ss.armature.name, beat_source="markers", beat_marker_glob="beat*", beat_check="none")
    forced = run.detect_key_poses_in_scene(ss.scene, dataclasses.replace(base, beat=BeatParams(meter=3)))
    assert [w for w in forced.warnings if "--first-downbeat" in w]
    third = report_dict(forced)["beats"][2]["frame"]
    for beat, meter in ((BeatParams(meter=3), 3), (BeatParams(), 4)):
        opts = dataclasses.replace(base, beat=beat, first_downbeat=str(third))
        result = run.detect_key_poses_in_scene(ss.scene, opts)
        counts = [b["beat_in_bar"] for b in report_dict(result)["beats"]]
        assert counts[:5] == [meter - 1, meter, 1, 2, 3] and result.beats.meter == meter
        assert not [w for w in result.warnings if "downbeat" in w.lower()], result.warnings


@pytest.mark.parametrize("synth_dancer_scene", [SCENE], indirect=True)
def test_halving_stops_at_the_tempo_floor_and_changes_nothing(registered, synth_dancer_scene):
    """Three Halve clicks gave 10.8 BPM: from ~85 BPM, 42.5 and 21.2 BPM, then a clear error and nothing changes."""
    ss = synth_dancer_scene
    from dance_keypose.blender import run
    from dance_keypose.core.errors import InvalidInputError
    from dance_keypose.core.params import TEMPO_LIMITS_BPM

    base = RunOptions(armature=ss.armature.name)
    first = run.detect_key_poses_in_scene(ss.scene, base)
    tempi = [run.adjust_beats_in_scene(ss.scene, base, tempo="halve").beats.tempo_bpm for _ in range(2)]
    assert tempi == pytest.approx([first.beats.tempo_bpm / 2, first.beats.tempo_bpm / 4])
    before = (ss.scene.dance_keypose.beats_json, _markers(ss.scene))
    with pytest.raises(InvalidInputError, match=f"outside {TEMPO_LIMITS_BPM[0]:g}-{TEMPO_LIMITS_BPM[1]:g} BPM"):
        run.adjust_beats_in_scene(ss.scene, base, tempo="halve")
    assert (ss.scene.dance_keypose.beats_json, _markers(ss.scene)) == before

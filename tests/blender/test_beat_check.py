"""The dancer checks the beat grid in a real scene (issue 11): a 180 BPM click tracked at 90 under a wrong tempo
hint (``click_180``), loud off-beats (``offbeat``).
With ``beat_check="motion"`` (the default) the corrected run's beats and key poses match the truth; with
``"none"`` the music's own grid is kept, as a beats-only run finds it; a sample scene is left unchanged. Music
whose strongest pulse is twice the dance's (``double_time``) keeps its grid, which holds every beat of the
dance (stops on every other beat are weak evidence of half the tempo: core/dancer_levels.py)."""

from __future__ import annotations

import dataclasses

import bpy
import numpy as np
import pytest

from dance_keypose.core import evaluate
from dance_keypose.core.params import BeatParams
from dance_keypose.report import MATCH_TOLERANCE_BEATS, report_dict
from dance_keypose.run_options import RunOptions

from ..conftest import ROOT
from .test_operators import registered  # noqa: F401  (fixture)

#: Beat match window (s), as the beat evaluations.
BEAT_TOLERANCE_S = 0.07
#: Fewest beats of the corrected grid on a true beat, and of the true beats found (beat F >= this).
MIN_BEAT_F = 0.95
#: The scenarios as generated (all their beats), the motion at 60 fps.
SCENE = {"fps": 60.0, "sr": 32000, "n_beats": None}
#: scenario -> (the check's verdict, the grid's tempo without the check / the true tempo)
CASES = {"click_180": ("double", 0.5), "offbeat": ("half_beat_off", 1.0)}
#: How the music misleads the tracker: the 180 BPM clicks (tracked at 180 by the music alone since the
#: octave check of core/beat_octave.py) through a user's wrong tempo hint of 90.
MISLEADING = {"click_180": BeatParams(tempo_hint_bpm=90.0)}


def _beat_f(found_s: np.ndarray, true_s: np.ndarray) -> float:
    d = np.abs(found_s[:, None] - true_s[None, :])
    precision = np.mean(d.min(axis=1) <= BEAT_TOLERANCE_S)
    recall = np.mean(d.min(axis=0) <= BEAT_TOLERANCE_S)
    return 0.0 if precision + recall == 0 else float(2 * precision * recall / (precision + recall))


def _key_score(result, scenario) -> tuple[int, int, int]:
    s = evaluate.score_key_poses(scenario.key_pose_times_s, result.key_pose_times_s(),
                                 tolerance_s=MATCH_TOLERANCE_BEATS * 60.0 / scenario.tempo_bpm)
    return s.correct, s.undetected, s.mis_detected


def _core_with_true_beats(scenario) -> tuple[int, int, int]:
    """The key-pose score the core reaches on the true beats (the best a corrected grid can do)."""
    from dance_keypose.core.keyposes import detect_key_poses

    kp = detect_key_poses(scenario.take.positions(), fps=scenario.take.fps, beat_times_s=scenario.beat_times_s)
    s = evaluate.score_key_poses(scenario.key_pose_times_s, kp.key_pose_times_s,
                                 tolerance_s=MATCH_TOLERANCE_BEATS * 60.0 / scenario.tempo_bpm)
    return s.correct, s.undetected, s.mis_detected


@pytest.mark.parametrize("synth_dancer_scene, name", [(dict(SCENE, name=n), n) for n in CASES],
                         indirect=["synth_dancer_scene"], ids=list(CASES))
def test_the_dancer_corrects_the_grid(registered, synth_dancer_scene, name):
    ss = synth_dancer_scene
    from dance_keypose.blender import run

    verdict, octave = CASES[name]
    truth = np.asarray(ss.scenario.beat_times_s)
    base = RunOptions(armature=ss.armature.name, beat=MISLEADING.get(name, BeatParams()))
    checked = run.detect_key_poses_in_scene(ss.scene, base)
    report = report_dict(checked)
    c = report["beat_check"]
    assert (c["method"], c["verdict"], c["corrected"]) == ("motion", verdict, True) and c["confidence"] >= 0.5
    assert c["why"] and c["why"] in report["warnings"]  # the problem and the likely fix
    assert any(w.startswith("beat check: corrected the beat grid") for w in report["warnings"])
    assert abs(report["tempo_bpm"] / ss.scenario.tempo_bpm - 1) < 0.02
    assert c["motion_tempo_bpm"] == pytest.approx(ss.scenario.tempo_bpm, rel=0.02)
    assert _beat_f(checked.clock.seconds(checked.beats.frames), truth) >= MIN_BEAT_F
    correct, undetected, mis = _key_score(checked, ss.scenario)
    best = _core_with_true_beats(ss.scenario)
    assert correct >= best[0] - 1 and mis <= best[2] + 1, (correct, undetected, mis, best)
    # the same grid on the scene: the markers are the corrected beats
    assert len(report["beats"]) == checked.beats.frames.size == len(checked.written.beat_markers)

    # off: the music's own grid, exactly as a beats-only run finds it, and worse key poses
    # (kept beats are reused only when they are the grid asked for: the corrected one is not the music's)
    off = run.detect_key_poses_in_scene(ss.scene, dataclasses.replace(base, beat_check="none"), reuse_beats=True)
    assert report_dict(off)["beat_check"] == {"method": "none"}
    music = run.detect_beats_in_scene(ss.scene, base)
    np.testing.assert_array_equal(off.beats.frames, music.beats.frames)
    assert abs(off.beats.tempo_bpm / ss.scenario.tempo_bpm - octave) / octave < 0.02
    assert _key_score(off, ss.scenario)[0] < correct


@pytest.mark.parametrize("synth_dancer_scene", [dict(SCENE, name="double_time")], indirect=True)
def test_a_hi_hat_at_twice_the_dance_keeps_its_grid(registered, synth_dancer_scene):
    """Stops on every other beat of the 132 BPM hi-hat make 66 only about (k + 1) / 2 times as likely (a dancer
    may mark one parity of the beats), short of the music's case: the grid stays, every beat of the dance one of
    its beats, and the key poses come out as on the true beats."""
    ss = synth_dancer_scene
    from dance_keypose.blender import run

    result = run.detect_key_poses_in_scene(ss.scene, RunOptions(armature=ss.armature.name))
    c = report_dict(result)["beat_check"]
    assert c["method"] == "motion" and c["corrected"] is False
    assert result.beats.tempo_bpm == pytest.approx(2.0 * ss.scenario.tempo_bpm, rel=0.02)
    found, truth = result.clock.seconds(result.beats.frames), np.asarray(ss.scenario.beat_times_s)
    assert np.all(np.min(np.abs(truth[:, None] - found[None, :]), axis=1) <= BEAT_TOLERANCE_S)
    correct, _, mis = _key_score(result, ss.scenario)
    best = _core_with_true_beats(ss.scenario)
    assert correct >= best[0] - 1 and mis <= best[2] + 1, (correct, mis, best)


def test_a_sample_scene_is_left_as_it_was(registered):
    """On a sample scene the dancer's check corrects nothing: beats and key poses as with the check off."""
    from dance_keypose.blender import run

    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "sample_scenes" / "aizu_clean.blend"), load_ui=False)
    scene = bpy.context.scene
    checked = run.detect_key_poses_in_scene(scene, RunOptions())
    c = report_dict(checked)["beat_check"]
    assert c["method"] == "motion" and c["corrected"] is False and c["verdict"] in ("agree", "unsure")
    off = run.detect_key_poses_in_scene(scene, RunOptions(beat_check="none"))
    np.testing.assert_array_equal(checked.beats.frames, off.beats.frames)
    np.testing.assert_array_equal(checked.key_pose_frames(), off.key_pose_frames())
    assert [b["marker"] for b in report_dict(checked)["beats"]] == [b["marker"] for b in report_dict(off)["beats"]]


@pytest.mark.parametrize("synth_dancer_scene", [dict(SCENE, name="click_180")], indirect=True)
def test_a_180_click_track_needs_no_correction(registered, synth_dancer_scene):
    """Without a hint the tracker finds the 180 BPM clicks by itself; the dancer agrees and no meter is made up."""
    ss = synth_dancer_scene
    from dance_keypose.blender import run

    result = run.detect_key_poses_in_scene(ss.scene, RunOptions(armature=ss.armature.name))
    report = report_dict(result)
    assert report["beat_check"]["verdict"] == "agree" and report["beat_check"]["corrected"] is False
    assert report["tempo_bpm"] == pytest.approx(180.0, rel=0.01) and report["meter"] is None
    assert _beat_f(result.clock.seconds(result.beats.frames), np.asarray(ss.scenario.beat_times_s)) >= MIN_BEAT_F


#: A flowing salsa (dance_keypose_synth/flow.py) that never stops, at 176 BPM.
FLOW_SALSA = {"name": "flow_salsa", "seed": 0, "fps": 60.0, "sr": 16000, "n_beats": None}


@pytest.mark.parametrize("synth_dancer_scene", [FLOW_SALSA], indirect=True)
def test_moves_mode_checks_the_grid_with_the_dancers_steps(registered, synth_dancer_scene):
    """Mode ``moves``: the check runs too, on the dancer's steps (a flowing dance never stops). A user's hint
    of 88 BPM gives a grid at half the dance's tempo: the steps double it, and the moves are cut on the
    dancer's beats; without the hint the tracker finds 176 BPM by itself and the dancer agrees."""
    ss = synth_dancer_scene
    from dance_keypose.blender import run
    from dance_keypose.core.params import KeyPoseParams

    truth = np.asarray(ss.scenario.beat_times_s)
    moves = KeyPoseParams(mode="moves")
    base = RunOptions(armature=ss.armature.name, keypose=moves, beat=BeatParams(tempo_hint_bpm=88.0))
    checked = run.detect_key_poses_in_scene(ss.scene, base)
    report = report_dict(checked)
    c = report["beat_check"]
    assert (c["method"], c["evidence"], c["verdict"], c["corrected"]) == ("motion", "steps", "double", True)
    assert c["why"] in report["warnings"] and c["tempo_before_bpm"] == pytest.approx(88.0, rel=0.02)
    assert report["tempo_bpm"] == pytest.approx(176.0, rel=0.02)
    assert _beat_f(checked.clock.seconds(checked.beats.frames), truth) >= MIN_BEAT_F
    off = run.detect_key_poses_in_scene(ss.scene, dataclasses.replace(base, beat_check="none"))
    assert report_dict(off)["beat_check"] == {"method": "none"}
    assert _beat_f(off.clock.seconds(off.beats.frames), truth) < 0.7
    tol = MATCH_TOLERANCE_BEATS * 60.0 / ss.scenario.tempo_bpm
    found = [evaluate.score_key_poses(ss.scenario.key_pose_times_s, r.key_pose_times_s(), tolerance_s=tol).correct
             for r in (checked, off)]
    assert found[0] > found[1], found  # more move starts found on the dancer's grid

    plain = report_dict(run.detect_key_poses_in_scene(ss.scene, dataclasses.replace(base, beat=BeatParams())))
    assert plain["beat_check"]["verdict"] == "agree" and plain["beat_check"]["evidence"] == "steps"
    assert plain["tempo_bpm"] == pytest.approx(176.0, rel=0.02)

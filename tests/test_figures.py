"""Figures: what they draw (the timeline of beats, key poses and the truth match) and the PNGs."""

from __future__ import annotations

import dataclasses
import struct
from types import SimpleNamespace

import numpy as np
import pytest

from dance_keypose import figures, report
from dance_keypose.core.errors import InvalidInputError
from dance_keypose.figures import audio as figure_audio
from dance_keypose.figures.truth import MATCH_FALLBACK_S, match_truth
from dance_keypose.run_options import RunOptions
from dance_keypose.run_result import Beats, RunResult, TakeClock

SR = 8000
FPS = 60.0
TAKE_S = 6.0
BEAT_S = 0.5
AUDIO_T0_S = 0.25  # audio time heard at the take's first frame


def _png_size(path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    width, height = struct.unpack(">II", data[16:24])
    return width, height


def _fake_core(*, with_beats=True):
    """Results shaped like BeatResult / KeyPoseResult (the figure reads only attributes)."""
    rng = np.random.default_rng(0)
    beat_audio_s = np.arange(0.5, TAKE_S + AUDIO_T0_S, BEAT_S)
    n = int(TAKE_S * FPS)
    t = np.arange(n) / FPS
    speeds = {part: np.abs(np.sin(np.pi * (t + AUDIO_T0_S - 0.5) / BEAT_S)) * (1 + 0.1 * k)
              for k, part in enumerate(("hand_l", "hand_r", "foot_l", "foot_r", "cm"))}
    take_beats = beat_audio_s - AUDIO_T0_S
    take_beats = take_beats[(take_beats >= 0) & (take_beats < TAKE_S)]
    key = take_beats[::2]
    decisions = tuple(SimpleNamespace(time_s=float(b), key_pose=bool(b in key), stopped=(), not_stopped=(),
                                      reason="") for b in take_beats)
    keyposes = SimpleNamespace(
        key_pose_times_s=key, key_pose_indices=np.round(key * FPS).astype(int), segments=(),
        beats=decisions, speeds=speeds, candidates={p: take_beats for p in speeds},
        thresholds={"min_speed_mps": 0.25, "max_speed_mps": 0.6}, fps=FPS, mode="paper",
        cm_method="de Leva", warnings=())
    onset_fps = 125.0
    m = int((TAKE_S + 1) * onset_fps)
    band = np.zeros((2, m))
    band[:, np.round(beat_audio_s * onset_fps).astype(int)] = 1.0
    beats = SimpleNamespace(beat_times_s=beat_audio_s, interval_s=BEAT_S, tempo_bpm=120.0, start_s=0.5,
                            strength=np.ones(beat_audio_s.size), onset=band.sum(0), onset_fps=onset_fps,
                            band_onsets=band, bands_hz=((0.0, 1000.0), (1000.0, 4000.0)), warnings=())
    samples = rng.normal(0, 0.01, int((TAKE_S + 1) * SR))
    for b in beat_audio_s:
        i = int(b * SR)
        samples[i:i + 400] += np.exp(-np.arange(400) / 80.0) * rng.normal(0, 0.5, 400)[: samples[i:i + 400].size]
    return _result(keyposes, beats if with_beats else None), samples.astype(np.float32), key


def _result(keyposes, beat_result, *, audio=None, audio_t0_s=None, fps=FPS, n_frames=int(TAKE_S * FPS)) -> RunResult:
    """A RunResult around core-shaped results (the figure reads the clock, beats and key poses)."""
    beats = None if beat_result is None else Beats(
        frames=1.0 + (np.asarray(beat_result.beat_times_s) - AUDIO_T0_S) * fps, audio_s=None, strength=None,
        tempo_bpm=beat_result.tempo_bpm, source="audio", key="", result=beat_result, audio=audio)
    return RunResult(scene="fake", options=RunOptions(), clock=TakeClock(fps=fps, frame0=1, n_frames=n_frames),
                     beats=beats,
                     keyposes=keyposes, audio_t0_s=audio_t0_s)


def test_write_figure_with_audio_and_truth(tmp_path):
    result, samples, key = _fake_core()
    out = figures.write_figure(result, tmp_path / "sub" / "run.png", truth_key_pose_times_s=key[:-1] + 0.01,
                              title="fake", audio=(samples, SR))
    width, height = _png_size(out)
    assert width == int(figures.FIGURE_WIDTH_IN * figures.FIGURE_DPI)
    assert height > 900  # seven panels
    assert out.stat().st_size > 20_000


def test_write_figure_from_the_core_results(tmp_path):
    from dance_keypose.core.beats import track_beats
    from dance_keypose.core.keyposes import detect_key_poses
    from dance_keypose_synth import make_scenario

    s = make_scenario("fast", fps=60.0, sr=16000, n_beats=16)
    beats = track_beats(s.samples, sr=s.sr)
    keyposes = detect_key_poses(s.take.positions(), fps=s.take.fps, beat_times_s=beats.beat_times_s)
    result = _result(keyposes, beats, fps=s.take.fps, n_frames=s.take.n_frames)
    out = figures.write_figure(result, tmp_path / "fast.png", audio=(s.samples, s.sr),
                              truth_key_pose_times_s=s.key_pose_times_s)
    assert _png_size(out)[0] == int(figures.FIGURE_WIDTH_IN * figures.FIGURE_DPI)
    # the music starts with the take here, so the two beat clocks agree
    assert figure_audio.audio_t0_s(None, beats, keyposes) == pytest.approx(0.0, abs=1e-9)
    # the figure's truth row counts what --truth reports (same key pose frames, tolerance and matching)
    drawn = match_truth(s.key_pose_times_s, result.key_pose_times_s(), [b.time_s for b in keyposes.beats])
    acc = report.accuracy(result, s.key_pose_times_s)
    assert drawn.counts == (acc["correct"], acc["undetected"], acc["mis_detected"])
    assert drawn.tolerance_s == pytest.approx(acc["tolerance_s"])


def test_the_truth_row_matches_within_a_quarter_beat():
    """Known answer: every true pose 10 ms after a detected one but the last detected has no truth."""
    result, _, key = _fake_core()
    beat_s = [b.time_s for b in result.keyposes.beats]
    match = match_truth(key[:-1] + 0.01, result.key_pose_times_s(), beat_s)
    assert match.tolerance_s == pytest.approx(0.25 * BEAT_S)
    assert match.counts == (key.size - 1, 0, 1)
    assert match.true_found.all() and match.detected_true.tolist() == [True] * (key.size - 1) + [False]
    far = match_truth(key + 0.2, result.key_pose_times_s(), beat_s)  # 0.2 s > a quarter beat (0.125 s)
    assert far.counts == (0, key.size, key.size)
    assert match_truth(key, key, []).tolerance_s == MATCH_FALLBACK_S  # no beats: the fixed tolerance


def test_audio_offset_is_found_from_the_beats():
    result, _, _ = _fake_core()
    assert figure_audio.audio_t0_s(None, result.beat_result, result.keyposes) == pytest.approx(AUDIO_T0_S)
    assert figure_audio.audio_t0_s(0.1, result.beat_result, result.keyposes) == 0.1


def test_write_figure_without_music_panels(tmp_path):
    result, _, _ = _fake_core(with_beats=False)
    out = figures.write_figure(result, tmp_path / "nomusic.png")
    full = figures.write_figure(_fake_core()[0], tmp_path / "onset.png")
    assert _png_size(out)[1] < _png_size(full)[1]  # fewer panels, shorter figure


def test_write_figure_needs_something_to_draw(tmp_path):
    with pytest.raises(InvalidInputError, match="key poses .a KeyPoseResult. or the beats or audio"):
        figures.write_figure(_result(None, None), tmp_path / "x.png")


def test_write_figure_of_a_run_without_key_poses(tmp_path):
    result, samples, _ = _fake_core()
    result = dataclasses.replace(result, keyposes=None)  # e.g. no beats in the take's range: nothing was written
    out = figures.write_figure(result, tmp_path / "nokeys.png", audio=(samples, SR))
    assert _png_size(out)[0] == int(figures.FIGURE_WIDTH_IN * figures.FIGURE_DPI)


def test_write_modes_figure(tmp_path):
    table = [dict(scenario=s, mode=m, correct=c, undetected=9 - c, mis_detected=e)
             for s in ("aizu_clean", "aizu_misstep", "jongara_fast")
             for m, c, e in (("paper", 9, 0), ("speed_only", 7, 5), ("no_cm", 3, 1), ("no_music", 6, 2))]
    out = figures.write_modes_figure(table, tmp_path / "modes.png")
    width, height = _png_size(out)
    assert width == pytest.approx(3.6 * 3 * figures.FIGURE_DPI, abs=2)
    assert height == pytest.approx(4.6 * figures.FIGURE_DPI, abs=2)
    with pytest.raises(InvalidInputError, match="lacks"):
        figures.write_modes_figure([{"scenario": "a", "mode": "paper"}], tmp_path / "bad.png")

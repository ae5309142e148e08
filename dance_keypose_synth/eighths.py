"""Held-out-like takes for the dancer's side of the grid decision (issue 19), with known answers.

- :func:`eighths_scenario`: a flowing dance at 118 BPM whose feet step on every eighth note (a
  chassé: the left foot lands on the beats, the right on the "and"s) with pivot turns (the hips turning
  a quarter turn a beat through some moves), over music at the same 118 BPM. Everything else
  is the flowing dance of :mod:`.flow`: poses on the beats, the weight shift and bounce of the hips on
  the beat, figures repeated per bar. Only the feet come at twice the beat: the right grid is the
  music's, and a check that doubles it is fooled by the feet.
- :func:`half_time_scenario`: a dancer who stops on every beat of 180 BPM (every part, a short hold:
  :class:`.dancer.DancePlan` with every beat a key pose) over music whose strongest pulse is 90 BPM
  (the ``folk`` drums and plucks on every other beat, quiet clicks on every beat): the music says 90,
  the dancer 180.

Both take a seed, the noise, the overall speed and the travel, so a check is not fitted to one take.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.interpolate import CubicSpline

from .dancer import DancePlan, dance, euler_zxy_to_matrix
from .flow import FlowScenario, flow_plan, flow_style, flow_take
from .grid import beat_grid
from .music import render_music
from .scenario import Scenario

#: Tempo (BPM) of the eighth-note dance and of its music.
EIGHTHS_TEMPO_BPM = 118.0
#: Height (m) of a foot's arc over the floor at the top of its swing.
STEP_LIFT_M = 0.08
#: Height (m) of the ankle (the foot joint) over the floor while planted.
ANKLE_Z_M = 0.1
#: Share of a beat a foot spends in the air between its two landings (the rest it is planted).
SWING_SHARE = 0.5
#: Turn (deg) of the hips per beat of a pivoting move.
PIVOT_DEG = 90.0
#: Tempo (BPM) of the stopping dancer; the music's strongest pulse is half of it.
HALF_TIME_TEMPO_BPM = 180.0
#: Gain of the quiet clicks on every beat under the half-time music (the loud pulse peaks at 0.5).
WEAK_PULSE_GAIN = 0.12


def _foot_path(times_s: np.ndarray, hip_m: np.ndarray, landings_s: np.ndarray, swing_s: float,
               lift_m: float) -> np.ndarray:
    """A foot's world path ``(T, 3)``: planted (still in the world) from each landing to its next lift-off,
    landing under its hip joint at the ankle's height; in the ``swing_s`` before a landing it travels
    there on an arc ``lift_m`` high (leaving and reaching the floor with speed: a step)."""
    at = lambda t: np.array([np.interp(t, times_s, hip_m[:, k]) for k in range(2)] + [ANKLE_Z_M])  # noqa: E731
    spots = [at(times_s[0])] + [at(t) for t in landings_s]
    path = np.empty((times_s.size, 3))
    path[:] = spots[0]
    for k, t1 in enumerate(landings_s):
        u = np.clip((times_s - (t1 - swing_s)) / swing_s, 0.0, 1.0)
        moving = (u > 0) & (times_s < (landings_s[k + 1] - swing_s if k + 1 < landings_s.size else np.inf))
        e = u[moving, None]
        path[moving] = spots[k] + (spots[k + 1] - spots[k]) * (e * e * (3 - 2 * e))
        path[moving, 2] += lift_m * np.sin(np.pi * u[moving])
    return path


def _leg_ik(hip_rot: np.ndarray, hip_m: np.ndarray, foot_m: np.ndarray, thigh_m: float,
            shank_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Thigh (x, y) and knee (x) angles (deg) that put the foot at ``foot_m`` from a hip at ``hip_m`` whose
    parent turns by ``hip_rot`` ``(T, 3, 3)`` (Euler ZXY with no twist; the knee bends backwards). A target
    out of reach is reached for along the same line."""
    d = np.einsum("tji,tj->ti", hip_rot, foot_m - hip_m)  # the foot in the hip's parent frame
    reach = np.linalg.norm(d, axis=1)
    length = np.clip(reach, abs(thigh_m - shank_m) + 0.05, thigh_m + shank_m - 0.005)
    d *= (length / np.maximum(reach, 1e-9))[:, None]
    cos_in = np.clip((thigh_m ** 2 + shank_m ** 2 - length ** 2) / (2 * thigh_m * shank_m), -1.0, 1.0)
    knee = np.pi - np.arccos(cos_in)
    v_y, v_z = shank_m * np.sin(knee), -thigh_m - shank_m * np.cos(knee)  # foot in the thigh's frame
    beta = np.arcsin(np.clip(d[:, 0] / v_z, -1.0, 1.0))
    alpha = np.arctan2(d[:, 2], d[:, 1]) - np.arctan2(np.cos(beta) * v_z, v_y)
    return np.rad2deg(alpha), np.rad2deg(beta), np.rad2deg(knee)


def _plant_feet(take, beats: np.ndarray, lift_m: float):
    """The take with its legs re-posed so that the left foot lands on every beat and the right on every
    "and" (each planted in the world until it lifts again, half a beat before its next landing)."""
    names = take.joint_names
    times = np.arange(take.n_frames) / take.fps
    swing = SWING_SHARE * float(np.median(np.diff(beats)))
    ands = 0.5 * (beats[:-1] + beats[1:])
    rot = np.array(take.rotations_euler_deg)  # (T, J, 3), channels Z, X, Y
    joints = take.joint_positions()
    hips_rot = euler_zxy_to_matrix(rot[:, names.index("Hips")])  # the hip joints' parents do not turn
    offsets = dict(zip(names, take.offsets_m))
    for side, landings in (("Left", beats[1:]), ("Right", ands[1:])):
        hip = joints[:, names.index(f"{side}UpLeg")]
        foot = _foot_path(times, hip, landings, swing, lift_m)
        alpha, beta, knee = _leg_ik(hips_rot, hip, foot, float(-offsets[f"{side}Leg"][2]),
                                    float(-offsets[f"{side}Foot"][2]))
        rot[:, names.index(f"{side}UpLeg")] = np.stack([np.zeros_like(alpha), alpha, beta], axis=1)
        rot[:, names.index(f"{side}Leg")] = np.stack([np.zeros_like(knee), knee, np.zeros_like(knee)], axis=1)
    return dataclasses.replace(take, rotations_euler_deg=rot)


def _turns(times_s: np.ndarray, beats_s: np.ndarray, turning: np.ndarray, step_deg: float) -> np.ndarray:
    """Hips' extra yaw (deg): ``step_deg`` more on every beat that turns, a spline through the beats (a
    pivoting move turns on and on, easing in and out at its ends)."""
    knots = np.concatenate([[0.0], np.cumsum(step_deg * turning[:-1])])
    return CubicSpline(beats_s, knots, bc_type="clamped")(np.clip(times_s, beats_s[0], beats_s[-1]))


def eighths_scenario(*, seed: int = 0, fps: float = 120.0, sr: int = 32000, with_music: bool = True,
                     tempo_bpm: float = EIGHTHS_TEMPO_BPM, noise: float = 1.0, speed: float = 1.0,
                     travel_mps: float = 0.15) -> FlowScenario:
    """The flowing dance stepping on every eighth note (see the module docstring).

    Parameters
    ----------
    seed : int, the same seed gives the same take and music
    fps : float > 0, motion frame rate
    sr : int > 0, audio sample rate (Hz)
    with_music : bool, render the music (``folk``, on the dance's beats)
    tempo_bpm : float > 0, the dance's and the music's tempo
    noise : float >= 0, scale of the flowing style's noise (angles and root)
    speed : float > 0, scale of the moves' amplitude (arms, trunk, hips; the steps keep their height)
    travel_mps : float >= 0, speed of a move's travel over the floor

    Returns
    -------
    FlowScenario
        ``beat_times_s`` the true (quarter-note) beats, ``key_pose_times_s`` the true move starts,
        ``plan`` the moves, labels and meter.
    """
    base = flow_style("flow")
    style = flow_style("flow", tempo_bpm=float(tempo_bpm), noise_deg=base.noise_deg * noise,
                       noise_m=base.noise_m * noise, amplitude=base.amplitude * speed,
                       travel_mps=float(travel_mps), n_instances=9, bars_per_move=(2,))
    plan = flow_plan(style, seed=seed)
    take = flow_take(plan, fps=fps, seed=seed)
    rng = np.random.default_rng([seed, 8118])
    times = np.arange(take.n_frames) / fps
    beats = plan.beat_times_s
    rot = np.array(take.rotations_euler_deg)  # (T, J, 3), channels Z, X, Y
    pivoting = rng.random(style.n_moves) < 0.5
    turning = np.zeros(beats.size, dtype=bool)
    for i, m in enumerate(plan.move_order):
        if pivoting[m]:
            turning[plan.move_start_beats[i]:plan.move_start_beats[i + 1]] = True
    rot[:, take.joint_names.index("Hips"), 0] += _turns(times, beats, turning, PIVOT_DEG)
    take = _plant_feet(dataclasses.replace(take, rotations_euler_deg=rot), beats, STEP_LIFT_M)
    samples = (np.asarray(render_music(beats, sr=sr, duration_s=plan.duration_s, style="folk", seed=seed))
               if with_music else np.zeros(0, dtype=np.float32))
    return FlowScenario(name="eighths", take=take, samples=samples, sr=int(sr), beat_times_s=beats,
                        key_pose_times_s=plan.boundary_times_s, tempo_bpm=float(tempo_bpm), plan=plan)


def half_time_scenario(*, seed: int = 0, fps: float = 120.0, sr: int = 32000, with_music: bool = True,
                       tempo_bpm: float = HALF_TIME_TEMPO_BPM, n_beats: int = 96, noise: float = 1.0,
                       speed: float = 1.0, travel_mps: float = 1.0):
    """The dancer stopping on every beat of 180 BPM over music whose strongest pulse is 90 (module docstring).

    Parameters
    ----------
    seed, fps, sr, with_music : as :func:`eighths_scenario`
    tempo_bpm : float > 0, the dance's tempo (the music's loud pulse is half of it)
    n_beats : int, beats of the dance
    noise : float >= 0, scale of the dancer's tremor (angles and root)
    speed : float > 0, overall speed level between the holds (``DancePlan.speed_scale``)
    travel_mps : float >= 0, typical root speed over the floor between holds

    Returns
    -------
    Scenario
        ``beat_times_s`` every beat of 180, ``key_pose_times_s`` the same (a stop on every beat).
    """
    beats = beat_grid(tempo_bpm=float(tempo_bpm), n_beats=int(n_beats), start_s=0.6, seed=seed)
    base = DancePlan(beat_times_s=beats, key_beats=np.arange(beats.size), hold_s=0.1, duration_s=0.0)
    plan = dataclasses.replace(base, duration_s=float(beats[-1] + 0.6), noise_deg=base.noise_deg * noise,
                               noise_m=base.noise_m * noise, speed_scale=float(speed),
                               root_speed_mps=float(travel_mps))
    take = dance(plan, fps=fps, seed=seed)
    if with_music:
        loud = render_music(beats[::2], sr=sr, duration_s=plan.duration_s, style="folk", seed=seed)
        quiet = render_music(beats, sr=sr, duration_s=plan.duration_s, style="click", seed=seed)
        samples = (np.asarray(loud, dtype=np.float64) + WEAK_PULSE_GAIN * np.asarray(quiet)).astype(np.float32)
    else:
        samples = np.zeros(0, dtype=np.float32)
    return Scenario(name="half_time", take=take, samples=samples, sr=int(sr), beat_times_s=beats,
                    key_pose_times_s=beats.copy(), tempo_bpm=float(tempo_bpm))

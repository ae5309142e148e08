"""A dancer who walks across the floor between whole-body holds: stepping feet, swinging arms.

Unlike :func:`.variants.travel` (the whole dancer, holds included, glides along a path), here the
dancer stands still at each hold and travels between holds by stepping: the feet plant in turn
(each foot still on the floor while the other swings past it), the body moves on over the planted
foot and slows at each step, and the arms swing with the steps, pause, or do the dancer's own
movement (:func:`.dancer.dance`). The holds, on beats, are the true key poses.

The legs are solved by inverse kinematics (hip, knee) onto seeded foot paths, so the take is a
:class:`~.dancer.SynthTake` like the others (BVH-exportable, the same skeleton). Seeded per take:
tempo, hold length, beats between holds, total travel (:data:`TRAVEL_M`), step rate (one or two
steps a beat), the share of a step both feet are down, heading changes between holds, step height,
and per walk the arms' style (:data:`ARM_STYLES`). Times in seconds, lengths in metres, angles in
degrees.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .dancer import AXIS, SKELETON, DancePlan, SynthTake, dance, euler_zxy_to_matrix, smooth_noise
from .grid import beat_grid

#: Whole-body holds per take, and the range of the total travel over the floor (m).
N_HOLDS = 8
TRAVEL_M = (3.0, 4.5)
#: Beats from one hold to the next (drawn per walk), and the tempo range (BPM).
HOLD_GAPS = (3, 4, 4, 5, 6)
TEMPO_BPM = (80.0, 112.0)
#: Arms while walking: their swing with the steps, carried (the next hold's pose reached early in
#: the walk and kept: the hands still in the body frame while the feet step), or the dancer's own
#: movement between holds (:func:`.dancer.dance`).
ARM_STYLES = ("swing", "carry", "dance")
#: Half the distance between the ankles, across the walking direction (m): the hip joints' spread.
STANCE_HALF_M = 0.09
#: Ankle height of a planted foot (m), thigh and shank lengths (m, :data:`.dancer.SKELETON`).
ANKLE_Z_M = 0.08
THIGH_M, SHANK_M = 0.42, 0.40
#: Hips height at the holds (m; knees slightly bent) and the longest hip-ankle reach (m).
STAND_Z_M = 0.93
REACH_M = 0.815
_HIP_OFFSET = {"l": np.array([0.09, 0.0, -0.05]), "r": np.array([-0.09, 0.0, -0.05])}


def travel_holds_plan(seed: int, *, n_holds: int = N_HOLDS) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Beats, key beats (the holds), hold length (s) and tempo (BPM) of seed ``seed``."""
    rng = np.random.default_rng([seed, 3301])
    tempo = float(rng.uniform(*TEMPO_BPM))
    first = int(rng.integers(3, 5))  # the dancer walks in to the first hold
    gaps = rng.choice(HOLD_GAPS, size=n_holds - 1)
    keys = first + np.concatenate([[0], np.cumsum(gaps)]).astype(int)
    beats = beat_grid(tempo_bpm=tempo, n_beats=int(keys[-1] + 3), start_s=0.6, seed=seed)
    hold_s = float(min(rng.uniform(0.35, 0.6), 0.8 * 60.0 / tempo))
    return beats, keys, hold_s, tempo


def walk_between_holds(seed: int, *, fps: float, speed: float = 1.0) -> tuple[SynthTake, DancePlan, float]:
    """The take (:class:`SynthTake`), its plan (beats, key beats, holds) and tempo for ``seed``."""
    beats, keys, hold_s, tempo = travel_holds_plan(seed)
    plan = DancePlan(beat_times_s=beats, key_beats=keys, hold_s=hold_s, duration_s=float(beats[-1] + 0.7),
                     speed_scale=speed)
    base = dance(plan, fps=fps, seed=seed)  # arms, trunk: still at the holds, moving between
    rng = np.random.default_rng([seed, 3302])
    t = np.arange(base.n_frames) / fps
    beat_s = float(np.median(np.diff(beats)))
    centres = beats[keys]
    # the walks: in to the first hold, then from each hold to the next
    starts = np.concatenate([[-0.5], centres[:-1] + hold_s / 2])  # walking already at the start
    ends = centres - hold_s / 2
    share = rng.dirichlet(np.full(starts.size, 4.0))
    dist = rng.uniform(*TRAVEL_M) * (0.5 * share + 0.5 * (ends - starts) / np.sum(ends - starts))
    double_support = rng.uniform(0.1, 0.35)
    lift_m = rng.uniform(0.03, 0.08)
    heading = rng.uniform(0, 360.0)
    headings = heading + np.cumsum(np.concatenate([[0.0], rng.uniform(-100.0, 100.0, starts.size - 1)]))
    here = np.zeros(2)
    initial = {s: here + side * STANCE_HALF_M * _left(headings[0]) for s, side in (("l", 1.0), ("r", -1.0))}
    steps = {"l": [], "r": []}  # per foot: (lift s, plant s, to xy)
    yaw = np.full(t.size, headings[0])
    styles, plants_at, margins = [], [], []
    root = np.zeros((t.size, 3))
    depth = rng.uniform(0.5, 0.95)  # how much the body slows at each step
    for k, (a, b) in enumerate(zip(starts, ends)):
        plants, margin, swing = _plant_times(rng, beats, beat_s, a, b, double_support)
        fwd, left = _forward(headings[k]), _left(headings[k])
        n = plants.size
        stride = dist[k] / max(n - 1, 1)
        order = ("l", "r") if rng.random() < 0.5 else ("r", "l")
        for j, tp in enumerate(plants):
            foot = order[j % 2]
            side = 1.0 if foot == "l" else -1.0
            along = min(j + 1, n - 1) * stride if n > 1 else dist[k]
            steps[foot].append((tp - swing, tp, here + along * fwd + side * STANCE_HALF_M * left))
        root[:, :2] += _progress(t, a, b, plants, swing, depth)[:, None] * (dist[k] * fwd)
        here = here + dist[k] * fwd
        prev = headings[k - 1] if k else headings[0]
        turn = (t >= a) & (t < b)
        yaw[turn] = prev + (headings[k] - prev) * _smoothstep((t[turn] - a) / max(plants[0] - a, 1e-3))
        yaw[t >= b] = headings[k]
        margins.append(margin)
        styles.append(str(rng.choice(ARM_STYLES, p=(0.5, 0.25, 0.25))))
        plants_at.append(plants)
    noise = np.random.default_rng([seed, 3303])
    feet = {s: _foot_track(t, initial[s], steps[s], lift_m)
            + smooth_noise(noise, t, plan.duration_s, 3, 0.5 * plan.noise_m) for s in ("l", "r")}
    # the hips travel on over the feet, slowing at each step, lowered while walking as far as the
    # legs must reach (and bobbing), standing at the holds
    reach_z = np.full(t.size, STAND_Z_M)
    for s in ("l", "r"):
        hip_xy = root[:, :2] + _rotate_xy(_HIP_OFFSET[s][:2], yaw)
        horiz = np.linalg.norm(feet[s][:, :2] - hip_xy, axis=1)
        vertical = np.sqrt(np.maximum(REACH_M ** 2 - horiz ** 2, 0.3))
        reach_z = np.minimum(reach_z, feet[s][:, 2] + 0.05 + vertical)
    bob_m = rng.uniform(0.0, 0.03) * (0.5 - 0.5 * np.cos(2 * np.pi * (t - beats[0]) / beat_s))
    root[:, 2] = STAND_Z_M
    for a, b, margin in zip(starts, ends, margins):
        walk = (t >= a) & (t <= b)
        env = _smoothstep((t - a) / margin) * _smoothstep((b - t) / margin) * walk
        root[:, 2] -= env * (np.max(STAND_Z_M - reach_z[walk], initial=0.0) + 0.005 + bob_m)
    root += smooth_noise(noise, t, plan.duration_s, 3, plan.noise_m)
    rot_zxy = base.rotations_euler_deg.copy()
    index = {name: i for i, (name, _p, _o) in enumerate(SKELETON)}
    rot_zxy[:, index["Hips"], 0] = yaw + smooth_noise(rng, t, plan.duration_s, 1, plan.noise_deg)[:, 0]
    rot_zxy[:, index["Hips"], 1] = 0.0
    rot_zxy[:, index["Hips"], 2] = 0.0
    _arms_while_walking(rot_zxy, t, index, starts, ends, plants_at, styles, rng)
    hips_rot = euler_zxy_to_matrix(rot_zxy[:, index["Hips"]])
    for s, side in (("l", "Left"), ("r", "Right")):
        up, knee, ankle = _leg_ik(root, hips_rot, feet[s], _HIP_OFFSET[s])
        for joint, xyz in ((f"{side}UpLeg", up), (f"{side}Leg", knee), (f"{side}Foot", ankle)):
            rot_zxy[:, index[joint]] = xyz[:, [2, 0, 1]]
    take = dataclasses.replace(base, rotations_euler_deg=rot_zxy, root_positions_m=root)
    return take, plan, tempo


def _forward(heading_deg: float) -> np.ndarray:
    """World xy the dancer faces at Hips yaw ``heading_deg`` (the rest pose faces -y)."""
    return euler_zxy_to_matrix(np.array([heading_deg, 0.0, 0.0]))[:2, :] @ np.array([0.0, -1.0, 0.0])


def _left(heading_deg: float) -> np.ndarray:
    return euler_zxy_to_matrix(np.array([heading_deg, 0.0, 0.0]))[:2, :] @ np.array([1.0, 0.0, 0.0])


def _rotate_xy(offset_xy: np.ndarray, yaw_deg: np.ndarray) -> np.ndarray:
    c, s = np.cos(np.deg2rad(yaw_deg)), np.sin(np.deg2rad(yaw_deg))
    return np.stack([c * offset_xy[0] - s * offset_xy[1], s * offset_xy[0] + c * offset_xy[1]], axis=1)


def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def _minjerk(x):
    x = np.clip(x, 0.0, 1.0)
    return x ** 3 * (10 - 15 * x + 6 * x * x)


def _progress(t, a, b, plants, swing, depth):
    """Share (0..1) of a walk over ``[a, b]`` covered at each time: the speed eases in until the
    first foot is down and out after the last, and dips by ``depth`` at each foot plant but the last."""
    up = _smoothstep((t - a) / max(plants[0] - a, 1e-3))
    down = 1.0 - _smoothstep((t - (plants[-1] - 0.5 * swing)) / max(b - plants[-1] + 0.5 * swing, 1e-3))
    sigma = 0.25 * float(np.median(np.diff(plants))) if plants.size > 1 else 0.25 * (b - a)
    # no dip at the last plant: from there the body slows into the hold
    dips = np.sum([np.exp(-0.5 * ((t - tp) / sigma) ** 2) for tp in plants[:-1]] + [np.zeros(t.size)], axis=0)
    speed = np.where((t >= a) & (t <= b), up * down * (1.0 - depth * np.minimum(dips, 1.0)), 0.0)
    done = np.cumsum(speed)
    return done / max(done[-1], 1e-12)


def _plant_times(rng, beats, beat_s, a, b, double_support):
    """Plant times (s) of a walk over ``[a, b]``: on the beats (or half beats), the first foot lifting
    a margin after ``a``, the last planting a margin before ``b``; the margin and swing (s)."""
    for step_iv in ((beat_s, beat_s / 2) if rng.random() < 0.6 else (beat_s / 2,)):
        margin = rng.uniform(0.25, 0.45) * step_iv  # the body starts before the first foot lifts
        swing = (1.0 - double_support) * step_iv
        grid = beats[0] + step_iv * np.arange(int((a - beats[0]) / step_iv) - 2, int((b - beats[0]) / step_iv) + 3)
        plants = grid[(grid - swing >= a + margin) & (grid <= b - margin)]
        if plants.size >= 2:
            return plants, margin, swing
    swing = min(swing, (b - a) / 3)
    return np.array([a + margin + swing, b - margin]), margin, swing


def _foot_track(t, start_xy, steps, lift_m):
    """Ankle positions ``(T, 3)``: planted at ``start_xy``, then each step (lift s, plant s, to xy) a
    minimum-jerk swing lifted by ``lift_m``, planted between steps."""
    track = np.empty((t.size, 3))
    track[:, :2] = start_xy
    track[:, 2] = ANKLE_Z_M
    at = np.asarray(start_xy, dtype=float)
    for t0, t1, to in steps:
        inside = (t >= t0) & (t <= t1)
        u = (t[inside] - t0) / (t1 - t0)
        track[inside, :2] = at + _minjerk(u)[:, None] * (to - at)
        track[inside, 2] = ANKLE_Z_M + lift_m * np.sin(np.pi * u) ** 2
        track[t > t1, :2] = to
        at = to
    return track


def _leg_ik(root, hips_rot, ankle, hip_offset):
    """Thigh (x, y), knee (x) and ankle (x) angles (deg, ``(T, 3)`` rows x, y, z) putting the ankle
    at ``ankle`` (m), knee forward, the foot level."""
    hip = root + np.einsum("tij,j->ti", hips_rot, hip_offset)
    d = np.einsum("tji,tj->ti", hips_rot, ankle - hip)  # in the hips' frame
    length = np.clip(np.linalg.norm(d, axis=1), abs(THIGH_M - SHANK_M) + 1e-3, THIGH_M + SHANK_M - 1e-4)
    d = d / np.linalg.norm(d, axis=1, keepdims=True) * length[:, None]
    kappa = np.arccos(np.clip((length ** 2 - THIGH_M ** 2 - SHANK_M ** 2) / (2 * THIGH_M * SHANK_M), -1, 1))
    vy, vz = SHANK_M * np.sin(kappa), -THIGH_M - SHANK_M * np.cos(kappa)
    beta = np.arcsin(np.clip(d[:, 0] / vz, -1, 1))
    alpha = np.arctan2(d[:, 2], d[:, 1]) - np.arctan2(vz * np.cos(beta), vy)
    alpha = (alpha + np.pi) % (2 * np.pi) - np.pi
    zeros = np.zeros_like(kappa)
    up = np.rad2deg(np.stack([alpha, beta, zeros], axis=1))
    knee = np.rad2deg(np.stack([kappa, zeros, zeros], axis=1))
    foot = np.rad2deg(np.stack([-(alpha + kappa), zeros, zeros], axis=1))
    return up, knee, foot


def _arms_while_walking(rot_zxy, t, index, starts, ends, plants_at, styles, rng):
    """Replace the arms of the ``swing`` and ``carry`` walks: from the pose the hold leaves to the
    pose of the next hold (minimum jerk), plus, swinging, a pendulum swing with the steps."""
    dofs = [(f"{side}{j}", ax) for side in ("Left", "Right") for j, ax in
            (("Arm", "x"), ("Arm", "y"), ("Arm", "z"), ("ForeArm", "z"))]
    cols = [(index[j], AXIS[a]) for j, a in dofs]
    zxy = {0: 1, 1: 2, 2: 0}  # (x, y, z) index -> column of the ZXY rows
    for a, b, plants, style in zip(starts, ends, plants_at, styles):
        if style == "dance":
            continue
        inside = (t >= a) & (t <= b)
        ia, ib = int(np.searchsorted(t, a)), min(int(np.searchsorted(t, b)), t.size - 1)
        # carried: the arms reach the next hold's pose early in the walk and keep it (hands still)
        reach = (b - a) * (1.0 if style == "swing" else rng.uniform(0.25, 0.45))
        u = _minjerk((t[inside] - a) / max(reach, 1e-3))
        amp = rng.uniform(15.0, 35.0) if style == "swing" else 0.0
        step_iv = float(np.median(np.diff(plants))) if plants.size > 1 else b - a
        env = np.sin(np.pi * np.clip((t[inside] - a) / max(b - a, 1e-3), 0, 1)) ** 2
        phase = np.pi * (t[inside] - plants[0]) / step_iv  # one swing each way per step, still at the plants
        for n, (j, ax) in enumerate(cols):
            c = zxy[ax]
            v0, v1 = rot_zxy[ia, j, c], rot_zxy[ib, j, c]
            value = v0 + u * (v1 - v0)
            if ax == 0 and n < 4:  # shoulder swing, the two arms in counter-phase
                value = value + amp * env * np.cos(phase)
            elif ax == 0:
                value = value - amp * env * np.cos(phase)
            rot_zxy[inside, j, c] = value

"""A second, deliberately different dancer generator: minimum-jerk movements between holds.

:mod:`.dancer` moves every joint group through poses on the way (Hermite splines through via
poses, a hand always faster than :data:`~.dancer.HAND_VIA_MIN_MPS`). This generator knows nothing
of that: between two holds each joint group, and the root over the floor, makes ONE smooth
minimum-jerk movement (Flash & Hogan 1985: ``x(tau) = a + (b - a)(10 tau^3 - 15 tau^4 + 6 tau^5)``,
zero velocity and acceleration at both ends) from the pose of one hold to the next, so speeds
rise and fall once per movement, slow over long spans and fast over short ones; the holds have
varying lengths (:data:`HOLD_RANGE_S`) and are centred on the key beats, which are the true key
poses. Another overall speed level scales how far each movement goes (``speed``). Smooth tremor
(:func:`.dancer.smooth_noise`, defined in continuous time) is added on angles and root.
"""

from __future__ import annotations

import numpy as np

from .dancer import AXIS, GROUPS, HIPS_HEIGHT_M, SKELETON, SynthTake, smooth_noise

#: Range (s) of the hold lengths, drawn per key pose (at most :data:`HOLD_SHARE` of the spans
#: next to it, so that every movement lasts at least the rest).
HOLD_RANGE_S = (0.25, 0.8)
HOLD_SHARE = 0.6
#: Share of the way from the current pose to a fresh random pose that one movement goes, at speed 1.
STEP_SHARE = 0.7
#: Root travel per movement (m at speed 1, a random direction), within :data:`FLOOR_M` of the centre.
ROOT_STEP_M = 0.6
FLOOR_M = 1.2
#: Tremor: std of the smooth noise on angles (deg) and on the root (m).
NOISE_DEG = 0.15
NOISE_M = 0.0015


def minimum_jerk(tau: np.ndarray) -> np.ndarray:
    """Normalised minimum-jerk position profile ``s(tau)``, 0 -> 1 for ``tau`` in [0, 1] (clipped)."""
    tau = np.clip(tau, 0.0, 1.0)
    return tau ** 3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)


def _hold_spans(beats: np.ndarray, keys: np.ndarray, rng: np.random.Generator, duration_s: float) -> np.ndarray:
    """``(n_key, 2)`` start and end (s) of each hold, centred on its key beat."""
    centres = beats[keys]
    room = np.diff(np.concatenate([[0.0], centres, [duration_s]]))  # span before each key, and after the last
    limit = HOLD_SHARE * np.minimum(room[:-1], room[1:])
    hold = np.minimum(rng.uniform(*HOLD_RANGE_S, centres.size), limit)
    return np.stack([centres - hold / 2, centres + hold / 2], axis=1)


def _piecewise(times: np.ndarray, spans: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """Values ``(T, dims)``: ``poses[k + 1]`` during hold k, minimum-jerk from each pose to the next.

    ``poses`` has ``n_key + 2`` rows: the pose at time 0, one per hold, and the pose the take ends
    in (reached at its last frame).
    """
    end_s = times[-1] if times.size else 0.0
    starts = np.concatenate([[0.0], spans[:, 0], [end_s]])  # pose k is held from starts[k] to ends[k]
    ends = np.concatenate([[0.0], spans[:, 1], [end_s]])
    k = np.clip(np.searchsorted(starts, times, side="right") - 1, 0, poses.shape[0] - 2)
    tau = (times - ends[k]) / np.maximum(starts[k + 1] - ends[k], 1e-9)  # <= 0 inside hold k
    return poses[k] + (poses[k + 1] - poses[k]) * minimum_jerk(tau)[:, None]


def minimum_jerk_dance(beat_times_s: np.ndarray, key_beats: np.ndarray, *, duration_s: float, fps: float,
                       seed: int = 0, speed: float = 1.0) -> SynthTake:
    """Render the minimum-jerk dancer at ``fps`` (see the module docstring).

    Parameters
    ----------
    beat_times_s : np.ndarray [shape=(n_beats,)], s
    key_beats : np.ndarray [shape=(n_key,), int], indices of the held beats (the true key poses)
    duration_s : float, s, the take's length
    fps : float > 0
    seed : int, the same seed gives the same dance at any ``fps``
    speed : float > 0, overall speed level: how far each movement goes (1 = :data:`STEP_SHARE`)
    """
    rng = np.random.default_rng([seed, 1985])
    names = tuple(s[0] for s in SKELETON)
    index = {n: i for i, n in enumerate(names)}
    parents = tuple(-1 if s[1] is None else index[s[1]] for s in SKELETON)
    offsets = np.array([s[2] for s in SKELETON], dtype=float)
    times = np.arange(int(round(duration_s * fps))) / fps
    spans = _hold_spans(np.asarray(beat_times_s, float), np.asarray(key_beats, int), rng, duration_s)
    n_poses = spans.shape[0] + 2  # the start, one per hold, the end
    share = min(STEP_SHARE * speed, 1.0)

    rot_xyz = np.zeros((times.size, len(names), 3))
    for dofs in GROUPS.values():
        lo = np.array([d[2] for d in dofs], dtype=float)
        hi = np.array([d[3] for d in dofs], dtype=float)
        poses = np.empty((n_poses, lo.size))
        poses[0] = rng.uniform(lo, hi)
        for k in range(1, n_poses):  # a part of the way to a fresh random pose
            poses[k] = poses[k - 1] + share * (rng.uniform(lo, hi) - poses[k - 1])
        values = _piecewise(times, spans, poses)
        values += smooth_noise(rng, times, duration_s, lo.size, NOISE_DEG)
        for i, (joint, axis, _lo, _hi) in enumerate(dofs):
            rot_xyz[:, index[joint], AXIS[axis]] = values[:, i]

    floor = np.zeros((n_poses, 3))
    floor[:, 2] = HIPS_HEIGHT_M - rng.uniform(0.0, 0.06, n_poses) * min(speed, 1.5)  # knees bend a little
    for k in range(1, n_poses):
        step = rng.normal(size=2)
        step *= ROOT_STEP_M * speed * rng.uniform(0.5, 1.5) / np.linalg.norm(step)
        floor[k, :2] = np.clip(floor[k - 1, :2] + step, -FLOOR_M, FLOOR_M)
    root = _piecewise(times, spans, floor) + smooth_noise(rng, times, duration_s, 3, NOISE_M)
    rotations = rot_xyz[..., [2, 0, 1]]  # (x, y, z) -> BVH channel order Z, X, Y
    return SynthTake(fps=float(fps), joint_names=names, parents=parents, offsets_m=offsets,
                     rotations_euler_deg=rotations, root_positions_m=root)

"""Takes unlike our own defaults: travel, other proportions and joint names, Kinect-like capture.

Each function takes a :class:`~.dancer.SynthTake` (or its positions) and returns a new one, seeded,
so that the scenarios of :mod:`.scenarios` can model what real takes look like without changing
the dancer of the existing scenarios:

- :func:`travel`: the whole dancer drifts along a slowly curving path across the floor (a couple
  moving down the line of dance); holds stay holds relative to that path.
- :func:`reproportion`: other limb and trunk lengths (a different dancer).
- :func:`mixamo_names`: Mixamo's joint names (``mixamorig:LeftHand``, ...).
- :func:`kinect_capture`: jitter on hands, knees and feet (13-30 mm per sample), single-sample
  jumps of up to 0.5 m and untracked frames (NaN), like the Kinect salsa take of
  ``../shared/data`` (its README).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.integrate import cumulative_trapezoid

from .dancer import SynthTake

#: Joints whose offsets scale with the arms, legs and trunk in :func:`reproportion` (by prefix).
_ARM = ("LeftArm", "LeftForeArm", "LeftHand", "LeftHandIndex1", "RightArm", "RightForeArm", "RightHand",
        "RightHandIndex1")
_LEG = ("LeftLeg", "LeftFoot", "LeftToeBase", "RightLeg", "RightFoot", "RightToeBase")
_TRUNK = ("Spine", "Spine1", "Neck", "Head", "LeftShoulder", "RightShoulder")
#: Roles jittered by :func:`kinect_capture` (the waist, hips and torso are steadier in a Kinect take).
JITTERED_ROLES = ("hand_l", "hand_r", "foot_l", "foot_r", "knee_l", "knee_r", "elbow_l", "elbow_r",
                  "toe_l", "toe_r")


def travel(take: SynthTake, *, speed_mps: float, start_s: float = 0.0, seed: int = 0) -> SynthTake:
    """The take drifting at ``speed_mps`` along a slowly curving path, from ``start_s`` on.

    The heading turns by up to 40 degrees over ~20 s; the drift eases in over one second.
    """
    rng = np.random.default_rng([seed, 4409])
    t = np.arange(take.n_frames) / take.fps
    heading = rng.uniform(0, 2 * np.pi) + np.deg2rad(40.0) * np.sin(2 * np.pi * t / 20.0 + rng.uniform(0, 6.3))
    ease = np.clip(t - start_s, 0.0, 1.0)
    ease = ease * ease * (3 - 2 * ease)  # smoothstep: no jerk at the start
    vel = speed_mps * ease[:, None] * np.stack([np.cos(heading), np.sin(heading)], axis=1)  # m/s
    root = take.root_positions_m.copy()
    root[:, :2] += cumulative_trapezoid(vel, t, axis=0, initial=0.0)  # m/s * s = m
    return dataclasses.replace(take, root_positions_m=root)


def reproportion(take: SynthTake, *, arms: float = 1.0, legs: float = 1.0, trunk: float = 1.0) -> SynthTake:
    """Another dancer's proportions: arm, leg and trunk offsets scaled (the hips stay on the legs)."""
    offsets = take.offsets_m.copy()
    for j, name in enumerate(take.joint_names):
        base = name.split(":")[-1]
        offsets[j] *= arms if base in _ARM else legs if base in _LEG else trunk if base in _TRUNK else 1.0
    root = take.root_positions_m.copy()
    root[:, 2] *= legs
    return dataclasses.replace(take, offsets_m=offsets, root_positions_m=root)


def mixamo_names(take: SynthTake) -> SynthTake:
    """The same take with Mixamo's joint names (``mixamorig:`` prefix, hip joints ``*HipJoint``)."""
    rename = {n: "mixamorig:" + n.replace("LHipJoint", "LeftHipJoint").replace("RHipJoint", "RightHipJoint")
              for n in take.joint_names}
    return dataclasses.replace(
        take, joint_names=tuple(rename[n] for n in take.joint_names),
        role_joints={r: rename[j] for r, j in take.role_joints.items()},
        end_sites_m={rename[j]: off for j, off in take.end_sites_m.items()})


def kinect_capture(positions: dict, *, fps: float, seed: int = 0, jitter_m=(0.013, 0.03),
                   jumps_per_min: float = 20.0, max_jump_m: float = 0.5,
                   gaps_s=((0.0, 3.5),), gap_every_s: float = 15.0) -> dict:
    """Kinect-like capture of clean positions ``role -> (T, 3)`` metres (a new dict, seeded).

    Parameters
    ----------
    jitter_m : (low, high), per-role std (m) of white jitter on :data:`JITTERED_ROLES`
    jumps_per_min : single-sample jumps per minute per jittered role, 0.1..``max_jump_m`` m
    gaps_s : (start, end) spans (s) where every role is NaN (untracked, e.g. before tracking starts)
    gap_every_s : plus one single untracked frame about every this many seconds
    """
    rng = np.random.default_rng([seed, 2011])
    n = next(iter(positions.values())).shape[0]
    out = {}
    for role, arr in positions.items():
        arr = np.array(arr, dtype=float)
        if role in JITTERED_ROLES:
            arr += rng.normal(0.0, rng.uniform(*jitter_m), size=arr.shape)
            n_jumps = rng.poisson(jumps_per_min * n / fps / 60.0)
            idx = rng.integers(0, n, n_jumps)
            direction = rng.normal(size=(n_jumps, 3))
            direction /= np.linalg.norm(direction, axis=1, keepdims=True)
            arr[idx] += direction * rng.uniform(0.1, max_jump_m, (n_jumps, 1))
        out[role] = arr
    t = np.arange(n) / fps
    untracked = np.zeros(n, dtype=bool)
    for a, b in gaps_s:
        untracked |= (t >= a) & (t < b)
    if gap_every_s > 0:
        untracked[rng.integers(0, n, max(1, int(n / fps / gap_every_s)))] = True
    for arr in out.values():
        arr[untracked] = np.nan
    return out

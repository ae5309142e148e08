"""A seeded synthetic dancer with known key poses: a BVH-like skeleton driven by joint angles.

The skeleton is CMU-like (25 joints, ``Hips`` root), offsets in metres with z up, the dancer facing
-y with its left side at +x. Joint angles move smoothly between random poses (cubic Hermite
splines: zero velocity where the dancer holds still, non-zero through the poses passed on the way)
and HOLD STILL around the chosen beats, which are the true key poses. The root travels and bobs
between holds. Between two stops every group passes a pose on the way (a knot is added when two
stops follow each other directly), and a hand passing a pose moves at least
:data:`HAND_VIA_MIN_MPS` relative to its shoulder, so the speed of each part peaks well above
``KeyPoseParams.max_speed_mps`` between successive stops, as the paper's criterion 2 (§3.2.2)
expects of a dancer moving from one key pose to the next. A little smooth noise (defined in continuous
time, so every frame rate samples the same motion) stands in for tremor and marker noise.

Rotations are Euler angles in degrees in BVH channel order ``Zrotation Xrotation Yrotation``
(``ROTATION_ORDER = "ZXY"``, as in CMU BVH files): ``R_local = Rz @ Rx @ Ry``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicHermiteSpline, CubicSpline

from dance_keypose.core.rotations import euler_to_matrix
from dance_keypose.core.rotations import forward_kinematics as core_forward_kinematics

#: BVH channel order of the rotations (``rotations_euler_deg[..., 0]`` is Z, ``1`` X, ``2`` Y).
ROTATION_ORDER = "ZXY"

#: (name, parent, offset from the parent in metres, z up). Dancer faces -y, left is +x.
SKELETON = (
    ("Hips", None, (0.0, 0.0, 0.0)),
    ("LHipJoint", "Hips", (0.05, 0.0, -0.05)),
    ("LeftUpLeg", "LHipJoint", (0.04, 0.0, 0.0)),
    ("LeftLeg", "LeftUpLeg", (0.0, 0.0, -0.42)),
    ("LeftFoot", "LeftLeg", (0.0, 0.0, -0.40)),
    ("LeftToeBase", "LeftFoot", (0.0, -0.12, -0.06)),
    ("RHipJoint", "Hips", (-0.05, 0.0, -0.05)),
    ("RightUpLeg", "RHipJoint", (-0.04, 0.0, 0.0)),
    ("RightLeg", "RightUpLeg", (0.0, 0.0, -0.42)),
    ("RightFoot", "RightLeg", (0.0, 0.0, -0.40)),
    ("RightToeBase", "RightFoot", (0.0, -0.12, -0.06)),
    ("Spine", "Hips", (0.0, 0.0, 0.10)),
    ("Spine1", "Spine", (0.0, 0.0, 0.22)),
    ("Neck", "Spine1", (0.0, 0.0, 0.20)),
    ("Head", "Neck", (0.0, 0.0, 0.10)),
    ("LeftShoulder", "Spine1", (0.03, 0.0, 0.17)),
    ("LeftArm", "LeftShoulder", (0.15, 0.0, 0.0)),
    ("LeftForeArm", "LeftArm", (0.28, 0.0, 0.0)),
    ("LeftHand", "LeftForeArm", (0.25, 0.0, 0.0)),
    ("LeftHandIndex1", "LeftHand", (0.08, 0.0, 0.0)),
    ("RightShoulder", "Spine1", (-0.03, 0.0, 0.17)),
    ("RightArm", "RightShoulder", (-0.15, 0.0, 0.0)),
    ("RightForeArm", "RightArm", (-0.28, 0.0, 0.0)),
    ("RightHand", "RightForeArm", (-0.25, 0.0, 0.0)),
    ("RightHandIndex1", "RightHand", (-0.08, 0.0, 0.0)),
)

#: End sites (BVH ``End Site``) of the leaf joints, metres.
END_SITES = {
    "LeftToeBase": (0.0, -0.05, 0.0), "RightToeBase": (0.0, -0.05, 0.0),
    "Head": (0.0, 0.0, 0.15),
    "LeftHandIndex1": (0.04, 0.0, 0.0), "RightHandIndex1": (-0.04, 0.0, 0.0),
}

#: Body role -> joint of :data:`SKELETON` (roles of :mod:`dance_keypose.core.body`).
ROLE_JOINTS = {
    "waist": "Hips", "hip_l": "LeftUpLeg", "hip_r": "RightUpLeg",
    "hand_l": "LeftHand", "hand_r": "RightHand", "foot_l": "LeftFoot", "foot_r": "RightFoot",
    "head": "Head", "neck": "Neck", "chest": "Spine1",
    "shoulder_l": "LeftArm", "shoulder_r": "RightArm", "elbow_l": "LeftForeArm", "elbow_r": "RightForeArm",
    "knee_l": "LeftLeg", "knee_r": "RightLeg", "toe_l": "LeftToeBase", "toe_r": "RightToeBase",
}

#: Standing height of the Hips joint, metres.
HIPS_HEIGHT_M = 0.95

#: Index of a rotation axis in an (x, y, z) row.
AXIS = {"x": 0, "y": 1, "z": 2}

#: Groups of degrees of freedom moved together: (joint, axis, low_deg, high_deg).
GROUPS = {
    "arm_l": (("LeftArm", "y", 5, 85), ("LeftArm", "z", -75, 25), ("LeftArm", "x", -30, 30),
              ("LeftForeArm", "z", -110, 0), ("LeftHand", "y", -25, 25)),
    "arm_r": (("RightArm", "y", -85, -5), ("RightArm", "z", -25, 75), ("RightArm", "x", -30, 30),
              ("RightForeArm", "z", 0, 110), ("RightHand", "y", -25, 25)),
    "leg_l": (("LeftUpLeg", "x", -35, 10), ("LeftUpLeg", "y", -20, 5), ("LeftLeg", "x", 0, 50),
              ("LeftFoot", "x", -15, 15)),
    "leg_r": (("RightUpLeg", "x", -35, 10), ("RightUpLeg", "y", -5, 20), ("RightLeg", "x", 0, 50),
              ("RightFoot", "x", -15, 15)),
    "trunk": (("Spine", "x", -12, 12), ("Spine", "y", -8, 8), ("Spine1", "z", -20, 20),
              ("Neck", "x", -10, 10), ("Head", "z", -25, 25)),
    "root_r": (("Hips", "z", -45, 45), ("Hips", "x", -5, 5)),
}

#: Typical speed (norm over the group's degrees of freedom, deg/s) while passing a pose on the way.
GROUP_SPEED_DPS = {"arm_l": 180.0, "arm_r": 180.0, "leg_l": 50.0, "leg_r": 50.0, "trunk": 25.0,
                   "root_r": 30.0}
#: Share of each degree of freedom in a group's velocity (default 1): how far the angle moves the
#: end effector. The upper-arm twist (x) and the wrist barely move the hand joint, so a hand passing
#: a pose on the way is driven mostly by the shoulder and the elbow and always moves fast.
DOF_WEIGHTS = {"arm_l": (1.0, 1.0, 0.4, 0.6, 0.1), "arm_r": (1.0, 1.0, 0.4, 0.6, 0.1)}
#: Lowest speed (m/s) of a hand relative to its shoulder while it passes a pose on the way: the
#: motion between two stops always peaks well above ``KeyPoseParams.max_speed_mps`` (paper §3.2.2,
#: criterion 2), as a dancer's hands do between key poses.
HAND_VIA_MIN_MPS = 1.1
#: Length (s) of the hands' pause at a dip (``DancePlan.dips``): a stop off the beat while the
#: body travels on.
DIP_HOLD_S = 0.1
#: Typical root speed over the floor (m/s) while passing a pose on the way.
ROOT_SPEED_MPS = 1.0
#: Typical vertical root speed (m/s) of the bobbing.
ROOT_BOB_MPS = 0.08


@dataclass(frozen=True)
class SynthTake:
    """One synthetic take: skeleton, per-frame rotations and root translation.

    Attributes
    ----------
    fps : float
    joint_names : tuple[str, ...]  (J,)
    parents : tuple[int, ...]  (J,), -1 for the root
    offsets_m : np.ndarray [shape=(J, 3)], metres, z up
    rotations_euler_deg : np.ndarray [shape=(T, J, 3)], degrees, channel order ``rotation_order``
    root_positions_m : np.ndarray [shape=(T, 3)], metres (position of the root joint)
    role_joints : dict role -> joint name
    rotation_order : str, ``"ZXY"``: ``R_local = Rz @ Rx @ Ry``
    end_sites_m : dict joint name -> end-site offset (metres)
    """

    fps: float
    joint_names: tuple
    parents: tuple
    offsets_m: np.ndarray
    rotations_euler_deg: np.ndarray
    root_positions_m: np.ndarray
    role_joints: dict = field(default_factory=lambda: dict(ROLE_JOINTS))
    rotation_order: str = ROTATION_ORDER
    end_sites_m: dict = field(default_factory=lambda: dict(END_SITES))

    @property
    def n_frames(self) -> int:
        return int(self.root_positions_m.shape[0])

    @property
    def duration_s(self) -> float:
        return self.n_frames / self.fps

    def joint_positions(self) -> np.ndarray:
        """World positions of every joint by forward kinematics, ``(T, J, 3)`` metres."""
        return forward_kinematics(self.offsets_m, self.parents, self.rotations_euler_deg,
                                  self.root_positions_m)

    def positions(self) -> dict:
        """World positions per body role, ``role -> (T, 3)`` metres, z up."""
        pos = self.joint_positions()
        index = {n: i for i, n in enumerate(self.joint_names)}
        return {role: pos[:, index[j]].copy() for role, j in self.role_joints.items()}


def euler_zxy_to_matrix(euler_deg: np.ndarray) -> np.ndarray:
    """``(..., 3)`` angles (Z, X, Y) in degrees -> ``(..., 3, 3)`` matrices ``Rz @ Rx @ Ry``.

    The core's :func:`~dance_keypose.core.rotations.euler_to_matrix` with Blender's order ``"YXZ"``
    (Y applied first), the same maths the Blender reader uses on a BVH import.
    """
    a = np.deg2rad(np.asarray(euler_deg, dtype=float))
    return euler_to_matrix(a[..., [1, 2, 0]], "YXZ")


def forward_kinematics(offsets_m: np.ndarray, parents, rotations_euler_deg: np.ndarray,
                       root_positions_m: np.ndarray) -> np.ndarray:
    """Joint world positions ``(T, J, 3)`` from BVH-style local rotations (parents before children).

    Each joint's local transform is its rest offset (the root's plus its position) and its rotation;
    the chain is :func:`dance_keypose.core.rotations.forward_kinematics`.
    """
    rot = euler_zxy_to_matrix(rotations_euler_deg)  # (T, J, 3, 3)
    n_frames, n_joints = rot.shape[:2]
    local = np.zeros((n_frames, n_joints, 4, 4))
    local[..., :3, :3] = rot
    local[..., :3, 3] = offsets_m
    local[..., 3, 3] = 1.0
    for j, p in enumerate(parents):
        if p < 0:
            local[:, j, :3, 3] += root_positions_m
    glob = core_forward_kinematics([local[:, j] for j in range(n_joints)], list(parents))
    return np.stack([g[:, :3, 3] for g in glob], axis=1)


@dataclass(frozen=True)
class DancePlan:
    """How a take is danced; every time in seconds.

    Attributes
    ----------
    beat_times_s : (n_beats,) beats of the music
    key_beats : (n_key,) indices into ``beat_times_s`` of the true key poses
    hold_s : duration of the stillness centred on each key pose
    duration_s : length of the take
    stagger_s : per key pose and group, the group's stop is shifted by U(-stagger_s, stagger_s)
    drift : {key index: group} groups that keep drifting slowly through that key pose (missteps)
    false_stops : {beat index: hold seconds} non-key beats where arms and trunk stop while the
        root keeps travelling (the CM moves)
    feet_stops : {beat index: hold seconds} non-key beats where the legs and the root stop (both
        feet and the CM still) while the arms keep moving: one moving component, no key pose
    dips : times where both hands pause for ``DIP_HOLD_S`` (arms and trunk still) while the body
        travels on
    noise_deg, noise_m : standard deviation of the smooth noise on angles and on the root
    """

    beat_times_s: np.ndarray
    key_beats: np.ndarray
    hold_s: float
    duration_s: float
    stagger_s: float = 0.0
    drift: dict = field(default_factory=dict)
    false_stops: dict = field(default_factory=dict)
    feet_stops: dict = field(default_factory=dict)
    dips: tuple = ()
    noise_deg: float = 0.12
    noise_m: float = 0.0012
    #: speed of a drifting group (deg/s in its degrees of freedom)
    drift_speed: dict = field(default_factory=lambda: {"arm_l": 90.0, "arm_r": 90.0, "leg_l": 60.0,
                                                       "leg_r": 60.0})
    #: overall speed level between holds: scales every group's speed, the hands' least speed and the root's
    speed_scale: float = 1.0
    #: typical root speed over the floor while passing a pose (m/s, before ``speed_scale``)
    root_speed_mps: float = ROOT_SPEED_MPS
    #: the dancer stands still from 0 to ``standing_s`` (before the music starts)
    standing_s: float = 0.0


def _group_knots(plan: DancePlan, group: str, lo: np.ndarray, hi: np.ndarray, speed: float,
                 rng: np.random.Generator, offsets: np.ndarray, pull: float = 0.6):
    """Knot times, values and velocities of one group (values in the group's units).

    Velocities are chosen first -- zero where the group holds still, a slowly turning direction
    of about ``speed`` where it passes a pose on the way -- and the values follow by the
    trapezoid rule, which makes the Hermite velocity linear between knots: no accidental stops.
    """
    beats = plan.beat_times_s
    key_set = {int(k): i for i, k in enumerate(plan.key_beats)}
    upper_body = group in ("arm_l", "arm_r", "trunk", "root_r")  # hands still in the body frame
    lower_body = group in ("leg_l", "leg_r", "root_r", "root_t")  # feet still in the world
    # (time, kind, hold id): the two knots of one hold share an id
    specs: list[tuple[float, str, int]] = [(0.0, "via", -1)]
    if plan.standing_s > 0:  # standing still before the music
        specs = [(0.0, "stop", -2), (plan.standing_s, "stop", -2)]
    for b, t_b in enumerate(beats):
        if b in key_set:
            k = key_set[b]
            c = t_b + offsets[k]
            kind = "drift" if plan.drift.get(k) == group else "stop"
            specs += [(c - plan.hold_s / 2, kind, b), (c + plan.hold_s / 2, kind, b)]
        elif (upper_body and b in plan.false_stops) or (lower_body and b in plan.feet_stops):
            h2 = (plan.false_stops[b] if upper_body and b in plan.false_stops else plan.feet_stops[b]) / 2
            specs += [(t_b - h2, "stop", b), (t_b + h2, "stop", b)]
        else:
            specs.append((t_b, "via", -1))
    if group in ("arm_l", "arm_r", "trunk"):  # a short pause of the hands in the body frame
        for i, t in enumerate(plan.dips):
            specs += [(float(t) - DIP_HOLD_S / 2, "stop", len(beats) + i),
                      (float(t) + DIP_HOLD_S / 2, "stop", len(beats) + i)]
    specs.append((plan.duration_s, "via", -1))
    specs.sort(key=lambda kn: kn[0])
    kept = [specs[0]]
    for kn in specs[1:]:
        if kn[0] - kept[-1][0] > 1e-3:
            if kn[1] != "via" and kept[-1][1] != "via" and kn[2] != kept[-1][2]:
                # two stops with nothing between: pass a pose on the way, so that the speed peaks
                # between them (paper §3.2.2, criterion 2: successive stops are separated by a maximum)
                kept.append((0.5 * (kept[-1][0] + kn[0]), "via", -1))
            kept.append(kn)
    dims = lo.size
    weights = np.asarray(DOF_WEIGHTS.get(group, np.ones(dims)), dtype=float)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    t = np.array([kn[0] for kn in kept])
    y = np.zeros((t.size, dims))
    v = np.zeros((t.size, dims))
    y[0] = lo + (hi - lo) * rng.random(dims)
    direction = rng.normal(size=dims)
    direction /= np.linalg.norm(direction)
    for i, (_t, kind, _hold) in enumerate(kept):
        if i > 0:
            back = -(y[i - 1] - centre) / half  # towards the middle of the range
            direction = direction + 0.9 * rng.normal(size=dims) / np.sqrt(dims) + pull * back
            direction /= np.linalg.norm(direction)
        if kind == "via":
            weighted = direction * weights
            v[i] = weighted / np.linalg.norm(weighted) * speed * rng.uniform(0.85, 1.25)
            if group in ("arm_l", "arm_r") and i > 0:
                y_at = y[i - 1] + 0.5 * (v[i - 1] + v[i]) * (t[i] - t[i - 1])
                hand_mps = np.linalg.norm(_hand_jacobian(group, y_at) @ v[i])
                hand_min_mps = HAND_VIA_MIN_MPS * plan.speed_scale
                if hand_mps < hand_min_mps:  # at most 2.5x: no flailing when the arm is near a singular pose
                    v[i] *= min(hand_min_mps / max(hand_mps, 1e-6), 2.5)
        elif kind == "drift":
            v[i] = v[i - 1] if i > 0 and kept[i - 1][1] == "drift" else direction * plan.drift_speed[group]
        if i > 0:
            y[i] = y[i - 1] + 0.5 * (v[i - 1] + v[i]) * (t[i] - t[i - 1])  # trapezoid rule
    return t, y, v


def _hand_in_shoulder(group: str, values_deg: np.ndarray) -> np.ndarray:
    """Position (m) of the hand joint in the frame of its shoulder (``LeftArm``/``RightArm``)."""
    side = "Left" if group == "arm_l" else "Right"
    offsets = {name: np.asarray(off, dtype=float) for name, _parent, off in SKELETON}
    angles = {joint: np.zeros(3) for joint in (f"{side}Arm", f"{side}ForeArm")}
    for (joint, axis, _lo, _hi), value in zip(GROUPS[group], values_deg):
        if joint in angles:
            angles[joint][AXIS[axis]] = value
    r_arm, r_fore = (euler_zxy_to_matrix(angles[j][[2, 0, 1]]) for j in (f"{side}Arm", f"{side}ForeArm"))
    return r_arm @ (offsets[f"{side}ForeArm"] + r_fore @ offsets[f"{side}Hand"])


def _hand_jacobian(group: str, values_deg: np.ndarray, step_deg: float = 0.01) -> np.ndarray:
    """d(hand position)/d(group angles), ``(3, dims)`` m/deg, by central differences."""
    cols = []
    for k in range(values_deg.size):
        e = np.zeros(values_deg.size)
        e[k] = step_deg
        cols.append((_hand_in_shoulder(group, values_deg + e) - _hand_in_shoulder(group, values_deg - e))
                    / (2 * step_deg))
    return np.stack(cols, axis=1)


def smooth_noise(rng: np.random.Generator, times_s: np.ndarray, duration_s: float, dims: int,
                 std: float, rate_hz: float = 12.0) -> np.ndarray:
    """Smooth noise sampled at ``times_s``: cubic spline through N(0, std) values at ``rate_hz``."""
    n = int(np.ceil(duration_s * rate_hz)) + 2
    grid = np.arange(n) / rate_hz
    values = rng.normal(0.0, std, size=(n, dims))
    return CubicSpline(grid, values, axis=0)(times_s)


def dance(plan: DancePlan, *, fps: float, seed: int = 0) -> SynthTake:
    """Render ``plan`` at ``fps`` frames per second into a :class:`SynthTake`.

    The motion is defined in continuous time from ``seed`` alone, so different ``fps`` sample the
    same dance.
    """
    rng = np.random.default_rng(seed)
    names = tuple(s[0] for s in SKELETON)
    index = {n: i for i, n in enumerate(names)}
    parents = tuple(-1 if s[1] is None else index[s[1]] for s in SKELETON)
    offsets = np.array([s[2] for s in SKELETON], dtype=float)
    n_frames = int(round(plan.duration_s * fps))
    times = np.arange(n_frames) / fps
    n_key = len(plan.key_beats)

    rot_xyz = np.zeros((n_frames, len(names), 3))
    for group in ("arm_l", "arm_r", "leg_l", "leg_r", "trunk", "root_r"):
        dofs = GROUPS[group]
        lo = np.array([d[2] for d in dofs], dtype=float)
        hi = np.array([d[3] for d in dofs], dtype=float)
        offsets_k = rng.uniform(-plan.stagger_s, plan.stagger_s, n_key) if plan.stagger_s > 0 else np.zeros(n_key)
        t, y, v = _group_knots(plan, group, lo, hi, GROUP_SPEED_DPS[group] * plan.speed_scale, rng, offsets_k)
        values = CubicHermiteSpline(t, y, v, axis=0)(times)
        values += smooth_noise(rng, times, plan.duration_s, len(dofs), plan.noise_deg)
        for i, (joint, axis, _lo, _hi) in enumerate(dofs):
            rot_xyz[:, index[joint], AXIS[axis]] = values[:, i]

    # root translation: travels over the floor within ~1.2 m of the centre, bobs by a few centimetres
    root = np.zeros((n_frames, 3))
    for lo, hi, speed, pull, cols in (
            (np.array([-1.2, -1.2]), np.array([1.2, 1.2]), plan.root_speed_mps * plan.speed_scale, 0.6, [0, 1]),
            (np.array([HIPS_HEIGHT_M - 0.05]), np.array([HIPS_HEIGHT_M]), ROOT_BOB_MPS * plan.speed_scale, 4.0,
             [2])):
        offsets_k = rng.uniform(-plan.stagger_s, plan.stagger_s, n_key) if plan.stagger_s > 0 else np.zeros(n_key)
        t, y, v = _group_knots(plan, "root_t", lo, hi, speed, rng, offsets_k, pull=pull)
        root[:, cols] = CubicHermiteSpline(t, y, v, axis=0)(times)
    root += smooth_noise(rng, times, plan.duration_s, 3, plan.noise_m)

    rotations = rot_xyz[..., [2, 0, 1]]  # (x, y, z) -> BVH channel order Z, X, Y
    return SynthTake(fps=float(fps), joint_names=names, parents=parents, offsets_m=offsets,
                     rotations_euler_deg=rotations, root_positions_m=root)

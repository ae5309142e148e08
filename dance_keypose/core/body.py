"""Body roles, the body-local frame at the waist, centre of mass and part speeds (paper §3.1, §3.2.1).

Positions are world metres, z up, one ``(n_frames, 3)`` array per role. Speeds are metres per
second: hands in the body-local frame (origin at the waist centre, x along the waist, z vertical,
y perpendicular to both, paper Fig. 4), feet and the centre of mass (CM) in world space.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.ndimage import gaussian_filter1d

from .errors import InvalidInputError

#: Roles every take must provide (waist centre, the hips for the waist axis, the end effectors).
REQUIRED_ROLES = ("waist", "hip_l", "hip_r", "hand_l", "hand_r", "foot_l", "foot_r")
#: Optional roles that refine the centre-of-mass estimate.
CM_ROLES = ("head", "neck", "chest", "shoulder_l", "shoulder_r", "elbow_l", "elbow_r",
            "knee_l", "knee_r", "toe_l", "toe_r")
ALL_ROLES = REQUIRED_ROLES + CM_ROLES

#: Speeds of takes below this frame rate are analysed on a finer grid (Hz), see :func:`part_speeds`.
ANALYSIS_RATE_HZ = 100.0

#: de Leva (1996), J. Biomech. 29(9):1223-1230, Table 4 (male): segment mass as a fraction of body
#: mass, and the CM position along the segment as a fraction from the proximal end point.
#: (name, mass fraction, proximal role, distal role, CM fraction from proximal)
DE_LEVA_1996_MALE = (
    ("head", 0.0694, "head", "head", 0.0),  # head joint stands in for the head CM
    ("trunk", 0.4346, "neck", "waist", 0.4486),  # cervicale -> mid-hip
    ("upper_arm_l", 0.0271, "shoulder_l", "elbow_l", 0.5772),
    ("upper_arm_r", 0.0271, "shoulder_r", "elbow_r", 0.5772),
    ("forearm_l", 0.0162, "elbow_l", "hand_l", 0.4574),
    ("forearm_r", 0.0162, "elbow_r", "hand_r", 0.4574),
    ("hand_l", 0.0061, "hand_l", "hand_l", 0.0),
    ("hand_r", 0.0061, "hand_r", "hand_r", 0.0),
    ("thigh_l", 0.1416, "hip_l", "knee_l", 0.4095),
    ("thigh_r", 0.1416, "hip_r", "knee_r", 0.4095),
    ("shank_l", 0.0433, "knee_l", "foot_l", 0.4459),
    ("shank_r", 0.0433, "knee_r", "foot_r", 0.4459),
    ("foot_l", 0.0137, "foot_l", "toe_l", 0.4415),  # ankle -> toe stands in for heel -> toe tip
    ("foot_r", 0.0137, "foot_r", "toe_r", 0.4415),
)

#: Stand-ins for a missing optional role, tried in order; a tuple of two roles means their midpoint.
_FALLBACKS: dict[str, tuple] = {
    "neck": ("chest", "head"),
    "head": ("neck",),
    "chest": ("neck",),
    "shoulder_l": ("neck", "chest"),
    "shoulder_r": ("neck", "chest"),
    "elbow_l": (("shoulder_l", "hand_l"),),
    "elbow_r": (("shoulder_r", "hand_r"),),
    "knee_l": (("hip_l", "foot_l"),),
    "knee_r": (("hip_r", "foot_r"),),
    "toe_l": ("foot_l",),
    "toe_r": ("foot_r",),
}


def validate_positions(positions: Mapping[str, np.ndarray], *, fps: float) -> tuple[dict, int]:
    """Check the roles, shapes, values and frame rate; return float arrays of the known roles.

    Parameters
    ----------
    positions : mapping role -> np.ndarray [shape=(n_frames, 3)]
        World positions in metres, z up. Unknown roles are ignored.
    fps : float > 0
        Frames per second.

    Returns
    -------
    arrays : dict role -> np.ndarray [shape=(n_frames, 3), float64]
    n_frames : int >= 2

    Raises
    ------
    InvalidInputError
        Missing required role, wrong shape, differing lengths, fewer than two frames, NaN/inf,
        or ``fps`` not a finite positive number.
    """
    try:
        fps_f = float(fps)
    except (TypeError, ValueError):
        raise InvalidInputError(f"fps must be a number > 0, got {fps!r}") from None
    if not np.isfinite(fps_f) or fps_f <= 0:
        raise InvalidInputError(f"fps must be a finite number > 0, got {fps!r}")
    if not isinstance(positions, Mapping):
        raise InvalidInputError(f"positions must be a mapping role -> (n_frames, 3) array, got {type(positions).__name__}")
    missing = [r for r in REQUIRED_ROLES if r not in positions]
    if missing:
        raise InvalidInputError(f"positions lack the required role(s) {missing}; required: {list(REQUIRED_ROLES)}")
    arrays: dict[str, np.ndarray] = {}
    n_frames = None
    for role in ALL_ROLES:
        if role not in positions:
            continue
        arr = np.asarray(positions[role], dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 3:
            raise InvalidInputError(f"positions[{role!r}] must have shape (n_frames, 3), got {arr.shape}")
        if n_frames is None:
            n_frames = arr.shape[0]
        elif arr.shape[0] != n_frames:
            raise InvalidInputError(f"positions[{role!r}] has {arr.shape[0]} frames, other roles have {n_frames}")
        if not np.all(np.isfinite(arr)):
            bad = int(np.argmax(~np.all(np.isfinite(arr), axis=1)))
            raise InvalidInputError(f"positions[{role!r}] contains NaN or inf (first at frame {bad})")
        arrays[role] = arr
    if n_frames is None or n_frames < 2:
        raise InvalidInputError(f"need at least two frames, got {n_frames}")
    return arrays, int(n_frames)


def body_frame(waist: np.ndarray, hip_l: np.ndarray, hip_r: np.ndarray) -> np.ndarray:
    """Rotation of the body-local frame (paper Fig. 4) per frame.

    x runs along the waist (left hip -> right hip, projected on the horizontal plane), z is vertical,
    y = z x x is perpendicular to the waist. Swapping left and right flips x and y, which leaves
    every speed unchanged.

    Parameters
    ----------
    waist, hip_l, hip_r : np.ndarray [shape=(n_frames, 3)], metres, z up

    Returns
    -------
    rot : np.ndarray [shape=(n_frames, 3, 3)]
        Columns are the local x, y, z axes in world coordinates; ``local = rot^T (p - waist)``.
    """
    del waist  # the origin does not enter the rotation
    x = hip_r - hip_l
    x = np.stack([x[:, 0], x[:, 1], np.zeros(len(x))], axis=1)
    norm = np.linalg.norm(x, axis=1, keepdims=True)
    degenerate = norm[:, 0] < 1e-9
    x = np.where(degenerate[:, None], np.array([1.0, 0.0, 0.0]), x / np.maximum(norm, 1e-12))
    z = np.broadcast_to(np.array([0.0, 0.0, 1.0]), x.shape)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=2)


def to_local(points: np.ndarray, waist: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """World points ``(n_frames, 3)`` into the body-local frame of :func:`body_frame`."""
    return np.einsum("tji,tj->ti", rot, points - waist)


def centre_of_mass(arrays: Mapping[str, np.ndarray]) -> tuple[np.ndarray, str]:
    """Whole-body centre of mass from the de Leva (1996) segment table over the roles present.

    Each segment's CM lies on the line from its proximal to its distal role at the tabulated
    fraction. A missing optional role is replaced by a stand-in (``_FALLBACKS``: e.g. a missing
    elbow by the shoulder-hand midpoint, a missing knee by the hip-foot midpoint, a missing neck by
    the chest or the head; stand-ins of stand-ins are allowed); with no upper-body role at all the
    top of the trunk sits at the waist. The stand-ins used are reported.

    Parameters
    ----------
    arrays : mapping role -> np.ndarray [shape=(n_frames, 3)], metres
        Must hold :data:`REQUIRED_ROLES`.

    Returns
    -------
    cm : np.ndarray [shape=(n_frames, 3)], metres
    method : str
        ``"de Leva 1996 (male), 14 segments"`` plus ``"; stand-ins: ..."`` when any were needed.
    """
    notes: list[str] = []
    cache: dict[str, np.ndarray] = {}

    def get(role: str) -> np.ndarray:
        if role in arrays:
            return arrays[role]
        if role not in cache:
            found = None
            for alt in _FALLBACKS.get(role, ()):
                if isinstance(alt, tuple):  # midpoint; its ends may be stand-ins themselves
                    found = 0.5 * (get(alt[0]) + get(alt[1]))
                    notes.append(f"{role}=mid({alt[0]},{alt[1]})")
                    break
                if alt in arrays:
                    found = arrays[alt]
                    notes.append(f"{role}={alt}")
                    break
            if found is None:  # no upper-body role at all: the top of the trunk is the waist
                notes.append(f"{role}=waist")
                found = arrays["waist"]
            cache[role] = found
        return cache[role]

    cm = np.zeros_like(arrays["waist"])
    total = 0.0
    for _name, mass, prox, dist, frac in DE_LEVA_1996_MALE:
        p = get(prox)
        point = p if frac == 0.0 else p + frac * (get(dist) - p)
        cm += mass * point
        total += mass
    cm /= total
    method = "de Leva 1996 (male), 14 segments"
    if notes:
        method += "; stand-ins: " + ", ".join(dict.fromkeys(notes))
    return cm, method


def velocity(points: np.ndarray, *, fps: float) -> np.ndarray:
    """Velocity ``(n_frames, 3)`` in m/s of a trajectory ``(n_frames, 3)`` in metres (central differences)."""
    return np.gradient(points, axis=0) * fps  # m/frame * frames/s = m/s


def upsample_factor(fps: float, *, min_rate_hz: float = ANALYSIS_RATE_HZ) -> int:
    """Integer factor that lifts ``fps`` to at least ``min_rate_hz`` (1 when it already is)."""
    return max(1, int(np.ceil(min_rate_hz / fps - 1e-9)))


def part_speeds(arrays: Mapping[str, np.ndarray], *, fps: float, sigma_s: float,
                upsample: int = 1) -> tuple[dict, str]:
    """Smoothed speeds of the parts of :data:`dance_keypose.core.params.PARTS` (§3.2.1).

    Positions are Gaussian-smoothed (sigma ``sigma_s`` seconds) before differentiation. Hands are
    measured in the body-local frame, feet and CM in world space.

    Parameters
    ----------
    arrays : mapping role -> np.ndarray [shape=(n_frames, 3)], metres
    fps : float > 0
    sigma_s : float >= 0, seconds
    upsample : int >= 1
        Evaluate the speeds on a grid ``upsample`` times finer (cubic interpolation of the
        velocities), so that minima and threshold crossings of a low-frame-rate take land where a
        high-frame-rate take of the same motion puts them. Sample ``k * upsample`` of the result is
        input frame ``k``.

    Returns
    -------
    speeds : dict part -> np.ndarray [shape=((n_frames - 1) * upsample + 1,)], m/s
        Parts ``hand_l, hand_r, foot_l, foot_r, cm``.
    cm_method : str
    """
    cm, method = centre_of_mass(arrays)  # linear in the positions: smoothing commutes with it
    roles = REQUIRED_ROLES
    # (K, T) contiguous rows: filtering along the last axis is the fast path
    rows = np.concatenate([arrays[r].T for r in roles] + [cm.T], axis=0)
    sigma_frames = sigma_s * fps  # s * frames/s = frames
    if sigma_frames > 0:
        rows = gaussian_filter1d(rows, sigma_frames, axis=-1, mode="nearest")
    sm = {r: rows[3 * i:3 * i + 3].T for i, r in enumerate(roles)}
    cm = rows[-3:].T
    rot = body_frame(sm["waist"], sm["hip_l"], sm["hip_r"])
    vel = np.stack([
        velocity(to_local(sm["hand_l"], sm["waist"], rot), fps=fps),
        velocity(to_local(sm["hand_r"], sm["waist"], rot), fps=fps),
        velocity(sm["foot_l"], fps=fps),
        velocity(sm["foot_r"], fps=fps),
        velocity(cm, fps=fps),
    ], axis=1)  # (T, 5, 3)
    if upsample > 1 and vel.shape[0] >= 4:
        frames = np.arange(vel.shape[0])
        fine = np.arange((vel.shape[0] - 1) * upsample + 1) / upsample
        vel = CubicSpline(frames, vel, axis=0)(fine)
    spd = np.linalg.norm(vel, axis=2)
    parts = ("hand_l", "hand_r", "foot_l", "foot_r", "cm")
    return {p: spd[:, i] for i, p in enumerate(parts)}, method

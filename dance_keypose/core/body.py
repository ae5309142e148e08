"""Body roles, the body-local frame at the waist, centre of mass and part speeds (paper §3.1, §3.2.1).

Positions are world metres, z up, one ``(n_frames, 3)`` array per role. Speeds are metres per
second: hands in the body-local frame (origin at the waist centre, x along the waist, z vertical,
y perpendicular to both, paper Fig. 4), feet and the centre of mass (CM) in world space.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.ndimage import gaussian_filter1d

from .errors import InvalidInputError
from .params import ALL_ROLES, CM_ROLES, PARTS, REQUIRED_ROLES  # noqa: F401 (roles re-exported)
from .travel import CmFrames, path_drift

#: Parts measured also relative to the dancer's path with ``path_s`` (besides the CM): a planted
#: foot that glides with the travel or a turn is still relative to the path.
PATH_FEET = ("foot_l", "foot_r")
#: Drift (m/s) the feet follow: none below the first value (the estimation noise of
#: :func:`path_drift` on a dancer who stays in place, 0.005-0.035 m/s on the synthetic dancers: a
#: dancer without travel keeps world-space feet), all of it above the second, linearly between.
FOOT_DRIFT_MPS = (0.05, 0.1)

#: Rate (Hz) of the fixed time grid every take is analysed on, whatever its frame rate, so that
#: the same motion gives the same answer at any fps (see :func:`analysis_grid`, :func:`part_speeds`).
ANALYSIS_RATE_HZ = 120.0
#: Lowest frame rate accepted (Hz): below it the analysis grid would hold over a hundred samples
#: per frame and the motion between frames is guesswork.
MIN_FPS = 1.0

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
    "head": ("neck", "chest"),
    "chest": ("neck", "head"),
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
        World positions in metres, z up, NaN where untracked. Unknown roles are ignored.
    fps : float > 0
        Frames per second.

    Returns
    -------
    arrays : dict role -> np.ndarray [shape=(n_frames, 3), float64]
    n_frames : int >= 2

    Raises
    ------
    InvalidInputError
        Missing required role, wrong shape, differing lengths, fewer than two frames, inf,
        or ``fps`` not a finite number >= :data:`MIN_FPS`. NaN (or an exact ``(0, 0, 0)``) marks an
        untracked frame, a gap (:mod:`.cleaning`), and is accepted here.
    """
    try:
        fps_f = float(fps)
    except (TypeError, ValueError):
        raise InvalidInputError(f"fps must be a number > 0, got {fps!r}") from None
    if not np.isfinite(fps_f) or fps_f <= 0:
        raise InvalidInputError(f"fps must be a finite number > 0, got {fps!r}")
    if fps_f < MIN_FPS:
        raise InvalidInputError(f"fps must be >= {MIN_FPS:g} frame per second, got {fps!r}")
    if not isinstance(positions, Mapping):
        raise InvalidInputError(
            f"positions must be a mapping role -> (n_frames, 3) array, got {type(positions).__name__}"
        )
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
        if np.any(np.isinf(arr)):
            bad = int(np.argmax(np.any(np.isinf(arr), axis=1)))
            raise InvalidInputError(f"positions[{role!r}] contains inf (first at frame {bad}); "
                                    "mark untracked frames with NaN or zeros instead")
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
    the chest or the head, a missing head by the neck or the chest). A present role is preferred;
    otherwise stand-ins of stand-ins are followed (a missing head and neck both become the chest);
    only with no upper-body role at all does the top of the trunk sit at the waist. The stand-ins
    used are reported.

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
            if found is None:  # a stand-in of a stand-in (e.g. head -> chest when neck is missing too)
                for alt in _FALLBACKS.get(role, ()):
                    if isinstance(alt, str) and _resolvable(alt, {role}):
                        found = get(alt)
                        notes.append(f"{role}={alt}")
                        break
            if found is None:  # no upper-body role at all: the top of the trunk is the waist
                notes.append(f"{role}=waist")
                found = arrays["waist"]
            cache[role] = found
        return cache[role]

    def _resolvable(role: str, seen: set) -> bool:
        """Whether ``role`` is present or reaches a present role through stand-ins (no cycles)."""
        if role in arrays:
            return True
        return any(isinstance(alt, str) and alt not in seen and _resolvable(alt, seen | {role})
                   for alt in _FALLBACKS.get(role, ()))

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


def analysis_grid(n_frames: int, *, fps: float, rate_hz: float = ANALYSIS_RATE_HZ) -> np.ndarray:
    """Times (s) of the fixed analysis grid of a take of ``n_frames`` frames at ``fps``.

    The grid is ``k / rate_hz`` for ``k = 0, 1, ...`` up to the last frame's time, whatever the
    take's frame rate, so takes of the same motion at different rates are analysed on the same
    samples. A take shorter than two grid steps is analysed at its own frames.

    Returns
    -------
    np.ndarray [shape=(n_grid,)], seconds, n_grid >= 2 for n_frames >= 2
    """
    last_s = (n_frames - 1) / fps
    n_grid = int(np.floor(last_s * rate_hz + 1e-9)) + 1
    if n_grid < 2:
        return np.arange(n_frames) / fps
    return np.arange(n_grid) / rate_hz


def part_velocities(arrays: Mapping[str, np.ndarray], *, fps: float, sigma_s,
                    rate_hz: float = ANALYSIS_RATE_HZ) -> tuple[dict, np.ndarray, str]:
    """Smoothed velocities of the parts of :data:`dance_keypose.core.params.PARTS` on the analysis grid.

    The tracks of :func:`part_speeds` (hands in the body-local frame, feet and the CM in the world),
    interpolated, smoothed and differentiated as it says; ``part_speeds`` is their norm.

    Returns
    -------
    velocities : dict part -> np.ndarray [shape=(n_grid, 3)], m/s on the grid
    grid_s : np.ndarray [shape=(n_grid,)], the grid's times (s)
    cm_method : str
    """
    cm, method = centre_of_mass(arrays)  # linear in the positions: interpolation and smoothing commute with it
    roles = REQUIRED_ROLES
    rows = np.concatenate([arrays[r].T for r in roles] + [cm.T], axis=0)  # (K, T)
    n_frames = rows.shape[1]
    grid_s = analysis_grid(n_frames, fps=fps, rate_hz=rate_hz)
    step = fps / rate_hz  # frames per grid sample
    if grid_s.size == n_frames and np.allclose(grid_s, np.arange(n_frames) / fps, rtol=0, atol=1e-9):
        pass  # the frames are the grid
    elif abs(step - round(step)) < 1e-9 and round(step) >= 1 and grid_s[1] - grid_s[0] == 1.0 / rate_hz:
        rows = rows[:, ::int(round(step))][:, :grid_s.size]  # every grid time is a frame: the spline would return it
    else:
        frames_s, spline = np.arange(n_frames) / fps, np.empty((rows.shape[0], grid_s.size))
        for k, row in enumerate(rows):  # one row at a time: the same values, without (4, T, K) coefficients at once
            spline[k] = CubicSpline(frames_s, row)(grid_s)
        rows = spline
    rate = 1.0 / (grid_s[1] - grid_s[0])  # samples per second of the grid
    per_role = dict(sigma_s) if isinstance(sigma_s, Mapping) else {r: sigma_s for r in arrays}
    sigmas = [per_role[r] for r in roles] + [max(per_role.values())]  # the CM: the largest of its roles'
    if len(set(sigmas)) == 1:  # the usual clean take: one filter over every row
        if sigmas[0] * rate > 0:  # s * samples/s = samples
            rows = gaussian_filter1d(rows, sigmas[0] * rate, axis=-1, mode="nearest")
    else:
        for sigma in sorted(set(sigmas)):
            pick = np.repeat([s == sigma for s in sigmas], 3)
            if sigma * rate > 0:
                rows[pick] = gaussian_filter1d(rows[pick], sigma * rate, axis=-1, mode="nearest")
    rows = np.ascontiguousarray(rows)
    sm = {r: rows[3 * i:3 * i + 3].T for i, r in enumerate(roles)}
    cm = rows[-3:].T
    rot = body_frame(sm["waist"], sm["hip_l"], sm["hip_r"])
    tracks = {
        "hand_l": to_local(sm["hand_l"], sm["waist"], rot),
        "hand_r": to_local(sm["hand_r"], sm["waist"], rot),
        "foot_l": sm["foot_l"], "foot_r": sm["foot_r"], "cm": cm,
    }
    return {p: velocity(tracks[p], fps=rate) for p in PARTS}, grid_s, method


def part_speeds(arrays: Mapping[str, np.ndarray], *, fps: float, sigma_s,
                rate_hz: float = ANALYSIS_RATE_HZ, path_s: float | None = None, with_frames: bool = False
                ) -> tuple:
    """Smoothed speeds of the parts of :data:`dance_keypose.core.params.PARTS` (§3.2.1).

    The positions (and the centre of mass) are interpolated onto the fixed grid of
    :func:`analysis_grid` (cubic spline through the frames; a take whose frames are the grid is
    used as it is), Gaussian-smoothed there (sigma ``sigma_s`` seconds, per role when a mapping;
    the CM with the largest sigma of the roles) and differentiated (central differences). Hands are measured
    in the body-local frame, feet and the CM in world space; with ``path_s``, the speed of the CM
    is the lower of its world speed and its speed relative to the dancer's path (the velocity
    minus :func:`path_drift` over ``path_s`` seconds), so a dancer travelling across the floor who
    holds a pose stops there, and so is each foot's, relative to the drift beyond
    :data:`FOOT_DRIFT_MPS` (a planted foot gliding with the travel or a turn is planted). Every step after the
    interpolation is the same at any frame rate.

    Parameters
    ----------
    arrays : mapping role -> np.ndarray [shape=(n_frames, 3)], metres, finite
    fps : float >= :data:`MIN_FPS`
    sigma_s : float >= 0 or mapping role -> float, seconds
    rate_hz : float > 0, rate of the analysis grid
    path_s : float > 0, optional, seconds; None measures the CM in world space only (the paper)
    with_frames : bool, also return the CM's velocity in its frames (:class:`.travel.CmFrames`:
        world, relative to the drift with ``path_s``, relative to its support, the stiller foot)

    Returns
    -------
    speeds : dict part -> np.ndarray [shape=(n_grid,)], m/s on the grid
    grid_s : np.ndarray [shape=(n_grid,)], the grid's times (s); ``1 / (grid_s[1] - grid_s[0])``
        is the rate actually used
    cm_method : str
    cm_frames : :class:`.travel.CmFrames`, with ``with_frames`` only
    """
    vel, grid_s, method = part_velocities(arrays, fps=fps, sigma_s=sigma_s, rate_hz=rate_hz)
    rate = 1.0 / (grid_s[1] - grid_s[0])  # samples per second of the grid
    if path_s is not None:
        method += f"; also relative to the dancer's path (drift over {path_s:.2f} s)"
    speeds = {p: np.linalg.norm(v, axis=1) for p, v in vel.items()}
    drift = None
    if path_s is not None:  # still in the world, or still relative to the path while travelling
        hands = [speeds[p] for p in ("hand_l", "hand_r")]
        still = (hands[0] < np.percentile(hands[0], 25)) & (hands[1] < np.percentile(hands[1], 25))
        drift = path_drift(vel["cm"], still, rate_hz=rate, window_s=path_s)
        # the feet glide with the travel only, not with the drift's estimation noise
        lo_mps, hi_mps = FOOT_DRIFT_MPS
        travel = drift * np.clip((np.linalg.norm(drift, axis=1, keepdims=True) - lo_mps) / (hi_mps - lo_mps), 0, 1)
        for p in PATH_FEET:
            speeds[p] = np.minimum(speeds[p], np.linalg.norm(vel[p] - travel, axis=1))
    frames = CmFrames.of(vel["cm"], drift=drift, feet=[vel[p] for p in PATH_FEET],
                         foot_speeds=[speeds[p] for p in PATH_FEET])
    speeds["cm"] = frames.speed()
    return (speeds, grid_s, method, frames) if with_frames else (speeds, grid_s, method)


def at_frames(values: np.ndarray, grid_s: np.ndarray, *, n_frames: int, fps: float) -> np.ndarray:
    """Values on the analysis grid, linearly interpolated to the take's frames ``(n_frames,)``."""
    frames_s = np.arange(n_frames) / fps
    if grid_s.size == n_frames and np.allclose(grid_s, frames_s, rtol=0, atol=1e-9):
        return np.array(values, dtype=np.float64)
    return np.interp(frames_s, grid_s, values)

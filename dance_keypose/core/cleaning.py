"""Noisy and gappy capture: untracked frames, outlier jumps and the smoothing chosen from the noise.

Real captures (Kinect: 13-30 mm jitter per frame on hands and feet, jumps of up to 0.5 m, frames
where the skeleton is not tracked) are cleaned before the speeds are taken (:mod:`.body`):

1. **Gaps.** A role's frame is untracked when its position is NaN or exactly ``(0, 0, 0)`` (how
   trackers write a lost joint). A frame where any required role is untracked is a gap frame. Gaps
   are reported, filled by linear interpolation only so that the filters can run, and never
   analysed as motion nor as a stop (:mod:`.keyposes` masks them).
2. **Outliers.** A Hampel filter per role: the distance of each sample from the running median
   (``scipy.ndimage.median_filter`` over :data:`HAMPEL_WINDOW_S`, at least 5 frames) is compared
   with :data:`HAMPEL_K` robust standard deviations of that distance over the take (and at least
   :data:`OUTLIER_MIN_M`); samples beyond it are replaced by the running median.
3. **Smoothing.** The per-axis jitter of each role is measured from its second differences
   (median absolute deviation, robust to the motion itself); the Gaussian sigma of that role is the
   smallest that brings the speed noise of such jitter down to :data:`SPEED_NOISE_TARGET_MPS`,
   never below ``KeyPoseParams.sigma_s`` nor above :data:`MAX_SIGMA_S`.

:func:`notes` says what was done, for the report's warnings.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from scipy.ndimage import median_filter

#: Length (s) of the running median of the Hampel filter (at least 5 frames).
HAMPEL_WINDOW_S = 0.12
#: Robust standard deviations of the distance from the running median beyond which a sample is an outlier.
HAMPEL_K = 5.0
#: Smallest jump (m) away from the running median treated as an outlier.
OUTLIER_MIN_M = 0.08
#: Speed noise (m/s) the smoothing aims for on jittery roles (well under any stop's speed).
SPEED_NOISE_TARGET_MPS = 0.06
#: Largest smoothing sigma (s) chosen from the noise.
MAX_SIGMA_S = 0.15
#: Untracked runs up to this long (s) are filled by interpolation and analysed (a dropped frame
#: or two); longer runs are gaps.
SHORT_GAP_S = 0.1


@dataclass(frozen=True)
class Cleaning:
    """What was done to the capture before the analysis.

    Attributes
    ----------
    gap_frames : np.ndarray [shape=(n_frames,), bool], frames where a required role is untracked
        for longer than :data:`SHORT_GAP_S`
    gaps : tuple of (first, last) inclusive frame ranges of the gaps
    filled : int, untracked frames in shorter runs, filled by interpolation and analysed
    untracked : mapping role -> number of untracked frames of that role
    outliers : mapping role -> number of samples replaced by the Hampel filter
    noise_m : mapping required role -> measured jitter per axis (m)
    sigma_s : mapping role -> Gaussian smoothing sigma used (s); optional roles (which only enter
        the centre of mass, smoothed with the largest sigma) keep the base sigma
    """

    gap_frames: np.ndarray
    gaps: tuple
    filled: int
    untracked: Mapping[str, int]
    outliers: Mapping[str, int]
    noise_m: Mapping[str, float]
    sigma_s: Mapping[str, float]

    def __post_init__(self):
        gap = np.array(self.gap_frames, dtype=bool)
        gap.setflags(write=False)
        object.__setattr__(self, "gap_frames", gap)
        for name in ("untracked", "outliers", "noise_m", "sigma_s"):
            object.__setattr__(self, name, MappingProxyType(dict(getattr(self, name))))

    def summary(self) -> dict:
        """Plain numbers for reports: gap frames and ranges, outliers, the sigma range (s)."""
        return {"gap_frames": int(self.gap_frames.sum()), "gaps": [list(g) for g in self.gaps],
                "filled_frames": self.filled,
                "outliers": int(sum(self.outliers.values())),
                "sigma_s_min": float(min(self.sigma_s.values())),
                "sigma_s_max": float(max(self.sigma_s.values()))}


def untracked_mask(arr: np.ndarray) -> np.ndarray:
    """``(n_frames,)`` True where a role's position ``(n_frames, 3)`` is NaN or exactly zero."""
    return np.any(np.isnan(arr), axis=1) | np.all(arr == 0.0, axis=1)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return [(int(a), int(b) - 1) for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1))]


def fill_gaps(arr: np.ndarray, missing: np.ndarray) -> np.ndarray:
    """Linear interpolation over the ``missing`` frames (held flat beyond the ends)."""
    if not missing.any():
        return arr
    frames = np.arange(arr.shape[0])
    ok = ~missing
    return np.stack([np.interp(frames, frames[ok], arr[ok, k]) for k in range(3)], axis=1)


def hampel(arr: np.ndarray, *, fps: float) -> tuple[np.ndarray, int]:
    """Replace outlier samples of ``arr`` ``(n, 3)`` (m) by the running median; return it and their count."""
    size = max(5, int(round(HAMPEL_WINDOW_S * fps)) | 1)
    if arr.shape[0] < size:
        return arr, 0
    # a sample OUTLIER_MIN_M away from the running median steps at least half that from a neighbour
    step = np.diff(arr, axis=0)
    big = OUTLIER_MIN_M / 2
    if np.abs(step).max() <= big / np.sqrt(3.0) or not np.any(np.einsum("ij,ij->i", step, step) > big ** 2):
        return arr, 0  # (no axis steps big / sqrt(3): no step of length big either)
    med = median_filter(arr, size=(size, 1), mode="nearest")
    dist = np.linalg.norm(arr - med, axis=1)
    scale = 1.4826 * float(np.median(np.abs(dist - np.median(dist))))
    bad = dist > max(np.median(dist) + HAMPEL_K * scale, OUTLIER_MIN_M)
    if not bad.any():
        return arr, 0
    out = arr.copy()
    out[bad] = med[bad]
    return out, int(bad.sum())


def jitter_m(arr: np.ndarray) -> float:
    """Per-axis jitter (m) of a trajectory ``(n, 3)``: robust std of white noise from second differences.

    For white noise of std s, a second difference has std ``s * sqrt(6)``; the median absolute
    deviation ignores the (mostly smaller) second differences of the motion itself.
    """
    if arr.shape[0] < 3:
        return 0.0
    d2 = arr[2:] - 2.0 * arr[1:-1] + arr[:-2]
    return float(1.4826 * np.median(np.abs(d2)) / np.sqrt(6.0))


def sigma_for_noise(noise_m: float, *, fps: float, base_sigma_s: float) -> float:
    """Gaussian sigma (s) bringing the speed noise of ``noise_m`` jitter to :data:`SPEED_NOISE_TARGET_MPS`.

    The derivative of white noise (std ``s`` per axis, sample interval ``dt``) smoothed with a
    Gaussian of sigma ``tau`` seconds has per-axis std ``s * sqrt(dt / (4 sqrt(pi) tau^3))``; three
    axes make the speed noise about ``sqrt(3)`` times that. Solved for ``tau``, clipped to
    ``[base_sigma_s, MAX_SIGMA_S]``.
    """
    dt = 1.0 / fps
    tau = (3.0 * noise_m ** 2 * dt / (4.0 * np.sqrt(np.pi) * SPEED_NOISE_TARGET_MPS ** 2)) ** (1.0 / 3.0)
    return float(min(max(base_sigma_s, tau), max(MAX_SIGMA_S, base_sigma_s)))


def clean(arrays: Mapping[str, np.ndarray], *, fps: float, required: tuple, base_sigma_s: float):
    """Gaps, outliers and per-role smoothing of validated positions (see the module docstring).

    Parameters
    ----------
    arrays : mapping role -> np.ndarray [shape=(n_frames, 3)], metres, may hold NaN or zeros
    fps : float > 0
    required : roles whose untracked frames make a gap frame
    base_sigma_s : float >= 0, the smallest smoothing sigma (``KeyPoseParams.sigma_s``)

    Returns
    -------
    cleaned : dict role -> np.ndarray [shape=(n_frames, 3)], finite
    cleaning : Cleaning
    """
    n_frames = next(iter(arrays.values())).shape[0]
    gap = np.zeros(n_frames, dtype=bool)
    cleaned, untracked, outliers, noise, sigma = {}, {}, {}, {}, {}
    if all(np.isfinite(arr.sum()) and (np.count_nonzero(arr) == arr.size or arr.any(axis=1).all())
           for arr in arrays.values()):
        masks = {role: np.zeros(n_frames, dtype=bool) for role in arrays}  # the usual, fully tracked take
    else:
        masks = {role: untracked_mask(arr) for role, arr in arrays.items()}
    for role in required:
        gap |= masks[role]
    lost = gap.copy()
    for a, b in _runs(gap):
        if (b - a + 1) / fps <= SHORT_GAP_S:
            gap[a:b + 1] = False
    for role, arr in arrays.items():
        missing = masks[role] | lost
        untracked[role] = int(masks[role].sum())
        if missing.all():  # an optional role never tracked: the centre of mass uses stand-ins
            continue
        filled = fill_gaps(arr, missing)
        filled, outliers[role] = hampel(filled, fps=fps)
        if role in required:  # optional roles only enter the CM, smoothed like the noisiest required role
            noise[role] = jitter_m(filled[~missing]) if (~missing).sum() >= 3 else 0.0
            sigma[role] = sigma_for_noise(noise[role], fps=fps, base_sigma_s=base_sigma_s)
        cleaned[role] = filled
    for role in cleaned:
        sigma.setdefault(role, base_sigma_s)
    return cleaned, Cleaning(gap_frames=gap, gaps=tuple(_runs(gap)), filled=int((lost & ~gap).sum()),
                             untracked=untracked,
                             outliers=outliers, noise_m=noise, sigma_s=sigma)


def notes(cleaned_by: Cleaning) -> list[str]:
    """What was done to the capture, for the report (empty for a clean take)."""
    out = []
    if cleaned_by.gaps:
        spans = ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in cleaned_by.gaps[:6])
        more = "" if len(cleaned_by.gaps) <= 6 else f" and {len(cleaned_by.gaps) - 6} more"
        out.append(f"{int(cleaned_by.gap_frames.sum())} untracked frame(s) (frames {spans}{more}) are gaps: "
                     "not analysed, never a stop")
    if cleaned_by.filled:
        out.append(f"{cleaned_by.filled} dropped frame(s) (untracked up to {SHORT_GAP_S:g} s) "
                     "filled by interpolation")
    n_out = sum(cleaned_by.outliers.values())
    if n_out:
        where = ", ".join(f"{r} x{n}" for r, n in sorted(cleaned_by.outliers.items(), key=lambda rn: -rn[1]) if n)
        out.append(f"{n_out} outlier sample(s) (jumps away from the running median) replaced ({where}); on a clean "
                   "capture at a low frame rate these can be very fast real moves")
    sig = cleaned_by.sigma_s.values()
    if sig and max(sig) > min(sig) + 1e-9:
        noisy = ", ".join(r for r, s in cleaned_by.sigma_s.items() if s > min(sig) + 1e-9)
        out.append(f"smoothing raised to {max(sig):.3f} s on jittery roles ({noisy})")
    return out

"""Stop thresholds per part: the paper's absolute m/s, or taken from the take's own speed peaks.

``KeyPoseParams.thresholds = "absolute"`` uses ``min_speed_mps``, ``max_speed_mps`` and
``foot_length_m`` for every part, as the paper does (§3.2.2). ``"take"`` (the default) derives each
part's thresholds from the peaks of that part's speed in this take -- the speed a part reaches
while moving from one stop to the next -- so the method travels to gentler or faster dancers,
other speed levels and other capture systems:

- the peaks are the local maxima of the part's speed (``scipy.signal.find_peaks``) with a
  prominence of at least :data:`PEAK_PROMINENCE` of the 90th percentile of its speed, at least
  :data:`PEAK_DISTANCE_S` apart, outside the gaps;
- ``P`` is the median height of those peaks: a long hold, a standing start before the music (no
  prominent peaks there) or a few wild frames barely move it;
- ``max_speed = MAX_FRACTION * P``, ``min_speed = MIN_FRACTION * P``, ``foot_length = FOOT_TIME_S * P``
  (m/s * s = m): the paper's 0.6 m/s, 0.25 m/s and 0.08 m on a dancer whose median peak is
  1.2 m/s (the synthetic folk dancer, hands and feet, 1.1-1.3 m/s);
- floors :data:`MIN_FLOOR_MPS` and :data:`MAX_FLOOR_MPS` keep the thresholds above the capture
  noise; a part with fewer than :data:`MIN_PEAKS` peaks keeps the absolute values;
- ``min_rise = min_speed`` (hands and CM, :func:`.candidates.stop_candidates`): two speed minima
  are also separate stops when the speed between them rises more than ``min_speed`` above both,
  so a slow movement from one hold to the next (a peak below ``max_speed``: movements of very
  different sizes in one take) does not merge them.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy.signal import find_peaks

from .params import PARTS, KeyPoseParams

#: Fractions of the median speed peak ``P`` (the paper's 0.6 and 0.25 m/s at P = 1.2 m/s).
MAX_FRACTION = 0.5
MIN_FRACTION = 0.21
#: Foot travel threshold per unit of ``P`` (s): the paper's 0.08 m at P = 1.2 m/s.
FOOT_TIME_S = 0.065
#: Peak prominence as a fraction of the part's 90th-percentile speed, and least distance (s).
PEAK_PROMINENCE = 0.3
PEAK_DISTANCE_S = 0.15
#: Fewest peaks for take thresholds (else the absolute ones).
MIN_PEAKS = 3
#: Least thresholds (m/s): below them the speed is capture noise.
MIN_FLOOR_MPS = 0.03
MAX_FLOOR_MPS = 0.07


def median_peak_mps(speed_mps: np.ndarray, valid: np.ndarray, *, rate_hz: float) -> tuple[float, int]:
    """Median height (m/s) of the prominent speed peaks outside the gaps, and their number.

    Parameters
    ----------
    speed_mps : np.ndarray [shape=(n,)], m/s on a grid of ``rate_hz``
    valid : np.ndarray [shape=(n,), bool], False in the gaps
    rate_hz : float > 0
    """
    if not valid.any():
        return float("nan"), 0
    ref = float(np.percentile(speed_mps[valid], 90))
    peaks, _ = find_peaks(np.where(valid, speed_mps, 0.0), prominence=PEAK_PROMINENCE * ref,
                          distance=max(1, int(round(PEAK_DISTANCE_S * rate_hz))))
    peaks = peaks[valid[peaks]]
    if peaks.size == 0:
        return float("nan"), 0
    return float(np.median(speed_mps[peaks])), int(peaks.size)


def part_thresholds(params: KeyPoseParams, speeds: Mapping[str, np.ndarray], valid: np.ndarray, *,
                    rate_hz: float) -> dict:
    """Thresholds used per part, in m/s and m.

    Returns
    -------
    dict with ``min_speed_mps/<part>``, ``max_speed_mps/<part>`` for every part of
    :data:`~.params.PARTS`, ``peak_mps/<part>`` (the median peak ``P``, take thresholds only),
    ``foot_length_m``, and ``min_speed_mps`` / ``max_speed_mps`` (the medians over the parts, for
    one-line reports).
    """
    thr: dict = {}
    foot_peaks = []
    for part in PARTS:
        lo, hi = params.min_speed_mps, params.max_speed_mps
        if params.thresholds == "take":
            peak, n = median_peak_mps(speeds[part], valid, rate_hz=rate_hz)
            if n >= MIN_PEAKS:
                thr[f"peak_mps/{part}"] = peak
                hi = max(MAX_FRACTION * peak, MAX_FLOOR_MPS)
                lo = max(MIN_FRACTION * peak, MIN_FLOOR_MPS)
                thr[f"min_rise_mps/{part}"] = float(lo)  # criterion 2 also by the rise between stops
                if part.startswith("foot"):
                    foot_peaks.append(peak)
        thr[f"min_speed_mps/{part}"] = float(lo)
        thr[f"max_speed_mps/{part}"] = float(hi)
    thr["foot_length_m"] = (float(FOOT_TIME_S * np.mean(foot_peaks)) if len(foot_peaks) == 2
                            else float(params.foot_length_m))
    thr["min_speed_mps"] = float(np.median([thr[f"min_speed_mps/{p}"] for p in PARTS]))
    thr["max_speed_mps"] = float(np.median([thr[f"max_speed_mps/{p}"] for p in PARTS]))
    return thr

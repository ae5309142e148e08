"""Evidence in log10 units for the grid decision (:mod:`.grid_choice`): Bayes factors of "these beats are
more accented than those" from t statistics, and the tempo prior.

Units: 0 = no evidence either way, about +-1 = clear (10:1), +-3 = overwhelming (the cap,
:data:`MAX_EVIDENCE`): one cue never outweighs everything else however long the piece.
"""

from __future__ import annotations

import numpy as np

#: Tempo prior: median (BPM; 60 / 0.55 s, the tactus prior of Klapuri, Eronen & Astola 2006, "Analysis of
#: the meter of acoustic musical signals", IEEE TASLP 14(1)) and width (octaves; their shape 0.28 in
#: natural-log units is 0.40 octave) of the log-normal.
TEMPO_PRIOR_BPM = 60.0 / 0.55
TEMPO_PRIOR_OCTAVES = 0.4
#: Largest evidence one cue can give (log10 units): "overwhelming".
MAX_EVIDENCE = 3.0


def _bayes(t: float, n: int, df: float) -> float:
    """log10 Bayes factor of "the means differ" over "they are equal" from a t statistic on ``n`` values with
    ``df`` degrees of freedom, by the BIC (unit-information prior) approximation of Wagenmakers 2007 ("A
    practical solution to the pervasive problems of p values", Psychon. Bull. Rev. 14(5)):
    ``BF10 = (1 + t^2 / df) ^ (n / 2) / sqrt(n)``. Signed by t (positive: the first mean is the larger);
    negative when the data favour equality; within +-:data:`MAX_EVIDENCE`."""
    log_bf = 0.5 * n * np.log10(1.0 + t * t / df) - 0.5 * np.log10(n)
    if log_bf > 0 and t < 0:
        log_bf = -log_bf  # clearly different, the other way round: evidence against
    return float(np.clip(log_bf, -MAX_EVIDENCE, MAX_EVIDENCE))


def evidence(a: np.ndarray, b: np.ndarray) -> float:
    """Evidence (log10 Bayes factor, :func:`_bayes`) that mean(a) > mean(b), from Student's two-sample t (pooled
    variance, ``n_a + n_b - 2`` degrees of freedom: the test the BIC approximation is derived for): positive
    when a is the larger, negative when the two are equal or b is the larger, 0 with fewer than 2 finite
    values a side."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    a, b = a[np.isfinite(a)], b[np.isfinite(b)]
    if a.size < 2 or b.size < 2:
        return 0.0
    diff = a.mean() - b.mean()
    df = a.size + b.size - 2.0
    pooled = ((a.size - 1) * a.var(ddof=1) + (b.size - 1) * b.var(ddof=1)) / df
    se = np.sqrt(pooled * (1.0 / a.size + 1.0 / b.size))
    tiny = 1e-9 * max(abs(a.mean()), abs(b.mean()), 1e-300)
    if se <= tiny:
        if abs(diff) > tiny:
            return float(np.sign(diff) * MAX_EVIDENCE)
        t = 0.0
    else:
        t = diff / se
    return _bayes(t, a.size + b.size, df)


def paired_evidence(a: np.ndarray, b: np.ndarray) -> float:
    """As :func:`evidence` for pairs (each beat and its "and"): a one-sample t of the differences ``a - b``."""
    d = np.asarray(a, float) - np.asarray(b, float)
    d = d[np.isfinite(d)]
    if d.size < 3:
        return 0.0
    sd, m = d.std(ddof=1), d.mean()
    tiny = 1e-9 * max(np.abs(a).mean(), 1e-300)
    if sd <= tiny:  # all pairs alike: equal (evidence for equality) or all one way
        return _bayes(0.0, d.size, d.size - 1.0) if abs(m) <= tiny else float(np.sign(m) * MAX_EVIDENCE)
    return _bayes(m / (sd / np.sqrt(d.size)), d.size, d.size - 1.0)


def tempo_prior(tempo_bpm) -> float:
    """log10 of the log-normal tempo prior relative to its mode (0 at :data:`TEMPO_PRIOR_BPM`); of several tempi (a
    grid's, beat by beat: music whose tempo changes), their mean."""
    octaves = np.log2(np.asarray(tempo_bpm, float) / TEMPO_PRIOR_BPM)
    return float(np.mean(-0.5 * (octaves / TEMPO_PRIOR_OCTAVES) ** 2 / np.log(10.0)))

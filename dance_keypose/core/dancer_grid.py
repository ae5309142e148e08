"""The dancer's word on a candidate beat grid, in log-evidence units (issue 19).

The body marks the beat with events: its parts stop (``evidence="stillness"``: the minima of each
part's speed, :func:`dance_keypose.core.body.part_speeds`) or change direction (``"steps"``, a flowing
dance that never stops: the maxima of each part's acceleration, from
:func:`dance_keypose.core.body.part_velocities`); a foot, in both, lands (the maxima of its
deceleration: the weight arrives on the beat, and a planted foot's stillest instant is half-way to
its next step, not on a beat). Each event weighs its prominence over the part's median, so the
jitter of a dancer standing still weighs next to nothing. The events are read in three channels:
both hands (in the body frame), both feet and the centre of mass. A capture with lost joints (NaN or
zeros) is cleaned first (:func:`dance_keypose.core.cleaning.clean`: gaps filled, outliers, smoothing
from its noise) and no event is read in its gaps.

A grid explains a channel's events as a mixture: a share ``w`` of them near its beats (a Gaussian of
:data:`.dancer_levels.EVENT_SIGMA_S` around the nearest beat, the beats sharing that share equally) and the rest
anywhere (uniform over the span). Against the null (every event anywhere) this is a likelihood ratio
with the Occam factor built in: a grid twice as fine spreads its on-beat share over twice the beats,
so it wins only where the events really fill its extra beats, and a grid half a beat off explains
nothing. The feet alone may also land on the half-beats (a second share, never above the on-beat
one): a dancer stepping on every eighth note (a chassé, a samba) is as well explained by the beat as
by its double, so the feet cannot double a grid that the hands and the body keep; a grid the
whole body follows wins on the hands and the centre of mass.

A channel's fit is its mean log-likelihood ratio per event (nats) at the shares of greatest likelihood (found
exactly: :mod:`.mixture_fit`), minus the price of the shares fitted (the likelihood-ratio test at
:data:`.dancer_levels.FIT_ALPHA`: ``chi2_k(1 - FIT_ALPHA) / 2n`` per event), never below 0
(``DancerSupport.channels``). A grid is then told from its neighbours (:data:`NEIGHBOURS`: its double, its
half on either beats, itself shifted by half a beat, and these shifted), channel by channel, as the music's
cues are (``core/grid_choice.py``), on two questions apart:

* the **level** (its double and its halves, :data:`NESTED`: they share its beats): a Bayes factor in which the
  dancer's preference for one parity of the beats is unknown (:mod:`.dancer_levels`; :func:`level_evidence`):
  ``k`` events all on one parity make the halved grid about ``(k + 1) / 2`` times as likely, not ``2 ** k``
  (two stops on even beats happen by chance half the time), events on both parities rule it out. Each grid
  of a pair carries :data:`LEVEL_SHARE` of the factor (the one gains it, the other loses it: their totals
  differ by the factor itself);
* the **phase** (the neighbours that share no beat with it): Vuong's closeness test on the same events
  (:func:`closeness`: the per-event log-likelihood ratios of the two fits against their spread).

When a neighbour fits a channel better, its evidence is minus the log10 odds of the best of them (Bonferroni
over the tested neighbours; a level's own odds); when the grid fits better than all of them, the log10 odds of
its narrowest margin; within +-:data:`MAX_EVIDENCE` each. The support is the sum over the channels, in the
music's units (log10 odds: 0 = no evidence either way, about +-1 = clear, +-3 = overwhelming), so
``music_score + support`` is the grid decision's total. A silent dancer (standing still, jitter) fits no grid
and gives 0. The feet are not compared with the finer neighbours (:data:`SUBDIVIDED`): steps on the eighths, or
feet landing ahead of a stop, can fake those, so only the hands and the centre of mass can ask for a finer
grid; and the halved grid of the feet keeps their half-beats (its own half-beats are the grid's odd beats).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.special
from scipy.signal import find_peaks

from .body import REQUIRED_ROLES, part_speeds, part_velocities, validate_positions, velocity
from .cleaning import clean, untracked_mask
from .dancer_levels import PRICE_PER_EVENT, channel_support, event_terms, nearest_parity, parity_family
from .errors import InvalidInputError

#: The motion evidence: whole-body stillness (stops) or steps (flowing dances).
EVIDENCE = ("stillness", "steps")
#: Smoothing (s) of the positions before the speeds (stillness) or the accelerations (steps).
SMOOTHING_S = {"stillness": 0.05, "steps": 0.1}
#: Channels: the parts whose events each reads.
CHANNELS = {"hands": ("hand_l", "hand_r"), "feet": ("foot_l", "foot_r"), "cm": ("cm",)}
#: Channels whose events may come on the half-beats as well as the beats (steps on the eighth notes), and
#: which never ask for a finer grid: a foot landing on every eighth note, or landing ahead of the beat (a
#: stopping dancer's foot arrives before the hold), looks like the double grid, or the double shifted.
SUBDIVIDED = ("feet",)
#: The neighbours a grid is told from: name -> (step, offset) in its own beats (:func:`lay_grid`): its
#: double, half and shift, and their shifts (a grid on the music's off-beats at half the tempo has the
#: dancer's beats among its doubles shifted by a quarter).
NEIGHBOURS = {"x2": (0.5, 0.0), "x2 shifted": (0.5, 0.25), "x1/2": (2.0, 0.0), "x1/2 on the other beats": (2.0, 1.0),
              "x1/2 shifted": (2.0, 0.5), "x1/2 on the other beats shifted": (2.0, 1.5), "shifted": (1.0, 0.5)}
#: The neighbours that share the grid's beats (its double, its halves): the level question, told by the
#: parity family (:mod:`.dancer_levels`), not by Vuong's test (nested grids: its z has no bound).
NESTED = ("x2", "x1/2", "x1/2 on the other beats")
#: The share of a level's Bayes factor (:func:`level_evidence`) each grid of the pair carries: the one gains it,
#: the other loses it, so their totals differ by the Bayes factor itself (the decision adds log posteriors).
LEVEL_SHARE = 0.5
#: Largest evidence (log10 odds) the dancer gives a grid, either way: "overwhelming", as each of the
#: music's cues (``core/grid_choice.py``).
MAX_EVIDENCE = 3.0


@dataclass(frozen=True)
class DancerSupport:
    """The dancer's support of one candidate grid.

    Attributes
    ----------
    score : float
        Log-evidence (nats per event, summed over the channels); 0 = no evidence either way.
    why : str
        One line: the channels that support the grid and how well.
    channels : dict channel -> float
        Each channel's support (``hands``, ``feet``, ``cm``).
    on_beat : dict channel -> float
        The share of each channel's events the grid puts on its beats.
    evidence : dict channel -> float
        Each channel's evidence (log10 odds, within +-:data:`MAX_EVIDENCE`); ``score`` is their sum.
    """

    score: float
    why: str
    channels: dict = field(default_factory=dict)
    on_beat: dict = field(default_factory=dict)
    evidence: dict = field(default_factory=dict)


@dataclass(frozen=True)
class BodyEvents:
    """The body's events: per channel, times (s, on the motion's clock) and weights; the motion's span."""

    times_s: dict
    weights: dict
    span_s: tuple
    evidence: str


def body_events(positions, *, fps: float, evidence: str) -> BodyEvents:
    """The events of each channel (see the module docstring).

    Parameters
    ----------
    positions : mapping role -> np.ndarray [shape=(n_frames, 3)], metres, z up
    fps : float, frames per second (keyword-only)
    evidence : {"stillness", "steps"}
    """
    if evidence not in EVIDENCE:
        raise InvalidInputError(f"evidence must be one of {EVIDENCE}, got {evidence!r}")
    arrays, n_frames = validate_positions(positions, fps=fps)
    fps = float(fps)
    base = SMOOTHING_S["stillness"]
    gap = np.zeros(n_frames, dtype=bool)
    sigma: dict = {role: base for role in arrays}
    if any(untracked_mask(arr).any() for arr in arrays.values()):  # a capture with lost joints: cleaned first
        arrays, cleaning = clean(arrays, fps=fps, required=REQUIRED_ROLES, base_sigma_s=base)
        gap, sigma = cleaning.gap_frames, dict(cleaning.sigma_s)
    speeds, grid_s, _ = part_speeds(arrays, fps=fps, sigma_s=sigma)
    rate = 1.0 / float(grid_s[1] - grid_s[0])  # samples per second of the grid
    if evidence == "stillness":
        signals = {p: -s for p, s in speeds.items()}  # a stop is a minimum of the speed
    else:  # a change of direction is a maximum of the acceleration
        steps_sigma = {r: max(v, SMOOTHING_S[evidence]) for r, v in sigma.items()}
        vel, _, _ = part_velocities(arrays, fps=fps, sigma_s=steps_sigma)
        signals = {p: np.linalg.norm(velocity(v, fps=rate), axis=1) for p, v in vel.items()}  # m/s^2
    for p in CHANNELS["feet"]:  # a foot's beat is its landing: the maximum of its deceleration (m/s^2)
        signals[p] = -np.gradient(speeds[p]) * rate
    in_gap = gap[np.clip(np.rint(grid_s * fps).astype(int), 0, n_frames - 1)]
    for p in signals:  # an untracked stretch is no motion: no event there
        signals[p] = np.where(in_gap, np.nan, signals[p])
    times, weights = {}, {}
    for channel, parts in CHANNELS.items():
        t, w = [], []
        for p in parts:
            x = signals[p]
            scale = max(float(np.nanmedian(np.abs(x))), 1e-9) if np.any(np.isfinite(x)) else 1.0
            peaks, props = find_peaks(np.nan_to_num(x, nan=-np.inf), prominence=0.0)
            keep = np.isfinite(props["prominences"])
            t.append(grid_s[peaks[keep]])
            w.append(props["prominences"][keep] / scale)
        order = np.argsort(np.concatenate(t), kind="stable")
        times[channel] = np.concatenate(t)[order]
        weights[channel] = np.concatenate(w)[order]
    return BodyEvents(times, weights, (float(grid_s[0]), float(grid_s[-1])), evidence)


def dancer_support(positions, fps: float, *, evidence: str,
                   motion_start_s: float = 0.0) -> Callable[..., DancerSupport]:
    """The dancer's support of candidate grids: a callable ``(times_s, beat_in_bar=None) -> DancerSupport``.

    Parameters
    ----------
    positions : mapping role -> np.ndarray [shape=(n_frames, 3)], metres, z up
    fps : float, frames per second of the motion
    evidence : {"stillness", "steps"}, stops (the key-pose modes) or steps (mode ``moves``)
    motion_start_s : float, time (s, on the candidates' clock) of motion frame 0

    Returns
    -------
    callable
        ``support(times_s, beat_in_bar=None)``: ``times_s`` the candidate's beats (s, increasing),
        ``beat_in_bar`` its counts (not used: the dancer speaks to the tempo level and the phase, not
        to the bar). Its ``events`` attribute holds the body's events and ``cache`` the fits of the grids
        scored (:func:`closeness` and :func:`level_evidence` take them).
    """
    if not np.isfinite(motion_start_s):
        raise InvalidInputError(f"motion_start_s={motion_start_s!r} must be a finite time in seconds")
    events = body_events(positions, fps=fps, evidence=evidence)
    cache: dict = {}

    def support(times_s, beat_in_bar=None) -> DancerSupport:
        del beat_in_bar
        return score_grid(events, motion_clock(times_s, motion_start_s), cache=cache)

    support.events, support.cache = events, cache
    return support


def lay_grid(beats_s: np.ndarray, step: float, offset: float) -> np.ndarray:
    """Times (s) at fractional beat indices ``offset + k * step`` inside ``beats_s`` (linear between
    beats, so a drifting tempo is followed): ``step`` 0.5 doubles the grid, 2 halves it, 1 with
    ``offset`` 0.5 shifts it by half a beat."""
    idx = np.arange(offset, beats_s.size - 1 + 1e-9, step)
    return np.interp(idx, np.arange(beats_s.size), beats_s)


def neighbours(beats_s: np.ndarray) -> dict:
    """The grids a grid is told from: name -> times (s) (:data:`NEIGHBOURS`, laid by :func:`lay_grid`)."""
    return {name: lay_grid(beats_s, step, offset) for name, (step, offset) in NEIGHBOURS.items()}


def log_odds(z: float) -> float:
    """``log10(Phi(z) / (1 - Phi(z)))``: the evidence of a one-sided z, in log10 odds."""
    return float((scipy.special.log_ndtr(z) - scipy.special.log_ndtr(-z)) / np.log(10.0))  # norm.logcdf, norm.logsf


def motion_clock(times_s, motion_start_s: float) -> np.ndarray:
    """A candidate's beats (s, increasing) on the motion's clock; refuses NaN and unsorted times."""
    beats = np.asarray(times_s, dtype=float).ravel() - float(motion_start_s)
    if not np.all(np.isfinite(beats)) or np.any(np.diff(beats) <= 0):
        raise InvalidInputError("a candidate grid's times_s must be finite and increasing")
    return beats


def _span(events: BodyEvents, beats: np.ndarray) -> tuple[float, float]:
    """The motion's span within half a beat of the grid's ends (s)."""
    lo, hi = events.span_s
    if beats.size >= 2:
        lo = max(lo, float(beats[0] - 0.5 * (beats[1] - beats[0])))
        hi = min(hi, float(beats[-1] + 0.5 * (beats[-1] - beats[-2])))
    return lo, hi


def _fits(events: BodyEvents, beats: np.ndarray) -> dict:
    """channel -> :func:`channel_support` of the grid ``beats`` (s, on the motion's clock)."""
    lo, hi = _span(events, beats)
    inside = beats[(beats >= lo) & (beats <= hi)]
    out = {}
    for channel in CHANNELS:
        t = events.times_s[channel]
        if inside.size < 2 or hi <= lo:
            out[channel] = (0.0, 0.0, np.zeros(t.size))
            continue
        out[channel] = channel_support(t, events.weights[channel], inside, (lo, hi),
                                       subdivided=channel in SUBDIVIDED)
    return out


def score_grid(events: BodyEvents, beats: np.ndarray, *, cache: dict | None = None) -> DancerSupport:
    """The support of the grid ``beats`` (s, on the motion's clock) by ``events`` (module docstring)."""
    cache = {} if cache is None else cache
    fits = _cached_fits(events, beats, cache)
    channels = {c: f[0] for c, f in fits.items()}
    on_beat = {c: f[1] for c, f in fits.items()}
    rivals = {name: closeness(events, other, beats, cache=cache, by_channel=True)
              for name, other in neighbours(beats).items() if other.size >= 2 and name not in NESTED}
    levels = level_evidence(events, beats, cache=cache)
    evidence, better = {}, {}
    for c in CHANNELS:
        zs = {name: z[c] for name, z in rivals.items()
              if z[c] != 0 and not (c in SUBDIVIDED and NEIGHBOURS[name][0] < 1)}  # the feet never ask for finer
        terms = [_channel_evidence(zs)] if zs else []
        terms += [(LEVEL_SHARE * e, name if e < 0 else None) for name, e in levels[c].items()]
        if terms:  # the narrowest margin, or the loss to the best rival
            evidence[c], better[c] = min(terms, key=lambda term: term[0])
            evidence[c] = float(np.clip(evidence[c], -MAX_EVIDENCE, MAX_EVIDENCE))
    score = float(sum(evidence.values()))
    if not evidence:
        return DancerSupport(0.0, f"the dancer says nothing about this grid ({events.evidence})", channels, on_beat)
    parts = ", ".join(f"{c} {e:+.1f}" for c, e in evidence.items())
    against: dict = {}  # neighbour -> the evidence against this grid of the channels it fits better
    for c, e in evidence.items():
        if better[c] is not None:
            against[better[c]] = against.get(better[c], 0.0) - e
    if score < 0 and against:
        rival = max(against, key=against.get)
        why = f"the dancer follows {rival} ({events.evidence} {score:+.1f}: {parts})"
    else:
        why = f"the dancer agrees ({events.evidence} {score:+.1f}: {parts})"
    return DancerSupport(score, why, channels, on_beat, evidence)


def _channel_evidence(zs: dict) -> tuple[float, str | None]:
    """A channel's evidence (log10 odds, within +-:data:`MAX_EVIDENCE`) from Vuong's z of each neighbour
    against the grid, and the neighbour that fits better (None when none does): minus the best
    neighbour's odds (Bonferroni over the neighbours) when one fits better, else the odds of the
    narrowest margin."""
    rival = max(zs, key=zs.get)
    z = zs[rival]
    if z > 0:  # the best of len(zs) tries
        log_p = min(np.log(0.5), np.log(len(zs)) + float(scipy.special.log_ndtr(-z)))
        e = -float((np.log1p(-np.exp(log_p)) - log_p) / np.log(10.0))  # -log10((1 - p) / p)
    else:
        e, rival = log_odds(-z), None
    return float(np.clip(e, -MAX_EVIDENCE, MAX_EVIDENCE)), rival


def _families(events: BodyEvents, beats: np.ndarray, span_s: tuple, channels) -> dict:
    """channel -> the :class:`.dancer_levels.ParityFamily` of the grid ``beats`` on the events within ``span_s``
    (None where it cannot speak), for each of ``channels``."""
    lo, hi = span_s
    keep = (beats >= lo) & (beats <= hi)
    inside, parity = beats[keep], (np.arange(beats.size) % 2 == 0)[keep]
    out = {}
    for channel in channels:
        t, sub = events.times_s[channel], channel in SUBDIVIDED
        terms = event_terms(t, events.weights[channel], inside, (lo, hi), subdivided=sub) if hi > lo else None
        out[channel] = None if terms is None else parity_family(
            terms[1], terms[2], terms[3], terms[4], nearest_parity(t[terms[0]], inside, parity),
            float(parity.mean()), PRICE_PER_EVENT[sub])
    return out


def level_evidence(events: BodyEvents, beats: np.ndarray, *, cache: dict | None = None) -> dict:
    """channel -> {nested neighbour: log10 odds of the grid's level over it}: over its halves (either phase,
    :attr:`.dancer_levels.ParityFamily.half_odds` of the grid's family, named by the half that explains the
    events better) and over its double (the double's family: the grid and the grid shifted are its halves; not
    for the feet, which never ask for a finer grid); none where the family does not speak."""
    cache = {} if cache is None else cache
    span = _span(events, beats)  # both families on the grid's events: the double's even half is the grid's own fit
    own = _cached(cache, ("levels", beats.tobytes(), span), lambda: _families(events, beats, span, CHANNELS))
    double, body = lay_grid(beats, *NEIGHBOURS["x2"]), [c for c in CHANNELS if c not in SUBDIVIDED]
    finer = _cached(cache, ("levels", double.tobytes(), span), lambda: _families(events, double, span, body))
    out = {c: {} for c in CHANNELS}
    for c in CHANNELS:
        if own[c] is not None and own[c].speaks:
            out[c]["x1/2" if own[c].even_half else "x1/2 on the other beats"] = -own[c].half_odds
        if finer.get(c) is not None and finer[c].speaks:  # the feet never ask for finer
            out[c]["x2"] = finer[c].half_odds
    return out


def _cached(cache: dict, key, compute):
    if key not in cache:
        cache[key] = compute()
    return cache[key]


def _cached_fits(events: BodyEvents, beats: np.ndarray, cache: dict) -> dict:
    return _cached(cache, beats.tobytes(), lambda: _fits(events, beats))


def closeness(events: BodyEvents, beats_a: np.ndarray, beats_b: np.ndarray, *, cache: dict | None = None,
              by_channel: bool = False):
    """Vuong's closeness statistic of grid ``a`` against grid ``b`` on the same events: ``z`` (N(0, 1)
    when both explain the body equally well; > 0 when ``a`` explains it better).

    The per-event log-likelihood ratios of the two fits, each channel's events weighted as in its
    mean, against their spread: of all channels together (their means summed), or with
    ``by_channel`` a dict channel -> z of each (0 where neither fit speaks).
    """
    cache = {} if cache is None else cache
    fa, fb = _cached_fits(events, beats_a, cache), _cached_fits(events, beats_b, cache)
    diff, var = {}, {}
    for c in CHANNELS:
        w = events.weights[c]
        d = fa[c][2] - fb[c][2]
        if not w.size or w.sum() <= 0 or not np.any(d):
            diff[c], var[c] = 0.0, 0.0
            continue
        p = w / w.sum()
        diff[c] = float(p @ d)
        var[c] = float(np.sum(p ** 2 * (d - diff[c]) ** 2))
    if by_channel:
        return {c: diff[c] / np.sqrt(var[c]) if var[c] > 0 else 0.0 for c in CHANNELS}
    total = sum(var.values())
    return sum(diff.values()) / np.sqrt(total) if total > 0 else 0.0

"""Seeded ballroom-like dances with known figures: a partner's frame, travel round the room, rise and fall.

Unlike :mod:`.flow` (moves of whole bars on the spot), a ballroom figure is a sequence of steps,
one pose per beat, that need not fill whole bars (a six-beat figure in 4/4 starts on the bar's
third beat every other time); the arms are held still in a frame (a small part of the motion);
the dancer travels along the line of dance, turning with each figure, so the room's axes say
nothing of the figure; the body rises and falls on the figure's own pattern; and a figure may be
danced mirrored (left and right swapped, the turn reversed). :func:`make_ballroom_pair` renders
two dancers of one choreography (another build, their own variation), the second one late,
larger or dancing another figure on known instances: the answers of a comparison.

Angles in degrees, lengths in metres, times in seconds. The skeleton and forward kinematics are
those of :mod:`.dancer`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from scipy.interpolate import CubicSpline

from .dancer import AXIS, GROUPS, HIPS_HEIGHT_M, SKELETON, SynthTake, smooth_noise
from .flow import FlowScenario, MovePlan, move_order
from .grid import beat_grid


@dataclass(frozen=True)
class BallroomStyle:
    """How a ballroom-like dance is made (all seeded).

    Attributes
    ----------
    tempo_bpm, beats_per_bar : the music's tempo and meter
    figure_beats : tuple of int, the lengths (beats) a figure may have (one drawn per figure)
    n_figures, n_instances : vocabulary size, figures danced
    leg_amplitude, trunk_amplitude, arm_amplitude : spread of a figure's poses, fraction of half
        the joint range (the arms, in a frame, move little)
    variation : relative change of the poses from one instance of a figure to the next
    step_m : length of a step (m per beat); rise_m : peak rise and fall of the hips (m)
    turn_deg : spread of a figure's turn (deg over the figure); line_of_dance_deg : mean turn per figure
    mirror_share : share of the instances danced mirrored
    noise_deg, noise_m, drift, rubato : as :class:`.flow.FlowStyle`
    """

    tempo_bpm: float = 120.0
    beats_per_bar: int = 4
    figure_beats: tuple = (6, 8)
    n_figures: int = 4
    n_instances: int = 12
    leg_amplitude: float = 0.45
    trunk_amplitude: float = 0.25
    arm_amplitude: float = 0.04
    variation: float = 0.08
    step_m: float = 0.3
    rise_m: float = 0.05
    turn_deg: float = 90.0
    line_of_dance_deg: float = 30.0
    mirror_share: float = 0.0
    noise_deg: float = 0.5
    noise_m: float = 0.003
    drift: float = 0.0
    rubato: float = 0.005


#: Named ballroom-like styles.
BALLROOM_STYLES = {
    # tango-like: 4/4, figures of 6 and 8 beats (slow-slow-quick-quick-slow), strong travel, little rise
    "ballroom_tango": BallroomStyle(tempo_bpm=128.0, figure_beats=(6, 8), rise_m=0.02, step_m=0.35),
    # waltz-like: 3/4, six-beat figures, rise and fall, turning
    "ballroom_waltz": BallroomStyle(tempo_bpm=87.0, beats_per_bar=3, figure_beats=(6,), n_figures=3, n_instances=10,
                                    rise_m=0.08, turn_deg=135.0, line_of_dance_deg=45.0),
    # cha-cha/rumba-like: 4/4, figures of one and two bars, little travel, some figures mirrored
    "ballroom_latin": BallroomStyle(tempo_bpm=116.0, figure_beats=(4, 8), n_figures=4, n_instances=12, step_m=0.15,
                                    rise_m=0.02, arm_amplitude=0.3, turn_deg=60.0, line_of_dance_deg=0.0),
    # mirrored figures: half the instances danced left-right swapped
    "ballroom_mirror": BallroomStyle(tempo_bpm=110.0, figure_beats=(6, 8), n_figures=3, n_instances=12,
                                     mirror_share=0.5, rubato=0.01),
}
BALLROOM_SCENARIOS = tuple(BALLROOM_STYLES)


@dataclass(frozen=True)
class BallroomPlan(MovePlan):
    """The known answers of a ballroom-like dance: the :class:`.flow.MovePlan` fields, its ``style``,
    and ``mirrored[i]``: instance ``i`` is danced left-right swapped; ``dancer_notes[i]``: how the
    second dancer of a pair differs there (``""``, ``"late"``, ``"larger"`` or ``"different"``).
    """

    style: BallroomStyle
    mirrored: tuple = ()
    dancer_notes: tuple = field(default=())


def ballroom_plan(style: BallroomStyle, *, seed: int = 0) -> BallroomPlan:
    """Beats, meter, figure order and mirroring; one bar of lead-in and one after the last figure."""
    rng = np.random.default_rng([seed, 5119])
    bar = int(style.beats_per_bar)
    order = move_order(rng, style.n_figures, style.n_instances)
    lengths_of = rng.choice(np.asarray(style.figure_beats, dtype=int), size=style.n_figures)
    lengths_of[: min(len(style.figure_beats), style.n_figures)] = style.figure_beats[: style.n_figures]
    starts = bar + np.concatenate([[0], np.cumsum([lengths_of[m] for m in order])]).astype(int)
    n_beats = int(starts[-1]) + bar + 1
    beats = beat_grid(tempo_bpm=style.tempo_bpm, n_beats=n_beats, drift=style.drift, start_s=0.5,
                      rubato=style.rubato, seed=seed)
    mirrored = tuple(bool(x) for x in rng.random(len(order)) < style.mirror_share)
    return BallroomPlan(beats, (np.arange(n_beats) % bar + 1).astype(int), order, starts,
                        float(beats[-1] + 0.3), style, mirrored, ("",) * len(order))


def _mirror(poses: dict) -> dict:
    """Poses per group mirrored left-right (x -> -x): the left and right groups swap, rotations about
    x keep their sign, about y and z change it."""
    out = {}
    swap = {"arm_l": "arm_r", "arm_r": "arm_l", "leg_l": "leg_r", "leg_r": "leg_l"}
    for group in poses:
        src = swap.get(group, group)
        sign = np.array([1.0 if axis == "x" else -1.0 for _joint, axis, _lo, _hi in GROUPS[src]])
        out[group] = poses[src] * sign
    return out


def _figures(rng, style: BallroomStyle, lengths: list) -> list:
    """Per figure: poses per group ``(length, dofs)``, a rise pattern, local steps ``(length, 2)`` and a turn."""
    amp = {"arm_l": style.arm_amplitude, "arm_r": style.arm_amplitude, "leg_l": style.leg_amplitude,
           "leg_r": style.leg_amplitude, "trunk": style.trunk_amplitude, "root_r": style.trunk_amplitude}
    frame = {g: rng.uniform(-0.5, 0.5, len(GROUPS[g])) for g in GROUPS}  # the frame, shared by every figure
    out = []
    for n in lengths:
        poses = {}
        for g, dofs in GROUPS.items():
            lo, hi = np.array([d[2] for d in dofs], float), np.array([d[3] for d in dofs], float)
            centre, half = 0.5 * (lo + hi) + frame[g] * 0.5 * (hi - lo), 0.5 * (hi - lo)
            poses[g] = np.clip(centre + amp[g] * half * rng.uniform(-1, 1, (n, len(dofs))), lo, hi)
        steps = style.step_m * rng.choice([-1.0, 0.0, 1.0], size=(n, 2)) * rng.uniform(0.5, 1.0, (n, 2))
        out.append({"poses": poses, "rise": style.rise_m * rng.uniform(-1, 1, n), "steps": steps,
                    "turn": style.line_of_dance_deg + style.turn_deg * rng.uniform(-0.5, 0.5)})
    return out


@dataclass(frozen=True)
class Dancer:
    """Who dances a plan: a build (``scale`` of the bones) and per instance an amplitude and a lag (beats)."""

    seed: int = 0
    scale: float = 1.0
    amplitude: tuple = ()
    lag_beats: tuple = ()
    figure: tuple = ()  # per instance: the figure danced instead (-1: the plan's)


def _knots(plan: BallroomPlan, figures: list, dancer: Dancer, rng):
    """Per beat: poses per group, rise, heading (deg) and world step (m); and the knot times."""
    beats, starts = plan.beat_times_s, plan.move_start_beats
    n = beats.size
    poses = {g: np.zeros((n, len(d))) for g, d in GROUPS.items()}
    rise, step, heading, times = np.zeros(n), np.zeros((n, 2)), np.zeros(n), beats.astype(float).copy()
    head = 0.0
    for b in range(n):
        for g in GROUPS:
            poses[g][b] = figures[plan.move_order[0]]["poses"][g][0]
    for i, m in enumerate(plan.move_order):
        f = dancer.figure[i] if dancer.figure and dancer.figure[i] >= 0 else m
        fig = figures[f]
        seq = _mirror(fig["poses"]) if plan.mirrored[i] else fig["poses"]
        sgn = -1.0 if plan.mirrored[i] else 1.0
        amp = dancer.amplitude[i] if dancer.amplitude else 1.0
        lag = dancer.lag_beats[i] if dancer.lag_beats else 0.0
        length = starts[i + 1] - starts[i]
        for k, b in enumerate(range(starts[i], starts[i + 1])):
            for g in GROUPS:
                mean, v = seq[g].mean(axis=0), seq[g][k % seq[g].shape[0]]
                noise = plan.style.variation * rng.normal(size=v.size) * np.abs(v - mean)
                poses[g][b] = mean + amp * (v - mean) + noise
            rise[b] = amp * fig["rise"][k % fig["rise"].size]
            head += sgn * fig["turn"] / length
            heading[b] = head
            s = fig["steps"][k % fig["steps"].shape[0]] * np.array([sgn, 1.0]) * amp
            c, si = np.cos(np.radians(head)), np.sin(np.radians(head))
            step[b] = (c * s[0] - si * s[1], si * s[0] + c * s[1])
            iv = beats[min(b + 1, n - 1)] - beats[b] if b + 1 < n else beats[b] - beats[b - 1]
            times[b] += lag * iv
    heading[starts[-1]:] = head
    return poses, rise, heading, step, times


def ballroom_take(plan: BallroomPlan, *, fps: float, seed: int = 0, dancer: Dancer | None = None) -> SynthTake:
    """Render ``plan`` at ``fps``: the figures of seed ``seed``, danced by ``dancer`` (default: seed ``seed``)."""
    dancer = dancer or Dancer(seed=seed)
    lengths = {m: int(plan.move_start_beats[i + 1] - plan.move_start_beats[i]) for i, m in enumerate(plan.move_order)}
    figures = _figures(np.random.default_rng([seed, 733]), plan.style,
                       [lengths[m] for m in range(plan.style.n_figures)])
    rng = np.random.default_rng([dancer.seed, 977])
    names = tuple(s[0] for s in SKELETON)
    parents = tuple(names.index(s[1]) if s[1] else -1 for s in SKELETON)
    times = np.arange(int(round(plan.duration_s * fps))) / fps
    poses, rise, heading, step, knot_beats = _knots(plan, figures, dancer, rng)
    iv0, iv1 = knot_beats[1] - knot_beats[0], knot_beats[-1] - knot_beats[-2]
    knot_t = np.concatenate([[knot_beats[0] - iv0], knot_beats, [knot_beats[-1] + iv1]])

    def spline(values):
        return CubicSpline(knot_t, np.concatenate([values[1:2], values, values[-2:-1]]), axis=0)(times)

    rot_xyz = np.zeros((times.size, len(names), 3))
    for g, dofs in GROUPS.items():
        values = spline(poses[g]) + smooth_noise(rng, times, plan.duration_s, len(dofs), plan.style.noise_deg)
        for i, (joint, axis, _lo, _hi) in enumerate(dofs):
            rot_xyz[:, names.index(joint), AXIS[axis]] = values[:, i]
    rot_xyz[:, names.index("Hips"), 2] += spline(heading[:, None])[:, 0]  # the heading along the line of dance
    floor = np.cumsum(step, axis=0)
    floor -= floor.mean(axis=0)
    root = spline(np.column_stack([floor, HIPS_HEIGHT_M - 0.03 + rise]))
    root += smooth_noise(rng, times, plan.duration_s, 3, plan.style.noise_m)
    offsets = np.array([s[2] for s in SKELETON], dtype=float) * dancer.scale
    return SynthTake(fps=float(fps), joint_names=names, parents=parents, offsets_m=offsets,
                     rotations_euler_deg=rot_xyz[..., [2, 0, 1]], root_positions_m=root)


def _scenario(name: str, plan: BallroomPlan, take: SynthTake) -> FlowScenario:
    return FlowScenario(name=name, take=take, samples=np.zeros(0, dtype=np.float32), sr=32000,
                        beat_times_s=plan.beat_times_s, key_pose_times_s=plan.boundary_times_s,
                        tempo_bpm=float(plan.style.tempo_bpm), drift=float(plan.style.drift), plan=plan)


def make_ballroom_scenario(name: str, *, seed: int = 0, fps: float = 120.0, **changes) -> FlowScenario:
    """The ballroom-like scenario ``name`` (one of :data:`BALLROOM_SCENARIOS`), no music; ``changes``
    override fields of its :class:`BallroomStyle`."""
    from dance_keypose.core.errors import InvalidInputError
    if name not in BALLROOM_STYLES:
        raise InvalidInputError(f"unknown ballroom scenario {name!r}; choose one of {BALLROOM_SCENARIOS}")
    plan = ballroom_plan(replace(BALLROOM_STYLES[name], **changes), seed=seed)
    return _scenario(name, plan, ballroom_take(plan, fps=fps, seed=seed))


def make_ballroom_pair(name: str, *, seed: int = 0, fps: float = 120.0, **changes) -> tuple:
    """Two dancers of one choreography: ``(a, b)`` scenarios; ``b.plan.dancer_notes`` says where the
    second dancer is ``"late"`` (half a beat), ``"larger"`` (1.4 times the amplitude) or dances a
    ``"different"`` figure (one instance each, drawn from the seed); ``b``'s build is 0.92 of ``a``'s."""
    a = make_ballroom_scenario(name, seed=seed, fps=fps, **changes)
    plan = a.plan
    n = len(plan.move_order)
    rng = np.random.default_rng([seed, 31])
    which = rng.choice(np.arange(1, n - 1), size=3, replace=False)
    notes, amp, lag, fig = [""] * n, [1.0] * n, [0.0] * n, [-1] * n
    notes[which[0]], lag[which[0]] = "late", 0.5
    notes[which[1]], amp[which[1]] = "larger", 1.4
    own = plan.move_order[which[2]]
    length = plan.move_start_beats[which[2] + 1] - plan.move_start_beats[which[2]]
    same_length = [m for i, m in enumerate(plan.move_order) if m != own
                   and plan.move_start_beats[i + 1] - plan.move_start_beats[i] == length]
    other = same_length or [m for m in range(plan.style.n_figures) if m != own]
    notes[which[2]], fig[which[2]] = "different", int(rng.choice(other))
    dancer = Dancer(seed=seed + 1000, scale=0.92, amplitude=tuple(amp), lag_beats=tuple(lag), figure=tuple(fig))
    plan_b = replace(plan, dancer_notes=tuple(notes))
    return a, _scenario(name, plan_b, ballroom_take(plan_b, fps=fps, seed=seed, dancer=dancer))


__all__ = ["BallroomStyle", "BallroomPlan", "Dancer", "BALLROOM_STYLES", "BALLROOM_SCENARIOS", "ballroom_plan",
           "ballroom_take", "make_ballroom_scenario", "make_ballroom_pair"]

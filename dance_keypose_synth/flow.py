"""Seeded flowing dances with known moves: a small vocabulary of moves repeated in a known order.

The dancer never stops as a whole: every move is a cycle of poses, one per beat, which the
joints pass through on smooth splines (cubic, through the poses at the beats), and the body
sways, bobs and optionally travels all along. A move lasts a few bars and repeats its cycle
(``FlowStyle.cycle_beats``) with a small variation on every repetition; each move has its own
centre pose, cycle and travel. A move's first pose is reached on its start beat (the step on
"one"), its cycle's poses on its following beats. The true boundaries are the beats where a move starts, the true
labels the vocabulary indices (``"A"``, ``"B"``, ...). The skeleton and forward kinematics are
those of :mod:`.dancer` (the same joint groups and ranges), so the takes read like the other
scenarios' takes. Every time is in seconds, lengths in metres, angles in degrees.

:data:`FLOW_STYLES` holds the named variations (other vocabularies, move lengths, meters, tempi,
amplitudes, noise), so a method tuned on one style is checked on the others.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.interpolate import CubicSpline

from .dancer import AXIS, GROUPS, HIPS_HEIGHT_M, SKELETON, SynthTake, smooth_noise
from .grid import beat_grid
from .scenario import Scenario, check_drift


@dataclass(frozen=True)
class FlowStyle:
    """How a flowing dance is made (all seeded; see :func:`flow_plan`).

    Attributes
    ----------
    tempo_bpm : float, tempo of the music
    beats_per_bar : int, meter (the first beat of every bar is a downbeat)
    n_moves : int, size of the move vocabulary
    bars_per_move : tuple of int, the lengths (bars) a move may have (one drawn per move)
    cycle_beats : int or None, length of the cycle a move repeats (None: the whole move, no repeat)
    n_instances : int, moves danced in the take
    amplitude : float, spread of a move's poses around its centre, fraction of half the joint range
    centre_spread : float, spread of the moves' centre poses, fraction of half the joint range
    variation : float, relative change of the poses from one repetition of a move to the next
    noise_deg, noise_m : smooth noise on the angles and on the root
    travel_mps : float, speed of a move's travel over the floor (0: dancing on the spot)
    sway_m : float, sideways and fore-aft weight shift of the hips on each beat
    drift : float, peak relative tempo change (``beat_grid(drift=...)``)
    rubato : float, random jitter of the beat intervals (``beat_grid(rubato=...)``)
    """

    tempo_bpm: float = 110.0
    beats_per_bar: int = 4
    n_moves: int = 4
    bars_per_move: tuple = (2,)
    cycle_beats: int | None = 4
    n_instances: int = 10
    amplitude: float = 0.4
    centre_spread: float = 0.6
    variation: float = 0.08
    noise_deg: float = 0.3
    noise_m: float = 0.002
    travel_mps: float = 0.15
    sway_m: float = 0.08
    drift: float = 0.0
    rubato: float = 0.0


#: Named flowing styles. ``flow`` is the default; the others vary what a method could be fitted to.
FLOW_STYLES = {
    "flow": FlowStyle(),
    # 3/4 time, slow, whole two-bar phrases without an inner repeat, on the spot
    "flow_waltz": FlowStyle(tempo_bpm=84.0, beats_per_bar=3, n_moves=3, bars_per_move=(2,), cycle_beats=None,
                            n_instances=9, amplitude=0.5, travel_mps=0.0, sway_m=0.07),
    # salsa-like: fast, one-bar cycles, moves of one or two bars, noisy like a depth camera
    "flow_salsa": FlowStyle(tempo_bpm=176.0, n_moves=5, bars_per_move=(1, 2), cycle_beats=4, n_instances=14,
                            amplitude=0.4, noise_deg=1.5, noise_m=0.01, travel_mps=0.1, rubato=0.01),
    # mixed lengths (1-3 bars), two-beat cycles, tempo drift, a large vocabulary
    "flow_mixed": FlowStyle(tempo_bpm=128.0, n_moves=6, bars_per_move=(1, 2, 3), cycle_beats=2, n_instances=16,
                            amplitude=0.5, variation=0.12, drift=0.04, travel_mps=0.25),
    # subtle: small, similar moves under strong noise
    "flow_subtle": FlowStyle(tempo_bpm=100.0, n_moves=3, bars_per_move=(2,), cycle_beats=4, n_instances=9,
                             amplitude=0.3, centre_spread=0.3, variation=0.12, noise_deg=1.0, noise_m=0.005),
}
FLOW_SCENARIOS = tuple(FLOW_STYLES)


@dataclass(frozen=True)
class MovePlan:
    """The known answers every dance of moves has (flowing, :class:`FlowPlan`; ballroom-like,
    :class:`.ballroom.BallroomPlan`): each adds its ``style`` and what else it knows.

    Attributes
    ----------
    beat_times_s : np.ndarray [shape=(n_beats,)], beats of the music (s)
    beat_in_bar : np.ndarray [shape=(n_beats,), int], 1 = downbeat, 2, 3, ...
    move_order : tuple of int, the vocabulary index of each move danced, in order
    move_start_beats : np.ndarray [shape=(n_instances + 1,), int], beat index where each move
        starts; the last entry is where the last move ends
    duration_s : float, length of the take (s)
    """

    beat_times_s: np.ndarray
    beat_in_bar: np.ndarray
    move_order: tuple
    move_start_beats: np.ndarray
    duration_s: float

    @property
    def boundary_times_s(self) -> np.ndarray:
        """Start of every move and the end of the last move (s)."""
        return self.beat_times_s[self.move_start_beats]

    @property
    def labels(self) -> tuple:
        """True label of each move danced (``"A"`` = vocabulary entry 0)."""
        return tuple(chr(ord("A") + m) for m in self.move_order)


@dataclass(frozen=True)
class FlowPlan(MovePlan):
    """The known answers of a flowing dance: the :class:`MovePlan` fields and its ``style``
    (:class:`FlowStyle`)."""

    style: FlowStyle


def move_order(rng: np.random.Generator, n_moves: int, n_instances: int) -> tuple:
    """Vocabulary indices: every move at least twice (when there is room), never twice in a row."""
    if n_instances < 2 * n_moves:
        raise ValueError(f"n_instances ({n_instances}) must be at least twice n_moves ({n_moves})")
    pool = list(range(n_moves)) * 2 + list(rng.integers(0, n_moves, n_instances - 2 * n_moves))
    for _ in range(1000):
        order = list(rng.permutation(pool))
        if all(a != b for a, b in zip(order[:-1], order[1:])):
            return tuple(int(m) for m in order)
    # long takes: draw move by move, never the previous one, the moves still owed first when needed
    for _ in range(1000):
        owed = {m: 2 for m in range(n_moves)}
        order = []
        for i in range(n_instances):
            must = sum(owed.values()) >= n_instances - i
            choices = [m for m in range(n_moves) if (owed[m] or not must) and (not order or m != order[-1])]
            if not choices:
                break
            order.append(int(rng.choice(choices)))
            owed[order[-1]] = max(0, owed[order[-1]] - 1)
        if len(order) == n_instances and not any(owed.values()):
            return tuple(order)
    raise RuntimeError("could not order the moves without an immediate repeat")  # pragma: no cover


def flow_plan(style: FlowStyle, *, seed: int = 0, lead_in_beats: int | None = None) -> FlowPlan:
    """Beats, meter and move order of a flowing dance of ``style``.

    The take starts one bar before the first move (``lead_in_beats``, default one bar, danced as
    a neutral cycle) and ends one bar after the last.
    """
    rng = np.random.default_rng([seed, 4231])
    bar = int(style.beats_per_bar)
    lead = bar if lead_in_beats is None else int(lead_in_beats)
    order = move_order(rng, style.n_moves, style.n_instances)
    bars = rng.choice(np.asarray(style.bars_per_move, dtype=int), size=style.n_moves)
    lengths = [int(bars[m]) * bar for m in order]
    starts = lead + np.concatenate([[0], np.cumsum(lengths)]).astype(int)
    n_beats = int(starts[-1]) + bar + 1
    beats = beat_grid(tempo_bpm=style.tempo_bpm, n_beats=n_beats, drift=style.drift, start_s=0.5,
                      rubato=style.rubato, seed=seed)
    beat_in_bar = (np.arange(n_beats) - lead) % bar + 1
    return FlowPlan(beat_times_s=beats, beat_in_bar=beat_in_bar.astype(int), move_order=order,
                    move_start_beats=starts, duration_s=float(beats[-1] + 0.3), style=style)


def _move_vocabulary(rng, style: FlowStyle, lo: np.ndarray, hi: np.ndarray, n_moves: int, cycle: list):
    """Per move: a centre pose and a cycle of poses (one per beat), within ``lo..hi``."""
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    moves = []
    for m in range(n_moves):
        c = centre + style.centre_spread * half * rng.uniform(-1, 1, lo.size)
        poses = c + style.amplitude * half * rng.uniform(-1, 1, (cycle[m], lo.size))
        moves.append(np.clip(poses, lo, hi))
    neutral = np.clip(centre + 0.5 * style.amplitude * half * rng.uniform(-1, 1, (2, lo.size)), lo, hi)
    return moves, neutral


def _knot_poses(plan: FlowPlan, moves: list, neutral: np.ndarray, half: np.ndarray, rng) -> np.ndarray:
    """Pose at every beat ``(n_beats, dims)``: the lead-in/out cycle, then each move's cycle."""
    n_beats = plan.beat_times_s.size
    dims = half.size
    poses = np.empty((n_beats, dims))
    starts = plan.move_start_beats
    for b in range(n_beats):
        poses[b] = neutral[b % 2]
    for i, m in enumerate(plan.move_order):
        cyc = moves[m]
        for b in range(starts[i], starts[i + 1]):
            k = (b - starts[i]) % len(cyc)
            poses[b] = cyc[k] + plan.style.variation * half * rng.normal(size=dims)
    return poses


def flow_take(plan: FlowPlan, *, fps: float, seed: int = 0) -> SynthTake:
    """Render the flowing dance of ``plan`` at ``fps`` (the same motion at any frame rate)."""
    style = plan.style
    rng = np.random.default_rng([seed, 977])
    names = tuple(s[0] for s in SKELETON)
    parents = tuple(names.index(s[1]) if s[1] else -1 for s in SKELETON)
    times = np.arange(int(round(plan.duration_s * fps))) / fps
    beats = plan.beat_times_s
    n_moves = style.n_moves
    lengths = {m: (plan.move_start_beats[i + 1] - plan.move_start_beats[i]) for i, m in enumerate(plan.move_order)}
    cycle = [int(style.cycle_beats or lengths[m]) for m in range(n_moves)]
    # knots at every beat, plus one extra before 0 and after the end so the splines do not stop there
    iv0, iv1 = beats[1] - beats[0], beats[-1] - beats[-2]
    knot_t = np.concatenate([[beats[0] - iv0], beats, [beats[-1] + iv1]])

    rot_xyz = np.zeros((times.size, len(names), 3))
    for group in ("arm_l", "arm_r", "leg_l", "leg_r", "trunk", "root_r"):
        dofs = GROUPS[group]
        lo = np.array([d[2] for d in dofs], dtype=float)
        hi = np.array([d[3] for d in dofs], dtype=float)
        moves, neutral = _move_vocabulary(rng, style, lo, hi, n_moves, cycle)
        poses = _knot_poses(plan, moves, neutral, 0.5 * (hi - lo), rng)
        knots = np.concatenate([poses[1:2], poses, poses[-2:-1]])
        values = CubicSpline(knot_t, knots, axis=0)(times)
        values += smooth_noise(rng, times, plan.duration_s, len(dofs), style.noise_deg)
        for i, (joint, axis, _lo, _hi) in enumerate(dofs):
            rot_xyz[:, names.index(joint), AXIS[axis]] = values[:, i]

    # root: each move travels in its own direction and sways/bobs on its own cycle; a neutral sway otherwise
    travel_dir = rng.normal(size=(n_moves, 2))
    travel_dir /= np.linalg.norm(travel_dir, axis=1, keepdims=True)
    sway = [style.sway_m * rng.uniform(-1, 1, (cycle[m], 3)) * np.array([1.0, 1.0, 0.4]) for m in range(n_moves)]
    vel = np.zeros((beats.size, 3))  # travel velocity per beat, m/s
    offs = np.zeros((beats.size, 3))
    for b in range(beats.size):
        offs[b] = style.sway_m * np.array([1.0 if b % 2 else -1.0, 0.0, -0.3 * (b % 2)])
    starts = plan.move_start_beats
    for i, m in enumerate(plan.move_order):
        for b in range(starts[i], starts[i + 1]):
            vel[b, :2] = style.travel_mps * travel_dir[m]
            offs[b] = sway[m][(b - starts[i]) % cycle[m]]
    pos = np.zeros((beats.size, 3))
    for b in range(1, beats.size):
        pos[b, :2] = pos[b - 1, :2] + 0.5 * (vel[b - 1, :2] + vel[b, :2]) * (beats[b] - beats[b - 1])
    pos[:, :2] -= pos[:, :2].mean(axis=0)  # centred on the floor
    pos += offs
    pos[:, 2] += HIPS_HEIGHT_M - 0.03
    knots = np.concatenate([pos[1:2], pos, pos[-2:-1]])
    root = CubicSpline(knot_t, knots, axis=0)(times)
    root += smooth_noise(rng, times, plan.duration_s, 3, style.noise_m)

    rotations = rot_xyz[..., [2, 0, 1]]  # (x, y, z) -> BVH channel order Z, X, Y
    return SynthTake(fps=float(fps), joint_names=names, parents=parents,
                     offsets_m=np.array([s[2] for s in SKELETON], dtype=float),
                     rotations_euler_deg=rotations, root_positions_m=root)


def flow_style(name: str, **changes) -> FlowStyle:
    """The named style of :data:`FLOW_STYLES`, with ``changes`` applied (``dataclasses.replace``)."""
    if name not in FLOW_STYLES:
        raise ValueError(f"unknown flowing style {name!r}; choose one of {FLOW_SCENARIOS}")
    return replace(FLOW_STYLES[name], **changes)


@dataclass(frozen=True)
class FlowScenario(Scenario):
    """A flowing :class:`~.scenario.Scenario`: ``key_pose_times_s`` are the true move starts (and
    the end of the last move), ``plan`` holds the true moves, labels and meter."""

    plan: FlowPlan | None = None


def make_flow_scenario(name: str, *, seed: int = 0, fps: float = 120.0, sr: int = 32000,
                       with_music: bool = True, drift: float | None = None, **changes):
    """Build the flowing scenario ``name`` (one of :data:`FLOW_SCENARIOS`) as a :class:`FlowScenario`.

    ``key_pose_times_s`` holds the true move starts (and the end of the last move); ``drift``
    and ``changes`` override fields of the named :class:`FlowStyle`.
    """
    from dance_keypose.core.errors import InvalidInputError
    if name not in FLOW_STYLES:
        raise InvalidInputError(f"unknown flowing scenario {name!r}; choose one of {FLOW_SCENARIOS}")
    if not (np.isfinite(fps) and fps > 0):
        raise InvalidInputError(f"fps must be > 0, got {fps!r}")
    if drift is not None:
        changes["drift"] = check_drift(drift)
    style = flow_style(name, **changes)
    plan = flow_plan(style, seed=seed)
    take = flow_take(plan, fps=fps, seed=seed)
    if with_music:
        from .music import render_music

        samples = np.asarray(render_music(plan.beat_times_s, sr=sr, duration_s=plan.duration_s,
                                          style="kick_hat", seed=seed))
    else:
        samples = np.zeros(0, dtype=np.float32)
    return FlowScenario(
        name=name, take=take, samples=samples, sr=int(sr), beat_times_s=plan.beat_times_s,
        key_pose_times_s=plan.boundary_times_s, tempo_bpm=float(style.tempo_bpm), drift=float(style.drift),
        plan=plan)


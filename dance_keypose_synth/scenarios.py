"""Named synthetic scenarios mirroring the paper's three takes (§4.2), plus tempo drift.

- ``clean`` (Aizu-bandaisan, female): clear stops on the key-pose beats; between them continuous
  motion, with both hands pausing briefly between two beats (off the beat, the body travelling
  on), so speed alone over-segments.
- ``misstep`` (Aizu-bandaisan, male): at some key poses one hand or foot keeps drifting while the
  body and the CM stop; on some non-key beats the arms stop while the body travels on (the CM moves).
- ``fast`` (Jongara-bushi): ~108 BPM, short stops, limbs not stopping in perfect unison.
- ``drift``: like ``clean`` with the tempo swinging by 3 %.
- ``double_time``, ``click_180``, ``offbeat`` (issue 11, the dancer checks the beat grid): a dancer
  stopping on every beat, to music whose strongest pulse is at twice the dance's 66 BPM
  (``double_time``), to a 180 BPM click track danced at 180 (``click_180``), and to a track whose loud
  stabs fall half a beat off the dancer's 100 BPM beats (``offbeat``).

Scenarios modelled on takes from elsewhere (issue 9), with known answers:

- ``travel``: ``clean`` drifting at 0.4 m/s across the floor (:func:`~.variants.travel`): every
  hold is a hold relative to the dancer's path, never still in the world.
- ``gentle``: gentler movement between holds (root 0.3 m/s, arms slower): the centre of mass
  peaks below 0.6 m/s between holds.
- ``standing``: ``clean`` after a 6 s standing start before the music.
- ``kinect``: ``misstep``-like, after a 4 s standing start, captured like the Kinect salsa take
  (:func:`~.variants.kinect_capture`: 13-30 mm jitter, jumps of up to 0.5 m, untracked frames);
  use :meth:`Scenario.positions`.
- ``other``: a deliberately different dancer: other proportions, Mixamo joint names, longer and
  shorter holds, a different movement style between holds, more tremor; it also travels.
- ``travel_holds`` (issue 20, :mod:`.walking`): the dancer stands still at 8 whole-body holds and walks
  3-4.5 m across the floor between them, the feet planting in turn, the arms swinging, paused or
  dancing; the holds are the key poses (unlike ``travel``, where the whole dancer glides).
- ``minjerk``: another generator altogether (:mod:`.minjerk`): one minimum-jerk movement of every
  joint group and of the root between holds of varying length (0.25-0.8 s), key beats every 1-4
  beats, other proportions; ``clean``'s music.

Any scenario takes an overall speed level (``make_scenario(..., speed=0.5..2.0)``, default 1).

Each scenario's own tempo drift is :data:`DEFAULT_DRIFT` (only ``drift`` drifts, so the other
three keep the exact grid the tests were pinned on); any scenario takes another drift through
``make_scenario(..., drift=...)``. The sample scenes, like the paper's live music, ask for a
slight drift on every take (``sample_scenes/make_scenes.py``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from . import variants
from .dancer import DancePlan, dance
from .grid import beat_grid
from .scenario import STANDING_S, Scenario, check_drift

SCENARIOS = ("clean", "misstep", "fast", "drift", "travel", "gentle", "standing", "kinect", "other", "minjerk")
#: Dancers who walk between whole-body holds (issue 20, :mod:`.walking`), also built by :func:`make_scenario`.
WALK_SCENARIOS = ("travel_holds",)
#: Scenarios of the beat-grid check (issue 11), also built by :func:`make_scenario`.
BEAT_CHECK_SCENARIOS = ("double_time", "click_180", "offbeat")
#: Music style of each scenario (:func:`~.music.render_music`); "folk" when not listed.
MUSIC_STYLE = {"double_time": "double_time", "click_180": "click", "offbeat": "offbeat"}
#: Every-beat dancers (issue 11): scenario -> (tempo BPM, beats, hold s).
EVERY_BEAT = {"double_time": (66.0, 40, 0.3), "click_180": (180.0, 96, 0.1), "offbeat": (100.0, 60, 0.18)}
#: Scenarios built on the ``clean`` / ``misstep`` plans, with their changes (see the module docstring).
_LIKE = {"travel": "clean", "gentle": "clean", "standing": "clean", "kinect": "misstep", "other": "misstep",
         "minjerk": "clean"}
#: ``minjerk``: key beats every 1-4 beats (its own draw, not ``clean``'s 2-4).
MINJERK_KEY_GAPS = (1, 2, 2, 3, 4)
#: Range of overall speed levels accepted by ``make_scenario(speed=...)``.
SPEED_RANGE = (0.25, 4.0)
#: Peak relative tempo change of each scenario's music (``beat_grid(drift=...)``): the tempo rises
#: by this fraction towards mid-piece and comes back, as live folk music drifts.
DEFAULT_DRIFT = {"clean": 0.0, "misstep": 0.0, "fast": 0.0, "drift": 0.03, "travel": 0.0, "gentle": 0.0,
                 "standing": 0.0, "kinect": 0.0, "other": 0.0, "minjerk": 0.0, "double_time": 0.0, "click_180": 0.0,
                 "offbeat": 0.0}


def _key_beats(rng: np.random.Generator, n_beats: int, gaps: tuple, first: int = 2) -> np.ndarray:
    keys = []
    b = first
    while b < n_beats - 1:
        keys.append(b)
        b += int(rng.choice(gaps))
    return np.array(keys, dtype=int)


def _plan(name: str, seed: int, n_beats: int | None, drift: float | None = None,
          start_s: float = 0.6) -> tuple[DancePlan, float]:
    drift = DEFAULT_DRIFT.get(name, 0.0) if drift is None else drift
    rng = np.random.default_rng([seed, 7919])
    if name in ("clean", "drift", "misstep"):
        tempo = 85.0
        n = n_beats or 40
        beats = beat_grid(tempo_bpm=tempo, n_beats=n, drift=drift, start_s=start_s, seed=seed)
        keys = _key_beats(rng, n, (2, 3, 3, 4))
        dips = []
        false_stops = {}
        drift = {}
        for k0, k1 in zip(keys[:-1], keys[1:]):
            inner = np.arange(k0 + 1, k1)
            if name == "misstep":
                if len(inner) >= 2:
                    false_stops[int(rng.choice(inner))] = 0.2
            elif len(inner) >= 2:
                j = int(rng.integers(len(inner) - 1))
                dips.append(0.5 * (beats[inner[j]] + beats[inner[j + 1]]))
        if name == "misstep":
            groups = ("arm_l", "arm_r", "leg_l", "leg_r")
            for k in rng.choice(len(keys), size=len(keys) // 2, replace=False):
                drift[int(k)] = groups[int(rng.integers(len(groups)))]
        plan = DancePlan(beat_times_s=beats, key_beats=keys, hold_s=0.42,
                         duration_s=float(beats[-1] + 0.7), dips=tuple(dips),
                         false_stops=false_stops, drift=drift)
        return plan, tempo
    if name == "fast":
        tempo = 108.0
        n = n_beats or 48
        beats = beat_grid(tempo_bpm=tempo, n_beats=n, drift=drift, start_s=0.6, seed=seed)
        keys = _key_beats(rng, n, (1, 2, 2, 3))
        plan = DancePlan(beat_times_s=beats, key_beats=keys, hold_s=0.16,
                         duration_s=float(beats[-1] + 0.6), stagger_s=0.09)
        return plan, tempo
    if name in EVERY_BEAT:
        tempo, n_default, hold = EVERY_BEAT[name]
        n = n_beats or n_default
        beats = beat_grid(tempo_bpm=tempo, n_beats=n, drift=drift, start_s=0.6, seed=seed)
        plan = DancePlan(beat_times_s=beats, key_beats=np.arange(n), hold_s=hold,
                         duration_s=float(beats[-1] + 0.6))
        return plan, tempo
    raise ValueError(f"unknown scenario {name!r}; choose one of {SCENARIOS}")


def make_scenario(name: str, *, seed: int = 0, fps: float = 120.0, sr: int = 32000,
                  with_music: bool = True, n_beats: int | None = None,
                  drift: float | None = None, speed: float = 1.0) -> Scenario:
    """Build the scenario ``name`` (one of :data:`SCENARIOS`).

    Parameters
    ----------
    name : str, one of :data:`SCENARIOS` or :data:`BEAT_CHECK_SCENARIOS`
    seed : int
        The same seed gives the same motion (at any ``fps``) and the same music.
    fps : float > 0, motion frame rate
    sr : int > 0, audio sample rate (Hz)
    with_music : bool
        Render the music with :func:`dance_keypose_synth.music.render_music`; ``False`` leaves
        ``samples`` empty (motion-only tests).
    n_beats : int, optional
        Length of the take in beats (default 40, 48 for ``fast``).
    drift : float, optional
        Peak relative tempo change of the music, ``|drift| < scenario.MAX_DRIFT`` (0.03: up to
        3 % faster mid-piece; see :func:`~.grid.beat_grid`). ``None`` takes the scenario's own
        (:data:`DEFAULT_DRIFT`). The dancer follows the drifting beats.
    speed : float in :data:`SPEED_RANGE`
        Overall speed level of the movement between holds (``DancePlan.speed_scale``; 1 = ours).
    """
    from dance_keypose.core.errors import InvalidInputError

    from .flow import FLOW_SCENARIOS, make_flow_scenario

    if name in FLOW_SCENARIOS:  # flowing dances with known moves (synth/flow.py); n_beats does not apply
        return make_flow_scenario(name, seed=seed, fps=fps, sr=sr, with_music=with_music, drift=drift)
    if name == "travel_holds":  # walking between holds (synth/walking.py); n_beats, drift do not apply
        return _travel_holds(seed=seed, fps=fps, sr=sr, with_music=with_music, speed=speed)
    if name not in SCENARIOS + BEAT_CHECK_SCENARIOS:
        raise InvalidInputError(f"unknown scenario {name!r}; choose one of "
                                f"{SCENARIOS + BEAT_CHECK_SCENARIOS + WALK_SCENARIOS + tuple(FLOW_SCENARIOS)}")
    if not (np.isfinite(fps) and fps > 0):
        raise InvalidInputError(f"fps must be > 0, got {fps!r}")
    drift = DEFAULT_DRIFT[name] if drift is None else drift
    drift = check_drift(drift)
    if not (np.isfinite(speed) and SPEED_RANGE[0] <= speed <= SPEED_RANGE[1]):
        raise InvalidInputError(f"speed must be an overall speed level in {SPEED_RANGE}, got {speed!r}")
    standing_s = STANDING_S.get(name, 0.0)
    plan, tempo = _plan(_LIKE.get(name, name), seed, n_beats, float(drift), start_s=0.6 + standing_s)
    plan = _restyle(name, plan, seed, standing_s, float(speed))
    if name == "minjerk":
        from .minjerk import minimum_jerk_dance

        keys = _key_beats(np.random.default_rng([seed, 1985, 1]), plan.beat_times_s.size, MINJERK_KEY_GAPS)
        plan = dataclasses.replace(plan, key_beats=keys)
        take = variants.reproportion(minimum_jerk_dance(plan.beat_times_s, keys, duration_s=plan.duration_s,
                                                        fps=fps, seed=seed, speed=float(speed)),
                                     arms=0.95, legs=1.06, trunk=0.94)
    else:
        take = dance(plan, fps=fps, seed=seed)
    if name in ("travel", "other"):
        take = variants.travel(take, speed_mps=(0.4 if name == "travel" else 0.25) * speed, seed=seed)
    if name == "other":
        take = variants.mixamo_names(variants.reproportion(take, arms=1.12, legs=0.9, trunk=1.08))
    if with_music:
        from .music import render_music  # lazy: written by the audio side

        samples = np.asarray(render_music(plan.beat_times_s, sr=sr, duration_s=plan.duration_s,
                                          style=MUSIC_STYLE.get(name, "folk"), seed=seed))
    else:
        samples = np.zeros(0, dtype=np.float32)
    return Scenario(name=name, take=take, samples=samples, sr=int(sr), beat_times_s=plan.beat_times_s,
                    key_pose_times_s=plan.beat_times_s[plan.key_beats], tempo_bpm=tempo,
                    drift=float(drift), capture_seed=seed if name == "kinect" else None)


def _travel_holds(*, seed: int, fps: float, sr: int, with_music: bool, speed: float) -> Scenario:
    """``travel_holds``: the dancer walks 3-4.5 m between 8 whole-body holds (:mod:`.walking`)."""
    from dance_keypose.core.errors import InvalidInputError

    from .walking import walk_between_holds

    if not (np.isfinite(fps) and fps > 0):
        raise InvalidInputError(f"fps must be > 0, got {fps!r}")
    if not (np.isfinite(speed) and SPEED_RANGE[0] <= speed <= SPEED_RANGE[1]):
        raise InvalidInputError(f"speed must be an overall speed level in {SPEED_RANGE}, got {speed!r}")
    take, plan, tempo = walk_between_holds(seed, fps=fps, speed=float(speed))
    samples = np.zeros(0, dtype=np.float32)
    if with_music:
        from .music import render_music

        samples = np.asarray(render_music(plan.beat_times_s, sr=sr, duration_s=plan.duration_s, style="folk",
                                          seed=seed))
    return Scenario(name="travel_holds", take=take, samples=samples, sr=int(sr), beat_times_s=plan.beat_times_s,
                    key_pose_times_s=plan.beat_times_s[plan.key_beats], tempo_bpm=tempo)


def _restyle(name: str, plan: DancePlan, seed: int, standing_s: float, speed: float) -> DancePlan:
    """The plan of ``name`` from its base plan (:data:`_LIKE`): style, standing start, speed level."""
    changes: dict = {"standing_s": standing_s}
    if speed != 1.0:
        changes["speed_scale"] = speed
    if name == "gentle":
        changes.update(root_speed_mps=0.3, speed_scale=0.75 * speed)
    if name == "other":  # another dancer: longer holds, slower floor travel, more tremor
        changes.update(hold_s=0.55, root_speed_mps=0.6, noise_deg=0.25, noise_m=0.002,
                       speed_scale=0.85 * speed, stagger_s=0.04)
    return dataclasses.replace(plan, **changes) if any(
        getattr(plan, k) != v for k, v in changes.items()) else plan

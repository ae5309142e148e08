"""The dancer checks the music's beat grid before the key poses are placed on it (``beat_check``).

:func:`check_grid` hands the take's joint positions and the beats (on the take's clock) to
:func:`dance_keypose.core.beat_check.check_beats`. When the dancer's own tempo or phase says the
grid is at twice, half (3/2, 2/3) the dance's tempo or half a beat off, the grid the dancer
follows replaces it: frames and audio times on that grid, the tracker's strength there, the
counts found again from the music's accents on the new grid
(:func:`dance_keypose.core.meter.estimate_meter`, the forced meter kept), or, without the
music's onsets, renumbered from the old first downbeat when a meter is forced, else unknown.
The check runs in every mode placed on beats (the key-pose modes and ``moves``); its evidence of the
dancer's beat is the stillness of a dancer who stops (key-pose modes) or the steps of one who never
does (``moves``; :func:`evidence_for`). The check's verdict, its evidence and what was corrected go
into ``Beats.check`` (the report's ``beat_check``); its warning names the problem and the fix. Beats the user adjusted by hand are
not checked (their grid is the user's word). Nothing here writes into the scene.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ...core.errors import InvalidInputError
from ...run_options import BEAT_CHECKS, RunOptions
from ...run_result import Beats, TakeClock, finite_or_none


def check_grid(beats: Beats, take, clock: TakeClock, options: RunOptions) -> tuple[Beats, list[str]]:
    """The beats as the dancer's check leaves them, and the warnings to add.

    Parameters
    ----------
    beats : Beats
        Sorted, unique, on the scene's clock.
    take : blender.read.Take
        ``positions`` (role -> (n_frames, 3) metres) sampled on ``clock``.
    clock : TakeClock
        The take's clock (frame0 = motion frame 0).
    options : RunOptions
        ``beat_check`` (``motion`` or ``none``) and ``beat.meter`` (a forced meter is kept).

    Returns
    -------
    (Beats, list of str)
        With ``check`` filled in (``{"method": "none"}`` when not asked); corrected when the check
        says so.
    """
    from ...core.beat_check import check_beats

    if options.beat_check not in BEAT_CHECKS:
        raise InvalidInputError(f"beat check must be one of {BEAT_CHECKS}, got {options.beat_check!r}")
    if options.beat_check == "none":
        return dataclasses.replace(beats, check={"method": "none"}), []
    if beats.adjusted:
        return dataclasses.replace(beats, check={"method": "motion", "verdict": "skipped", "corrected": False,
                                                 "why": f"the beats were adjusted by hand ({beats.adjusted})"}), []
    times_s = clock.seconds(beats.frames)  # take clock: motion frame 0 at 0 s
    evidence = evidence_for(options.keypose.mode)
    c = check_beats(times_s, take.positions, fps=clock.fps, motion_start_s=0.0, corrected=True, evidence=evidence)
    record = {"method": "motion", "evidence": evidence, "verdict": c.verdict, "ratio": None if c.ratio is None else str(c.ratio),
              "motion_tempo_bpm": finite_or_none(c.motion_tempo_bpm),
              "phase_offset_beats": float(c.phase_offset_beats), "confidence": float(c.confidence),
              "corrected": False, "why": c.warning, "tempo_before_bpm": finite_or_none(beats.tempo_bpm),
              "n_beats_before": int(beats.frames.size)}
    warnings = [c.warning] if c.warning else []
    if not c.corrects or c.corrected_beats_s is None or c.corrected_beats_s.size < 2:
        return dataclasses.replace(beats, check=record), warnings
    fixed = _on_grid(beats, clock.frames(c.corrected_beats_s), options, tempo_bpm=c.motion_tempo_bpm)
    record.update(corrected=True, correction=_what(c), tempo_after_bpm=finite_or_none(fixed.tempo_bpm),
                  n_beats_after=int(fixed.frames.size), meter_after=fixed.meter)
    warnings.append(f"beat check: corrected the beat grid ({_what(c)}); --beat-check none keeps the music's grid")
    return dataclasses.replace(fixed, check=record), warnings


def evidence_for(mode: str) -> str:
    """The dancer's evidence of the beat in ``mode``: ``"steps"`` for ``moves`` (flowing dances that never
    stop), ``"stillness"`` for the key-pose modes (a key pose is a stop on the beat)."""
    from ...core.detect import MOVES_MODE

    return "steps" if mode == MOVES_MODE else "stillness"


def _what(c) -> str:
    """What the correction did, in words."""
    return {"double": "doubled the tempo", "halve": "halved the tempo",
            "three_halves": "tempo x 3/2", "two_thirds": "tempo x 2/3",
            "half_beat_off": "shifted by half a beat"}.get(c.verdict, c.verdict) + \
        (f", offset {c.phase_offset_beats:g} beat" if c.verdict != "half_beat_off" and c.phase_offset_beats else "")


def _on_grid(beats: Beats, frames: np.ndarray, options: RunOptions, *, tempo_bpm) -> Beats:
    """``beats`` moved onto the (float scene) ``frames`` of the dancer's grid: audio times and strength
    interpolated/read there, the counts found again."""
    from ...core.meter import bar_numbers, estimate_meter, renumber_from_downbeat

    old = np.asarray(beats.frames, dtype=float)
    audio_s = None if beats.audio_s is None else np.interp(frames, old, np.asarray(beats.audio_s, float))
    strength, counts, meter, conf = None, None, None, 0.0
    result = beats.result
    if result is not None and audio_s is not None and result.onset_fps > 0 and result.onset.size:
        onset = np.asarray(result.onset, dtype=float)
        idx = np.clip(np.rint(audio_s * result.onset_fps - 0.5).astype(int), 0, onset.size - 1)
        strength = np.clip(onset[idx] / max(float(onset.max()), 1e-12), 0.0, 1.0)
        m = estimate_meter(idx, onset=onset, meter=options.beat.meter)
        counts, meter, conf = m.beat_in_bar, m.meter, m.confidence
    elif options.beat.meter is not None:
        downs = old[beats.counts() == 1]
        meter = options.beat.meter
        counts = renumber_from_downbeat(frames, meter=meter, downbeat_s=float(downs[0] if downs.size else frames[0]))
        conf = 1.0
    if meter is None:
        counts = None
    return dataclasses.replace(beats, frames=frames, audio_s=audio_s, strength=strength, tempo_bpm=tempo_bpm,
                               beat_in_bar=counts, meter=meter, meter_confidence=float(conf),
                               bar=None if counts is None else bar_numbers(counts))

"""The grid the music and the dancer agree on (issue 19): the music's candidate grids chosen among again
with the dancer's support.

The robust tracker weighs candidate grids on the music's evidence alone (:mod:`.grid_choice`: the
tracker's grid, twice and half its tempo, half a beat shifted, each with its bars) and keeps them all in
``BeatResult.candidates``. With a take, :func:`joint_choice` adds to each candidate's music score the
dancer's support of it (:func:`.dancer_grid.dancer_support`, the same log10 units; 0 where the dancer is
silent) and chooses again (:func:`.grid_choice.choose`, minimum Bayes risk). So the music decides where
the dancer is silent, and the dancer overrules it only with more evidence than the music has against the
grid (the feet alone never ask for a finer grid: steps on the eighths cannot fake it). The record lists
the runner-ups with their totals: the report's ``beat_check.alternatives``.
"""

from __future__ import annotations

import numpy as np

from .beat_grid import BeatGrid
from .dancer_grid import dancer_support
from .grid_choice import GridCandidate, choose, meter_confidence

#: The corrections of a grid: verdict -> (its tempo over the music's, the report's ``ratio``, in words). The
#: dancer's own check (:mod:`.beat_check`) names its corrections the same way.
CORRECTIONS = {"double": (2.0, "2", "doubled the tempo"), "halve": (0.5, "1/2", "halved the tempo"),
               "half_beat_off": (1.0, "1", "shifted by half a beat")}


def _same_grid(a: GridCandidate, b: GridCandidate) -> bool:
    return a.times_s.size == b.times_s.size and bool(np.allclose(a.times_s, b.times_s, atol=1e-6))


def _per_grid(support):
    """``support`` computed once per grid: the dancer speaks to the beats, not to the bars, and the candidates
    of one grid (its meters and phases) share their beats (40 candidates, about 6 grids)."""
    memo: dict = {}

    def once(times_s, beat_in_bar=None):
        t = np.asarray(times_s, dtype=float)
        key = (t.size, round(float(t[0]), 6), round(float(t[-1]), 6)) if t.size else (0,)
        if key not in memo:
            memo[key] = support(t)
        return memo[key]

    return once


def _verdict(music: GridCandidate, joint: GridCandidate) -> tuple[str, float]:
    ratio = joint.tempo_bpm / music.tempo_bpm
    return min(CORRECTIONS, key=lambda v: abs(np.log(ratio / CORRECTIONS[v][0]))), ratio


def alternatives_record(choice, *, start_s: float = 0.0) -> list[dict]:
    """The runner-up grids of ``choice`` as report rows: tempo, meter, phase, total score, why, first beat (s)."""
    return [{"tempo_bpm": round(float(c.tempo_bpm), 2), "meter": c.meter, "phase": int(c.phase),
             "level": c.level, "score": round(float(score), 3), "why": c.why,
             "first_beat_s": round(float(c.times_s[0]) + start_s, 4) if c.times_s.size else None}
            for c, score in zip(choice.alternatives, choice.scores[1:])]


def _grid_of(beats: BeatGrid, c: GridCandidate, conf: float, *, onset, onset_fps: float) -> BeatGrid:
    """``beats`` moved onto candidate ``c`` (music clock) on ``beats``' clock, within its span."""
    off = float(np.median(beats.seconds() - beats.audio_s))  # take s - music s
    audio_s = np.asarray(c.times_s, dtype=float)
    half = 0.5 * 60.0 / c.tempo_bpm
    lo, hi = float(beats.audio_s.min()) - half, float(beats.audio_s.max()) + half
    keep = (audio_s >= lo) & (audio_s <= hi)
    audio_s = audio_s[keep]
    counts = None if c.beat_in_bar is None else np.asarray(c.beat_in_bar)[keep]
    strength = None
    if onset is not None and onset_fps > 0 and np.size(onset):
        d = np.asarray(onset, dtype=float)
        idx = np.clip(np.rint(audio_s * onset_fps - 0.5).astype(int), 0, d.size - 1)
        strength = np.clip(d[idx] / max(float(d.max()), 1e-12), 0.0, 1.0)
    return BeatGrid(times=(audio_s + off) * beats.rate, rate=beats.rate, audio_s=audio_s, strength=strength,
                    beat_in_bar=counts, meter=c.meter if counts is not None else None,
                    meter_confidence=conf if counts is not None else 0.0, tempo_bpm=float(c.tempo_bpm))


def joint_choice(beats: BeatGrid, candidates, positions, *, fps: float, evidence: str, onset=None,
                 onset_fps: float = 0.0) -> tuple[BeatGrid, dict, tuple[str, ...]] | None:
    """The grid chosen by the music and the dancer together, its record and warnings; None when the music
    left nothing to choose (no candidates of another tempo level or phase: beats from a file or markers,
    the paper's tracker, a tempo hint: no other tempo level), so the dancer's own check decides.

    Parameters
    ----------
    beats : BeatGrid, the music's choice on the take's clock, with its music times ``audio_s``
    candidates : sequence of :class:`.grid_choice.GridCandidate`, on the music's clock (``BeatResult.candidates``),
        the music's choice first
    positions : mapping role -> np.ndarray [shape=(n_frames, 3)], metres, z up
    fps : float, frames per second of ``positions``
    evidence : ``"stillness"`` or ``"steps"`` (:func:`.dancer_grid.dancer_support`)
    onset, onset_fps : the tracker's D(t) (music clock) and its frame rate: the strength of a new grid's beats
    """
    cands = list(candidates)
    if not {"x2", "x1/2"} & {c.level.split()[-1] for c in cands} or beats.audio_s is None or beats.size < 2 \
            or not np.all(np.isfinite(beats.audio_s)):
        return None
    start_s = float(np.median(beats.audio_s - beats.seconds()))  # music time of the take's time 0
    support = _per_grid(dancer_support(positions, fps, evidence=evidence, motion_start_s=start_s))
    music, joint = cands[0], choose(cands, dancer=support)  # the music's choice comes first (BeatResult.candidates)
    on_music, on_joint = support(music.times_s), support(joint.chosen.times_s)
    record = {"method": "motion", "evidence": evidence, "decided_by": "music and dancer",
              "tempo_before_bpm": float(music.tempo_bpm), "n_beats_before": beats.size,
              "dancer_score": round(float(on_joint.score), 3), "music_score": round(float(joint.chosen.music_score), 3),
              "why": joint.why, "grid_why": joint.why, "alternatives": alternatives_record(joint, start_s=-start_s)}
    if _same_grid(music, joint.chosen):
        others = [(c, support(c.times_s).score) for c in cands if not _same_grid(c, music)]
        lead = on_music.score - max([s for _, s in others], default=0.0)  # the dancer's own preference
        # the confidence is the grid kept's, against the best other grid, on the music and the dancer together
        # (a dancer who prefers another grid and is outweighed by the music leaves it "unsure", not confident)
        margin = music.music_score + on_music.score - max([c.music_score + s for c, s in others], default=np.inf)
        record.update(verdict="agree" if lead > 0 else "unsure", ratio="1", corrected=False,
                      confidence=float(1.0 / (1.0 + 10.0 ** -margin)) if on_music.score else 0.0,
                      motion_tempo_bpm=float(music.tempo_bpm), phase_offset_beats=0.0)
        return beats, record, ()
    verdict, ratio = _verdict(music, joint.chosen)
    gain = (joint.chosen.music_score + on_joint.score) - (music.music_score + on_music.score)
    fixed = _grid_of(beats, joint.chosen, meter_confidence(joint, cands), onset=onset, onset_fps=onset_fps)
    _, ratio_text, what = CORRECTIONS[verdict]
    record.update(verdict=verdict, ratio=ratio_text,
                  corrected=True, confidence=float(1.0 / (1.0 + 10.0 ** -gain)),
                  motion_tempo_bpm=float(joint.chosen.tempo_bpm), phase_offset_beats=0.5 if verdict ==
                  "half_beat_off" else 0.0, correction=what, tempo_after_bpm=float(fixed.tempo_bpm),
                  n_beats_after=fixed.size, meter_after=fixed.meter)
    warning = (f"beat check: corrected the beat grid ({what}): the dancer and the music agree on "
               f"{joint.chosen.tempo_bpm:.0f} BPM rather than the music's {music.tempo_bpm:.0f} "
               f"({on_joint.why}); --beat-check none keeps the music's grid")
    record["why"] = warning
    return fixed, record, (warning,)


__all__ = ["joint_choice", "alternatives_record", "CORRECTIONS"]

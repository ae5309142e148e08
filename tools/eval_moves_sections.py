"""Sections of ``tools/eval_moves.py`` beyond the flowing dances and the salsa: ballroom-like figures, two
dancers sharing a move vocabulary, two performances compared, and the real Dance-with-Melody takes.

- ``ballroom``: every scenario of ``dance_keypose_synth.ballroom`` (partners' frame, travel round the room,
  rise and fall, figures of 6 beats in 4/4, mirrored figures), with the true meter and with beats only;
  the same metrics as the flowing dances (``eval_moves.run_take``).
- ``pairs``: two dancers of one choreography, each cut into moves (true beats and meter) and labelled,
  then named through one shared vocabulary (``core/vocabulary.py``), in order; over the true moves of
  both takes, the pairs (one move in each take) of the same true figure: recall = labelled alike,
  precision = of the pairs labelled alike, the same figure. Ballroom pairs:
  ``make_ballroom_pair`` (another build, the second dancer late, larger and dancing another figure once:
  those figures are left out of the truth); flowing pairs: the take and its mirror image at 0.92 scale (a
  smaller partner dancing the mirrored choreography).
- ``compare``: ``core/compare.py`` on the ballroom pairs: of the three notes (late, larger, different),
  how many have a bar flagged with them, and how many bars are flagged in all.
- ``dwm``: the Dance-with-Melody waltz and cha-cha (no annotations: plausibility), beats tracked from their
  music: moves, median move length (beats), share of boundaries on the tracker's downbeats, labels.
"""

from __future__ import annotations

import numpy as np

from dance_keypose.core.compare import Performance, compare
from dance_keypose.core.labels import label_segments
from dance_keypose.core.moves import detect_moves
from dance_keypose.core.vocabulary import label_with_vocabulary


def mirrored_partner(positions: dict, scale: float = 0.92) -> dict:
    """The take mirrored left-right (world x negated, left and right roles exchanged) and scaled."""
    def other(r):
        return r[:-2] + ("_r" if r.endswith("_l") else "_l") if r.endswith(("_l", "_r")) else r
    return {other(r): p * np.array([-scale, scale, scale]) for r, p in positions.items()}


def _moves_of(sc_take: dict, truth_bounds: np.ndarray) -> list:
    """Our label for each true move of a take (its longest-overlapping move span)."""
    spans = [sp for seg in sc_take["labels"].segments for sp in seg.spans()]
    fps = sc_take["fps"]
    seg_t = np.array([(a / fps, (b + 1) / fps) for (a, b), _ in spans])
    out = []
    for t0, t1 in zip(truth_bounds[:-1], truth_bounds[1:]):
        ov = np.clip(np.minimum(seg_t[:, 1], t1) - np.maximum(seg_t[:, 0], t0), 0, None)
        out.append(spans[int(np.argmax(ov))][1])
    return out


def shared_vocabulary_pairs(takes: list) -> dict:
    """``takes``: dicts with positions, fps, beats, beat_in_bar, bounds_s, labels (true), keep (bool per move).
    Labels both through one vocabulary; cross-take same-figure pair recall and precision."""
    vocab, ours = None, []
    for i, t in enumerate(takes):
        res = detect_moves(t["positions"], fps=t["fps"], beat_times_s=t["beats"], beat_in_bar=t["beat_in_bar"])
        lab = label_segments(t["positions"], fps=t["fps"], segments=res.segments, beat_times_s=t["beats"],
                             beat_in_bar=t["beat_in_bar"])
        lab, vocab = label_with_vocabulary(t["positions"], fps=t["fps"], labels=lab, beat_times_s=t["beats"],
                                           vocabulary=vocab, source=f"take {i}")
        ours.append(_moves_of({**t, "labels": lab}, np.asarray(t["bounds_s"])))
    (ta, tb), (oa, ob) = takes, ours
    same_true = same_ours = both = 0
    for i, (la, ka) in enumerate(zip(ta["labels"], ta["keep"])):
        for j, (lb, kb) in enumerate(zip(tb["labels"], tb["keep"])):
            if not (ka and kb):
                continue
            st, so = la == lb, oa[i] == ob[j]
            same_true, same_ours, both = same_true + st, same_ours + so, both + (st and so)
    return {"pair_recall": both / same_true if same_true else float("nan"),
            "pair_precision": both / same_ours if same_ours else float("nan"), "entries": len(vocab.entries),
            "our_labels": "".join(o if len(o) == 1 else f"[{o}]" for o in oa) + " | "
            + "".join(o if len(o) == 1 else f"[{o}]" for o in ob)}


def _take_dict(positions, plan, keep=None) -> dict:
    return {"positions": positions, "fps": 120.0, "beats": plan.beat_times_s, "beat_in_bar": plan.beat_in_bar,
            "bounds_s": plan.boundary_times_s, "labels": plan.labels,
            "keep": keep if keep is not None else [True] * len(plan.labels)}


def ballroom_pairs(name: str, seed: int) -> tuple:
    from dance_keypose_synth.ballroom import make_ballroom_pair

    a, b = make_ballroom_pair(name, seed=seed)
    keep = [note != "different" for note in b.plan.dancer_notes]
    return a, b, [_take_dict(a.take.positions(), a.plan), _take_dict(b.take.positions(), b.plan, keep)]


def flow_pairs(name: str, seed: int) -> list:
    from dance_keypose_synth import make_scenario

    sc = make_scenario(name, seed=seed, with_music=False)
    pos = sc.take.positions()
    return [_take_dict(pos, sc.plan), _take_dict(mirrored_partner(pos), sc.plan)]


def compare_notes(a, b) -> dict:
    """Of the second dancer's notes, which have a bar flagged with them; bars flagged in all."""
    c = compare(*(Performance(s.take.positions(), s.take.fps, s.plan.beat_times_s, s.plan.beat_in_bar)
                  for s in (a, b)))
    beats, starts = b.plan.beat_times_s, b.plan.move_start_beats
    found = {}
    for i, note in enumerate(b.plan.dancer_notes):
        if note:
            t0, t1 = beats[starts[i]], beats[starts[i + 1]]
            found[note] = any(note in f.split() for (_, j), f in zip(c.pairs, c.flags)
                              if min(t1, c.bars_b[j][1]) - max(t0, c.bars_b[j][0]) > 0)
    return {**found, "flagged": sum(bool(f) for f in c.flags), "bars": len(c.flags)}


def dwm_plausibility(folder) -> dict:
    """Moves and labels of a Dance-with-Melody take on the beats its music gives (no annotations)."""
    from eval_real import load_take

    from dance_keypose.core.audio import load_audio
    from dance_keypose.core.beats import track_beats

    pos, offset_s, n = load_take(folder)
    samples, sr = load_audio(folder / "audio.mp3")
    r = track_beats(samples[int(round(offset_s * sr)):int(round((offset_s + n / 25.0) * sr))], sr=sr)
    beats = np.asarray(r.beat_times_s, dtype=float)
    bib = np.asarray(r.beat_in_bar) if r.meter is not None and np.all(np.asarray(r.beat_in_bar) >= 1) else None
    res = detect_moves(pos, fps=25.0, beat_times_s=beats, beat_in_bar=bib, meter_confidence=float(r.meter_confidence))
    lab = label_segments(pos, fps=25.0, segments=res.segments, beat_times_s=beats, beat_in_bar=bib,
                         meter_confidence=float(r.meter_confidence))
    k = np.searchsorted(beats, res.key_pose_times_s - 1e-6)
    lengths = np.diff(k)
    on_down = float(np.mean(bib[np.clip(k, 0, beats.size - 1)] == 1)) if bib is not None and k.size else float("nan")
    counts = np.array(list(lab.counts.values()))
    return {"tempo_bpm": float(r.tempo_bpm or np.nan), "meter": r.meter, "moves": int(res.key_pose_times_s.size),
            "median_move_beats": float(np.median(lengths)) if lengths.size else float("nan"),
            "on_downbeats": on_down, "labels": " ".join(lab.labels),
            "share_alike": float(counts[counts > 1].sum() / counts.sum()) if counts.size else float("nan")}


__all__ = ["ballroom_pairs", "flow_pairs", "shared_vocabulary_pairs", "compare_notes", "dwm_plausibility",
           "mirrored_partner"]

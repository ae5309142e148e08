"""Segments read as sequences of bars: which bars a segment is made of, and which segments are two moves.

A move starts on a bar line and lasts whole bars, so a take's bars are the finest units its moves
are made of. :mod:`.labels` clusters the bars (as it clusters segments) and hands the bar classes
here:

- :func:`bar_spans`: the take's bars as inclusive sample ranges (a lead-in before the first
  downbeat and the rest after the last one included);
- :func:`segment_runs`: the bars of each segment (those whose middle lies in it; a segment
  holding no bar's middle takes the bar it overlaps most) as runs of one class -- a move that
  repeats a one-bar cycle is one run however many bars it lasts;
- :func:`read_segments`: the words and compounds: a segment's sequence of run classes is its
  *word*. A word another segment also has is a move; a word no other segment has, which splits
  into two or more consecutive pieces of which at least half are other segments' words, is those
  moves danced one after the other without a boundary between them (a compound, ``"A+B"``; the
  fewest pieces, a run no word covers being a move of its own and counting as two pieces); any
  other word is a move of its own. Two neighbouring segments whose words no other segment has,
  and which together make the word of at least two other segments, are the halves of that move
  (a boundary inside it): both take its word. A boundary off a bar line leaves the edge of a bar
  in the segment beside the one holding its middle: an edge of at least :data:`MIN_EDGE_BAR` of
  the bar is a piece of its own, named as that bar's move.

Pure combinatorics: no distances here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SegmentReading:
    """How a segment reads in bars.

    Attributes
    ----------
    pieces : tuple of tuple, the words the segment is made of (one for a move, >= 2 for a compound)
    spans : tuple of (start, end), inclusive samples of each piece, inside the segment, covering it
    """

    pieces: tuple
    spans: tuple

    @property
    def compound(self) -> bool:
        return len(self.pieces) > 1


def bar_spans(downbeat_s: np.ndarray, *, fps: float, n_frames: int) -> list:
    """Inclusive sample ranges of the bars between the downbeats (s), with the lead-in and the rest.

    Parameters
    ----------
    downbeat_s : np.ndarray [shape=(k,)], times (s) of the downbeats inside the take, increasing
    fps : float, samples per second
    n_frames : int, samples in the take

    Returns
    -------
    list of (start, end), covering ``0 .. n_frames - 1`` in order (a lead-in or a rest shorter
    than a sample is left out)
    """
    cuts = np.unique(np.clip(np.rint(np.asarray(downbeat_s, dtype=float) * fps).astype(int), 0, n_frames))
    edges = np.unique(np.concatenate([[0], cuts, [n_frames]]))
    return [(int(a), int(b) - 1) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def segment_runs(segments, bars, bar_class) -> list:
    """Per segment, its bars grouped into runs of one class: a list of ``(class, [bar indices])``.

    Parameters
    ----------
    segments : sequence of (start, end), inclusive samples, in order, covering the take
    bars : sequence of (start, end), inclusive samples (:func:`bar_spans`)
    bar_class : sequence of int, the class of each bar
    """
    mids = np.array([(a + b) / 2.0 for a, b in bars])
    out = []
    for a, b in segments:
        inside = [int(i) for i in np.flatnonzero((mids >= a) & (mids <= b + 0.5))]
        if not inside:
            overlap = [min(b, e) - max(a, s) for s, e in bars]
            inside = [int(np.argmax(overlap))]
        runs: list = []
        for i in inside:
            if runs and runs[-1][0] == int(bar_class[i]):
                runs[-1][1].append(i)
            else:
                runs.append((int(bar_class[i]), [i]))
        out.append(runs)
    return out


def _fewest_pieces(word: tuple, known: set):
    """The split of ``word`` into consecutive pieces, each a word in ``known`` or a single run no
    word covers, with the fewest pieces (an unknown run counting twice); None when fewer of its pieces
    are known words than not (a segment of mostly unseen bars is a move of its own, not a compound
    of one known move and several unnamed ones)."""
    n = len(word)
    best: list = [None] * (n + 1)  # (cost, pieces)
    best[0] = (0, [])
    for j in range(1, n + 1):
        for i in range(j):
            if best[i] is None:
                continue
            if word[i:j] in known:
                cost = best[i][0] + 1
            elif j == i + 1:
                cost = best[i][0] + 2
            else:
                continue
            if best[j] is None or cost < best[j][0]:
                best[j] = (cost, best[i][1] + [(i, j)])
    pieces = best[n][1]
    n_known = sum(word[i:j] in known for i, j in pieces)
    return pieces if n_known and n_known >= len(pieces) - n_known else None


def _joined(a: tuple, b: tuple) -> tuple:
    """Word ``a`` then word ``b``, a run that goes on across the junction counted once."""
    return a + b[1:] if a and b and a[-1] == b[0] else a + b


def _split_moves(words: list) -> dict:
    """Segments that are the two halves of a move: ``{index: the whole move's word}``.

    Two neighbouring segments whose words no other segment has, and which together make the word
    of at least two other segments, are one move with a boundary inside it (left to right, each
    segment in one pair at most)."""
    out: dict = {}
    for k in range(len(words) - 1):
        if k in out:
            continue
        rest = words[:k] + words[k + 2:]
        whole = _joined(words[k], words[k + 1])
        if words[k] not in rest and words[k + 1] not in rest and rest.count(whole) >= 2:
            out[k] = out[k + 1] = whole
    return out


#: Least part of a bar (fraction of its samples) a segment must hold, of a bar whose middle lies in
#: another segment, for those samples to be a part of their own, named as that bar's move.
MIN_EDGE_BAR = 0.25


def read_segments(segments, bars, bar_class) -> list:
    """Each segment's reading: a move (one piece: its word, or the whole move's it is half of), or a
    compound of other segments' moves.

    A boundary off a bar line leaves the end of a bar in the next segment (or its start in the
    one before), while the bar belongs to the segment holding its middle; when that edge is at least
    :data:`MIN_EDGE_BAR` of the bar and its move differs from the segment's own at that end, its
    samples are a piece of their own named as the move the bar is part of (so a segment starting a
    beat before or after its move's bar line labels that beat as the move it belongs to).

    Parameters are those of :func:`segment_runs`.

    Returns
    -------
    list of SegmentReading, one per segment
    """
    runs = segment_runs(segments, bars, bar_class)
    words = [tuple(c for c, _ in r) for r in runs]
    halves = _split_moves(words)
    readings = []  # per segment: [(piece word, (start, end), bar indices)]
    for k, (word, seg_runs) in enumerate(zip(words, runs)):
        a, b = segments[k]
        if k in halves:
            readings.append([(halves[k], (int(a), int(b)), [i for _, ids in seg_runs for i in ids])])
            continue
        others = [halves.get(j, w) for j, w in enumerate(words) if j != k]
        split = None
        if word not in others and len(word) > 1:
            split = _fewest_pieces(word, set(others))
        if split is None or len(split) < 2:
            split = [(0, len(word))]
        pieces = []
        for n, (i, j) in enumerate(split):
            start = a if n == 0 else bars[seg_runs[i][1][0]][0]
            end = b if n == len(split) - 1 else bars[seg_runs[j - 1][1][-1]][1]
            pieces.append((word[i:j], (int(max(a, start)), int(min(b, end))),
                           [x for _, ids in seg_runs[i:j] for x in ids]))
        readings.append(pieces)
    owner = {x: piece for pieces in readings for piece, _, ids in pieces for x in ids}
    return [_with_edges(pieces, segments[k], bars, owner) for k, pieces in enumerate(readings)]


def _with_edges(pieces: list, segment, bars, owner: dict) -> SegmentReading:
    """A segment's reading with the edges of other segments' bars as pieces (see :func:`read_segments`)."""
    a, b = (int(v) for v in segment)
    own = {x for _, _, ids in pieces for x in ids}
    out = [(w, span) for w, span, _ in pieces]
    for x, (s, e) in enumerate(bars):
        if x in own or x not in owner or e < a or s > b:
            continue
        lo, hi = max(a, s), min(b, e)
        if hi - lo + 1 < MIN_EDGE_BAR * (e - s + 1):
            continue
        if lo == a and owner[x] != out[0][0] and hi < out[0][1][1]:
            out[0] = (out[0][0], (hi + 1, out[0][1][1]))
            out.insert(0, (owner[x], (lo, hi)))
        elif hi == b and owner[x] != out[-1][0] and lo > out[-1][1][0]:
            out[-1] = (out[-1][0], (out[-1][1][0], lo - 1))
            out.append((owner[x], (lo, hi)))
    return SegmentReading(tuple(w for w, _ in out), tuple(span for _, span in out))


__all__ = ["SegmentReading", "bar_spans", "segment_runs", "read_segments"]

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
  into two or more consecutive pieces of which at least one is another segment's word, is those
  moves danced one after the other without a boundary between them (a compound, ``"A+B"``; the
  fewest pieces, a run no word covers being a move of its own and counting as two pieces); any
  other word is a move of its own. Two neighbouring segments whose words no other segment has,
  and which together make the word of at least two other segments, are the halves of that move
  (a boundary inside it): both take its word.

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
    word covers, with the fewest pieces (an unknown run counting twice); None when no piece is known."""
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
    return pieces if any(word[i:j] in known for i, j in pieces) else None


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


def read_segments(segments, bars, bar_class) -> list:
    """Each segment's reading: a move (one piece: its word, or the whole move's it is half of), or a
    compound of other segments' moves.

    Parameters are those of :func:`segment_runs`.

    Returns
    -------
    list of SegmentReading, one per segment
    """
    runs = segment_runs(segments, bars, bar_class)
    words = [tuple(c for c, _ in r) for r in runs]
    halves = _split_moves(words)
    out = []
    for k, (word, seg_runs) in enumerate(zip(words, runs)):
        if k in halves:
            out.append(SegmentReading((halves[k],), (tuple(int(v) for v in segments[k]),)))
            continue
        others = [halves.get(j, w) for j, w in enumerate(words) if j != k]
        split = None
        if word not in others and len(word) > 1:
            split = _fewest_pieces(word, set(others))
        if split is None or len(split) < 2:
            split = [(0, len(word))]
        a, b = segments[k]
        spans = []
        for n, (i, j) in enumerate(split):
            start = a if n == 0 else bars[seg_runs[i][1][0]][0]
            end = b if n == len(split) - 1 else bars[seg_runs[j - 1][1][-1]][1]
            spans.append((int(max(a, start)), int(min(b, end))))
        out.append(SegmentReading(tuple(word[i:j] for i, j in split), tuple(spans)))
    return out


__all__ = ["SegmentReading", "bar_spans", "segment_runs", "read_segments"]

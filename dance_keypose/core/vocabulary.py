"""One move vocabulary across takes: the same figure, in two takes or by two dancers, gets one name.

A :class:`Vocabulary` holds one entry per figure seen: the vectors of its first segments (up to
:data:`MAX_EXEMPLARS` exemplars, :func:`.segment_features.segment_vectors`: resampled in beat time, body
frame, the take's own standardisation -- so two dancers of other builds compare), their durations (beats) and
its *radius*, how far a segment may lie from it and still be that figure. A take is matched label by label
(:func:`apply`): each of the take's labels (its own clustering, :mod:`.labels`) takes the entry whose nearest
exemplar is nearest its segments on average (mirrored or not, :func:`.segment_features.cross_distances`) when
that mean distance is inside the entry's radius; otherwise it becomes a new entry, whose radius is the take's
own scale of "the same figure": the median distance between segments sharing a label (the widest member
distance from the mean when larger). A label is matched only to an entry nearer than the take's nearest other
label: an entry that is farther is not this figure. Entries are named ``"A"``, ``"B"``, ... in the order the
vocabulary met them; a take's labels are renamed after them, so the labels mean the same across every take
that shares the file.

The file is JSON (``{"schema": 1, "kind": "dance_keypose.vocabulary", "dims": [...], "n_samples": 32,
"entries": [{name, vectors, durations, radius, count, sources, per_source}]}``; ``per_source``: the segments each
take gave at its last run, so a take run again replaces its share), read and written by :mod:`.vocabulary_file`
(one take's use of it, under a lock); :func:`merge` joins two vocabularies (the second's entries not inside
one of the first's radius are added, renamed).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, replace

import numpy as np

from . import body
from .errors import InvalidInputError
from .labels import SegmentLabels, label_name
from .move_params import LabelParams
from .segment_features import cross_distances, segment_vectors, standard_tracks

#: Version of the vocabulary file's layout.
VOCABULARY_SCHEMA = 1
KIND = "dance_keypose.vocabulary"


#: Segments an entry keeps as its exemplars (the first it met): enough to span a figure's variants
#: (mirrored, by two dancers) while a vocabulary of many takes stays a small file.
MAX_EXEMPLARS = 8


@dataclass(frozen=True)
class VocabularyEntry:
    """One figure: ``vectors`` ``(k, d)`` and ``durations`` ``(k,)`` (beats) of its exemplar segments,
    ``radius`` (distance units of :mod:`.segment_features`), ``count`` segments seen, ``sources`` (takes),
    ``per_source`` the segments each named take gave at its last run (a take run again replaces its own, so a
    re-run does not count its segments twice; files written before it have none: their counts stay)."""

    name: str
    vectors: np.ndarray
    durations: np.ndarray
    radius: float
    count: int = 1
    sources: tuple = ()
    per_source: tuple = ()  # ((source, n), ...)

    def without(self, source: str) -> VocabularyEntry:
        """This entry before ``source``'s last run (its count less what that run gave; the exemplars stay)."""
        per = dict(self.per_source)
        if not source or source not in per:
            return self
        n = per.pop(source)
        return replace(self, count=max(self.count - n, 0), per_source=tuple(per.items()))

    def distances(self, vectors, mirrored, durations, params: LabelParams) -> tuple[np.ndarray, np.ndarray]:
        """Each segment's distance to its nearest exemplar (the mirror's when nearer and ``params.mirror``),
        and whether the mirror was the nearer."""
        plain = replace(params, mirror=False)
        d = cross_distances(vectors, durations, self.vectors, self.vectors, self.durations, params=plain)[0].min(axis=1)
        if not params.mirror:
            return d, np.zeros(d.shape, dtype=bool)
        dm = cross_distances(mirrored, durations, self.vectors, self.vectors, self.durations,
                             params=plain)[0].min(axis=1)
        return np.minimum(d, dm), dm < d

    def joined(self, vectors, durations, count: int, sources: tuple, *, per_source=(),
               exemplars: bool = True) -> VocabularyEntry:
        """This entry with ``count`` more segments of ``sources`` (``per_source``: their shares, added to the
        entry's), their ``vectors`` kept as exemplars while there is room (``exemplars``)."""
        room = max(0, MAX_EXEMPLARS - len(self.vectors)) if exemplars else 0
        per = dict(self.per_source)
        for src, n in dict(per_source).items():
            per[src] = per.get(src, 0) + int(n)
        return replace(self, vectors=np.concatenate([self.vectors, vectors[:room]]),
                       durations=np.concatenate([self.durations, durations[:room]]), count=self.count + count,
                       sources=tuple(dict.fromkeys(self.sources + tuple(sources))), per_source=tuple(per.items()))


@dataclass(frozen=True)
class Vocabulary:
    """The entries, and the layout their vectors share (``dims`` per sample, ``n_samples``)."""

    dims: tuple
    n_samples: int
    entries: tuple = ()

    def names(self) -> tuple:
        return tuple(e.name for e in self.entries)


@dataclass(frozen=True)
class Matched:
    """Per segment of a take: its entry's name and its distance to it (the mirrored one when nearer)."""

    entries: tuple
    distances: tuple
    mirrored: tuple
    new: tuple  # names of the entries this take added


def check_layout(vocab: Vocabulary, dims: tuple, n_samples: int) -> None:
    if tuple(vocab.dims) != tuple(dims) or int(vocab.n_samples) != int(n_samples):
        missing = sorted(set(vocab.dims) ^ set(dims))
        raise InvalidInputError(
            "the move vocabulary was built from takes with other joints or samples "
            f"(differs in {missing[:6] or 'n_samples'}): use a vocabulary file of this rig, or a new file")


def apply(vocab: Vocabulary | None, vectors: np.ndarray, mirrored: np.ndarray, durations: np.ndarray,
          labels, *, dims: tuple, source: str = "", params: LabelParams = LabelParams()) -> tuple:
    """Match a take's labelled segments to the vocabulary, adding its unseen figures.

    Parameters
    ----------
    vocab : Vocabulary or None (None: a new one)
    vectors, mirrored : np.ndarray [shape=(n, d)], the segments' vectors and their mirrors
    durations : np.ndarray [shape=(n,)], beats
    labels : sequence of str, the take's label of each segment (a compound's ``"A+B"`` matched whole)
    dims : tuple of str, the tracks' columns; source : str, the take's name

    Returns
    -------
    (Vocabulary, Matched)
    """
    n_samples = int(params.n_samples)
    before = vocab
    vocab = vocab or Vocabulary(tuple(dims), n_samples)
    check_layout(vocab, dims, n_samples)
    labels = list(labels)
    groups = {lab: [i for i, x in enumerate(labels) if x == lab] for lab in dict.fromkeys(labels)}
    scale = _take_scale(vectors, mirrored, durations, groups, params)
    seen = [bool(source) and source in dict(e.per_source) for e in vocab.entries]  # this take ran before
    entries = [e.without(source) for e in vocab.entries]  # its earlier segments give way to these
    name_of, new = {}, []
    apart = _group_separation(vectors, mirrored, durations, groups, params)
    for lab, idx in groups.items():
        if entries:
            mean = np.array([e.distances(vectors[idx], mirrored[idx], durations[idx], params)[0].mean()
                             for e in entries])
            k = int(np.argmin(mean))
            if mean[k] <= min(entries[k].radius, apart[lab]):
                entries[k] = entries[k].joined(vectors[idx], durations[idx], len(idx), (source,),
                                               per_source=((source, len(idx)),) if source else (),
                                               exemplars=not (k < len(seen) and seen[k]))
                name_of[lab] = entries[k].name
                continue
        centre = vectors[idx].mean(axis=0)
        spread = float(np.max(np.linalg.norm(vectors[idx] - centre, axis=1))) if len(idx) > 1 else 0.0
        entries.append(VocabularyEntry(label_name(len(entries)), vectors[idx][:MAX_EXEMPLARS],
                                       durations[idx][:MAX_EXEMPLARS], max(scale, spread), len(idx), (source,),
                                       ((source, len(idx)),) if source else ()))
        name_of[lab] = entries[-1].name
        new.append(entries[-1].name)
    out = replace(vocab, entries=tuple(entries))
    return out, _matched(before, vectors, mirrored, durations, [name_of[lab] for lab in labels], new, params)


def _group_separation(vectors, mirrored, durations, groups: dict, params: LabelParams) -> dict:
    """Per label of the take: the mean distance of its segments to the nearest other label's (an
    entry farther than that is nearer another of the take's own figures: not a match); inf alone."""
    d, _ = cross_distances(vectors, durations, vectors, mirrored, durations, params=params)
    out = {}
    for lab, idx in groups.items():
        others = [i for i in range(len(vectors)) if i not in set(idx)]
        out[lab] = float(np.min([d[np.ix_(idx, g)].mean() for o, g in groups.items() if o != lab])) if others \
            else float("inf")
    return out


def _take_scale(vectors, mirrored, durations, groups: dict, params: LabelParams) -> float:
    """Median distance between the take's segments that share a label (the spread of one figure);
    without such pairs, the median distance of every segment to its nearest other."""
    d, _ = cross_distances(vectors, durations, vectors, mirrored, durations, params=params)
    np.fill_diagonal(d, np.inf)
    same = [d[i, j] for idx in groups.values() for a, i in enumerate(idx) for j in idx[a + 1:]]
    if same:
        return float(np.median(same))
    near = d.min(axis=1) if d.size else np.zeros(0)
    return float(np.median(near[np.isfinite(near)])) if np.isfinite(near).any() else 0.0


def _matched(before, vectors, mirrored, durations, names, new, params) -> Matched:
    """Per segment: its distance to the nearest other example of its entry -- the entry's exemplars from
    the takes before, or another segment of this take with that name -- None when it has none."""
    index = {e.name: e for e in before.entries} if before is not None else {}
    dists, mirs = [], []
    for i, name in enumerate(names):
        others = [j for j, x in enumerate(names) if x == name and j != i]
        cands = []
        if name in index:
            cands.append(index[name].distances(vectors[i:i + 1], mirrored[i:i + 1], durations[i:i + 1], params))
        if others:
            own = VocabularyEntry(name, vectors[others], durations[others], 0.0)
            cands.append(own.distances(vectors[i:i + 1], mirrored[i:i + 1], durations[i:i + 1], params))
        if not cands:
            dists.append(None)
            mirs.append(False)
            continue
        k = int(np.argmin([d[0] for d, _ in cands]))
        dists.append(float(cands[k][0][0]))
        mirs.append(bool(cands[k][1][0]))
    return Matched(tuple(names), tuple(dists), tuple(mirs), tuple(new))


def label_with_vocabulary(positions, *, fps: float, labels: SegmentLabels, beat_times_s=None,
                          vocabulary: Vocabulary | None = None, source: str = "",
                          params: LabelParams = LabelParams()) -> tuple:
    """A take's labels renamed after the vocabulary's entries, each segment with its entry and distance.

    Parameters
    ----------
    positions, fps, beat_times_s, params : as :func:`.labels.label_segments` (the same as gave ``labels``)
    labels : SegmentLabels of the take
    vocabulary : Vocabulary or None (None: start one)
    source : str, the take's name (recorded in the entries it matches or adds)

    Returns
    -------
    (SegmentLabels, Vocabulary): the relabelled segments (every move matched: a segment, or each part
    of a compound, which keeps its parts' names joined), the updated vocabulary
    """
    moves = TakeMoves.of(positions, fps=fps, labels=labels, beat_times_s=beat_times_s, params=params)
    if not moves.spans:
        return labels, vocabulary
    vocab, m = moves.apply(vocabulary, source, params)
    return moves.renamed(labels, m), vocab


@dataclass(frozen=True)
class TakeMoves:
    """Every move of a take's labels (a segment, or each part of a compound): which segment owns it, its
    frames and label (``spans``), and its vectors, mirrors and durations in the layout ``dims``."""

    owner: list
    spans: list
    vectors: tuple = ()
    dims: tuple = ()

    @classmethod
    def of(cls, positions, *, fps, labels: SegmentLabels, beat_times_s, params: LabelParams) -> TakeMoves:
        arrays, n_frames = body.validate_positions(positions, fps=fps)
        owner = [(i, k) for i, seg in enumerate(labels.segments) for k in range(len(seg.spans()))]
        spans = [labels.segments[i].spans()[k] for i, k in owner]
        if not spans:
            return cls(owner, spans)
        tracks = standard_tracks(arrays, fps=fps, params=params)
        vectors = segment_vectors(tracks, [f for f, _ in spans], fps=float(fps), n_frames=n_frames,
                                  beat_times_s=beat_times_s, n_samples=params.n_samples)
        return cls(owner, spans, tuple(vectors), tuple(tracks.dims))

    def apply(self, vocab, source, params) -> tuple:
        return apply(vocab, *self.vectors, [lab for _, lab in self.spans], dims=self.dims, source=source,
                     params=params)

    def renamed(self, labels: SegmentLabels, m: Matched) -> SegmentLabels:
        out = []
        for i, seg in enumerate(labels.segments):
            ks = [j for j, (o, _) in enumerate(self.owner) if o == i]
            if not seg.parts:
                k = ks[0]
                out.append(replace(seg, label=m.entries[k], entry=m.entries[k], entry_distance=m.distances[k],
                                   entry_mirrored=m.mirrored[k]))
            else:
                parts = tuple((self.spans[k][0], m.entries[k]) for k in ks)
                out.append(replace(seg, label="+".join(lab for _, lab in parts), parts=parts))
        return replace(labels, segments=tuple(out), counts=dict(Counter(s.label for s in out)))


def merge(a: Vocabulary, b: Vocabulary, *, params: LabelParams = LabelParams()) -> Vocabulary:
    """``a`` with the entries of ``b`` that lie outside every entry of ``a``'s radius (renamed after ``a``'s)."""
    check_layout(a, b.dims, b.n_samples)
    entries = list(a.entries)
    for e in b.entries:
        if entries:
            d = np.array([x.distances(e.vectors, e.vectors, e.durations, params)[0].mean() for x in entries])
            k = int(np.argmin(d))
            if d[k] <= entries[k].radius:
                entries[k] = entries[k].joined(e.vectors, e.durations, e.count, e.sources, per_source=e.per_source)
                continue
        entries.append(replace(e, name=label_name(len(entries))))
    return replace(a, entries=tuple(entries))


def to_json(vocab: Vocabulary) -> dict:
    return {"schema": VOCABULARY_SCHEMA, "kind": KIND, "dims": list(vocab.dims), "n_samples": int(vocab.n_samples),
            "entries": [{"name": e.name, "vectors": [[round(float(v), 6) for v in row] for row in e.vectors],
                         "durations": [float(x) for x in e.durations], "radius": float(e.radius),
                         "count": int(e.count),
                         "sources": list(e.sources),
                         "per_source": {src: int(n) for src, n in e.per_source}} for e in vocab.entries]}


def from_json(doc) -> Vocabulary:
    """A vocabulary from its JSON document; InvalidInputError naming what is wrong."""
    if not isinstance(doc, dict) or doc.get("kind") != KIND:
        raise InvalidInputError("not a dance_keypose move vocabulary (its 'kind' is missing or another)")
    if doc.get("schema") != VOCABULARY_SCHEMA:
        raise InvalidInputError(f"move vocabulary schema {doc.get('schema')!r} is not {VOCABULARY_SCHEMA}: "
                                "rebuild it with this version (a new --vocabulary file)")
    try:
        dims, n = tuple(str(d) for d in doc["dims"]), int(doc["n_samples"])
        entries = tuple(
            VocabularyEntry(
                str(e["name"]),
                np.asarray(e["vectors"], dtype=float).reshape(-1, n * len(dims)),
                np.asarray(e["durations"], dtype=float),
                float(e["radius"]),
                int(e.get("count", 1)),
                tuple(e.get("sources", ())),
                tuple((str(src), int(n)) for src, n in dict(e.get("per_source", {})).items()),
            )
            for e in doc["entries"]
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise InvalidInputError(f"move vocabulary is malformed: {exc}") from None
    if any(not len(e.vectors) or e.durations.shape != (len(e.vectors),) or not np.all(np.isfinite(e.vectors))
           or not np.all(e.durations > 0) for e in entries):
        raise InvalidInputError(f"move vocabulary entries must hold {n} x {len(dims)} finite numbers")
    return Vocabulary(dims, n, entries)


__all__ = ["Vocabulary", "VocabularyEntry", "Matched", "TakeMoves", "apply", "check_layout", "label_with_vocabulary",
           "merge", "to_json", "from_json", "VOCABULARY_SCHEMA"]

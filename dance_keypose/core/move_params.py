"""Defaults of the ``moves`` mode (:mod:`.moves`) and of the segment labels (:mod:`.labels`).

Frozen dataclasses, like :mod:`.params`; times are seconds, speeds metres per second, and
lengths of the analysis in beats.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class MoveParams:
    """Parameters of the move boundaries (:func:`dance_keypose.core.moves.detect_moves`)."""

    sigma_s: float = 0.1  # Gaussian smoothing of the positions (s)
    #: Samples per beat of the beat-synchronous pose features (phases 0, 1/n, ... of each beat).
    samples_per_beat: int = 1
    #: Half-widths (beats) of Foote's checkerboard kernels; their novelty curves are averaged.
    kernel_beats: tuple = (4, 8)
    #: Half-widths in bars when the music's meter is given (a bar and two: a two-bar figure is not cut in half,
    #: two one-bar figures are not merged; 4/4 as ``kernel_beats``; 3/4 waltz-like figures, meter known, seeds
    #: 0-2: ballroom_waltz F@1beat 0.55 -> 0.59, flow_waltz unchanged; four bars too lowered the ballroom
    #: figures, tango 0.41 -> 0.38); empty: ``kernel_beats`` always.
    kernel_bars: tuple = (1, 2)
    #: Share of the structure-feature novelty (:func:`dance_keypose.core.novelty.structure_novelty`: where the
    #: figures' repeats change) in the novelty, the rest Foote's. Off by default: 0.5 raised the boundary F at
    #: +-1 beat on the ballroom-like synthetic figures (tools/eval_moves.py, seeds 0-2, meter known: tango 0.41 ->
    #: 0.61, waltz 0.53 -> 0.86, latin 0.57 -> 0.80, mirror 0.68 -> 0.68; beats only 0.33/0.22/0.35/0.62 ->
    #: 0.72/0.79/0.83/0.68) and kept the real salsa take with its human downbeats at 0.80 (0.83 off), but a
    #: move that repeats a short cycle changes its repeats' lags half-way, so the flowing synthetic dances were
    #: cut inside their moves (meter known, seeds 0-1: flow 1.00 -> 0.80, flow_subtle 0.93 -> 0.75).
    structure_weight: float = 0.0
    #: Nearest neighbours per beat of the recurrence, as a fraction of the beats.
    structure_neighbours: float = 0.05
    #: Half-widths (beats) of the structure novelty's windows.
    structure_beats: tuple = (2, 4)
    #: Shortest lag (beats) a repeat counts at in the structure novelty: a move's own inner cycle repeats at
    #: shorter lags (a move lasts at most four bars).
    structure_min_lag_beats: int = 16
    #: Weight of the speed features against the pose features in the self-similarity matrix.
    speed_weight: float = 0.5
    #: Beats on either side whose speeds make the reference of a beat's speed dip.
    dip_context_beats: int = 2
    #: Weight of the speed dip (robust z-units) in the score. Off by default: on the flowing synthetic
    #: dances 0.5 lowered the boundary F at 1/4 beat (meter known, seeds 0-2: flow 1.00 -> 0.90,
    #: flow_mixed 0.99 -> 0.69) and on the salsa take 0.25 lowered F at +-1 beat (0.83 -> 0.78);
    #: the dip is still reported at every beat.
    dip_weight: float = 0.0
    #: Score added at a downbeat, times the bars' confidence (1 for ``beat_in_bar`` given without one).
    bar_weight: float = 1.25
    #: Find the bar from the motion (:mod:`.motion_meter`) when the music gives none or is less sure.
    motion_bars: bool = True
    #: Shortest move (beats): peaks closer than this are thinned (``find_peaks(distance=...)``).
    min_move_beats: int = 2
    #: Longest move (bars of the chosen meter; 4 beats a bar when none is known): a longer stretch between two
    #: boundaries is cut at its best-scoring beat (:func:`dance_keypose.core.moves.split_long_moves`). 0: no limit.
    max_move_bars: int = 4
    #: A boundary's score must exceed this (robust z-units of the novelty: (x - median) / (1.4826 MAD)).
    min_score: float = 1.0


@dataclass(frozen=True)
class LabelParams:
    """Parameters of the segment labels (:func:`dance_keypose.core.labels.label_segments`)."""

    sigma_s: float = 0.05
    #: Samples each segment is resampled to (in beat time when beats are given).
    n_samples: int = 32
    #: Distance added per unit of ``|log(duration_i / duration_j)|`` (moves of other lengths differ).
    duration_weight: float = 1.0
    #: ``scipy.cluster.hierarchy.linkage`` method.
    linkage: str = "average"
    #: How the cut is chosen: ``"gap"`` (the widest gap between merge heights inside ``cut_range``),
    #: ``"silhouette"`` (the clusters of the largest mean silhouette), ``"auto"``: the silhouette for
    #: bars (many units of one length: on the flowing dances, meter known, seeds 0-2, the gap cut
    #: split flow_subtle's bars into too many classes, pair recall 0.33 against 1.00), the gap for
    #: segments (few, of many lengths: the silhouette took two clusters on the salsa take).
    cut: str = "auto"
    #: Bounds of the cut, as fractions of the median pairwise distance; the cut is the widest gap
    #: between successive merge heights inside them.
    cut_range: tuple = (0.3, 0.9)
    #: Label through the bars (:mod:`.bar_units`) when the take has bars and long enough segments.
    bar_units: bool = True
    #: Least confidence of the motion's bars (:mod:`.motion_meter`) to label through them (0.3 left
    #: flow_subtle seed 0, confidence 0.28-0.30, on segment units: pair recall beats only 0.80, 0.2: 1.00).
    min_bar_confidence: float = 0.2
    #: Least median segment length (bars) to label through the bars.
    min_segment_bars: float = 0.75
    #: Share of the distance given to the lower body (knees, feet, toes and the waist's travel), the
    #: rest to the upper body (head, neck, chest, shoulders, elbows, hands), whatever joints the
    #: skeleton has of each (:func:`dance_keypose.core.labels.segment_distances`).
    lower_body_share: float = 0.5
    #: Compare a segment with the mirror of the other too (left and right swapped): a figure danced
    #: mirrored is the same figure (:mod:`dance_keypose.core.segment_features`).
    mirror: bool = True

"""The figure of one run, like the paper's Figs 8 and 10, on one time axis.

The waveform, the spectrogram with the tracked beats, D(t) per band (eq. 3), the smoothed
speeds of the hands, feet and centre of mass with their candidates (§3.2.2), the segments'
label ribbon, the beats, the detected key poses (§3.2.3) and, when known, the true ones, matched
as the scoring matches them; below, the beats' self-similarity matrix with the key poses and the
labels (:mod:`.segments`) when the run has a take and at least four beats in it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from ..core.errors import InvalidInputError
from ..run_result import RunResult
from .audio import audio_t0_s, mono_samples, spectrogram
from .segments import draw_ribbon, draw_self_similarity, move_analysis
from .style import (
    BEAT_COLOR,
    FALSE_COLOR,
    FIGURE_WIDTH_IN,
    KEY_COLOR,
    MISS_COLOR,
    PANEL_PARTS,
    PART_STYLE,
    TRUE_COLOR,
    WAVEFORM_COLUMNS,
    canvas,
    key_spans,
    save,
    vlines,
)
from .truth import match_truth

#: Height (inches) of the self-similarity panel under the time axis.
SSM_HEIGHT_IN = 6.0
#: How the beats cross the audio and speed panels.
BEAT_STYLE = dict(color=BEAT_COLOR, linewidth=0.7, alpha=0.55)



def write_figure(result: RunResult, path, *, truth_key_pose_times_s=None, title: str | None = None,
                 audio=None) -> Path:
    """Draw one run (beats and key poses) as a PNG, like the paper's Figs 8 and 10.

    Parameters
    ----------
    result : RunResult
        The run: its ``keyposes`` (``KeyPoseResult``; None when the run stopped before the
        key poses), its beats' ``result`` (``BeatResult``, None when the beats came from
        markers or a file), ``clock`` (``frame0``, ``fps``), ``audio`` (``.samples``/``.sr``)
        for the waveform and spectrogram, and ``audio_t0_s`` (the audio time that plays at
        ``clock.frame0``; estimated by lining up the beats when None).
    path : str or Path
        PNG to write (parent folders are created).
    truth_key_pose_times_s : array-like [shape=(k,)], optional
        True key poses in seconds on the take's clock (0 = ``clock.frame0``).
    title : str, optional
    audio : optional
        ``(samples, sr)`` or an object with ``.samples``/``.sr``; overrides ``result.audio``.

    Returns
    -------
    Path of the PNG.
    """
    return save(figure_of(result, truth_key_pose_times_s=truth_key_pose_times_s, title=title, audio=audio), path)


def figure_of(result: RunResult, *, truth_key_pose_times_s=None, title: str | None = None, audio=None):
    """The ``matplotlib.figure.Figure`` :func:`write_figure` saves (same parameters but the path);
    its axes carry the labels ``keys``, ``moves`` (the label ribbon) and ``ssm`` (Axes.get_label)."""
    run = _facts(result, truth_key_pose_times_s, audio)
    fig, axes, rows = _layout(result, run)
    if run.snd is not None:
        _draw_audio(axes, result, run)
    if "onset" in axes:
        _draw_onsets(axes["onset"], run)
    _draw_speeds(axes, run)
    _draw_keys(axes["keys"], run)
    _finish(fig, axes, rows, run, title)
    return fig


@dataclass(frozen=True)
class _Facts:
    """What the panels draw, on the take's clock (seconds from ``frame0``)."""

    keyposes: object  # KeyPoseResult, or a stand-in without speeds when the run stopped before the key poses
    beats: object  # BeatResult or None
    snd: tuple | None  # (mono samples, sr)
    motion_note: str | None
    fps: float
    frame0: float
    t0: float  # the audio time at frame0
    speeds: dict
    n_frames: int
    t_end: float
    beat_take_s: np.ndarray
    beat_is_key: np.ndarray
    key_s: np.ndarray  # where the markers are (the clock's frames), as the --truth accuracy scores them
    truth: np.ndarray | None
    audio_beats_take: np.ndarray | None  # the tracked beats on the take's clock


def _facts(result: RunResult, truth_key_pose_times_s, audio) -> _Facts:
    keyposes = result.keyposes
    beats = result.beat_result
    audio = result.audio if audio is None else audio
    motion_note = None
    if keyposes is None:  # a run that stopped before the key poses: show what the music gave
        if beats is None and audio is None:
            raise InvalidInputError("write_figure needs the run's key poses (a KeyPoseResult) or the beats "
                                    "or audio of the run; got none of them")
        if not result.clock.fps > 0:
            raise InvalidInputError(f"write_figure needs clock.fps > 0 without key poses, got {result.clock.fps!r}")
        keyposes = SimpleNamespace(speeds={}, beats=(), key_pose_times_s=np.zeros(0), candidates={},
                                   thresholds={}, fps=float(result.clock.fps), mode=result.mode)
        motion_note = "no key-pose analysis in this run (see the report's warnings)"
    t0 = audio_t0_s(result.audio_t0_s, beats, keyposes)
    speeds = {k: np.asarray(v, dtype=float) for k, v in keyposes.speeds.items()}
    n_frames = max((v.size for v in speeds.values()), default=0)
    beat_take_s = np.asarray([b.time_s for b in keyposes.beats], dtype=float)
    if beats is not None and beat_take_s.size == 0:
        beat_take_s = np.asarray(beats.beat_times_s, dtype=float) - t0
    return _Facts(
        keyposes=keyposes, beats=beats, snd=mono_samples(audio), motion_note=motion_note,
        fps=float(result.clock.fps), frame0=float(result.clock.frame0), t0=t0, speeds=speeds, n_frames=n_frames,
        t_end=n_frames / float(keyposes.fps) if n_frames else 0.0, beat_take_s=beat_take_s,
        beat_is_key=np.asarray([bool(b.key_pose) for b in keyposes.beats], dtype=bool),
        key_s=result.key_pose_times_s() if result.keyposes is not None else np.zeros(0),
        truth=None if truth_key_pose_times_s is None else np.asarray(truth_key_pose_times_s, dtype=float),
        audio_beats_take=None if beats is None else np.asarray(beats.beat_times_s, dtype=float) - t0)


def _layout(result: RunResult, run: _Facts):
    """The figure, its axes by row name (plus ``ssm``, drawn here) and the rows top to bottom."""
    audio_rows = []
    if run.snd is not None:
        audio_rows += ["wave", "spec"]
    if run.beats is not None and np.asarray(run.beats.band_onsets).size:
        audio_rows.append("onset")
    motion_rows = ["moves"] if result.keyposes is not None else []
    rows = audio_rows + [name for name, _ in PANEL_PARTS] + motion_rows + ["keys"]
    n_bands = np.atleast_2d(np.asarray(run.beats.band_onsets)).shape[0] if "onset" in audio_rows else 0
    heights = {"wave": 0.9, "spec": 1.9, "onset": 0.7 + 0.4 * n_bands, "hands": 1.5, "feet": 1.5, "CM": 1.3,
               "moves": 0.4, "keys": 0.9}
    ratios = [heights[r] for r in rows]
    analysis = move_analysis(result) if result.keyposes is not None else None
    ssm_in = SSM_HEIGHT_IN if analysis is not None else 0.0
    fig = canvas(FIGURE_WIDTH_IN, 1.35 * sum(ratios) + 1.2 + ssm_in)
    gs = fig.add_gridspec(len(rows), 1, height_ratios=ratios, hspace=0.12,
                          left=0.075, right=0.985, top=1 - 1.15 / fig.get_figheight(),
                          bottom=(0.5 + ssm_in) / fig.get_figheight())
    axes = {}
    for i, row in enumerate(rows):
        axes[row] = fig.add_subplot(gs[i, 0], sharex=axes[rows[0]] if i else None, label=row)
    if analysis is not None:
        height = fig.get_figheight()
        axes["ssm"] = fig.add_axes((0.075, 0.45 / height, 0.4, (ssm_in - 1.2) / height), label="ssm")
        draw_self_similarity(axes["ssm"], result, analysis)
    if "moves" in axes:
        draw_ribbon(axes["moves"], result)
        vlines(axes["moves"], run.key_s, color=KEY_COLOR, linewidth=1.2)
    return fig, axes, rows


def _draw_audio(axes, result: RunResult, run: _Facts) -> None:
    """The waveform (Fig. 8 top) and the spectrogram with the tracked beats (Fig. 8 middle)."""
    x, sr = run.snd
    ax = axes["wave"]
    cols = max(1, min(WAVEFORM_COLUMNS, x.size))
    edges = np.linspace(0, x.size, cols + 1).astype(int)
    lo = np.minimum.reduceat(x, edges[:-1]) if x.size else np.zeros(1)
    hi = np.maximum.reduceat(x, edges[:-1]) if x.size else np.zeros(1)
    ax.fill_between(edges[:-1] / sr - run.t0, lo, hi, color="#555555", linewidth=0)
    peak = max(float(np.max(np.abs(x))) if x.size else 1.0, 1e-9)
    ax.set_ylim(-1.05 * peak, 1.05 * peak)
    ax.set_yticks([])
    ax.set_ylabel("amplitude")
    if run.audio_beats_take is not None:
        vlines(ax, run.audio_beats_take, **BEAT_STYLE)

    ax = axes["spec"]
    params = result.options.beat  # the tracker's own spectrogram
    st, sf, sdb = spectrogram(x, sr=sr, window_s=params.window_s, hop_s=params.hop_s)
    ax.imshow(sdb, origin="lower", aspect="auto", cmap="Greys",
              extent=(st[0] - run.t0 if st.size else -run.t0, (st[-1] if st.size else 0) - run.t0,
                      sf[0] / 1000.0, sf[-1] / 1000.0), interpolation="nearest")
    ax.set_ylabel("kHz")
    if run.audio_beats_take is not None:
        vlines(ax, run.audio_beats_take, color="#1f77b4", linewidth=1.0, alpha=0.9)
        ax.text(0.002, 0.96, "tracked beats", color="#1f77b4", transform=ax.transAxes,
                va="top", fontsize=9, bbox=dict(fc="white", ec="none", alpha=0.7, pad=1))


def _draw_onsets(ax, run: _Facts) -> None:
    """D(t) per band (Fig. 8 bottom, eq. 3), each band scaled to its own peak."""
    beats = run.beats
    bands = np.atleast_2d(np.asarray(beats.band_onsets, dtype=float))
    ot = np.arange(bands.shape[1]) / float(beats.onset_fps) - run.t0
    labels = [f"{lo:.0f}-{hi:.0f} Hz" for lo, hi in beats.bands_hz] or ["all bands"]
    if len(labels) != bands.shape[0]:
        labels = [f"band {i + 1}" for i in range(bands.shape[0])]
    for i, band in enumerate(bands):
        top = float(band.max()) if band.size else 0.0
        y = band / top if top > 0 else band
        ax.plot(ot, 0.9 * y + (bands.shape[0] - 1 - i), color="#444444", linewidth=0.6)
    ax.set_yticks(np.arange(bands.shape[0])[::-1] + 0.3)
    ax.set_yticklabels(labels, fontsize=7)
    ax.set_ylim(-0.1, bands.shape[0])
    ax.set_ylabel("D(t)")
    vlines(ax, run.audio_beats_take, **BEAT_STYLE)


def _draw_speeds(axes, run: _Facts) -> None:
    """The smoothed speeds with their candidates, thresholds, beats and key poses (Fig. 10 top)."""
    keyposes, speeds = run.keyposes, run.speeds
    ts = np.arange(run.n_frames) / float(keyposes.fps)
    thresholds = dict(getattr(keyposes, "thresholds", {}) or {})
    for name, parts in PANEL_PARTS:
        ax = axes[name]
        top = 0.0
        for part in parts:
            if part not in speeds:
                continue
            label, color = PART_STYLE[part]
            v = speeds[part]
            ax.plot(ts[: v.size], v, color=color, linewidth=1.0, label=label)
            top = max(top, float(np.nanmax(v)) if v.size else 0.0)
            cand = np.asarray(keyposes.candidates.get(part, ()), dtype=float)
            if cand.size:
                cv = np.interp(cand, ts[: v.size], v) if v.size else np.zeros_like(cand)
                ax.plot(cand, cv, linestyle="none", marker="v", markersize=5, color=color,
                        markeredgecolor="black", markeredgewidth=0.4)
                ax.vlines(cand, 0, 1, transform=ax.get_xaxis_transform(), colors=color,
                          linestyles=(0, (3, 3)), linewidth=0.7, alpha=0.8)
        for key, ls in (("min_speed_mps", ":"), ("max_speed_mps", "--")):
            value = thresholds.get(key)
            if value is not None and name != "feet" and np.isfinite(value):
                ax.axhline(float(value), color="#999999", linestyle=ls, linewidth=0.8)
        ax.set_ylim(0, 1.08 * top if top > 0 else 1.0)
        ax.set_ylabel(f"{name}\nspeed (m/s)")
        if run.motion_note:
            ax.text(0.5, 0.5, run.motion_note, transform=ax.transAxes, ha="center", va="center", color="#777777")
        vlines(ax, run.beat_take_s, **BEAT_STYLE)
        key_spans(ax, run.key_s)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right", fontsize=8, ncol=len(parts), framealpha=0.8)


def _draw_keys(ax, run: _Facts) -> None:
    """The beats, the detected key poses and, when known, the true ones as scored (Fig. 10 middle, bottom)."""
    beat_take_s, key_s, truth = run.beat_take_s, run.key_s, run.truth
    rows_shown = (["true"] if truth is not None else []) + ["detected", "beats"]
    ax.set_ylim(2.6 - 1.0 * len(rows_shown) - 0.2, 2.6)
    ax.set_yticks([0, 1, 2][3 - len(rows_shown):])
    ax.set_yticklabels(rows_shown, fontsize=8)
    if beat_take_s.size:
        is_key = run.beat_is_key if run.beat_is_key.size == beat_take_s.size else np.zeros(beat_take_s.size, bool)
        colors = [KEY_COLOR if k else BEAT_COLOR for k in is_key]
        ax.scatter(beat_take_s, np.full(beat_take_s.size, 2.0), s=14, c=colors, marker="|", linewidths=1.5)
    if truth is not None:
        match = match_truth(truth, key_s, beat_take_s)  # the scoring's own matching
        hit_t, hit_f, tolerance_s = match.true_found, match.detected_true, match.tolerance_s
        ax.scatter(truth[hit_t], np.zeros(int(hit_t.sum())), marker="D", s=30, c=TRUE_COLOR, zorder=3)
        ax.scatter(truth[~hit_t], np.zeros(int((~hit_t).sum())), marker="D", s=36, facecolors="white",
                   edgecolors=MISS_COLOR, linewidths=1.5, zorder=3)
        ax.scatter(key_s[hit_f], np.ones(int(hit_f.sum())), marker="D", s=30, c=KEY_COLOR, zorder=3)
        ax.scatter(key_s[~hit_f], np.ones(int((~hit_f).sum())), marker="X", s=50, c=FALSE_COLOR, zorder=3)
        summary = (f"correct {int(hit_f.sum())}   undetected {int((~hit_t).sum())}   "
                   f"mis-detected {int((~hit_f).sum())}   (of {truth.size} true, ±{tolerance_s:.2f} s)")
        ax.set_title(summary, loc="right", fontsize=9, pad=3)
    else:
        ax.scatter(key_s, np.ones(key_s.size), marker="D", s=30, c=KEY_COLOR, zorder=3)
    key_spans(ax, key_s)
    ax.set_xlabel(f"time (s) from the take's first frame (scene frame {run.frame0:g} at {run.fps:g} fps)")


def _finish(fig, axes, rows, run: _Facts, title: str | None) -> None:
    """The shared time range, scene frames along the top, the title with the run's facts, one legend."""
    beats_take = run.audio_beats_take
    lo_x = min(0.0, float(beats_take.min()) if beats_take is not None and beats_take.size else 0.0)
    if run.t_end > 0:
        hi_x = run.t_end
    else:
        hi_x = beats_take.max() + 1.0 if beats_take is not None and beats_take.size else 1.0
    axes["keys"].set_xlim(max(lo_x, -0.5), hi_x)
    for row in rows[:-1]:
        axes[row].tick_params(labelbottom=False)
    if "moves" in axes:
        axes["moves"].set_xlabel("")
    fps, frame0 = run.fps, run.frame0  # scene frames along the top, for finding a moment in Blender's timeline
    sec = axes[rows[0]].secondary_xaxis("top", functions=(lambda s: s * fps + frame0, lambda f: (f - frame0) / fps))
    sec.set_xlabel("scene frame", fontsize=8)
    sec.tick_params(labelsize=8)

    tempo = getattr(run.beats, "tempo_bpm", None) if run.beats is not None else None
    facts = [f"mode {run.keyposes.mode}", f"{run.beat_take_s.size} beats"]
    if tempo:
        facts.append(f"{tempo:.1f} BPM")
    facts.append(f"{run.key_s.size} key poses")
    fig.suptitle(f"{title or 'Dance key poses'}  —  " + ", ".join(facts), fontsize=12, x=0.075, ha="left",
                 y=1 - 0.12 / fig.get_figheight())
    handles = _legend_handles(run.truth is not None)
    fig.legend(handles=handles, loc="upper left", ncol=len(handles), fontsize=9, frameon=False,
               bbox_to_anchor=(0.07, 1 - 0.38 / fig.get_figheight()))


def _legend_handles(with_truth: bool) -> list:
    """One legend for the line kinds (and the truth's marks when the true key poses are shown)."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Line2D([], [], color=BEAT_COLOR, linewidth=1, label="beat"),
               Line2D([], [], color="#444444", linestyle=(0, (3, 3)), marker="v", markersize=5,
                      linewidth=0.8, label="candidate (§3.2.2)"),
               Patch(color=KEY_COLOR, alpha=0.4, label="detected key pose"),
               Line2D([], [], color="#999999", linestyle=":", label="min speed"),
               Line2D([], [], color="#999999", linestyle="--", label="max speed")]
    if with_truth:
        handles += [Line2D([], [], color=TRUE_COLOR, marker="D", linestyle="none", label="true key pose"),
                    Line2D([], [], color=MISS_COLOR, marker="D", markerfacecolor="white",
                           linestyle="none", label="undetected"),
                    Line2D([], [], color=FALSE_COLOR, marker="X", linestyle="none", label="mis-detected")]
    return handles

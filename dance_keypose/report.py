"""Figures of what the analysis saw (matplotlib; command line and tools only).

Never imported by the add-on's UI: matplotlib is a dependency of the project's
environment, not of the extension. Everything here draws on an Agg canvas of
its own (no ``pyplot``, no global backend switch), so it is safe to call from
inside a running Blender as well.

:func:`write_figure` draws one run like the paper's Figures 8 and 10 on one
time axis: the waveform, the spectrogram with the tracked beats, D(t) per band
(eq. 3), the smoothed speeds of the hands, feet and centre of mass with their
candidates (§3.2.2), the beats, the detected key poses (§3.2.3) and, when
known, the true ones. :func:`write_modes_figure` draws the four-mode
comparison of §4.2.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from .core.errors import InvalidInputError
from .core.evaluate import match_times

#: Figure width (inches) and resolution; 16 in x 110 dpi = 1760 px wide.
FIGURE_WIDTH_IN = 16.0
FIGURE_DPI = 110
#: Highest frequency shown in the spectrogram (Hz); the folk-music energy lives below.
SPECTROGRAM_MAX_HZ = 8000.0
#: Dynamic range of the spectrogram (dB below its maximum).
SPECTROGRAM_RANGE_DB = 70.0
#: Waveform drawn as a min/max envelope over this many columns.
WAVEFORM_COLUMNS = 2400
#: A true and a detected key pose match within this fraction of the median beat interval
#: (quarter beat, as in the evaluation of issue 3), or this many seconds without beats.
MATCH_FRACTION = 0.25
MATCH_FALLBACK_S = 0.15
#: Width of the band that marks a detected key pose (s).
KEY_SPAN_S = 0.2

_PART_STYLE = {
    "hand_l": ("left hand", "#1f77b4"),
    "hand_r": ("right hand", "#d62728"),
    "foot_l": ("left foot", "#1f77b4"),
    "foot_r": ("right foot", "#d62728"),
    "cm": ("centre of mass", "#2ca02c"),
}
_PANEL_PARTS = (("hands", ("hand_l", "hand_r")), ("feet", ("foot_l", "foot_r")), ("CM", ("cm",)))
_BEAT_COLOR = "#7f7f7f"
_KEY_COLOR = "#2ca02c"
_TRUE_COLOR = "#000000"
_MISS_COLOR = "#ff7f0e"
_FALSE_COLOR = "#d62728"


# --------------------------------------------------------------------------- helpers
def _canvas(width_in: float, height_in: float):
    """A Figure on its own Agg canvas (no pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), dpi=FIGURE_DPI)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path) -> Path:
    path = Path(path)
    if path.parent and not path.parent.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png", dpi=FIGURE_DPI)
    return path


def _audio_from(core: Mapping, audio):
    """``(mono float samples (n,), sr)`` from ``audio`` or ``core["audio"]``, or None.

    Accepts a ``(samples, sr)`` pair or an object with ``.samples`` and ``.sr``
    (``blender.read.StripAudio``, ``synth.Scenario``).
    """
    if audio is None:
        audio = core.get("audio")
    if audio is None and core.get("samples") is not None:
        audio = (core["samples"], core.get("sr"))
    if audio is None:
        return None
    if isinstance(audio, tuple):
        samples, sr = audio
    else:
        samples, sr = audio.samples, audio.sr
    if sr is None or float(sr) <= 0:
        raise InvalidInputError(f"figure audio needs a positive sample rate, got sr={sr!r}")
    x = np.asarray(samples)
    if np.issubdtype(x.dtype, np.integer):
        x = x.astype(np.float64) / float(np.iinfo(x.dtype).max)
    x = x.astype(np.float64, copy=False)
    if x.ndim == 2:
        x = x.mean(axis=1)
    return x, float(sr)


def _audio_t0_s(core: Mapping, beats, keyposes) -> float:
    """Audio time (s) that plays at take time 0 (the take's first frame, ``frame0``).

    ``core["audio_t0_s"]`` when the caller knows it (the sound strip's
    mapping); otherwise the shift that lines up the tracker's beats with the
    beats the key-pose detector was given (both sets are the same beats on two
    clocks); 0 when neither is available.
    """
    if core.get("audio_t0_s") is not None:
        return float(core["audio_t0_s"])
    if beats is None or keyposes is None:
        return 0.0
    audio_beats = np.asarray(beats.beat_times_s, dtype=float)
    take_beats = np.asarray([b.time_s for b in getattr(keyposes, "beats", ())], dtype=float)
    if audio_beats.size == 0 or take_beats.size == 0:
        return 0.0
    best_shift, best_hits = 0.0, -1
    for shift in audio_beats - take_beats[0]:  # take_beats[0] is one of the audio beats, shifted
        hits = int(np.sum(np.min(np.abs(audio_beats[None, :] - shift - take_beats[:, None]), axis=1) < 1e-3))
        if hits > best_hits:
            best_shift, best_hits = float(shift), hits
    return best_shift


def _spectrogram(x: np.ndarray, *, sr: float, window_s: float, hop_s: float):
    """The beat tracker's Gaussian-window power spectrogram (§2.2, §4.1) in dB, up to 8 kHz.

    Returns ``(times_s (m,), freqs_hz (k,), power_db (k, m))``; frame ``i`` is
    centred on ``i / fps`` seconds.
    """
    from .core.onsets import power_spectrogram

    p, freqs, spec_fps = power_spectrogram(x.astype(np.float32), sr=sr, window_s=window_s, hop_s=hop_s)
    keep = freqs <= SPECTROGRAM_MAX_HZ
    power = p[:, keep].T.astype(np.float64)
    top = float(power.max()) if power.size else 1.0
    db = 10.0 * np.log10(power + 1e-12 * max(top, 1e-30))
    db = np.maximum(db, db.max() - SPECTROGRAM_RANGE_DB) if db.size else db
    return np.arange(power.shape[1]) / float(spec_fps), freqs[keep], db


def _vlines(ax, times, **style):
    times = np.asarray(times, dtype=float)
    if times.size:
        ax.vlines(times, 0, 1, transform=ax.get_xaxis_transform(), **style)


def _key_spans(ax, key_s: np.ndarray) -> None:
    """Detected key poses as pale bands ``KEY_SPAN_S`` wide, behind the curves."""
    for t in key_s:
        ax.axvspan(t - KEY_SPAN_S / 2, t + KEY_SPAN_S / 2, color=_KEY_COLOR, alpha=0.25, linewidth=0, zorder=0)


# --------------------------------------------------------------------------- one run
def write_figure(core: Mapping, path, *, truth_key_pose_times_s=None, title: str | None = None,
                 audio=None) -> Path:
    """Draw one run (beats and key poses) as a PNG, like the paper's Figs 8 and 10.

    Parameters
    ----------
    core : mapping
        The run's core results, as ``blender.run`` returns under ``"_core"``:
        ``"keyposes"`` (``KeyPoseResult``, required), ``"beats"``
        (``BeatResult`` or None when the beats came from markers or a file),
        ``"frame0"`` (scene frame of take time 0) and ``"fps"`` (frames per
        second). Optional: ``"audio"`` (``(samples, sr)`` or an object with
        ``.samples``/``.sr``) for the waveform and spectrogram, and
        ``"audio_t0_s"`` (the audio time that plays at ``frame0``; estimated by
        lining up the beats when absent).
    path : str or Path
        PNG to write (parent folders are created).
    truth_key_pose_times_s : array-like [shape=(k,)], optional
        True key poses in seconds on the take's clock (0 = ``frame0``).
    title : str, optional
    audio : optional
        Overrides ``core["audio"]``.

    Returns
    -------
    Path of the PNG.
    """
    keyposes = core.get("keyposes")
    beats = core.get("beats")
    motion_note = None
    if keyposes is None:  # a run that stopped before the key poses: show what the music gave
        if beats is None and audio is None and core.get("audio") is None:
            raise InvalidInputError("write_figure needs core['keyposes'] (a KeyPoseResult) or the beats "
                                    "or audio of the run; got none of them")
        if not core.get("fps"):
            raise InvalidInputError(f"write_figure needs core['fps'] > 0 without key poses, got {core.get('fps')!r}")
        keyposes = SimpleNamespace(speeds={}, beats=(), key_pose_times_s=np.zeros(0), candidates={},
                                   thresholds={}, fps=float(core["fps"]), mode=core.get("mode", "-"))
        motion_note = "no key-pose analysis in this run (see the report's warnings)"
    fps = float(core.get("fps") or keyposes.fps)
    frame0 = float(core.get("frame0") or 0.0)
    snd = _audio_from(core, audio)
    t0 = _audio_t0_s(core, beats, keyposes)

    speeds = {k: np.asarray(v, dtype=float) for k, v in keyposes.speeds.items()}
    n_frames = max((v.size for v in speeds.values()), default=0)
    t_end = n_frames / float(keyposes.fps) if n_frames else 0.0
    beat_take_s = np.asarray([b.time_s for b in keyposes.beats], dtype=float)
    if beats is not None and beat_take_s.size == 0:
        beat_take_s = np.asarray(beats.beat_times_s, dtype=float) - t0
    beat_is_key = np.asarray([bool(b.key_pose) for b in keyposes.beats], dtype=bool)
    key_s = np.asarray(keyposes.key_pose_times_s, dtype=float)
    truth = None if truth_key_pose_times_s is None else np.asarray(truth_key_pose_times_s, dtype=float)

    audio_rows = []
    if snd is not None:
        audio_rows += ["wave", "spec"]
    if beats is not None and np.asarray(beats.band_onsets).size:
        audio_rows.append("onset")
    rows = audio_rows + [name for name, _ in _PANEL_PARTS] + ["keys"]
    n_bands = np.atleast_2d(np.asarray(beats.band_onsets)).shape[0] if "onset" in audio_rows else 0
    heights = {"wave": 0.9, "spec": 1.9, "onset": 0.7 + 0.4 * n_bands, "hands": 1.5, "feet": 1.5, "CM": 1.3, "keys": 0.9}
    ratios = [heights[r] for r in rows]
    fig = _canvas(FIGURE_WIDTH_IN, 1.35 * sum(ratios) + 1.2)
    gs = fig.add_gridspec(len(rows), 1, height_ratios=ratios, hspace=0.12,
                          left=0.075, right=0.985, top=1 - 1.15 / fig.get_figheight(),
                          bottom=0.5 / fig.get_figheight())
    axes = {}
    for i, row in enumerate(rows):
        axes[row] = fig.add_subplot(gs[i, 0], sharex=axes[rows[0]] if i else None)

    audio_beats_take = None if beats is None else np.asarray(beats.beat_times_s, dtype=float) - t0
    beat_style = dict(color=_BEAT_COLOR, linewidth=0.7, alpha=0.55)

    # -- waveform (Fig. 8 top)
    if snd is not None:
        x, sr = snd
        ax = axes["wave"]
        cols = max(1, min(WAVEFORM_COLUMNS, x.size))
        edges = np.linspace(0, x.size, cols + 1).astype(int)
        lo = np.minimum.reduceat(x, edges[:-1]) if x.size else np.zeros(1)
        hi = np.maximum.reduceat(x, edges[:-1]) if x.size else np.zeros(1)
        tt = edges[:-1] / sr - t0
        ax.fill_between(tt, lo, hi, color="#555555", linewidth=0)
        peak = max(float(np.max(np.abs(x))) if x.size else 1.0, 1e-9)
        ax.set_ylim(-1.05 * peak, 1.05 * peak)
        ax.set_yticks([])
        ax.set_ylabel("amplitude")
        if audio_beats_take is not None:
            _vlines(ax, audio_beats_take, **beat_style)

        # -- spectrogram with the tracked beats (Fig. 8 middle)
        ax = axes["spec"]
        window_s = 1024 / 32000
        hop_s = 256 / 32000
        params = core.get("beat_params")
        if params is not None:
            window_s, hop_s = params.window_s, params.hop_s
        st, sf, sdb = _spectrogram(x, sr=sr, window_s=window_s, hop_s=hop_s)
        ax.imshow(sdb, origin="lower", aspect="auto", cmap="Greys",
                  extent=(st[0] - t0 if st.size else -t0, (st[-1] if st.size else 0) - t0,
                          sf[0] / 1000.0, sf[-1] / 1000.0), interpolation="nearest")
        ax.set_ylabel("kHz")
        if audio_beats_take is not None:
            _vlines(ax, audio_beats_take, color="#1f77b4", linewidth=1.0, alpha=0.9)
            ax.text(0.002, 0.96, "tracked beats", color="#1f77b4", transform=ax.transAxes,
                    va="top", fontsize=9, bbox=dict(fc="white", ec="none", alpha=0.7, pad=1))

    # -- D(t) per band (Fig. 8 bottom, eq. 3)
    if "onset" in axes:
        ax = axes["onset"]
        bands = np.atleast_2d(np.asarray(beats.band_onsets, dtype=float))
        ot = np.arange(bands.shape[1]) / float(beats.onset_fps) - t0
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
        _vlines(ax, audio_beats_take, **beat_style)

    # -- speeds with candidates, beats, key poses (Fig. 10 top)
    ts = np.arange(n_frames) / float(keyposes.fps)
    thresholds = dict(getattr(keyposes, "thresholds", {}) or {})
    for name, parts in _PANEL_PARTS:
        ax = axes[name]
        top = 0.0
        for part in parts:
            if part not in speeds:
                continue
            label, color = _PART_STYLE[part]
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
        if motion_note:
            ax.text(0.5, 0.5, motion_note, transform=ax.transAxes, ha="center", va="center", color="#777777")
        _vlines(ax, beat_take_s, **beat_style)
        _key_spans(ax, key_s)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right", fontsize=8, ncol=len(parts), framealpha=0.8)

    # -- key poses: detected vs true (Fig. 10 middle and bottom)
    ax = axes["keys"]
    interval = float(np.median(np.diff(beat_take_s))) if beat_take_s.size > 1 else None
    window = MATCH_FRACTION * interval if interval else MATCH_FALLBACK_S
    rows_shown = (["true"] if truth is not None else []) + ["detected", "beats"]
    ax.set_ylim(2.6 - 1.0 * len(rows_shown) - 0.2, 2.6)
    ax.set_yticks([0, 1, 2][3 - len(rows_shown):])
    ax.set_yticklabels(rows_shown, fontsize=8)
    if beat_take_s.size:
        colors = [_KEY_COLOR if k else _BEAT_COLOR for k in
                  (beat_is_key if beat_is_key.size == beat_take_s.size else np.zeros(beat_take_s.size, bool))]
        ax.scatter(beat_take_s, np.full(beat_take_s.size, 2.0), s=14, c=colors, marker="|", linewidths=1.5)
    if truth is not None:
        hit_t = np.zeros(truth.size, bool)
        hit_f = np.zeros(key_s.size, bool)
        for i, j in match_times(truth, key_s, tolerance_s=window):  # the scoring's own matching
            hit_t[i] = hit_f[j] = True
        ax.scatter(truth[hit_t], np.zeros(int(hit_t.sum())), marker="D", s=30, c=_TRUE_COLOR, zorder=3)
        ax.scatter(truth[~hit_t], np.zeros(int((~hit_t).sum())), marker="D", s=36, facecolors="white",
                   edgecolors=_MISS_COLOR, linewidths=1.5, zorder=3)
        ax.scatter(key_s[hit_f], np.ones(int(hit_f.sum())), marker="D", s=30, c=_KEY_COLOR, zorder=3)
        ax.scatter(key_s[~hit_f], np.ones(int((~hit_f).sum())), marker="X", s=50, c=_FALSE_COLOR, zorder=3)
        summary = (f"correct {int(hit_f.sum())}   undetected {int((~hit_t).sum())}   "
                   f"mis-detected {int((~hit_f).sum())}   (of {truth.size} true, ±{window:.2f} s)")
        ax.set_title(summary, loc="right", fontsize=9, pad=3)
    else:
        ax.scatter(key_s, np.ones(key_s.size), marker="D", s=30, c=_KEY_COLOR, zorder=3)
    _key_spans(ax, key_s)
    ax.set_xlabel(f"time (s) from the take's first frame (scene frame {frame0:g} at {fps:g} fps)")

    lo_x = min(0.0, float(audio_beats_take.min()) if audio_beats_take is not None and audio_beats_take.size
               else 0.0)
    ax.set_xlim(max(lo_x, -0.5), t_end if t_end > 0 else (audio_beats_take.max() + 1.0
                                                         if audio_beats_take is not None
                                                         and audio_beats_take.size else 1.0))
    for row in rows[:-1]:
        axes[row].tick_params(labelbottom=False)
    # scene frames along the top, for finding a moment in Blender's timeline
    top_ax = axes[rows[0]]
    sec = top_ax.secondary_xaxis("top", functions=(lambda s: s * fps + frame0, lambda f: (f - frame0) / fps))
    sec.set_xlabel("scene frame", fontsize=8)
    sec.tick_params(labelsize=8)

    tempo = getattr(beats, "tempo_bpm", None) if beats is not None else None
    head = title or "Dance key poses"
    facts = [f"mode {keyposes.mode}", f"{beat_take_s.size} beats"]
    if tempo:
        facts.append(f"{tempo:.1f} BPM")
    facts.append(f"{key_s.size} key poses")
    fig.suptitle(f"{head}  —  " + ", ".join(facts), fontsize=12, x=0.075, ha="left",
                 y=1 - 0.12 / fig.get_figheight())
    # one legend for the line kinds
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Line2D([], [], color=_BEAT_COLOR, linewidth=1, label="beat"),
               Line2D([], [], color="#444444", linestyle=(0, (3, 3)), marker="v", markersize=5,
                      linewidth=0.8, label="candidate (§3.2.2)"),
               Patch(color=_KEY_COLOR, alpha=0.4, label="detected key pose"),
               Line2D([], [], color="#999999", linestyle=":", label="min speed"),
               Line2D([], [], color="#999999", linestyle="--", label="max speed")]
    if truth is not None:
        handles += [Line2D([], [], color=_TRUE_COLOR, marker="D", linestyle="none", label="true key pose"),
                    Line2D([], [], color=_MISS_COLOR, marker="D", markerfacecolor="white",
                           linestyle="none", label="undetected"),
                    Line2D([], [], color=_FALSE_COLOR, marker="X", linestyle="none", label="mis-detected")]
    fig.legend(handles=handles, loc="upper left", ncol=len(handles), fontsize=9, frameon=False,
               bbox_to_anchor=(0.07, 1 - 0.38 / fig.get_figheight()))
    return _save(fig, path)


# --------------------------------------------------------------------------- four modes
def write_modes_figure(table: Sequence[Mapping], path, *, title: str | None = None) -> Path:
    """Draw the four-mode comparison (§4.2) as grouped bars, one panel per scene.

    Parameters
    ----------
    table : sequence of mappings
        One row per (scene, mode): ``"scenario"`` (str), ``"mode"`` (str),
        ``"correct"``, ``"undetected"``, ``"mis_detected"`` (int counts
        against the true key poses). Rows keep their order; scenes and modes
        appear in order of first appearance.
    path : str or Path
    title : str, optional

    Returns
    -------
    Path of the PNG.
    """
    rows = list(table)
    if not rows:
        raise InvalidInputError("write_modes_figure needs at least one row, got an empty table")
    for row in rows:
        missing = [k for k in ("scenario", "mode", "correct", "undetected", "mis_detected") if k not in row]
        if missing:
            raise InvalidInputError(f"modes table row {dict(row)!r} lacks {', '.join(missing)}")
    scenes = list(dict.fromkeys(r["scenario"] for r in rows))
    modes = list(dict.fromkeys(r["mode"] for r in rows))
    cell = {(r["scenario"], r["mode"]): r for r in rows}
    fig = _canvas(max(8.0, 3.6 * len(scenes)), 4.6)
    axes = fig.subplots(1, len(scenes), squeeze=False)[0]
    x = np.arange(len(modes))
    w = 0.38
    for ax, scene in zip(axes, scenes):
        here = [cell[(scene, m)] for m in modes if (scene, m) in cell]
        top = max(max(int(r["correct"]) + int(r["undetected"]), int(r["mis_detected"])) for r in here)
        n_true = {int(r["correct"]) + int(r["undetected"]) for r in here}
        for k, mode in enumerate(modes):
            r = cell.get((scene, mode))
            if r is None:
                continue
            c, u, m = int(r["correct"]), int(r["undetected"]), int(r["mis_detected"])
            ax.bar(x[k] - w / 2, c, w, color=_KEY_COLOR)
            ax.bar(x[k] - w / 2, u, w, bottom=c, color="white", edgecolor=_MISS_COLOR, hatch="///")
            ax.bar(x[k] + w / 2, m, w, color=_FALSE_COLOR)
            acc = 100.0 * c / (c + u) if c + u else 0.0
            ax.text(x[k] - w / 2, c + u + 0.02 * top, f"{acc:.0f}%", ha="center", va="bottom", fontsize=9,
                    fontweight="bold")
            if m:
                ax.text(x[k] + w / 2, m + 0.02 * top, str(m), ha="center", va="bottom", fontsize=9,
                        color=_FALSE_COLOR)
        ax.set_xticks(x)
        ax.set_xticklabels(modes, rotation=20, fontsize=9)
        label = f"{n_true.pop()} true key poses" if len(n_true) == 1 else "true key poses vary"
        ax.set_title(f"{scene}  ({label})", fontsize=11)
        ax.set_ylim(0, top * 1.15 + 0.5)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylabel("key poses")
    from matplotlib.patches import Patch

    fig.legend(handles=[Patch(color=_KEY_COLOR, label="correct"),
                        Patch(facecolor="white", edgecolor=_MISS_COLOR, hatch="///", label="undetected"),
                        Patch(color=_FALSE_COLOR, label="mis-detected")],
               loc="upper right", ncol=3, fontsize=9, frameon=False)
    fig.suptitle(title or "Key poses per mode (paper §4.2): accuracy = correct / true",
                 x=0.01, ha="left", fontsize=12)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.16, top=0.83, wspace=0.15)
    return _save(fig, path)

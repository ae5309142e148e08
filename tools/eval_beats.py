"""Beat tracking, meter and the dancer's check on synthetic and real music, next to librosa, in one run.

Usage::

    .venv/bin/python tools/eval_beats.py [--data DIR] [--json OUT] [--no-synthetic] [--no-dance]

1. Synthetic (seeded, ``dance_keypose_synth.music.TRACKS``): F / CMLt / AMLt of ``robust`` and
   ``paper``, and the meter found; then the music of the synthetic scenarios (the flowing dances of
   ``dance_keypose_synth/flow.py`` and the beat-check tracks) and fast tracks (:data:`FAST_TRACKS`): tempo, F,
   meter, and the downbeat F with the meter found and with the true meter forced (``--meter``).
2. The synthetic grooves (``dance_keypose_synth/grooves.py``: pop groove, half-time, soft piano in 4 and 3):
   tempo, F, meter and downbeat F against their known answers, and the grid decision's one-line why.
3. Real annotated music (every folder of ``../shared/data/music`` with one audio file and one
   ``*.beats`` file, ``time_s position_in_bar``): our ``robust`` and ``paper`` and
   ``librosa.beat.beat_track`` on the same decoded samples, scored with mir_eval over the whole
   recording (no trimming of the first seconds): F at +-70 ms, CMLt, AMLt, the tempo at the annotated
   level (+-4 %); for ours also the meter and the downbeat F (+-70 ms, our downbeats against the annotated
   position 1; 0 with no meter); then a summary: mean F against librosa's, pieces at or above librosa, tempo
   level, meter right, mean downbeat F (issue 19's figures).
4. The Dance-with-Melody takes (``../shared/data/dance/DANCE_*``, their motion segment from
   ``config.json``): tempo of ours and librosa's against the style's range (waltz 84-90, cha-cha
   120-128, rumba 96-108 BPM), then the dancer's check (``core.beat_check.check_beats``) on our
   beats and the tempo after its correction, and the check on the dancer's steps (mode ``moves``).

Prints markdown tables; parts whose data is absent are skipped with a note (exit 0).
librosa and mir_eval are dev-only dependencies.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

from dance_keypose.core.audio import load_audio, to_mono  # noqa: E402
from dance_keypose.core.beats import track_beats  # noqa: E402
from dance_keypose.core.params import BeatParams  # noqa: E402

DEFAULT_DATA = ROOT.parent / "shared" / "data" / "music"
DANCE_DATA = ROOT.parent / "shared" / "data" / "dance"
AUDIO_EXT = (".wav", ".flac", ".ogg", ".mp3")
#: Tempo range (BPM) of each Dance-with-Melody style (the folder's letter).
STYLE_RANGE_BPM = {"W": ("waltz", 84.0, 90.0), "C": ("cha-cha", 120.0, 128.0), "R": ("rumba", 96.0, 108.0)}
#: Meter of each style (beats per bar): a plausibility check of the meter found (no annotations).
STYLE_METER = {"W": 3, "C": 4, "R": 4}


def find_items(data: Path) -> list[tuple[str, Path, Path]]:
    items = []
    for folder in sorted(p for p in data.iterdir() if p.is_dir()):
        audio = [p for p in sorted(folder.iterdir()) if p.suffix.lower() in AUDIO_EXT]
        ann = sorted(folder.glob("*.beats"))
        if audio and ann:
            items.append((folder.name, audio[0], ann[0]))
    return items


def score(reference: np.ndarray, estimated: np.ndarray) -> dict[str, float]:
    """mir_eval F (+-70 ms), CMLt, AMLt over the whole recording (no trimming)."""
    import mir_eval

    ref, est = np.asarray(reference, dtype=float), np.asarray(estimated, dtype=float)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # empty estimates
        _, cmlt, _, amlt = mir_eval.beat.continuity(ref, est)
        f = mir_eval.beat.f_measure(ref, est)
    return {"F": float(f), "CMLt": float(cmlt), "AMLt": float(amlt)}


def downbeat_f(reference: np.ndarray, estimated: np.ndarray) -> float:
    import mir_eval

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return float(mir_eval.beat.f_measure(np.asarray(reference, float), np.asarray(estimated, float)))


def run_librosa(mono: np.ndarray, sr: int) -> tuple[np.ndarray, float]:
    import librosa

    tempo, beats = librosa.beat.beat_track(y=mono, sr=sr, units="time")
    return np.asarray(beats, dtype=float), float(np.atleast_1d(tempo)[0])


def synthetic_table() -> tuple[list[str], dict]:
    """Robust vs paper on the seeded synthetic tracks."""
    from dance_keypose_synth.music import TRACKS, render_track

    rows, out = [], {}
    for name, kwargs in TRACKS.items():
        y, sr, truth = render_track(**kwargs)
        out[name] = {}
        cells = []
        for method in ("robust", "paper"):
            res = track_beats(y, sr=sr, params=BeatParams(method=method))
            s = score(truth, res.beat_times_s)
            out[name][method] = dict(s, tempo_bpm=res.tempo_bpm, meter=res.meter)
            cells.append(f"{s['F']:.3f} / {s['CMLt']:.3f} / {s['AMLt']:.3f} ({res.tempo_bpm or float('nan'):.1f})")
        rows.append(f"| {name} | {60.0 / np.mean(np.diff(truth)):.1f} | {cells[0]} | {cells[1]} | "
                    f"{out[name]['robust']['meter']} |")
    return rows, out


#: Fast and ambiguous tracks (issue 10/11 leftovers): name -> render_track keyword arguments, true meter.
FAST_TRACKS = {"click 180 BPM": (dict(tempo_bpm=180, n_beats=90, style="click"), None),
               "waltz 180 BPM": (dict(tempo_bpm=180, n_beats=90, style="waltz"), 3),
               "kick + hat 176 BPM": (dict(tempo_bpm=176, n_beats=90, style="kick_hat"), None),
               "kick + hat 200 BPM": (dict(tempo_bpm=200, n_beats=90, style="kick_hat"), None)}


def _scenario_row(name, samples, sr, truth, counts, meter):
    """Tempo, F, meter and downbeat F (found, and with the true meter forced) of one scenario."""
    res = track_beats(samples, sr=sr)
    s = score(truth, res.beat_times_s)
    cells = {"true_bpm": 60.0 / float(np.median(np.diff(truth))), "tempo_bpm": res.tempo_bpm, "F": s["F"],
             "meter": res.meter, "true_meter": meter}
    down = truth[counts == 1] if counts is not None else None
    dbf, forced = "", ""
    if down is not None and res.meter:
        cells["downbeat_F"] = downbeat_f(down, res.beat_times_s[res.beat_in_bar == 1])
        dbf = f"{cells['downbeat_F']:.3f}"
    if down is not None and meter:
        fr = track_beats(samples, sr=sr, params=BeatParams(meter=meter))
        cells["downbeat_F_forced"] = downbeat_f(down, fr.beat_times_s[fr.beat_in_bar == 1])
        forced = f"{cells['downbeat_F_forced']:.3f}"
    row = (f"| {name} | {cells['true_bpm']:.1f} | {res.tempo_bpm:.1f} | {s['F']:.3f} | {res.meter} ({meter}) | "
           f"{dbf} | {forced} |")
    return row, cells


def scenario_table() -> tuple[list[str], dict]:
    """The synthetic scenarios' music (flowing dances, the beat-check tracks) and fast tracks."""
    from dance_keypose_synth.flow import FLOW_SCENARIOS
    from dance_keypose_synth.music import render_track
    from dance_keypose_synth.scenarios import BEAT_CHECK_SCENARIOS, make_scenario

    rows, out = [], {}
    for name in FLOW_SCENARIOS + BEAT_CHECK_SCENARIOS:
        sc = make_scenario(name, fps=30.0)
        plan = getattr(sc, "plan", None)
        counts, meter = (plan.beat_in_bar, int(plan.style.beats_per_bar)) if plan is not None else (None, None)
        row, out[name] = _scenario_row(name, sc.samples, sc.sr, np.asarray(sc.beat_times_s), counts, meter)
        rows.append(row)
    for name, (kwargs, meter) in FAST_TRACKS.items():
        y, sr, truth = render_track(**kwargs)
        counts = (np.arange(truth.size) % meter + 1) if meter else None
        row, out[name] = _scenario_row(name, y, sr, truth, counts, meter)
        rows.append(row)
    return rows, out


#: Tempo "at the annotated level": within this fraction of the annotation's tempo (60 / median interval).
TEMPO_LEVEL_TOL = 0.04


def _piece_scores(reference, ref_down, ref_tempo, ref_meter, beats, tempo, res) -> dict:
    """F/CMLt/AMLt, the tempo level, and for ours the meter and the downbeat F (0 without a meter)."""
    s = score(reference, beats)
    s.update(tempo_bpm=tempo, n_beats=int(len(beats)),
             tempo_level=bool(np.isfinite(tempo) and abs(tempo / ref_tempo - 1.0) <= TEMPO_LEVEL_TOL))
    if res is not None:
        s["meter"] = res.meter
        s["meter_right"] = ref_meter is not None and res.meter == ref_meter
        if ref_down is not None:
            found = res.beat_times_s[res.beat_in_bar == 1] if res.meter else np.zeros(0)
            s["downbeat_F"] = downbeat_f(ref_down, found) if found.size else 0.0
    return s


def real_table(items) -> tuple[list[str], dict]:
    """Ours (robust, paper) and librosa on each annotated piece, decoded once, scored over the whole piece."""
    rows, real = [], {}
    for name, audio, ann in items:
        ref = np.loadtxt(ann, ndmin=2)
        reference, ref_down = ref[:, 0], (ref[ref[:, 1] == 1, 0] if ref.shape[1] > 1 else None)
        samples, sr = load_audio(audio)
        results = {}
        for method in ("robust", "paper"):
            res = track_beats(samples, sr=sr, params=BeatParams(method=method))
            results[f"ours {method}"] = (res.beat_times_s, res.tempo_bpm or float("nan"), res)
        beats, tempo = run_librosa(to_mono(samples), sr)
        results["librosa"] = (beats, tempo, None)
        ref_tempo = 60.0 / float(np.median(np.diff(reference)))
        ref_meter = int(ref[:, 1].max()) if ref.shape[1] > 1 else None
        real[name] = {"annotated_bpm": ref_tempo, "annotated_meter": ref_meter}
        for label, (beats, tempo, res) in results.items():
            s = _piece_scores(reference, ref_down, ref_tempo, ref_meter, beats, tempo, res)
            real[name][label] = s
            meter = f"{s['meter']} ({ref_meter})" if res is not None else ""
            dbf = f"{s['downbeat_F']:.3f}" if "downbeat_F" in s else ""
            level = "yes" if s["tempo_level"] else "**no**"
            rows.append(f"| {name} | {ref_tempo:.1f} | {label} | {tempo:.1f} ({level}) | {s['F']:.3f} | "
                        f"{s['CMLt']:.3f} | {s['AMLt']:.3f} | {meter} | {dbf} |")
    return rows, real


def real_summary(real: dict) -> list[str]:
    """The issue's figures over the pieces: mean F (ours vs librosa), pieces at or above librosa, tempo at the
    annotated level, meter right, mean downbeat F."""
    names = list(real)
    rows = []
    for label in ("ours robust", "ours paper", "librosa"):
        f = np.array([real[n][label]["F"] for n in names])
        lib = np.array([real[n]["librosa"]["F"] for n in names])
        level = sum(real[n][label]["tempo_level"] for n in names)
        cells = [f"{f.mean():.3f}", f"{f.mean() - lib.mean():+.3f}", f"{int(np.sum(f >= lib))}/{len(names)}",
                 f"{level}/{len(names)}"]
        with_meter = [n for n in names if real[n]["annotated_meter"]]
        if label != "librosa":
            right = sum(bool(real[n][label].get("meter_right")) for n in with_meter)
            dbf = np.mean([real[n][label].get("downbeat_F", 0.0) for n in with_meter])
            cells += [f"{right}/{len(with_meter)}", f"{dbf:.3f}"]
        else:
            cells += ["", ""]
        rows.append(f"| {label} | " + " | ".join(cells) + " |")
    return rows


def groove_table() -> tuple[list[str], dict]:
    """The grid decision on the synthetic grooves with known tempo, meter and downbeats."""
    from dance_keypose_synth.grooves import GROOVES, render_groove_track

    rows, out = [], {}
    for name, g in GROOVES.items():
        y, sr, truth, counts, meter = render_groove_track(name)
        res = track_beats(y, sr=sr)
        s = score(truth, res.beat_times_s)
        found = res.beat_times_s[res.beat_in_bar == 1]
        dbf = downbeat_f(truth[counts == 1], found) if found.size else 0.0
        out[name] = dict(s, tempo_bpm=res.tempo_bpm, meter=res.meter, downbeat_F=dbf, true_bpm=g.tempo_bpm,
                         true_meter=meter)
        rows.append(f"| {name} | {g.tempo_bpm:g} in {meter} | {res.tempo_bpm:.1f} | {s['F']:.3f} | {res.meter} | "
                    f"{dbf:.3f} | {res.grid_why} |")
    return rows, out


def dance_table(folders) -> tuple[list[str], dict]:
    from eval_real import MOTION_FPS, load_take

    from dance_keypose.core.beat_check import check_beats

    rows, out = [], {}
    for folder in folders:
        style, lo, hi = STYLE_RANGE_BPM[folder.name.split("_")[1]]
        style_meter = STYLE_METER[folder.name.split("_")[1]]
        positions, offset_s, n = load_take(folder)
        samples, sr = load_audio(folder / "audio.mp3")
        seg = samples[int(round(offset_s * sr)):int(round((offset_s + n / MOTION_FPS) * sr))]
        res = track_beats(seg, sr=sr)
        lib_beats, lib_tempo = run_librosa(to_mono(seg), sr)
        check = check_beats(res.beat_times_s, positions, fps=MOTION_FPS, corrected=True)
        steps = check_beats(res.beat_times_s, positions, fps=MOTION_FPS, evidence="steps")  # as in mode moves
        after = (60.0 / float(np.median(np.diff(check.corrected_beats_s))) if check.corrects
                 else res.tempo_bpm)
        inside = lambda bpm, lo=lo, hi=hi: "yes" if lo <= bpm <= hi else "**no**"  # noqa: E731
        out[folder.name] = {"style": style, "range_bpm": [lo, hi], "ours_bpm": res.tempo_bpm,
                            "librosa_bpm": lib_tempo, "meter": res.meter, "style_meter": style_meter,
                            "check": check.verdict,
                            "check_confidence": check.confidence, "after_check_bpm": after,
                            "check_steps": steps.verdict, "check_steps_confidence": steps.confidence}
        rows.append(
            f"| {folder.name} | {style} {lo:g}-{hi:g} | {res.tempo_bpm:.1f} ({inside(res.tempo_bpm)}) | "
            f"{lib_tempo:.1f} ({inside(lib_tempo)}) | {res.meter} ({style_meter}) | {check.verdict} "
            f"({check.confidence:.2f}) | {after:.1f} ({inside(after)}) | {steps.verdict} ({steps.confidence:.2f}) |"
        )
    return rows, out


#: The synthetic parts: the key of their scores in ``--json``, the table, its title and its columns.
def tempo_change_table() -> tuple[list[str], dict]:
    """Music whose tempo changes halfway (``dance_keypose_synth.music.TEMPO_CHANGES``): ours and librosa's F."""
    from dance_keypose_synth.music import TEMPO_CHANGES, render_tempo_change

    rows, out = [], {}
    for name, (before, after, style) in TEMPO_CHANGES.items():
        y, sr, truth = render_tempo_change(before, after, style=style)
        res = track_beats(y, sr=sr)
        lib, _ = run_librosa(y, sr)
        out[name] = {"F": score(truth, res.beat_times_s)["F"], "librosa_F": score(truth, lib)["F"],
                     "meter": res.meter, "meter_confidence": res.meter_confidence}
        said = next((w.split(":")[0] for w in res.warnings if w.startswith("the tempo changes")), "")
        rows.append(f"| {name} | {out[name]['F']:.3f} | {out[name]['librosa_F']:.3f} | {res.meter} "
                    f"({res.meter_confidence:.2f}) | {said} |")
    return rows, out


SYNTHETIC_TABLES = (
    (
        "synthetic",
        synthetic_table,
        "Synthetic tracks (seeded): F / CMLt / AMLt (BPM)",
        ("track", "true BPM", "ours robust", "ours paper", "meter"),
    ),
    (
        "scenarios",
        scenario_table,
        "Synthetic scenarios' music and fast tracks: tempo, F, meter found (true), "
        "downbeat F (found meter; true meter forced)",
        ("music", "true BPM", "ours BPM", "F", "meter (true)", "downbeat F", "downbeat F, meter forced"),
    ),
    (
        "grooves",
        groove_table,
        "Synthetic grooves (dance_keypose_synth/grooves.py): the grid decision against the known answer",
        ("piece", "true", "ours BPM", "F", "meter", "downbeat F", "why"),
    ),
    (
        "tempo_changes",
        tempo_change_table,
        "Tempo changes halfway (dance_keypose_synth.music.TEMPO_CHANGES): F of ours and librosa's, meter (confidence)",
        ("music", "ours F", "librosa F", "meter (confidence)", "what the tracker says"),
    ),
)
#: Columns of the real music's table, of its summary and of the Dance-with-Melody table.
REAL_COLUMNS = (
    "file", "annotated BPM", "method", "BPM (at the level?)", "F", "CMLt", "AMLt", "meter (annotated)", "downbeat F"
)
SUMMARY_COLUMNS = ("method", "mean F", "vs librosa", "F >= librosa", "tempo level", "meter right", "mean downbeat F")
DANCE_COLUMNS = (
    "take", "style (BPM)", "ours", "librosa", "meter (style's)", "dancer's check", "after the check",
    "check on steps (moves)",
)


def print_table(title: str, columns, rows, *, end: str = "\n") -> None:
    """One markdown table: its title, a blank line, the header and the rows (then ``end``)."""
    print(title + "\n")
    print("| " + " | ".join(columns) + " |")
    print("|" + " --- |" * len(columns))
    print("\n".join(rows) + end)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--json", type=Path, default=None, help="also write the scores here")
    ap.add_argument("--no-synthetic", action="store_true", help="skip the synthetic tracks")
    ap.add_argument("--no-dance", action="store_true", help="skip the Dance-with-Melody takes")
    args = ap.parse_args(argv)
    out = {}
    for key, table, title, columns in () if args.no_synthetic else SYNTHETIC_TABLES:
        rows, out[key] = table()
        print_table(title, columns, rows)
    items = find_items(args.data) if args.data.is_dir() else []
    if items:
        rows, out["real"] = real_table(items)
        print_table(
            f"Real music (whole recordings, no trimming; mir_eval ±70 ms; tempo level: ±{TEMPO_LEVEL_TOL:.0%} "
            "of 60 / the annotation's median interval)",
            REAL_COLUMNS,
            rows,
        )
        print_table(
            f"Summary over the {len(items)} pieces (meter and downbeats over those annotated with downbeats)",
            SUMMARY_COLUMNS,
            real_summary(out["real"]),
        )
    else:
        print(f"skipped: no audio + .beats pairs in {args.data}\n")
    folders = (
        sorted(p for p in DANCE_DATA.glob("DANCE_*") if (p / "audio.mp3").is_file()) if DANCE_DATA.is_dir() else []
    )
    if folders and not args.no_dance:
        rows, out["dance"] = dance_table(folders)
        title = "Dance-with-Melody music over the motion segment: tempo (in the style's range?)"
        print_table(title, DANCE_COLUMNS, rows, end="")
    elif not args.no_dance:
        print(f"skipped: no Dance-with-Melody takes in {DANCE_DATA}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(out, indent=2, default=float) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

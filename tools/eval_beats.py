"""Beat tracking on real music with human annotations, next to librosa, in one run.

Usage::

    .venv/bin/python tools/eval_beats.py [--data DIR] [--json OUT] [--no-synthetic]

For every folder of ``../shared/data/music`` holding one audio file and one
``*.beats`` annotation (``time_s position`` per line), runs our tracker with
``method="robust"`` and ``method="paper"`` and ``librosa.beat.beat_track`` on the
same decoded samples, and scores each with mir_eval (F-measure at ±70 ms,
CMLt, AMLt; the first 5 s trimmed as mir_eval's evaluator does). Prints a
markdown table; exits 0 with a note when the data folder is absent. First, the
same scores of "robust" against "paper" on the seeded synthetic tracks of the
tests (``dance_keypose.core.synth.music.TRACKS``; no trimming there: the
answers are exact from the first beat).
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

from dance_keypose.core.audio import load_audio, to_mono  # noqa: E402
from dance_keypose.core.beats import track_beats  # noqa: E402
from dance_keypose.core.params import BeatParams  # noqa: E402

DEFAULT_DATA = ROOT.parent / "shared" / "data" / "music"
AUDIO_EXT = (".wav", ".flac", ".ogg", ".mp3")


def find_items(data: Path) -> list[tuple[str, Path, Path]]:
    items = []
    for folder in sorted(p for p in data.iterdir() if p.is_dir()):
        audio = [p for p in sorted(folder.iterdir()) if p.suffix.lower() in AUDIO_EXT]
        ann = sorted(folder.glob("*.beats"))
        if audio and ann:
            items.append((folder.name, audio[0], ann[0]))
    return items


def score(reference: np.ndarray, estimated: np.ndarray, *, trim: bool = True) -> dict[str, float]:
    import mir_eval

    ref, est = np.asarray(reference, dtype=float), np.asarray(estimated, dtype=float)
    if trim:
        ref, est = mir_eval.beat.trim_beats(ref), mir_eval.beat.trim_beats(est)
    _, cmlt, _, amlt = mir_eval.beat.continuity(ref, est)
    return {"F": float(mir_eval.beat.f_measure(ref, est)), "CMLt": float(cmlt), "AMLt": float(amlt)}


def run_librosa(mono: np.ndarray, sr: int) -> tuple[np.ndarray, float]:
    import librosa

    tempo, beats = librosa.beat.beat_track(y=mono, sr=sr, units="time")
    return np.asarray(beats, dtype=float), float(np.atleast_1d(tempo)[0])


def synthetic_table() -> tuple[list[str], dict]:
    """Robust vs paper on the seeded synthetic tracks."""
    from dance_keypose.core.synth.music import TRACKS, render_track

    rows, out = [], {}
    for name, kwargs in TRACKS.items():
        y, sr, truth = render_track(**kwargs)
        out[name] = {}
        cells = []
        for method in ("robust", "paper"):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = track_beats(y, sr=sr, params=BeatParams(method=method))
            s = score(truth, res.beat_times_s, trim=False)
            out[name][method] = dict(s, tempo_bpm=res.tempo_bpm)
            cells.append(f"{s['F']:.3f} / {s['CMLt']:.3f} / {s['AMLt']:.3f} ({res.tempo_bpm or float('nan'):.1f})")
        rows.append(f"| {name} | {60.0 / np.mean(np.diff(truth)):.1f} | {cells[0]} | {cells[1]} |")
    return rows, out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--json", type=Path, default=None, help="also write the scores here")
    ap.add_argument("--no-synthetic", action="store_true", help="skip the synthetic tracks")
    args = ap.parse_args(argv)
    out = {}
    if not args.no_synthetic:
        rows, out["synthetic"] = synthetic_table()
        print("Synthetic tracks (seeded): F / CMLt / AMLt (BPM)\n")
        print("| track | true BPM | ours robust | ours paper |")
        print("| --- | --- | --- | --- |")
        print("\n".join(rows) + "\n")
        if args.json:
            _write(args.json, out)
    if not args.data.is_dir():
        print(f"skipped: real music not available ({args.data} is absent)")
        return 0
    items = find_items(args.data)
    if not items:
        print(f"skipped: no audio + .beats pairs in {args.data}")
        return 0
    rows = []
    out["real"] = real = {}
    for name, audio, ann in items:
        reference = np.loadtxt(ann, usecols=0, ndmin=1)
        samples, sr = load_audio(audio)
        mono = to_mono(samples)
        results = {}
        for method in ("robust", "paper"):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = track_beats(samples, sr=sr, params=BeatParams(method=method))
            results[f"ours {method}"] = (res.beat_times_s, res.tempo_bpm or float("nan"))
        results["librosa"] = run_librosa(mono, sr)
        real[name] = {}
        ref_tempo = 60.0 / float(np.median(np.diff(reference)))
        for label, (beats, tempo) in results.items():
            s = score(reference, beats)
            real[name][label] = dict(s, tempo_bpm=tempo, n_beats=int(len(beats)))
            rows.append(f"| {name} | {ref_tempo:.1f} | {label} | {tempo:.1f} | {s['F']:.3f} | "
                        f"{s['CMLt']:.3f} | {s['AMLt']:.3f} |")
    print("Real music (first 5 s trimmed, mir_eval defaults)\n")
    print("| file | annotated BPM | method | BPM | F (±70 ms) | CMLt | AMLt |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    print("\n".join(rows))
    if args.json:
        _write(args.json, out)
    return 0


def _write(path: Path, data: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2) + "\n")


if __name__ == "__main__":
    sys.exit(main())

"""Benchmark: 3 minutes of 44.1 kHz stereo audio to beats, next to librosa in the same run.

Usage::

    .venv/bin/python tools/bench_beats.py [--runs N] [--seconds S]

The input is synthetic folk music (seeded, decoded once, so decoding is
excluded). Reports the median wall time of ``track_beats`` over ``--runs`` runs
(>= 5), the peak additional memory of one run measured by tracemalloc (the
input array is allocated before tracing starts, so it is excluded), and
``librosa.beat.beat_track`` on the same samples (mono mix, its default rate
22.05 kHz: resampling included) when librosa is installed. The robust tracker
also runs on the same music rendered at odd rates (44,101 and 47,999 Hz), which
have no small polyphase factors. Prints a markdown table, writes
``out/bench/beats.json`` and exits 1 when one of our rows misses a target
(median <= 0.3 s, peak additional memory <= 100 MB; issue 2).
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
import tracemalloc
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dance_keypose.core.beats import track_beats  # noqa: E402
from dance_keypose.core.params import BeatParams  # noqa: E402
from dance_keypose_synth.grid import beat_grid  # noqa: E402
from dance_keypose_synth.music import render_music  # noqa: E402

SR = 44100
#: Odd rates (no small polyphase factors) benchmarked with the robust tracker too.
ODD_SRS = (44101, 47999)
TARGET_S = 0.3
TARGET_MB = 100.0


def make_input(seconds: float, sr: int = SR) -> np.ndarray:
    """Stereo (n, 2) float32 folk-like music at ``sr`` Hz, slightly different channels."""
    beats = beat_grid(tempo_bpm=104.0, n_beats=int(seconds * 104 / 60) + 2, drift=0.02, rubato=0.01)
    left = render_music(beats, sr=sr, duration_s=seconds, style="folk", seed=1)
    right = render_music(beats, sr=sr, duration_s=seconds, style="folk", seed=2)
    return np.stack([left, right], axis=1)


def timed(fn, runs: int) -> list[float]:
    out = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def peak_mb(fn) -> float:
    tracemalloc.start()
    tracemalloc.reset_peak()
    base, _ = tracemalloc.get_traced_memory()
    fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return (peak - base) / 2 ** 20


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--seconds", type=float, default=180.0)
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "bench" / "beats.json")
    args = ap.parse_args(argv)
    runs = max(args.runs, 5)
    samples = make_input(args.seconds)
    warnings.simplefilter("ignore")
    rows, report = [], {"input": f"{args.seconds:g} s, {SR} Hz, stereo float32", "runs": runs,
                        "python": platform.python_version(), "numpy": np.__version__,
                        "targets": {"median_s": TARGET_S, "peak_mb": TARGET_MB}, "results": {}}
    over = []
    cases = [(f"ours {m}", m, SR, samples) for m in ("robust", "paper")]
    cases += [(f"ours robust @ {sr} Hz", "robust", sr, None) for sr in ODD_SRS]
    for label, method, sr, x in cases:
        x = make_input(args.seconds, sr) if x is None else x
        params = BeatParams(method=method)
        call = lambda p=params, x=x, sr=sr: track_beats(x, sr=sr, params=p)  # noqa: E731
        call()  # warm-up (imports, FFT plans)
        times = timed(call, runs)
        mem = peak_mb(call)
        res = call()
        med = statistics.median(times)
        ok = med <= TARGET_S and mem <= TARGET_MB
        if not ok:
            over.append(label)
        report["results"][label] = {"median_s": med, "min_s": min(times), "peak_mb": mem, "sr": sr,
                                    "tempo_bpm": res.tempo_bpm, "n_beats": res.n_beats, "ok": ok}
        rows.append(f"| {label} | {med:.3f} | {min(times):.3f} | {mem:.1f} | {res.tempo_bpm:.1f} | "
                    f"{res.n_beats} | {'OK' if ok else 'OVER TARGET'} |")
        del x
    try:
        import librosa
    except ImportError:
        librosa = None
        rows.append("| librosa | not installed | | | | | |")
    if librosa is not None:
        def call_librosa():
            mono = samples.mean(axis=1)
            y = librosa.resample(mono, orig_sr=SR, target_sr=22050)
            return librosa.beat.beat_track(y=y, sr=22050, units="time")
        call_librosa()
        times = timed(call_librosa, runs)
        mem = peak_mb(call_librosa)
        tempo, beats = call_librosa()
        med = statistics.median(times)
        tempo = float(np.atleast_1d(tempo)[0])
        report["results"]["librosa"] = {"median_s": med, "min_s": min(times), "peak_mb": mem,
                                        "tempo_bpm": tempo, "n_beats": int(len(beats)),
                                        "version": librosa.__version__}
        rows.append(f"| librosa {librosa.__version__} beat_track | {med:.3f} | {min(times):.3f} | {mem:.1f} | "
                    f"{tempo:.1f} | {len(beats)} | (reference) |")
    print(f"Input: {report['input']} (true tempo 104 BPM); median of {runs} runs; decode excluded; "
          f"targets: <= {TARGET_S} s, <= {TARGET_MB:g} MB")
    print()
    print("| method | median s | min s | peak additional MB | BPM | beats | target |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    print("\n".join(rows))
    report["ok"] = not over
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"\nwrote {args.out.relative_to(ROOT) if args.out.is_relative_to(ROOT) else args.out}")
    if over:
        print(f"OVER TARGET (<= {TARGET_S} s median, <= {TARGET_MB:g} MB): {', '.join(over)}")
        return 1
    print(f"all our rows within <= {TARGET_S} s median and <= {TARGET_MB:g} MB")
    return 0


if __name__ == "__main__":
    sys.exit(main())

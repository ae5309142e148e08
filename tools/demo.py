"""`make demo`: Detect Key Poses headless on the first sample scene, and how well it did.

Runs the command line's own function (``dance_keypose.cli.main`` with ``detect``
arguments) on ``sample_scenes/aizu_clean.blend`` and writes, in ``out/demo/``:

- ``aizu_clean_keyposes.blend`` the scene with beat markers, key-pose markers and pose assets,
- ``aizu_clean_report.json``    the JSON report,
- ``aizu_clean.png``            the figure (waveform, spectrogram, D(t), speeds, the segments' label
  ribbon, key poses with the stored true key poses, and the beats' self-similarity matrix with the
  key poses and labels).

Nothing outside ``out/`` is written (``--docs`` refreshes the README's ``docs/figure_aizu_clean.png``
on purpose, for a maintainer); the last lines say what to open next.

The truth is handed to the run with ``detect --truth sample_scenes/<name>.truth.json``
(matched within :data:`MATCH_FRACTION` of the true beat interval, ``--truth-tolerance``),
so the report's ``accuracy`` block and the figure's true key poses come from the CLI
itself. Then prints a summary: tempo, beats, key poses, the segments' labels and how often each
occurs, and that accuracy (correct / undetected / mis-detected, as in the paper's §4.2).

``load_truth``, ``score`` and ``match_window_s`` are also used by
``tools/compare_modes.py``.

Usage: python tools/demo.py [SCENE_NAME] [--out DIR] [--docs]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

#: Blender's asset catalog file, written beside the open .blend when pose assets are made.
#: A detected and a true key pose match within this fraction of the median beat interval.
MATCH_FRACTION = 0.25


def load_truth(scene_name: str) -> dict:
    """The stored truth of a sample scene (``sample_scenes/<name>.truth.json``)."""
    return json.loads((ROOT / "sample_scenes" / f"{scene_name}.truth.json").read_text(encoding="utf-8"))


def match_window_s(truth: dict) -> float:
    """The match window of a scene: :data:`MATCH_FRACTION` of its median true beat interval, s."""
    import numpy as np

    return MATCH_FRACTION * float(np.median(np.diff(np.asarray(truth["beats"]["audio_s"], dtype=float))))


def score(truth: dict, found_frames) -> dict:
    """Correct / undetected / mis-detected key poses against a scene's truth (paper §4.2).

    Key poses are matched one to one within a quarter of the median true beat
    interval (``dance_keypose.core.evaluate``).

    Parameters
    ----------
    truth : dict
        A ``*.truth.json`` document.
    found_frames : sequence of float
        Detected key poses in scene frames.

    Returns
    -------
    dict with ``correct, undetected, mis_detected, n_true, n_found, accuracy, window_s``.
    """
    import numpy as np

    from dance_keypose.core import evaluate

    fps = float(truth["fps"])
    first = float(truth["take_frames"][0])
    true_s = (np.asarray(truth["key_poses"]["frames"], dtype=float) - first) / fps
    found_s = (np.asarray(found_frames, dtype=float) - first) / fps
    window_s = match_window_s(truth)
    s = evaluate.score_key_poses(true_s, found_s, tolerance_s=window_s)
    return {"correct": int(s.correct), "undetected": int(s.undetected), "mis_detected": int(s.mis_detected),
            "n_true": int(true_s.size), "n_found": int(found_s.size),
            "accuracy": (s.correct / true_s.size) if true_s.size else float("nan"), "window_s": window_s}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", nargs="?", default="aizu_clean", help="sample scene name (default aizu_clean)")
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "demo")
    parser.add_argument("--docs", action="store_true", help="also copy the figure into docs/ (for the README)")
    parser.add_argument("--no-docs", action="store_true", help=argparse.SUPPRESS)  # the default now
    args = parser.parse_args(argv)
    os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="dkp-blender-user-"))

    from dance_keypose import cli

    name = args.scene
    blend = ROOT / "sample_scenes" / f"{name}.blend"
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    result, report_path, figure = (out / f"{name}_keyposes.blend", out / f"{name}_report.json",
                                   out / f"{name}.png")
    truth = load_truth(name)
    window_s = match_window_s(truth)
    code = cli.main(["detect", str(blend), "--output", str(result), "--report", str(report_path),
                     "--figure", str(figure), "--truth", str(ROOT / "sample_scenes" / f"{name}.truth.json"),
                     "--truth-tolerance", f"{window_s:.6f}"])
    if code != 0:
        print(f"demo: detect failed with exit code {code}", file=sys.stderr)
        return code
    report = json.loads(report_path.read_text(encoding="utf-8"))
    found = [kp["frame"] for kp in report["key_poses"]]
    acc = report["accuracy"]  # detect --truth: paper §4.2 counts
    tempo = report.get("tempo_bpm")
    print()
    print(f"scene        {blend.relative_to(ROOT)}  ({truth['description']})")
    print(f"tempo        {tempo:.1f} BPM (true {truth['tempo_mean_bpm']:.1f} on average, "
          f"{truth['tempo_bpm']:.1f} at the start)" if tempo else "tempo        -")
    print(f"beats        {len(report['beats'])} tracked (true {len(truth['beats']['audio_s'])})")
    print(f"key poses    {len(found)} detected (true {acc['n_true']}) at frames "
          + ", ".join(str(f) for f in found))
    counts = report.get("label_counts", {})
    repeated = ", ".join(f"{k} x{n}" for k, n in counts.items() if n > 1) or "none"
    print(f"segments     {len(report['segments'])}, {len(counts)} different moves (repeated: {repeated})")
    rate = f"  -> {100 * acc['correct'] / acc['n_true']:.0f}%" if acc["n_true"] else ""
    print(f"accuracy     {acc['correct']} correct, {acc['undetected']} undetected, {acc['mis_detected']} "
          f"mis-detected{rate} (match within ±{acc['tolerance_s']:.2f} s, paper §4.2)")
    for warning in report.get("warnings", []):
        print(f"warning      {warning}")
    for i, path in enumerate((result, report_path, figure)):
        print(f"{'wrote' if i == 0 else '':13}{_shown(path)}")
    if args.docs and name == "aizu_clean":
        shutil.copyfile(figure, ROOT / "docs" / "figure_aizu_clean.png")
        print("             docs/figure_aizu_clean.png")
    print(f"next         open {_shown(result)} in Blender and press N in the 3D View: the Dance tab's Results "
          f"list the key poses; Show Curves frames the analysis in the Graph Editor")
    print(f"             the figure: {_shown(figure)}")
    return 0


def _shown(path: Path) -> str:
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


if __name__ == "__main__":
    sys.exit(main())

"""`make demo`: Detect Key Poses headless on the first sample scene, and how well it did.

Runs the command line's own function (``dance_keypose.cli.main`` with ``detect``
arguments) on ``sample_scenes/aizu_clean.blend`` and writes, in ``out/demo/``:

- ``aizu_clean_keyposes.blend`` the scene with beat markers, key-pose markers and pose assets,
- ``aizu_clean_report.json``    the JSON report,
- ``aizu_clean.png``            the figure (waveform, spectrogram, D(t), speeds, key poses,
  with the stored true key poses), also copied to ``docs/figure_aizu_clean.png`` for the README.

Then prints a summary: tempo, beats, key poses, and the accuracy against the
scene's stored truth (correct / undetected / mis-detected, as in the paper's §4.2).

Usage: python tools/demo.py [SCENE_NAME] [--out DIR] [--no-docs]
"""

from __future__ import annotations

import argparse
import contextlib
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
CATALOG_FILE = "blender_assets.cats.txt"
#: A detected and a true key pose match within this fraction of the median beat interval.
MATCH_FRACTION = 0.25


def load_truth(scene_name: str) -> dict:
    """The stored truth of a sample scene (``sample_scenes/<name>.truth.json``)."""
    return json.loads((ROOT / "sample_scenes" / f"{scene_name}.truth.json").read_text(encoding="utf-8"))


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
    beats_s = np.asarray(truth["beats"]["audio_s"], dtype=float)
    window_s = MATCH_FRACTION * float(np.median(np.diff(beats_s)))
    s = evaluate.score_key_poses(true_s, found_s, tolerance_s=window_s)
    return {"correct": int(s.correct), "undetected": int(s.undetected), "mis_detected": int(s.mis_detected),
            "n_true": int(true_s.size), "n_found": int(found_s.size),
            "accuracy": (s.correct / true_s.size) if true_s.size else float("nan"), "window_s": window_s}


@contextlib.contextmanager
def figure_with_truth(truth: dict, title: str):
    """While active, the CLI's figure also shows the stored true key poses.

    ``detect --figure`` draws what the run saw; the truth is known only to the
    sample scenes, so the demo hands it to :func:`dance_keypose.report.write_figure`
    (with the scene's music, should the run's results not carry it).
    """
    import numpy as np
    import soundfile as sf

    from dance_keypose import report

    fps = float(truth["fps"])
    first = float(truth["take_frames"][0])
    true_s = [(f - first) / fps for f in truth["key_poses"]["frames"]]
    # music time heard at the take's first frame, from the true beats on both clocks
    audio_t0_s = float(np.median(np.asarray(truth["beats"]["audio_s"])
                                 - (np.asarray(truth["beats"]["frames"]) - first) / fps))
    original = report.write_figure

    def write_figure(core, path, **kwargs):
        core = dict(core)
        if core.get("audio") is None:
            samples, sr = sf.read(str(ROOT / "sample_scenes" / truth["audio"]), dtype="float32")
            core["audio"] = (samples, sr)
            core.setdefault("audio_t0_s", audio_t0_s)
        kwargs.update(truth_key_pose_times_s=true_s, title=title)
        return original(core, path, **kwargs)

    report.write_figure = write_figure
    try:
        yield
    finally:
        report.write_figure = original


@contextlib.contextmanager
def catalog_moved_to(out_dir: Path):
    """Keep ``sample_scenes/`` clean: a pose-asset catalog file a run writes beside the open
    (input) .blend is moved into ``out_dir``, beside the results it belongs to."""
    catalog = ROOT / "sample_scenes" / CATALOG_FILE
    had_catalog = catalog.exists()
    try:
        yield
    finally:
        if catalog.exists() and not had_catalog:
            shutil.move(str(catalog), str(Path(out_dir) / CATALOG_FILE))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scene", nargs="?", default="aizu_clean", help="sample scene name (default aizu_clean)")
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "demo")
    parser.add_argument("--no-docs", action="store_true", help="do not copy the figure into docs/")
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
    title = f"{name} (sample scene, {truth['scenario']} scenario)"
    with catalog_moved_to(out), figure_with_truth(truth, title=title):
        code = cli.main(["detect", str(blend), "--output", str(result), "--report", str(report_path),
                         "--figure", str(figure)])
    if code != 0:
        print(f"demo: detect failed with exit code {code}", file=sys.stderr)
        return code
    report = json.loads(report_path.read_text(encoding="utf-8"))
    found = [kp["frame"] for kp in report["key_poses"]]
    s = score(truth, found)
    tempo = report.get("tempo_bpm")
    print()
    print(f"scene        {blend.relative_to(ROOT)}  ({truth['description']})")
    print(f"tempo        {tempo:.1f} BPM (true {truth['tempo_mean_bpm']:.1f} on average, "
          f"{truth['tempo_bpm']:.1f} at the start)" if tempo else "tempo        -")
    print(f"beats        {len(report['beats'])} tracked (true {len(truth['beats']['audio_s'])})")
    print(f"key poses    {len(found)} detected (true {s['n_true']}) at frames "
          + ", ".join(str(f) for f in found))
    print(f"accuracy     {s['correct']} correct, {s['undetected']} undetected, {s['mis_detected']} mis-detected"
          f"  -> {100 * s['accuracy']:.0f}% (match within ±{s['window_s']:.2f} s, paper §4.2)")
    for warning in report.get("warnings", []):
        print(f"warning      {warning}")
    for i, path in enumerate((result, report_path, figure)):
        print(f"{'wrote' if i == 0 else '':13}{path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}")
    if not args.no_docs and name == "aizu_clean":
        shutil.copyfile(figure, ROOT / "docs" / "figure_aizu_clean.png")
        print("             docs/figure_aizu_clean.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())

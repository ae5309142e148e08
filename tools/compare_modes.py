"""The paper's comparison (§4.2): four modes on the three sample scenes.

For every sample scene and every mode (``paper``, ``speed_only``, ``no_cm``,
``no_music``) runs Detect Key Poses headless (``blender.run``, the function
behind the operator and the CLI) and scores the key poses against the scene's
stored truth (correct / undetected / mis-detected). Writes
``out/compare/modes.md`` (a markdown table like §4.2, also printed) and
``docs/modes.png`` (:func:`dance_keypose.figures.write_modes_figure`).

The table also has one supplementary row per scene, ``no_cm (all 3)``: ``no_cm`` asking all three
moving components (both hands and the feet) to stop (``min_components=3``, ``detect --min-components 3``).
With the paper's rule (CM AND at least two components), dropping the CM can only ADD key poses, so
our ``no_cm`` fails on the misstep scene by mis-detecting; the paper's §4.2.2 baseline instead
MISSED key poses (3 correct, 8 undetected), which is what a baseline that, lacking the CM, needs
the whole body -- every hand and foot -- to stop does at missteps where one limb keeps drifting.
The figure shows the four modes only.

Usage: python tools/compare_modes.py [--out DIR] [--no-docs]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
for path in (ROOT, ROOT / "tools"):
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))

from demo import MATCH_FRACTION, load_truth, score  # noqa: E402  (tools/demo.py, same folder)

SCENES = ("aizu_clean", "aizu_misstep", "jongara_fast")

#: What each mode uses (paper §4.2) and the paper's own result for the comparison it stands for.
MODE_NOTES = {
    "paper": "hands, feet, CM and music (the full method)",
    "speed_only": "hands and feet, no music, no CM (§4.2.1: 9 correct, 3 undetected, 5 mis-detected)",
    "no_cm": "hands, feet and music, no CM (§4.2.2: 3 correct, 8 undetected)",
    "no_music": "hands, feet and CM, no music (§4.2.3: 6 undetected of 12)",
}


#: Supplementary rows of the table: label -> (mode, other ``KeyPoseParams`` fields).
VARIANTS = {"no_cm (all 3)": ("no_cm", {"min_components": 3})}


def run_modes(scene_name: str, modes, variants=None) -> list[dict]:
    """One row per mode (then per variant, see :data:`VARIANTS`) for one sample scene (opened in
    the running ``bpy``)."""
    import bpy

    from dance_keypose.blender import run
    from dance_keypose.core.params import KeyPoseParams
    from dance_keypose.registration import properties_registered
    from dance_keypose.run_options import RunOptions

    truth = load_truth(scene_name)
    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "sample_scenes" / f"{scene_name}.blend"), load_ui=False)
    rows = []
    runs = [(mode, mode, {}) for mode in modes] + [(label, m, kw) for label, (m, kw) in (variants or {}).items()]
    with properties_registered():
        for label, mode, extra in runs:
            options = RunOptions(armature=truth["armature"], keypose=KeyPoseParams(mode=mode, **extra))
            result = run.detect_key_poses_in_scene(bpy.context.scene, options)
            s = score(truth, result.key_pose_frames().tolist())
            rows.append({"scenario": scene_name, "mode": label, **s})
            run.clear_results(bpy.context.scene)
    return rows


def markdown(rows: list[dict]) -> str:
    """The table of §4.2: per scene and mode, correct / undetected / mis-detected and accuracy."""
    lines = ["| scene | mode | true | detected | correct | undetected | mis-detected | accuracy | F |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        n = r["n_true"] + r["n_found"]
        f = 2 * r["correct"] / n if n else 1.0  # harmonic mean of precision and recall
        lines.append(f"| {r['scenario']} | {r['mode']} | {r['n_true']} | {r['n_found']} | {r['correct']} | "
                     f"{r['undetected']} | {r['mis_detected']} | {100 * r['accuracy']:.0f}% | {f:.2f} |")
    lines += ["", "Accuracy = correct / true key poses (paper §4.2), F = 2 correct / (true + detected), which also "
              "counts the mis-detections; a detected key pose is correct when it lies "
              f"within {MATCH_FRACTION:g} of the median beat interval of a true one, matched one to one.", "",
              "Modes:", ""]
    lines += [f"- `{mode}`: {note}" for mode, note in MODE_NOTES.items()]
    lines += [f"- `{label}` (supplementary): `{mode}` with " + ", ".join(f"{k}={v}" for k, v in kw.items())
              + ": every moving component must stop. With the paper's rule dropping the CM can only add key "
              "poses, so `no_cm` fails on missteps by mis-detecting; the paper's baseline missed them "
              "instead, as this stricter rule does where one limb keeps drifting."
              for label, (mode, kw) in VARIANTS.items()]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "compare")
    parser.add_argument("--no-docs", action="store_true", help="do not write docs/modes.png")
    args = parser.parse_args(argv)
    os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="dkp-blender-user-"))

    from dance_keypose import figures
    from dance_keypose.core.params import MODES

    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    rows = [row for name in SCENES for row in run_modes(name, MODES, VARIANTS)]
    table = markdown(rows)
    (out / "modes.md").write_text(table, encoding="utf-8")
    rows = [r for r in rows if r["mode"] in MODES]  # the figure: the four modes
    figures.write_modes_figure(rows, out / "modes.png")
    print(table)
    print(f"wrote {out / 'modes.md'} and {out / 'modes.png'}")
    if not args.no_docs:
        figures.write_modes_figure(rows, ROOT / "docs" / "modes.png")
        print("wrote docs/modes.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())

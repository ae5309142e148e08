"""The dancer's beat check in real Blender scenes: the issue-11 scenarios and the sample scenes, check on/off.

Usage::

    .venv/bin/python tools/eval_beat_check_scenes.py [--fps 60]

For each of ``double_time``, ``click_180`` (also under a wrong tempo hint of 90), ``offbeat`` and
``clean``, the flowing dances of ``dance_keypose_synth/flow.py`` in mode ``moves`` (``flow_salsa`` also under a
wrong hint of 88, and with the true meter forced), the held-out-like takes of
``dance_keypose_synth/eighths.py`` (the eighth-note dance at 118 BPM, the 180 BPM dancer on 90 BPM music, in
``moves`` and in the default mode) (built with ``dance_keypose_synth.scene.build_scene_from_scenario``,
every beat of the scenario) and each sample scene (``sample_scenes/*.blend``), Detect Key Poses runs with
``beat_check="motion"`` and ``"none"``;
prints the check's verdict, ratio and confidence, the tempo, the meter, how many reported beats lie
within 70 ms of a true beat, the key-pose score (correct / undetected / mis-detected, a quarter beat),
and the first beat markers' names. Numbers in the README and the reports come from this command.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: Beat match window (s).
BEAT_TOLERANCE_S = 0.07


def _row(label, check, result, true_beats_s, true_keys_s, tempo_bpm):
    from dance_keypose.core import evaluate
    from dance_keypose.report import MATCH_TOLERANCE_BEATS, report_dict

    r = report_dict(result)
    c = r["beat_check"] or {}
    found = result.clock.seconds(result.beats.frames)
    hits = int(np.sum(np.min(np.abs(found[:, None] - true_beats_s[None, :]), axis=1) <= BEAT_TOLERANCE_S))
    s = evaluate.score_key_poses(true_keys_s, result.key_pose_times_s(),
                                 tolerance_s=MATCH_TOLERANCE_BEATS * 60.0 / tempo_bpm)
    conf = c.get("confidence")
    evidence = f" ({c['evidence']})" if c.get("evidence") else ""
    print(f"| {label} | {check} | {c.get('verdict', '-')}{evidence} | {c.get('ratio') or '-'} | "
          f"{'-' if conf is None else f'{conf:.2f}'} | {r['tempo_bpm']:.1f} | {r['meter']} | "
          f"{hits}/{found.size} of {true_beats_s.size} | {s.correct}/{s.undetected}/{s.mis_detected} of "
          f"{true_keys_s.size} | {', '.join(b['marker'] or '(unnamed)' for b in r['beats'][:5])} |")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--fps", type=float, default=60.0, help="motion frame rate of the built scenarios")
    args = p.parse_args(argv)
    import bpy

    from dance_keypose.blender import run
    from dance_keypose.core.params import BeatParams, KeyPoseParams
    from dance_keypose.registration import properties_registered
    from dance_keypose.run_options import RunOptions
    from dance_keypose_synth import make_scenario
    from dance_keypose_synth.eighths import eighths_scenario, half_time_scenario
    from dance_keypose_synth.scene import build_scene_from_scenario

    moves = KeyPoseParams(mode="moves")
    CASES = [(n, n, {}) for n in ("double_time", "click_180", "offbeat", "clean")]
    CASES += [("click_180, hint 90", "click_180", {"beat": BeatParams(tempo_hint_bpm=90.0)})]
    CASES += [(f"{n}, moves", n, {"keypose": moves}) for n in ("flow_salsa", "flow", "flow_waltz", "flow_mixed",
                                                                 "flow_subtle")]
    CASES += [("flow_salsa, moves, hint 88", "flow_salsa", {"keypose": moves, "beat": BeatParams(tempo_hint_bpm=88.0)})]
    CASES += [(f"{n}, moves, --meter {m}", n, {"keypose": moves, "beat": BeatParams(meter=m)})
              for n, m in (("flow_salsa", 4), ("flow", 4), ("flow_waltz", 3), ("flow_subtle", 4))]
    CASES += [("eighths 118, moves", "eighths", {"keypose": moves}), ("180 on 90", "half_time", {})]
    builders = {"eighths": eighths_scenario, "half_time": half_time_scenario}
    print("| scene | beat check | verdict | ratio | confidence | tempo BPM | meter | beats on a true beat | "
          "key poses c/u/m | first markers |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    with properties_registered(), tempfile.TemporaryDirectory() as tmp:
        for label, name, extra in CASES:
            bpy.ops.wm.read_homefile(use_factory_startup=True)
            sc = builders[name](fps=args.fps) if name in builders else make_scenario(name, fps=args.fps)
            arm, _ = build_scene_from_scenario(sc, workdir=Path(tmp) / name, scene=bpy.context.scene)
            for check in ("motion", "none"):
                options = RunOptions(armature=arm.name, beat_check=check, **extra)
                result = run.detect_key_poses_in_scene(bpy.context.scene, options)
                _row(label, check, result, np.asarray(sc.beat_times_s), np.asarray(sc.key_pose_times_s),
                     sc.tempo_bpm)
        for blend in sorted((ROOT / "sample_scenes").glob("*.blend")):
            truth = json.loads(blend.with_suffix(".truth.json").read_text())
            bpy.ops.wm.open_mainfile(filepath=str(blend), load_ui=False)
            scene = bpy.context.scene
            beats_s = (np.asarray(truth["beats"]["frames"], float) - scene.frame_start) / truth["fps"]
            for check in ("motion", "none"):
                result = run.detect_key_poses_in_scene(scene, RunOptions(beat_check=check))
                _row(blend.stem, check, result, beats_s, np.asarray(truth["key_poses"]["take_s"], float),
                     truth["tempo_bpm"])
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Peak memory (max RSS) and wall time of whole commands on long inputs (issue 22), with ``/usr/bin/time -v``.

    PYTHONPATH=. python tools/bench_memory.py beats --hours 3 [--music FILE] [--work DIR]
    PYTHONPATH=. python tools/bench_memory.py take --minutes 60 --fps 120 [--work DIR]
    PYTHONPATH=. python tools/bench_memory.py bvh --minutes 60 --fps 120 [--work DIR]

``beats``: the music (default: the shared data's ``hainsworth_001`` excerpt, else a synthetic
piece) looped to ``--hours`` and written as 44.1 kHz stereo FLAC, then ``dance-keypose beats`` on it.
``take``: a synthetic take of ``--minutes`` at ``--fps`` (the generator's ``clean`` dancer, its
music at 44.1 kHz) saved as a .blend, then ``dance-keypose detect`` on it. ``bvh``: the same take as a BVH
file and its music as FLAC (no Blender), then ``dance-keypose analyse`` on them. Inputs are made once
in ``--work`` (default: a folder under the system's temporary folder) and kept for reruns. Each
run prints one line: the command, its exit status, the wall time and the peak RSS in MB.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SR = 44100


def measure(argv: list[str]) -> dict:
    """``/usr/bin/time -v`` of ``argv``: ``{"rc", "wall_s", "max_rss_mb", "stderr"}``."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    proc = subprocess.run(["/usr/bin/time", "-v", *argv], capture_output=True, text=True, env=env)
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr)
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([\d:.]+)", proc.stderr)
    seconds = 0.0
    for part in (wall[1] if wall else "0").split(":"):
        seconds = seconds * 60 + float(part)
    return {"rc": proc.returncode, "wall_s": seconds, "max_rss_mb": int(rss[1]) / 1024 if rss else None,
            "stderr": proc.stderr, "stdout": proc.stdout}


def _music():
    """A piece of music (float32, stereo, 44.1 kHz): the shared excerpt, else the generator's."""
    import numpy as np
    import soundfile

    found = Path(os.environ.get("DANCE_KEYPOSE_DATA", "/work/shared/data")) / "music/hainsworth_001/hains001.flac"
    if found.is_file():
        y, sr = soundfile.read(str(found), dtype="float32", always_2d=True)
        if sr != SR:
            raise SystemExit(f"{found}: expected {SR} Hz")
        return np.repeat(y[:, :1], 2, axis=1) if y.shape[1] == 1 else y[:, :2]
    from dance_keypose_synth import make_scenario

    mono = np.asarray(make_scenario("clean", seed=0, sr=SR, n_beats=48).samples, np.float32)
    return np.stack([mono, mono], axis=1) / max(float(np.abs(mono).max()), 1.0)


def make_long_music(path: Path, seconds: float) -> Path:
    """``path``: the music looped to ``seconds``, written block by block (FLAC, 16 bit)."""
    import soundfile

    if path.exists():
        return path
    piece = _music()
    n_total, done = int(seconds * SR), 0
    with soundfile.SoundFile(str(path) + ".part", "w", samplerate=SR, channels=2, subtype="PCM_16",
                             format="FLAC") as f:
        while done < n_total:
            n = min(piece.shape[0], n_total - done)
            f.write(piece[:n])
            done += n
    os.replace(str(path) + ".part", path)
    return path


def make_long_take(path: Path, minutes: float, fps: float) -> Path:
    """``path``: a synthetic take of ``minutes`` at ``fps`` with its music (built in a bpy subprocess)."""
    if path.exists():
        return path
    script = f"""
import bpy, numpy as np
from pathlib import Path
from dance_keypose_synth.scene import build_scene_from_scenario
from dance_keypose_synth import make_scenario
n_beats = int({minutes} * 60 * 85 / 60)
made = make_scenario("clean", seed=0, fps={fps}, sr={SR}, n_beats=n_beats)
bpy.ops.wm.read_homefile(use_factory_startup=True)
build_scene_from_scenario(made, workdir=Path({str(path.parent)!r}) / "media_{path.stem}", name="Dancer")
bpy.ops.wm.save_as_mainfile(filepath={str(path)!r})
"""
    subprocess.run([sys.executable, "-c", script], check=True,
                   env=dict(os.environ, PYTHONPATH=str(ROOT)))
    return path


def make_long_bvh(folder: Path, minutes: float, fps: float) -> tuple[Path, Path]:
    """``folder/Dancer.bvh`` and ``folder/Dancer.flac``: the ``take`` mode's dancer and music as files."""
    bvh, audio = folder / "Dancer.bvh", folder / "Dancer.flac"
    if bvh.exists() and audio.exists():
        return bvh, audio
    from dance_keypose_synth import make_scenario
    from dance_keypose_synth.scene import write_take_files

    made = make_scenario("clean", seed=0, fps=fps, sr=SR, n_beats=int(minutes * 60 * 85 / 60))
    part = folder.with_name(folder.name + ".part")
    written = write_take_files(made, part, "Dancer")
    part.rename(folder)
    return tuple(folder / p.name for p in written)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="what", required=True)
    b = sub.add_parser("beats")
    b.add_argument("--hours", type=float, default=3.0)
    t = sub.add_parser("take")
    t.add_argument("--minutes", type=float, default=60.0)
    t.add_argument("--fps", type=float, default=120.0)
    v = sub.add_parser("bvh")
    v.add_argument("--minutes", type=float, default=60.0)
    v.add_argument("--fps", type=float, default=120.0)
    for p in (b, t, v):
        p.add_argument("--work", type=Path, default=Path(tempfile.gettempdir()) / "dance_keypose_bench_memory")
        p.add_argument("--python", default=sys.executable, help="the Python whose bpy runs the command")
    args = parser.parse_args(argv)
    args.work.mkdir(parents=True, exist_ok=True)
    if args.what == "beats":
        music = make_long_music(args.work / f"music_{args.hours:g}h.flac", args.hours * 3600)
        argv = [args.python, "-m", "dance_keypose", "beats", str(music)]
    elif args.what == "bvh":
        bvh, audio = make_long_bvh(args.work / f"bvh_{args.minutes:g}min_{args.fps:g}fps", args.minutes, args.fps)
        argv = [args.python, "-m", "dance_keypose", "analyse", str(bvh), "--audio", str(audio), "--json",
                str(args.work / "out" / f"analyse_{args.minutes:g}min_{args.fps:g}fps.json")]
    else:
        take = make_long_take(args.work / f"take_{args.minutes:g}min_{args.fps:g}fps.blend", args.minutes, args.fps)
        out = args.work / "out"
        argv = [args.python, "-m", "dance_keypose", "detect", str(take), "--output", str(out / "r.blend"),
                "--report", str(out / "r.json")]
    m = measure(argv)
    summary = m["stdout"].strip().splitlines()[:1] or m["stderr"].strip().splitlines()[-1:]
    print(f"{' '.join(argv[2:])}: rc {m['rc']}, {m['wall_s']:.1f} s, peak RSS {m['max_rss_mb']:.0f} MB"
          f" ({summary[0] if summary else ''})")
    return 0 if m["rc"] == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())

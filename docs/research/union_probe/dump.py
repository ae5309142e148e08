"""Dump, per audio item of tools/eval_beats.py, the grid decision's input (MusicEvidence and the tracker's frames).

Run from a checkout's root, once as it is and once with ``docs/research/mel_onsets.patch`` applied:
``python docs/research/union_probe/dump.py . lin.pkl`` (and ``mel.pkl``); then ``combine.py``.
"""

import pickle
import sys

import numpy as np

root, out = sys.argv[1], sys.argv[2]
sys.path[:0] = [root, root + "/tools"]
import eval_beats as E  # noqa: E402
from eval_real import MOTION_FPS, load_take  # noqa: E402

import dance_keypose.core.beats as B  # noqa: E402
from dance_keypose.core.audio import load_audio  # noqa: E402
from dance_keypose_synth.flow import FLOW_SCENARIOS  # noqa: E402
from dance_keypose_synth.grooves import GROOVES, render_groove_track  # noqa: E402
from dance_keypose_synth.music import TRACKS, render_track  # noqa: E402
from dance_keypose_synth.scenarios import BEAT_CHECK_SCENARIOS, make_scenario  # noqa: E402

seen = {}
decide = B.decide_music_grid


def spy(ev, frames, *args, **kwargs):
    seen.update(ev=ev, frames=np.asarray(frames))
    return decide(ev, frames, *args, **kwargs)


B.decide_music_grid = spy
items = []  # (name, kind, samples, sr, truth, counts, meter)
for name, audio, ann in E.find_items(E.DEFAULT_DATA):
    ref = np.loadtxt(ann, ndmin=2)
    y, sr = load_audio(audio)
    items.append((name, "real", y, sr, ref[:, 0], ref[:, 1].astype(int), int(ref[:, 1].max())))
for name, kw in TRACKS.items():
    y, sr, truth = render_track(**kw)
    items.append((name, "synth", y, sr, truth, None, None))
for name in FLOW_SCENARIOS + BEAT_CHECK_SCENARIOS:
    sc = make_scenario(name, fps=30.0)
    plan = getattr(sc, "plan", None)
    counts, meter = (plan.beat_in_bar, int(plan.style.beats_per_bar)) if plan is not None else (None, None)
    items.append((name, "scen", sc.samples, sc.sr, np.asarray(sc.beat_times_s), counts, meter))
for name, (kw, meter) in E.FAST_TRACKS.items():
    y, sr, truth = render_track(**kw)
    items.append((name, "fast", y, sr, truth, (np.arange(truth.size) % meter + 1) if meter else None, meter))
for name in GROOVES:
    y, sr, truth, counts, meter = render_groove_track(name)
    items.append((name, "groove", y, sr, truth, counts, meter))
for folder in sorted(E.DANCE_DATA.glob("DANCE_*")):
    positions, off, n = load_take(folder)
    y, sr = load_audio(folder / "audio.mp3")
    seg = y[int(round(off * sr)):int(round((off + n / MOTION_FPS) * sr))]
    items.append((folder.name, "dwm", seg, sr, None, None, E.STYLE_METER[folder.name.split("_")[1]]))
res = {}
for name, kind, y, sr, truth, counts, meter in items:
    seen.clear()
    r = B.track_beats(y, sr=sr)
    ev = seen.get("ev")
    fields = ("onset", "fps", "low", "chroma", "offset_frames", "chroma_step")
    res[name] = dict(kind=kind, truth=truth, counts=counts, meter=meter, frames=seen.get("frames"),
                     ev=None if ev is None else {f: getattr(ev, f) for f in fields},
                     beats=r.beat_times_s, tempo=r.tempo_bpm, ours_meter=r.meter)
with open(out, "wb") as fh:
    pickle.dump(res, fh)
print(len(res), "items")

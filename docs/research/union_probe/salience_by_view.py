"""The salience (a beat over its "and", log10 odds) of each tracker's own beats read on each onset view: the
linear D, the low band, the mel-dB D and the harmonic change (docs/research/onset_spectrum.md, "each view
prefers its own tracker's grid"). Run from a checkout's root:

    PYTHONPATH=. .venv/bin/python docs/research/union_probe/salience_by_view.py gtzan_classical_00004 hainsworth_001
"""

import sys
from pathlib import Path

import mir_eval
import numpy as np

import dance_keypose.core.beats as B
from dance_keypose.core.audio import load_audio
from dance_keypose.core.grid_evidence import harmony_at, interleave
from dance_keypose.core.log_evidence import paired_evidence
from dance_keypose.core.meter import beat_accents

DATA = Path(__file__).resolve().parents[4] / "shared" / "data" / "music"
seen = {}
decide, mel_beats = B.decide_music_grid, B.mel_beats


def spy_decide(ev, frames, interval_s, params, warns, more=()):
    seen.update(ev=ev, frames=frames, more=more)
    return decide(ev, frames, interval_s, params, warns, more=more)


def spy_mel(mel_onset, *args):
    seen["mel_onset"] = mel_onset
    return mel_beats(mel_onset, *args)


B.decide_music_grid, B.mel_beats = spy_decide, spy_mel
for name in sys.argv[1:]:
    folder = DATA / name
    audio = next(p for p in folder.iterdir() if p.suffix in (".flac", ".wav", ".mp3", ".au"))
    ref = np.loadtxt(next(folder.glob("*.beats")), ndmin=2)[:, 0]
    y, sr = load_audio(audio)
    B.track_beats(y, sr=sr)
    ev, mel = seen["ev"], seen["mel_onset"]
    for label, g in (("linear", seen["frames"]), *seen["more"]):
        both = interleave(np.asarray(g, float))
        acc = beat_accents(np.round(both).astype(int), [ev.onset, ev.low, mel])
        e = [paired_evidence(a[0:-1:2], a[1::2]) for a in acc]
        h = harmony_at(ev, both, 1)
        e_h = paired_evidence(h[0:-1:2], h[1::2]) if h is not None else 0.0
        f = mir_eval.beat.f_measure(ref, (np.asarray(g) + ev.offset_frames) / ev.fps)
        print(f"{name} {label:6s} F={f:.2f} linear D {e[0]:+.2f} low band {e[1]:+.2f} mel D {e[2]:+.2f} "
              f"harmony {e_h:+.2f}")

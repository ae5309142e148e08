"""The robust tracker's dynamic programme on the 9 shared pieces, one ingredient swapped at a time
(docs/research/beat_accuracy_classical.md): our onset views at our interval and at the annotated one, the
DP's tightness, librosa's onset envelope in our DP and our envelopes in librosa's ``beat_track``. Run from a
checkout's root (librosa and mir_eval: dev dependencies):

    PYTHONPATH=. .venv/bin/python docs/research/beat_accuracy_probe/oracle.py [--tightness]
"""

import sys
import warnings
from pathlib import Path

import librosa
import mir_eval
import numpy as np

import dance_keypose.core.beats as B
from dance_keypose.core.audio import load_audio, to_mono
from dance_keypose.core.beat_dp import dp_beats
from dance_keypose.core.beat_steps import TEMPO_SMOOTH_FRAMES, gaussian_smooth, interval_robust

DATA = Path(__file__).resolve().parents[4] / "shared" / "data" / "music"
LR, HOP = 22050, 512  # librosa's defaults
seen = {}
track = B._track


def spy(band_onsets, fps, params, warns, **kw):
    seen.update(d=band_onsets.sum(axis=0), fps=fps, low=kw["low_onset"], mel=kw["mel_onset"])
    return track(band_onsets, fps, params, warns, **kw)


B._track = spy


def f_measure(ref, est) -> float:
    return float(mir_eval.beat.f_measure(ref, np.asarray(est, float)))


def pieces():
    for folder in sorted(p for p in DATA.iterdir() if p.is_dir()):
        audio = [p for p in folder.iterdir() if p.suffix in (".wav", ".flac")][0]
        ref = np.loadtxt(next(folder.glob("*.beats")), ndmin=2)[:, 0]
        samples, sr = load_audio(audio)
        res = B.track_beats(samples, sr=sr)
        y = librosa.resample(to_mono(samples).astype(np.float32), orig_sr=sr, target_sr=LR)
        yield folder.name, ref, res, dict(seen), librosa.onset.onset_strength(y=y, sr=LR, hop_length=HOP)


def own_interval(e, fps):
    return interval_robust(gaussian_smooth(e, TEMPO_SMOOTH_FRAMES), int(fps * 60 / 300), int(np.ceil(fps * 60 / 40)),
                           fps, None)


def row(name, ref, res, s, env, tightness_only=False):
    fps = s["fps"]
    ann = fps * float(np.median(np.diff(ref)))  # the annotated median interval (frames)
    lin = s["d"] / s["d"].mean() + s["low"] / s["low"].mean()  # the linear tracker's D (with the low band)
    mel = s["mel"] / s["mel"].mean()
    p_lin, p_mel = own_interval(s["d"] / s["d"].mean(), fps), own_interval(mel, fps)

    def ours(e, p, **kw):
        return f_measure(ref, (dp_beats(e, p, **kw) + 0.5) / fps)

    if tightness_only:
        return {f"{v}@{w} t{t}": ours(e, p, tightness=t) for v, e, own in (("lin", lin, p_lin), ("mel", mel, p_mel))
                for w, p in (("own", own), ("ann", ann)) for t in (25, 50, 100, 200, 400)}
    out = {"full": f_measure(ref, res.beat_times_s), "lin@own": ours(lin, p_lin), "lin@ann": ours(lin, ann),
           "mel@own": ours(mel, p_mel), "mel@ann": ours(mel, ann)}
    out["lenv@ann"] = f_measure(ref, dp_beats(env, ann * LR / HOP / fps) / (LR / HOP))
    _, b = librosa.beat.beat_track(onset_envelope=env, sr=LR, hop_length=HOP, bpm=60 * fps / ann)
    out["librosa@ann"] = f_measure(ref, librosa.frames_to_time(b, sr=LR, hop_length=HOP))
    for key, e in (("lin", lin), ("mel", mel)):
        for at, bpm in (("own", None), ("ann", 60 * fps / ann)):
            kw = {} if bpm is None else {"bpm": bpm}
            _, b = librosa.beat.beat_track(onset_envelope=e, sr=fps * 256, hop_length=256, **kw)
            out[f"librosa({key})@{at}"] = f_measure(ref, (b + 0.5) / fps)
    return out


def main() -> int:
    warnings.simplefilter("ignore")
    tight = "--tightness" in sys.argv
    rows = [(name, row(name, ref, res, s, env, tight)) for name, ref, res, s, env in pieces()]
    keys = list(rows[0][1])
    print("| piece | " + " | ".join(keys) + " |")
    print("| --- " * (len(keys) + 1) + "|")
    for name, r in rows:
        print(f"| {name} | " + " | ".join(f"{r[k]:.3f}" for k in keys) + " |")
    print("| mean | " + " | ".join(f"{np.mean([r[k] for _, r in rows]):.3f}" for k in keys) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())

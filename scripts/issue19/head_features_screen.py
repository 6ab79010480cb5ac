"""Screen (issue 19): which inputs should the fast speech decision's head read on real ODAS tracks?

Refits the track speech head (logistic, L2 = 3, balanced threshold) on the real-ODAS corpus's fit
decisions with the 7 VAD statistics and the 128-d latent, the VAD statistics alone, and the latent
scaled down (a stronger prior against it), runs the shipped evidence accumulation (leak 0.7) over the
val tracks (corpus val split plus the val-library scenes, docs/recognizer.md) and prints the ATTRACT /
NEUTRAL rates per class. It then writes a checkpoint with the VAD-only head (the shipped checkpoint,
latent weights 0) to OUT for runtime replays. About 3 minutes on the 2-core VM.

    python scripts/issue19/head_features_screen.py OUT   # needs runs/odas_val_extra (docs/recognizer.md)
"""
import dataclasses
import sys
from collections import defaultdict
from pathlib import Path
import numpy as np
sys.path.insert(0, str(Path(__file__).resolve().parent))
from cross_track_screen import evidence
from acousticdiffusion.logodds import sigmoid
from acousticdiffusion.recognizer.checkpoint import RecognizerCheckpoint
from acousticdiffusion.recognizer.backends.embedded.backend import EmbeddedFeaturizer
from acousticdiffusion.recognizer.canonicalize import WindowSpec
from acousticdiffusion.recognizer.fit.corpus_eval import decision_inputs
from acousticdiffusion.recognizer.fit.corpus_tracks import corpus_tracks
from acousticdiffusion.recognizer.fit.logistic import fit_logistic, balanced_threshold
from acousticdiffusion.recognizer.track_speech import TrackSpeechSpec
ck = RecognizerCheckpoint.load("python/acousticdiffusion/models/recognizer/embedded-odas")
w = ck.tensor("track_speech_w").astype(np.float64); b = float(ck.tensor("track_speech_b")[0])
mu, sd = ck.tensor("latent_mean"), ck.tensor("latent_std")
opt = ck.options["track_speech"]; leak = float(opt["leak"])
fz = EmbeddedFeaturizer(threads=2)
def inputs(tracks):
    di = decision_inputs(fz, tracks, WindowSpec(), TrackSpeechSpec(**opt["spec"]), 0.5, 32)
    return [np.concatenate([d.vad, (d.latent_raw - mu) / sd], 1) for d in di]
fit = corpus_tracks(Path("data/odas_corpus"), "fit")
val = corpus_tracks(Path("data/odas_corpus"), "val") + corpus_tracks(Path("runs/odas_val_extra"), "val")
hf, hv = inputs(fit), inputs(val)
yf = np.concatenate([np.full(h.shape[0], float(t.speech)) for t, h in zip(fit, hf)])
xf = np.concatenate(hf)
def score(name, logit_fn):
    by = defaultdict(list)
    for tr, h in zip(val, hv):
        ok = (evidence(logit_fn(h), leak) >= 0) == tr.speech
        by["speech" if tr.speech else "non-speech"] += list(ok); by[tr.cls] += list(ok)
    print(name, " ".join(f"{k} {100*np.mean(v):.1f}" for k, v in sorted(by.items())), flush=True)
score("shipped", lambda h: h @ w + b)
for name, scale, l2 in (("refit full", 1.0, 3.0), ("vad only", 0.0, 3.0), ("vad + latent x0.3", 0.3, 3.0), ("vad + latent x0.1", 0.1, 3.0)):
    s = np.r_[np.ones(7), np.full(xf.shape[1] - 7, scale)]
    cols = s > 0
    m = fit_logistic(xf[:, cols] * s[cols], yf, l2=l2)
    thr = balanced_threshold(sigmoid(m.logits(xf[:, cols] * s[cols])), yf); sh = float(np.log(thr / (1 - thr)))
    score(name, lambda h, m=m, s=s, cols=cols, sh=sh: m.logits(h[:, cols] * s[cols]) - sh)

# a checkpoint with the VAD-only head (latent weights 0), bias shifted so its balanced threshold is logit 0
m = fit_logistic(xf[:, :7], yf, l2=3.0)
thr = balanced_threshold(sigmoid(m.logits(xf[:, :7])), yf); sh = float(np.log(thr / (1 - thr)))
print("vad-only weights", np.round(m.logits(np.eye(7)) - m.logits(np.zeros((1, 7))), 3), "shift", sh)
wv = np.zeros_like(w, dtype=np.float32); wv[:7] = m.logits(np.eye(7)) - m.logits(np.zeros((1, 7)))
bv = float(m.logits(np.zeros((1, 7)))[0]) - sh
out = dataclasses.replace(ck, tensors={**ck.tensors, "track_speech_w": wv, "track_speech_b": np.array([bv], np.float32)})
out.save(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("runs/ckpt-vad"))
print("wrote", sys.argv[1] if len(sys.argv) > 1 else "runs/ckpt-vad")

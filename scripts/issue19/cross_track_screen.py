"""Screen (issue 19): does a separation-aware feature help the fast speech decision on real tracks?

ODAS separates up to four tracks at once; a track that carries another source's leaked voice is
quieter than that source's own track and its energy envelope follows it. Per decision (every 0.5 s of
a track's audio, as the runtime decides) this screen computes, over the last 1.5 s of the track's
hops, from the scene's separated audio of *all* channels at the same hops:

* ``rel_db``: the track's mean frame energy (dB) minus the loudest other channel's;
* ``corr``: the largest Pearson correlation of the track's 32 ms log-energy envelope with another
  channel's (leakage follows its source);
* ``corr_louder``: the same, only over channels louder than the track (else 0).

It stacks them on the shipped head's per-decision logit (one logistic on the corpus's fit split,
decisions of every fit track), runs the shipped evidence accumulation (leak 0.7) and scores the
val tracks (corpus val split plus the 22 val-library scenes) as ``recognizer-report`` does: ATTRACT
for speech, NEUTRAL otherwise. It prints the rates with and without the features. No runtime code
changes: the runtime's recognizer sees one track's window at a time, so shipping the feature needs
the scheduler to pass the other channels' energies with each due window.

    python scripts/issue19/cross_track_screen.py --corpus data/odas_corpus --val-extra runs/odas_val_extra
"""

from __future__ import annotations

import argparse
import json
import lzma
from collections import defaultdict
from pathlib import Path

import numpy as np

from acousticdiffusion.logodds import sigmoid
from acousticdiffusion.odas.captures import parse_stream
from acousticdiffusion.recognizer.canonicalize import WindowSpec
from acousticdiffusion.recognizer.checkpoint import RecognizerCheckpoint
from acousticdiffusion.recognizer.backends.embedded.backend import EmbeddedFeaturizer
from acousticdiffusion.recognizer.fit.corpus_eval import decision_inputs
from acousticdiffusion.recognizer.fit.corpus_tracks import HOP, CorpusTrack, _read_audio, scene_tracks, track_hops
from acousticdiffusion.recognizer.fit.logistic import fit_logistic
from acousticdiffusion.recognizer.track_speech import TrackSpeechSpec

WIN_HOPS = int(1.5 * 16000 / HOP)
SMOOTH = 4  # hops (32 ms) per envelope frame


def cross_features(folder: Path, tracks: list[CorpusTrack], hop_s: float = 0.5) -> list[np.ndarray]:
    audio = _read_audio(folder / "separated.flac").astype(np.float64) / 32768.0
    n = audio.shape[0] // HOP
    e_db = 10 * np.log10(np.mean(audio[: n * HOP].reshape(n, HOP, -1) ** 2, axis=1) + 1e-10)  # (n, ch)
    out = []
    step = int(round(hop_s * 16000))
    sst = parse_stream(lzma.decompress((folder / "sst.json.xz").read_bytes()), "sst").messages
    ts, ids = np.asarray(sst.timestamp), np.asarray(sst.id)
    for tr in tracks:
        hops, slots = track_hops(ts, ids, n, tr.track_id)
        rows = []
        for end in range(step, tr.audio.size + 1, step):
            k = end // HOP
            sel = np.arange(max(0, k - WIN_HOPS), k)
            h, s = hops[sel], slots[sel]
            own = e_db[h, s]
            others = [c for c in range(e_db.shape[1])]
            rel, corr, corr_l = -60.0, 0.0, 0.0
            best_other = -200.0
            m = (len(h) // SMOOTH) * SMOOTH
            env_own = own[:m].reshape(-1, SMOOTH).mean(1) if m else own
            for c in others:
                mask = s != c
                if not mask.any():
                    continue
                oth = e_db[h, c]
                oth = np.where(mask, oth, -100.0)
                mean_o = float(np.mean(oth[mask]))
                best_other = max(best_other, mean_o)
                env_o = oth[:m].reshape(-1, SMOOTH).mean(1) if m else oth
                if env_own.size >= 4 and np.std(env_o) > 1e-6 and np.std(env_own) > 1e-6:
                    r = float(np.corrcoef(env_own, env_o)[0, 1])
                    corr = max(corr, r)
                    if mean_o > float(np.mean(own)):
                        corr_l = max(corr_l, r)
            rel = float(np.mean(own)) - best_other
            rows.append([np.clip(rel, -40, 40) / 10.0, corr, corr_l])
        out.append(np.asarray(rows).reshape(-1, 3))
    return out


def load(root: Path, split: str | None) -> list[tuple[CorpusTrack, np.ndarray]]:
    man = json.loads((root / "manifest.json").read_text())
    got = []
    for e in man["scenes"]:
        if split is None or e["split"] == split:
            folder = root / "scenes" / e["id"]
            trs = scene_tracks(folder)
            for tr, f in zip(trs, cross_features(folder, trs)):
                got.append((tr, f))
    return got


def evidence(m: np.ndarray, leak: float) -> np.ndarray:
    e, out = 0.0, []
    for v in m:
        e = leak * e + v
        out.append(e)
    return np.clip(np.asarray(out), -20, 20)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--corpus", type=Path, required=True)
    ap.add_argument("--val-extra", type=Path, action="append", default=[])
    ap.add_argument("--checkpoint", default="python/acousticdiffusion/models/recognizer/embedded-odas")
    ap.add_argument("--out", type=Path)
    a = ap.parse_args()
    ck = RecognizerCheckpoint.load(a.checkpoint)
    w = ck.tensor("track_speech_w").astype(np.float64)
    b = float(ck.tensor("track_speech_b")[0])
    mu, sd = ck.tensor("latent_mean"), ck.tensor("latent_std")
    opt = ck.options["track_speech"]
    leak = float(opt["leak"])
    spec = WindowSpec()
    tspec = TrackSpeechSpec(**opt["spec"])
    fz = EmbeddedFeaturizer(threads=2)

    def head_inputs(items: list[tuple[CorpusTrack, np.ndarray]]) -> list[np.ndarray]:
        di = decision_inputs(fz, [t for t, _ in items], spec, tspec, 0.5, 32)
        return [np.concatenate([d.vad, (d.latent_raw - mu) / sd], 1) for d in di]

    fit = load(a.corpus, "fit")
    val = load(a.corpus, "val")
    for root in a.val_extra:
        val += load(root, "val")
    hf, hv = head_inputs(fit), head_inputs(val)
    lf, lv = [h @ w + b for h in hf], [h @ w + b for h in hv]
    thr_logit = 0.0  # the shipped head is calibrated so that logit 0 is its threshold

    def stack(items, logits):
        x = np.concatenate([np.concatenate([lg[:, None], f[: lg.size]], 1) for (_, f), lg in zip(items, logits)])
        y = np.concatenate([np.full(lg.size, float(t.speech)) for (t, _), lg in zip(items, logits)])
        return x, y

    xf, yf = stack(fit, lf)
    results = {}
    for name, cols in (("shipped head", [0]), ("+ rel_db", [0, 1]), ("+ corr", [0, 2, 3]), ("+ all three", [0, 1, 2, 3])):
        if cols == [0]:
            def model(x):
                return x[:, 0] - thr_logit
        else:
            mdl = fit_logistic(xf[:, cols], yf, l2=1e-2)
            p = sigmoid(mdl.logits(xf[:, cols]))
            # balanced threshold on the fit split, as the shipped heads are calibrated
            from acousticdiffusion.recognizer.fit.logistic import balanced_threshold
            thr = balanced_threshold(p, yf)
            shift = float(np.log(thr / (1 - thr)))

            def model(x, mdl=mdl, cols=cols, shift=shift):
                return mdl.logits(x[:, cols]) - shift
        by = defaultdict(list)
        for (tr, f), lg in zip(val, lv):
            x = np.concatenate([lg[:, None], f[: lg.size]], 1)
            ok = (evidence(model(x), leak) >= 0) == tr.speech
            by["speech" if tr.speech else "non-speech"] += list(ok)
            by[tr.cls] += list(ok)
        results[name] = {k: (float(np.mean(v)), len(v)) for k, v in sorted(by.items())}
        print(name, " ".join(f"{k} {100 * r:.1f}% ({n})" for k, (r, n) in results[name].items()), flush=True)
    # refit the whole track head on the corpus fit decisions alone, without and with the features
    # (the stack above reads a logit fitted on the same decisions, which can under-weight them)
    from acousticdiffusion.recognizer.fit.logistic import balanced_threshold
    for name, extra in (("refit head (corpus only)", False), ("refit head + all three", True)):
        def rows(items, heads):
            return np.concatenate([np.concatenate([h, f[: h.shape[0]]], 1) if extra else h
                                   for (_, f), h in zip(items, heads)])
        xr = rows(fit, hf)
        mdl = fit_logistic(xr, yf, l2=3.0)
        thr = balanced_threshold(sigmoid(mdl.logits(xr)), yf)
        shift = float(np.log(thr / (1 - thr)))
        by = defaultdict(list)
        for (tr, f), h in zip(val, hv):
            x = np.concatenate([h, f[: h.shape[0]]], 1) if extra else h
            ok = (evidence(mdl.logits(x) - shift, leak) >= 0) == tr.speech
            by["speech" if tr.speech else "non-speech"] += list(ok)
            by[tr.cls] += list(ok)
        results[name] = {k: (float(np.mean(v)), len(v)) for k, v in sorted(by.items())}
        print(name, " ".join(f"{k} {100 * r:.1f}% ({n})" for k, (r, n) in results[name].items()), flush=True)
    if a.out:
        a.out.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()

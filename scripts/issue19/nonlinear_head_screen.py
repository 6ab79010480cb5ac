"""Screen (issue 19): does a small nonlinear track speech head beat the logistic one on real tracks?

The shipped track head (`recognizer/embedded-odas3`) is a logistic map of the 7 streamed-VAD
statistics and the 128-d standardized latent. Errors on real ODAS tracks are whole tracks whose
statistics look like the mix (a male caller under music; laughter, a telephone), where a linear map
of hand-made statistics may be the limit. This screen computes the decision inputs exactly as the
runtime does (`decision_inputs`) for the fit tracks of the three fit corpora and for the val tracks
(real: the committed corpus's val split plus runs/odas_val_extra; emulated: runs/emulated_val),
caches them (OUT/inputs.npz), refits on the corpus fit decisions only

  * a logistic head (L2 = 3, as `fit-recognizer`),
  * an MLP 135 -> H -> 1 (ReLU, dropout, weight decay; H and the epoch count chosen by 4-fold
    cross-validation over fit *scenes*, never on val),

shifts each to its balanced threshold, runs the shipped evidence accumulation (leak 0.7) over the
val tracks and prints ATTRACT / NEUTRAL rates per class next to the shipped head's. Val is never
used for any choice. About 20 minutes on the 2-core VM (most of it the inputs; cached after).

    python scripts/issue19/nonlinear_head_screen.py OUT
"""

from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cross_track_screen import evidence  # noqa: E402

from acousticdiffusion import atomic
from acousticdiffusion.logodds import sigmoid
from acousticdiffusion.recognizer.backends.embedded.backend import EmbeddedFeaturizer
from acousticdiffusion.recognizer.canonicalize import WindowSpec
from acousticdiffusion.recognizer.checkpoint import RecognizerCheckpoint
from acousticdiffusion.recognizer.fit.corpus_eval import decision_inputs
from acousticdiffusion.recognizer.fit.corpus_tracks import corpus_tracks
from acousticdiffusion.recognizer.fit.logistic import balanced_threshold, fit_logistic
from acousticdiffusion.recognizer.track_speech import TrackSpeechSpec

FIT = [Path("data/odas_corpus"), Path("runs/odas_fit_extra"), Path("runs/emulated_fit")]
VAL = {"real": [Path("data/odas_corpus"), Path("runs/odas_val_extra")], "emulated": [Path("runs/emulated_val")]}
CKPT = Path("python/acousticdiffusion/models/recognizer/embedded-odas3")


def compute(out: Path) -> dict[str, np.ndarray]:
    cache = out / "inputs.npz"
    if cache.is_file():
        return dict(np.load(cache, allow_pickle=False))
    ck = RecognizerCheckpoint.load(CKPT)
    mu, sd = ck.tensor("latent_mean"), ck.tensor("latent_std")
    opt = ck.options["track_speech"]
    fz = EmbeddedFeaturizer(threads=2)
    rows: dict[str, list] = defaultdict(list)
    for part, roots in (("fit", FIT), *(("val_" + k, v) for k, v in VAL.items())):
        split = "fit" if part == "fit" else "val"
        for root in roots:
            tracks = corpus_tracks(root, split)
            print(f"{part} {root}: {len(tracks)} tracks", flush=True)
            for tr, d in zip(tracks, decision_inputs(fz, tracks, WindowSpec(), TrackSpeechSpec(**opt["spec"]), 0.5, 32,
                                                     progress=True)):
                n = d.vad.shape[0]
                if not n:
                    continue
                rows["x"].append(np.concatenate([d.vad, (d.latent_raw - mu) / sd], 1).astype(np.float32))
                rows["y"].append(np.full(n, float(tr.speech)))
                rows["part"].append(np.full(n, part))
                rows["cls"].append(np.full(n, tr.cls))
                rows["group"].append(np.full(n, f"{root.name}/{tr.scene}"))
                rows["track"].append(np.full(n, f"{root.name}/{tr.scene}/{tr.track_id}"))
    arrays = {k: np.concatenate(v) for k, v in rows.items()}
    atomic.write_with(cache, "wb", lambda fh: np.savez(fh, **arrays))  # a killed run leaves no half cache
    return arrays


def mlp_fit(x: np.ndarray, y: np.ndarray, hidden: int, epochs: int, seed: int = 0):  # type: ignore[no-untyped-def]
    import torch

    torch.manual_seed(seed)
    net = torch.nn.Sequential(torch.nn.Linear(x.shape[1], hidden), torch.nn.ReLU(), torch.nn.Dropout(0.3),
                              torch.nn.Linear(hidden, 1))
    opt = torch.optim.AdamW(net.parameters(), lr=1e-3, weight_decay=1e-2)
    xt, yt = torch.tensor(x, dtype=torch.float32), torch.tensor(y, dtype=torch.float32)
    pos = float(y.mean())
    wt = torch.where(yt > 0.5, 0.5 / pos, 0.5 / (1 - pos))  # class-balanced
    g = torch.Generator().manual_seed(seed)
    for _ in range(epochs):
        net.train()
        for idx in torch.randperm(len(xt), generator=g).split(256):
            loss = torch.nn.functional.binary_cross_entropy_with_logits(net(xt[idx])[:, 0], yt[idx], weight=wt[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
    net.eval()

    def logits(z: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return net(torch.tensor(z, dtype=torch.float32))[:, 0].numpy().astype(np.float64)
    return logits


def calibrated(logit_fn, x: np.ndarray, y: np.ndarray):  # type: ignore[no-untyped-def]
    thr = balanced_threshold(sigmoid(logit_fn(x)), y)
    sh = float(np.log(thr / (1 - thr)))
    return lambda z: logit_fn(z) - sh


def score(name: str, a: dict[str, np.ndarray], part: str, logit_fn, leak: float) -> dict[str, float]:  # type: ignore[no-untyped-def]
    sel = a["part"] == part
    x, y, cls, trk = a["x"][sel], a["y"][sel], a["cls"][sel], a["track"][sel]
    m = logit_fn(x)
    by: dict[str, list] = defaultdict(list)
    for t in np.unique(trk):
        i = np.flatnonzero(trk == t)  # decisions of one track, in time order
        ok = (evidence(m[i], leak) >= 0) == (y[i[0]] > 0.5)
        by["speech" if y[i[0]] > 0.5 else "non-speech"] += list(ok)
        by[str(cls[i[0]])] += list(ok)
    res = {k: 100 * float(np.mean(v)) for k, v in by.items()}
    print(f"{part:13s} {name:28s} " + " ".join(f"{k} {v:.1f}" for k, v in sorted(res.items())), flush=True)
    return res


def balanced_cv(a: dict[str, np.ndarray], fit_fn, folds: int = 4) -> float:  # type: ignore[no-untyped-def]
    """Mean over folds of the per-decision balanced accuracy on held-out fit scenes."""
    sel = a["part"] == "fit"
    x, y, grp = a["x"][sel], a["y"][sel], a["group"][sel]
    groups = np.unique(grp)
    rng = np.random.default_rng(0)
    fold_of = dict(zip(groups, rng.permutation(len(groups)) % folds))
    f = np.array([fold_of[g] for g in grp])
    accs = []
    for k in range(folds):
        tr, te = f != k, f == k
        fn = calibrated(fit_fn(x[tr], y[tr]), x[tr], y[tr])
        p = fn(x[te]) >= 0
        yy = y[te] > 0.5
        accs.append(0.5 * (p[yy].mean() + (~p[~yy]).mean()))
    return 100 * float(np.mean(accs))


def main() -> None:
    out = Path(sys.argv[1])
    a = compute(out)
    ck = RecognizerCheckpoint.load(CKPT)
    w = ck.tensor("track_speech_w").astype(np.float64)
    b = float(ck.tensor("track_speech_b")[0])
    leak = float(ck.options["track_speech"]["leak"])
    fit = a["part"] == "fit"
    xf, yf = a["x"][fit].astype(np.float64), a["y"][fit]
    print(f"fit decisions {fit.sum()} (speech {int(yf.sum())}), val real {(a['part'] == 'val_real').sum()}, "
          f"val emulated {(a['part'] == 'val_emulated').sum()}", flush=True)

    def logistic(x: np.ndarray, y: np.ndarray):  # type: ignore[no-untyped-def]
        return fit_logistic(x, y, l2=3.0).logits

    heads = {"shipped embedded-odas3": lambda z: z.astype(np.float64) @ w + b,
             "logistic (corpus only)": calibrated(logistic(xf, yf), xf, yf)}
    print(f"cv logistic: {balanced_cv(a, logistic):.1f}", flush=True)
    best = None
    for hidden in (32, 128):
        for epochs in (5, 20):
            cv = balanced_cv(a, lambda x, y, h=hidden, e=epochs: mlp_fit(x, y, h, e))
            print(f"cv mlp h={hidden} epochs={epochs}: {cv:.1f}", flush=True)
            if best is None or cv > best[0]:
                best = (cv, hidden, epochs)
    assert best is not None
    _, hidden, epochs = best
    heads[f"mlp h={hidden} e={epochs} (cv)"] = calibrated(mlp_fit(xf, yf, hidden, epochs), xf, yf)
    for part in ("val_real", "val_emulated"):
        for name, fn in heads.items():
            score(name, a, part, fn, leak)


if __name__ == "__main__":
    main()

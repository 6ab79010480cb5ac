"""Screen (issue 19): does a small CNN on the track's recent log-mel beat the hand-made statistics?

`nonlinear_head_screen.py` found that a nonlinear head on the same 135 statistics is no better than
the logistic one on real val tracks, so the limit is the statistics. Here a small CNN reads the
track's last 2 s as a 56-band log-mel (25 ms / 10 ms, the embedded features' filterbank; the audio
levelled to the track's RMS over those 2 s) and is trained on the corpus fit decisions only:

  * "cnn": the CNN's logit alone;
  * "cnn + stats": the CNN's 32-d embedding concatenated with the 135 statistics, one linear layer.

Both are trained for a fixed 3 epochs (set before looking at val; one epoch is 2.5-3.5 min here; a
first run of this screen that chose the epochs on a quarter of the fit scenes held out gave the CNN
alone 93.1 % balanced after one epoch and 91.8 % after two, and was stopped there for time), shifted to their balanced threshold on the fit decisions, and scored
with the shipped evidence accumulation (leak 0.7) on the val tracks beside the shipped head.
Needs the inputs cache of `nonlinear_head_screen.py` (its OUT/inputs.npz) for the statistics and
labels; writes the log-mel cache to OUT/mels.npy. About 25 minutes on the 2-core VM.

    python scripts/issue19/cnn_head_screen.py runs/screen-mlp OUT
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from nonlinear_head_screen import CKPT, FIT, VAL, score  # noqa: E402

from acousticdiffusion import atomic
from acousticdiffusion.logodds import sigmoid
from acousticdiffusion.recognizer.backends.embedded.features import mel_filters, power_spectrum
from acousticdiffusion.recognizer.checkpoint import RecognizerCheckpoint
from acousticdiffusion.recognizer.fit.corpus_eval import _decision_ends
from acousticdiffusion.recognizer.fit.corpus_tracks import corpus_tracks
from acousticdiffusion.recognizer.fit.logistic import balanced_threshold

CONTEXT = 32000  # 2 s
EPOCHS = 3


def logmel(audio: np.ndarray, fb: np.ndarray) -> np.ndarray:
    """(56, N_FRAMES) log-mel of the trailing CONTEXT samples (zeros in front when shorter), levelled."""
    x = np.zeros(CONTEXT, np.float64)
    a = audio[-CONTEXT:].astype(np.float64) / 32768.0
    x[CONTEXT - a.size:] = a
    rms = float(np.sqrt(np.mean(a ** 2))) if a.size else 0.0
    if rms > 1e-5:
        x *= 0.05 / rms
    p = power_spectrum(x) @ fb
    return np.log(p + 1e-6).T.astype(np.float16)


def compute_mels(a: dict[str, np.ndarray], out: Path) -> np.ndarray:
    cache = out / "mels.npy"
    if cache.is_file():
        return np.load(cache)
    fb = mel_filters()
    mels = []
    for part, roots in (("fit", FIT), *(("val_" + k, v) for k, v in VAL.items())):
        for root in roots:
            for tr in corpus_tracks(root, "fit" if part == "fit" else "val"):
                ends = _decision_ends(tr, 0.5)
                key = f"{root.name}/{tr.scene}/{tr.track_id}"
                n = int((a["track"] == key).sum())
                if n != len(ends):
                    if n == 0 and not ends:
                        continue
                    raise RuntimeError(f"{key}: {len(ends)} decisions here, {n} in the inputs cache")
                mels += [logmel(tr.audio[max(0, e - CONTEXT):e], fb) for e in ends]
            print(f"{part} {root}: {len(mels)} decisions so far", flush=True)
    m = np.stack(mels)
    if m.shape[0] != a["y"].size:
        raise RuntimeError(f"{m.shape[0]} log-mels for {a['y'].size} decisions")
    atomic.write_with(cache, "wb", lambda fh: np.save(fh, m))  # a killed run leaves no half cache
    return m


def make_net(n_stats: int, fuse: bool):  # type: ignore[no-untyped-def]
    import torch
    from torch import nn

    class Net(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.norm = nn.BatchNorm2d(1)
            self.conv = nn.Sequential(
                nn.Conv2d(1, 16, 3, padding=1), nn.BatchNorm2d(16), nn.ReLU(), nn.MaxPool2d(2),
                nn.Conv2d(16, 32, 3, padding=1), nn.BatchNorm2d(32), nn.ReLU(), nn.MaxPool2d(2),
                nn.Conv2d(32, 32, 3, padding=1), nn.BatchNorm2d(32), nn.ReLU(), nn.MaxPool2d(2))
            self.emb = nn.Linear(32 * 7, 32)
            self.drop = nn.Dropout(0.3)
            self.head = nn.Linear(32 + (n_stats if fuse else 0), 1)

        def forward(self, mel: torch.Tensor, stats: torch.Tensor) -> torch.Tensor:
            h = self.conv(self.norm(mel[:, None]))  # (b, 32, 7, t)
            h = h.mean(-1)  # mean over time
            e = torch.relu(self.emb(h.flatten(1)))
            z = torch.cat([self.drop(e), stats], 1) if fuse else self.drop(e)
            return self.head(z)[:, 0]

    return Net()


def train(mel: np.ndarray, stats: np.ndarray, y: np.ndarray, fuse: bool, epochs: int, seed: int = 0):  # type: ignore[no-untyped-def]
    import torch

    torch.manual_seed(seed)
    torch.set_num_threads(2)
    net = make_net(stats.shape[1], fuse)
    opt = torch.optim.AdamW(net.parameters(), lr=2e-3, weight_decay=1e-2)
    yt = torch.tensor(y, dtype=torch.float32)
    pos = float(y.mean())
    wt = torch.where(yt > 0.5, 0.5 / pos, 0.5 / (1 - pos))
    g = torch.Generator().manual_seed(seed)

    def logits(m: np.ndarray, s: np.ndarray) -> np.ndarray:
        net.eval()
        out = []
        with torch.no_grad():
            for i in range(0, len(m), 512):
                out.append(net(torch.tensor(m[i:i + 512], dtype=torch.float32),
                               torch.tensor(s[i:i + 512], dtype=torch.float32)).numpy())
        return np.concatenate(out).astype(np.float64)

    for _ in range(epochs):
        net.train()
        for idx in torch.randperm(len(y), generator=g).split(128):
            i = idx.numpy()
            loss = torch.nn.functional.binary_cross_entropy_with_logits(
                net(torch.tensor(mel[i], dtype=torch.float32), torch.tensor(stats[i], dtype=torch.float32)),
                yt[idx], weight=wt[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
    return lambda m, s: logits(m, s)


def main() -> None:
    a = dict(np.load(Path(sys.argv[1]) / "inputs.npz", allow_pickle=False))
    out = Path(sys.argv[2])
    mel = compute_mels(a, out)
    mu = mel[a["part"] == "fit"].astype(np.float32).mean()
    ck = RecognizerCheckpoint.load(CKPT)
    w = ck.tensor("track_speech_w").astype(np.float64)
    b = float(ck.tensor("track_speech_b")[0])
    leak = float(ck.options["track_speech"]["leak"])
    x = a["x"].astype(np.float32)
    fit = np.flatnonzero(a["part"] == "fit")
    heads = {"shipped embedded-odas3": lambda i: x[i].astype(np.float64) @ w + b}
    for fuse in (True, False):
        name = "cnn + stats" if fuse else "cnn"
        print(f"{name}: {EPOCHS} epochs on {fit.size} fit decisions", flush=True)
        fn = train(mel[fit] - mu, x[fit], a["y"][fit], fuse, EPOCHS)
        raw = fn(mel[fit] - mu, x[fit])
        thr = balanced_threshold(sigmoid(raw), a["y"][fit])
        sh = float(np.log(thr / (1 - thr)))
        allm = fn(mel - mu, x) - sh
        heads[f"{name} ({EPOCHS} epochs)"] = lambda i, allm=allm: allm[i]
    for part in ("val_real", "val_emulated"):
        for name, fn in heads.items():
            _score_rows(name, a, part, fn, leak)


def _score_rows(name: str, a: dict[str, np.ndarray], part: str, fn, leak: float) -> None:  # type: ignore[no-untyped-def]
    rows = np.flatnonzero(a["part"] == part)
    m_all = np.zeros(a["y"].size)
    m_all[rows] = fn(rows)
    score(name, {**a, "x": m_all[:, None]}, part, lambda z: z[:, 0], leak)


if __name__ == "__main__":
    main()

"""Fit the AST backend's heads (attention pooling, distress probe) and thresholds; AST stays frozen.

The frozen backbone runs once per clip; its patch tokens are cached (float16) and the heads are
trained on them with AdamW: the latent is trained through the distress probe (speech clips) and an
auxiliary speech/non-speech logit (all clips, discarded afterwards). The speech threshold is
calibrated on the zero-shot AudioSet speech score.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from acousticdiffusion.recognizer.backends.ast.labels import LABEL_MAP, SPEECH_FAMILY
from acousticdiffusion.recognizer.canonicalize import WindowSpec, canonicalize
from acousticdiffusion.recognizer.checkpoint import RecognizerCheckpoint, Thresholds
from acousticdiffusion.recognizer.fit.logistic import balanced_threshold
from acousticdiffusion.audiosynth.labelled import Clip

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class AstFitConfig:
    epochs: int = 30
    lr: float = 3e-3
    weight_decay: float = 1e-2
    batch: int = 8
    seed: int = 0
    threads: int = 1


def fit_ast(clips: Sequence[Clip], model: str | Path, spec: WindowSpec | None = None, beta: float = 0.6,
            cfg: AstFitConfig | None = None, progress: bool = False,
            provenance: dict | None = None) -> RecognizerCheckpoint:
    import torch

    from acousticdiffusion.recognizer.backends.ast.features import window_features
    from acousticdiffusion.recognizer.backends.ast.torch_backend import build_heads, feature_spec_of, heads_state, load_ast

    cfg = cfg or AstFitConfig()
    spec = spec or WindowSpec()
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    net = load_ast(model)
    fspec = feature_spec_of(net)
    idx = torch.tensor(SPEECH_FAMILY)
    tokens, speech_logits = [], []
    starts = range(0, len(clips), cfg.batch)
    if progress:
        from tqdm import tqdm

        starts = tqdm(starts, desc="AST backbone (frozen)", unit="batch")
    with torch.inference_mode():
        for s in starts:
            wins = [canonicalize(c.audio, c.sample_rate, spec) for c in clips[s : s + cfg.batch]]
            feats = torch.from_numpy(window_features(wins, fspec))
            out = net.audio_spectrogram_transformer(feats)
            seq = out.last_hidden_state
            logits = net.classifier((seq[:, 0] + seq[:, 1]) / 2)
            speech_logits.append(logits.index_select(1, idx).max(dim=1).values.numpy())
            tokens.append(seq[:, 2:].to(torch.float16))
    tok = torch.cat(tokens)
    s_logit = np.concatenate(speech_logits).astype(np.float64)
    y_speech = np.array([c.speech for c in clips], dtype=np.float32)
    y_dis = np.array([c.distress for c in clips], dtype=np.float32)
    thr_speech = balanced_threshold(1 / (1 + np.exp(-s_logit)), y_speech, lo=0.01, hi=0.99)

    hidden = int(net.config.hidden_size)
    heads = build_heads(hidden, 128, seed=cfg.seed)
    aux = torch.nn.Linear(128, 1)
    opt = torch.optim.AdamW(list(heads.parameters()) + list(aux.parameters()), lr=cfg.lr, weight_decay=cfg.weight_decay)
    ys, yd = torch.from_numpy(y_speech), torch.from_numpy(y_dis)
    bce = torch.nn.functional.binary_cross_entropy_with_logits
    g = torch.Generator().manual_seed(cfg.seed)
    epochs = range(cfg.epochs)
    if progress:
        from tqdm import tqdm

        epochs = tqdm(epochs, desc="attention pooling + distress probe", unit="epoch")
    for _ in epochs:
        perm = torch.randperm(len(clips), generator=g)
        for s in range(0, len(clips), cfg.batch):
            b = perm[s : s + cfg.batch]
            latent, dis = heads(tok[b].float())
            loss = bce(aux(latent).squeeze(-1), ys[b])
            m = ys[b] > 0.5
            if m.any():
                loss = loss + bce(dis[m], yd[b][m])
            opt.zero_grad()
            loss.backward()
            opt.step()
    heads.eval()
    with torch.no_grad():
        dis_logit = torch.cat([heads(tok[s : s + 32].float())[1] for s in range(0, len(clips), 32)]).numpy()
    sp = y_speech > 0.5
    p_dis = 1 / (1 + np.exp(-dis_logit[sp].astype(np.float64)))
    if sp.any() and 0 < y_dis[sp].sum() < sp.sum():
        thr_dis = balanced_threshold(p_dis, y_dis[sp])
    else:
        thr_dis = 0.5
    report = {
        "n_clips": len(clips), "n_speech": int(sp.sum()), "n_distress": int(y_dis.sum()),
        "fit_speech_accuracy": float(((1 / (1 + np.exp(-s_logit)) >= thr_speech) == sp).mean()),
        "fit_distress_accuracy": float(((p_dis >= thr_dis) == (y_dis[sp] > 0.5)).mean()) if sp.any() else None,
        **(provenance or {}),
    }
    log.info("AST fit: %s", report)
    return RecognizerCheckpoint(
        backend="ast", window=spec, thresholds=Thresholds(speech=thr_speech, distress=thr_dis),
        tensors=heads_state(heads), beta=beta, latent_dim=128, labels=dict(LABEL_MAP),
        options={"model": str(model), "num_mel_bins": fspec.num_mel_bins, "max_length": fspec.max_length,
                 "speech_family": list(SPEECH_FAMILY), "speech_combine": "max over logits",
                 "hidden_size": hidden},
        fit_report=report,
    )

"""AST backend in torch (paper path): frozen ASTForAudioClassification + fitted heads.

torch and transformers are imported here only; the robot runtime uses :mod:`.onnx_backend` instead.
The module maps AST input features (batch, 1024, 128) to
``(speech_logit, distress_logit, latent, audioset_logits)``:

* speech_logit = max over :data:`ast_labels.SPEECH_FAMILY` of AST's AudioSet logits (zero-shot);
* latent = attention pooling over the patch tokens ``last_hidden_state[:, 2:]`` (the first two
  tokens are CLS and distillation) projected to 128-d;
* distress_logit = a linear probe on the latent.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from acousticdiffusion.recognizer.backends.ast.features import AstFeatureSpec
from acousticdiffusion.recognizer.backends.ast.labels import AUDIOSET_CLASSES, SPEECH_FAMILY
from acousticdiffusion.recognizer.backends.base import BackendOutput
from acousticdiffusion.recognizer.canonicalize import CanonicalWindow
from acousticdiffusion.recognizer.checkpoint import CheckpointError, RecognizerCheckpoint

HEAD_TENSORS = ("pool.query", "pool.proj.weight", "pool.proj.bias", "distress.weight", "distress.bias")


def load_ast(model: str | Path) -> Any:
    """Frozen, eval-mode ASTForAudioClassification with eager attention, from a local dir or hub id."""
    from transformers import ASTForAudioClassification

    net = ASTForAudioClassification.from_pretrained(str(model), attn_implementation="eager")
    if net.config.num_labels < max(SPEECH_FAMILY) + 1:
        raise CheckpointError(
            f"AST model {model} has num_labels={net.config.num_labels}; the speech score needs the AudioSet "
            f"head ({AUDIOSET_CLASSES} labels)"
        )
    net.eval()
    for p in net.parameters():
        p.requires_grad_(False)
    return net


def feature_spec_of(net: Any) -> AstFeatureSpec:
    return AstFeatureSpec(num_mel_bins=int(net.config.num_mel_bins), max_length=int(net.config.max_length))


def build_heads(hidden: int, latent_dim: int = 128, seed: int = 0) -> Any:
    import torch
    from torch import nn

    class Heads(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            g = torch.Generator().manual_seed(seed)
            self.query = nn.Parameter(torch.randn(hidden, generator=g) / hidden**0.5)
            self.proj = nn.Linear(hidden, latent_dim)
            self.distress = nn.Linear(latent_dim, 1)

        def forward(self, tokens: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
            scores = tokens @ self.query / hidden**0.5  # (B, P)
            att = torch.softmax(scores, dim=1)
            pooled = (att.unsqueeze(-1) * tokens).sum(dim=1)
            latent = self.proj(pooled)
            return latent, self.distress(latent).squeeze(-1)

    return Heads()


def heads_state(heads: Any) -> dict[str, np.ndarray]:
    return {
        "pool.query": heads.query.detach().cpu().numpy(),
        "pool.proj.weight": heads.proj.weight.detach().cpu().numpy(),
        "pool.proj.bias": heads.proj.bias.detach().cpu().numpy(),
        "distress.weight": heads.distress.weight.detach().cpu().numpy()[0],
        "distress.bias": heads.distress.bias.detach().cpu().numpy(),
    }


def load_heads(ckpt: RecognizerCheckpoint, hidden: int) -> Any:
    import torch

    heads = build_heads(hidden, ckpt.latent_dim)
    t = {k: torch.from_numpy(np.asarray(ckpt.tensor(k), dtype=np.float32)) for k in HEAD_TENSORS}
    if t["pool.query"].shape != (hidden,):
        raise CheckpointError(f"checkpoint pool.query has shape {tuple(t['pool.query'].shape)}, AST hidden size is {hidden}")
    with torch.no_grad():
        heads.query.copy_(t["pool.query"])
        heads.proj.weight.copy_(t["pool.proj.weight"])
        heads.proj.bias.copy_(t["pool.proj.bias"])
        heads.distress.weight.copy_(t["distress.weight"][None])
        heads.distress.bias.copy_(t["distress.bias"])
    heads.eval()
    return heads


def build_module(net: Any, heads: Any) -> Any:
    """The exportable recognizer: features -> (speech_logit, distress_logit, latent, audioset_logits)."""
    import torch
    from torch import nn

    speech_idx = torch.tensor(SPEECH_FAMILY, dtype=torch.long)

    class AstRecognizer(nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.net = net
            self.heads = heads
            self.register_buffer("speech_idx", speech_idx, persistent=False)

        def forward(self, input_values: torch.Tensor):
            out = self.net.audio_spectrogram_transformer(input_values)
            seq = out.last_hidden_state
            pooled = (seq[:, 0] + seq[:, 1]) / 2  # what ASTForAudioClassification classifies
            audioset = self.net.classifier(pooled)
            speech = audioset.index_select(1, self.speech_idx).max(dim=1).values
            latent, distress = self.heads(seq[:, 2:])
            return speech, distress, latent, audioset

    m = AstRecognizer()
    m.eval()
    return m


class AstTorchBackend:
    """AST in eager torch. Features come from transformers' ASTFeatureExtractor (checked equal to
    the numpy features the ONNX runtime uses)."""

    name = "ast"

    def __init__(self, checkpoint: RecognizerCheckpoint, model: str | Path | None = None, threads: int = 1) -> None:
        import torch
        from transformers import ASTFeatureExtractor

        if checkpoint.backend != self.name:
            raise CheckpointError(f"checkpoint backend is {checkpoint.backend!r}, expected {self.name!r}")
        model = model or checkpoint.options.get("model")
        if not model:
            raise CheckpointError("AST checkpoint has no options.model; pass the AST model directory")
        torch.set_num_threads(threads)
        self.checkpoint = checkpoint
        self.net = load_ast(model)
        self.spec = feature_spec_of(self.net)
        self.extractor = ASTFeatureExtractor(num_mel_bins=self.spec.num_mel_bins, max_length=self.spec.max_length)
        self.module = build_module(self.net, load_heads(checkpoint, int(self.net.config.hidden_size)))

    def features(self, windows: Sequence[CanonicalWindow]) -> np.ndarray:
        audio = [w.samples[w.samples.shape[0] - w.valid :] if w.valid >= 400 else np.zeros(400, np.float32)
                 for w in windows]
        return np.asarray(self.extractor(audio, sampling_rate=16000, return_tensors="np")["input_values"])

    def run_features(self, feats: np.ndarray) -> tuple[np.ndarray, ...]:
        import torch

        with torch.inference_mode():
            outs = self.module(torch.from_numpy(np.ascontiguousarray(feats, dtype=np.float32)))
        return tuple(o.numpy() for o in outs)

    def infer(self, windows: Sequence[CanonicalWindow]) -> BackendOutput:
        speech, distress, latent, _ = self.run_features(self.features(windows))
        return BackendOutput(speech.astype(np.float64), distress.astype(np.float64), latent)


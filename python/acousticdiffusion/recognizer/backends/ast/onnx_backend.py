"""AST recognizer exported to ONNX, run with onnxruntime only (robot runtime: no torch, no transformers)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np


from acousticdiffusion.onnx_session import cpu_session

from acousticdiffusion.recognizer.backends.ast.features import AstFeatureSpec, window_features
from acousticdiffusion.recognizer.backends.base import BackendOutput
from acousticdiffusion.recognizer.canonicalize import CanonicalWindow
from acousticdiffusion.recognizer.checkpoint import CheckpointError, RecognizerCheckpoint

OUTPUTS = ("speech_logit", "distress_logit", "latent", "audioset_logits")


class AstOnnxBackend:
    name = "ast"

    def __init__(self, checkpoint: RecognizerCheckpoint, onnx_path: str | Path, threads: int = 1) -> None:
        if checkpoint.backend != self.name:
            raise CheckpointError(f"checkpoint backend is {checkpoint.backend!r}, expected {self.name!r}")
        path = Path(onnx_path)
        if not path.is_file():
            raise CheckpointError(f"AST ONNX model not found at {path}; export it with export_ast_onnx")
        self.session = cpu_session(path, threads)
        o = checkpoint.options
        self.spec = AstFeatureSpec(num_mel_bins=int(o.get("num_mel_bins", 128)), max_length=int(o.get("max_length", 1024)))
        self.checkpoint = checkpoint

    def run_features(self, feats: np.ndarray) -> tuple[np.ndarray, ...]:
        return tuple(self.session.run(list(OUTPUTS), {"input_values": np.ascontiguousarray(feats, dtype=np.float32)}))

    def infer(self, windows: Sequence[CanonicalWindow]) -> BackendOutput:
        speech, distress, latent, _ = self.run_features(window_features(list(windows), self.spec))
        return BackendOutput(speech.astype(np.float64), distress.astype(np.float64), latent)

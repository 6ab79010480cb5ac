"""The one recognizer interface over every backend (paper Sec. III-A)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from acousticdiffusion.recognizer.backends.base import Backend
from acousticdiffusion.resources import models_dir
from acousticdiffusion.recognizer.canonicalize import CanonicalWindow, WindowSpec, canonicalize
from acousticdiffusion.recognizer.checkpoint import CheckpointError, RecognizerCheckpoint
from acousticdiffusion.recognizer.roles import SourceRole, assign_roles
from acousticdiffusion.recognizer.scheduler import DueWindow

CHECKPOINT_ENV = "AD_RECOGNIZER_CHECKPOINT"


def default_checkpoint_dir() -> Path:
    """``$AD_RECOGNIZER_CHECKPOINT``, else the embedded checkpoint under ``resources.models_dir()``."""
    env = os.environ.get(CHECKPOINT_ENV)
    if env:
        return Path(env)
    return models_dir() / "recognizer" / "embedded"


def _sigmoid(x: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * np.asarray(x, dtype=np.float64)))


@dataclass(frozen=True)
class WindowRecognition:
    speech_prob: float
    speech_logit: float
    distress_prob: float
    distress_logit: float
    latent: np.ndarray  # (128,) float32
    is_speech: bool  # speech_logit >= logit(speech threshold)
    is_distress: bool  # distress_prob >= distress threshold (meaningful for speech only)


class Recognizer:
    """Canonicalize, run a backend, apply the checkpoint's thresholds, assign roles."""

    def __init__(self, backend: Backend, checkpoint: RecognizerCheckpoint) -> None:
        if backend.name != checkpoint.backend:
            raise CheckpointError(f"backend {backend.name!r} cannot use a {checkpoint.backend!r} checkpoint")
        self.backend = backend
        self.checkpoint = checkpoint

    @property
    def spec(self) -> WindowSpec:
        return self.checkpoint.window

    def canonicalize(self, audio: np.ndarray, sample_rate: int) -> CanonicalWindow:
        return canonicalize(audio, sample_rate, self.spec)

    def recognize(self, windows: Sequence[CanonicalWindow]) -> list[WindowRecognition]:
        n = self.spec.window_samples
        for i, w in enumerate(windows):
            if w.samples.shape != (n,):
                raise ValueError(f"window {i} has shape {w.samples.shape}, the checkpoint wants ({n},)")
        if not windows:
            return []
        out = self.backend.infer(windows)
        thr = self.checkpoint.thresholds
        thr_logit = float(np.log(thr.speech / (1 - thr.speech)))
        sp, dp = _sigmoid(out.speech_logit), _sigmoid(out.distress_logit)
        return [
            WindowRecognition(
                speech_prob=float(sp[i]),
                speech_logit=float(out.speech_logit[i]),
                distress_prob=float(dp[i]),
                distress_logit=float(out.distress_logit[i]),
                latent=np.asarray(out.latent[i], dtype=np.float32),
                is_speech=bool(out.speech_logit[i] >= thr_logit),
                is_distress=bool(dp[i] >= thr.distress),
            )
            for i in range(len(windows))
        ]

    def recognize_audio(self, clips: Sequence[np.ndarray], sample_rate: int) -> list[WindowRecognition]:
        return self.recognize([self.canonicalize(c, sample_rate) for c in clips])

    def assign(self, recognitions: Mapping[int, WindowRecognition]) -> dict[int, SourceRole]:
        """Roles across the currently tracked sources (track id -> latest recognition)."""
        evidence = {tid: (r.speech_logit, r.distress_prob) for tid, r in recognitions.items()}
        return assign_roles(evidence, self.checkpoint.thresholds.speech, self.checkpoint.beta)

    def process(self, due: Sequence[DueWindow], sample_rate: int = 16000) -> dict[int, WindowRecognition]:
        """Recognize the scheduler's due windows as one batch: track id -> recognition."""
        recs = self.recognize([self.canonicalize(d.audio, sample_rate) for d in due])
        return {d.track_id: r for d, r in zip(due, recs)}


def load_recognizer(
    checkpoint_dir: str | Path | None = None,
    backend: str | None = None,
    threads: int = 1,
    onnx_path: str | Path | None = None,
) -> Recognizer:
    """Load a recognizer for the robot runtime (no torch, no transformers).

    ``backend`` is checked against the checkpoint; ``"ast"`` runs the exported ONNX model
    (``onnx_path``, default ``<checkpoint>/ast_recognizer.onnx``) with onnxruntime.
    """
    d = Path(checkpoint_dir) if checkpoint_dir is not None else default_checkpoint_dir()
    ckpt = RecognizerCheckpoint.load(d, backend=backend)
    if ckpt.backend == "embedded":
        from acousticdiffusion.recognizer.backends.embedded.backend import EmbeddedBackend

        return Recognizer(EmbeddedBackend(ckpt, threads=threads), ckpt)
    from acousticdiffusion.recognizer.backends.ast.onnx_backend import AstOnnxBackend

    path = Path(onnx_path) if onnx_path is not None else d / "ast_recognizer.onnx"
    return Recognizer(AstOnnxBackend(ckpt, path, threads=threads), ckpt)

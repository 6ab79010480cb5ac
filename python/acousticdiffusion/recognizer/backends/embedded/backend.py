"""Embedded offline backend (the default): Silero VAD speech gate + weight-free 128-d latent.

Nothing is downloaded: the VAD model (Silero, MIT) ships inside this package and runs with
onnxruntime; the latent is computed in numpy (:mod:`.features`); the fitted parts (speech
calibration over pooled VAD statistics, latent standardization, the distress probe) come from the
recognizer checkpoint.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from acousticdiffusion.recognizer.backends.embedded import features as ef
from acousticdiffusion.recognizer.backends.base import BackendOutput
from acousticdiffusion.recognizer.canonicalize import CanonicalWindow
from acousticdiffusion.recognizer.checkpoint import CheckpointError, RecognizerCheckpoint
from acousticdiffusion.recognizer.backends.embedded.silero import CHUNK, SileroVad

TENSORS = ("speech_w", "speech_b", "latent_mean", "latent_std", "distress_w", "distress_b")


@dataclass(frozen=True)
class EmbeddedFeatures:
    speech_stats: np.ndarray  # (batch, 3) pooled VAD statistics, see features.SPEECH_FEATURES
    latent_raw: np.ndarray  # (batch, 128) before standardization


class EmbeddedFeaturizer:
    """The unfitted half of the backend: VAD frame probabilities -> pooled stats, and the raw latent."""

    def __init__(self, threads: int = 1) -> None:
        self.vad = SileroVad(threads=threads)

    def __call__(self, windows: Sequence[CanonicalWindow]) -> EmbeddedFeatures:
        if not windows:
            return EmbeddedFeatures(np.zeros((0, 3)), np.zeros((0, ef.LATENT_DIM), np.float32))
        lengths = {w.samples.shape[0] for w in windows}
        if len(lengths) != 1:
            raise ValueError(f"windows in one batch must have one length, got {sorted(lengths)}")
        pad = (-lengths.pop()) % CHUNK  # front padding up to whole VAD chunks
        samples = [np.pad(w.samples, (pad, 0)) if pad else w.samples for w in windows]
        n = samples[0].shape[0]
        chunks = [min(n // CHUNK, -(-w.valid // CHUNK)) for w in windows]
        run = max(chunks)
        probs = np.zeros((len(windows), 0), np.float32)
        if run:
            probs = self.vad.frame_probs(np.stack([x[n - run * CHUNK :] for x in samples]))
        stats = np.zeros((len(windows), 3))
        lat = np.zeros((len(windows), ef.LATENT_DIM), np.float32)
        for i, (w, k) in enumerate(zip(windows, chunks)):
            p = probs[i, run - k :] if k else probs[i, :0]
            if w.silent:
                p = np.zeros_like(p)
            stats[i] = ef.pool_speech(p)
            real = samples[i][n - k * CHUNK :] if k else samples[i][:0]
            lat[i] = ef.latent(real, p, w.valid / w.samples.shape[0])
        return EmbeddedFeatures(stats, lat)


class EmbeddedBackend:
    name = "embedded"

    def __init__(self, checkpoint: RecognizerCheckpoint, threads: int = 1) -> None:
        if checkpoint.backend != self.name:
            raise CheckpointError(f"checkpoint backend is {checkpoint.backend!r}, expected {self.name!r}")
        self.checkpoint = checkpoint
        t = {k: checkpoint.tensor(k).astype(np.float64) for k in TENSORS}
        if t["speech_w"].shape != (3,) or t["distress_w"].shape != (ef.LATENT_DIM,):
            raise CheckpointError(
                f"embedded checkpoint tensor shapes speech_w={t['speech_w'].shape} "
                f"distress_w={t['distress_w'].shape} do not match (3,) and ({ef.LATENT_DIM},)"
            )
        self._t = t
        self.featurizer = EmbeddedFeaturizer(threads=threads)

    def heads(self, feats: EmbeddedFeatures) -> BackendOutput:
        t = self._t
        speech_logit = feats.speech_stats @ t["speech_w"] + t["speech_b"][0]
        z = (feats.latent_raw.astype(np.float64) - t["latent_mean"]) / t["latent_std"]
        distress_logit = z @ t["distress_w"] + t["distress_b"][0]
        return BackendOutput(speech_logit, distress_logit, z.astype(np.float32))

    def infer(self, windows: Sequence[CanonicalWindow]) -> BackendOutput:
        return self.heads(self.featurizer(windows))

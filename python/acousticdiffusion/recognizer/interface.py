"""The one recognizer interface over every backend (paper Sec. III-A)."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from acousticdiffusion.logodds import sigmoid
from acousticdiffusion.recognizer.backends.base import Backend
from acousticdiffusion.resources import models_dir
from acousticdiffusion.recognizer.canonicalize import CanonicalWindow, WindowSpec, canonicalize, to_float_audio
from acousticdiffusion.recognizer.checkpoint import CheckpointError, RecognizerCheckpoint
from acousticdiffusion.recognizer.evidence import LeakyMean, SpeechEvidence
from acousticdiffusion.recognizer.roles import SourceRole, assign_roles
from acousticdiffusion.recognizer.scheduler import DueWindow
from acousticdiffusion.recognizer.track_speech import TrackSpeechHead, TrackSpeechSpec, TrackVad, clip_track_features

CHECKPOINT_ENV = "AD_RECOGNIZER_CHECKPOINT"
YOUNG_DISTRESS_LOGIT = -20.0
"""The distress logit reported for an early decision (distress probability ~0: unknown, lowest rank)."""
FORGET_S = 5.0
"""A track without a due window for this long (stream time) has left SST: its state is dropped."""


def default_checkpoint_dir() -> Path:
    """``$AD_RECOGNIZER_CHECKPOINT``, else the embedded checkpoint under ``resources.models_dir()``."""
    env = os.environ.get(CHECKPOINT_ENV)
    if env:
        return Path(env)
    return models_dir() / "recognizer" / "embedded"


@dataclass(frozen=True)
class WindowRecognition:
    speech_prob: float
    speech_logit: float
    distress_prob: float
    distress_logit: float
    latent: np.ndarray  # (128,) float32
    is_speech: bool  # speech_logit >= logit(speech threshold)
    is_distress: bool  # distress_prob >= distress threshold (meaningful for speech only)
    confidence: float = 0.5  # P(speech) from the evidence so far: sigmoid(speech_logit - threshold logit)


def track_head(checkpoint: RecognizerCheckpoint) -> tuple[TrackSpeechHead, TrackSpeechSpec, float] | None:
    """The checkpoint's fast per-track speech head (tensors ``track_speech_w``, ``track_speech_b``,
    ``options.track_speech``), its streaming spec and evidence leak; None for an older checkpoint."""
    if "track_speech_w" not in checkpoint.tensors:
        return None
    opt = dict(checkpoint.options.get("track_speech", {}))
    try:
        spec = TrackSpeechSpec(**opt.get("spec", {}))
        head = TrackSpeechHead(checkpoint.tensor("track_speech_w").astype(np.float64),
                               float(checkpoint.tensor("track_speech_b")[0]), float(opt["threshold"]))
        leak = float(opt.get("leak", 0.7))
    except (KeyError, TypeError, ValueError) as e:
        raise CheckpointError(f"bad track speech head in the checkpoint: {e}") from e
    if head.latent_dim != checkpoint.latent_dim:
        raise CheckpointError(f"track_speech_w has {head.latent_dim} latent weights, the latent has {checkpoint.latent_dim}")
    return head, spec, leak


class Recognizer:
    """Canonicalize, run a backend, apply the checkpoint's thresholds, assign roles."""

    def __init__(self, backend: Backend, checkpoint: RecognizerCheckpoint, threads: int = 1) -> None:
        if backend.name != checkpoint.backend:
            raise CheckpointError(f"backend {backend.name!r} cannot use a {checkpoint.backend!r} checkpoint")
        self.backend = backend
        self.checkpoint = checkpoint
        self.track = track_head(checkpoint)
        self._vad = None
        self._tracks: TrackVad | None = None
        self._evidence: SpeechEvidence | None = None
        self._distress = LeakyMean()
        self._reset = False
        if self.track is not None:
            from acousticdiffusion.recognizer.backends.embedded.silero import SileroVad

            self._vad = SileroVad(threads=threads)
            self._tracks = TrackVad(self._vad, self.track[1])
            self._evidence = SpeechEvidence(self.track[2])
            self._distress = LeakyMean(self.track[2])

    def reset_tracks(self) -> None:
        """Forget every track's streaming state (ODAS restarted); applied at the next ``process``."""
        self._reset = True

    @property
    def threshold_logit(self) -> float:
        thr = self.checkpoint.thresholds.speech
        return float(np.log(thr / (1 - thr)))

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
        speech = np.asarray(out.speech_logit, dtype=np.float64)
        if self.track is not None:
            assert self._vad is not None
            head, spec, _ = self.track
            feats = clip_track_features(self._vad, [w.samples[w.samples.shape[0] - w.valid :] for w in windows],
                                        spec=spec)
            speech = head.logits(feats, out.latent) - head.threshold_logit + self.threshold_logit
        return self._recognitions(speech, out.distress_logit, out.latent)

    def _recognitions(self, speech_logit: np.ndarray, distress_logit: np.ndarray,
                      latent: np.ndarray) -> list[WindowRecognition]:
        thr = self.checkpoint.thresholds
        thr_logit = self.threshold_logit
        sp, dp = sigmoid(speech_logit), sigmoid(distress_logit)
        conf = sigmoid(np.asarray(speech_logit, dtype=np.float64) - thr_logit)
        return [
            WindowRecognition(
                speech_prob=float(sp[i]),
                speech_logit=float(speech_logit[i]),
                distress_prob=float(dp[i]),
                distress_logit=float(distress_logit[i]),
                latent=np.asarray(latent[i], dtype=np.float32),
                is_speech=bool(speech_logit[i] >= thr_logit),
                is_distress=bool(dp[i] >= thr.distress),
                confidence=float(conf[i]),
            )
            for i in range(len(speech_logit))
        ]

    def recognize_audio(self, clips: Sequence[np.ndarray], sample_rate: int) -> list[WindowRecognition]:
        return self.recognize([self.canonicalize(c, sample_rate) for c in clips])

    def assign(self, recognitions: Mapping[int, WindowRecognition]) -> dict[int, SourceRole]:
        """Roles across the currently tracked sources (track id -> latest recognition)."""
        evidence = {tid: (r.speech_logit, r.distress_prob) for tid, r in recognitions.items()}
        return assign_roles(evidence, self.checkpoint.thresholds.speech, self.checkpoint.beta)

    def process(self, due: Sequence[DueWindow], sample_rate: int = 16000,
                open_only_below: int = 0) -> dict[int, WindowRecognition]:
        """Recognize the scheduler's due windows as one batch: track id -> recognition.

        With a track speech head the speech logit is the fast decision: Silero streamed over each
        track's audio since its birth (what is new in each due window), the head on its statistics
        and the window's latent, accumulated over the track's decisions (``evidence.py``); the
        10.24 s window still gives the latent and distress.

        ``open_only_below`` (samples): a track's first decision from less audio than this (the
        scheduler's early decision) may open the gate but never closes it: when it reads as
        non-speech it is reported as it is but kept out of the track's evidence, so a quarter second
        of a caller's audio cannot hold the track NEUTRAL for the rest of its life. It makes no
        distress claim either (``YOUNG_DISTRESS_LOGIT``: a speaker of unknown distress, ranked at the
        lowest ATTRACT preference, kept out of the track's distress mean)."""
        if not due:
            return {}
        wins = [self.canonicalize(d.audio, sample_rate) for d in due]
        young = [(d.total if d.total is not None else d.audio.shape[0]) < open_only_below for d in due]
        if self.track is None:  # the window head keeps no evidence: an early decision only loses its distress
            recs = self.recognize(wins)
            if any(young):
                dl = np.array([YOUNG_DISTRESS_LOGIT if y else r.distress_logit for r, y in zip(recs, young)])
                recs = self._recognitions(np.array([r.speech_logit for r in recs]), dl,
                                          np.stack([r.latent for r in recs]))
            return {d.track_id: r for d, r in zip(due, recs)}
        n = self.spec.window_samples
        for i, w in enumerate(wins):
            if w.samples.shape != (n,):
                raise ValueError(f"window {i} has shape {w.samples.shape}, the checkpoint wants ({n},)")
        assert self._tracks is not None and self._evidence is not None
        if self._reset:
            self._reset = False
            self._tracks.forget(())
            self._evidence.forget(())
            self._distress.forget(())
        head, _, _ = self.track
        out = self.backend.infer(wins)
        for d in due:
            audio = to_float_audio(d.audio)
            if sample_rate != 16000:
                from acousticdiffusion.resampling import resample

                audio = resample(audio, sample_rate, 16000)
            total = d.total if d.total is not None and sample_rate == 16000 else audio.shape[0]
            self._tracks.push_total(d.track_id, audio, total, d.time_s)
        self._tracks.run()
        t_last = max(d.time_s for d in due)
        self._tracks.forget_older(t_last, FORGET_S, keep=[d.track_id for d in due])
        self._evidence.forget(self._tracks.track_ids)
        self._distress.forget(self._tracks.track_ids)
        feats = np.stack([self._tracks.features(d.track_id) for d in due])
        margin = head.logits(feats, out.latent) - head.threshold_logit
        acc, dis = np.zeros(len(due)), np.zeros(len(due))
        for i, (d, m, x, y) in enumerate(zip(due, margin, out.distress_logit, young)):
            if y and m < 0.0 and self._evidence.get(d.track_id) is None:
                acc[i] = float(m)  # an early "not yet speech": reported, not remembered
            else:
                acc[i] = self._evidence.update(d.track_id, float(m))
            # less than a hop of audio makes no distress claim: a speaker of unknown distress ranks at
            # the lowest ATTRACT preference (beta), and the reading stays out of the track's mean
            dis[i] = YOUNG_DISTRESS_LOGIT if y else self._distress.update(d.track_id, float(x))
        recs = self._recognitions(acc + self.threshold_logit, dis, out.latent)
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

        return Recognizer(EmbeddedBackend(ckpt, threads=threads), ckpt, threads=threads)
    from acousticdiffusion.recognizer.backends.ast.onnx_backend import AstOnnxBackend

    path = Path(onnx_path) if onnx_path is not None else d / "ast_recognizer.onnx"
    return Recognizer(AstOnnxBackend(ckpt, path, threads=threads), ckpt, threads=threads)

"""Semantic recognizer (paper Sec. III-A): which tracked source is speech, how distressed it sounds.

The runtime path (canonicalization, per-track ring buffers, window scheduler, the embedded backend,
the ONNX AST runner, role assignment) imports only numpy, soxr, onnxruntime and safetensors.
Backends live in ``backends/`` (``embedded``, ``ast``), fitting in ``fit/``; the torch/transformers
side (AST in torch, fitting the AST head, ONNX export) is ``backends.ast.torch_backend``,
``backends.ast.export`` and ``fit.ast``, imported only when used. Labelled audio comes from
``acousticdiffusion.audiosynth``.
"""

from __future__ import annotations

from acousticdiffusion.recognizer.canonicalize import CanonicalWindow, WindowSpec, canonicalize
from acousticdiffusion.recognizer.checkpoint import CheckpointError, RecognizerCheckpoint
from acousticdiffusion.recognizer.config import RecognizerConfig
from acousticdiffusion.recognizer.interface import Recognizer, WindowRecognition, load_recognizer
from acousticdiffusion.recognizer.ring_buffer import TrackAudioBuffers
from acousticdiffusion.recognizer.roles import Role, SourceRole, assign_roles
from acousticdiffusion.recognizer.scheduler import DueWindow, WindowScheduler

__all__ = [
    "CanonicalWindow",
    "CheckpointError",
    "DueWindow",
    "Recognizer",
    "RecognizerCheckpoint",
    "RecognizerConfig",
    "Role",
    "SourceRole",
    "TrackAudioBuffers",
    "WindowRecognition",
    "WindowScheduler",
    "WindowSpec",
    "assign_roles",
    "canonicalize",
    "load_recognizer",
]

"""Semantic recognizer (paper Sec. III-A): which tracked source is speech, how distressed it sounds.

The runtime path (canonicalization, per-track ring buffers, window scheduler, the embedded backend,
the ONNX AST runner, role assignment) imports only numpy, soxr, onnxruntime and safetensors.
The torch/transformers side (AST in torch, fitting the AST head, ONNX export) lives in
``ast_torch``, ``fit_ast`` and ``export_onnx`` and is imported only when used.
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

"""Runtime recognizer configuration, loadable from a TOML ``[recognizer]`` table.

Only what the robot chooses lives here (which checkpoint, backend, threads, window hop); the window
length, levels and thresholds always come from the checkpoint.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from acousticdiffusion.recognizer.interface import Recognizer, load_recognizer
from acousticdiffusion.recognizer.scheduler import WindowScheduler
from acousticdiffusion.tomlconfig import read_toml


@dataclass(frozen=True)
class RecognizerConfig:
    checkpoint: str | None = None  # None: $AD_RECOGNIZER_CHECKPOINT or the shipped embedded checkpoint
    backend: str | None = None  # None: whatever the checkpoint says; else it must match
    onnx_path: str | None = None  # AST: exported model (default <checkpoint>/ast_recognizer.onnx)
    threads: int = 1
    hop_s: float = 0.5  # paper: windows advance every 0.5 s

    def __post_init__(self) -> None:
        if self.backend not in (None, "embedded", "ast"):
            raise ValueError(f"recognizer.backend must be 'embedded' or 'ast', got {self.backend!r}")
        if self.threads < 1:
            raise ValueError(f"recognizer.threads must be >= 1, got {self.threads}")
        if not self.hop_s > 0:
            raise ValueError(f"recognizer.hop_s must be > 0, got {self.hop_s}")

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RecognizerConfig:
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(f"unknown recognizer config field(s) {unknown}; known: {sorted(known)}")
        return cls(**data)

    @classmethod
    def from_toml(cls, path: str | Path, table: str = "recognizer") -> RecognizerConfig:
        return cls.from_dict(read_toml(path).get(table, {}))

    def build(self) -> tuple[Recognizer, WindowScheduler]:
        rec = load_recognizer(self.checkpoint, backend=self.backend, threads=self.threads, onnx_path=self.onnx_path)
        return rec, WindowScheduler(rec.spec.window_samples, rec.spec.sample_rate, self.hop_s)

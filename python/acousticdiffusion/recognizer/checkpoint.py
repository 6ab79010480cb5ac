"""Recognizer checkpoint: a directory with ``weights.safetensors`` and ``meta.json``.

``meta.json`` holds the backend name, format version, canonical window, thresholds, beta, label map
and backend options; the tensors hold the fitted heads. Both files are written atomically.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from safetensors.numpy import load_file, save_file

from acousticdiffusion.errors import CheckpointError
from acousticdiffusion.recognizer.canonicalize import WindowSpec

FORMAT_VERSION = 1
WEIGHTS_FILE = "weights.safetensors"
META_FILE = "meta.json"
BACKENDS = ("embedded", "ast")


@dataclass(frozen=True)
class Thresholds:
    speech: float = 0.5  # probability; compared as logit(speech) in logit space
    distress: float = 0.5

    def __post_init__(self) -> None:
        for name in ("speech", "distress"):
            v = getattr(self, name)
            if not 0.0 < v < 1.0:
                raise CheckpointError(f"thresholds.{name} must be in (0, 1), got {v}")


@dataclass
class RecognizerCheckpoint:
    backend: str
    window: WindowSpec
    thresholds: Thresholds
    tensors: dict[str, np.ndarray]
    beta: float = 0.6
    latent_dim: int = 128
    labels: dict[str, int] = field(default_factory=dict)  # label map (AudioSet indices for AST)
    options: dict[str, Any] = field(default_factory=dict)  # backend options (feature sizes, model dir)
    fit_report: dict[str, Any] = field(default_factory=dict)
    version: int = FORMAT_VERSION

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise CheckpointError(f"backend must be one of {BACKENDS}, got {self.backend!r}")
        if not 0.0 <= self.beta <= 1.0:
            raise CheckpointError(f"beta must be in [0, 1], got {self.beta}")

    def meta(self) -> dict[str, Any]:
        return {
            "format": "acousticdiffusion-recognizer",
            "version": self.version,
            "backend": self.backend,
            "window": asdict(self.window),
            "thresholds": asdict(self.thresholds),
            "beta": self.beta,
            "latent_dim": self.latent_dim,
            "labels": self.labels,
            "options": self.options,
            "fit_report": self.fit_report,
            "tensors": {k: list(v.shape) for k, v in sorted(self.tensors.items())},
        }

    def save(self, directory: str | Path) -> Path:
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        tensors = {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in self.tensors.items()}
        _atomic(d / WEIGHTS_FILE, lambda p: save_file(tensors, str(p), metadata={"backend": self.backend}))
        text = json.dumps(self.meta(), indent=1, sort_keys=True) + "\n"
        _atomic(d / META_FILE, lambda p: Path(p).write_text(text, encoding="utf-8"))
        return d

    def tensor(self, name: str) -> np.ndarray:
        try:
            return self.tensors[name]
        except KeyError:
            raise CheckpointError(
                f"{self.backend} checkpoint lacks tensor {name!r} (has {sorted(self.tensors)})"
            ) from None

    @classmethod
    def load(cls, directory: str | Path, backend: str | None = None) -> RecognizerCheckpoint:
        d = Path(directory)
        meta_path = d / META_FILE
        if not meta_path.is_file():
            raise CheckpointError(f"no recognizer checkpoint at {d} (missing {META_FILE})")
        try:
            meta = json.loads(meta_path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as e:
            raise CheckpointError(f"{meta_path} is not valid JSON: {e}") from e
        if meta.get("format") != "acousticdiffusion-recognizer":
            raise CheckpointError(f"{meta_path}: format is {meta.get('format')!r}, not a recognizer checkpoint")
        if meta.get("version") != FORMAT_VERSION:
            raise CheckpointError(
                f"{meta_path}: checkpoint version {meta.get('version')!r} does not match the supported "
                f"version {FORMAT_VERSION}; refit with `acousticdiffusion fit-recognizer`"
            )
        if backend is not None and meta.get("backend") != backend:
            raise CheckpointError(
                f"{meta_path}: checkpoint backend is {meta.get('backend')!r} but backend {backend!r} was requested"
            )
        tensors = {k: np.asarray(v) for k, v in load_file(str(d / WEIGHTS_FILE)).items()}
        missing = set(meta.get("tensors", {})) - set(tensors)
        if missing:
            raise CheckpointError(f"{d / WEIGHTS_FILE} lacks tensors listed in meta.json: {sorted(missing)}")
        try:
            window = WindowSpec(**meta["window"])
            thresholds = Thresholds(**meta["thresholds"])
        except (KeyError, TypeError, ValueError) as e:
            raise CheckpointError(f"{meta_path}: bad window or thresholds: {e}") from e
        return cls(
            backend=meta["backend"],
            window=window,
            thresholds=thresholds,
            tensors=tensors,
            beta=float(meta.get("beta", 0.6)),
            latent_dim=int(meta.get("latent_dim", 128)),
            labels=dict(meta.get("labels", {})),
            options=dict(meta.get("options", {})),
            fit_report=dict(meta.get("fit_report", {})),
            version=int(meta["version"]),
        )


def _atomic(path: Path, write: Any) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a checkpoint is shared data
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise

"""Test helpers for the synthesis tests: a small cached source library and a small config."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import pytest

from acousticdiffusion.dataset.config import ShardConfig, SynthConfig
from acousticdiffusion.scenes.library import Library, LibraryConfig, get_library
from acousticdiffusion.tomlconfig import to_toml

REPO = Path(__file__).resolve().parents[1]
needs_espeak = pytest.mark.skipif(shutil.which("espeak-ng") is None, reason="espeak-ng is not installed (synthesized speech)")


def small_config(cache_dir: Path, shard_size: int = 3, clips: int = 2) -> SynthConfig:
    return dataclasses.replace(SynthConfig(), library=LibraryConfig(clips_per_class=clips, cache_dir=str(cache_dir)),
                               dataset=ShardConfig(shard_size=shard_size))


def write_config(cfg: SynthConfig, path: Path) -> Path:
    path.write_text("\n".join(to_toml(getattr(cfg, f.name), f.name) for f in dataclasses.fields(cfg)))
    return path


def cache_dir(factory: pytest.TempPathFactory) -> Path:
    """A library cache shared by the synthesis test modules of one machine (pytest's temp root)."""
    return factory.getbasetemp().parent / "ad-synth-library"


def library(factory: pytest.TempPathFactory, split: str = "train") -> tuple[SynthConfig, Library]:
    cfg = small_config(cache_dir(factory))
    return cfg, get_library(cfg.library, split)

"""Runtime config from TOML, and the recognizer benchmark (smoke run on a tiny AST)."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest
from acousticdiffusion.recognizer.config import RecognizerConfig
from recognizer_helpers import SHIPPED_CHECKPOINT


def test_config_from_toml_builds_recognizer_and_scheduler(tmp_path: Path) -> None:
    f = tmp_path / "robot.toml"
    f.write_text(f'[recognizer]\ncheckpoint = "{SHIPPED_CHECKPOINT}"\nbackend = "embedded"\nhop_s = 0.25\n')
    cfg = RecognizerConfig.from_toml(f)
    assert cfg.hop_s == 0.25 and cfg.threads == 1
    rec, sch = cfg.build()
    assert rec.backend.name == "embedded"
    assert sch.hop_samples == 4000 and sch.buffers.capacity == rec.spec.window_samples
    f.write_text('[recognizer]\nthreds = 2\n')
    with pytest.raises(ValueError, match="threds"):
        RecognizerConfig.from_toml(f)
    with pytest.raises(ValueError, match="recognizer.backend"):
        RecognizerConfig(backend="whisper")
    with pytest.raises(ValueError, match="recognizer.hop_s"):
        RecognizerConfig(hop_s=0)


def test_bench_recognizer_tiny() -> None:
    pytest.importorskip("torch")
    from acousticdiffusion.bench import recognizer as bench

    p = argparse.ArgumentParser()
    bench.add_arguments(p)
    out = bench.run(p.parse_args(["--ast-size", "tiny", "--reps", "1", "--threads", "1", "--batch", "2"]))
    assert out["embedded_windows_per_s_batch1"] > 0
    assert out["embedded_tracks_sustained"] == int(
        max(out["embedded_windows_per_s_batch2"], out["embedded_windows_per_s_batch1"]) // 2)
    assert out["ast_onnx_max_abs_diff_audioset_logits"] <= 1e-4
    assert out["ast_onnx_max_abs_diff_latent"] <= 1e-4
    assert out["ast_onnx_int8_windows_per_s"] > 0
    assert out["ast_torch_s_per_window"] > out["ast_features_s_per_window"] > 0

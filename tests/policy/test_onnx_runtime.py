"""The shipped policies (models/policy: x0 prediction, the runtime's default; models/policy-eps:
epsilon prediction) load with onnxruntime only, match this code's layout, and point at callers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from acousticdiffusion import cli
from acousticdiffusion.dataset.shards import load_dataset
from acousticdiffusion.policy.evaluate import sample_split, table3
from acousticdiffusion.policy.onnx_runtime import OnnxPolicy
from acousticdiffusion.resources import models_dir
from acousticdiffusion.windows import layout as L

MODELS = models_dir()


@pytest.mark.parametrize("name, prediction", [("policy", "sample"), ("policy-eps", "epsilon")])
def test_shipped_policy_matches_the_layout_and_recognizer(tmp_path: Path, name: str, prediction: str) -> None:
    pol = OnnxPolicy(MODELS / name, expect={"layout_version": L.LAYOUT_VERSION, "recognizer_backend": "embedded"})
    assert pol.cfg.prediction == prediction and pol.cfg.inference_steps == 16
    split = tmp_path / "split"
    assert cli.main(["synth", "--out", str(split), "--windows", "48", "--seed", "11", "--split", "train",
                     "--no-progress"]) == 0
    _, windows = load_dataset(split)
    paths = sample_split(pol, pol.cfg, pol.stats, windows, seed=0)
    assert np.isfinite(paths).all()
    t3 = table3([paths], windows)
    # a random heading would average 90 deg; the shipped models are far better (val: 16.8 and 18.6 deg)
    assert t3["bearing_error_deg"]["mean"] < 45.0, t3["bearing_error_deg"]
    # windows without a caller: the policy mostly stays put, like the expert
    none = windows["has_caller"] == 0
    if none.any():
        assert np.median(np.linalg.norm(paths[none, -1], axis=-1)) < 0.5

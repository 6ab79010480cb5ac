"""The shipped policies (models/policy: x0 prediction, the runtime's default, with its one-step student;
models/policy-eps: epsilon prediction) load with onnxruntime only, match this code's layout, and point
at callers."""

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


@pytest.mark.parametrize("name, prediction, sampler", [("policy", "sample", "ddim16"), ("policy", "sample", "onestep"),
                                                       ("policy-eps", "epsilon", "ddim16")])
def test_shipped_policy_matches_the_layout_and_recognizer(tmp_path: Path, name: str, prediction: str,
                                                          sampler: str) -> None:
    pol = OnnxPolicy(MODELS / name, expect={"layout_version": L.LAYOUT_VERSION, "recognizer_backend": "embedded"},
                     sampler=sampler)
    assert pol.cfg.prediction == prediction and pol.cfg.inference_steps == 16 and pol.sampler.name == sampler
    split = tmp_path / "split"
    assert cli.main(["synth", "--out", str(split), "--windows", "48", "--seed", "11", "--split", "train",
                     "--no-progress"]) == 0
    _, windows = load_dataset(split)
    paths = sample_split(pol, pol.cfg, pol.stats, windows, seed=0, sampler=pol.sampler)
    assert np.isfinite(paths).all()
    t3 = table3([paths], windows)
    # a random heading would average 90 deg; the shipped models are far better (val: 16.8 and 18.6 deg)
    assert t3["bearing_error_deg"]["mean"] < 45.0, t3["bearing_error_deg"]
    # windows without a caller: the policy mostly stays put, like the expert
    none = windows["has_caller"] == 0
    if none.any():
        assert np.median(np.linalg.norm(paths[none, -1], axis=-1)) < 0.5


def test_the_shipped_student_is_its_weights_and_belongs_to_the_shipped_teacher() -> None:
    """onestep.onnx runs what onestep.safetensors holds, and policy.json names the teacher it was distilled from."""
    torch = pytest.importorskip("torch")
    from safetensors.torch import load_file

    from acousticdiffusion.policy.training.distill import DistillConfig, build_student, fingerprint

    pol = OnnxPolicy(MODELS / "policy", sampler="onestep")
    entry = pol.samplers()["onestep"]
    assert entry["teacher_sampler"] == "ddim16" and entry["parity_max_abs"] < 1e-4
    assert entry["teacher_sha256"] == fingerprint(MODELS / "policy")
    st = build_student(pol.cfg, DistillConfig(hidden=tuple(entry["student"]["hidden"]), basis=entry["student"]["basis"]))
    st.load_state_dict(load_file(str(MODELS / "policy" / entry["weights"])))
    g = torch.Generator().manual_seed(3)
    x, c = torch.randn(4, pol.cfg.horizon, 2, generator=g), torch.randn(4, pol.cfg.cond_dim, generator=g)
    with torch.no_grad():
        want = st.eval()(x, c).numpy()
    np.testing.assert_allclose(pol.onestep(x.numpy(), c.numpy()), want, atol=1e-4)

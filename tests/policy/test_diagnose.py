"""``policy.diagnose``: the error decomposition behind docs/policy.md's "Where the error comes from"."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from acousticdiffusion import cli
from acousticdiffusion import metrics as M
from acousticdiffusion.dataset.shards import load_dataset
from acousticdiffusion.policy.config import PolicyConfig
from acousticdiffusion.policy.data import Stats, policy_inputs
from acousticdiffusion.policy.diagnose import circular_mean, diagnose, end_bearings, seed_spread_deg, signed_deviation
from acousticdiffusion.policy.training.export import export_onnx
from acousticdiffusion.policy.training.network import PolicyNet
from acousticdiffusion.policy.training.torch_backend import TorchBackend


def test_signed_deviation_wraps_across_the_back() -> None:
    target = np.array([[-1.0, -0.01], [1.0, 0.0]])  # just below -180 deg, and straight ahead
    dev = signed_deviation(np.radians([179.0, -10.0]), target)
    behind = math.degrees(math.atan2(-0.01, -1.0))  # -179.43 deg
    assert np.degrees(dev) == pytest.approx([179.0 - behind - 360.0, -10.0], abs=1e-9)


def test_circular_mean_and_spread_across_the_back() -> None:
    a = np.radians([[179.0, 10.0], [-179.0, 30.0]])  # two draws for two windows
    assert np.degrees(np.abs(circular_mean(a))) == pytest.approx([180.0, 20.0], abs=1e-9)
    assert seed_spread_deg(a) == pytest.approx((1.0 + 10.0) / 2)
    with pytest.raises(ValueError, match="seeds >= 2"):
        seed_spread_deg(a[:1])


@settings(max_examples=30, deadline=None)
@given(st.floats(-3.0, 3.0), st.lists(st.floats(-3.0, 3.0), min_size=1, max_size=5))
def test_identical_draws_have_no_spread(shift: float, angles: list[float]) -> None:
    a = np.array([angles, angles]) + shift
    assert seed_spread_deg(a) == pytest.approx(0.0, abs=1e-7)


def test_end_bearings_of_paths() -> None:
    paths = np.zeros((2, 5, 2))
    paths[0, -1] = (0.0, 2.0)
    paths[1, -1] = (-1.0, 0.0)
    assert end_bearings(paths) == pytest.approx([math.pi / 2, math.pi])


@pytest.fixture(scope="module")
def split(tmp_path_factory) -> tuple[Path, dict, dict]:
    out = tmp_path_factory.mktemp("diag") / "split"
    assert cli.main(["synth", "--out", str(out), "--windows", "20", "--seed", "4", "--split", "train", "--no-progress"]) == 0
    manifest, windows = load_dataset(out)
    return out, manifest, windows


def test_diagnose_decomposes_a_random_model(split) -> None:
    _, _, windows = split
    torch.manual_seed(0)
    cfg = PolicyConfig(bev_size=64, down_dims=(16, 32), cond_dim=32, doa_width=16, ego_width=16, time_embed_dim=16,
                       inference_steps=4)
    net = PolicyNet(cfg)
    stats = Stats.fit(policy_inputs(windows))
    backend = TorchBackend(net)
    d = diagnose(backend, cfg, stats, windows, [0, 1, 2])
    caller = windows["has_caller"] > 0
    assert d["windows_with_caller"] == int(caller.sum())
    # the expert's score is the metric's, computed independently
    ref = np.degrees(M.endpoint_bearing_error(windows["target"][caller], windows["caller_pos"][caller]))
    assert d["expert"]["bearing_error_deg"] == pytest.approx(float(ref.mean()))
    assert d["sampled"]["bearing_error_deg"] == pytest.approx(np.mean([s["bearing_error_deg"] for s in d["sampled_per_seed"]]))
    # the learned source estimate does not depend on the seed: recompute it from the encoder
    ins = policy_inputs({k: v[caller] for k, v in windows.items()})
    _, src = backend.condition(ins["bev"], ins["doa"], stats.normalize_ego(ins["ego"]), ins["latent"])
    dev = signed_deviation(np.arctan2(src[:, 1], src[:, 0]), windows["caller_pos"][caller])
    assert d["learned_source"]["bearing_error_deg"] == pytest.approx(float(np.degrees(np.abs(dev)).mean()), rel=1e-5)
    assert d["seed_spread_deg"] > 1.0  # an untrained sampler's draws differ
    assert -1.0 <= d["deviation_correlation_with_expert"] <= 1.0
    with pytest.raises(ValueError, match="two sampling seeds"):
        diagnose(backend, cfg, stats, windows, [0])


def test_diagnose_policy_command(split, tmp_path: Path) -> None:
    out, manifest, windows = split
    torch.manual_seed(1)
    export_onnx(PolicyNet(PolicyConfig()).eval(), Stats.fit(policy_inputs(windows)).to_dict(), tmp_path / "model",
                {"recognizer_backend": manifest["recognizer_backend"], "layout_version": manifest["layout_version"]})
    report = tmp_path / "diag.json"
    assert cli.main(["diagnose-policy", "--model", str(tmp_path / "model"), "--val", str(out), "--seeds", "0", "1",
                     "--out", str(report)]) == 0
    d = json.loads(report.read_text())
    assert d["seeds"] == [0, 1] and set(d) >= {"sampled", "learned_source", "circular_mean_of_seeds", "expert"}
    assert cli.main(["diagnose-policy", "--model", str(tmp_path / "model"), "--val", str(tmp_path / "none")]) == 2

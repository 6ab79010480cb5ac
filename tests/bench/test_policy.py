"""``acousticdiffusion bench policy --json`` times a whole replan of K candidates with both samplers
(DDIM-16 and the one-step student) in the same run, and DDIM-16 on both backends."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest


def test_bench_policy_prints_one_json_object(tmp_path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "acousticdiffusion.cli", "bench", "policy", "--json", "--replans", "3",
         "--model", "random"],
        capture_output=True, text=True, check=True, timeout=600,
    )
    from acousticdiffusion.runtime.config import RuntimeConfig

    r = json.loads(proc.stdout)
    assert r["weights"] == "random" and r["k"] == RuntimeConfig().candidates.k and r["threads"] >= 1
    fast, slow = r["samplers"]["onestep"], r["samplers"]["ddim16"]
    assert fast["network_calls"] == 1 and slow["network_calls"] == 16
    for row in (fast, slow):
        for key in ("mean_ms", "p50_ms", "p95_ms", "encoder_ms", "network_ms"):
            assert row[key] > 0, key
        assert row["mean_ms"] > row["encoder_ms"]
    assert r["speedup_onestep_vs_ddim"] == pytest.approx(slow["mean_ms"] / fast["mean_ms"], rel=0.01)
    assert r["speedup_onestep_vs_ddim"] > 3  # 16 batched calls against one small one, whatever the machine
    assert r["paper_jetson"] == {"mean_ms": 6.07, "p95_ms": 12.67} and len(r["bars"]) == 3
    k1 = r["ddim16_k1"]
    for key in ("mean_ms", "p95_ms", "torch_mean_ms", "speedup_vs_torch", "denoiser_call_ms"):
        assert k1[key] > 0, key


def test_bench_policy_names_a_missing_model(tmp_path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "acousticdiffusion.cli", "bench", "policy", "--json", "--model", str(tmp_path / "none")],
        capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 2 and "`--model`" in proc.stderr and "none" in proc.stderr, proc.stderr[-2000:]


def test_bench_policy_says_which_models_carry_torch_weights() -> None:
    """policy-occ ships its graphs only (the wheel's size bar): the benchmark names what it needs."""
    proc = subprocess.run(
        [sys.executable, "-m", "acousticdiffusion.cli", "bench", "policy", "--json", "--model", "policy-occ"],
        capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert "'policy-occ'" in proc.stderr and "no torch weights (weights.safetensors" in proc.stderr, proc.stderr[-2000:]

"""``acousticdiffusion bench policy --json`` times a full replan on both backends."""

from __future__ import annotations

import json
import subprocess
import sys


def test_bench_policy_prints_one_json_object(tmp_path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "acousticdiffusion.cli", "bench", "policy", "--json", "--replans", "3",
         "--model", "random"],
        capture_output=True, text=True, check=True, timeout=600,
    )
    r = json.loads(proc.stdout)
    assert r["weights"] == "random" and r["ddim_steps"] == 16
    for key in ("mean_ms", "p95_ms", "torch_mean_ms", "speedup_vs_torch", "encoder_ms", "denoiser_call_ms"):
        assert r[key] > 0, key
    assert r["mean_ms"] > r["encoder_ms"]


def test_bench_policy_names_a_missing_model(tmp_path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "acousticdiffusion.cli", "bench", "policy", "--json", "--model", str(tmp_path / "none")],
        capture_output=True, text=True, timeout=600,
    )
    assert proc.returncode == 2 and "`--model`" in proc.stderr and "none" in proc.stderr, proc.stderr[-2000:]

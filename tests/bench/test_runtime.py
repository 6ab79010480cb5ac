"""``acousticdiffusion bench runtime --json --foxglove --reference-sampler ddim16``: the live loop's latency
per stage and its memory, the same with the Foxglove view on (a client process subscribed, an MCAP
written) against it, and the same drawing with the DDIM teacher instead of the one-step student."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from acousticdiffusion.odas.captures import default_captures_dir


@pytest.mark.skipif(not (default_captures_dir() / "caller_only").is_dir(), reason="ODAS captures not found")
def test_bench_runtime_prints_stages_memory_goals_and_the_foxglove_comparison() -> None:
    proc = subprocess.run([sys.executable, "-m", "acousticdiffusion.cli", "bench", "runtime", "--json", "--repeat", "1",
                           "--capture", "caller_only", "--foxglove", "--reference-sampler", "ddim16"],
                          capture_output=True, text=True, timeout=500)
    assert proc.returncode == 0, proc.stderr[-2000:]
    r = json.loads(proc.stdout)
    assert r["seconds_streamed"] == pytest.approx(1501 * 128 / 16000)
    assert r["ticks"] > 100 and r["plans"] > 10
    for key in ("tick_mean_ms", "tick_p95_ms", "denoiser_mean_ms", "encoder_mean_ms", "rss_mb", "peak_rss_mb"):
        assert r[key] > 0, key
    assert r["tick_p95_ms"] >= r["tick_mean_ms"] and r["plan_mean_ms"] > r["denoiser_mean_ms"]
    assert r["tick_p95_vs_goal"] == pytest.approx(r["tick_p95_ms"] / 75.0)
    assert isinstance(r["meets_goals"], bool)
    # the default draws with the one-step student; the same session with the DDIM teacher beside it
    assert r["sampler"] == "onestep" and r["reference_sampler"] == "ddim16" and r["reference_plans"] > 10
    assert r["tick_p95_reference_over_this"] == pytest.approx(r["reference_tick_p95_ms"] / r["tick_p95_ms"])
    assert isinstance(r["meets_onestep_goals"], bool) and r["goal_onestep_tick_p95_ms"] == 15.0
    # the Foxglove session: the same ticks, a client that received messages, an MCAP, and the comparison
    assert r["foxglove_ticks"] > 100 and r["foxglove_client"] and r["foxglove_client_messages"] > r["foxglove_ticks"]
    assert r["foxglove_mcap_mb"] > 0 and r["foxglove_sink_per_tick_cpu_mean_ms"] > 0 and r["foxglove_dropped"] == 0
    assert r["foxglove_worker_per_tick_cpu_mean_ms"] > 0
    assert r["foxglove_p95_increase_ms"] == pytest.approx(r["foxglove_tick_p95_ms"] - r["tick_p95_ms"])
    assert r["foxglove_p95_ratio"] == pytest.approx(r["foxglove_tick_p95_ms"] / r["tick_p95_ms"])
    assert r["foxglove_within_2ms"] == (r["foxglove_p95_increase_ms"] <= 2.0)
    assert r["baseline_p95_spread_ms"] == pytest.approx(abs(r["baseline_again_tick_p95_ms"] - r["tick_p95_ms"]))

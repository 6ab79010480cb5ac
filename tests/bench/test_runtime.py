"""``acousticdiffusion bench runtime --json``: the live loop's latency per stage and its memory."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from acousticdiffusion.odas.captures import default_captures_dir


@pytest.mark.skipif(not (default_captures_dir() / "caller_only").is_dir(), reason="ODAS captures not found")
def test_bench_runtime_prints_stages_memory_and_goals() -> None:
    proc = subprocess.run([sys.executable, "-m", "acousticdiffusion.cli", "bench", "runtime", "--json", "--repeat", "1",
                           "--capture", "caller_only"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    r = json.loads(proc.stdout)
    assert r["seconds_streamed"] == pytest.approx(1501 * 128 / 16000)
    assert r["ticks"] > 100 and r["plans"] > 10
    for key in ("tick_mean_ms", "tick_p95_ms", "denoiser_mean_ms", "encoder_mean_ms", "rss_mb", "peak_rss_mb"):
        assert r[key] > 0, key
    assert r["tick_p95_ms"] >= r["tick_mean_ms"] and r["plan_mean_ms"] > r["denoiser_mean_ms"]
    assert r["tick_p95_vs_goal"] == pytest.approx(r["tick_p95_ms"] / 75.0)
    assert isinstance(r["meets_goals"], bool)

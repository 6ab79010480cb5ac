"""The README's demo command and the field benchmark command work end to end."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np

from acousticdiffusion import cli
from acousticdiffusion.field_demo import SidewaysScenario, run_sideways
from acousticdiffusion.field import FieldConfig


def test_demo_triangulates_the_caller_and_writes_a_report(tmp_path, capsys) -> None:
    assert cli.main(["field-demo", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "final centroid error" in out
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["max_error_after_2m_m"] < 0.5
    png = (tmp_path / "belief.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert "belief.png" in (tmp_path / "report.md").read_text()
    # no temporary files left behind by the atomic writers
    assert sorted(p.name for p in tmp_path.iterdir()) == ["belief.png", "metrics.json", "report.md"]


def test_demo_is_deterministic_and_motion_matters() -> None:
    a = run_sideways(SidewaysScenario(seed=4), FieldConfig())
    b = run_sideways(SidewaysScenario(seed=4), FieldConfig())
    assert np.array_equal(a.errors, b.errors)
    # without parallax (no sideways travel) the range stays unresolved
    still = run_sideways(SidewaysScenario(seed=4, travel_m=0.03), FieldConfig())
    assert still.errors[-1] > 1.0 and a.errors[-1] < 0.5


def test_bench_field_prints_one_json_object() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "acousticdiffusion.cli", "bench", "field", "--json", "--ticks", "200",
         "--numpy-ticks", "10"],
        capture_output=True, text=True, check=True,
    )
    result = json.loads(proc.stdout)
    for key in ("grid", "p50_ms", "p99_ms", "numpy_p50_ms", "speedup_vs_numpy"):
        assert key in result
    assert result["grid"] == "128x128"
    assert 0 < result["p50_ms"] <= result["p99_ms"]
    assert math.isclose(result["speedup_vs_numpy"], result["numpy_p50_ms"] / result["p50_ms"], rel_tol=0.05)

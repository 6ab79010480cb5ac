"""``acousticdiffusion bench odas --json`` prints the keys the issue asks for."""

from __future__ import annotations

import json

import pytest

from acousticdiffusion import cli


def test_bench_odas_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["bench", "odas", "--json", "--reps", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["messages"] == 8 * 1501
    assert out["mb_per_s"] > 0 and out["messages_per_s"] > 0 and out["speedup_vs_python"] > 1

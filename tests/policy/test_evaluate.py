"""Offline evaluation tables on a synthesized split with hand-made samples of known quality."""

from __future__ import annotations

import numpy as np
import pytest

from acousticdiffusion import cli
from acousticdiffusion.dataset.shards import load_dataset
from acousticdiffusion.policy.evaluate import table2, table3


@pytest.fixture(scope="module")
def windows(tmp_path_factory) -> dict[str, np.ndarray]:
    out = tmp_path_factory.mktemp("val") / "split"
    assert cli.main(["synth", "--out", str(out), "--windows", "24", "--seed", "3", "--split", "train", "--no-progress"]) == 0
    return load_dataset(out)[1]


def toward(points: np.ndarray, k: int = 80) -> np.ndarray:
    return np.linspace(0.0, 1.0, k + 1)[1:, None] * points[:, None, :]


def test_paths_to_the_caller_score_perfectly(windows) -> None:
    caller = windows["has_caller"] > 0
    assert caller.any() and (~caller).any()
    paths = np.where(caller[:, None, None], toward(windows["caller_pos"]), 0.0)
    t3 = table3([paths, paths], windows)
    assert t3["bearing_error_deg"]["mean"] == pytest.approx(0.0, abs=1e-6)
    assert t3["within_30deg_pct"]["mean"] == 100.0 and t3["caller_directed_pct"]["mean"] == 100.0
    assert t3["bearing_error_deg"]["std"] == 0.0
    t2 = table2([paths], windows)
    assert t2["no_caller"]["median_displacement_m"]["mean"] == 0.0
    assert t2["no_caller"]["within_0.05m_pct"]["mean"] == 100.0
    if t2["help_vs_competing_pct"]["n"]:
        assert t2["help_vs_competing_pct"]["mean"] == 100.0
    for stats in t2["rejection_pct"].values():
        if stats["n"]:
            assert stats["mean"] == 100.0  # the end point is on the caller, never on a distractor


def test_the_expert_is_its_own_reference_and_opposite_paths_fail(windows) -> None:
    t3 = table3([windows["target"]], windows)
    assert t3["ade_m"]["mean"] == 0.0 and t3["fde_m"]["mean"] == 0.0
    assert t3["roughness_vs_expert"]["mean"] == pytest.approx(1.0)
    away = toward(-windows["caller_pos"])
    bad = table3([away], windows)
    assert bad["bearing_error_deg"]["mean"] == pytest.approx(180.0, abs=1e-3)
    assert bad["within_30deg_pct"]["mean"] == 0.0

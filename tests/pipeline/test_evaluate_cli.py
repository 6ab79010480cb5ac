"""``acousticdiffusion evaluate-policy`` writes Tables II and III with the paper's values beside ours."""

from __future__ import annotations

import json
from pathlib import Path

import torch

from acousticdiffusion import cli
from acousticdiffusion.dataset.shards import load_dataset
from acousticdiffusion.policy.config import PolicyConfig
from acousticdiffusion.policy.data import Stats, policy_inputs
from acousticdiffusion.policy.training.export import export_onnx
from acousticdiffusion.policy.training.network import PolicyNet


def test_evaluate_policy_reports_both_tables(tmp_path: Path) -> None:
    split = tmp_path / "split"
    assert cli.main(["synth", "--out", str(split), "--windows", "16", "--seed", "5", "--split", "train", "--no-progress"]) == 0
    manifest, windows = load_dataset(split)
    torch.manual_seed(0)
    net = PolicyNet(PolicyConfig()).eval()
    export_onnx(net, Stats.fit(policy_inputs(windows)).to_dict(), tmp_path / "model",
                {"recognizer_backend": manifest["recognizer_backend"], "layout_version": manifest["layout_version"]})
    out = tmp_path / "report"
    assert cli.main(["evaluate-policy", "--model", str(tmp_path / "model"), "--val", str(split), "--seeds", "0", "1",
                     "--out", str(out)]) == 0
    results = json.loads((out / "results.json").read_text())
    (model,) = results["models"].values()
    t3 = model["table3"]
    assert 0.0 <= t3["bearing_error_deg"]["mean"] <= 180.0 and t3["bearing_error_deg"]["std"] >= 0.0
    md = (out / "results.md").read_text()
    assert "Table III" in md and "11.20 ± 0.33" in md and "Table II" in md and "89.20 ± 0.81" in md
    assert results["expert"]["table3"]["ade_m"]["mean"] == 0.0 and "| expert |" in md

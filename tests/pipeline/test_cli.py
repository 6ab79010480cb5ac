"""synth -> train -> export -> ONNX sampling, through the command line, on a tiny dataset."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from acousticdiffusion import cli
from acousticdiffusion.dataset.shards import load_dataset
from acousticdiffusion.policy.data import policy_inputs
from acousticdiffusion.policy.onnx_runtime import OnnxPolicy
from acousticdiffusion.policy.sampler import sample_paths


def test_train_and_export_from_a_synthesized_split(tmp_path: Path, capsys) -> None:
    data = tmp_path / "train"
    assert cli.main(["synth", "--out", str(data), "--windows", "12", "--seed", "1", "--split", "train",
                     "--no-progress"]) == 0
    manifest, windows = load_dataset(data)
    inputs = policy_inputs(windows)
    assert inputs["ego"].shape == (12, 60) and inputs["traj"].shape == (12, 80, 2)
    assert np.all(inputs["latent"][windows["latent_mask"] == 0] == 0)
    run = tmp_path / "run"
    assert cli.main(["train", "--data", str(data), "--val", str(data), "--out", str(run), "--steps", "4",
                     "--batch-size", "4", "--no-progress"]) == 0
    state = json.loads((run / "checkpoints" / "step-0000004" / "state.json").read_text())
    assert state["recognizer_backend"] == manifest["recognizer_backend"]
    assert state["layout_version"] == manifest["layout_version"]
    assert "val_bearing_err_deg" in state["history"][-1]
    capsys.readouterr()
    assert cli.main(["export", "--run", str(run), "--out", str(tmp_path / "onnx")]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert max(report["max_abs_diff_vs_torch"].values()) < 1e-4
    pol = OnnxPolicy(tmp_path / "onnx", expect={"layout_version": manifest["layout_version"]})
    paths, source = sample_paths(pol, pol.cfg, pol.stats, inputs["bev"][:2], inputs["doa"][:2], inputs["ego"][:2],
                                 inputs["latent"][:2], np.random.default_rng(0))
    assert paths.shape == (2, 80, 2) and np.isfinite(paths).all() and source.shape == (2, 2)


def test_export_without_a_checkpoint_is_a_clear_error(tmp_path: Path, caplog) -> None:
    (tmp_path / "empty").mkdir()
    assert cli.main(["export", "--run", str(tmp_path / "empty"), "--out", str(tmp_path / "onnx")]) == 2
    assert "no checkpoint in" in caplog.text and not (tmp_path / "onnx").exists()

"""Training: overfitting a few windows, exact resume after a kill, ONNX parity, DDP on gloo."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import load_file

from acousticdiffusion.policy.training.export import export_onnx, parity
from acousticdiffusion.policy.onnx_runtime import OnnxPolicy, PolicyMismatchError
from acousticdiffusion.policy.sampler import sample_paths
from acousticdiffusion.policy.training.torch_backend import TorchBackend
from acousticdiffusion.policy.training.train import TrainConfig, latest_checkpoint, load_weights, train

import policy_helpers
from policy_helpers import SMALL, random_split

FAST = TrainConfig(steps=40, batch_size=8, lr=2e-3, warmup_steps=5, ckpt_every=10, val_every=20, threads=1)


def test_overfitting_a_handful_of_windows_reproduces_their_trajectories(tmp_path: Path) -> None:
    """x0 prediction memorizes three windows in a few hundred steps: sampling returns their paths."""
    data = random_split(SMALL, 3)
    pcfg = dataclasses.replace(SMALL, prediction="sample")
    cfg = TrainConfig(steps=250, batch_size=8, lr=3e-3, warmup_steps=20, ckpt_every=250, val_every=50, threads=2)
    res = train(data, None, tmp_path, pcfg, cfg, progress=False)
    losses = [h["diffusion"] for h in res.history]
    assert losses[-1] < 0.01 * losses[0], losses
    net, pcfg, stats, _ = load_weights(res.checkpoint, "model")
    paths, source = sample_paths(TorchBackend(net), pcfg, stats, data["bev"], data["doa"], data["ego"],
                                 data["latent"], np.random.default_rng(0))
    end_err = np.linalg.norm(paths[:, -1] - data["traj"][:, -1], axis=-1)
    assert end_err.max() < 0.4, end_err  # 2.5 m paths reproduced
    assert np.linalg.norm(source - data["source"], axis=-1).max() < 0.5


def test_epsilon_training_drives_the_denoising_loss_down(tmp_path: Path) -> None:
    """Epsilon prediction (the default) learns the noise on the same windows; reproducing the
    trajectories from noise takes it longer than x0 prediction, so this checks the objective."""
    data = random_split(SMALL, 3)
    cfg = TrainConfig(steps=150, batch_size=8, lr=3e-3, warmup_steps=20, ckpt_every=150, val_every=50, threads=2)
    losses = [h["diffusion"] for h in train(data, None, tmp_path, SMALL, cfg, progress=False).history]
    assert losses[-1] < 0.1 * losses[0], losses


def test_resumed_run_continues_exactly(tmp_path: Path) -> None:
    data = random_split(SMALL, 16)
    full = train(data, None, tmp_path / "full", SMALL, FAST, progress=False)
    train(data, None, tmp_path / "killed", SMALL, FAST, stop_after=23, progress=False)  # dies after step 23
    assert latest_checkpoint(tmp_path / "killed").name == "step-0000020"
    resumed = train(data, None, tmp_path / "killed", SMALL, FAST, resume=True, progress=False)
    assert resumed.step == full.step == 40
    a = load_file(str(full.checkpoint / "model.safetensors"))
    b = load_file(str(resumed.checkpoint / "model.safetensors"))
    assert all(torch.equal(a[k], b[k]) for k in a)
    oa = torch.load(full.checkpoint / "optim.pt", weights_only=False)["optimizer"]["state"]
    ob = torch.load(resumed.checkpoint / "optim.pt", weights_only=False)["optimizer"]["state"]
    assert all(torch.equal(oa[k]["exp_avg"], ob[k]["exp_avg"]) for k in oa)
    # only the kept checkpoints remain, and no temporary folders
    names = sorted(p.name for p in (tmp_path / "killed" / "checkpoints").iterdir())
    assert names == ["latest", "step-0000030", "step-0000040"]


def test_onnx_export_matches_torch_and_checks_metadata(tmp_path: Path) -> None:
    data = random_split(SMALL, 8)
    res = train(data, None, tmp_path / "run", SMALL, FAST, progress=False)
    net, pcfg, stats, _ = load_weights(res.checkpoint)
    report = export_onnx(net, stats.to_dict(), tmp_path / "onnx", {"recognizer_backend": "embedded", "layout": "test/1"})
    assert max(report.values()) < 1e-4, report
    assert max(parity(net, tmp_path / "onnx", seed=5).values()) < 1e-4
    pol = OnnxPolicy(tmp_path / "onnx", expect={"recognizer_backend": "embedded"})
    rng = np.random.default_rng(3)
    onnx_paths, _ = sample_paths(pol, pol.cfg, pol.stats, data["bev"][:2], data["doa"][:2], data["ego"][:2],
                                 data["latent"][:2], rng)
    torch_paths, _ = sample_paths(TorchBackend(net), pcfg, stats, data["bev"][:2], data["doa"][:2], data["ego"][:2],
                                  data["latent"][:2], np.random.default_rng(3))
    assert np.max(np.abs(onnx_paths - torch_paths)) < 1e-3
    try:
        OnnxPolicy(tmp_path / "onnx", expect={"recognizer_backend": "ast"})
    except PolicyMismatchError as e:
        assert "recognizer_backend = 'embedded'" in str(e)
    else:
        raise AssertionError("a backend mismatch must be an error")


DDP_SCRIPT = """
import json, os, sys
from pathlib import Path
sys.path.insert(0, sys.argv[2])
from policy_helpers import SMALL, random_split
from acousticdiffusion.policy.training.train import TrainConfig, train
cfg = TrainConfig(steps=6, batch_size=8, lr=1e-3, warmup_steps=2, ckpt_every=6, val_every=3, threads=1)
res = train(random_split(SMALL, 16), None, sys.argv[1], SMALL, cfg, progress=False)
# one file per rank: both ranks printing to one stdout can interleave on a line
Path(sys.argv[3], f"rank-{os.environ['RANK']}.json").write_text(json.dumps({"step": res.step}))
"""


def test_data_parallel_training_with_two_gloo_processes(tmp_path: Path) -> None:
    script = tmp_path / "ddp_job.py"
    script.write_text(DDP_SCRIPT)
    ranks = tmp_path / "ranks"
    ranks.mkdir()
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node=2", str(script),
         str(tmp_path / "out"), str(Path(policy_helpers.__file__).parent), str(ranks)],
        capture_output=True, text=True, env=env, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    steps = {p.name: json.loads(p.read_text())["step"] for p in sorted(ranks.glob("rank-*.json"))}
    assert steps == {"rank-0.json": 6, "rank-1.json": 6}
    state = json.loads((tmp_path / "out" / "checkpoints" / "step-0000006" / "state.json").read_text())
    assert state["step"] == 6 and [h["step"] for h in state["history"]] == [1, 3, 6]

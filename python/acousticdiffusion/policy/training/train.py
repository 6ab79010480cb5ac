"""Training: DDPM noising, epsilon (or x0) prediction, EMA, AdamW with warm-up and cosine decay,
atomic checkpoints with resume, and data-parallel training under torchrun (gloo on CPU).

Determinism: the batch indices, noise and timesteps of step s come from generators seeded by
(seed, s, rank), so a run resumed from a checkpoint continues exactly as an uninterrupted one.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import os
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

from acousticdiffusion import atomic
from acousticdiffusion.policy.config import PolicyConfig
from acousticdiffusion.policy.data import Stats, check_split
from acousticdiffusion.policy.training.ema import Ema
from acousticdiffusion.policy.training.network import SOURCE_SCALE_M, PolicyNet
from acousticdiffusion.policy.training.optim_config import OptimConfig
from acousticdiffusion.tomlconfig import check_int

log = logging.getLogger(__name__)

CHECKPOINT_FORMAT = "acousticdiffusion-policy-checkpoint/1"


@dataclasses.dataclass(frozen=True)
class TrainConfig(OptimConfig):
    """TOML ``[train]`` (python/acousticdiffusion/configs/policy.toml); the shared fields in ``optim_config.py``."""

    SECTION: ClassVar[str] = "train"

    val_windows: int = 128
    """Val windows scored at each validation (the first ones of the split)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        check_int("train", self, "val_windows", 1)


def noise_scheduler(cfg: PolicyConfig):  # type: ignore[no-untyped-def]
    from diffusers import DDPMScheduler

    return DDPMScheduler(num_train_timesteps=cfg.train_timesteps, beta_schedule=cfg.beta_schedule,
                         clip_sample=cfg.clip_sample, prediction_type=cfg.prediction)


def lr_factor(step: int, warmup: int, total: int) -> float:
    """Linear warm-up to 1, then cosine decay to 0 at ``total``."""
    if step < warmup:
        return (step + 1) / warmup
    progress = min(1.0, (step - warmup) / max(1, total - warmup))
    return 0.5 * (1.0 + math.cos(math.pi * progress))


@dataclasses.dataclass
class Distributed:
    rank: int = 0
    world: int = 1

    @classmethod
    def from_env(cls) -> Distributed:
        world = int(os.environ.get("WORLD_SIZE", "1"))
        if world > 1 and not torch.distributed.is_initialized():
            torch.distributed.init_process_group("gloo")
        return cls(int(os.environ.get("RANK", "0")), world)

    @property
    def main(self) -> bool:
        return self.rank == 0


def to_tensors(arrays: dict[str, np.ndarray], idx: np.ndarray, stats: Stats,
               device: str = "cpu") -> dict[str, torch.Tensor]:
    out = {k: torch.from_numpy(np.ascontiguousarray(arrays[k][idx], dtype=np.float32))
           for k in ("bev", "doa", "latent", "source", "source_mask")}
    out["ego"] = torch.from_numpy(stats.normalize_ego(arrays["ego"][idx]))
    out["traj"] = torch.from_numpy(stats.traj.normalize(arrays["traj"][idx]))
    return {k: v.to(device) for k, v in out.items()}


def diffusion_loss(net: nn.Module, batch: dict[str, torch.Tensor], cfg: PolicyConfig, sched: Any,
                   gen: torch.Generator) -> tuple[torch.Tensor, dict[str, float]]:
    core = net.module if hasattr(net, "module") else net
    x0 = batch["traj"]
    noise = torch.randn(x0.shape, generator=gen).to(x0.device)  # drawn on the CPU: same on every device
    t = torch.randint(0, cfg.train_timesteps, (x0.shape[0],), generator=gen).to(x0.device)
    noisy = sched.add_noise(x0, noise, t)
    cond = core.condition(batch["bev"], batch["doa"], batch["ego"], batch["latent"])
    pred = core.denoise(noisy, t, cond)
    target = noise if cfg.prediction == "epsilon" else x0
    diff = nn.functional.mse_loss(pred, target)
    mask = batch["source_mask"]
    err = ((core.source(cond) - batch["source"]) / SOURCE_SCALE_M).pow(2).sum(-1)
    aux = (err * mask).sum() / mask.sum().clamp(min=1.0)
    loss = diff + cfg.aux_weight * aux
    return loss, {"diffusion": float(diff.detach()), "aux": float(aux.detach())}


# ---------------------------------------------------------------- checkpoints

def _ckpt_dir(out: Path, step: int) -> Path:
    return out / "checkpoints" / f"step-{step:07d}"


def write_checkpoint(out: Path, step: int, tensors: dict[str, dict[str, torch.Tensor]], blob: dict, state: dict,
                     keep: int, fmt: str = CHECKPOINT_FORMAT) -> Path:
    """Write ``out/checkpoints/step-NNNNNNN/`` atomically (temp folder + fsync + rename), then point
    ``latest`` at it and keep the last ``keep``: ``tensors`` by file stem (safetensors), ``blob``
    (``optim.pt``: optimizer and EMA state) and ``state`` (``state.json``, with ``format`` and ``step``)."""
    from safetensors.torch import save_file

    final = _ckpt_dir(out, step)
    tmp = final.with_name(final.name + f".tmp-{os.getpid()}")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    meta = {"format": fmt, "step": str(step)}
    for stem, weights in tensors.items():
        save_file({k: v.detach().cpu().contiguous() for k, v in weights.items()}, str(tmp / f"{stem}.safetensors"), meta)
    torch.save(blob, tmp / "optim.pt")
    (tmp / "state.json").write_text(json.dumps({"format": fmt, "step": step, **state}, indent=2))
    for f in tmp.iterdir():
        with open(f, "rb") as fh:
            os.fsync(fh.fileno())
    if final.exists():
        shutil.rmtree(final)
    os.rename(tmp, final)
    atomic.write_text(out / "checkpoints" / "latest", final.name + "\n")
    older = sorted(p for p in (out / "checkpoints").glob("step-*") if p.is_dir() and ".tmp" not in p.name)
    for p in older[:-keep]:
        shutil.rmtree(p, ignore_errors=True)
    return final


def save_checkpoint(out: Path, step: int, net: PolicyNet, ema: Ema, opt: torch.optim.Optimizer,
                    cfg: PolicyConfig, tcfg: TrainConfig, stats: Stats, history: list[dict], keep: int,
                    extra_meta: dict | None = None) -> Path:
    """A training checkpoint: model and EMA weights, optimizer, configs, statistics and history."""
    state = {"policy": cfg.to_dict(), "train": tcfg.to_dict(), "stats": stats.to_dict(), "history": history,
             **(extra_meta or {})}
    return write_checkpoint(out, step, {"model": net.state_dict(), "ema": ema.model.state_dict()},
                            {"optimizer": opt.state_dict(), "ema": ema.state_dict(), "step": step}, state, keep)


def latest_checkpoint(out: Path) -> Path | None:
    pointer = out / "checkpoints" / "latest"
    if not pointer.exists():
        return None
    path = out / "checkpoints" / pointer.read_text().strip()
    if not (path / "state.json").exists():
        raise FileNotFoundError(f"checkpoint pointer {pointer} names {path}, which is incomplete or missing")
    return path


def read_state(ckpt: Path, fmt: str = CHECKPOINT_FORMAT) -> dict:
    state = json.loads((ckpt / "state.json").read_text())
    if state.get("format") != fmt:
        raise ValueError(f"{ckpt}: checkpoint format {state.get('format')!r}, expected {fmt!r}")
    return state


def load_weights(ckpt: Path, which: str = "ema") -> tuple[PolicyNet, PolicyConfig, Stats, dict]:
    """The network from a checkpoint folder (``which`` = 'ema' or 'model')."""
    from safetensors.torch import load_file

    state = read_state(ckpt)
    cfg = PolicyConfig.from_dict(state["policy"])
    net = PolicyNet(cfg)
    net.load_state_dict(load_file(str(ckpt / f"{which}.safetensors")))
    return net.eval(), cfg, Stats.from_dict(state["stats"]), state


# ---------------------------------------------------------------- loop

@dataclasses.dataclass
class TrainResult:
    step: int
    checkpoint: Path | None
    history: list[dict]


def train(train_arrays: dict[str, np.ndarray], val_arrays: dict[str, np.ndarray] | None, out: str | Path,
          cfg: PolicyConfig, tcfg: TrainConfig, resume: bool = False, stop_after: int | None = None,
          validate: Callable[[PolicyNet, Stats, PolicyConfig], dict[str, float]] | None = None,
          extra_meta: dict | None = None, progress: bool = True) -> TrainResult:
    """Train for ``tcfg.steps`` steps (or until ``stop_after``, as if killed there), checkpointing."""
    out = Path(out)
    dist = Distributed.from_env()
    torch.set_num_threads(tcfg.threads)
    n = check_split(train_arrays, cfg, "train")
    if val_arrays is not None:
        check_split(val_arrays, cfg, "val")
    stats = Stats.fit(train_arrays)
    torch.manual_seed(tcfg.seed)
    net = PolicyNet(cfg)  # parameters from the seeded generator: identical on every rank
    net.to(tcfg.device)
    opt = torch.optim.AdamW(net.parameters(), lr=tcfg.lr, weight_decay=tcfg.weight_decay)
    ema = Ema(net, power=tcfg.ema_power)
    start, history = 0, []
    if resume:
        ckpt = latest_checkpoint(out)
        if ckpt is None:
            log.info("no checkpoint in %s: starting from scratch", out)
        else:
            from safetensors.torch import load_file

            state = read_state(ckpt)
            if state["policy"] != cfg.to_dict():
                raise ValueError(f"{ckpt}: the checkpoint was trained with another policy config; "
                                 f"resume with the same config or start a new --out")
            net.load_state_dict(load_file(str(ckpt / "model.safetensors"), device=tcfg.device))
            ema.model.load_state_dict(load_file(str(ckpt / "ema.safetensors"), device=tcfg.device))
            blob = torch.load(ckpt / "optim.pt", weights_only=False, map_location=tcfg.device)
            opt.load_state_dict(blob["optimizer"])
            ema.load_state_dict(blob["ema"])
            stats = Stats.from_dict(state["stats"])
            start, history = int(state["step"]), list(state["history"])
            log.info("resumed from %s at step %d", ckpt, start)
    model: nn.Module = net
    if dist.world > 1:
        model = nn.parallel.DistributedDataParallel(net)
    sched = noise_scheduler(cfg)
    per_rank = max(1, tcfg.batch_size // dist.world)
    end = tcfg.steps if stop_after is None else min(tcfg.steps, stop_after)
    bar = None
    if progress and dist.main:
        from tqdm import tqdm

        bar = tqdm(total=tcfg.steps, initial=start, desc="train", unit="step", dynamic_ncols=True)
    last_ckpt: Path | None = None
    running: dict[str, list[float]] = {"loss": [], "diffusion": [], "aux": []}
    model.train()
    for step in range(start, end):
        for g in opt.param_groups:
            g["lr"] = tcfg.lr * lr_factor(step, tcfg.warmup_steps, tcfg.steps)
        rng = np.random.default_rng([tcfg.seed, step])
        idx = rng.choice(n, size=per_rank * dist.world, replace=n < per_rank * dist.world)
        idx = idx[dist.rank * per_rank:(dist.rank + 1) * per_rank]
        gen = torch.Generator().manual_seed(int(np.random.default_rng([tcfg.seed, step, dist.rank, 1]).integers(2**62)))
        loss, parts = diffusion_loss(model, to_tensors(train_arrays, idx, stats, tcfg.device), cfg, sched, gen)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        ema.update(net)
        done = step + 1
        running["loss"].append(float(loss.detach()))
        for k, v in parts.items():
            running[k].append(v)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(loss=f"{running['loss'][-1]:.4f}")
        if done == 1 or done % tcfg.val_every == 0 or done == tcfg.steps:
            # training losses are means over the steps since the last record
            record: dict[str, Any] = {"step": done, **{k: float(np.mean(v)) for k, v in running.items()}}
            running = {k: [] for k in running}
            if validate is not None and dist.main:
                record.update(validate(ema.model, stats, cfg))
            if dist.main:
                history.append(record)
                log.info("step %d: %s", done, json.dumps(record))
        if dist.main and (done % tcfg.ckpt_every == 0 or done == tcfg.steps):
            last_ckpt = save_checkpoint(out, done, net, ema, opt, cfg, tcfg, stats, history,
                                        tcfg.keep_checkpoints, extra_meta)
    if bar is not None:
        bar.close()
    if dist.world > 1:
        torch.distributed.barrier()
    return TrainResult(end, last_ckpt or latest_checkpoint(out), history)

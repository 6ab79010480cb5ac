"""One-step distillation of the DDIM teacher (docs/policy.md "Samplers").

Method: knowledge distillation of the deterministic sampler (Luhman & Luhman 2021, "Knowledge
Distillation in Iterative Generative Models for Improved Sampling Speed"): DDIM with eta = 0 is a
deterministic map from the initial noise (and the condition) to a trajectory, so the teacher draws
``draws`` trajectories per training window from recorded noise once, and a student learns the map
noise -> trajectory by regression, for one network call at run time. Chosen over consistency
distillation (Prasad et al. 2024) and progressive distillation because it needs one pass of the
teacher over the data and no teacher calls while the student trains: on a 2-core CPU the teacher's
16 calls are the expensive part, and here they are made once and kept on disk. The student keeps the
teacher's encoders (frozen; its condition c_t is computed once per window), so only the denoiser is
replaced.

Resumable: the teacher's draws are written in chunks (``RUN/targets/``, one atomic file each, kept on
a restart), and the student's checkpoints as the policy's (``RUN/checkpoints/``, atomic, ``latest``);
a resumed run continues bit for bit, since batch indices of step s come from (seed, s).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

from acousticdiffusion import atomic
from acousticdiffusion.metrics import endpoint_bearing_error
from acousticdiffusion.policy.config import PolicyConfig
from acousticdiffusion.policy.data import Stats
from acousticdiffusion.policy.onnx_runtime import DENOISER_FILE, ENCODER_FILE, META_FILE, WEIGHTS_FILE
from acousticdiffusion.policy.schedule import ddim_sample
from acousticdiffusion.policy.training.ema import Ema
from acousticdiffusion.policy.training.optim_config import OptimConfig
from acousticdiffusion.policy.training.network import PolicyNet
from acousticdiffusion.policy.training.student import OneStepStudent
from acousticdiffusion.policy.training.train import latest_checkpoint, lr_factor, read_state, write_checkpoint
from acousticdiffusion.tomlconfig import ConfigError, check_int

log = logging.getLogger(__name__)

DISTILL_FORMAT = "acousticdiffusion-onestep-checkpoint/1"
TARGETS_FORMAT = "acousticdiffusion-teacher-draws/1"


@dataclasses.dataclass(frozen=True)
class DistillConfig(OptimConfig):
    """TOML ``[distill]`` (python/acousticdiffusion/configs/distill.toml); the optimizer, schedule and
    checkpoint fields are :class:`OptimConfig`'s, with the student's own defaults below."""

    SECTION: ClassVar[str] = "distill"

    hidden: tuple[int, ...] = (512, 512, 512)
    """Widths of the student MLP's hidden layers."""
    basis: int = 16
    """Cosine terms per coordinate the student predicts (``student.py``; 80 = every waypoint free)."""
    draws: int = 8
    """Teacher trajectories (each from its own recorded noise) per training window (2 draws: the student's
    error against the teacher on val was twice as large)."""
    teacher_steps: int = 16
    """DDIM steps of the teacher being distilled (the runtime's ``ddim16``)."""
    chunk_windows: int = 64
    """Windows per file of teacher draws (the unit of resumption while the teacher samples). The teacher
    denoises ``chunk_windows x draws`` trajectories per call: about 512 was fastest on the development VM
    (2048 took 4 times longer per trajectory)."""
    steps: int = 8000
    batch_size: int = 256
    lr: float = 1e-3
    ckpt_every: int = 500
    val_every: int = 1000

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("draws", "teacher_steps", "chunk_windows"):
            check_int("distill", self, name, 1)
        check_int("distill", self, "basis", 1, 80, "the horizon")
        if not self.hidden or any(isinstance(h, bool) or not isinstance(h, int) or h <= 0 for h in self.hidden):
            raise ConfigError(f"[distill] `hidden` = {list(self.hidden)!r}: give one or more positive integer widths")


# ---------------------------------------------------------------- the teacher

def fingerprint(folder: Path) -> str:
    """SHA-256 over the teacher's graphs: a student belongs to exactly these weights."""
    h = hashlib.sha256()
    for name in (ENCODER_FILE, DENOISER_FILE):
        h.update((folder / name).read_bytes())
    return h.hexdigest()


def load_teacher(folder: Path) -> tuple[PolicyNet, PolicyConfig, Stats, dict]:
    """The exported policy in torch (from its ``weights.safetensors``), its config, statistics and meta."""
    from safetensors.torch import load_file

    meta_path = folder / META_FILE
    if not (meta_path.exists() and (folder / WEIGHTS_FILE).exists()):
        raise FileNotFoundError(f"{folder}: not an exported policy with torch weights (needs {META_FILE} and "
                                f"{WEIGHTS_FILE}; acousticdiffusion export writes both)")
    meta = json.loads(meta_path.read_text())
    cfg = PolicyConfig.from_dict(meta["policy"])
    net = PolicyNet(cfg)
    net.load_state_dict(load_file(str(folder / WEIGHTS_FILE)))
    return net.eval(), cfg, Stats.from_dict(meta["stats"]), meta


@torch.no_grad()
def teacher_draws(net: PolicyNet, cfg: PolicyConfig, stats: Stats, inputs: dict[str, np.ndarray], idx: np.ndarray,
                  noise: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """For windows ``idx`` and noise (n, draws, H, 2): the condition (n, C) and the teacher's DDIM
    trajectories (n, draws, H, 2), normalized (what the sampler returns before unnormalizing)."""
    n, draws = noise.shape[:2]
    dev = next(net.parameters()).device
    cond = net.condition(*(torch.from_numpy(np.ascontiguousarray(a, np.float32)).to(dev) for a in (
        inputs["bev"][idx], inputs["doa"][idx], stats.normalize_ego(inputs["ego"][idx]), inputs["latent"][idx])))
    condk = cond.repeat_interleave(draws, dim=0)

    def denoise(x: np.ndarray, t: int) -> np.ndarray:
        return net.denoise(torch.from_numpy(x).to(dev), torch.tensor([t], device=dev), condk).cpu().numpy()

    x0 = ddim_sample(denoise, noise.reshape(n * draws, cfg.horizon, cfg.action_dim), cfg.train_timesteps, steps,
                     cfg.prediction, cfg.clip_sample)
    return cond.cpu().numpy(), x0.reshape(noise.shape)


def make_targets(net: PolicyNet, cfg: PolicyConfig, stats: Stats, inputs: dict[str, np.ndarray], folder: Path,
                 draws: int, steps: int, seed: int, chunk: int, progress: bool = True) -> dict[str, np.ndarray]:
    """The teacher's draws for every window, computed in chunks of ``chunk`` windows (kept on disk, so an
    interrupted run resumes at the first missing chunk): ``cond`` (N, C), ``noise`` and ``target``
    (N, draws, H, 2)."""
    n = inputs["bev"].shape[0]
    folder.mkdir(parents=True, exist_ok=True)
    n_chunks = (n + chunk - 1) // chunk
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_chunks, desc="teacher draws", unit="chunk", dynamic_ncols=True)
    parts = []
    for c in range(n_chunks):
        path = folder / f"chunk-{c:05d}.npz"
        idx = np.arange(c * chunk, min(n, (c + 1) * chunk))
        part = _read_chunk(path, idx, draws, steps, seed) if path.exists() else None
        if part is None:
            noise = np.random.default_rng([seed, c]).standard_normal(
                (idx.size, draws, cfg.horizon, cfg.action_dim)).astype(np.float32)
            cond, target = teacher_draws(net, cfg, stats, inputs, idx, noise, steps)
            part = {"cond": cond, "noise": noise, "target": target}
            head = np.array(json.dumps({"format": TARGETS_FORMAT, "first": int(idx[0]), "windows": int(idx.size),
                                        "draws": draws, "steps": steps, "seed": seed}))
            atomic.write_with(path, "wb", lambda f, p=part, h=head: np.savez(f, head=h, **p))
        parts.append(part)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return {k: np.concatenate([p[k] for p in parts]) for k in ("cond", "noise", "target")}


def _read_chunk(path: Path, idx: np.ndarray, draws: int, steps: int, seed: int) -> dict[str, np.ndarray] | None:
    """A chunk written by this run's settings, or None (logged) when it was made with other ones."""
    with np.load(path) as z:
        head = json.loads(str(z["head"]))
        want = {"format": TARGETS_FORMAT, "first": int(idx[0]), "windows": int(idx.size), "draws": draws,
                "steps": steps, "seed": seed}
        if head != want:
            log.warning("%s was made with %s, not %s: drawing it again", path, head, want)
            return None
        return {k: z[k] for k in ("cond", "noise", "target")}


# ---------------------------------------------------------------- the student

@dataclasses.dataclass
class DistillResult:
    step: int
    checkpoint: Path | None
    history: list[dict]


def build_student(cfg: PolicyConfig, dcfg: DistillConfig) -> OneStepStudent:
    if dcfg.basis > cfg.horizon:
        raise ConfigError(f"[distill] `basis` = {dcfg.basis} exceeds the teacher's horizon ({cfg.horizon} waypoints)")
    return OneStepStudent(cfg.horizon, cfg.action_dim, cfg.cond_dim, tuple(dcfg.hidden), dcfg.basis)


def _val_record(student: nn.Module, val: dict[str, np.ndarray], stats: Stats) -> dict[str, float]:
    """Student against teacher on the validation windows (first draw each): MSE in the normalized space,
    and the end-point bearing error of both where a caller is known."""
    dev = next(student.parameters()).device
    with torch.no_grad():
        pred = student(torch.from_numpy(val["noise"][:, 0]).to(dev),
                       torch.from_numpy(val["cond"]).to(dev)).clamp(-1, 1).cpu().numpy()
    teach = val["target"][:, 0]
    out = {"val_mse_vs_teacher": float(np.mean((pred - teach) ** 2))}
    sel = val["source_mask"] > 0
    if sel.any():
        for name, x in (("student", pred), ("teacher", teach)):
            err = endpoint_bearing_error(stats.traj.unnormalize(x[sel]), val["source"][sel])
            out[f"val_bearing_err_deg_{name}"] = float(np.degrees(err).mean())
    return out


def distill(train_inputs: dict[str, np.ndarray], val_inputs: dict[str, np.ndarray] | None, teacher: Path,
            out: str | Path, dcfg: DistillConfig, resume: bool = True, stop_after: int | None = None,
            progress: bool = True, extra_meta: dict | None = None) -> DistillResult:
    """Draw the teacher's targets (or reuse those on disk), then train the student for ``dcfg.steps``
    steps (or until ``stop_after``, as if killed there), checkpointing."""
    out, teacher = Path(out), Path(teacher)
    torch.set_num_threads(dcfg.threads)
    net, cfg, stats, tmeta = load_teacher(teacher)
    if dcfg.teacher_steps > cfg.train_timesteps:
        raise ConfigError(f"[distill] `teacher_steps` = {dcfg.teacher_steps} exceeds the teacher's "
                          f"train_timesteps = {cfg.train_timesteps}")
    fp = fingerprint(teacher)
    net.to(dcfg.device)
    data = make_targets(net, cfg, stats, train_inputs, out / "targets", dcfg.draws, dcfg.teacher_steps, dcfg.seed,
                        dcfg.chunk_windows, progress)
    val = None
    if val_inputs is not None:
        val = make_targets(net, cfg, stats, val_inputs, out / "val_targets", 1, dcfg.teacher_steps, dcfg.seed + 1,
                           dcfg.chunk_windows, progress)
        val.update({k: val_inputs[k] for k in ("source", "source_mask")})
    n, draws = data["noise"].shape[:2]
    torch.manual_seed(dcfg.seed)
    student = build_student(cfg, dcfg).to(dcfg.device)
    opt = torch.optim.AdamW(student.parameters(), lr=dcfg.lr, weight_decay=dcfg.weight_decay)
    ema = Ema(student, power=dcfg.ema_power)
    state = {"distill": dcfg.to_dict(), "policy": cfg.to_dict(), "stats": stats.to_dict(), "teacher": str(teacher),
             "teacher_sha256": fp, "teacher_step": tmeta.get("step"), **(extra_meta or {})}
    start, history = 0, []
    ckpt = latest_checkpoint(out) if resume else None
    if ckpt is not None:
        from safetensors.torch import load_file

        prev = read_state(ckpt, DISTILL_FORMAT)
        def recipe(d: dict) -> dict:  # where it runs may change between sessions, not what it computes
            return {k: v for k, v in d.items() if k not in ("device", "threads")}

        for key, same in (("distill", recipe(prev["distill"]) == recipe(state["distill"])),
                          ("teacher_sha256", prev["teacher_sha256"] == fp)):
            if not same:
                raise ValueError(f"{ckpt}: the run was made with another {key} ({prev[key]!r}, now {state[key]!r}); "
                                 f"resume with the same teacher and config or start a new --out")
        student.load_state_dict(load_file(str(ckpt / "student.safetensors"), device=dcfg.device))
        ema.model.load_state_dict(load_file(str(ckpt / "ema.safetensors"), device=dcfg.device))
        blob = torch.load(ckpt / "optim.pt", weights_only=False, map_location=dcfg.device)
        opt.load_state_dict(blob["optimizer"])
        ema.load_state_dict(blob["ema"])
        start, history = int(prev["step"]), list(prev["history"])
        log.info("resumed from %s at step %d", ckpt, start)
    end = dcfg.steps if stop_after is None else min(dcfg.steps, stop_after)
    cond, noise, target = (torch.from_numpy(data[k]).to(dcfg.device) for k in ("cond", "noise", "target"))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=dcfg.steps, initial=start, desc="distill", unit="step", dynamic_ncols=True)
    running: list[float] = []
    last: Path | None = None
    student.train()
    for step in range(start, end):
        for g in opt.param_groups:
            g["lr"] = dcfg.lr * lr_factor(step, dcfg.warmup_steps, dcfg.steps)
        rng = np.random.default_rng([dcfg.seed, step])
        wi = torch.from_numpy(rng.integers(0, n, dcfg.batch_size)).to(dcfg.device)
        di = torch.from_numpy(rng.integers(0, draws, dcfg.batch_size)).to(dcfg.device)
        pred = student(noise[wi, di], cond[wi])
        loss = nn.functional.mse_loss(pred, target[wi, di])
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        ema.update(student)
        running.append(float(loss.detach()))
        done = step + 1
        if bar is not None:
            bar.update(1)
            bar.set_postfix(loss=f"{running[-1]:.4f}")
        if done == 1 or done % dcfg.val_every == 0 or done == dcfg.steps:
            record: dict[str, Any] = {"step": done, "loss": float(np.mean(running))}
            running = []
            if val is not None:
                record.update(_val_record(ema.model, val, stats))
            history.append(record)
            log.info("step %d: %s", done, json.dumps(record))
        if done % dcfg.ckpt_every == 0 or done == dcfg.steps:
            last = write_checkpoint(out, done, {"student": student.state_dict(), "ema": ema.model.state_dict()},
                                    {"optimizer": opt.state_dict(), "ema": ema.state_dict(), "step": done},
                                    {**state, "history": history}, dcfg.keep_checkpoints, DISTILL_FORMAT)
    if bar is not None:
        bar.close()
    return DistillResult(end, last or latest_checkpoint(out), history)


# ---------------------------------------------------------------- attaching it to the teacher

def attach_student(run: Path, into: Path) -> dict[str, Any]:
    """Export the run's EMA student into ``into`` (``write_student``); ``into`` must hold the very
    teacher it was distilled from. Returns the meta entry, with the ONNX-vs-torch parity."""
    from safetensors.torch import load_file

    run, into = Path(run), Path(into)
    ckpt = run if (run / "state.json").exists() else latest_checkpoint(run)
    if ckpt is None:
        raise FileNotFoundError(f"no distillation checkpoint in {run}")
    state = read_state(ckpt, DISTILL_FORMAT)
    if fingerprint(into) != state["teacher_sha256"]:
        raise ValueError(f"{into} is not the teacher this student was distilled from ({state['teacher']}): "
                         f"its graphs differ; distill again from {into}")
    cfg = PolicyConfig.from_dict(state["policy"])
    student = build_student(cfg, dataclasses.replace(DistillConfig.from_dict(state["distill"]), device="cpu"))
    student.load_state_dict(load_file(str(ckpt / "ema.safetensors")))
    entry = {"method": "knowledge distillation of DDIM (Luhman & Luhman 2021)",
             "teacher_sampler": f"ddim{state['distill']['teacher_steps']}", "teacher_sha256": state["teacher_sha256"],
             "step": state["step"],
             "draws": state["distill"]["draws"], "train_data": state.get("train_data"),
             "history": state.get("history", [])[-1:]}
    out = write_student(student, cfg, into, entry)
    log.info("attached the one-step student of %s to %s (max |onnx - torch| %.2e)", ckpt, into, out["parity_max_abs"])
    return out


def write_student(student: OneStepStudent, cfg: PolicyConfig, into: Path, entry: dict, opset: int = 17) -> dict[str, Any]:
    """Write ``into/onestep.onnx`` (sample, cond -> x0) and its weights atomically and list the student under
    ``samplers`` in ``into/policy.json``; returns the entry with the ONNX-vs-torch parity."""
    import warnings

    from safetensors.torch import save_file

    from acousticdiffusion.onnx_session import cpu_session
    from acousticdiffusion.policy.onnx_runtime import ONESTEP_FILE, ONESTEP_WEIGHTS_FILE, OnnxPolicy
    from acousticdiffusion.policy.sampler import ONESTEP

    student = student.eval()
    g = torch.Generator().manual_seed(0)
    sample, cond = torch.randn(2, cfg.horizon, cfg.action_dim, generator=g), torch.randn(2, cfg.cond_dim, generator=g)
    warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"torch\.onnx.*")
    warnings.filterwarnings("ignore", message=".*legacy TorchScript-based ONNX export.*")
    with atomic.atomic_path(into / ONESTEP_FILE) as tmp:
        torch.onnx.export(student, (sample, cond), str(tmp), input_names=["sample", "cond"], output_names=["output"],
                          dynamic_axes={k: {0: "batch"} for k in ("sample", "cond", "output")}, opset_version=opset,
                          dynamo=False)
    with atomic.atomic_path(into / ONESTEP_WEIGHTS_FILE) as tmp:
        save_file({k: v.detach().contiguous() for k, v in student.state_dict().items()}, str(tmp))
        os.chmod(tmp, 0o644)  # save_file recreates the file with the temp file's private mode
    hidden = [m.out_features for m in student.body if isinstance(m, nn.Linear)]
    entry = {**entry, "file": ONESTEP_FILE, "weights": ONESTEP_WEIGHTS_FILE,
             "student": {"kind": "mlp", "hidden": hidden, "basis": student.terms}}
    g = torch.Generator().manual_seed(1)
    sample, cond = torch.randn(3, cfg.horizon, cfg.action_dim, generator=g), torch.randn(3, cfg.cond_dim, generator=g)
    with torch.no_grad():
        want = student(sample, cond).numpy()
    got = cpu_session(into / ONESTEP_FILE, 1).run(None, {"sample": sample.numpy(), "cond": cond.numpy()})[0]
    entry["parity_max_abs"] = float(np.abs(got - want).max())
    meta = json.loads((into / META_FILE).read_text())
    meta["samplers"] = {**(meta.get("samplers") or {}), ONESTEP: entry}
    atomic.write_json(into / META_FILE, meta)
    OnnxPolicy(into, threads=1, sampler=ONESTEP)  # the folder loads with the sampler it now lists
    return entry

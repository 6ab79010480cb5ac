"""The Python API for training: synthesize a split, train, export, evaluate.

Each function is what the matching command runs (``synth``, ``train``, ``export``,
``evaluate-policy``), with a stable, typed signature; every step writes atomically and resumes::

    from acousticdiffusion.pipeline import synthesize, train_policy, export_policy, evaluate_policy

    train = synthesize("runs/data/train", split="train", windows=2000, seed=1)
    val = synthesize("runs/data/val", split="val", seed=2)
    run = train_policy(train, "runs/policy", val=val)
    model = export_policy("runs/policy", "runs/model")
    print(evaluate_policy([model], val)[str(model)]["table3"]["bearing_error_deg"])

Importing this module imports neither torch nor transformers; ``train_policy`` and
``export_policy`` need the ``train`` extra, and so do ``distill_policy`` and ``attach_onestep``
(the one-step student of an exported teacher, docs/policy.md "Samplers"). The package also holds the commands over this API
(``train_cli``, ``export_cli``, ``evaluate_cli``, ``diagnose_cli``): the top of the training stack.
"""

from __future__ import annotations

import dataclasses
import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from acousticdiffusion.dataset.config import SynthConfig
    from acousticdiffusion.policy.config import PolicyConfig
    from acousticdiffusion.policy.training.distill import DistillConfig, DistillResult
    from acousticdiffusion.policy.training.train import TrainConfig, TrainResult

log = logging.getLogger(__name__)

PathLike = str | os.PathLike[str]


def synthesize(out: PathLike, split: str = "train", windows: int | None = None, seed: int = 1,
               config: SynthConfig | PathLike | None = None, workers: int = 1, progress: bool = True) -> Path:
    """Make (or finish) a split of training windows in ``out`` and return that folder.

    ``split`` is ``train`` or ``val`` (the paper's fixed 414-window composition; ``windows`` takes its
    first windows); ``config`` a ``SynthConfig`` or a TOML path (default: the shipped synth.toml).
    Shards already made are kept, so an interrupted call resumes where it stopped.
    """
    from acousticdiffusion.dataset.config import SynthConfig, default_config_path
    from acousticdiffusion.dataset.shards import DatasetError, generate

    if config is None or not isinstance(config, SynthConfig):
        config = SynthConfig.from_toml(Path(config) if config is not None else default_config_path())
    result = generate(config, Path(out), split, seed, windows, (0, 1), workers, progress)
    if not result["complete"]:
        raise DatasetError(f"{out}: the {split} split is incomplete after synthesis ({result})")
    return Path(out)


def train_policy(data: PathLike, out: PathLike, val: PathLike | None = None, policy: PolicyConfig | None = None,
                 train: TrainConfig | None = None, resume: bool = True, progress: bool = True) -> TrainResult:
    """Train the diffusion policy on the split ``data``; checkpoints go to ``out/checkpoints``.

    ``val`` adds periodic sampling metrics; ``policy`` / ``train`` default to the built-in configs
    (``PolicyConfig.from_toml`` / ``TrainConfig.from_toml`` read the ``[policy]`` / ``[train]`` tables).
    With ``resume`` (the default) a run folder that holds checkpoints continues from the latest.
    """
    from acousticdiffusion.dataset.shards import load_dataset
    from acousticdiffusion.policy.config import PolicyConfig
    from acousticdiffusion.policy.data import policy_inputs
    from acousticdiffusion.policy.training.train import TrainConfig
    from acousticdiffusion.policy.training.train import train as train_loop
    from acousticdiffusion.policy.training.validate import sampling_validator

    pcfg = policy if policy is not None else PolicyConfig()
    tcfg = train if train is not None else TrainConfig()
    manifest, windows = load_dataset(data)
    validate, val_arrays = None, None
    if val is not None:
        _, vwin = load_dataset(val)
        val_arrays = policy_inputs(vwin, pcfg.occupancy)
        validate = sampling_validator(val_arrays, vwin["has_caller"], tcfg.val_windows)
    meta = {"recognizer_backend": manifest.get("recognizer_backend"), "layout_version": manifest.get("layout_version"),
            "train_data": {"windows": manifest.get("windows"), "seed": manifest.get("seed"),
                           "config_hash": manifest.get("config_hash")}}
    return train_loop(policy_inputs(windows, pcfg.occupancy), val_arrays, out, pcfg, tcfg, resume=resume, validate=validate,
                      extra_meta=meta, progress=progress)


@dataclasses.dataclass(frozen=True)
class ExportedPolicy:
    """An exported policy folder (usable wherever a path is: it is ``os.PathLike``), the training step
    it came from and the ONNX-vs-torch parity (max absolute difference per graph output)."""

    folder: Path
    step: int
    parity: dict[str, float]

    def __fspath__(self) -> str:
        return str(self.folder)

    def __str__(self) -> str:
        return str(self.folder)


def export_policy(run: PathLike, out: PathLike, weights: str = "ema") -> ExportedPolicy:
    """Export the latest checkpoint of training run ``run`` (or the checkpoint folder ``run``) to ONNX
    in ``out`` for the torch-free runtime. ``weights`` is ``ema`` or ``model``."""
    from acousticdiffusion.policy.training.export import export_onnx
    from acousticdiffusion.policy.training.train import latest_checkpoint, load_weights

    if weights not in ("ema", "model"):
        raise ValueError(f"weights = {weights!r}: must be 'ema' or 'model'")
    run = Path(run)
    ckpt = run if (run / "state.json").exists() else latest_checkpoint(run)
    if ckpt is None:
        raise FileNotFoundError(f"no checkpoint in {run}")
    net, _cfg, stats, state = load_weights(ckpt, weights)
    meta = {k: state.get(k) for k in ("recognizer_backend", "layout_version", "train_data")}
    meta.update({"step": state["step"], "weights": weights, "history": state.get("history", [])[-1:]})
    report = export_onnx(net, stats.to_dict(), out, meta)
    return ExportedPolicy(Path(out), int(state["step"]), report)


def distill_policy(teacher: PathLike, data: PathLike, out: PathLike, val: PathLike | None = None,
                   config: DistillConfig | None = None, resume: bool = True, progress: bool = True) -> DistillResult:
    """Distill the exported policy ``teacher`` (a folder or a shipped model name) into a one-step student
    on the split ``data``; the teacher's draws and the student's checkpoints go to ``out`` (resumable)."""
    from acousticdiffusion.dataset.shards import load_dataset
    from acousticdiffusion.policy.data import policy_inputs
    from acousticdiffusion.policy.training.distill import DistillConfig, distill, load_teacher
    from acousticdiffusion.resources import resolve_model

    folder = resolve_model(teacher, "teacher")
    _, cfg, _, tmeta = load_teacher(folder)
    manifest, windows = load_dataset(data)
    if manifest.get("recognizer_backend") != tmeta.get("recognizer_backend"):
        raise ValueError(f"{data}: made with recognizer_backend = {manifest.get('recognizer_backend')!r}, the teacher "
                         f"with {tmeta.get('recognizer_backend')!r}: its latents would mean something else")
    val_inputs = None
    if val is not None:
        _, vwin = load_dataset(val)
        val_inputs = policy_inputs(vwin, cfg.occupancy)
    meta = {"train_data": {"path": str(data), "windows": manifest.get("windows"), "seed": manifest.get("seed"),
                           "config_hash": manifest.get("config_hash")}}
    return distill(policy_inputs(windows, cfg.occupancy), val_inputs, folder, out, config or DistillConfig(),
                   resume=resume, progress=progress, extra_meta=meta)


def attach_onestep(run: PathLike, into: PathLike) -> dict[str, Any]:
    """Export the student of distillation run ``run`` into the teacher's folder ``into`` (``onestep.onnx``,
    listed in its ``policy.json``), so ``sampler = "onestep"`` can load it; returns its meta entry."""
    from acousticdiffusion.policy.training.distill import attach_student

    return attach_student(Path(run), Path(into))


def evaluate_policy(models: Sequence[PathLike], val: PathLike, seeds: Sequence[int] = (0, 1, 2),
                    threads: int = 2, sampler: str | None = None) -> dict[str, Any]:
    """The paper's offline Tables II and III for exported policies on the split ``val``.

    ``models`` are folders or shipped model names; ``sampler`` (``ddimN`` / ``onestep``) how they draw
    (default: each model's own DDIM); returns ``{"models": {name: {"table2", "table3",
    ...}}, "expert": {...}, ...}`` with mean and sample std over ``seeds``.
    """
    from acousticdiffusion.dataset.shards import load_dataset
    from acousticdiffusion.policy.evaluate import sample_split, table2, table3
    from acousticdiffusion.policy.onnx_runtime import OnnxPolicy
    from acousticdiffusion.resources import resolve_model

    if not seeds:
        raise ValueError("seeds: give at least one sampling seed")
    manifest, windows = load_dataset(val)
    results: dict[str, Any] = {"val": str(val), "windows": int(windows["bev"].shape[0]), "seeds": list(seeds),
                               "models": {}, "expert": {"table3": table3([windows["target"]], windows),
                                                        "table2": table2([windows["target"]], windows)}}
    for ref in models:
        folder = resolve_model(ref, "models")
        pol = OnnxPolicy(folder, threads=threads, expect={"layout_version": manifest["layout_version"]}, sampler=sampler)
        samples = []
        for seed in seeds:
            log.info("sampling %s (%s) with seed %d", folder, pol.sampler.name, seed)
            samples.append(sample_split(pol, pol.cfg, pol.stats, windows, seed, sampler=pol.sampler))
        results["models"][str(ref)] = {"prediction": pol.cfg.prediction, "step": pol.meta.get("step"),
                                       "sampler": pol.sampler.name,
                                       "table3": table3(samples, windows), "table2": table2(samples, windows)}
    return results

"""``acousticdiffusion eval``: regenerate the paper's tables II-V and the plots from this repository.

Offline (the ``val`` split, three sampling seeds, ONNX path): Table II (human-directed navigation),
III (epsilon vs x0, for every model given), IV (conditioning ablations of the first model). Closed
loop (``eval.closed_loop``): Table V for AcousticDiffusion, A* and RRT* on the same simulated trials.
Writes ``results.md``, ``results.json`` and ``img/eval_*.png`` under ``--out``; ``--quick`` is a small
run (48 windows, one seed, two 8 s trials) for the test suite. The val split is synthesized first when
its folder does not exist (``synth --split val --seed 2``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import time
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--model", action="append", default=None,
                        help="exported policy folder or shipped model name (repeatable; default every shipped "
                        "policy*, `policy` first)")
    parser.add_argument("--val", type=Path, default=Path("runs/data/val"), help="val split (made when missing)")
    parser.add_argument("--out", type=Path, default=Path("docs"), help="report folder (default docs)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--trials", type=int, default=40,
                        help="closed-loop trials per planner (default %(default)s: with 20, the paired difference of two "
                        "planners' final distance had a standard error of 0.16 m, more than the 0.1 m bars it decides)")
    parser.add_argument("--duration", type=float, default=30.0, help="seconds per closed-loop trial (default %(default)s)")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--blind", default="policy",
                        help="the paper-faithful blind model (one draw, no candidate selection, no grid) for Table V "
                        "(default %(default)s, the earlier runtime default)")
    parser.add_argument("--quick", action="store_true", help="48 windows, seed 0, 2 trials of 8 s (a smoke run)")


def _models(args: argparse.Namespace) -> list[Path]:
    from acousticdiffusion.resources import models_dir, resolve_model

    if args.model:
        return [resolve_model(str(m), "--model") for m in args.model]
    from acousticdiffusion.resources import shipped_config
    from acousticdiffusion.runtime.config import RuntimeConfig

    default = RuntimeConfig.from_toml(shipped_config("robot")).runtime.policy
    root = models_dir()
    found = sorted(p for p in root.glob("policy*") if (p / "policy.json").exists())
    return sorted(found, key=lambda p: p.name != default)  # the runtime's default first


QUICK_WINDOWS = 48


def _val_windows(args: argparse.Namespace) -> tuple[str, dict]:
    """(layout version, windows) of the val split; synthesized first when missing (quick: only its
    first shard, which a later full run keeps: shards are deterministic and resumable)."""
    from acousticdiffusion.dataset.config import SynthConfig, default_config_path
    from acousticdiffusion.dataset.shards import generate, load_dataset, make_plan, read_shard

    if (args.val / "manifest.json").exists():
        manifest, windows = load_dataset(args.val)
        return manifest["layout_version"], windows
    cfg = SynthConfig.from_toml(default_config_path())
    plan = make_plan(cfg, "val", 2, None)
    if args.quick:
        log.info("no val split at %s: synthesizing its first shard (seed 2)", args.val)
        generate(cfg, args.val, "val", 2, None, shard=(0, plan.shards), workers=1)
        windows, meta = read_shard(args.val / plan.shard_name(0))
        return meta["layout_version"], windows
    log.info("no val split at %s: synthesizing it (414 windows, seed 2)", args.val)
    generate(cfg, args.val, "val", 2, None, workers=2)
    manifest, windows = load_dataset(args.val)
    return manifest["layout_version"], windows


def closed_loop(model: Path, blind: Path, trials: int, duration_s: float, threads: int) -> tuple[dict[str, Any], Any, list]:
    """Table V: the runtime's default planner (``model`` with the shipped ``[candidates]``, sampler and the
    lidar grid), the same with the DDIM teacher when the default is the one-step student, the
    paper-faithful one (``blind``: one draw, DDIM, aligned) and A* / RRT*, on the same trials."""
    from acousticdiffusion.dataset.config import SynthConfig, default_config_path
    from acousticdiffusion.eval.baselines import GridBaseline
    from acousticdiffusion.eval.closed_loop import TrialConfig, run_trial, table5
    from acousticdiffusion.policy.onnx_runtime import OnnxPolicy
    from acousticdiffusion.resources import shipped_config
    from acousticdiffusion.runtime.candidates import CandidatePlanner
    from acousticdiffusion.runtime.config import RuntimeConfig
    from acousticdiffusion.runtime.planner import PolicyPlanner
    from acousticdiffusion.scenes.library import get_library
    from acousticdiffusion.closedloop.world import make_scene

    cfg = SynthConfig.from_toml(default_config_path())
    lib = get_library(cfg.library, "val")
    rc = RuntimeConfig.from_toml(shipped_config("robot"))
    ad_policy = OnnxPolicy(model, threads=threads, sampler=rc.runtime.sampler)
    teacher = ad_policy.with_sampler(None) if ad_policy.sampler.onestep else None
    paper = PolicyPlanner(OnnxPolicy(blind, threads=threads))
    results: dict[str, list] = {"acousticdiffusion": [], **({"ad_ddim": []} if teacher else {}), "ad_paper": [],
                                "astar": [], "rrtstar": []}
    scenes = []
    for i in range(trials):
        sc = make_scene(cfg, lib, 1000 + i, "female" if i % 2 == 0 else "male", i % 3 == 2)
        scenes.append(sc)
        obstacles = lambda sc=sc: sc.obstacles  # noqa: E731
        ad = CandidatePlanner(ad_policy, rc.candidates, robot_radius_m=rc.obstacles.robot_radius_m)  # fresh per trial
        planners = {"acousticdiffusion": ad, "ad_paper": paper, "astar": GridBaseline("astar", obstacles),
                    "rrtstar": GridBaseline("rrtstar", obstacles, seed=i)}
        if teacher is not None:  # the same candidate planner drawing with the DDIM teacher (issue 15)
            planners["ad_ddim"] = CandidatePlanner(teacher, rc.candidates, robot_radius_m=rc.obstacles.robot_radius_m)
        for name, pl in planners.items():
            results[name].append(run_trial(sc, lib, cfg, pl, TrialConfig(duration_s=duration_s, seed=i)))
        log.info("closed-loop trial %d/%d: %s", i + 1, trials,
                 ", ".join(f"{n} {results[n][-1].summary()['mean_error_deg']:.0f} deg" for n in results))
    return table5(results), results, scenes


def _shown(folder: Path) -> str:
    """A shipped model as ``models/NAME`` (the same on every machine), any other folder as given."""
    from acousticdiffusion.resources import models_dir

    try:
        return f"models/{folder.resolve().relative_to(models_dir().resolve())}"
    except ValueError:
        return str(folder)


def sampled_policies(models: list[Path], threads: int, layout: str) -> dict[str, Any]:
    """Every model with each of its samplers, by name: ``policy [onestep]`` for an attached one-step student,
    ``policy`` for its DDIM; the runtime's default (the first model with the shipped sampler) first."""
    from acousticdiffusion.policy.onnx_runtime import OnnxPolicy
    from acousticdiffusion.policy.sampler import ONESTEP
    from acousticdiffusion.resources import shipped_config
    from acousticdiffusion.runtime.config import RuntimeConfig

    default = RuntimeConfig.from_toml(shipped_config("robot")).runtime.sampler
    out: dict[str, Any] = {}
    for m in models:
        pol = OnnxPolicy(m, threads=threads, expect={"layout_version": layout})
        if ONESTEP in pol.samplers():
            fast = pol.with_sampler(ONESTEP)
            pair = [(f"{m.name} [{ONESTEP}]", fast), (m.name, pol)]
            out.update(pair if default == ONESTEP else pair[::-1])
        else:
            out[m.name] = pol
    return out


def ablated(policies: dict[str, Any]) -> list[str]:
    """Table IV's models: the runtime's default and, when it is a one-step student, its DDIM teacher."""
    first = next(iter(policies))
    pol = policies[first]
    teacher = next((n for n, p in policies.items() if n != first and p.folder == pol.folder), None)
    return [first] + ([teacher] if teacher is not None and pol.sampler.onestep else [])


KEPT_HEADINGS = ("\n### Issue ", "\n### Table VI")
"""Sections of results.md that eval does not write, kept from the first of them to the end: the issues'
measured bars (written by hand from the commands they name) and Table VI (``acousticdiffusion odas-loop``)."""


def kept_sections(path: Path) -> str:
    """The part of an existing results.md from the first heading eval does not write, or ""."""
    if not path.is_file():
        return ""
    text = path.read_text()
    cuts = [text.index(h) for h in KEPT_HEADINGS if h in text]
    return "\n" + text[min(cuts):].lstrip("\n") if cuts else ""


def run(args: argparse.Namespace) -> int:
    from acousticdiffusion import atomic
    from acousticdiffusion.eval import plots
    from acousticdiffusion.eval.offline import offline_tables, subset
    from acousticdiffusion.resources import models_dir, resolve_model
    from acousticdiffusion.eval.report import markdown
    from acousticdiffusion.policy.onnx_runtime import OnnxPolicy

    if args.quick:
        args = argparse.Namespace(**{**vars(args), "seeds": [0], "trials": 2, "duration": 8.0})
    models = _models(args)
    if not models:
        log.error("no exported policy found in %s; give --model", models_dir())
        return 2
    t0 = time.monotonic()
    layout, windows = _val_windows(args)
    val = args.val
    windows = subset(windows, QUICK_WINDOWS if args.quick else None)
    policies = sampled_policies(models, args.threads, layout)
    off = offline_tables(policies, windows, args.seeds, ablated(policies), progress=lambda s: log.info("offline: %s", s))
    blind = resolve_model(args.blind, "--blind")
    t5, trials, scenes = closed_loop(models[0], blind, args.trials, args.duration, args.threads)
    img = args.out / "img"
    figs = {"trajectories": plots.trajectories(img / "eval_trajectories.png", scenes, trials),
            "error": plots.error_over_time(img / "eval_error.png", trials, args.duration),
            "consistency": plots.consistency(img / "eval_consistency.png", trials)}
    results = {"command": "acousticdiffusion eval" + (" --quick" if args.quick else ""), "val": str(val),
               "models": {m.name: _shown(m) for m in models}, "blind": _shown(blind), "offline": off, "table5": t5,
               "closed_loop": {"trials": args.trials, "duration_s": args.duration,
                               "per_trial": {n: [dataclasses.replace(t, plans=[]).summary() for t in ts] for n, ts in trials.items()}},
               "figures": {k: str(v.relative_to(args.out)) for k, v in figs.items()}, "wall_s": time.monotonic() - t0}
    atomic.write_json(args.out / "results.json", results)
    atomic.write_text(args.out / "results.md", markdown(results, quick=args.quick) + kept_sections(args.out / "results.md"))
    print(json.dumps({"table5": {n: {k: round(v, 2) for k, v in r.items() if k in ("mean_error_deg", "final_distance_mean_m")}
                                 for n, r in t5.items()}, "out": str(args.out)}))
    return 0

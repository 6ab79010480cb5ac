"""``acousticdiffusion replay PATH``: the runtime loop offline, over an ODAS capture or a run log.

Capture folder (``ssl.json``, ``sst.json``, ``separated.raw``): recognizer, field and policy over the
whole capture as fast as possible; writes ``plans.jsonl``, ``replay.png`` and ``summary.json`` (with
the heading error against ``truth.json`` when there is one). Run log (``inputs.jsonl``, from
``acousticdiffusion run``): feeds the recorded inputs to a fresh core built from the run's config and
checks that every recorded path comes out again bit for bit. ``--foxglove`` / ``--mcap`` show or record
the replay (``runtime/viz``): with ``--foxglove`` it waits up to ``--foxglove-wait`` s for a client and
then plays at ``--speed`` times the recording's pace.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import logging
import time
from pathlib import Path

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("path", help="capture folder (or a scene name under the shared odas-captures), or a run-log folder")
    parser.add_argument("--config", type=Path, default=None, help="runtime TOML (captures; a run log uses its own)")
    parser.add_argument("--odometry", type=Path, default=None,
                        help="odometry JSON lines {t, x, y, yaw} on the capture's time base (default: standing still)")
    parser.add_argument("--out", type=Path, default=None, help="output folder (default runs/replay/<name>)")
    parser.add_argument("--after", type=float, default=3.0, help="score headings from this many seconds on (default 3)")
    parser.add_argument("--seeds", type=_seed_list, default=None,
                        help="captures: also replay with these sampling seeds (e.g. 0-3 or 0,5) and report the score of each")
    from acousticdiffusion.runtime.viz import options as viz

    viz.add_arguments(parser, "the output folder")
    parser.add_argument("--speed", type=float, default=None,
                        help="play at this multiple of the recording's pace (default: 1 with --foxglove, else as fast as possible)")
    parser.add_argument("--foxglove-wait", type=float, default=60.0,
                        help="with --foxglove: wait up to this many seconds for Foxglove to subscribe before playing (default 60)")


def _seed_list(text: str) -> list[int]:
    """'0-3' -> [0, 1, 2, 3]; '0,5' -> [0, 5]."""
    try:
        if "-" in text:
            lo, hi = (int(v) for v in text.split("-", 1))
            seeds = list(range(lo, hi + 1))
        else:
            seeds = [int(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--seeds {text!r}: expected a range like 0-3 or a list like 0,5") from None
    if not seeds or min(seeds) < 0:
        raise argparse.ArgumentTypeError(f"--seeds {text!r}: expected at least one seed >= 0")
    return seeds


def _config_of_run(folder: Path):  # type: ignore[no-untyped-def]
    from acousticdiffusion.runtime.config import RuntimeConfig
    from acousticdiffusion.tomlconfig import from_mapping

    meta = json.loads((folder / "meta.json").read_text())
    kinds = {f: getattr(RuntimeConfig(), f).__class__ for f in meta["config"]}
    return RuntimeConfig(**{k: from_mapping(kinds[k], _tuples(v), f"{folder}/meta.json [{k}]") for k, v in meta["config"].items()})


def _tuples(d: dict) -> dict:  # JSON turned the config's tuples into lists
    return {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}


def _pacer(cfg, speed: float | None):  # type: ignore[no-untyped-def]
    from acousticdiffusion.runtime.viz.pace import Pacer

    return Pacer(speed, cfg.odas.hop_size / cfg.odas.sample_rate) if speed is not None else None


def replay_run_log(folder: Path, out: Path, observer=None, speed: float | None = None) -> dict:  # type: ignore[no-untyped-def]
    """``observer`` (a ``TickObserver``) watches the replayed core; ``speed``: play at that multiple
    of the recording's pace (None: as fast as possible)."""
    from acousticdiffusion.runtime.build import build_core, load_stage
    from acousticdiffusion.runtime.replay import run_inputs
    from acousticdiffusion.runtime.runlog import read_inputs, read_plans

    cfg = _config_of_run(folder)
    stage = load_stage(cfg)
    core = build_core(cfg, stage, observer=observer)
    plans = run_inputs(core, read_inputs(folder), _pacer(cfg, speed))
    recorded = read_plans(folder)
    mismatch = None
    for i, (a, b) in enumerate(zip(plans, recorded)):
        if a.to_json()["path"] != b["path"] or a.hold != (b["type"] == "hold"):
            mismatch = i
            break
    same = mismatch is None and len(plans) == len(recorded)
    _write_plans(out, plans)
    if core.last_window is not None:
        atomic_npy(out / "last_bev.npy", core.last_window.arrays["bev"])
    return {"run_log": str(folder), "plans": len(plans), "recorded": len(recorded), "identical": same,
            "first_mismatch": mismatch}


def atomic_npy(path: Path, arr) -> None:  # type: ignore[no-untyped-def]
    import numpy as np

    from acousticdiffusion import atomic

    atomic.write_with(path, "wb", lambda fh: np.save(fh, arr))


def _write_plans(out: Path, plans) -> None:  # type: ignore[no-untyped-def]
    from acousticdiffusion import atomic

    atomic.write_text(out / "plans.jsonl", "".join(json.dumps(p.to_json()) + "\n" for p in plans))


def replay_capture(folder: Path, out: Path, config: Path | None, odometry: Path | None, after_s: float,
                   seeds: list[int] | None = None, observer=None, speed: float | None = None) -> dict:  # type: ignore[no-untyped-def]
    import dataclasses

    import numpy as np

    from acousticdiffusion.runtime.build import build_core, load_stage
    from acousticdiffusion.runtime.config import RuntimeConfig
    from acousticdiffusion.runtime.plots import plot_replay
    from acousticdiffusion.runtime.replay import (
        caller_truth,
        capture_inputs,
        capture_odometry,
        tick_errors,
        read_odometry,
        run_inputs,
    )

    cfg = RuntimeConfig.from_toml(config) if config else RuntimeConfig()
    stage = load_stage(cfg)
    odo = read_odometry(odometry) if odometry else capture_odometry(folder)
    truth = caller_truth(folder, cfg.odas, odo)
    if observer is not None and hasattr(observer, "truth") and observer.truth is None:
        observer.truth = truth  # the Foxglove view shows the capture's truth
    core = build_core(cfg, stage, observer=observer)
    t0 = time.perf_counter()
    inputs = list(capture_inputs(folder, cfg.odas, stage, odo))  # recognition included; kept for --seeds
    plans = run_inputs(core, inputs, _pacer(cfg, speed))
    wall = time.perf_counter() - t0
    summary: dict = {"capture": str(folder), "plans": len(plans), "wall_s": wall,
                     "odometry": str(odometry) if odometry else ("truth.json" if odo else "standing still")}
    if truth is not None:
        err = tick_errors(plans, truth, after_s)
        if err.size:
            summary.update({"scored_after_s": after_s, "scored_ticks": int(err.size),
                            "within_30deg": float(np.mean(err <= 30.0)), "median_error_deg": float(np.median(err)),
                            "mean_error_deg": float(np.mean(err))})
        if seeds:
            per_seed = []
            for seed in seeds:
                if seed == cfg.runtime.seed:
                    e = err  # the replay above
                else:
                    c = dataclasses.replace(cfg, runtime=dataclasses.replace(cfg.runtime, seed=seed))
                    e = tick_errors(run_inputs(build_core(c, stage), inputs), truth, after_s)
                per_seed.append({"seed": seed, "within_30deg": float(np.mean(e <= 30.0)) if e.size else None})
            scores = [s["within_30deg"] for s in per_seed if s["within_30deg"] is not None]
            summary["seeds"] = {"per_seed": per_seed, "within_30deg_mean": float(np.mean(scores)) if scores else None,
                                "within_30deg_min": float(np.min(scores)) if scores else None}
    _write_plans(out, plans)
    bev = core.last_window.arrays["bev"] if core.last_window is not None else None
    summary["plot"] = None
    if importlib.util.find_spec("matplotlib") is None:  # the robot's base install has no plotting
        log.warning("no replay.png: matplotlib is not installed (pip install 'acousticdiffusion[viz]')")
    else:
        summary["plot"] = str(plot_replay(plans, bev, truth, out / "replay.png", title=f"replay: {folder.name}"))
    return summary


def _viz_sink(args: argparse.Namespace, out: Path):  # type: ignore[no-untyped-def]
    """The Foxglove sink that ``--foxglove`` / ``--mcap`` ask for, recording and with its client (None: neither)."""
    from acousticdiffusion.runtime.viz import options as viz

    sink = viz.make_sink(args)
    if sink is None:
        return None
    try:
        mcap = viz.mcap_path(args, out)
        if mcap is not None:
            sink.record(mcap)
        if sink.server is not None and args.foxglove_wait > 0:
            log.info("waiting up to %.0f s for Foxglove to subscribe (ws://%s:%d)", args.foxglove_wait, args.foxglove_host,
                     sink.port)
            if not sink.wait_for_client(args.foxglove_wait):
                log.warning("no Foxglove client subscribed within %.0f s: replaying anyway", args.foxglove_wait)
    except BaseException:
        sink.close()
        raise
    return sink


def run(args: argparse.Namespace) -> int:
    from acousticdiffusion import atomic
    from acousticdiffusion.odas.captures import resolve_capture
    from acousticdiffusion.runtime.runlog import is_run_log

    p = Path(args.path)
    sink = None
    try:
        if is_run_log(p):
            if args.seeds:
                raise ValueError(f"--seeds applies to captures; {p} is a run log, which replays with its own seed")
            out = args.out or p / "replay"
        else:
            folder = resolve_capture(args.path)
            out = args.out or Path("runs/replay") / folder.name
        speed = args.speed if args.speed is not None else (1.0 if args.foxglove is not None else None)
        sink = _viz_sink(args, out)
        if is_run_log(p):
            summary = replay_run_log(p, out, sink, speed)
        else:
            summary = replay_capture(folder, out, args.config, args.odometry, args.after, args.seeds, sink, speed)
    except (FileNotFoundError, FileExistsError, ValueError) as exc:
        log.error("%s", exc)
        return 2
    finally:
        if sink is not None:
            sink.close()
    if sink is not None:
        summary["mcap"] = str(sink.mcap_path) if sink.mcap_path else None
    atomic.write_json(out / "summary.json", summary)
    print(json.dumps(summary, indent=1))
    return 0 if summary.get("identical", True) else 1


"""Synthesis throughput: training windows per second per core with the default config.

One process (one core) makes ``--windows`` train windows end to end (scene, motion, ODAS simulation
and serialization, parsing, tick assembly, field, window, expert) from a built source-audio library;
the library build (once per config, cached) is timed separately. The reference in the same run is the
window step alone (parse + assemble + field + window) on pre-simulated episodes.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

from acousticdiffusion.bench.timing import machine


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--windows", type=int, default=40, help="windows to time")
    parser.add_argument("--seed", type=int, default=0)


def run(args: argparse.Namespace) -> dict[str, Any]:
    from acousticdiffusion.dataset.config import SynthConfig, default_config_path
    from acousticdiffusion.dataset.episode import simulate_episode
    from acousticdiffusion.dataset.shards import make_window, scene_seed
    from acousticdiffusion.dataset.windows import batch_inputs
    from acousticdiffusion.scenes.library import get_library
    from acousticdiffusion.scenes.scene import sample_scene

    path = default_config_path()
    cfg = SynthConfig.from_toml(path) if path.is_file() else SynthConfig()
    t0 = time.perf_counter()
    lib = get_library(cfg.library, "train")
    lib_s = time.perf_counter() - t0
    make_window(cfg, lib, args.seed, "train", 0, None)  # warm-up
    c0, t0 = time.process_time(), time.perf_counter()
    for i in range(args.windows):
        make_window(cfg, lib, args.seed, "train", i, None)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    counts = {c: lib.count(c) for c in lib.audio}
    eps = [simulate_episode(sample_scene(cfg.scene, counts, scene_seed(args.seed, "train", i), i), lib, cfg.sim, cfg.expert, cfg.odas)
           for i in range(min(args.windows, 20))]
    t1 = time.perf_counter()
    for ep in eps:
        batch_inputs(ep, cfg.windows, cfg.odas, lib.speech_threshold, lib.beta)
    win_only = (time.perf_counter() - t1) / len(eps)
    return {
        "target": "synth",
        "machine": machine(),
        "cores": os.cpu_count(),
        "windows": args.windows,
        "windows_per_s_per_core": round(args.windows / wall, 3),
        "windows_per_cpu_s": round(args.windows / cpu, 3),  # the same, free of other processes' load
        "ms_per_window": round(1e3 * wall / args.windows, 2),
        "cpu_ms_per_window": round(1e3 * cpu / args.windows, 2),
        "window_step_ms": round(1e3 * win_only, 2),
        "simulation_ms": round(1e3 * wall / args.windows - 1e3 * win_only, 2),
        "library_load_or_build_s": round(lib_s, 2),
    }

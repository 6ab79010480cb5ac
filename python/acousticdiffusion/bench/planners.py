"""A* and RRT* on seeded 10 m x 10 m costmaps: latency, success and length vs the 8-connected optimum.

Maps come from ``_core.planner_scenario`` (0.10 m cells, about 18 % of cells in random lethal
rectangles, start and goal 9 m apart and connected), the same generator the Rust tests and
``cargo bench -p planners`` use. Per map: A* (Euclidean heuristic, the default, and octile) timed
``--astar-reps`` times; one RRT* run seeded with the map index; the ratio is RRT* cost / A* cost
(equal to length on these binary maps; a continuous path can be shorter than the 8-connected
optimum, so ratios below 1 are real). ``*_ms`` are wall times of the Python call, ``*_core_*`` the
time inside the Rust planner, ``*_cpu_*`` this thread's CPU time (less sensitive to a loaded
machine). The reference is a pure-Python heapq Dijkstra of the same model on a few maps.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any

import numpy as np

from acousticdiffusion.bench.timing import machine, summary_ms, time_calls

GOALS = {"astar_mean_ms": 0.15, "rrt_mean_ms": 5.0, "rrt_success_rate": 0.98, "rrt_length_ratio": 1.05}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--maps", type=int, default=200, help="seeded maps (default 200)")
    parser.add_argument("--first-seed", type=int, default=0, help="seed of the first map")
    parser.add_argument("--astar-reps", type=int, default=5, help="timed A* runs per map")
    parser.add_argument("--rrt-iterations", type=int, default=1000, help="RRT* iteration budget")
    parser.add_argument("--rrt-step", type=float, default=1.5, help="RRT* step size, metres")
    parser.add_argument("--rrt-shortcuts", type=int, default=100, help="random shortcut attempts (0: greedy only, -1: none)")
    parser.add_argument("--rrt-time-budget", type=float, default=None, help="optional RRT* time budget, seconds")
    parser.add_argument("--reference-maps", type=int, default=3, help="maps timed with the Python Dijkstra")


def _cpu_calls(fn: Any, n: int) -> np.ndarray:
    out = np.empty(n)
    for i in range(n):
        t0 = time.thread_time_ns()
        fn(i)
        out[i] = (time.thread_time_ns() - t0) * 1e-9
    return out


def run(args: argparse.Namespace) -> dict[str, Any]:
    from acousticdiffusion import _core
    from acousticdiffusion.reference.grid_dijkstra import cell_of, dijkstra_cost

    load_before = os.getloadavg()[0]
    scen = [_core.planner_scenario(args.first_seed + i) for i in range(args.maps)]
    n = len(scen)
    out: dict[str, Any] = {"maps": n, "grid": "100x100", "resolution_m": 0.1, "size_m": 10.0,
                           "lethal_fraction_mean": round(float(np.mean([(m == 255).mean() for m, _, _ in scen])), 4),
                           "start_goal_distance_m": round(float(np.mean([np.hypot(g[0] - s[0], g[1] - s[1])
                                                                          for _, s, g in scen])), 3)}

    optimum: list[float] = []
    for name, heuristic in (("astar", "euclidean"), ("astar_octile", "octile")):
        planner = _core.AStarPlanner(heuristic=heuristic)
        plans: list[Any] = [None] * n

        def call(i: int, planner: Any = planner, plans: list[Any] = plans) -> None:
            m, s, g = scen[i % n]
            plans[i % n] = planner.plan(m, s, g)

        wall = time_calls(call, n * args.astar_reps, warmup=min(n, 20))
        cpu = _cpu_calls(call, n * args.astar_reps)
        core = np.array([p.elapsed_s for p in plans])
        out.update(summary_ms(wall, f"{name}_"))
        out.update(summary_ms(core, f"{name}_core_"))
        out[f"{name}_cpu_mean_ms"] = round(float(cpu.mean() * 1e3), 4)
        out[f"{name}_cpu_p95_ms"] = round(float(np.percentile(cpu, 95) * 1e3), 4)
        out[f"{name}_expanded_mean"] = round(float(np.mean([p.iterations for p in plans])), 1)
        out[f"{name}_success_rate"] = float(np.mean([p.found for p in plans]))
        costs = [p.cost for p in plans]
        if optimum:
            out["astar_heuristics_agree"] = bool(np.allclose(costs, optimum, rtol=1e-12, atol=1e-9))
        else:
            optimum = costs

    shortcuts = None if args.rrt_shortcuts < 0 else args.rrt_shortcuts
    rrt = _core.RrtStarPlanner(max_iterations=args.rrt_iterations, step_size=args.rrt_step,
                               shortcut_iterations=shortcuts, max_time_s=args.rrt_time_budget)
    rplans: list[Any] = [None] * n

    def rcall(i: int) -> None:
        m, s, g = scen[i]
        rplans[i] = rrt.plan(m, s, g, seed=args.first_seed + i)

    rcall(0)  # warm-up
    rwall = time_calls(rcall, n, warmup=0)
    rcore = np.array([p.elapsed_s for p in rplans])
    rcpu = _cpu_calls(rcall, n)  # same seeds, so the same plans
    out.update(summary_ms(rwall, "rrt_"))
    out.update(summary_ms(rcore, "rrt_core_"))
    out["rrt_cpu_mean_ms"] = round(float(rcpu.mean() * 1e3), 4)
    out["rrt_cpu_p95_ms"] = round(float(np.percentile(rcpu, 95) * 1e3), 4)
    found = np.array([p.found for p in rplans])
    ratio = np.array([p.cost / o for p, o in zip(rplans, optimum) if p.found])
    raw = np.array([p.raw_cost / o for p, o in zip(rplans, optimum) if p.found])
    out["rrt_success_rate"] = float(found.mean())
    if len(ratio):
        out["rrt_length_ratio_mean"] = round(float(ratio.mean()), 4)
        out["rrt_length_ratio_p50"] = round(float(np.median(ratio)), 4)
        out["rrt_length_ratio_p95"] = round(float(np.percentile(ratio, 95)), 4)
        out["rrt_length_ratio_max"] = round(float(ratio.max()), 4)
        out["rrt_raw_length_ratio_mean"] = round(float(raw.mean()), 4)
    out["rrt_success_within_1_05"] = round(float(np.sum(ratio <= GOALS["rrt_length_ratio"]) / n), 4)
    out["rrt_iterations_mean"] = round(float(np.mean([p.iterations for p in rplans])), 1)
    out["rrt_tree_nodes_mean"] = round(float(np.mean([p.nodes for p in rplans])), 1)
    out["rrt_config"] = {**rrt.config, "seed": f"map seed ({args.first_seed} + map index)"}

    k = min(args.reference_maps, n)
    if k > 0:
        ref_costs: list[float | None] = []

        def ref(i: int) -> None:
            m, s, g = scen[i]
            ref_costs.append(dijkstra_cost(m, cell_of(s), cell_of(g)))

        ref_s = time_calls(ref, k, warmup=0)
        out["reference_python_dijkstra_mean_ms"] = round(float(ref_s.mean() * 1e3), 2)
        out["reference_cost_max_abs_diff"] = float(max(abs((c if c is not None else np.inf) - o)
                                                       for c, o in zip(ref_costs, optimum[:k])))

    out["goals"] = {
        "astar_mean_ms<=0.15": out["astar_mean_ms"] <= GOALS["astar_mean_ms"],
        "rrt_mean_ms<=5": out["rrt_mean_ms"] <= GOALS["rrt_mean_ms"],
        "rrt_success>=0.98_within_1.05": out["rrt_success_within_1_05"] >= GOALS["rrt_success_rate"],
    }
    out["cpu"] = machine()
    out["threads"] = 1
    out["load_average_before_after"] = [round(load_before, 2), round(os.getloadavg()[0], 2)]
    return out

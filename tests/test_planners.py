"""Planner bindings: A* optimal against a heapq Dijkstra, RRT* valid and seeded, errors, bench."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from acousticdiffusion import _core
from acousticdiffusion.reference.grid_dijkstra import cell_of, dijkstra_cost


def random_map(rng: np.random.Generator, rows: int, cols: int, p_lethal: float) -> np.ndarray:
    m = rng.integers(0, 255, size=(rows, cols), dtype=np.uint8) if rng.random() < 0.5 else np.zeros((rows, cols), np.uint8)
    m[rng.random((rows, cols)) < p_lethal] = 255
    return m


def free_point(rng: np.random.Generator, m: np.ndarray, res: float, origin: tuple[float, float]) -> tuple[float, float]:
    free = np.argwhere(m != 255)
    r, c = free[rng.integers(len(free))]
    # anywhere inside the cell, not only its centre
    return origin[0] + (c + rng.random()) * res, origin[1] + (r + rng.random()) * res


def assert_collision_free(m: np.ndarray, pts: np.ndarray, res: float = 0.1, origin=(0.0, 0.0)) -> None:
    for a, b in zip(pts[:-1], pts[1:]):
        n = max(2, int(math.ceil(np.hypot(*(b - a)) / (res / 20))) + 1)
        t = np.linspace(0.0, 1.0, n)[:, None]
        q = a + (b - a) * t
        cols = np.floor((q[:, 0] - origin[0]) / res).astype(int)
        rows = np.floor((q[:, 1] - origin[1]) / res).astype(int)
        assert (rows >= 0).all() and (cols >= 0).all() and (rows < m.shape[0]).all() and (cols < m.shape[1]).all()
        assert (m[rows, cols] != 255).all(), f"segment {a} -> {b} crosses a lethal cell"


def test_astar_cost_equals_python_dijkstra_on_random_maps() -> None:
    rng = np.random.default_rng(7)
    reachable = unreachable = 0
    for _ in range(60):
        rows, cols = rng.integers(1, 26, size=2)
        m = random_map(rng, rows, cols, rng.uniform(0.0, 0.45))
        if (m != 255).sum() < 2:
            continue
        res, origin = float(rng.choice([0.05, 0.1, 0.25])), (float(rng.uniform(-3, 3)), float(rng.uniform(-3, 3)))
        s, g = free_point(rng, m, res, origin), free_point(rng, m, res, origin)
        for heuristic in ("euclidean", "octile"):
            plan = _core.AStarPlanner(resolution=res, origin=origin, heuristic=heuristic).plan(m, s, g)
            want = dijkstra_cost(m, cell_of(s, res, origin), cell_of(g, res, origin), res)
            assert plan.found == (want is not None)
            if want is None:
                assert plan.points.shape == (0, 2) and math.isinf(plan.cost)
                continue
            assert plan.cost == pytest.approx(want, rel=1e-9, abs=1e-12)
            cells = np.array([cell_of(tuple(p), res, origin) for p in plan.points])
            assert tuple(cells[0]) == cell_of(s, res, origin) and tuple(cells[-1]) == cell_of(g, res, origin)
            steps = np.abs(np.diff(cells, axis=0))
            assert (steps.max(axis=1, initial=1) == 1).all(), "not 8-connected"
            assert (m[cells[:, 0], cells[:, 1]] != 255).all()
        if want is None:
            unreachable += 1
        else:
            reachable += 1
    assert reachable > 15 and unreachable > 5, (reachable, unreachable)


def test_scenario_is_seeded_and_matches_the_setup() -> None:
    m, s, g = _core.planner_scenario(5)
    m2, s2, g2 = _core.planner_scenario(5)
    assert m.shape == (100, 100) and m.dtype == np.uint8
    assert np.array_equal(m, m2) and s == s2 and g == g2
    assert not np.array_equal(m, _core.planner_scenario(6)[0])
    assert 0.17 < (m == 255).mean() < 0.2
    assert math.hypot(g[0] - s[0], g[1] - s[1]) == pytest.approx(9.0, abs=0.08)
    assert _core.AStarPlanner().plan(m, s, g).found


def test_rrt_star_paths_are_valid_seeded_and_improve() -> None:
    astar = _core.AStarPlanner(heuristic="octile")
    for seed in range(6):
        m, s, g = _core.planner_scenario(seed)
        rrt = _core.RrtStarPlanner(seed=seed)
        p = rrt.plan(m, s, g)
        assert p.found and p.iterations == 1000
        assert tuple(p.points[0]) == s and tuple(p.points[-1]) == g
        assert_collision_free(m, p.points)
        assert p.cost <= p.raw_cost + 1e-9
        assert p.length == pytest.approx(np.hypot(*np.diff(p.points, axis=0).T).sum())
        assert 0.9 < p.cost / astar.plan(m, s, g).cost < 1.1
        again = rrt.plan(m, s, g)
        assert np.array_equal(p.points, again.points) and p.cost == again.cost
        other = rrt.plan(m, s, g, seed=seed + 100)
        assert not np.array_equal(p.points, other.points)
        assert rrt.config["seed"] == seed  # the per-call seed does not stick
    # the tree cost never increases with the budget (same seed extends the same tree)
    m, s, g = _core.planner_scenario(11)
    costs = [_core.RrtStarPlanner(max_iterations=n, step_size=0.5, shortcut_iterations=None, seed=2).plan(m, s, g).raw_cost
             for n in (150, 300, 600, 1200, 2400)]
    assert all(b <= a for a, b in zip(costs, costs[1:])), costs
    assert costs[-1] < costs[1]


def test_non_contiguous_and_weighted_inputs() -> None:
    m, s, g = _core.planner_scenario(2)
    flipped = np.ascontiguousarray(m[::-1])[::-1]  # same values, negative strides
    assert not flipped.flags.c_contiguous
    a = _core.AStarPlanner()
    assert a.plan(flipped, s, g).cost == a.plan(m, s, g).cost
    # a cost-254 band (multiplier ~3) across the straight line is crossed only where it pays
    w = np.zeros((40, 60), np.uint8)
    w[:12, 28:32] = 254  # the detour over its end (y = 1.2 m) is 4.26 m, crossing it 4.81 m
    p = _core.RrtStarPlanner(step_size=0.5, max_iterations=2000).plan(w, (1.0, 0.5), (5.0, 0.5))
    straight = _core.costmap_segment_cost(w, (1.0, 0.5), (5.0, 0.5))
    assert straight == pytest.approx(4.0 + 0.4 * 2 * 254 / 252)
    assert p.found and p.cost < 4.4 < straight
    assert _core.costmap_segment_cost(m, s, g) is None or (m == 255).sum() == 0


def test_errors_name_the_bad_value() -> None:
    assert issubclass(_core.PlannerError, ValueError)
    m = np.zeros((10, 10), np.uint8)
    m[5, 5] = 255
    a = _core.AStarPlanner()
    cases = [
        (lambda: a.plan(m, (0.55, 0.55), (0.05, 0.05)), r"start = \(0.55, 0.55\) lies on a lethal cell \(row 5, col 5"),
        (lambda: a.plan(m, (0.05, 0.05), (1.5, 0.5)), r"goal = \(1.5, 0.5\) is outside the costmap \[0, 1\) x \[0, 1\)"),
        (lambda: a.plan(m, (float("nan"), 0.5), (0.05, 0.05)), r"start = \(NaN, 0.5\) is not finite"),
        (lambda: a.plan(m.astype(np.float32), (0.05, 0.05), (0.15, 0.15)), r"uint8 .* dtype float32"),
        (lambda: a.plan(np.zeros((2, 2, 2), np.uint8), (0.05, 0.05), (0.15, 0.15)), r"2-D uint8 .* shape \(2, 2, 2\)"),
        (lambda: a.plan(np.zeros((0, 4), np.uint8), (0.05, 0.05), (0.15, 0.15)), r"costmap is empty \(0 rows x 4 cols\)"),
        (lambda: _core.AStarPlanner(heuristic="manhattan"), r"heuristic = \"manhattan\""),
        (lambda: _core.AStarPlanner(resolution=0.0), r"resolution = 0 is invalid"),
        (lambda: _core.RrtStarPlanner(step_size=-1.0), r"step_size = -1 is invalid"),
        (lambda: _core.RrtStarPlanner(goal_bias=2.0), r"goal_bias = 2 is invalid"),
        (lambda: _core.RrtStarPlanner(shortcut_iterations=-5), r"shortcut_iterations = -5"),
        (lambda: _core.RrtStarPlanner().plan(m, (0.05, 0.05), (0.55, 0.52)), r"goal = \(0.55, 0.52\) lies on a lethal cell"),
        (lambda: _core.planner_scenario(0, obstacle_fraction=0.95), r"obstacle_fraction = 0.95 is invalid"),
    ]
    for call, pattern in cases:
        with pytest.raises(_core.PlannerError, match=pattern):
            call()


def test_unreachable_goal_is_a_clear_no_path() -> None:
    m = np.zeros((20, 20), np.uint8)
    m[:, 10] = 255
    p = _core.AStarPlanner().plan(m, (0.15, 0.15), (1.85, 1.85))
    assert not p.found and p.points.shape == (0, 2) and math.isinf(p.cost)
    assert "found=False" in repr(p)
    r = _core.RrtStarPlanner(max_iterations=200).plan(m, (0.15, 0.15), (1.85, 1.85))
    assert not r.found and r.iterations == 200


def test_bench_planners_prints_the_keys() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "acousticdiffusion.cli", "bench", "planners", "--json", "--maps", "3", "--astar-reps", "1",
         "--rrt-iterations", "200", "--reference-maps", "1"],
        capture_output=True, text=True, check=True, timeout=120,
    )
    out = json.loads(proc.stdout)
    for key in ("astar_mean_ms", "astar_p95_ms", "astar_octile_mean_ms", "rrt_mean_ms", "rrt_p95_ms", "rrt_success_rate",
                "rrt_length_ratio_mean", "rrt_success_within_1_05", "reference_cost_max_abs_diff", "goals", "cpu"):
        assert key in out, key
    assert out["maps"] == 3 and out["astar_success_rate"] == 1.0 and out["astar_heuristics_agree"]
    assert out["reference_cost_max_abs_diff"] < 1e-9
    assert out["rrt_iterations_mean"] == 200


def test_planning_from_threads_matches_sequential() -> None:
    """The GIL is released around plan(); one planner per thread gives the sequential answers."""
    from concurrent.futures import ThreadPoolExecutor

    maps = [_core.planner_scenario(i) for i in range(8)]

    def work(i: int) -> tuple[float, float]:
        m, s, g = maps[i]
        return _core.AStarPlanner().plan(m, s, g).cost, _core.RrtStarPlanner(max_iterations=300, seed=i).plan(m, s, g).cost

    sequential = [work(i) for i in range(8)]
    with ThreadPoolExecutor(max_workers=2) as pool:
        assert list(pool.map(work, range(8))) == sequential

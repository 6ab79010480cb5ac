//! A* against an independent Dijkstra (the `pathfinding` crate, integer-scaled costs) over the
//! same 8-connected grid and cost model, plus path invariants.
mod common;

use common::{random_free_point, random_map};
use pathfinding::prelude::dijkstra;
use planners::{
    cost_multiplier, random_scenario, Costmap, GridAStar, Heuristic, ScenarioConfig, LETHAL,
};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const SCALE: f64 = 1e9;

/// Oracle cost in cells (None when unreachable), written from the cost model's definition.
fn oracle(map: &Costmap, s: (usize, usize), g: (usize, usize)) -> Option<f64> {
    let (rows, cols) = (map.rows() as i64, map.cols() as i64);
    let passable = |r: i64, c: i64| {
        r >= 0 && c >= 0 && r < rows && c < cols && map.cost(r as usize, c as usize) != LETHAL
    };
    let succ = |&(r, c): &(i64, i64)| {
        let mut out = Vec::new();
        for dr in -1i64..=1 {
            for dc in -1i64..=1 {
                if (dr, dc) == (0, 0) || !passable(r + dr, c + dc) {
                    continue;
                }
                if dr != 0 && dc != 0 && !(passable(r + dr, c) && passable(r, c + dc)) {
                    continue; // no corner cutting
                }
                let len = if dr != 0 && dc != 0 {
                    std::f64::consts::SQRT_2
                } else {
                    1.0
                };
                let m = cost_multiplier(map.cost((r + dr) as usize, (c + dc) as usize));
                out.push(((r + dr, c + dc), (len * m * SCALE).round() as u64));
            }
        }
        out
    };
    let (_, cost) = dijkstra(&(s.0 as i64, s.1 as i64), succ, |&p| {
        p == (g.0 as i64, g.1 as i64)
    })?;
    Some(cost as f64 / SCALE)
}

/// Check the A* plan against the oracle and the path invariants; returns whether a path exists.
fn check(
    map: &Costmap,
    start: [f64; 2],
    goal: [f64; 2],
    astar: &mut GridAStar,
) -> Result<bool, TestCaseError> {
    let s = map.cell_of(start).unwrap();
    let g = map.cell_of(goal).unwrap();
    let plan = astar.plan(map, start, goal).unwrap();
    let want = oracle(map, s, g);
    prop_assert_eq!(plan.found, want.is_some());
    let Some(want) = want else {
        prop_assert!(plan.points.is_empty() && plan.cost.is_infinite());
        return Ok(false);
    };
    let res = map.resolution();
    let steps = plan.points.len() as f64;
    prop_assert!(
        (plan.cost / res - want).abs() <= 1e-9 * steps.max(1.0) + 1e-9,
        "A* {} vs oracle {}",
        plan.cost / res,
        want
    );
    // path: starts/ends in the start/goal cells, 8-connected, no lethal, no corner cutting, cost adds up
    let cells: Vec<(usize, usize)> = plan
        .points
        .iter()
        .map(|&p| map.cell_of(p).unwrap())
        .collect();
    prop_assert_eq!(cells[0], s);
    prop_assert_eq!(*cells.last().unwrap(), g);
    prop_assert_eq!(plan.points[0], map.cell_center(s.0, s.1));
    let mut cost = 0.0;
    for w in cells.windows(2) {
        let (dr, dc) = (w[1].0 as i64 - w[0].0 as i64, w[1].1 as i64 - w[0].1 as i64);
        prop_assert!(
            dr.abs() <= 1 && dc.abs() <= 1 && (dr, dc) != (0, 0),
            "not 8-connected: {:?}",
            w
        );
        prop_assert!(map.cost(w[1].0, w[1].1) != LETHAL);
        if dr != 0 && dc != 0 {
            prop_assert!(
                map.cost(w[1].0, w[0].1) != LETHAL && map.cost(w[0].0, w[1].1) != LETHAL,
                "corner cut at {:?}",
                w
            );
        }
        let len = if dr != 0 && dc != 0 {
            std::f64::consts::SQRT_2
        } else {
            1.0
        };
        cost += len * cost_multiplier(map.cost(w[1].0, w[1].1));
    }
    prop_assert!(
        (cost * res - plan.cost).abs() < 1e-9,
        "path cost {} vs reported {}",
        cost * res,
        plan.cost
    );
    prop_assert!(map.cost(s.0, s.1) != LETHAL);
    prop_assert!(common::polyline_avoids_lethal(map, &plan.points));
    Ok(true)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn astar_cost_equals_dijkstra_oracle(seed in any::<u64>(), rows in 1usize..32, cols in 1usize..32,
                                         p_lethal in 0.0f64..0.45, octile in any::<bool>()) {
        let map = random_map(seed, rows, cols, p_lethal);
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xA5A5);
        let (Some(start), Some(goal)) = (random_free_point(&map, &mut rng), random_free_point(&map, &mut rng)) else {
            return Ok(());
        };
        let mut astar = GridAStar::new(if octile { Heuristic::Octile } else { Heuristic::Euclidean });
        check(&map, start, goal, &mut astar)?;
    }
}

#[test]
fn oracle_on_benchmark_scenarios_with_both_heuristics() {
    let mut eu = GridAStar::new(Heuristic::Euclidean);
    let mut oc = GridAStar::new(Heuristic::Octile);
    for seed in 0..25 {
        let s = random_scenario(seed, &ScenarioConfig::default()).unwrap();
        assert!(check(&s.costmap, s.start, s.goal, &mut eu).unwrap());
        assert!(check(&s.costmap, s.start, s.goal, &mut oc).unwrap());
        let (a, b) = (
            eu.plan(&s.costmap, s.start, s.goal).unwrap(),
            oc.plan(&s.costmap, s.start, s.goal).unwrap(),
        );
        assert!((a.cost - b.cost).abs() < 1e-9);
        assert!(
            b.iterations <= a.iterations,
            "octile expands no more than euclidean"
        );
    }
}

#[test]
fn many_unreachable_and_reachable_cases_are_exercised() {
    // guard against a vacuous property test: the generator yields both outcomes often
    let (mut yes, mut no) = (0, 0);
    let mut astar = GridAStar::new(Heuristic::Euclidean);
    for seed in 0..200u64 {
        let map = random_map(seed, 20, 20, 0.42);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (Some(a), Some(b)) = (
            random_free_point(&map, &mut rng),
            random_free_point(&map, &mut rng),
        ) else {
            continue;
        };
        if check(&map, a, b, &mut astar).unwrap() {
            yes += 1
        } else {
            no += 1
        }
    }
    assert!(yes > 20 && no > 20, "reachable {yes}, unreachable {no}");
}

#[test]
fn input_errors_name_the_value() {
    let mut cells = vec![0u8; 100];
    cells[55] = LETHAL;
    let map = Costmap::new(10, 10, 0.1, [0.0, 0.0], cells).unwrap();
    let mut a = GridAStar::new(Heuristic::Euclidean);
    let e = a
        .plan(&map, [0.55, 0.55], [0.05, 0.05])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("start = (0.55, 0.55) lies on a lethal cell (row 5, col 5"),
        "{e}"
    );
    let e = a
        .plan(&map, [0.05, 0.05], [1.0, 0.5])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("goal = (1, 0.5) is outside the costmap [0, 1) x [0, 1)"),
        "{e}"
    );
    let e = a
        .plan(&map, [0.05, f64::INFINITY], [0.5, 0.5])
        .unwrap_err()
        .to_string();
    assert!(e.contains("start = (0.05, inf) is not finite"), "{e}");
}

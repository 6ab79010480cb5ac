//! RRT*: collision-free, exact endpoints, consistent costs, improving with iterations,
//! deterministic per seed, budgets and region honoured.
mod common;

use common::polyline_avoids_lethal;
use planners::{
    random_scenario, Costmap, GridAStar, Heuristic, Plan, RrtStar, RrtStarConfig, ScenarioConfig,
    LETHAL,
};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn plan(map: &Costmap, start: [f64; 2], goal: [f64; 2], cfg: RrtStarConfig) -> Plan {
    RrtStar::new(cfg).unwrap().plan(map, start, goal).unwrap()
}

fn check_valid(
    map: &Costmap,
    start: [f64; 2],
    goal: [f64; 2],
    p: &Plan,
) -> Result<(), TestCaseError> {
    prop_assert!(p.found);
    prop_assert_eq!(p.points[0], start);
    prop_assert_eq!(*p.points.last().unwrap(), goal);
    prop_assert!(
        polyline_avoids_lethal(map, &p.points),
        "path crosses a lethal cell"
    );
    let c = map.polyline_cost(&p.points).unwrap();
    prop_assert!(
        (c - p.cost).abs() < 1e-9,
        "cost {} vs recomputed {}",
        p.cost,
        c
    );
    prop_assert!(
        p.cost <= p.raw_cost + 1e-9,
        "shortcutting made it worse: {} > {}",
        p.cost,
        p.raw_cost
    );
    prop_assert!((planners::polyline_length(&p.points) - p.length).abs() < 1e-9);
    Ok(())
}

/// Random rectangles (lethal) and a band of weighted cells on a small map.
fn rect_map(seed: u64, n: usize) -> Costmap {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut cells = vec![0u8; n * n];
    for _ in 0..rng.random_range(0..12) {
        let (w, h) = (rng.random_range(1..n / 2), rng.random_range(1..n / 2));
        let (r0, c0) = (rng.random_range(0..n - h), rng.random_range(0..n - w));
        let v = if rng.random_bool(0.7) {
            LETHAL
        } else {
            rng.random_range(1..=254)
        };
        for r in r0..r0 + h {
            for c in c0..c0 + w {
                cells[r * n + c] = v;
            }
        }
    }
    Costmap::new(n, n, 0.1, [1.0, -2.0], cells).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn paths_are_collision_free_with_exact_endpoints(map_seed in any::<u64>(), seed in any::<u64>(), n in 10usize..40,
                                                     step in 0.15f64..1.5, shortcut in any::<bool>()) {
        let map = rect_map(map_seed, n);
        let mut rng = ChaCha8Rng::seed_from_u64(map_seed ^ 7);
        let [x0, x1, y0, y1] = map.bounds();
        let mut pick = || loop {
            let p = [rng.random_range(x0..x1), rng.random_range(y0..y1)];
            if let Some((r, c)) = map.cell_of(p) { if map.cost(r, c) != LETHAL { return p; } }
        };
        let (start, goal) = (pick(), pick());
        let p = plan(&map, start, goal, RrtStarConfig { step_size: step, max_iterations: 400, seed,
            shortcut_iterations: shortcut.then_some(50), ..Default::default() });
        if p.found {
            check_valid(&map, start, goal, &p)?;
        } else {
            prop_assert!(p.points.is_empty() && p.cost.is_infinite());
        }
    }
}

#[test]
fn benchmark_scenarios_are_solved_validly() {
    let mut astar = GridAStar::new(Heuristic::Octile);
    for seed in 0..20 {
        let s = random_scenario(seed, &ScenarioConfig::default()).unwrap();
        let p = plan(
            &s.costmap,
            s.start,
            s.goal,
            RrtStarConfig {
                seed,
                ..Default::default()
            },
        );
        check_valid(&s.costmap, s.start, s.goal, &p).unwrap();
        // a continuous path is never worse than ~8% below the 8-connected optimum and should be near it
        let opt = astar.plan(&s.costmap, s.start, s.goal).unwrap().cost;
        assert!(
            p.cost / opt > 0.9 && p.cost / opt < 1.15,
            "seed {seed}: ratio {}",
            p.cost / opt
        );
    }
}

#[test]
fn raw_cost_never_increases_with_iterations_and_improves_on_average() {
    let budgets = [100, 200, 400, 800, 1600, 3200];
    let mut sums = vec![0.0; budgets.len()];
    for seed in 0..12 {
        let s = random_scenario(100 + seed, &ScenarioConfig::default()).unwrap();
        let mut prev = f64::INFINITY;
        for (i, &b) in budgets.iter().enumerate() {
            let p = plan(
                &s.costmap,
                s.start,
                s.goal,
                RrtStarConfig {
                    seed,
                    max_iterations: b,
                    step_size: 0.5,
                    shortcut_iterations: None,
                    ..Default::default()
                },
            );
            assert!(
                p.raw_cost <= prev + 1e-12,
                "seed {seed}: {b} iterations gave {} after {prev}",
                p.raw_cost
            );
            assert_eq!(p.iterations, b);
            prev = p.raw_cost;
            sums[i] += if p.found { p.raw_cost } else { 30.0 };
        }
    }
    for w in sums.windows(2) {
        assert!(w[1] <= w[0]);
    }
    assert!(
        sums[budgets.len() - 1] < 0.97 * sums[1],
        "no clear improvement: {sums:?}"
    );
}

#[test]
fn deterministic_per_seed() {
    let s = random_scenario(3, &ScenarioConfig::default()).unwrap();
    let cfg = |seed| RrtStarConfig {
        seed,
        max_iterations: 700,
        ..Default::default()
    };
    let a = plan(&s.costmap, s.start, s.goal, cfg(9));
    let b = plan(&s.costmap, s.start, s.goal, cfg(9));
    let c = plan(&s.costmap, s.start, s.goal, cfg(10));
    assert_eq!(
        (a.points.clone(), a.cost, a.raw_cost, a.nodes),
        (b.points, b.cost, b.raw_cost, b.nodes)
    );
    assert_ne!(a.points, c.points);
    // a reused planner gives the same answer as a fresh one
    let mut r = RrtStar::new(cfg(9)).unwrap();
    r.plan(&s.costmap, s.goal, s.start).unwrap();
    assert_eq!(
        r.plan(&s.costmap, s.start, s.goal).unwrap().points,
        a.points
    );
}

#[test]
fn unreachable_goal_is_not_found_and_budgets_hold() {
    let mut cells = vec![0u8; 400];
    for r in 0..20 {
        cells[r * 20 + 10] = LETHAL;
    }
    let map = Costmap::new(20, 20, 0.1, [0.0, 0.0], cells).unwrap();
    let p = plan(
        &map,
        [0.15, 0.15],
        [1.85, 1.85],
        RrtStarConfig {
            max_iterations: 300,
            ..Default::default()
        },
    );
    assert!(!p.found && p.points.is_empty() && p.cost.is_infinite());
    assert_eq!(p.iterations, 300);
    // time budget: a huge iteration budget stops near the time limit
    let s = random_scenario(0, &ScenarioConfig::default()).unwrap();
    let p = plan(
        &s.costmap,
        s.start,
        s.goal,
        RrtStarConfig {
            max_iterations: 10_000_000,
            max_time_s: Some(0.003),
            ..Default::default()
        },
    );
    assert!(
        p.iterations < 10_000_000 && p.elapsed_s < 0.1,
        "{} iterations in {} s",
        p.iterations,
        p.elapsed_s
    );
}

#[test]
fn sampling_region_bounds_the_tree_path() {
    let map = Costmap::new(100, 100, 0.1, [0.0, 0.0], vec![0; 10_000]).unwrap();
    let mut cells = vec![0u8; 10_000];
    for r in 0..80 {
        cells[r * 100 + 50] = LETHAL; // wall with a gap at the top
    }
    let walled = Costmap::new(100, 100, 0.1, [0.0, 0.0], cells).unwrap();
    let cfg = RrtStarConfig {
        region_half_side: Some(1.5),
        max_iterations: 1500,
        shortcut_iterations: None,
        ..Default::default()
    };
    let p = plan(&map, [3.0, 3.0], [4.0, 3.5], cfg.clone());
    assert!(p.found);
    for q in &p.points {
        assert!(
            q[0] >= 1.5 - 1e-9 && q[0] <= 4.5 + 1e-9 && q[1] >= 1.5 - 1e-9 && q[1] <= 4.5 + 1e-9,
            "{q:?}"
        );
    }
    // the detour over the wall (gap at y >= 8) is outside the region, so the planner must fail
    let p = plan(&walled, [4.5, 3.0], [5.5, 3.0], cfg);
    assert!(!p.found);
}

#[test]
fn weighted_cells_are_avoided_when_cheaper() {
    // a 0.6 m band of cost 254 (multiplier ~3) across the straight line, with a free gap 1 m away
    let mut cells = vec![0u8; 60 * 60];
    for r in 0..40 {
        for c in 27..33 {
            cells[r * 60 + c] = 254;
        }
    }
    let map = Costmap::new(60, 60, 0.1, [0.0, 0.0], cells).unwrap();
    let (start, goal) = ([1.0, 3.0], [5.0, 3.0]);
    let straight = map.segment_cost(start, goal).unwrap();
    let p = plan(
        &map,
        start,
        goal,
        RrtStarConfig {
            max_iterations: 2000,
            step_size: 0.5,
            ..Default::default()
        },
    );
    assert!(
        p.found && p.cost < straight - 0.05,
        "{} vs straight {straight}",
        p.cost
    );
}

#[test]
fn input_errors_name_the_value() {
    let s = random_scenario(0, &ScenarioConfig::default()).unwrap();
    let mut r = RrtStar::new(RrtStarConfig::default()).unwrap();
    let e = r
        .plan(&s.costmap, [f64::NAN, 1.0], s.goal)
        .unwrap_err()
        .to_string();
    assert!(e.contains("start = (NaN, 1) is not finite"), "{e}");
    let e = r
        .plan(&s.costmap, s.start, [-0.5, 1.0])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("goal = (-0.5, 1) is outside the costmap [0, 10) x [0, 10)"),
        "{e}"
    );
    let e = RrtStar::new(RrtStarConfig {
        max_time_s: Some(-1.0),
        ..Default::default()
    })
    .unwrap_err()
    .to_string();
    assert!(e.starts_with("max_time_s = -1"), "{e}");
}

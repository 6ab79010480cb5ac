//! Quick measurement over seeded maps without Python:
//! `cargo run --release -p planners --example measure -- [maps] [rrt_iterations] [step] [shortcuts]`
//! (rrt_iterations 0: A* only).
use planners::{random_scenario, GridAStar, Heuristic, RrtStar, RrtStarConfig, ScenarioConfig};
use std::time::Instant;

fn stats(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    (
        mean,
        v[((v.len() as f64 * 0.95).ceil() as usize).min(v.len()) - 1],
    )
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let maps: u64 = a.get(1).map_or(200, |s| s.parse().unwrap());
    let iters: usize = a.get(2).map_or(1500, |s| s.parse().unwrap());
    let step: f64 = a.get(3).map_or(1.0, |s| s.parse().unwrap());
    let sc: usize = a.get(4).map_or(100, |s| s.parse().unwrap());
    let sc_list: Vec<_> = (0..maps)
        .map(|s| random_scenario(s, &ScenarioConfig::default()).unwrap())
        .collect();
    for h in [Heuristic::Euclidean, Heuristic::Octile] {
        let mut astar = GridAStar::new(h);
        let mut t = Vec::new();
        let mut exp = 0;
        for _ in 0..5 {
            for s in &sc_list {
                let t0 = Instant::now();
                let p = astar.plan(&s.costmap, s.start, s.goal).unwrap();
                t.push(t0.elapsed().as_secs_f64() * 1e3);
                exp += p.iterations;
            }
        }
        let (m, p95) = stats(t);
        println!(
            "astar {:9} mean {m:.4} ms p95 {p95:.4} ms, expanded {:.0}",
            h.name(),
            exp as f64 / (5 * maps) as f64
        );
    }
    if iters == 0 {
        return;
    }
    let mut astar = GridAStar::new(Heuristic::Octile);
    let cfg = RrtStarConfig {
        max_iterations: iters,
        step_size: step,
        shortcut_iterations: (sc > 0).then_some(sc),
        ..Default::default()
    };
    let mut rrt = RrtStar::new(cfg).unwrap();
    let (mut t, mut ratios, mut raw) = (Vec::new(), Vec::new(), Vec::new());
    let mut ok = 0;
    for (i, s) in sc_list.iter().enumerate() {
        let opt = astar.plan(&s.costmap, s.start, s.goal).unwrap().cost;
        let mut c = rrt.config().clone();
        c.seed = i as u64;
        rrt.set_config(c).unwrap();
        let t0 = Instant::now();
        let p = rrt.plan(&s.costmap, s.start, s.goal).unwrap();
        t.push(t0.elapsed().as_secs_f64() * 1e3);
        if p.found {
            ok += 1;
            ratios.push(p.cost / opt);
            raw.push(p.raw_cost / opt);
        }
    }
    let (m, p95) = stats(t);
    let within = ratios.iter().filter(|&&r| r <= 1.05).count();
    let (rm, rp95) = stats(ratios.clone());
    println!(
        "rrt* iters {iters} step {step} shortcuts {sc}: mean {m:.3} ms p95 {p95:.3} ms, success {:.3}, ratio mean {rm:.4} p95 {rp95:.4} max {:.4}, raw mean {:.4}, success&<=1.05 {:.3}",
        ok as f64 / maps as f64,
        ratios.iter().cloned().fold(0.0, f64::max),
        raw.iter().sum::<f64>() / raw.len() as f64,
        within as f64 / maps as f64
    );
}

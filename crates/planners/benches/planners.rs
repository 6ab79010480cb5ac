//! `cargo bench -p planners`: A* (both heuristics) and RRT* on issue 7's seeded maps
//! (10 m x 10 m at 0.10 m, about 18 % lethal rectangles, start and goal 9 m apart).
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use planners::{
    random_scenario, GridAStar, Heuristic, RrtStar, RrtStarConfig, Scenario, ScenarioConfig,
};
use std::hint::black_box;

fn scenarios(n: u64) -> Vec<Scenario> {
    (0..n)
        .map(|s| random_scenario(s, &ScenarioConfig::default()).unwrap())
        .collect()
}

fn bench(c: &mut Criterion) {
    let maps = scenarios(50);
    for h in [Heuristic::Euclidean, Heuristic::Octile] {
        let mut astar = GridAStar::new(h);
        let mut i = 0usize;
        c.bench_function(&format!("astar_{}_10m_0.1m", h.name()), |b| {
            b.iter(|| {
                let s = &maps[i % maps.len()];
                i += 1;
                black_box(astar.plan(&s.costmap, s.start, s.goal).unwrap().cost)
            })
        });
    }
    let mut rrt = RrtStar::new(RrtStarConfig::default()).unwrap();
    let mut i = 0usize;
    let mut g = c.benchmark_group("rrt_star");
    g.sample_size(30);
    g.bench_function("rrt_star_default_10m", |b| {
        b.iter_batched(
            || {
                i += 1;
                &maps[i % maps.len()]
            },
            |s| black_box(rrt.plan(&s.costmap, s.start, s.goal).unwrap().cost),
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

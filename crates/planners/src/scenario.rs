//! Seeded benchmark maps: random axis-aligned rectangular obstacles covering a target share of
//! the cells, and a connected start/goal pair a fixed distance apart (issue 7's setup: 10 m x 10 m
//! at 0.10 m, about 18 % lethal cells, start and goal 9 m apart). Shared by the tests, the
//! criterion bench and `acousticdiffusion bench planners`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::astar::{GridAStar, Heuristic};
use crate::costmap::{Costmap, LETHAL};
use crate::PlannerError;

/// Scenario settings (the defaults are issue 7's benchmark maps).
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioConfig {
    /// Side of the square map, metres.
    pub size_m: f64,
    /// Cell side, metres.
    pub resolution: f64,
    /// Share of cells made lethal (rectangles are added until it is reached; overlaps count once).
    pub obstacle_fraction: f64,
    /// Rectangle side range, metres (each side drawn uniformly).
    pub min_side_m: f64,
    pub max_side_m: f64,
    /// Start-to-goal distance, metres (both snapped to cell centres, so within one cell of it).
    pub start_goal_distance: f64,
    /// Free radius required around start and goal, metres.
    pub clearance_m: f64,
}

impl Default for ScenarioConfig {
    fn default() -> Self {
        ScenarioConfig {
            size_m: 10.0,
            resolution: 0.1,
            obstacle_fraction: 0.18,
            min_side_m: 0.2,
            max_side_m: 1.5,
            start_goal_distance: 9.0,
            clearance_m: 0.2,
        }
    }
}

/// A costmap (origin at (0, 0)) with a start and a goal connected on the 8-connected grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    pub costmap: Costmap,
    pub start: [f64; 2],
    pub goal: [f64; 2],
    /// Actual share of lethal cells.
    pub obstacle_fraction: f64,
}

impl ScenarioConfig {
    fn validate(&self) -> Result<usize, PlannerError> {
        let bad = |name, value, expected| {
            Err(PlannerError::BadParameter {
                name,
                value,
                expected,
            })
        };
        if !(self.resolution.is_finite() && self.resolution > 0.0) {
            return bad("resolution", self.resolution, "finite and > 0 metres");
        }
        let n = (self.size_m / self.resolution).round();
        if !(self.size_m.is_finite() && (2.0..=16384.0).contains(&n)) {
            return bad(
                "size_m",
                self.size_m,
                "finite, 2 to 16384 cells across at this resolution",
            );
        }
        if !(0.0..=0.6).contains(&self.obstacle_fraction) {
            return bad("obstacle_fraction", self.obstacle_fraction, "in [0, 0.6]");
        }
        if !(self.min_side_m.is_finite() && self.min_side_m > 0.0 && self.min_side_m <= self.size_m)
        {
            return bad("min_side_m", self.min_side_m, "finite, > 0 and <= size_m");
        }
        if !(self.max_side_m.is_finite()
            && self.max_side_m >= self.min_side_m
            && self.max_side_m <= self.size_m)
        {
            return bad(
                "max_side_m",
                self.max_side_m,
                "finite, >= min_side_m and <= size_m",
            );
        }
        let diag = self.size_m * std::f64::consts::SQRT_2;
        if !(self.start_goal_distance.is_finite()
            && self.start_goal_distance >= 0.0
            && self.start_goal_distance < diag * 0.95)
        {
            return bad(
                "start_goal_distance",
                self.start_goal_distance,
                "finite, >= 0 and well below the map diagonal",
            );
        }
        if !(self.clearance_m.is_finite() && self.clearance_m >= 0.0) {
            return bad("clearance_m", self.clearance_m, "finite and >= 0 metres");
        }
        Ok(n as usize)
    }
}

/// Build the scenario for `seed` (deterministic: the same seed and config give the same map).
pub fn random_scenario(seed: u64, cfg: &ScenarioConfig) -> Result<Scenario, PlannerError> {
    let n = cfg.validate()?;
    let res = cfg.resolution;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut astar = GridAStar::new(Heuristic::Octile);
    let target = (cfg.obstacle_fraction * (n * n) as f64).round() as usize;
    let side = |rng: &mut ChaCha8Rng| {
        let s = rng.random_range(cfg.min_side_m..=cfg.max_side_m);
        ((s / res).round() as usize).clamp(1, n)
    };
    let clear = (cfg.clearance_m / res).ceil() as i64;
    const MAPS: usize = 20;
    const PAIRS: usize = 200;
    for _ in 0..MAPS {
        let mut cells = vec![0u8; n * n];
        let mut lethal = 0usize;
        while lethal < target {
            let (w, h) = (side(&mut rng), side(&mut rng));
            let c0 = rng.random_range(0..=n - w);
            let r0 = rng.random_range(0..=n - h);
            for r in r0..r0 + h {
                for c in &mut cells[r * n + c0..r * n + c0 + w] {
                    if *c != LETHAL {
                        *c = LETHAL;
                        lethal += 1;
                    }
                }
            }
        }
        let map = Costmap::new(n, n, res, [0.0, 0.0], cells)?;
        let free_around = |row: usize, col: usize| {
            for dr in -clear..=clear {
                for dc in -clear..=clear {
                    if ((dr * dr + dc * dc) as f64).sqrt() * res > cfg.clearance_m + 1e-9 {
                        continue;
                    }
                    let (r, c) = (row as i64 + dr, col as i64 + dc);
                    if r < 0
                        || c < 0
                        || r >= n as i64
                        || c >= n as i64
                        || map.cost(r as usize, c as usize) == LETHAL
                    {
                        return false;
                    }
                }
            }
            true
        };
        for _ in 0..PAIRS {
            let (sr, sc) = (rng.random_range(0..n), rng.random_range(0..n));
            let a = rng.random_range(0.0..std::f64::consts::TAU);
            let start = map.cell_center(sr, sc);
            let g = [
                start[0] + cfg.start_goal_distance * a.cos(),
                start[1] + cfg.start_goal_distance * a.sin(),
            ];
            let Some((gr, gc)) = map.cell_of(g) else {
                continue;
            };
            if !free_around(sr, sc) || !free_around(gr, gc) {
                continue;
            }
            let goal = map.cell_center(gr, gc);
            if astar.plan(&map, start, goal)?.found {
                return Ok(Scenario {
                    costmap: map,
                    start,
                    goal,
                    obstacle_fraction: lethal as f64 / (n * n) as f64,
                });
            }
        }
    }
    Err(PlannerError::NoScenario {
        seed,
        distance: cfg.start_goal_distance,
        tries: MAPS * PAIRS,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_scenarios_match_the_setup() {
        for seed in 0..20 {
            let s = random_scenario(seed, &ScenarioConfig::default()).unwrap();
            assert_eq!((s.costmap.rows(), s.costmap.cols()), (100, 100));
            assert!(
                (0.18..0.2).contains(&s.obstacle_fraction),
                "{}",
                s.obstacle_fraction
            );
            let d = crate::dist(s.start, s.goal);
            assert!(
                (d - 9.0).abs() <= 0.1 * std::f64::consts::SQRT_2 / 2.0 + 1e-9,
                "{d}"
            );
            assert_eq!(
                s,
                random_scenario(seed, &ScenarioConfig::default()).unwrap()
            );
        }
        assert_ne!(
            random_scenario(1, &ScenarioConfig::default())
                .unwrap()
                .costmap,
            random_scenario(2, &ScenarioConfig::default())
                .unwrap()
                .costmap
        );
    }

    #[test]
    fn bad_config_names_the_field() {
        let e = random_scenario(
            0,
            &ScenarioConfig {
                obstacle_fraction: 0.9,
                ..Default::default()
            },
        )
        .unwrap_err();
        assert!(e.to_string().starts_with("obstacle_fraction = 0.9"), "{e}");
    }
}

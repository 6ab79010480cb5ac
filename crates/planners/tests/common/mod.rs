//! Helpers shared by the integration tests.
#![allow(dead_code)]
use planners::{Costmap, LETHAL};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A random map: each cell lethal with probability `p_lethal`, otherwise a cost in 0..=254
/// (half the maps all-free-cost 0 so ties are common).
pub fn random_map(seed: u64, rows: usize, cols: usize, p_lethal: f64) -> Costmap {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let weighted = rng.random_bool(0.5);
    let cells = (0..rows * cols)
        .map(|_| {
            if rng.random_bool(p_lethal) {
                LETHAL
            } else if weighted {
                rng.random_range(0..=254)
            } else {
                0
            }
        })
        .collect();
    Costmap::new(rows, cols, 0.1, [-0.3, 0.7], cells).unwrap()
}

/// A random passable cell centre.
pub fn random_free_point(map: &Costmap, rng: &mut ChaCha8Rng) -> Option<[f64; 2]> {
    for _ in 0..1000 {
        let (r, c) = (
            rng.random_range(0..map.rows()),
            rng.random_range(0..map.cols()),
        );
        if map.cost(r, c) != LETHAL {
            return Some(map.cell_center(r, c));
        }
    }
    None
}

/// Every point sampled along every segment every `res / 20` lies in a passable cell of the map.
pub fn polyline_avoids_lethal(map: &Costmap, pts: &[[f64; 2]]) -> bool {
    let h = map.resolution() / 20.0;
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let n = (len / h).ceil().max(1.0) as usize;
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let p = [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t];
            match map.cell_of(p) {
                Some((r, c)) if map.cost(r, c) != LETHAL => {}
                _ => return false,
            }
        }
    }
    true
}

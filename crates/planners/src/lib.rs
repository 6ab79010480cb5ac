//! Classical planning baselines on a `u8` costmap: an optimal 8-connected grid A* and RRT*.
//!
//! Conventions (see `docs/planners.md`):
//! - A [`Costmap`] is row-major, `cells[row * width + col]`; row = y index, col = x index. Cell
//!   `(row, col)` covers `x in [ox + col * res, ox + (col + 1) * res)`, `y in [oy + row * res, ...)`.
//! - Cost values 0..=254 are traversable, [`LETHAL`] (255) is impassable. Moving a distance `d`
//!   through a cell of cost `c` costs `d * (1 + 2.0 * c / 252)` (Nav2 Smac 2D), so a free map's cost
//!   is the path length in metres.
//! - Points are `[x, y]` in metres in the costmap frame.
//!
//! [`GridAStar`] returns the 8-connected optimum between the cells of start and goal; [`RrtStar`]
//! plans in continuous space (segments checked exactly against lethal cells) and is deterministic
//! for a given seed and iteration budget. [`random_scenario`] builds the seeded benchmark maps.

mod astar;
mod costmap;
mod error;
mod rrt;
mod scenario;

pub use astar::{GridAStar, Heuristic};
pub use costmap::{cost_multiplier, Costmap, LETHAL};
pub use error::PlannerError;
pub use rrt::{RrtStar, RrtStarConfig};
pub use scenario::{random_scenario, Scenario, ScenarioConfig};

/// A planned path.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Whether a path was found (false: unreachable goal for A*, budget exhausted for RRT*).
    pub found: bool,
    /// Path vertices `[x, y]` in metres, start first, goal last (empty when not found).
    pub points: Vec<[f64; 2]>,
    /// Traversal cost of `points` under the cost model (metres on a free map; +inf when not found).
    pub cost: f64,
    /// Euclidean length of `points` in metres (+inf when not found).
    pub length: f64,
    /// RRT*: cost of the tree's best path before shortcutting; A*: equal to `cost`.
    pub raw_cost: f64,
    /// A*: nodes expanded; RRT*: iterations run.
    pub iterations: usize,
    /// RRT*: tree size at the end; A*: nodes pushed on the open list.
    pub nodes: usize,
    /// Wall time spent inside the planner, seconds.
    pub elapsed_s: f64,
}

impl Plan {
    pub(crate) fn not_found(iterations: usize, nodes: usize, elapsed_s: f64) -> Self {
        Plan {
            found: false,
            points: Vec::new(),
            cost: f64::INFINITY,
            length: f64::INFINITY,
            raw_cost: f64::INFINITY,
            iterations,
            nodes,
            elapsed_s,
        }
    }
}

/// Euclidean length of a polyline.
pub fn polyline_length(points: &[[f64; 2]]) -> f64 {
    points.windows(2).map(|w| dist(w[0], w[1])).sum()
}

#[inline]
pub(crate) fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

//! The crate's one error enum; every message names the bad field and value.

/// Invalid planner input or configuration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlannerError {
    /// The costmap has no cells.
    #[error("costmap is empty ({rows} rows x {cols} cols); it needs at least one cell")]
    EmptyMap { rows: usize, cols: usize },
    /// `cells.len()` does not match `rows * cols`.
    #[error("costmap has {got} cells but rows x cols = {rows} x {cols} = {expected}")]
    SizeMismatch {
        rows: usize,
        cols: usize,
        got: usize,
        expected: usize,
    },
    /// A numeric parameter is NaN, infinite or out of its range.
    #[error("{name} = {value} is invalid: must be {expected}")]
    BadParameter {
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
    /// A point has a NaN or infinite coordinate.
    #[error("{name} = ({x}, {y}) is not finite")]
    NonFinitePoint { name: &'static str, x: f64, y: f64 },
    /// A point lies outside the costmap.
    #[error("{name} = ({x}, {y}) is outside the costmap [{x0}, {x1}) x [{y0}, {y1}) m")]
    OutsideMap {
        name: &'static str,
        x: f64,
        y: f64,
        x0: f64,
        x1: f64,
        y0: f64,
        y1: f64,
    },
    /// A point lies on a lethal cell.
    #[error("{name} = ({x}, {y}) lies on a lethal cell (row {row}, col {col}, cost 255)")]
    LethalPoint {
        name: &'static str,
        x: f64,
        y: f64,
        row: usize,
        col: usize,
    },
    /// The scenario generator could not place start and goal.
    #[error("no scenario found for seed {seed}: could not place a connected start/goal pair {distance} m apart after {tries} tries")]
    NoScenario {
        seed: u64,
        distance: f64,
        tries: usize,
    },
}

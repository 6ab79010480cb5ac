//! The costmap: a row-major `u8` grid with a resolution and an origin, and the exact segment
//! traversal used by RRT* (and by tests) for collision checking and cost.

use crate::PlannerError;

/// Largest number of rows or columns (the A* open list stores padded cell coordinates as u16).
pub const MAX_SIDE: usize = 65_000;

/// Cost value of an impassable cell.
pub const LETHAL: u8 = 255;

/// Traversal cost per metre through a cell of cost `c` (Nav2 Smac 2D: `1 + 2.0 * c / 252`);
/// +inf for [`LETHAL`].
#[inline]
pub fn cost_multiplier(c: u8) -> f64 {
    if c == LETHAL {
        f64::INFINITY
    } else {
        1.0 + 2.0 * f64::from(c) / 252.0
    }
}

/// A row-major costmap: `cells[row * cols + col]`, row along +y, col along +x.
#[derive(Clone, Debug, PartialEq)]
pub struct Costmap {
    rows: usize,
    cols: usize,
    resolution: f64,
    origin: [f64; 2],
    cells: Vec<u8>,
}

impl Costmap {
    /// Build a costmap; `origin` is the (x, y) of the lower-left corner of cell (0, 0) in metres.
    pub fn new(
        rows: usize,
        cols: usize,
        resolution: f64,
        origin: [f64; 2],
        cells: Vec<u8>,
    ) -> Result<Self, PlannerError> {
        if rows == 0 || cols == 0 {
            return Err(PlannerError::EmptyMap { rows, cols });
        }
        let expected = rows.saturating_mul(cols);
        if cells.len() != expected {
            return Err(PlannerError::SizeMismatch {
                rows,
                cols,
                got: cells.len(),
                expected,
            });
        }
        if !(resolution.is_finite() && resolution > 0.0) {
            return Err(PlannerError::BadParameter {
                name: "resolution",
                value: resolution,
                expected: "finite and > 0 (metres per cell)",
            });
        }
        for (name, v) in [("origin.x", origin[0]), ("origin.y", origin[1])] {
            if !v.is_finite() {
                return Err(PlannerError::BadParameter {
                    name,
                    value: v,
                    expected: "finite (metres)",
                });
            }
        }
        if rows > MAX_SIDE || cols > MAX_SIDE {
            return Err(PlannerError::BadParameter {
                name: if rows > MAX_SIDE { "rows" } else { "cols" },
                value: rows.max(cols) as f64,
                expected: "at most 65000 cells per side",
            });
        }
        if u32::try_from(expected).is_err() {
            return Err(PlannerError::BadParameter {
                name: "rows * cols",
                value: expected as f64,
                expected: "below 2^32 cells",
            });
        }
        Ok(Costmap {
            rows,
            cols,
            resolution,
            origin,
            cells,
        })
    }

    pub fn rows(&self) -> usize {
        self.rows
    }
    pub fn cols(&self) -> usize {
        self.cols
    }
    pub fn resolution(&self) -> f64 {
        self.resolution
    }
    pub fn origin(&self) -> [f64; 2] {
        self.origin
    }
    /// Row-major cell costs.
    pub fn cells(&self) -> &[u8] {
        &self.cells
    }
    /// Cost of cell (row, col).
    #[inline]
    pub fn cost(&self, row: usize, col: usize) -> u8 {
        self.cells[row * self.cols + col]
    }
    /// Map bounds `[x0, x1, y0, y1]` in metres.
    pub fn bounds(&self) -> [f64; 4] {
        let [ox, oy] = self.origin;
        [
            ox,
            ox + self.cols as f64 * self.resolution,
            oy,
            oy + self.rows as f64 * self.resolution,
        ]
    }
    /// Centre of cell (row, col) in metres.
    #[inline]
    pub fn cell_center(&self, row: usize, col: usize) -> [f64; 2] {
        [
            self.origin[0] + (col as f64 + 0.5) * self.resolution,
            self.origin[1] + (row as f64 + 0.5) * self.resolution,
        ]
    }
    /// The (row, col) containing `p`, or None outside the map (or for a non-finite point).
    #[inline]
    pub fn cell_of(&self, p: [f64; 2]) -> Option<(usize, usize)> {
        let u = (p[0] - self.origin[0]) / self.resolution;
        let v = (p[1] - self.origin[1]) / self.resolution;
        if u >= 0.0 && v >= 0.0 && u < self.cols as f64 && v < self.rows as f64 {
            Some((v as usize, u as usize))
        } else {
            None
        }
    }

    /// Validate a start or goal: finite, inside the map, not lethal. Returns its cell.
    pub fn check_point(
        &self,
        name: &'static str,
        p: [f64; 2],
    ) -> Result<(usize, usize), PlannerError> {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return Err(PlannerError::NonFinitePoint {
                name,
                x: p[0],
                y: p[1],
            });
        }
        let Some((row, col)) = self.cell_of(p) else {
            let [x0, x1, y0, y1] = self.bounds();
            return Err(PlannerError::OutsideMap {
                name,
                x: p[0],
                y: p[1],
                x0,
                x1,
                y0,
                y1,
            });
        };
        if self.cost(row, col) == LETHAL {
            return Err(PlannerError::LethalPoint {
                name,
                x: p[0],
                y: p[1],
                row,
                col,
            });
        }
        Ok((row, col))
    }

    #[inline]
    fn lethal_or_outside(&self, row: i64, col: i64) -> bool {
        row < 0
            || col < 0
            || row >= self.rows as i64
            || col >= self.cols as i64
            || self.cells[row as usize * self.cols + col as usize] == LETHAL
    }

    /// Exact traversal of the segment `a -> b` over the grid (Amanatides-Woo): the integral of the
    /// cost multiplier along the segment in metres, or None when the segment touches a lethal cell
    /// or leaves the map. Passing exactly through a cell corner also requires both side cells to
    /// be passable (no squeezing between two lethal cells that touch at a corner).
    pub fn segment_cost(&self, a: [f64; 2], b: [f64; 2]) -> Option<f64> {
        let inv = 1.0 / self.resolution;
        let ua = (a[0] - self.origin[0]) * inv;
        let va = (a[1] - self.origin[1]) * inv;
        let ub = (b[0] - self.origin[0]) * inv;
        let vb = (b[1] - self.origin[1]) * inv;
        if !(ua.is_finite() && va.is_finite() && ub.is_finite() && vb.is_finite()) {
            return None;
        }
        let mut col = ua.floor() as i64;
        let mut row = va.floor() as i64;
        if self.lethal_or_outside(row, col) {
            return None;
        }
        let du = ub - ua;
        let dv = vb - va;
        let len = (du * du + dv * dv).sqrt() * self.resolution;
        if len == 0.0 {
            return Some(0.0);
        }
        let (sx, mut t_max_x, t_dx) = if du > 0.0 {
            (1, ((col + 1) as f64 - ua) / du, 1.0 / du)
        } else if du < 0.0 {
            (-1, (ua - col as f64) / -du, -1.0 / du)
        } else {
            (0, f64::INFINITY, f64::INFINITY)
        };
        let (sy, mut t_max_y, t_dy) = if dv > 0.0 {
            (1, ((row + 1) as f64 - va) / dv, 1.0 / dv)
        } else if dv < 0.0 {
            (-1, (va - row as f64) / -dv, -1.0 / dv)
        } else {
            (0, f64::INFINITY, f64::INFINITY)
        };
        let mut t = 0.0;
        let mut acc = 0.0;
        let max_steps =
            ((ub.floor() - ua.floor()).abs() + (vb.floor() - va.floor()).abs()) as usize + 4;
        for _ in 0..max_steps {
            let t_next = t_max_x.min(t_max_y).min(1.0);
            acc +=
                (t_next - t) * cost_multiplier(self.cells[row as usize * self.cols + col as usize]);
            t = t_next;
            if t >= 1.0 {
                break;
            }
            if t_max_x < t_max_y {
                col += sx;
                t_max_x += t_dx;
            } else if t_max_y < t_max_x {
                row += sy;
                t_max_y += t_dy;
            } else {
                // exactly through a corner: both side cells must be passable
                if self.lethal_or_outside(row, col + sx) || self.lethal_or_outside(row + sy, col) {
                    return None;
                }
                col += sx;
                row += sy;
                t_max_x += t_dx;
                t_max_y += t_dy;
            }
            if self.lethal_or_outside(row, col) {
                return None;
            }
        }
        Some(acc * len)
    }

    /// Cost of a polyline under [`Costmap::segment_cost`], or None if any segment is blocked.
    pub fn polyline_cost(&self, points: &[[f64; 2]]) -> Option<f64> {
        let mut total = 0.0;
        for w in points.windows(2) {
            total += self.segment_cost(w[0], w[1])?;
        }
        Some(total)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(rows: usize, cols: usize, lethal: &[(usize, usize)]) -> Costmap {
        let mut cells = vec![0u8; rows * cols];
        for &(r, c) in lethal {
            cells[r * cols + c] = LETHAL;
        }
        Costmap::new(rows, cols, 0.1, [0.0, 0.0], cells).unwrap()
    }

    #[test]
    fn free_segment_cost_is_length() {
        let m = map(10, 10, &[]);
        let c = m.segment_cost([0.05, 0.05], [0.85, 0.65]).unwrap();
        assert!((c - (0.8f64.hypot(0.6))).abs() < 1e-12, "{c}");
    }

    #[test]
    fn weighted_segment_integrates_cells() {
        let mut cells = vec![0u8; 10];
        cells[5] = 252; // multiplier 3
        let m = Costmap::new(1, 10, 0.1, [0.0, 0.0], cells).unwrap();
        let c = m.segment_cost([0.05, 0.05], [0.95, 0.05]).unwrap();
        assert!((c - (0.8 + 0.1 * 3.0)).abs() < 1e-12, "{c}");
    }

    #[test]
    fn lethal_blocks_and_corner_squeeze_blocked() {
        let m = map(3, 3, &[(1, 1)]);
        assert!(m.segment_cost([0.05, 0.15], [0.25, 0.15]).is_none());
        assert!(m.segment_cost([0.05, 0.05], [0.25, 0.05]).is_some());
        // two lethal cells touching at a corner: the diagonal through that corner is blocked
        let m = map(2, 2, &[(0, 1), (1, 0)]);
        assert!(m.segment_cost([0.05, 0.05], [0.15, 0.15]).is_none());
        let m = map(2, 2, &[(0, 1)]);
        assert!(m.segment_cost([0.05, 0.05], [0.15, 0.15]).is_none());
        let m = map(2, 2, &[]);
        assert!(
            (m.segment_cost([0.05, 0.05], [0.15, 0.15]).unwrap() - 0.02f64.sqrt()).abs() < 1e-12
        );
    }

    #[test]
    fn leaving_the_map_is_blocked() {
        let m = map(2, 2, &[]);
        assert!(m.segment_cost([0.05, 0.05], [0.25, 0.05]).is_none());
    }

    #[test]
    fn validation_names_values() {
        let e = Costmap::new(0, 3, 0.1, [0.0, 0.0], vec![]).unwrap_err();
        assert!(e.to_string().contains("empty"), "{e}");
        let e = Costmap::new(2, 3, f64::NAN, [0.0, 0.0], vec![0; 6]).unwrap_err();
        assert!(e.to_string().contains("resolution = NaN"), "{e}");
        let e = Costmap::new(2, 3, 0.1, [0.0, 0.0], vec![0; 5]).unwrap_err();
        assert!(e.to_string().contains("5 cells"), "{e}");
        let m = map(3, 3, &[(1, 1)]);
        let e = m.check_point("goal", [0.15, 0.15]).unwrap_err();
        assert!(
            e.to_string()
                .contains("goal = (0.15, 0.15) lies on a lethal cell (row 1, col 1"),
            "{e}"
        );
        let e = m.check_point("start", [0.35, 0.0]).unwrap_err();
        assert!(
            e.to_string().contains("start = (0.35, 0) is outside"),
            "{e}"
        );
        let e = m.check_point("start", [f64::NAN, 0.0]).unwrap_err();
        assert!(
            e.to_string().contains("start = (NaN, 0) is not finite"),
            "{e}"
        );
    }
}

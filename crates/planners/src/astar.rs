//! Optimal A* on the 8-connected grid of a [`Costmap`].
//!
//! Moves: 4 straight steps (length 1 cell) and 4 diagonals (sqrt 2 cells); a diagonal is allowed
//! only when both straight cells beside it are passable (no corner cutting), so the polyline
//! through the returned cell centres never touches a lethal cell. A move into a cell of cost `c`
//! costs `length * (1 + 2.0 * c / 252)` (Nav2 Smac 2D); lethal cells are never entered. Because
//! every multiplier is >= 1 both heuristics below are consistent, so the first time the goal is
//! popped its cost is optimal.
//!
//! Speed: the map is copied once per search into a padded buffer with a lethal border (no bounds
//! checks), nodes are flat indices into reused arrays (a generation stamp instead of clearing),
//! the open list is a binary heap of packed u128 keys with lazy deletion ordered by (f, smaller h
//! first), and the
//! neighbour offsets and per-cost step costs are precomputed tables.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::time::Instant;

use crate::costmap::{cost_multiplier, Costmap, LETHAL};
use crate::{polyline_length, Plan, PlannerError};

/// A* heuristic (both admissible and consistent under the cost model).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Heuristic {
    /// Straight-line distance (Nav2 Smac 2D's choice).
    #[default]
    Euclidean,
    /// Exact free-space 8-connected distance: `max + (sqrt 2 - 1) * min` of |dx|, |dy|. Tighter than
    /// Euclidean, so fewer expansions; same optimal cost.
    Octile,
}

impl Heuristic {
    /// Parse "euclidean" or "octile".
    pub fn parse(name: &str) -> Option<Self> {
        match name {
            "euclidean" => Some(Heuristic::Euclidean),
            "octile" => Some(Heuristic::Octile),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Heuristic::Euclidean => "euclidean",
            Heuristic::Octile => "octile",
        }
    }
}

/// Open-list key packed into one integer so a comparison is one u128 compare: f (f64 bits; f
/// is finite and >= 0, so bits order like values), then h as f32 bits (equal f: prefer the
/// smaller h, i.e. the larger g, the usual tie-break towards the goal), then the cell index.
/// `Reverse` makes the max-heap pop the smallest key.
#[inline]
fn key(f: f64, h: f64, idx: usize) -> Reverse<u128> {
    Reverse(((f.to_bits() as u128) << 64) | (((h as f32).to_bits() as u128) << 32) | idx as u128)
}

/// Reusable A* planner: keeps its buffers between searches (no allocation once warmed up for a
/// map size).
#[derive(Clone, Debug, Default)]
pub struct GridAStar {
    heuristic: Heuristic,
    pw: usize,
    ph: usize,
    pad: Vec<u8>,
    g: Vec<f64>,
    parent: Vec<u32>,
    /// `2 * gen`: seen this search (g valid), `2 * gen + 1`: closed; anything smaller: unseen.
    state: Vec<u32>,
    gen: u32,
    heap: BinaryHeap<Reverse<u128>>,
    /// padded (row, col) of every padded index, so expansion needs no division
    rc: Vec<(u16, u16)>,
}

const SQRT2: f64 = std::f64::consts::SQRT_2;

impl GridAStar {
    pub fn new(heuristic: Heuristic) -> Self {
        GridAStar {
            heuristic,
            ..Default::default()
        }
    }

    pub fn heuristic(&self) -> Heuristic {
        self.heuristic
    }

    fn prepare(&mut self, map: &Costmap) {
        let (pw, ph) = (map.cols() + 2, map.rows() + 2);
        let n = pw * ph;
        if self.pw != pw || self.ph != ph {
            self.pw = pw;
            self.ph = ph;
            self.pad = vec![LETHAL; n];
            self.g = vec![0.0; n];
            self.parent = vec![0; n];
            self.state = vec![0; n];
            self.rc = (0..n).map(|i| ((i / pw) as u16, (i % pw) as u16)).collect();
            self.gen = 0;
        }
        for (r, row) in map.cells().chunks_exact(map.cols()).enumerate() {
            let o = (r + 1) * pw + 1;
            self.pad[o..o + map.cols()].copy_from_slice(row);
        }
        if self.gen >= u32::MAX / 2 - 1 {
            self.state.fill(0);
            self.gen = 0;
        }
        self.gen += 1;
        self.heap.clear();
    }

    /// Plan from the cell containing `start` to the cell containing `goal`. The path's points are
    /// cell centres (start cell first, goal cell last); `found` is false when the goal cell is not
    /// reachable. Errors name the bad input (non-finite, outside the map, on a lethal cell).
    pub fn plan(
        &mut self,
        map: &Costmap,
        start: [f64; 2],
        goal: [f64; 2],
    ) -> Result<Plan, PlannerError> {
        let t0 = Instant::now();
        let (sr, sc) = map.check_point("start", start)?;
        let (gr, gc) = map.check_point("goal", goal)?;
        self.prepare(map);
        let pw = self.pw;
        let s = (sr + 1) * pw + sc + 1;
        let goal_idx = (gr + 1) * pw + gc + 1;
        let (gr, gc) = ((gr + 1) as f64, (gc + 1) as f64);

        let mut step = [0.0f64; 256];
        let mut step_diag = [0.0f64; 256];
        for c in 0..=255u8 {
            step[c as usize] = cost_multiplier(c);
            step_diag[c as usize] = SQRT2 * cost_multiplier(c);
        }
        let heuristic = self.heuristic;
        // heuristic of the cell at padded (row, col), in cells
        let h = |row: i32, col: i32| -> f64 {
            let dy = (row as f64 - gr).abs();
            let dx = (col as f64 - gc).abs();
            match heuristic {
                Heuristic::Euclidean => (dx * dx + dy * dy).sqrt(),
                Heuristic::Octile => dx.max(dy) + (SQRT2 - 1.0) * dx.min(dy),
            }
        };
        let seen = 2 * self.gen;
        let closed = seen + 1;
        let pwi = pw as isize;
        // straight: up, down, right, left; diagonals use pairs of them
        // (offset, drow, dcol)
        let straight: [(isize, i32, i32); 4] = [(pwi, 1, 0), (-pwi, -1, 0), (1, 0, 1), (-1, 0, -1)];
        // (offset, drow, dcol, the two straight moves beside it)
        let diag: [(isize, i32, i32, usize, usize); 4] = [
            (pwi + 1, 1, 1, 0, 2),
            (pwi - 1, 1, -1, 0, 3),
            (-pwi + 1, -1, 1, 1, 2),
            (-pwi - 1, -1, -1, 1, 3),
        ];

        let pad = &self.pad;
        let g = &mut self.g;
        let parent = &mut self.parent;
        let state = &mut self.state;
        let heap = &mut self.heap;
        let rc = &self.rc;

        g[s] = 0.0;
        parent[s] = s as u32;
        state[s] = seen;
        let h0 = h((sr + 1) as i32, (sc + 1) as i32);
        heap.push(key(h0, h0, s));
        let mut expanded = 0usize;
        let mut pushed = 1usize;
        let mut found = false;

        macro_rules! relax {
            ($n:expr, $ng:expr, $p:expr, $row:expr, $col:expr) => {{
                let n = $n;
                let ng = $ng;
                let st = state[n];
                if st < seen || (st == seen && ng < g[n]) {
                    g[n] = ng;
                    parent[n] = $p as u32;
                    state[n] = seen;
                    let hn = h($row, $col);
                    heap.push(key(ng + hn, hn, n));
                    pushed += 1;
                }
            }};
        }

        while let Some(Reverse(k)) = heap.pop() {
            let p = (k as u32) as usize;
            // stale entry (lazy deletion): with a consistent heuristic a cell's first pop carries
            // its best g, so later entries of a closed cell are skipped
            if state[p] == closed {
                continue;
            }
            state[p] = closed;
            expanded += 1;
            if p == goal_idx {
                found = true;
                break;
            }
            let gp = g[p];
            let (pr, pc) = (rc[p].0 as i32, rc[p].1 as i32);
            let mut free = [false; 4];
            for (k, &(off, dr, dc)) in straight.iter().enumerate() {
                let n = (p as isize + off) as usize;
                let c = pad[n];
                free[k] = c != LETHAL;
                if free[k] && state[n] != closed {
                    relax!(n, gp + step[c as usize], p, pr + dr, pc + dc);
                }
            }
            for &(off, dr, dc, a, b) in &diag {
                if free[a] && free[b] {
                    let n = (p as isize + off) as usize;
                    let c = pad[n];
                    if c != LETHAL && state[n] != closed {
                        relax!(n, gp + step_diag[c as usize], p, pr + dr, pc + dc);
                    }
                }
            }
        }
        let elapsed = |t0: Instant| t0.elapsed().as_secs_f64();
        if !found {
            return Ok(Plan::not_found(expanded, pushed, elapsed(t0)));
        }
        let mut cells = Vec::new();
        let mut p = goal_idx;
        loop {
            cells.push(p);
            if p == s {
                break;
            }
            p = parent[p] as usize;
        }
        let points: Vec<[f64; 2]> = cells
            .iter()
            .rev()
            .map(|&p| map.cell_center(p / pw - 1, p % pw - 1))
            .collect();
        let cost = g[goal_idx] * map.resolution();
        Ok(Plan {
            found: true,
            length: polyline_length(&points),
            points,
            cost,
            raw_cost: cost,
            iterations: expanded,
            nodes: pushed,
            elapsed_s: elapsed(t0),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn free(rows: usize, cols: usize) -> Costmap {
        Costmap::new(rows, cols, 0.1, [0.0, 0.0], vec![0; rows * cols]).unwrap()
    }

    #[test]
    fn free_map_cost_is_octile_distance() {
        let m = free(20, 30);
        for h in [Heuristic::Euclidean, Heuristic::Octile] {
            let mut a = GridAStar::new(h);
            let p = a
                .plan(&m, m.cell_center(2, 3), m.cell_center(9, 25))
                .unwrap();
            assert!(p.found);
            let want = 0.1 * (22.0 - 7.0 + 7.0 * SQRT2);
            assert!((p.cost - want).abs() < 1e-9, "{h:?} {} vs {want}", p.cost);
            assert_eq!(p.points[0], m.cell_center(2, 3));
            assert_eq!(*p.points.last().unwrap(), m.cell_center(9, 25));
        }
    }

    #[test]
    fn same_cell_is_a_one_point_path() {
        let m = free(5, 5);
        let p = GridAStar::new(Heuristic::Euclidean)
            .plan(&m, [0.21, 0.22], [0.29, 0.28])
            .unwrap();
        assert!(p.found);
        assert_eq!(p.points.len(), 1);
        assert_eq!(p.cost, 0.0);
    }

    #[test]
    fn walled_goal_is_no_path() {
        let mut cells = vec![0u8; 100];
        for r in 0..10 {
            cells[r * 10 + 5] = LETHAL;
        }
        let m = Costmap::new(10, 10, 0.1, [0.0, 0.0], cells).unwrap();
        let p = GridAStar::new(Heuristic::Euclidean)
            .plan(&m, [0.05, 0.05], [0.95, 0.95])
            .unwrap();
        assert!(!p.found);
        assert!(p.points.is_empty() && p.cost.is_infinite());
    }

    #[test]
    fn no_corner_cutting() {
        // lethal at (0,1) and (1,0): the only way from (0,0) to (1,1) is blocked
        let mut cells = vec![0u8; 4];
        cells[1] = LETHAL;
        cells[2] = LETHAL;
        let m = Costmap::new(2, 2, 0.1, [0.0, 0.0], cells).unwrap();
        let p = GridAStar::new(Heuristic::Octile)
            .plan(&m, [0.05, 0.05], [0.15, 0.15])
            .unwrap();
        assert!(!p.found);
    }

    #[test]
    fn charges_the_entered_cell_cost() {
        // a band of cost 252 (multiplier 3) across the direct line, with a free gap at the top
        let (rows, cols) = (5, 9);
        let mut cells = vec![0u8; rows * cols];
        for r in 0..rows - 1 {
            cells[r * cols + 4] = 252;
        }
        let m = Costmap::new(rows, cols, 0.1, [0.0, 0.0], cells).unwrap();
        let p = GridAStar::new(Heuristic::Euclidean)
            .plan(&m, m.cell_center(0, 0), m.cell_center(0, 8))
            .unwrap();
        // through the band: 7 free steps + one step of 3 = 1.0 m; via the gap: 4 diagonals + 4 diagonals
        // = 8 sqrt2 * 0.1 = 1.131; so cross the band (cost 1.0)
        assert!((p.cost - 1.0).abs() < 1e-9, "{}", p.cost);
    }

    #[test]
    fn reuse_across_map_sizes() {
        let mut a = GridAStar::new(Heuristic::Euclidean);
        for (r, c) in [(10, 10), (20, 5), (10, 10)] {
            let m = free(r, c);
            let p = a
                .plan(&m, m.cell_center(0, 0), m.cell_center(r - 1, c - 1))
                .unwrap();
            assert!(p.found);
        }
    }
}

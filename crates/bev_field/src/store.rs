//! The odometry-aligned evidence store.
//!
//! Evidence lives in an M x M grid whose axes are the odometry frame's axes and whose cells sit at
//! fixed world positions `((ox + i + 0.5) r, (oy + j + 0.5) r)`. Motion never resamples it: when the
//! robot leaves the central cell the grid scrolls by whole cells (an exact copy), and each new
//! observation is evaluated with per-cell geometry from the exact robot pose. Cells that scroll in
//! take the channel's unobserved level (see [`crate::BevField`]).

use rayon::prelude::*;

use crate::config::Channel;
use crate::simd::multiversion;

/// Per-channel linear form of a tick's fused evidence: e(q) = a * ux(q) + b * uy(q) - k, where
/// (ux, uy) is the unit vector from the robot to q in the odom frame (zero outside the sensing
/// annulus). The sum over bearings of kappa * (cos(phi - theta) - 1) is exactly this form.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct LinearEvidence {
    pub a: f64,
    pub b: f64,
    pub k: f64,
}

impl LinearEvidence {
    pub fn is_empty(&self) -> bool {
        self.k == 0.0
    }
}

pub(crate) struct Store {
    /// Cells per side.
    pub m: usize,
    pub res: f64,
    /// World cell index of column 0 / row 0.
    pub ox: i64,
    pub oy: i64,
    /// `[channel][row j][column i]`.
    pub data: Vec<f32>,
    scratch: Vec<f32>,
    /// Unit vectors robot -> cell, zero outside [min_range, max_range]; valid for `geom_at`.
    ux: Vec<f32>,
    uy: Vec<f32>,
    geom_at: Option<(f64, f64)>,
    min_range: f64,
    max_range: f64,
    parallel: bool,
}

impl Store {
    pub fn new(
        m: usize,
        res: f64,
        fill: f32,
        min_range: f64,
        max_range: f64,
        parallel_min_cells: usize,
    ) -> Store {
        let cells = m * m;
        let mut s = Store {
            m,
            res,
            ox: 0,
            oy: 0,
            data: vec![fill; Channel::COUNT * cells],
            scratch: vec![0.0; cells],
            ux: vec![0.0; cells],
            uy: vec![0.0; cells],
            geom_at: None,
            min_range,
            max_range,
            parallel: cells >= parallel_min_cells,
        };
        s.recenter_indices(0.0, 0.0);
        s
    }

    fn recenter_indices(&mut self, x: f64, y: f64) {
        let half = (self.m / 2) as i64;
        self.ox = (x / self.res).floor() as i64 - half;
        self.oy = (y / self.res).floor() as i64 - half;
    }

    pub fn reset(&mut self, x: f64, y: f64, fill: f32) {
        self.data.fill(fill);
        self.geom_at = None;
        self.recenter_indices(x, y);
    }

    /// World x of column i's centre.
    #[inline]
    pub fn col_x(&self, i: usize) -> f64 {
        (self.ox + i as i64) as f64 * self.res + 0.5 * self.res
    }

    /// World y of row j's centre.
    #[inline]
    pub fn row_y(&self, j: usize) -> f64 {
        (self.oy + j as i64) as f64 * self.res + 0.5 * self.res
    }

    /// Scroll by whole cells so that the robot at world (x, y) lies in the central cell.
    /// Cells that enter take `fill[c]`. Returns the shift in cells.
    pub fn follow(&mut self, x: f64, y: f64, fill: [f32; 3]) -> (i64, i64) {
        let half = (self.m / 2) as i64;
        let di = (x / self.res).floor() as i64 - half - self.ox;
        let dj = (y / self.res).floor() as i64 - half - self.oy;
        if di == 0 && dj == 0 {
            return (0, 0);
        }
        let m = self.m as i64;
        let cells = self.m * self.m;
        for (c, &f) in fill.iter().enumerate() {
            let grid = &mut self.data[c * cells..(c + 1) * cells];
            if di.abs() >= m || dj.abs() >= m {
                grid.fill(f);
                continue;
            }
            self.scratch.fill(f);
            // new[j][i] = old[j + dj][i + di]
            let (i_lo, i_hi) = ((-di).max(0), (m - di).min(m));
            let (j_lo, j_hi) = ((-dj).max(0), (m - dj).min(m));
            let width = (i_hi - i_lo) as usize;
            for j in j_lo..j_hi {
                let src = ((j + dj) * m + i_lo + di) as usize;
                let dst = (j * m + i_lo) as usize;
                self.scratch[dst..dst + width].copy_from_slice(&grid[src..src + width]);
            }
            grid.swap_with_slice(&mut self.scratch);
        }
        self.ox += di;
        self.oy += dj;
        self.geom_at = None;
        (di, dj)
    }

    /// Per-cell unit vectors from the robot at world (x, y); cached while the robot stays put.
    fn geometry(&mut self, x: f64, y: f64) {
        if self.geom_at == Some((x, y)) {
            return;
        }
        let m = self.m;
        let dxs: Vec<f32> = (0..m).map(|i| (self.col_x(i) - x) as f32).collect();
        let dys: Vec<f32> = (0..m).map(|j| (self.row_y(j) - y) as f32).collect();
        let (r2min, r2max) = (
            (self.min_range * self.min_range) as f32,
            (self.max_range * self.max_range) as f32,
        );
        let fill_row =
            |j: usize, ux: &mut [f32], uy: &mut [f32]| unit_row(&dxs, dys[j], r2min, r2max, ux, uy);
        if self.parallel {
            self.ux
                .par_chunks_mut(m)
                .zip(self.uy.par_chunks_mut(m))
                .enumerate()
                .for_each(|(j, (ux, uy))| fill_row(j, ux, uy));
        } else {
            for (j, (ux, uy)) in self.ux.chunks_mut(m).zip(self.uy.chunks_mut(m)).enumerate() {
                fill_row(j, ux, uy);
            }
        }
        self.geom_at = Some((x, y));
    }

    /// Add one tick's fused evidence per channel (robot at world (x, y)), clamping the result.
    pub fn add_evidence(&mut self, x: f64, y: f64, ev: &[LinearEvidence; 3], lo: f32, hi: f32) {
        if ev.iter().all(LinearEvidence::is_empty) {
            return;
        }
        self.geometry(x, y);
        let cells = self.m * self.m;
        let m = self.m;
        for (c, e) in ev.iter().enumerate() {
            if e.is_empty() {
                continue;
            }
            let (a, b, k) = (e.a as f32, e.b as f32, e.k as f32);
            let grid = &mut self.data[c * cells..(c + 1) * cells];
            let apply =
                |g: &mut [f32], ux: &[f32], uy: &[f32]| apply_linear(g, ux, uy, a, b, k, lo, hi);
            if self.parallel {
                grid.par_chunks_mut(m)
                    .zip(self.ux.par_chunks(m).zip(self.uy.par_chunks(m)))
                    .for_each(|(g, (ux, uy))| apply(g, ux, uy));
            } else {
                apply(grid, &self.ux, &self.uy);
            }
        }
    }

    /// Multiply all evidence by rho.
    pub fn decay(&mut self, rho: f32) {
        if rho == 1.0 {
            return;
        }
        if self.parallel {
            self.data.par_chunks_mut(4096).for_each(|ch| scale(ch, rho));
        } else {
            scale(&mut self.data, rho);
        }
    }

    /// One channel's grid.
    pub fn channel(&self, c: usize) -> &[f32] {
        let cells = self.m * self.m;
        &self.data[c * cells..(c + 1) * cells]
    }
}

multiversion! {
/// Unit vectors from the robot to one row of cells (offsets `dxs`, `dy`), zero outside the annulus.
fn unit_row(dxs: &[f32], dy: f32, r2min: f32, r2max: f32, ux: &mut [f32], uy: &mut [f32]) {
    for ((&dx, ox), oy) in dxs.iter().zip(ux.iter_mut()).zip(uy.iter_mut()) {
        let r2 = dx * dx + dy * dy;
        let inside = r2 >= r2min && r2 <= r2max && r2 > 0.0;
        let inv = if inside { 1.0 / r2.sqrt() } else { 0.0 };
        *ox = dx * inv;
        *oy = dy * inv;
    }
}
}

multiversion! {
/// g = clamp(g + a ux + b uy - k, lo, hi), the fused evidence of one channel.
#[allow(clippy::too_many_arguments)]
fn apply_linear(g: &mut [f32], ux: &[f32], uy: &[f32], a: f32, b: f32, k: f32, lo: f32, hi: f32) {
    for ((v, &u), &w) in g.iter_mut().zip(ux).zip(uy) {
        *v = (*v + (a * u + b * w - k)).clamp(lo, hi);
    }
}
}

multiversion! {
/// v *= rho for every value.
fn scale(values: &mut [f32], rho: f32) {
    values.iter_mut().for_each(|v| *v *= rho);
}
}

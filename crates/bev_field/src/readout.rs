//! Softmax readouts of a log-odds grid: posterior, centroid, covariance, confidence.

use crate::fastmath::{exp_nonpos, exp_shifted};
use crate::render::cell_center;
use crate::simd::multiversion;

/// Summary of one channel's posterior pi = softmax(L) over the robot-centric grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Readout {
    /// Posterior mean position (x forward, y left), metres.
    pub centroid: [f64; 2],
    /// Posterior covariance, m^2: `[[xx, xy], [xy, yy]]`.
    pub covariance: [[f64; 2]; 2],
    /// 1 - H(pi) / ln(cells): 0 for a uniform posterior, 1 for all mass in one cell.
    pub confidence: f64,
    /// Shannon entropy of pi in nats.
    pub entropy: f64,
    /// Largest cell probability.
    pub peak: f64,
    /// Bearing of the centroid, atan2(y, x), radians.
    pub bearing: f64,
    /// Distance of the centroid from the robot, metres.
    pub range: f64,
}

impl Readout {
    /// Number of values in [`Readout::to_vector`].
    pub const LEN: usize = 10;

    /// Flat layout used by the policy's ego-state input:
    /// `[cx, cy, var_x, cov_xy, var_y, confidence, entropy, peak, bearing, range]`.
    pub fn to_vector(&self) -> [f64; Self::LEN] {
        [
            self.centroid[0],
            self.centroid[1],
            self.covariance[0][0],
            self.covariance[0][1],
            self.covariance[1][1],
            self.confidence,
            self.entropy,
            self.peak,
            self.bearing,
            self.range,
        ]
    }
}

const LANES: usize = 8;

multiversion! {
/// Maximum of a slice, in independent lanes so that it vectorizes.
pub(crate) fn max_of(grid: &[f32]) -> f32 {
    let mut lanes = [f32::NEG_INFINITY; LANES];
    let chunks = grid.chunks_exact(LANES);
    let rest = chunks.remainder();
    for ch in chunks {
        for l in 0..LANES {
            lanes[l] = lanes[l].max(ch[l]);
        }
    }
    rest.iter().chain(lanes.iter()).copied().fold(f32::NEG_INFINITY, f32::max)
}
}

/// One pass over the cells: max, then weighted sums with a fast exp (no posterior is stored).
/// Sums run in 8 independent f32 lanes per row (vectorizable) and are accumulated in f64 across rows.
pub fn readout(grid: &[f32], n: usize, res: f64) -> Readout {
    let max = max_of(grid);
    let xs: Vec<f32> = (0..n).map(|ix| cell_center(ix, n, res) as f32).collect();
    let (z, sx, sy, sxx, sxy, syy, sl) = moments(grid, n, res, max, &xs);
    summarize(n, z, sx, sy, sxx, sxy, syy, sl)
}

type Moments = (f64, f64, f64, f64, f64, f64, f64);

multiversion! {
fn moments(grid: &[f32], n: usize, res: f64, max: f32, xs: &[f32]) -> Moments {
    let (mut z, mut sx, mut sy, mut sxx, mut sxy, mut syy, mut sl) =
        (0f64, 0f64, 0f64, 0f64, 0f64, 0f64, 0f64);
    for (iy, row) in grid.chunks_exact(n).enumerate() {
        let y = cell_center(iy, n, res);
        let (mut rz, mut rx, mut rxx, mut rl) = ([0f32; LANES], [0f32; LANES], [0f32; LANES], [0f32; LANES]);
        let full = n / LANES * LANES;
        for (vals, xv) in row[..full].chunks_exact(LANES).zip(xs[..full].chunks_exact(LANES)) {
            for l in 0..LANES {
                let d = vals[l] - max;
                let w = exp_nonpos(d);
                let x = xv[l];
                rz[l] += w;
                rx[l] += w * x;
                rxx[l] += w * x * x;
                rl[l] += w * d;
            }
        }
        for ix in full..n {
            let d = row[ix] - max;
            let w = exp_nonpos(d);
            let x = xs[ix];
            rz[0] += w;
            rx[0] += w * x;
            rxx[0] += w * x * x;
            rl[0] += w * d;
        }
        let sum = |a: [f32; LANES]| a.iter().map(|&v| v as f64).sum::<f64>();
        let (rz, rx, rxx, rl) = (sum(rz), sum(rx), sum(rxx), sum(rl));
        z += rz;
        sx += rx;
        sy += rz * y;
        sxx += rxx;
        sxy += rx * y;
        syy += rz * y * y;
        sl += rl;
    }
    (z, sx, sy, sxx, sxy, syy, sl)
}
}

#[allow(clippy::too_many_arguments)]
fn summarize(n: usize, z: f64, sx: f64, sy: f64, sxx: f64, sxy: f64, syy: f64, sl: f64) -> Readout {
    let cx = sx / z;
    let cy = sy / z;
    let vxx = (sxx / z - cx * cx).max(0.0);
    let vyy = (syy / z - cy * cy).max(0.0);
    let vxy = sxy / z - cx * cy;
    let entropy = (z.ln() - sl / z).max(0.0);
    let cells = (n * n) as f64;
    Readout {
        centroid: [cx, cy],
        covariance: [[vxx, vxy], [vxy, vyy]],
        confidence: (1.0 - entropy / cells.ln()).clamp(0.0, 1.0),
        entropy,
        peak: 1.0 / z,
        bearing: cy.atan2(cx),
        range: cx.hypot(cy),
    }
}

/// pi = softmax(grid) into `out`.
pub fn posterior(grid: &[f32], out: &mut [f32]) {
    let max = max_of(grid);
    exp_shifted(grid, max, out);
    let z: f64 = out.iter().map(|&v| v as f64).sum();
    let inv = (1.0 / z) as f32;
    out.iter_mut().for_each(|v| *v *= inv);
}

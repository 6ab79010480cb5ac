//! Rendering the robot-centric view from the odometry-aligned store (once per tick).
//!
//! The view is N x N, `[channel][iy][ix]`, cell (ix, iy) centred at robot-frame
//! `((ix - N/2 + 0.5) r, (iy - N/2 + 0.5) r)` (x forward, y left). Each view cell is sampled
//! bilinearly from the store at its exact world position. This is a single interpolation of exact
//! evidence per tick; it is never fed back, so repeated motion does not blur the belief.

use crate::config::Channel;
use crate::store::Store;

/// Robot-frame coordinate of view cell index `i` on an `n`-cell axis.
#[inline]
pub fn cell_center(i: usize, n: usize, res: f64) -> f64 {
    (i as f64 - n as f64 / 2.0 + 0.5) * res
}

/// Render all channels into `out` (length 3 * n * n). `fill[c]` is used for taps outside the store.
pub(crate) fn render(
    store: &Store,
    n: usize,
    pose: (f64, f64, f64),
    fill: [f32; 3],
    out: &mut [f32],
) {
    let (px, py, yaw) = pose;
    let (s, c) = yaw.sin_cos();
    let res = store.res;
    let m = store.m;
    // Continuous store index of world point w: (w / res) - o - 0.5.
    let base_x = px / res - store.ox as f64 - 0.5;
    let base_y = py / res - store.oy as f64 - 0.5;
    let cells = n * n;
    let mcells = m * m;
    let grids: [&[f32]; 3] = [store.channel(0), store.channel(1), store.channel(2)];
    let (view0, rest) = out.split_at_mut(cells);
    let (view1, view2) = rest.split_at_mut(cells);
    let views: [&mut [f32]; 3] = [view0, view1, view2];
    debug_assert_eq!(grids[0].len(), mcells);
    let mi = m as i64;
    let inside = |fx: f64, fy: f64| fx >= 0.0 && fy >= 0.0 && fx < (m - 1) as f64 && fy < (m - 1) as f64;
    for iy in 0..n {
        let yr = cell_center(iy, n, 1.0);
        let x_first = cell_center(0, n, 1.0);
        let x_last = cell_center(n - 1, n, 1.0);
        // Row start (f64) and per-cell step (rotation column); the row is a straight segment.
        let fx0 = base_x + c * x_first - s * yr;
        let fy0 = base_y + s * x_first + c * yr;
        let row_inside = inside(fx0, fy0)
            && inside(base_x + c * x_last - s * yr, base_y + s * x_last + c * yr);
        let row = iy * n;
        if row_inside {
            // Fast path: every tap of this row lies inside the store (a segment between two
            // inside points stays inside the convex store), so indices need no bounds checks.
            for ix in 0..n {
                let fx = fx0 + c * ix as f64;
                let fy = fy0 + s * ix as f64;
                let (i0, j0) = ((fx as usize).min(m - 2), (fy as usize).min(m - 2));
                let (tx, ty) = ((fx - i0 as f64) as f32, (fy - j0 as f64) as f32);
                let idx = j0 * m + i0;
                for ch in 0..Channel::COUNT {
                    let g = &grids[ch][idx..idx + m + 2];
                    let top = g[0] + tx * (g[1] - g[0]);
                    let bot = g[m] + tx * (g[m + 1] - g[m]);
                    views[ch][row + ix] = top + ty * (bot - top);
                }
            }
            continue;
        }
        for ix in 0..n {
            let xr = cell_center(ix, n, 1.0);
            let fx = base_x + c * xr - s * yr;
            let fy = base_y + s * xr + c * yr;
            let (x0, y0) = (fx.floor(), fy.floor());
            let (tx, ty) = ((fx - x0) as f32, (fy - y0) as f32);
            let (i0, j0) = (x0 as i64, y0 as i64);
            for ch in 0..Channel::COUNT {
                let g = grids[ch];
                let tap = |i: i64, j: i64| -> f32 {
                    if i >= 0 && j >= 0 && i < mi && j < mi {
                        g[(j as usize) * m + i as usize]
                    } else {
                        fill[ch]
                    }
                };
                let top = tap(i0, j0) + tx * (tap(i0 + 1, j0) - tap(i0, j0));
                let bot = tap(i0, j0 + 1) + tx * (tap(i0 + 1, j0 + 1) - tap(i0, j0 + 1));
                views[ch][row + ix] = top + ty * (bot - top);
            }
        }
    }
}

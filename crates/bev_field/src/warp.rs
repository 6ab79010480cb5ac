//! The plain rigid SE(2) warp of a robot-centric grid (bilinear resampling).
//!
//! [`crate::BevField`] does not use this for its state (resampling every tick blurs old rays); it is
//! the reference operator W of the paper's predict step, used by tests, benchmarks and callers who
//! need to move a robot-centric image by an odometry increment once.

use crate::error::{check_finite, FieldError, Result};

/// Warp `src` (`n x n`, `[iy][ix]`, robot-centric, cell size `res`) by the odometry increment
/// (dx, dy, dyaw) expressed in the old robot frame, writing the grid seen from the new pose.
/// Cells that come from outside the old grid take `fill`.
pub fn warp_grid(
    src: &[f32],
    n: usize,
    res: f64,
    delta: (f64, f64, f64),
    fill: f32,
    dst: &mut [f32],
) -> Result<()> {
    if src.len() != n * n {
        return Err(FieldError::Shape {
            what: "warp source",
            expected: n * n,
            got: src.len(),
        });
    }
    if dst.len() != n * n {
        return Err(FieldError::Shape {
            what: "warp destination",
            expected: n * n,
            got: dst.len(),
        });
    }
    let (dx, dy, dyaw) = delta;
    check_finite("dx", dx)?;
    check_finite("dy", dy)?;
    check_finite("dyaw", dyaw)?;
    let (s, c) = dyaw.sin_cos();
    let half = n as f64 / 2.0 - 0.5;
    let ni = n as i64;
    let snap = |v: f64| {
        let r = v.round();
        if (v - r).abs() < 1e-9 {
            r
        } else {
            v
        }
    };
    for iy in 0..n {
        let yr = iy as f64 - half;
        for ix in 0..n {
            let xr = ix as f64 - half;
            // old-frame position of the new cell, in cells: R(dyaw) q + t / res
            let fx = snap(c * xr - s * yr + dx / res + half);
            let fy = snap(s * xr + c * yr + dy / res + half);
            let (x0, y0) = (fx.floor(), fy.floor());
            let (tx, ty) = ((fx - x0) as f32, (fy - y0) as f32);
            let (i0, j0) = (x0 as i64, y0 as i64);
            let tap = |i: i64, j: i64| -> f32 {
                if i >= 0 && j >= 0 && i < ni && j < ni {
                    src[(j * ni + i) as usize]
                } else {
                    fill
                }
            };
            let v00 = tap(i0, j0);
            let top = if tx == 0.0 {
                v00
            } else {
                v00 + tx * (tap(i0 + 1, j0) - v00)
            };
            let v01 = if ty == 0.0 { 0.0 } else { tap(i0, j0 + 1) };
            let bot = if ty == 0.0 {
                0.0
            } else if tx == 0.0 {
                v01
            } else {
                v01 + tx * (tap(i0 + 1, j0 + 1) - v01)
            };
            dst[iy * n + ix] = if ty == 0.0 {
                top
            } else {
                top + ty * (bot - top)
            };
        }
    }
    Ok(())
}

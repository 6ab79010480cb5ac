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
    let mut views: [&mut [f32]; 3] = [view0, view1, view2];
    debug_assert_eq!(grids[0].len(), mcells);
    let mi = m as i64;
    let inside =
        |fx: f64, fy: f64| fx >= 0.0 && fy >= 0.0 && fx < (m - 1) as f64 && fy < (m - 1) as f64;
    for iy in 0..n {
        let yr = cell_center(iy, n, 1.0);
        let x_first = cell_center(0, n, 1.0);
        let x_last = cell_center(n - 1, n, 1.0);
        // Row start (f64) and per-cell step (rotation column); the row is a straight segment.
        let fx0 = base_x + c * x_first - s * yr;
        let fy0 = base_y + s * x_first + c * yr;
        let row_inside =
            inside(fx0, fy0) && inside(base_x + c * x_last - s * yr, base_y + s * x_last + c * yr);
        let row = iy * n;
        if row_inside {
            // Fast path: every tap of this row lies inside the store (a segment between two
            // inside points stays inside the convex store), so indices need no bounds checks.
            let done = row_gather(&grids, m, fx0, fy0, c, s, &mut views, row, n);
            for ix in done..n {
                let fx = fx0 + c * ix as f64;
                let fy = fy0 + s * ix as f64;
                let (i0, j0) = ((fx as usize).min(m - 2), (fy as usize).min(m - 2));
                let (tx, ty) = ((fx - i0 as f64) as f32, (fy - j0 as f64) as f32);
                let idx = j0 * m + i0;
                for ch in 0..Channel::COUNT {
                    let g = &grids[ch][idx..idx + m + 2];
                    views[ch][row + ix] = bilerp(g[0], g[1], g[m], g[m + 1], tx, ty);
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
                views[ch][row + ix] = bilerp(
                    tap(i0, j0),
                    tap(i0 + 1, j0),
                    tap(i0, j0 + 1),
                    tap(i0 + 1, j0 + 1),
                    tx,
                    ty,
                );
            }
        }
    }
}

/// Bilinear blend of the four taps around a point (the AVX2 path does the same operations).
#[inline(always)]
fn bilerp(v00: f32, v10: f32, v01: f32, v11: f32, tx: f32, ty: f32) -> f32 {
    let top = v00 + tx * (v10 - v00);
    let bot = v01 + tx * (v11 - v01);
    top + ty * (bot - top)
}

/// Vectorized fast path of one fully-inside row: returns how many leading cells it rendered
/// (a multiple of 8 with AVX2, 0 without). Same arithmetic as the scalar path, in the same order.
#[allow(clippy::too_many_arguments)]
#[inline]
fn row_gather(
    grids: &[&[f32]; 3],
    m: usize,
    fx0: f64,
    fy0: f64,
    c: f64,
    s: f64,
    views: &mut [&mut [f32]; 3],
    row: usize,
    n: usize,
) -> usize {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2")
            && grids.iter().all(|g| g.len() < i32::MAX as usize)
        {
            // SAFETY: AVX2 is available; the caller checked that the whole row samples inside the
            // store, so every gathered index (< (m - 1) * m + m - 1) is in bounds of each grid.
            return unsafe { avx2::row(grids, m, fx0, fy0, c, s, views, row, n) };
        }
    }
    let _ = (grids, m, fx0, fy0, c, s, views, row, n);
    0
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use std::arch::x86_64::*;

    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn row(
        grids: &[&[f32]; 3],
        m: usize,
        fx0: f64,
        fy0: f64,
        c: f64,
        s: f64,
        views: &mut [&mut [f32]; 3],
        row: usize,
        n: usize,
    ) -> usize {
        let full = n / 8 * 8;
        let mm = _mm256_set1_epi32(m as i32);
        let one = _mm256_set1_epi32(1);
        let lim = _mm256_set1_epi32(m as i32 - 2);
        let (vc, vs) = (_mm256_set1_pd(c), _mm256_set1_pd(s));
        let (vx0, vy0) = (_mm256_set1_pd(fx0), _mm256_set1_pd(fy0));
        let mut ix = 0;
        while ix < full {
            let lo = _mm256_set_pd((ix + 3) as f64, (ix + 2) as f64, (ix + 1) as f64, ix as f64);
            let hi = _mm256_set_pd(
                (ix + 7) as f64,
                (ix + 6) as f64,
                (ix + 5) as f64,
                (ix + 4) as f64,
            );
            // fx = fx0 + c * ix (mul then add, as in the scalar path)
            let fx_lo = _mm256_add_pd(vx0, _mm256_mul_pd(vc, lo));
            let fx_hi = _mm256_add_pd(vx0, _mm256_mul_pd(vc, hi));
            let fy_lo = _mm256_add_pd(vy0, _mm256_mul_pd(vs, lo));
            let fy_hi = _mm256_add_pd(vy0, _mm256_mul_pd(vs, hi));
            let i0 = _mm256_min_epi32(
                _mm256_set_m128i(_mm256_cvttpd_epi32(fx_hi), _mm256_cvttpd_epi32(fx_lo)),
                lim,
            );
            let j0 = _mm256_min_epi32(
                _mm256_set_m128i(_mm256_cvttpd_epi32(fy_hi), _mm256_cvttpd_epi32(fy_lo)),
                lim,
            );
            let i0_lo = _mm256_cvtepi32_pd(_mm256_castsi256_si128(i0));
            let i0_hi = _mm256_cvtepi32_pd(_mm256_extracti128_si256(i0, 1));
            let j0_lo = _mm256_cvtepi32_pd(_mm256_castsi256_si128(j0));
            let j0_hi = _mm256_cvtepi32_pd(_mm256_extracti128_si256(j0, 1));
            let tx = _mm256_set_m128(
                _mm256_cvtpd_ps(_mm256_sub_pd(fx_hi, i0_hi)),
                _mm256_cvtpd_ps(_mm256_sub_pd(fx_lo, i0_lo)),
            );
            let ty = _mm256_set_m128(
                _mm256_cvtpd_ps(_mm256_sub_pd(fy_hi, j0_hi)),
                _mm256_cvtpd_ps(_mm256_sub_pd(fy_lo, j0_lo)),
            );
            let idx = _mm256_add_epi32(_mm256_mullo_epi32(j0, mm), i0);
            let idx1 = _mm256_add_epi32(idx, one);
            let idxm = _mm256_add_epi32(idx, mm);
            let idxm1 = _mm256_add_epi32(idxm, one);
            for ch in 0..3 {
                let base = grids[ch].as_ptr();
                let g00 = _mm256_i32gather_ps::<4>(base, idx);
                let g10 = _mm256_i32gather_ps::<4>(base, idx1);
                let g01 = _mm256_i32gather_ps::<4>(base, idxm);
                let g11 = _mm256_i32gather_ps::<4>(base, idxm1);
                let top = _mm256_add_ps(g00, _mm256_mul_ps(tx, _mm256_sub_ps(g10, g00)));
                let bot = _mm256_add_ps(g01, _mm256_mul_ps(tx, _mm256_sub_ps(g11, g01)));
                let v = _mm256_add_ps(top, _mm256_mul_ps(ty, _mm256_sub_ps(bot, top)));
                _mm256_storeu_ps(views[ch].as_mut_ptr().add(row + ix), v);
            }
            ix += 8;
        }
        full
    }
}

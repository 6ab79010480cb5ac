//! Instantaneous ray maps: the "recent observation" BEV channels of one tick's bearings.

use crate::config::Channel;
use crate::fastmath::exp_f32;
use crate::Bearing;

/// Robot-frame unit vectors of the view cells (zero outside the sensing annulus), computed once.
pub(crate) struct ViewGeometry {
    pub ux: Vec<f32>,
    pub uy: Vec<f32>,
}

impl ViewGeometry {
    pub fn new(n: usize, res: f64, min_range: f64, max_range: f64) -> ViewGeometry {
        let mut ux = vec![0f32; n * n];
        let mut uy = vec![0f32; n * n];
        for iy in 0..n {
            let y = crate::render::cell_center(iy, n, res);
            for ix in 0..n {
                let x = crate::render::cell_center(ix, n, res);
                let r = x.hypot(y);
                if r >= min_range && r <= max_range && r > 0.0 {
                    ux[iy * n + ix] = (x / r) as f32;
                    uy[iy * n + ix] = (y / r) as f32;
                }
            }
        }
        ViewGeometry { ux, uy }
    }
}

/// out[c][cell] = max over the channel's bearings of exp(kappa (cos(phi - theta) - 1)), in [0, 1];
/// 0 where a channel has no bearing and outside the sensing annulus.
pub(crate) fn ray_maps(geom: &ViewGeometry, bearings: &[Bearing], out: &mut [f32]) {
    let cells = geom.ux.len();
    out.fill(0.0);
    for b in bearings {
        let c = b.channel.index();
        debug_assert!(c < Channel::COUNT);
        let (s, co) = b.theta.sin_cos();
        let (kc, ks, k) = ((b.kappa * co) as f32, (b.kappa * s) as f32, b.kappa as f32);
        let dst = &mut out[c * cells..(c + 1) * cells];
        for ((o, &ux), &uy) in dst.iter_mut().zip(&geom.ux).zip(&geom.uy) {
            // Out-of-range cells have ux = uy = 0 and are masked below.
            // cos(phi - theta) <= 1, but its rounded form can exceed 1 by an ulp: keep maps in [0, 1]
            let v = exp_f32(kc * ux + ks * uy - k).min(1.0);
            let inside = ux != 0.0 || uy != 0.0;
            let v = if inside { v } else { 0.0 };
            *o = o.max(v);
        }
    }
}

//! Shared helpers of the field's integration tests: a direct (non-recursive) evaluation of the
//! evidence of every bearing from the pose it was observed at.
#![allow(dead_code)]

use bev_field::{render::cell_center, FieldConfig};

/// One recorded observation: robot pose in the odom frame and the robot-frame bearing.
#[derive(Clone, Copy, Debug)]
pub struct Obs {
    pub pose: (f64, f64, f64),
    pub theta: f64,
    pub kappa: f64,
}

/// Log-odds at world point (x, y) from evaluating every observation directly (no decay).
pub fn direct_at(cfg: &FieldConfig, obs: &[Obs], x: f64, y: f64) -> f64 {
    let w = cfg.effective_sample_factor;
    let mut l = cfg.prior;
    for o in obs {
        let (px, py, yaw) = o.pose;
        let (dx, dy) = (x - px, y - py);
        let r = dx.hypot(dy);
        let k = w * o.kappa;
        if r >= cfg.min_range && r <= cfg.max_range && r > 0.0 {
            let phi = dy.atan2(dx);
            l += k * ((phi - (o.theta + yaw)).cos() - 1.0);
        } else {
            l -= k;
        }
    }
    l.clamp(cfg.clamp_min, cfg.clamp_max)
}

/// World position of robot-centric view cell (ix, iy) seen from `pose`.
pub fn view_cell_world(
    cfg: &FieldConfig,
    pose: (f64, f64, f64),
    ix: usize,
    iy: usize,
) -> (f64, f64) {
    let n = cfg.size;
    let (xr, yr) = (
        cell_center(ix, n, cfg.resolution),
        cell_center(iy, n, cfg.resolution),
    );
    let (s, c) = pose.2.sin_cos();
    (pose.0 + c * xr - s * yr, pose.1 + s * xr + c * yr)
}

/// Robot-frame bearing of world point (x, y) from `pose`.
pub fn bearing_from(pose: (f64, f64, f64), x: f64, y: f64) -> f64 {
    (y - pose.1).atan2(x - pose.0) - pose.2
}

/// Express world point (x, y) in the robot frame at `pose`.
pub fn to_robot(pose: (f64, f64, f64), x: f64, y: f64) -> (f64, f64) {
    let (s, c) = pose.2.sin_cos();
    let (dx, dy) = (x - pose.0, y - pose.1);
    (c * dx + s * dy, -s * dx + c * dy)
}

/// Express robot-frame point at `pose` in the world.
pub fn to_world(pose: (f64, f64, f64), x: f64, y: f64) -> (f64, f64) {
    let (s, c) = pose.2.sin_cos();
    (pose.0 + c * x - s * y, pose.1 + s * x + c * y)
}

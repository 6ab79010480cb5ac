//! [`BevField`]: the recursive Bayesian BEV belief (paper Sec. III-B, DESIGN.md section 6).

use nalgebra::{Isometry2, Vector2};

use crate::config::{Channel, FieldConfig};
use crate::error::{check_finite, FieldError, Result};
use crate::raymap::{ray_maps, ViewGeometry};
use crate::readout::{posterior, readout, Readout};
use crate::render::render;
use crate::store::{LinearEvidence, Store};

/// One bearing observation in the robot frame at the current pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bearing {
    /// Direction of arrival, atan2(y, x) in the robot frame, radians.
    pub theta: f64,
    /// Von Mises concentration (>= 0); see [`FieldConfig::kappa_for_strength`].
    pub kappa: f64,
    pub channel: Channel,
}

impl Bearing {
    pub fn new(theta: f64, kappa: f64, channel: Channel) -> Bearing {
        Bearing {
            theta,
            kappa,
            channel,
        }
    }
}

/// The belief field.
///
/// * `predict(dx, dy, dyaw, dt)` composes the odometry increment onto the pose and decays all
///   evidence by rho = 0.5^(dt / half_life). The evidence itself is stored in an odometry-aligned
///   grid that only ever scrolls by whole cells, so motion is exact.
/// * `observe(bearings)` adds w * kappa * (cos(phi(q) - theta) - 1) for every bearing, with phi(q)
///   the bearing of cell q from the exact current pose and w the effective-sample factor; all
///   bearings of a channel are fused into one pass over the cells.
/// * The robot-centric view (`view`, `readouts`) is rendered once after changes.
///
/// Unobserved level: a cell that scrolls into the store (or lies outside the sensing annulus when a
/// bearing arrives) has no bearing information. It gets the channel's unobserved level U_c, the
/// log-likelihood a cell of unknown bearing receives on average: each bearing adds its mean
/// evidence -w * kappa to U_c (the mean of cos over a uniform angle is 0), and U_c decays with the
/// grid. Entering cells therefore never outweigh observed ones (a fill of 0 would, since evidence
/// is <= 0).
pub struct BevField {
    cfg: FieldConfig,
    pose: Isometry2<f64>,
    store: Store,
    unobserved: [f64; 3],
    view_geom: ViewGeometry,
    view: Vec<f32>,
    readouts: [Readout; 3],
    dirty: bool,
    ticks: u64,
}

impl BevField {
    pub fn new(cfg: FieldConfig) -> Result<BevField> {
        cfg.validate()?;
        let n = cfg.size;
        let m = cfg.store_size();
        let store = Store::new(
            m,
            cfg.resolution,
            cfg.prior as f32,
            cfg.min_range,
            cfg.max_range,
            cfg.parallel_min_cells,
        );
        let view_geom = ViewGeometry::new(n, cfg.resolution, cfg.min_range, cfg.max_range);
        let empty = readout(&vec![cfg.prior as f32; n * n], n, cfg.resolution);
        let mut f = BevField {
            unobserved: [cfg.prior; 3],
            pose: Isometry2::identity(),
            store,
            view_geom,
            view: vec![cfg.prior as f32; Channel::COUNT * n * n],
            readouts: [empty; 3],
            dirty: true,
            ticks: 0,
            cfg,
        };
        f.render();
        Ok(f)
    }

    pub fn config(&self) -> &FieldConfig {
        &self.cfg
    }

    /// Robot pose in the odometry frame the field started in: (x, y, yaw).
    pub fn pose(&self) -> (f64, f64, f64) {
        let t = self.pose.translation.vector;
        (t.x, t.y, self.pose.rotation.angle())
    }

    /// Number of predict steps so far.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Per-channel unobserved level U_c (see the type docs).
    pub fn unobserved_level(&self) -> [f64; 3] {
        self.unobserved
    }

    /// Forget everything and put the robot back at the origin.
    pub fn reset(&mut self) {
        self.pose = Isometry2::identity();
        self.unobserved = [self.cfg.prior; 3];
        self.store.reset(0.0, 0.0, self.cfg.prior as f32);
        self.ticks = 0;
        self.dirty = true;
    }

    /// Predict step: move by the odometry increment (dx, dy, dyaw), given in the previous robot
    /// frame, over `dt` seconds, and decay the evidence.
    pub fn predict(&mut self, dx: f64, dy: f64, dyaw: f64, dt: f64) -> Result<()> {
        check_finite("dx", dx)?;
        check_finite("dy", dy)?;
        check_finite("dyaw", dyaw)?;
        check_finite("dt", dt)?;
        if dt < 0.0 {
            return Err(FieldError::InvalidInput {
                field: "dt".into(),
                value: dt.to_string(),
                reason: "must be >= 0",
            });
        }
        self.pose *= Isometry2::new(Vector2::new(dx, dy), dyaw);
        let rho = self.cfg.decay(dt);
        if rho != 1.0 {
            self.store.decay(rho as f32);
            for u in &mut self.unobserved {
                *u *= rho;
            }
        }
        let (x, y, _) = self.pose();
        self.store.follow(x, y, self.fill());
        self.ticks += 1;
        self.dirty = true;
        Ok(())
    }

    fn fill(&self) -> [f32; 3] {
        [
            self.unobserved[0] as f32,
            self.unobserved[1] as f32,
            self.unobserved[2] as f32,
        ]
    }

    /// Validate a batch of bearings; the error names the index and the bad value.
    pub fn check_bearings(bearings: &[Bearing]) -> Result<()> {
        for (i, b) in bearings.iter().enumerate() {
            check_finite(format!("theta[{i}]"), b.theta)?;
            check_finite(format!("kappa[{i}]"), b.kappa)?;
            if b.kappa < 0.0 {
                return Err(FieldError::InvalidInput {
                    field: format!("kappa[{i}]"),
                    value: b.kappa.to_string(),
                    reason: "must be >= 0",
                });
            }
        }
        Ok(())
    }

    /// Update step: fold in a batch of bearings seen from the current pose.
    pub fn observe(&mut self, bearings: &[Bearing]) -> Result<()> {
        Self::check_bearings(bearings)?;
        let w = self.cfg.effective_sample_factor;
        let yaw = self.pose.rotation.angle();
        let mut ev = [LinearEvidence::default(); 3];
        for b in bearings {
            if b.kappa == 0.0 {
                continue;
            }
            let (s, c) = (b.theta + yaw).sin_cos();
            let k = w * b.kappa;
            let e = &mut ev[b.channel.index()];
            e.a += k * c;
            e.b += k * s;
            e.k += k;
        }
        let (lo, hi) = (self.cfg.clamp_min, self.cfg.clamp_max);
        for (u, e) in self.unobserved.iter_mut().zip(&ev) {
            *u = (*u - e.k).clamp(lo, hi);
        }
        let (x, y, _) = self.pose();
        self.store.add_evidence(x, y, &ev, lo as f32, hi as f32);
        self.dirty = true;
        Ok(())
    }

    /// Render the robot-centric view and its readouts if anything changed since the last render.
    pub fn render(&mut self) {
        if !self.dirty {
            return;
        }
        let n = self.cfg.size;
        let fill = self.fill();
        render(&self.store, n, self.pose(), fill, &mut self.view);
        let cells = n * n;
        for c in 0..Channel::COUNT {
            self.readouts[c] = readout(
                &self.view[c * cells..(c + 1) * cells],
                n,
                self.cfg.resolution,
            );
        }
        self.dirty = false;
    }

    /// Robot-centric log-odds, `[channel][iy][ix]` (see [`crate::render`] for the cell layout).
    pub fn view(&mut self) -> &[f32] {
        self.render();
        &self.view
    }

    /// The view as last rendered, without rendering (for zero-copy access).
    pub fn view_buffer(&self) -> &[f32] {
        &self.view
    }

    /// Whether `view_buffer` is stale.
    pub fn is_dirty(&self) -> bool {
        self.dirty
    }

    /// Readouts of the three channels (agnostic, attract, neutral).
    pub fn readouts(&mut self) -> [Readout; 3] {
        self.render();
        self.readouts
    }

    /// Softmax posterior of one channel over the robot-centric grid.
    pub fn posterior(&mut self, channel: Channel) -> Vec<f32> {
        self.render();
        let cells = self.cfg.size * self.cfg.size;
        let c = channel.index();
        let mut out = vec![0f32; cells];
        posterior(&self.view[c * cells..(c + 1) * cells], &mut out);
        out
    }

    /// Instantaneous ray maps of a batch of bearings on the robot-centric grid, `[3][N][N]` in [0, 1].
    pub fn ray_maps(&self, bearings: &[Bearing]) -> Result<Vec<f32>> {
        Self::check_bearings(bearings)?;
        let mut out = vec![0f32; Channel::COUNT * self.cfg.size * self.cfg.size];
        ray_maps(&self.view_geom, bearings, &mut out);
        Ok(out)
    }

    /// The odometry-aligned store of one channel: (values `[j][i]`, cells per side, world x and y of
    /// cell (0, 0)'s centre). Exposed for tests and diagnostics.
    pub fn store_grid(&self, channel: Channel) -> (&[f32], usize, f64, f64) {
        (
            self.store.channel(channel.index()),
            self.store.m,
            self.store.col_x(0),
            self.store.row_y(0),
        )
    }
}

//! Field configuration: grid geometry, evidence model, decay and clamping.

use crate::error::{FieldError, Result};

/// The three BEV channels of DESIGN.md section 6.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Channel {
    /// Untracked SSL potentials, no semantic role.
    Agnostic = 0,
    /// Tracked SST bearings whose source has the ATTRACT role.
    Attract = 1,
    /// Tracked SST bearings whose source has the NEUTRAL role.
    Neutral = 2,
}

impl Channel {
    pub const COUNT: usize = 3;
    pub const ALL: [Channel; 3] = [Channel::Agnostic, Channel::Attract, Channel::Neutral];

    pub fn index(self) -> usize {
        self as usize
    }

    pub fn name(self) -> &'static str {
        match self {
            Channel::Agnostic => "agnostic",
            Channel::Attract => "attract",
            Channel::Neutral => "neutral",
        }
    }

    pub fn from_index(index: i64) -> Result<Channel> {
        match index {
            0 => Ok(Channel::Agnostic),
            1 => Ok(Channel::Attract),
            2 => Ok(Channel::Neutral),
            _ => Err(FieldError::InvalidInput {
                field: "channel".into(),
                value: index.to_string(),
                reason: "must be 0 (agnostic), 1 (attract) or 2 (neutral)",
            }),
        }
    }
}

/// Configuration of a [`crate::BevField`]. Defaults follow DESIGN.md section 6.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldConfig {
    /// Cells per side of the robot-centric view (N x N).
    pub size: usize,
    /// Cell edge length in metres.
    pub resolution: f64,
    /// Concentration for the weakest accepted detection (strength at `strength_floor`).
    pub kappa_min: f64,
    /// Concentration for a detection of strength 1 (energy or activity).
    pub kappa_max: f64,
    /// Strength (SSL energy or SST activity, 0..1) at or below which a detection carries no evidence.
    pub strength_floor: f64,
    /// Evidence half-life in seconds (`f64::INFINITY` disables decay).
    pub half_life_s: f64,
    /// Lower log-odds clamp (evidence is a log-likelihood <= 0).
    pub clamp_min: f64,
    /// Upper log-odds clamp.
    pub clamp_max: f64,
    /// Initial log-odds of every cell.
    pub prior: f64,
    /// Cells closer than this to the robot get no bearing information (only the unobserved level).
    pub min_range: f64,
    /// Cells farther than this from the robot get no bearing information.
    pub max_range: f64,
    /// Effective-sample factor in (0, 1]: each observation's log-likelihood is scaled by it, because
    /// successive 10 Hz bearings of one track are strongly correlated (DESIGN.md section 6).
    pub effective_sample_factor: f64,
    /// Grids with at least this many stored cells use rayon for the per-cell passes.
    pub parallel_min_cells: usize,
}

impl Default for FieldConfig {
    fn default() -> Self {
        FieldConfig {
            size: 128,
            resolution: 0.125,
            kappa_min: 8.0,
            kappa_max: 130.0,
            strength_floor: 0.1,
            half_life_s: 8.0,
            clamp_min: -60.0,
            clamp_max: 60.0,
            prior: 0.0,
            min_range: 0.3,
            max_range: 12.0,
            effective_sample_factor: 0.5,
            parallel_min_cells: 1 << 20,
        }
    }
}

fn bad<T>(field: &'static str, value: impl ToString, reason: &'static str) -> Result<T> {
    Err(FieldError::InvalidConfig {
        field,
        value: value.to_string(),
        reason,
    })
}

impl FieldConfig {
    /// Check every value; the error names the first bad field and its value.
    pub fn validate(&self) -> Result<()> {
        let finite = [
            ("resolution", self.resolution),
            ("kappa_min", self.kappa_min),
            ("kappa_max", self.kappa_max),
            ("strength_floor", self.strength_floor),
            ("clamp_min", self.clamp_min),
            ("clamp_max", self.clamp_max),
            ("prior", self.prior),
            ("min_range", self.min_range),
            ("max_range", self.max_range),
            ("effective_sample_factor", self.effective_sample_factor),
        ];
        for (name, v) in finite {
            if !v.is_finite() {
                return bad(name, v, "must be finite");
            }
        }
        if self.size < 8 || self.size > 4096 {
            return bad("size", self.size, "must be in [8, 4096]");
        }
        if self.resolution <= 0.0 {
            return bad("resolution", self.resolution, "must be > 0");
        }
        if self.kappa_min < 0.0 {
            return bad("kappa_min", self.kappa_min, "must be >= 0");
        }
        if self.kappa_max < self.kappa_min {
            return bad("kappa_max", self.kappa_max, "must be >= kappa_min");
        }
        if !(0.0..1.0).contains(&self.strength_floor) {
            return bad("strength_floor", self.strength_floor, "must be in [0, 1)");
        }
        if self.half_life_s.is_nan() || self.half_life_s <= 0.0 {
            return bad(
                "half_life_s",
                self.half_life_s,
                "must be > 0 (inf disables decay)",
            );
        }
        if self.clamp_min >= 0.0 {
            return bad("clamp_min", self.clamp_min, "must be < 0");
        }
        if self.clamp_max <= self.clamp_min {
            return bad("clamp_max", self.clamp_max, "must be > clamp_min");
        }
        if self.prior < self.clamp_min || self.prior > self.clamp_max {
            return bad(
                "prior",
                self.prior,
                "must lie within [clamp_min, clamp_max]",
            );
        }
        if self.min_range < 0.0 {
            return bad("min_range", self.min_range, "must be >= 0");
        }
        if self.max_range <= self.min_range {
            return bad("max_range", self.max_range, "must be > min_range");
        }
        if self.effective_sample_factor <= 0.0 || self.effective_sample_factor > 1.0 {
            return bad(
                "effective_sample_factor",
                self.effective_sample_factor,
                "must be in (0, 1]",
            );
        }
        Ok(())
    }

    /// Concentration for a detection of the given strength (SSL energy E or SST activity, 0..1):
    /// 0 at or below `strength_floor`, then linear from `kappa_min` to `kappa_max` at strength 1.
    pub fn kappa_for_strength(&self, strength: f64) -> f64 {
        if strength.is_nan() || strength <= self.strength_floor {
            return 0.0;
        }
        let s = ((strength - self.strength_floor) / (1.0 - self.strength_floor)).min(1.0);
        self.kappa_min + (self.kappa_max - self.kappa_min) * s
    }

    /// Decay factor rho = 0.5^(dt / half_life) for an interval of `dt` seconds.
    pub fn decay(&self, dt: f64) -> f64 {
        if self.half_life_s.is_infinite() {
            1.0
        } else {
            0.5f64.powf(dt / self.half_life_s)
        }
    }

    /// Cells per side of the odometry-aligned store: large enough that the rotated robot-centric
    /// view (whose corners reach N*sqrt(2)/2 cells from the robot) always lies inside it.
    pub fn store_size(&self) -> usize {
        let n = (self.size as f64 * std::f64::consts::SQRT_2).ceil() as usize + 4;
        n + (n & 1)
    }
}

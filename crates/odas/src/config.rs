//! Configuration of the ODAS link: time base, geometry and flag thresholds.
use crate::error::{OdasError, Result};

/// Rigid transform from the ODAS array frame to `base_link` (x forward, y left, z up).
///
/// `translation` is the array centre in `base_link` (metres); the rotation is roll, pitch, yaw
/// (radians, applied as Rz(yaw) * Ry(pitch) * Rx(roll)). ODAS reports far-field unit directions,
/// so only the rotation changes a direction; the translation is the origin of the rays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extrinsic {
    pub translation: [f64; 3],
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
}

impl Extrinsic {
    /// The identity transform (array frame = base frame).
    pub const IDENTITY: Extrinsic = Extrinsic {
        translation: [0.0; 3],
        roll: 0.0,
        pitch: 0.0,
        yaw: 0.0,
    };

    /// The paper's robot: array centre 0.25 m behind and 0.30 m above `base_link`, yaw 180 deg.
    pub fn paper_robot() -> Self {
        Extrinsic {
            translation: [-0.25, 0.0, 0.30],
            roll: 0.0,
            pitch: 0.0,
            yaw: std::f64::consts::PI,
        }
    }

    /// Row-major rotation matrix array -> base.
    pub fn rotation(&self) -> [[f64; 3]; 3] {
        let (sr, cr) = self.roll.sin_cos();
        let (sp, cp) = self.pitch.sin_cos();
        let (sy, cy) = self.yaw.sin_cos();
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    }
}

impl Default for Extrinsic {
    fn default() -> Self {
        Extrinsic::paper_robot()
    }
}

/// How ODAS messages become times, bearings and flags.
#[derive(Debug, Clone, PartialEq)]
pub struct OdasConfig {
    /// ODAS hop size in samples (`general.size.hopSize`), 128 by default.
    pub hop_size: u32,
    /// ODAS processing rate in Hz (`general.samplerate.mu`), 16000 by default.
    pub sample_rate: f64,
    /// Largest message the parser buffers before giving up on it (bytes).
    pub max_message_bytes: usize,
    /// Array-to-base extrinsic.
    pub extrinsic: Extrinsic,
    /// Directions with base-frame elevation above this (radians) are flagged near-vertical.
    pub near_vertical_elevation: f64,
    /// SST slots with activity below this are flagged inactive.
    pub min_activity: f64,
    /// SSL potentials with energy below this are flagged inactive.
    pub min_energy: f64,
    /// The listener drops a message whose `timeStamp` is more than this many seconds ahead of the
    /// last one it accepted on that stream (ODAS stamps every hop, one after the other; a restart
    /// starts again near 1, which is always accepted).
    pub max_timestamp_jump_s: f64,
}

impl Default for OdasConfig {
    fn default() -> Self {
        OdasConfig {
            hop_size: 128,
            sample_rate: 16000.0,
            max_message_bytes: 64 * 1024,
            extrinsic: Extrinsic::paper_robot(),
            near_vertical_elevation: 70f64.to_radians(),
            min_activity: 0.5,
            min_energy: 0.15,
            max_timestamp_jump_s: 60.0,
        }
    }
}

impl OdasConfig {
    /// Checks every field; the error names the field and the bad value.
    pub fn validate(&self) -> Result<()> {
        if self.hop_size == 0 {
            return OdasError::config("hop_size", self.hop_size, "must be positive");
        }
        if !(self.sample_rate.is_finite() && self.sample_rate > 0.0) {
            return OdasError::config(
                "sample_rate",
                self.sample_rate,
                "must be positive and finite",
            );
        }
        if self.max_message_bytes < 64 {
            return OdasError::config(
                "max_message_bytes",
                self.max_message_bytes,
                "must be at least 64",
            );
        }
        let e = &self.extrinsic;
        for (field, v) in [
            ("extrinsic.roll", e.roll),
            ("extrinsic.pitch", e.pitch),
            ("extrinsic.yaw", e.yaw),
        ] {
            if !v.is_finite() {
                return OdasError::config(field, v, "must be finite");
            }
        }
        if e.translation.iter().any(|v| !v.is_finite()) {
            return OdasError::config(
                "extrinsic.translation",
                format!("{:?}", e.translation),
                "must be finite",
            );
        }
        if !(self.near_vertical_elevation.is_finite()) {
            return OdasError::config(
                "near_vertical_elevation",
                self.near_vertical_elevation,
                "must be finite",
            );
        }
        if !self.min_activity.is_finite() {
            return OdasError::config("min_activity", self.min_activity, "must be finite");
        }
        if !self.min_energy.is_finite() {
            return OdasError::config("min_energy", self.min_energy, "must be finite");
        }
        if !(self.max_timestamp_jump_s.is_finite() && self.max_timestamp_jump_s > 0.0) {
            return OdasError::config(
                "max_timestamp_jump_s",
                self.max_timestamp_jump_s,
                "must be positive and finite",
            );
        }
        Ok(())
    }

    /// `max_timestamp_jump_s` in hops (at least 1).
    pub fn max_timestamp_jump(&self) -> u64 {
        let hops = (self.max_timestamp_jump_s * self.sample_rate / self.hop_size as f64).ceil();
        if hops >= u64::MAX as f64 {
            u64::MAX
        } else {
            (hops as u64).max(1)
        }
    }

    /// Seconds of an ODAS `timeStamp` (a hop index): t = timeStamp * hop / fs.
    pub fn time_of(&self, timestamp: u64) -> f64 {
        timestamp as f64 * self.hop_size as f64 / self.sample_rate
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validate_names_the_bad_field_and_value() {
        assert!(OdasConfig::default().validate().is_ok());
        let e = OdasConfig {
            sample_rate: -1.0,
            ..Default::default()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("sample_rate = -1"), "{e}");
        let e = OdasConfig {
            hop_size: 0,
            ..Default::default()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("hop_size = 0"), "{e}");
        let bad = Extrinsic {
            yaw: f64::NAN,
            ..Extrinsic::paper_robot()
        };
        let e = OdasConfig {
            extrinsic: bad,
            ..Default::default()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("extrinsic.yaw = NaN"), "{e}");
        let e = OdasConfig {
            max_timestamp_jump_s: 0.0,
            ..Default::default()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("max_timestamp_jump_s = 0"), "{e}");
    }

    #[test]
    fn max_timestamp_jump_is_in_hops() {
        let c = OdasConfig::default();
        assert_eq!(c.max_timestamp_jump(), 7500); // 60 s at 125 hops/s
        let tiny = OdasConfig {
            max_timestamp_jump_s: 1e-9,
            ..Default::default()
        };
        assert_eq!(tiny.max_timestamp_jump(), 1);
        let huge = OdasConfig {
            max_timestamp_jump_s: 1e300,
            ..Default::default()
        };
        assert_eq!(huge.max_timestamp_jump(), u64::MAX);
    }

    #[test]
    fn rotation_is_orthonormal() {
        let r = Extrinsic {
            roll: 0.3,
            pitch: -0.7,
            yaw: 2.0,
            translation: [0.0; 3],
        }
        .rotation();
        for i in 0..3 {
            for j in 0..3 {
                let dot: f64 = (0..3).map(|k| r[i][k] * r[j][k]).sum();
                assert!((dot - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
            }
        }
    }
}

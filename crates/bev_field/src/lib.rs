//! # bev_field
//!
//! The robot-centric Bayesian bird's-eye-view belief field of AcousticDiffusion (paper Sec. III-B,
//! DESIGN.md section 6), as a pure Rust core (no Python). Bearing-only direction-of-arrival
//! evidence, seen from moving poses, accumulates as von Mises log-likelihoods; odometry moves the
//! belief exactly; softmax readouts give the source centroid, spread and confidence.
//!
//! ```
//! use bev_field::{BevField, Bearing, Channel, FieldConfig};
//! let mut field = BevField::new(FieldConfig::default()).unwrap();
//! // the robot drives sideways past a source 4 m ahead
//! for k in 0..30 {
//!     let y = -1.5 + 0.1 * k as f64;
//!     let theta = (0.0 - y).atan2(4.0);
//!     field.observe(&[Bearing::new(theta, 100.0, Channel::Attract)]).unwrap();
//!     field.predict(0.0, 0.1, 0.0, 0.1).unwrap();
//! }
//! let r = field.readouts()[Channel::Attract.index()];
//! assert!(r.range > 2.0 && r.range < 6.0);
//! ```

pub mod config;
pub mod error;
pub mod fastmath;
mod field;
mod raymap;
pub mod readout;
pub mod render;
mod simd;
mod store;
pub mod warp;

pub use config::{Channel, FieldConfig};
pub use error::{FieldError, Result};
pub use field::{Bearing, BevField};
pub use readout::Readout;
pub use warp::warp_grid;

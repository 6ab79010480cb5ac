//! The one error type of the field crate.

use thiserror::Error;

/// Everything that can go wrong in `bev_field`. Messages name the field and the offending value.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FieldError {
    /// A configuration value is out of its valid range.
    #[error("invalid field config: `{field}` = {value}: {reason}")]
    InvalidConfig {
        field: &'static str,
        value: String,
        reason: &'static str,
    },
    /// An input value is NaN or infinite.
    #[error("non-finite input: `{field}` = {value}")]
    NonFinite { field: String, value: f64 },
    /// An input value is finite but not allowed.
    #[error("invalid input: `{field}` = {value}: {reason}")]
    InvalidInput {
        field: String,
        value: String,
        reason: &'static str,
    },
    /// Arrays that must have matching shapes do not.
    #[error("shape mismatch: {what}: expected {expected}, got {got}")]
    Shape {
        what: &'static str,
        expected: usize,
        got: usize,
    },
}

pub type Result<T> = std::result::Result<T, FieldError>;

/// Reject NaN and infinities, naming the field.
pub(crate) fn check_finite(field: impl Into<String>, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(FieldError::NonFinite {
            field: field.into(),
            value,
        })
    }
}

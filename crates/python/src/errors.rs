//! Python exception classes for the Rust cores (one class per core error enum, polars style).
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};

create_exception!(
    _core,
    AcousticDiffusionError,
    PyException,
    "Base class of every error raised by the compiled core."
);
create_exception!(
    _core,
    FieldError,
    PyValueError,
    "Invalid BEV field configuration or input (bev_field::FieldError)."
);

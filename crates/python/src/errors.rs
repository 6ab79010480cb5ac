//! Python exception classes for the Rust cores (one class per core error enum, polars style).
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::PyErr;
create_exception!(
    _core,
    FieldError,
    PyValueError,
    "Invalid BEV field configuration or input (bev_field::FieldError)."
);

create_exception!(
    _core,
    OdasError,
    PyException,
    "ODAS link error (odas::OdasError): bad config, unreadable capture, socket failure; the message names the value, field or byte offset."
);

create_exception!(
    _core,
    OdasConfigError,
    OdasError,
    "An invalid ODAS link or listener setting (odas::OdasError::Config); the message names the field and the value."
);

create_exception!(
    _core,
    OdasBindError,
    OdasError,
    "A listener port that cannot be bound: in use, not permitted or not a local address (odas::OdasError::Bind); the message names the port field and value."
);

/// Map the odas core's error enum to its Python class, per variant.
pub fn odas_err(e: odas::OdasError) -> PyErr {
    match e {
        odas::OdasError::Config { .. } => OdasConfigError::new_err(e.to_string()),
        odas::OdasError::Bind { .. } => OdasBindError::new_err(e.to_string()),
        _ => OdasError::new_err(e.to_string()),
    }
}

/// Map the field core's error enum to its Python class; the message names the field and value.
pub fn field_err(e: bev_field::FieldError) -> PyErr {
    FieldError::new_err(e.to_string())
}

create_exception!(
    _core,
    PlannerError,
    PyValueError,
    "Invalid planner input or configuration (planners::PlannerError): empty or mis-shaped costmap, start/goal outside the map, on a lethal cell or not finite, bad parameter; the message names the field and value."
);

/// Map the planners core's error enum to its Python class; the message names the field and value.
pub fn planner_err(e: planners::PlannerError) -> PyErr {
    PlannerError::new_err(e.to_string())
}

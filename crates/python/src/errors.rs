//! Python exception classes for the Rust cores (one class per core error enum and, where the kinds
//! differ, per variant, polars style). Config errors are `ValueError`s and I/O errors `OSError`s, so
//! `except ValueError` / `except OSError` catch them; `acousticdiffusion.errors` makes them public.
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple, PyType};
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
    "ODAS link error (odas::OdasError), the base of OdasConfigError (ValueError), OdasParseError (ValueError), OdasBindError and OdasIoError (OSError); the message names the value, field or byte offset."
);

/// The kinds of `odas::OdasError`, each with its Python class below `OdasError`.
#[derive(Clone, Copy)]
pub enum OdasKind {
    /// `OdasConfigError(OdasError, ValueError)`: an invalid config value or argument.
    Config,
    /// `OdasParseError(OdasError, ValueError)`: malformed, oversized, truncated or stray input.
    Parse,
    /// `OdasBindError(OdasError, OSError)`: a listener port that cannot be bound.
    Bind,
    /// `OdasIoError(OdasError, OSError)`: a file or socket error.
    Io,
}

static ODAS_CONFIG_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static ODAS_PARSE_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static ODAS_BIND_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();
static ODAS_IO_ERROR: PyOnceLock<Py<PyType>> = PyOnceLock::new();

/// `class name(*bases)` made by Python's `type()`: pyo3's exception macro takes one base, and a
/// variant class is both the crate's class and the builtin kind.
fn subclass(
    py: Python<'_>,
    name: &str,
    doc: &str,
    bases: &[Bound<'_, PyType>],
) -> PyResult<Py<PyType>> {
    let ns = PyDict::new(py);
    ns.set_item("__doc__", doc)?;
    ns.set_item("__module__", "acousticdiffusion._core")?;
    let t = py
        .get_type::<PyType>()
        .call1((name, PyTuple::new(py, bases)?, ns))?;
    Ok(t.cast_into::<PyType>()?.unbind())
}

/// The Python class of one kind of ODAS error (made once per interpreter).
pub fn odas_class(py: Python<'_>, kind: OdasKind) -> PyResult<Bound<'_, PyType>> {
    let base = py.get_type::<OdasError>();
    let (cell, name, doc, builtin) = match kind {
        OdasKind::Config => (
            &ODAS_CONFIG_ERROR,
            "OdasConfigError",
            "An invalid ODAS config value or argument (odas::OdasError::Config); a ValueError.",
            py.get_type::<PyValueError>(),
        ),
        OdasKind::Parse => (
            &ODAS_PARSE_ERROR,
            "OdasParseError",
            "Malformed ODAS input: a bad message, one over the size cap, stray bytes, a truncated stream, audio that is not whole hops, an implausible timeStamp or bytes of a waiting connection (odas::OdasError::Parse and its kin); a ValueError.",
            py.get_type::<PyValueError>(),
        ),
        OdasKind::Bind => (
            &ODAS_BIND_ERROR,
            "OdasBindError",
            "A listener port that cannot be bound: in use, not permitted or not a local address (odas::OdasError::Bind); an OSError naming the port field and value.",
            py.get_type::<PyOSError>(),
        ),
        OdasKind::Io => (
            &ODAS_IO_ERROR,
            "OdasIoError",
            "A file or socket error on the ODAS link (odas::OdasError::Io); an OSError.",
            py.get_type::<PyOSError>(),
        ),
    };
    let t = cell.get_or_try_init(py, || subclass(py, name, doc, &[base, builtin]))?;
    Ok(t.bind(py).clone())
}

fn odas_kind_err(kind: OdasKind, msg: String) -> PyErr {
    Python::attach(|py| match odas_class(py, kind) {
        Ok(t) => PyErr::from_type(t, msg),
        Err(e) => e,
    })
}

/// An invalid config value or argument of the ODAS bindings (`OdasConfigError`).
pub fn odas_config_error(msg: impl Into<String>) -> PyErr {
    odas_kind_err(OdasKind::Config, msg.into())
}

/// Map the odas core's error enum to its Python class, per variant.
pub fn odas_err(e: odas::OdasError) -> PyErr {
    let kind = match &e {
        odas::OdasError::Config { .. } => OdasKind::Config,
        odas::OdasError::Bind { .. } => OdasKind::Bind,
        odas::OdasError::Io { .. } => OdasKind::Io,
        odas::OdasError::Parse { .. }
        | odas::OdasError::MessageTooLarge { .. }
        | odas::OdasError::Garbage { .. }
        | odas::OdasError::Truncated { .. }
        | odas::OdasError::Audio { .. }
        | odas::OdasError::TimestampJump { .. }
        | odas::OdasError::Unread { .. } => OdasKind::Parse,
    };
    odas_kind_err(kind, e.to_string())
}

/// Add `OdasError` and its variant classes to the module.
pub fn register_odas(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("OdasError", py.get_type::<OdasError>())?;
    for (name, kind) in [
        ("OdasConfigError", OdasKind::Config),
        ("OdasParseError", OdasKind::Parse),
        ("OdasBindError", OdasKind::Bind),
        ("OdasIoError", OdasKind::Io),
    ] {
        m.add(name, odas_class(py, kind)?)?;
    }
    Ok(())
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

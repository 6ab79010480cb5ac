//! `acousticdiffusion._core`: the one pyo3 crate, thin bindings of the pure Rust cores.
use pyo3::prelude::*;

mod errors;
mod field;
mod odas;
mod planners;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    field::register(m)?;
    odas::register(m)?;
    planners::register(m)?;
    Ok(())
}

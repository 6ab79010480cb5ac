//! Bindings of `bev_field`: `BevField`, `Readout`, `warp_grid`, `field_config_defaults`.

use bev_field::{Bearing, BevField, Channel, FieldConfig, Readout};
use numpy::ndarray::{ArrayView2, ArrayView3};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{field_err, FieldError};

/// Build the core config from optional keyword values (None keeps the default).
macro_rules! config_from {
    ($($name:ident: $ty:ty),* $(,)?) => {
        #[allow(clippy::too_many_arguments)]
        fn make_config($($name: Option<$ty>),*) -> FieldConfig {
            let mut cfg = FieldConfig::default();
            $(if let Some(v) = $name { cfg.$name = v; })*
            cfg
        }

        fn config_dict<'py>(py: Python<'py>, cfg: &FieldConfig) -> PyResult<Bound<'py, PyDict>> {
            let d = PyDict::new(py);
            $(d.set_item(stringify!($name), cfg.$name.clone())?;)*
            Ok(d)
        }
    };
}

config_from!(
    size: usize,
    resolution: f64,
    kappa_min: f64,
    kappa_max: f64,
    strength_floor: f64,
    half_life_s: f64,
    clamp_min: f64,
    clamp_max: f64,
    prior: f64,
    min_range: f64,
    max_range: f64,
    effective_sample_factor: f64,
    parallel_min_cells: usize,
);

/// The defaults of every `BevField` keyword, as a dict.
#[pyfunction]
pub fn field_config_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    config_dict(py, &FieldConfig::default())
}

/// Softmax readout of one channel.
#[pyclass(
    name = "Readout",
    module = "acousticdiffusion._core",
    frozen,
    skip_from_py_object
)]
#[derive(Clone)]
pub struct PyReadout(Readout);

#[pymethods]
impl PyReadout {
    /// Posterior mean (x, y) in the robot frame, metres.
    #[getter]
    fn centroid(&self) -> (f64, f64) {
        (self.0.centroid[0], self.0.centroid[1])
    }
    /// Posterior covariance ((xx, xy), (xy, yy)), m^2.
    #[getter]
    fn covariance(&self) -> ((f64, f64), (f64, f64)) {
        let c = self.0.covariance;
        ((c[0][0], c[0][1]), (c[1][0], c[1][1]))
    }
    #[getter]
    fn confidence(&self) -> f64 {
        self.0.confidence
    }
    #[getter]
    fn entropy(&self) -> f64 {
        self.0.entropy
    }
    #[getter]
    fn peak(&self) -> f64 {
        self.0.peak
    }
    #[getter]
    fn bearing(&self) -> f64 {
        self.0.bearing
    }
    #[getter]
    fn range(&self) -> f64 {
        self.0.range
    }
    fn __repr__(&self) -> String {
        format!(
            "Readout(centroid=({:.3}, {:.3}), bearing={:.4}, range={:.3}, confidence={:.3})",
            self.0.centroid[0], self.0.centroid[1], self.0.bearing, self.0.range, self.0.confidence
        )
    }
}

/// Any 1-D array-like (list, float32 array, scalar) as a contiguous array of `dtype`.
fn as_array1<'py, T: numpy::Element>(
    obj: &Bound<'py, PyAny>,
    dtype: &str,
    name: &str,
) -> PyResult<PyReadonlyArray1<'py, T>> {
    if let Ok(a) = obj.extract::<PyReadonlyArray1<'py, T>>() {
        return Ok(a);
    }
    let np = obj.py().import("numpy")?;
    let arr = np
        .call_method1("asarray", (obj, dtype))
        .and_then(|a| np.call_method1("atleast_1d", (a,)))
        .map_err(|e| {
            FieldError::new_err(format!("`{name}` must be a 1-D array of numbers: {e}"))
        })?;
    arr.extract::<PyReadonlyArray1<'py, T>>().map_err(|_| {
        FieldError::new_err(format!(
            "`{name}` must be 1-D, got shape {}",
            arr.getattr("shape")
                .map(|s| s.to_string())
                .unwrap_or_default()
        ))
    })
}

fn bearings(
    theta: &Bound<'_, PyAny>,
    kappa: &Bound<'_, PyAny>,
    channel: &Bound<'_, PyAny>,
) -> PyResult<Vec<Bearing>> {
    let theta = as_array1::<f64>(theta, "float64", "theta")?;
    let kappa = as_array1::<f64>(kappa, "float64", "kappa")?;
    let channel = as_array1::<i64>(channel, "int64", "channel")?;
    let (t, k, c) = (theta.as_array(), kappa.as_array(), channel.as_array());
    if k.len() != t.len() || c.len() != t.len() {
        return Err(FieldError::new_err(format!(
            "theta, kappa and channel must have equal lengths, got {}, {} and {}",
            t.len(),
            k.len(),
            c.len()
        )));
    }
    t.iter()
        .zip(k.iter())
        .zip(c.iter())
        .enumerate()
        .map(|(i, ((&theta, &kappa), &ch))| {
            let channel = Channel::from_index(ch).map_err(|_| {
                FieldError::new_err(format!(
                    "invalid input: `channel[{i}]` = {ch}: must be 0, 1 or 2"
                ))
            })?;
            Ok(Bearing {
                theta,
                kappa,
                channel,
            })
        })
        .collect()
}

/// The BEV belief field (see `bev_field::BevField`).
#[pyclass(name = "BevField", module = "acousticdiffusion._core")]
pub struct PyBevField {
    inner: BevField,
}

#[pymethods]
impl PyBevField {
    #[new]
    #[pyo3(signature = (*, size=None, resolution=None, kappa_min=None, kappa_max=None,
        strength_floor=None, half_life_s=None, clamp_min=None, clamp_max=None, prior=None,
        min_range=None, max_range=None, effective_sample_factor=None, parallel_min_cells=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        size: Option<usize>,
        resolution: Option<f64>,
        kappa_min: Option<f64>,
        kappa_max: Option<f64>,
        strength_floor: Option<f64>,
        half_life_s: Option<f64>,
        clamp_min: Option<f64>,
        clamp_max: Option<f64>,
        prior: Option<f64>,
        min_range: Option<f64>,
        max_range: Option<f64>,
        effective_sample_factor: Option<f64>,
        parallel_min_cells: Option<usize>,
    ) -> PyResult<Self> {
        let cfg = make_config(
            size,
            resolution,
            kappa_min,
            kappa_max,
            strength_floor,
            half_life_s,
            clamp_min,
            clamp_max,
            prior,
            min_range,
            max_range,
            effective_sample_factor,
            parallel_min_cells,
        );
        Ok(PyBevField {
            inner: BevField::new(cfg).map_err(field_err)?,
        })
    }

    /// The configuration in effect, as a dict.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        config_dict(py, self.inner.config())
    }

    #[getter]
    fn size(&self) -> usize {
        self.inner.config().size
    }

    #[getter]
    fn resolution(&self) -> f64 {
        self.inner.config().resolution
    }

    /// Robot pose (x, y, yaw) in the odometry frame the field started in.
    #[getter]
    fn pose(&self) -> (f64, f64, f64) {
        self.inner.pose()
    }

    #[getter]
    fn ticks(&self) -> u64 {
        self.inner.ticks()
    }

    /// Per-channel unobserved level (agnostic, attract, neutral).
    #[getter]
    fn unobserved_level(&self) -> (f64, f64, f64) {
        let u = self.inner.unobserved_level();
        (u[0], u[1], u[2])
    }

    fn reset(&mut self) {
        self.inner.reset()
    }

    /// Predict step: odometry increment (dx, dy, dyaw) in the previous robot frame, over dt s.
    fn predict(&mut self, py: Python<'_>, dx: f64, dy: f64, dyaw: f64, dt: f64) -> PyResult<()> {
        let inner = &mut self.inner;
        py.detach(|| inner.predict(dx, dy, dyaw, dt))
            .map_err(field_err)
    }

    /// Update step: bearings (rad, robot frame), concentrations and channels (0, 1, 2).
    fn observe(
        &mut self,
        py: Python<'_>,
        theta: &Bound<'_, PyAny>,
        kappa: &Bound<'_, PyAny>,
        channel: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let obs = bearings(theta, kappa, channel)?;
        let inner = &mut self.inner;
        py.detach(|| inner.observe(&obs)).map_err(field_err)
    }

    /// Concentration for a detection strength (SSL energy or SST activity).
    fn kappa_for_strength(&self, strength: f64) -> f64 {
        self.inner.config().kappa_for_strength(strength)
    }

    /// Render the robot-centric view and readouts now (otherwise done lazily).
    fn render(&mut self, py: Python<'_>) {
        let inner = &mut self.inner;
        py.detach(|| inner.render())
    }

    /// Zero-copy, read-only view of the robot-centric log-odds, shape (3, N, N), `[c, iy, ix]`.
    /// It aliases the field's buffer: later updates show through, copy it to keep a snapshot.
    fn view<'py>(slf: Bound<'py, Self>) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let py = slf.py();
        {
            let mut this = slf.borrow_mut();
            let inner = &mut this.inner;
            py.detach(|| inner.render());
        }
        let this = slf.borrow();
        let n = this.inner.config().size;
        let view = ArrayView3::from_shape((3, n, n), this.inner.view_buffer())
            .expect("view buffer has 3 * N * N cells");
        // SAFETY: the buffer is allocated once in BevField::new and never reallocated; the
        // container (this Python object) keeps it alive as long as the numpy array exists.
        let arr = unsafe { PyArray3::borrow_from_array(&view, slf.clone().into_any()) };
        arr.call_method1("setflags", (false,))?;
        Ok(arr)
    }

    /// Readouts of the three channels (agnostic, attract, neutral).
    fn readouts(&mut self, py: Python<'_>) -> Vec<PyReadout> {
        let inner = &mut self.inner;
        py.detach(|| inner.readouts())
            .into_iter()
            .map(PyReadout)
            .collect()
    }

    /// Readouts as a (3, 10) array: cx, cy, var_x, cov_xy, var_y, confidence, entropy, peak,
    /// bearing, range.
    fn readout_array<'py>(&mut self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let inner = &mut self.inner;
        let r = py.detach(|| inner.readouts());
        let flat: Vec<f64> = r.iter().flat_map(|x| x.to_vector()).collect();
        numpy::ndarray::Array2::from_shape_vec((3, Readout::LEN), flat)
            .expect("3 x LEN values")
            .into_pyarray(py)
    }

    /// Softmax posterior of one channel, shape (N, N).
    fn posterior<'py>(
        &mut self,
        py: Python<'py>,
        channel: i64,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let ch = Channel::from_index(channel).map_err(field_err)?;
        let n = self.inner.config().size;
        let inner = &mut self.inner;
        let p = py.detach(|| inner.posterior(ch));
        Ok(numpy::ndarray::Array2::from_shape_vec((n, n), p)
            .expect("N x N")
            .into_pyarray(py))
    }

    /// Instantaneous ray maps of a batch of bearings, shape (3, N, N), values in [0, 1].
    fn ray_maps<'py>(
        &self,
        py: Python<'py>,
        theta: &Bound<'py, PyAny>,
        kappa: &Bound<'py, PyAny>,
        channel: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray3<f32>>> {
        let obs = bearings(theta, kappa, channel)?;
        let n = self.inner.config().size;
        let inner = &self.inner;
        let maps = py.detach(|| inner.ray_maps(&obs)).map_err(field_err)?;
        Ok(numpy::ndarray::Array3::from_shape_vec((3, n, n), maps)
            .expect("3 x N x N")
            .into_pyarray(py))
    }

    /// The odometry-aligned store of one channel (a copy): (grid [j, i], x0, y0), where (x0, y0)
    /// is the odom-frame centre of cell (0, 0). For diagnostics and tests.
    fn store_grid<'py>(
        &self,
        py: Python<'py>,
        channel: i64,
    ) -> PyResult<(Bound<'py, PyArray2<f32>>, f64, f64)> {
        let ch = Channel::from_index(channel).map_err(field_err)?;
        let (g, m, x0, y0) = self.inner.store_grid(ch);
        let arr = ArrayView2::from_shape((m, m), g)
            .expect("M x M")
            .to_owned()
            .into_pyarray(py);
        Ok((arr, x0, y0))
    }

    fn __repr__(&self) -> String {
        let c = self.inner.config();
        let (x, y, yaw) = self.inner.pose();
        format!(
            "BevField(size={}, resolution={}, pose=({x:.3}, {y:.3}, {yaw:.3}), ticks={})",
            c.size,
            c.resolution,
            self.inner.ticks()
        )
    }
}

/// Rigid SE(2) warp of a robot-centric (N, N) grid by (dx, dy, dyaw), bilinear, `fill` outside.
#[pyfunction]
#[pyo3(signature = (grid, resolution, dx, dy, dyaw, fill=0.0))]
pub fn warp_grid<'py>(
    py: Python<'py>,
    grid: PyReadonlyArray2<'py, f32>,
    resolution: f64,
    dx: f64,
    dy: f64,
    dyaw: f64,
    fill: f32,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let a = grid.as_array();
    let (h, w) = a.dim();
    if h != w {
        return Err(FieldError::new_err(format!(
            "grid must be square, got shape ({h}, {w})"
        )));
    }
    if !(resolution.is_finite() && resolution > 0.0) {
        return Err(FieldError::new_err(format!(
            "invalid input: `resolution` = {resolution}: must be finite and > 0"
        )));
    }
    let src: Vec<f32> = a.iter().copied().collect();
    let mut dst = vec![0f32; h * h];
    py.detach(|| bev_field::warp_grid(&src, h, resolution, (dx, dy, dyaw), fill, &mut dst))
        .map_err(field_err)?;
    Ok(numpy::ndarray::Array2::from_shape_vec((h, h), dst)
        .expect("N x N")
        .into_pyarray(py))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyBevField>()?;
    m.add_class::<PyReadout>()?;
    m.add_function(wrap_pyfunction!(warp_grid, m)?)?;
    m.add_function(wrap_pyfunction!(field_config_defaults, m)?)?;
    m.add("FieldError", m.py().get_type::<FieldError>())?;
    Ok(())
}

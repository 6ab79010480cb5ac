//! Bindings of `planners`: `AStarPlanner`, `RrtStarPlanner`, `PlannedPath`, `planner_scenario`,
//! `costmap_segment_cost`. Costmaps are 2-D `uint8` numpy arrays indexed `[row, col]` = `[y, x]`
//! (0..254 traversal cost, 255 lethal); points are (x, y) in metres.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use planners::{Costmap, GridAStar, Heuristic, Plan, RrtStar, RrtStarConfig, ScenarioConfig};

use crate::errors::{planner_err, PlannerError};

/// Copy a 2-D uint8 array into a core costmap; errors name the bad dtype or shape.
fn costmap(obj: &Bound<'_, PyAny>, resolution: f64, origin: (f64, f64)) -> PyResult<Costmap> {
    let arr = obj.extract::<PyReadonlyArray2<'_, u8>>().map_err(|_| {
        let desc = |a: &str| obj.getattr(a).map(|v| v.to_string()).unwrap_or_else(|_| "?".into());
        PlannerError::new_err(format!(
            "costmap must be a 2-D uint8 numpy array (0..254 cost, 255 lethal), got {} with dtype {} and shape {}",
            obj.get_type().name().map(|n| n.to_string()).unwrap_or_default(),
            desc("dtype"),
            desc("shape")
        ))
    })?;
    let (rows, cols) = (arr.shape()[0], arr.shape()[1]);
    let cells = match arr.as_slice() {
        Ok(s) => s.to_vec(),
        Err(_) => arr.as_array().iter().copied().collect(),
    };
    Costmap::new(rows, cols, resolution, [origin.0, origin.1], cells).map_err(planner_err)
}

/// A planned path (metres, costmap frame).
#[pyclass(
    name = "PlannedPath",
    module = "acousticdiffusion._core",
    frozen,
    skip_from_py_object
)]
pub struct PyPlannedPath(Plan);

#[pymethods]
impl PyPlannedPath {
    /// Whether a path was found (False: goal unreachable for A*, budget exhausted for RRT*).
    #[getter]
    fn found(&self) -> bool {
        self.0.found
    }
    /// (N, 2) float64 vertices (x, y), start first, goal last; (0, 2) when not found.
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let flat: Vec<f64> = self.0.points.iter().flatten().copied().collect();
        Array2::from_shape_vec((self.0.points.len(), 2), flat)
            .expect("n x 2")
            .into_pyarray(py)
    }
    /// Traversal cost (metres on a free map; inf when not found).
    #[getter]
    fn cost(&self) -> f64 {
        self.0.cost
    }
    /// Euclidean length in metres (inf when not found).
    #[getter]
    fn length(&self) -> f64 {
        self.0.length
    }
    /// RRT*: the tree path's cost before shortcutting; A*: equal to `cost`.
    #[getter]
    fn raw_cost(&self) -> f64 {
        self.0.raw_cost
    }
    /// A*: nodes expanded; RRT*: iterations run.
    #[getter]
    fn iterations(&self) -> usize {
        self.0.iterations
    }
    /// A*: nodes pushed on the open list; RRT*: tree size.
    #[getter]
    fn nodes(&self) -> usize {
        self.0.nodes
    }
    /// Seconds spent inside the planner (excludes the Python call and the costmap copy).
    #[getter]
    fn elapsed_s(&self) -> f64 {
        self.0.elapsed_s
    }
    fn __repr__(&self) -> String {
        format!(
            "PlannedPath(found={}, points={}, cost={:.4}, length={:.4}, iterations={})",
            if self.0.found { "True" } else { "False" },
            self.0.points.len(),
            self.0.cost,
            self.0.length,
            self.0.iterations
        )
    }
}

fn check_resolution(resolution: f64, origin: (f64, f64)) -> PyResult<()> {
    // build a 1-cell map to reuse the core's validation messages
    Costmap::new(1, 1, resolution, [origin.0, origin.1], vec![0])
        .map(|_| ())
        .map_err(planner_err)
}

/// Optimal 8-connected grid A* (Nav2 Smac 2D cost model); keeps its buffers between calls.
#[pyclass(name = "AStarPlanner", module = "acousticdiffusion._core")]
pub struct PyAStarPlanner {
    inner: GridAStar,
    resolution: f64,
    origin: (f64, f64),
}

#[pymethods]
impl PyAStarPlanner {
    #[new]
    #[pyo3(signature = (*, resolution=0.1, origin=(0.0, 0.0), heuristic="euclidean"))]
    fn new(resolution: f64, origin: (f64, f64), heuristic: &str) -> PyResult<Self> {
        check_resolution(resolution, origin)?;
        let h = Heuristic::parse(heuristic).ok_or_else(|| {
            PlannerError::new_err(format!(
                "heuristic = {heuristic:?} is invalid: must be \"euclidean\" or \"octile\""
            ))
        })?;
        Ok(PyAStarPlanner {
            inner: GridAStar::new(h),
            resolution,
            origin,
        })
    }
    #[getter]
    fn resolution(&self) -> f64 {
        self.resolution
    }
    #[getter]
    fn origin(&self) -> (f64, f64) {
        self.origin
    }
    #[getter]
    fn heuristic(&self) -> &'static str {
        self.inner.heuristic().name()
    }
    /// Plan from the cell of `start` to the cell of `goal` (path through cell centres).
    fn plan(
        &mut self,
        py: Python<'_>,
        costmap_array: &Bound<'_, PyAny>,
        start: (f64, f64),
        goal: (f64, f64),
    ) -> PyResult<PyPlannedPath> {
        let map = costmap(costmap_array, self.resolution, self.origin)?;
        let inner = &mut self.inner;
        let plan = py
            .detach(|| inner.plan(&map, [start.0, start.1], [goal.0, goal.1]))
            .map_err(planner_err)?;
        Ok(PyPlannedPath(plan))
    }
}

/// RRT* over a costmap (k-nearest rewiring, goal bias, exact segment checks, shortcut pass).
#[pyclass(name = "RrtStarPlanner", module = "acousticdiffusion._core")]
pub struct PyRrtStarPlanner {
    inner: RrtStar,
    resolution: f64,
    origin: (f64, f64),
}

#[pymethods]
impl PyRrtStarPlanner {
    #[new]
    #[pyo3(signature = (*, resolution=0.1, origin=(0.0, 0.0), step_size=None, goal_bias=None,
        k_neighbors=None, max_iterations=None, max_time_s=None, region_half_side=None,
        shortcut_iterations=-1, seed=0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        resolution: f64,
        origin: (f64, f64),
        step_size: Option<f64>,
        goal_bias: Option<f64>,
        k_neighbors: Option<usize>,
        max_iterations: Option<usize>,
        max_time_s: Option<f64>,
        region_half_side: Option<f64>,
        shortcut_iterations: Option<i64>,
        seed: u64,
    ) -> PyResult<Self> {
        check_resolution(resolution, origin)?;
        let d = RrtStarConfig::default();
        let shortcut_iterations = match shortcut_iterations {
            None => None,
            Some(-1) => d.shortcut_iterations,
            Some(n) if n >= 0 => Some(n as usize),
            Some(n) => {
                return Err(PlannerError::new_err(format!(
                    "shortcut_iterations = {n} is invalid: must be >= 0, None (no shortcutting) or -1 (default)"
                )))
            }
        };
        let cfg = RrtStarConfig {
            step_size: step_size.unwrap_or(d.step_size),
            goal_bias: goal_bias.unwrap_or(d.goal_bias),
            k_neighbors,
            max_iterations: max_iterations.unwrap_or(d.max_iterations),
            max_time_s,
            region_half_side,
            shortcut_iterations,
            seed,
        };
        Ok(PyRrtStarPlanner {
            inner: RrtStar::new(cfg).map_err(planner_err)?,
            resolution,
            origin,
        })
    }
    #[getter]
    fn resolution(&self) -> f64 {
        self.resolution
    }
    #[getter]
    fn origin(&self) -> (f64, f64) {
        self.origin
    }
    /// The RRT* settings as a dict.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.inner.config();
        let d = PyDict::new(py);
        d.set_item("step_size", c.step_size)?;
        d.set_item("goal_bias", c.goal_bias)?;
        d.set_item("k_neighbors", c.k_neighbors)?;
        d.set_item("max_iterations", c.max_iterations)?;
        d.set_item("max_time_s", c.max_time_s)?;
        d.set_item("region_half_side", c.region_half_side)?;
        d.set_item("shortcut_iterations", c.shortcut_iterations)?;
        d.set_item("seed", c.seed)?;
        Ok(d)
    }
    /// Plan from `start` to `goal` (exact points); `seed` overrides the configured seed for this call.
    #[pyo3(signature = (costmap_array, start, goal, *, seed=None))]
    fn plan(
        &mut self,
        py: Python<'_>,
        costmap_array: &Bound<'_, PyAny>,
        start: (f64, f64),
        goal: (f64, f64),
        seed: Option<u64>,
    ) -> PyResult<PyPlannedPath> {
        let map = costmap(costmap_array, self.resolution, self.origin)?;
        let configured = self.inner.config().seed;
        let seed = seed.unwrap_or(configured);
        let set_seed = |inner: &mut RrtStar, seed: u64| {
            let mut c = inner.config().clone();
            c.seed = seed;
            inner.set_config(c).map_err(planner_err)
        };
        set_seed(&mut self.inner, seed)?;
        let inner = &mut self.inner;
        let plan = py.detach(|| inner.plan(&map, [start.0, start.1], [goal.0, goal.1]));
        set_seed(&mut self.inner, configured)?; // the override lasts one call
        Ok(PyPlannedPath(plan.map_err(planner_err)?))
    }
}

/// Seeded benchmark map (issue 7: 10 m x 10 m at 0.10 m, ~18 % lethal rectangles, start and goal
/// 9 m apart and connected): returns (costmap uint8 [row, col], start (x, y), goal (x, y)).
#[pyfunction]
#[pyo3(signature = (seed, *, size_m=10.0, resolution=0.1, obstacle_fraction=0.18, min_side_m=0.2,
    max_side_m=1.5, start_goal_distance=9.0, clearance_m=0.2))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn planner_scenario(
    py: Python<'_>,
    seed: u64,
    size_m: f64,
    resolution: f64,
    obstacle_fraction: f64,
    min_side_m: f64,
    max_side_m: f64,
    start_goal_distance: f64,
    clearance_m: f64,
) -> PyResult<(Bound<'_, PyArray2<u8>>, (f64, f64), (f64, f64))> {
    let cfg = ScenarioConfig {
        size_m,
        resolution,
        obstacle_fraction,
        min_side_m,
        max_side_m,
        start_goal_distance,
        clearance_m,
    };
    let s = py
        .detach(|| planners::random_scenario(seed, &cfg))
        .map_err(planner_err)?;
    let m = &s.costmap;
    let arr =
        Array2::from_shape_vec((m.rows(), m.cols()), m.cells().to_vec()).expect("rows x cols");
    Ok((
        arr.into_pyarray(py),
        (s.start[0], s.start[1]),
        (s.goal[0], s.goal[1]),
    ))
}

/// Cost of the straight segment a -> b (integral of the cost multiplier, metres), or None when it
/// touches a lethal cell or leaves the map: the collision check RRT* uses.
#[pyfunction]
#[pyo3(signature = (costmap_array, a, b, *, resolution=0.1, origin=(0.0, 0.0)))]
fn costmap_segment_cost(
    costmap_array: &Bound<'_, PyAny>,
    a: (f64, f64),
    b: (f64, f64),
    resolution: f64,
    origin: (f64, f64),
) -> PyResult<Option<f64>> {
    let map = costmap(costmap_array, resolution, origin)?;
    Ok(map.segment_cost([a.0, a.1], [b.0, b.1]))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyAStarPlanner>()?;
    m.add_class::<PyRrtStarPlanner>()?;
    m.add_class::<PyPlannedPath>()?;
    m.add_function(wrap_pyfunction!(planner_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(costmap_segment_cost, m)?)?;
    m.add("PlannerError", m.py().get_type::<PlannerError>())?;
    Ok(())
}

//! `formation.Simulation`: one running simulation, with coarse array-based accessors.
//!
//! Every array a property returns is a fresh float64 copy: changing it changes nothing in
//! the simulation, and it does not change when the simulation steps. Stepping releases the
//! GIL, in slices short enough that Ctrl-C (`KeyboardInterrupt`) gets through.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use formation_core::{MetricValue, Scenario};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert;
use crate::errors;

/// How long one GIL-free slice of stepping may last before signals are checked.
const SLICE: Duration = Duration::from_millis(50);

/// A formation-control simulation: load it from a scenario, step it, read its state.
///
/// Build one with `Simulation.from_file`, `Simulation.from_toml` or `Simulation.from_dict`.
/// Body arrays have one row a body: the leader robot first (when the leader is a robot
/// rather than a virtual point), then the followers in scenario order.
///
/// One thread uses a simulation at a time: touching it from another thread while it steps
/// raises `RuntimeError` (already borrowed). Run separate simulations in separate threads.
#[pyclass(name = "Simulation", module = "formation")]
#[derive(Debug)]
pub struct PySimulation {
    inner: formation_core::Simulation,
}

/// `(key, TOML text)` pairs from an overrides dict.
pub(crate) fn override_pairs(overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<(String, String)>> {
    let Some(d) = overrides else { return Ok(Vec::new()) };
    let mut pairs = Vec::with_capacity(d.len());
    for (k, v) in d.iter() {
        let key: String = k.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "override keys must be dotted str keys, got {}",
                k.repr().map_or_else(|_| "?".into(), |r| r.to_string())
            ))
        })?;
        let text = convert::override_text(&v, &key)?;
        pairs.push((key, text));
    }
    Ok(pairs)
}

/// Builds the simulation with the GIL released (loading a large world takes a while).
fn build(
    py: Python<'_>,
    scenario: Result<Scenario, formation_core::Error>,
    seed: Option<u64>,
) -> PyResult<PySimulation> {
    let mut scenario = scenario.map_err(|e| errors::to_py(py, e))?;
    if let Some(seed) = seed {
        scenario.sim.seed = seed;
    }
    let inner = py.detach(|| formation_core::Simulation::new(&scenario)).map_err(|e| errors::to_py(py, e))?;
    Ok(PySimulation { inner })
}

/// A (rows, cols) float64 array owning `data` (row-major).
pub(crate) fn matrix(py: Python<'_>, rows: usize, cols: usize, data: Vec<f64>) -> PyResult<Bound<'_, PyArray2<f64>>> {
    Array2::from_shape_vec((rows, cols), data)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| PyRuntimeError::new_err(format!("internal error: array shape: {e}")))
}

fn pairs_matrix(py: Python<'_>, rows: Vec<[f64; 2]>) -> PyResult<Bound<'_, PyArray2<f64>>> {
    let n = rows.len();
    matrix(py, n, 2, rows.into_flattened())
}

/// Steps `n` times (stopping early when `stop` and every follower has arrived) with the GIL
/// released, checking for signals between slices; returns the steps taken.
fn advance(slf: &Bound<'_, PySimulation>, n: u64, stop: bool) -> PyResult<u64> {
    let py = slf.py();
    let mut done = 0;
    while done < n {
        let mut this = slf.try_borrow_mut()?;
        let sim = &mut this.inner;
        let left = n - done;
        let (taken, arrived) = py.detach(move || {
            let start = Instant::now();
            // A slice ends after SLICE of stepping (checked every 32 steps), to let signals in.
            let sliced = |k: u64| k > 0 && k.is_multiple_of(32) && start.elapsed() >= SLICE;
            if !stop {
                let mut k = 0;
                while k < left && !sliced(k) {
                    sim.step();
                    k += 1;
                }
                return (k, false);
            }
            let flow = |_: &formation_core::Simulation, k: u64| {
                if sliced(k) { std::ops::ControlFlow::Break(()) } else { std::ops::ControlFlow::Continue(()) }
            };
            match sim.run_observed(left, flow) {
                Ok(k) => (k, k < left),
                Err((k, ())) => (k, false),
            }
        });
        drop(this);
        done += taken;
        if arrived {
            break;
        }
        py.check_signals()?;
    }
    Ok(done)
}

#[pymethods]
impl PySimulation {
    /// Loads a scenario file and builds its simulation.
    ///
    /// `seed` replaces `sim.seed`. `overrides` maps dotted scenario keys to values, like the
    /// CLI's `--set KEY=VALUE`: `{"links.vehicle.xi": 0.4, "leader.kind": "virtual"}`.
    /// Relative paths in the file resolve against its folder.
    ///
    /// Raises `FileNotFoundError` for a missing scenario or map file, `ScenarioError` for a
    /// bad scenario, `WorldError` for a bad map.
    #[staticmethod]
    #[pyo3(signature = (path, seed=None, overrides=None))]
    fn from_file(
        py: Python<'_>,
        path: PathBuf,
        seed: Option<u64>,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let pairs = override_pairs(overrides)?;
        let scenario = py.detach(|| Scenario::from_file(&path, &pairs)).map_err(formation_core::Error::from);
        build(py, scenario, seed)
    }

    /// Builds a simulation from scenario text; relative paths resolve against `base_dir`.
    ///
    /// `seed` and `overrides` as in `from_file`.
    #[staticmethod]
    #[pyo3(
        signature = (text, base_dir=PathBuf::from("."), seed=None, overrides=None),
        text_signature = "(text, base_dir='.', seed=None, overrides=None)"
    )]
    fn from_toml(
        py: Python<'_>,
        text: &str,
        base_dir: PathBuf,
        seed: Option<u64>,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let pairs = override_pairs(overrides)?;
        let scenario = Scenario::from_toml(text, "<string>", &base_dir, &pairs).map_err(formation_core::Error::from);
        build(py, scenario, seed)
    }

    /// Builds a simulation from a dict shaped like a scenario file
    /// (`{"world": {"map": "maps/trap.png"}, "sim": {"dt": 0.01}}`); relative paths resolve
    /// against `base_dir`. Values may be bool, int, float, str, paths, lists, tuples, dicts
    /// and NumPy arrays or scalars; `None` is refused (leave the key out instead).
    #[staticmethod]
    #[pyo3(
        signature = (d, base_dir=PathBuf::from("."), seed=None),
        text_signature = "(d, base_dir='.', seed=None)"
    )]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyDict>, base_dir: PathBuf, seed: Option<u64>) -> PyResult<Self> {
        // What messages call the dict, as they name a file.
        const SOURCE: &str = "<dict>";
        let table = convert::dict_to_table(d, SOURCE)?;
        let scenario = Scenario::from_table(table, SOURCE, &base_dir, &[]).map_err(formation_core::Error::from);
        build(py, scenario, seed)
    }

    /// Advances the simulation by `n` steps of `dt`, with the GIL released.
    ///
    /// Always takes exactly `n` steps (`sim.stop_when_arrived` is for `run`).
    #[pyo3(signature = (n=1))]
    fn step(slf: &Bound<'_, Self>, n: u64) -> PyResult<()> {
        advance(slf, n, false).map(|_| ())
    }

    /// Runs up to `n` steps and returns how many were taken; stops early once every follower
    /// is inside `[goal]` when the scenario sets `sim.stop_when_arrived`.
    ///
    /// `callback(sim)` is called after every `every` steps, and once more after the last step
    /// when the run ends between two multiples of `every`. Stepping releases the GIL; it is
    /// held only while the callback runs. An exception raised by the callback stops the run
    /// and propagates.
    #[pyo3(signature = (n, every=1, callback=None))]
    fn run(slf: &Bound<'_, Self>, n: u64, every: u64, callback: Option<&Bound<'_, PyAny>>) -> PyResult<u64> {
        if every == 0 {
            return Err(PyValueError::new_err("every: expected at least 1, got 0"));
        }
        if let Some(cb) = callback
            && !cb.is_callable()
        {
            return Err(PyTypeError::new_err(format!("callback: expected a callable, got {}", cb.get_type().name()?)));
        }
        let mut done = 0;
        while done < n {
            let chunk = every.min(n - done);
            let taken = advance(slf, chunk, true)?;
            done += taken;
            if let (Some(cb), true) = (callback, taken > 0) {
                cb.call1((slf,))?;
            }
            if taken < chunk {
                break;
            }
        }
        Ok(done)
    }

    /// Back to the initial state: time 0, the scenario's leader path, fresh metrics. `seed`
    /// replaces the seed of the random forces and sonar noise; by default the current one is
    /// kept, so the same steps give the same numbers again.
    #[pyo3(signature = (seed=None))]
    fn reset(&mut self, seed: Option<u64>) {
        let seed = seed.unwrap_or(self.inner.scenario().sim.seed);
        self.inner.reset(seed);
    }

    /// Operator input: the leader follows velocity `v` (m/s, two finite numbers) until a new
    /// path is set.
    fn set_leader_velocity(&mut self, py: Python<'_>, v: &Bound<'_, PyAny>) -> PyResult<()> {
        let v = convert::vector2(v, "set_leader_velocity")?;
        self.inner.set_leader_velocity(v).map_err(|e| errors::to_py(py, e))
    }

    /// Gives the leader a new waypoint path, a (K, 2) array-like of points in metres; it
    /// ends any operator velocity. An empty path leaves the leader where it is.
    fn set_leader_path(&mut self, py: Python<'_>, points: &Bound<'_, PyAny>) -> PyResult<()> {
        let path = convert::points(points, "set_leader_path")?;
        self.inner.set_leader_path(path).map_err(|e| errors::to_py(py, e))
    }

    /// The metrics so far, as a dict (docs/ARCHITECTURE.md names); counts are ints, measures floats.
    /// Metrics that do not apply (e.g. `arrived` without a `[goal]`) are absent.
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, value) in self.inner.metrics().entries() {
            match value {
                MetricValue::Int(i) => d.set_item(name, i)?,
                MetricValue::Float(f) => d.set_item(name, f)?,
            }
        }
        Ok(d)
    }

    /// Sets every follower's action for the next steps: float64 (n_followers, 2), the control
    /// force (holonomic) or HP control (differential) added to the law under
    /// `control.mode = "apf+action"` or replacing it under `"action"`; held until set again.
    /// Raises `ValueError` for a wrong shape, a non-finite value, or `control.mode = "apf"`.
    fn set_actions(&mut self, py: Python<'_>, actions: &Bound<'_, PyAny>) -> PyResult<()> {
        let rows = convert::actions(actions, &[self.inner.n_followers(), 2])?;
        self.inner.set_actions(&rows).map_err(|e| errors::to_py(py, e))
    }

    /// Every follower's observation of the current state, float64 (n_followers,
    /// observation_dim); the columns are `observation_names`.
    fn observation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let o = self.inner.observations();
        matrix(py, self.inner.n_followers(), o.dim, o.data)
    }

    /// Every follower's reward for the last step, float64 (n_followers,) (weights
    /// `[reward]`; zeros before the first step).
    fn rewards<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.rewards().into_pyarray(py)
    }

    /// The names of the observation's columns.
    #[getter]
    fn observation_names(&self) -> Vec<String> {
        let sc = self.inner.scenario();
        formation_core::control::observation_names(self.inner.n_bearings(), sc.observation.neighbours)
    }

    /// What a figure of this instant shows, as the CLI's figures draw it: a dict with
    /// `time`; `leader` (`center`, `radius`, `heading`, `body`, `differential`, `hp`);
    /// the followers' `centers` (F, 2), `radii`, `headings`, `differential` (bool), `hp`
    /// (F, 2, the holonomic points) and `groups` (int64 colour groups, index into
    /// `GROUP_COLOURS`); `links`, a dict of (M, 2, 2) segments by kind (`vehicle`, `leader`,
    /// `tracking`, `broken`); `sonar` (K, 2, 2) rays from a robot's rim to its echo;
    /// `leader_path` (P, 2), the leader then its waypoints ahead; `goal`, `(x, y, r)` or None.
    fn scene<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        use formation_core::render::{LinkKind, Scene};
        let scene = Scene::from_simulation(&self.inner);
        let f = &scene.followers;
        let d = PyDict::new(py);
        d.set_item("time", scene.time)?;
        let l = &scene.leader;
        let leader = PyDict::new(py);
        leader.set_item("center", (l.center[0], l.center[1]))?;
        leader.set_item("radius", l.radius)?;
        leader.set_item("heading", l.heading)?;
        leader.set_item("body", scene.leader_is_body)?;
        leader.set_item("differential", l.differential)?;
        leader.set_item("hp", (l.hp[0], l.hp[1]))?;
        d.set_item("leader", leader)?;
        d.set_item("centers", pairs_matrix(py, f.iter().map(|x| x.center).collect())?)?;
        d.set_item("radii", PyArray1::from_vec(py, f.iter().map(|x| x.radius).collect()))?;
        d.set_item("headings", PyArray1::from_vec(py, f.iter().map(|x| x.heading).collect()))?;
        d.set_item("differential", PyArray1::from_vec(py, f.iter().map(|x| x.differential).collect()))?;
        d.set_item("hp", pairs_matrix(py, f.iter().map(|x| x.hp).collect())?)?;
        d.set_item("groups", PyArray1::from_vec(py, f.iter().map(|x| i64::from(x.group)).collect()))?;
        let segments = |segs: Vec<[[f64; 2]; 2]>| {
            let n = segs.len();
            let flat: Vec<f64> = segs.into_iter().flatten().flatten().collect();
            Array3::from_shape_vec((n, 2, 2), flat)
                .map(|a| a.into_pyarray(py))
                .map_err(|e| PyRuntimeError::new_err(format!("internal error: array shape: {e}")))
        };
        let links = PyDict::new(py);
        for (name, kind) in [
            ("vehicle", LinkKind::Vehicle),
            ("leader", LinkKind::Leader),
            ("tracking", LinkKind::Tracking),
            ("broken", LinkKind::Broken),
        ] {
            let segs = scene.links.iter().filter(|k| k.kind == kind).map(|k| [k.a, k.b]).collect();
            links.set_item(name, segments(segs)?)?;
        }
        d.set_item("links", links)?;
        d.set_item("sonar", segments(scene.sonar)?)?;
        d.set_item("leader_path", pairs_matrix(py, scene.leader_path)?)?;
        d.set_item("goal", scene.goal.map(|(c, r)| (c[0], c[1], r)))?;
        Ok(d)
    }

    /// Whether the effective scenario (every default filled in) shows the dotted `key`
    /// (`"links.vehicle.xi"`). An absent optional table's keys (`goal.radius` without a
    /// goal) are not shown; loading with such a key set tells whether it is one.
    fn has_key(&self, key: &str) -> bool {
        self.inner.scenario().has_key(key)
    }

    /// The effective scenario as TOML text, every default filled in.
    fn scenario_toml(&self) -> String {
        self.inner.scenario().to_toml()
    }

    /// The occupancy grid as an (H, W) bool array, row 0 at the TOP (as `imshow` draws it);
    /// a fresh copy. Use with `extent` to place it in metres.
    fn occupancy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<bool>>> {
        let grid = &self.inner.world().grid;
        let (w, h) = (grid.width(), grid.height());
        let cells = grid.cells();
        // The core's rows start at the bottom.
        let data: Vec<bool> = (0..h).rev().flat_map(|row| cells[row * w..(row + 1) * w].iter().copied()).collect();
        Array2::from_shape_vec((h, w), data)
            .map(|a| a.into_pyarray(py))
            .map_err(|e| PyRuntimeError::new_err(format!("internal error: array shape: {e}")))
    }

    /// The world's bounds in metres, `(x0, x1, y0, y1)`, as `imshow(extent=...)` takes them.
    #[getter]
    fn extent(&self) -> (f64, f64, f64, f64) {
        let grid = &self.inner.world().grid;
        let (lo, hi) = (grid.origin(), grid.upper());
        (lo[0], hi[0], lo[1], hi[1])
    }

    /// Body centres (m), float64 (N, 2); a fresh copy.
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        pairs_matrix(py, self.inner.positions())
    }

    /// Body velocities (m/s), float64 (N, 2); a fresh copy.
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        pairs_matrix(py, self.inner.velocities())
    }

    /// Body headings (rad), float64 (N,); a fresh copy.
    #[getter]
    fn headings<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.headings().into_pyarray(py)
    }

    /// Holonomic points (m), float64 (N, 2), where the control force applies (2.23); the
    /// body centres for holonomic robots. A fresh copy.
    #[getter]
    fn hp_positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        pairs_matrix(py, self.inner.hp_positions())
    }

    /// Body radii (m), float64 (N,); a fresh copy.
    #[getter]
    fn radii<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.inner.radii().into_pyarray(py)
    }

    /// Sonar readings of the last step (m from the body's boundary; `inf` for no echo),
    /// float64 (N, n_bearings); a fresh copy.
    #[getter]
    fn sonar_readings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let data = self.inner.sonar_readings().to_vec();
        matrix(py, self.inner.n_robots(), self.inner.n_bearings(), data)
    }

    /// The leader's position (m), robot or virtual point, float64 (2,); a fresh copy.
    #[getter]
    fn leader_position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.leader_position())
    }

    /// The leader's velocity (m/s), float64 (2,); a fresh copy.
    #[getter]
    fn leader_velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.inner.leader_velocity())
    }

    /// Whether the leader is a robot (row 0 of the body arrays) rather than a virtual point.
    #[getter]
    fn leader_is_body(&self) -> bool {
        self.inner.leader_is_body()
    }

    /// Simulated time (s).
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }

    /// Steps taken since the start or the last `reset`.
    #[getter]
    fn steps_taken(&self) -> u64 {
        self.inner.steps_taken()
    }

    /// Bodies simulated: followers, and the leader when it is a robot (rows of `positions`).
    #[getter]
    fn n_robots(&self) -> usize {
        self.inner.n_robots()
    }

    /// Followers.
    #[getter]
    fn n_followers(&self) -> usize {
        self.inner.n_followers()
    }

    /// Sonar bearings per body (columns of `sonar_readings`).
    #[getter]
    fn n_bearings(&self) -> usize {
        self.inner.n_bearings()
    }

    /// The seed of the random forces and sonar noise.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.scenario().sim.seed
    }

    /// Warnings raised while building (e.g. robots placed on top of each other); a copy.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.inner.warnings().to_vec()
    }

    fn __repr__(&self) -> String {
        format!(
            "Simulation(n_robots={}, n_followers={}, steps_taken={}, time={:?})",
            self.inner.n_robots(),
            self.inner.n_followers(),
            self.inner.steps_taken(),
            self.inner.time()
        )
    }
}

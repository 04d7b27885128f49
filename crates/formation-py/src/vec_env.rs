//! `formation.VecSimulation`: a batch of environments of one scenario, stepped together in
//! Rust across the cores with the GIL released (`formation_core::control::VecEnv`).

use std::path::PathBuf;

use formation_core::Scenario;
use formation_core::control::{VecEnv, observation_names};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray2, PyArray3};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert;
use crate::errors;

/// Most environments one `VecEnv` holds (each a whole simulation).
const N_ENVS_MAX: usize = 1 << 16;

/// Most threads its own pool may have.
const THREADS_MAX: usize = 1024;
use crate::simulation::override_pairs;

/// `n_envs` environments of one scenario for learning and evaluating controllers.
///
/// `reset(seed=None)` returns observations (n_envs, n_followers, observation_dim);
/// `step(actions)` takes actions (n_envs, n_followers, 2) and returns
/// `(obs, reward, terminated, truncated, info)`: rewards (n_envs, n_followers), flags
/// (n_envs,), and `info` with `"final_observation"` (the last observation of each
/// environment's episode, meaningful where it just ended) and `"episode_steps"` (the
/// episode's steps when it was observed). Environments that end are reset at once, so `obs`
/// rows of those are their new episode's first observation. Environment k's episode e is
/// seeded from (seed, k, e): results do not depend on the thread count.
#[pyclass(name = "VecSimulation", module = "formation")]
#[derive(Debug)]
pub struct PyVecSimulation {
    inner: VecEnv,
    pool: Option<rayon::ThreadPool>,
}

fn array3(py: Python<'_>, shape: (usize, usize, usize), data: Vec<f64>) -> PyResult<Bound<'_, PyArray3<f64>>> {
    Array3::from_shape_vec(shape, data)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| PyRuntimeError::new_err(format!("internal error: array shape: {e}")))
}

impl PyVecSimulation {
    fn install<T: Send>(&mut self, py: Python<'_>, f: impl FnOnce(&mut VecEnv) -> T + Send) -> T {
        let (inner, pool) = (&mut self.inner, &self.pool);
        py.detach(move || match pool {
            Some(p) => p.install(|| f(inner)),
            None => f(inner),
        })
    }
    fn shape(&self) -> (usize, usize, usize) {
        (self.inner.n_envs(), self.inner.first().n_followers(), self.inner.observation_dim())
    }
}

#[pymethods]
impl PyVecSimulation {
    /// Loads `scenario` (a file path) once and builds `n_envs` environments of it.
    /// `overrides` as in `Simulation.from_file`; `threads` sizes a pool of its own (default:
    /// the shared one, as many threads as cores). Raises `ValueError` for `n_envs` outside
    /// 1 ..= 2¹⁶ or `threads` outside 1 ..= 1 024.
    #[new]
    #[pyo3(signature = (scenario, n_envs, seed=0, overrides=None, threads=None))]
    fn new(
        py: Python<'_>,
        scenario: PathBuf,
        n_envs: usize,
        seed: u64,
        overrides: Option<&Bound<'_, PyDict>>,
        threads: Option<usize>,
    ) -> PyResult<Self> {
        if !(1..=N_ENVS_MAX).contains(&n_envs) {
            return Err(PyValueError::new_err(format!("n_envs: expected 1 to {N_ENVS_MAX}, got {n_envs}")));
        }
        if let Some(t) = threads.filter(|t| !(1..=THREADS_MAX).contains(t)) {
            return Err(PyValueError::new_err(format!("threads: expected 1 to {THREADS_MAX}, got {t}")));
        }
        let pairs = override_pairs(overrides)?;
        let scenario = py
            .detach(|| Scenario::from_file(&scenario, &pairs))
            .map_err(|e| errors::to_py(py, formation_core::Error::from(e)))?;
        let sim = py.detach(|| formation_core::Simulation::new(&scenario)).map_err(|e| errors::to_py(py, e))?;
        let pool = threads
            .map(|t| rayon::ThreadPoolBuilder::new().num_threads(t).build())
            .transpose()
            .map_err(|e| PyRuntimeError::new_err(format!("threads: {e}")))?;
        let inner = py.detach(|| VecEnv::new(sim, n_envs, seed)).map_err(|e| errors::to_py(py, e))?;
        Ok(Self { inner, pool })
    }

    /// Resets every environment (a new batch seed when given) and returns the observations.
    #[pyo3(signature = (seed=None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let obs = self.install(py, |v| v.reset(seed));
        array3(py, self.shape(), obs)
    }

    /// Steps every environment under `actions` (n_envs, n_followers, 2); see the class doc.
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<(
        Bound<'py, PyArray3<f64>>,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyAny>,
        Bound<'py, PyAny>,
        Bound<'py, PyDict>,
    )> {
        let (e, f, _) = self.shape();
        let rows = convert::actions(actions, &[e, f, 2])?;
        let out = self.install(py, |v| v.step(&rows)).map_err(|err| errors::to_py(py, err))?;
        let shape = self.shape();
        let info = PyDict::new(py);
        info.set_item("final_observation", array3(py, shape, out.final_observations)?)?;
        info.set_item(
            "episode_steps",
            Array1::from_vec(out.episode_steps.iter().map(|&s| s as i64).collect()).into_pyarray(py),
        )?;
        let rewards = Array2::from_shape_vec((e, f), out.rewards)
            .map_err(|err| PyRuntimeError::new_err(format!("internal error: array shape: {err}")))?;
        Ok((
            array3(py, shape, out.observations)?,
            rewards.into_pyarray(py),
            Array1::from_vec(out.terminated).into_pyarray(py).into_any(),
            Array1::from_vec(out.truncated).into_pyarray(py).into_any(),
            info,
        ))
    }

    /// Environments.
    #[getter]
    fn n_envs(&self) -> usize {
        self.inner.n_envs()
    }

    /// Followers an environment (the agents; the leader is not one).
    #[getter]
    fn n_followers(&self) -> usize {
        self.inner.first().n_followers()
    }

    /// Columns of an observation.
    #[getter]
    fn observation_dim(&self) -> usize {
        self.inner.observation_dim()
    }

    /// The names of the observation's columns.
    #[getter]
    fn observation_names(&self) -> Vec<String> {
        let sim = self.inner.first();
        observation_names(sim.n_bearings(), sim.scenario().observation.neighbours)
    }

    /// The bound (N) the engine saturates each follower's control at (`sim.f_max`); `inf`
    /// when unsaturated.
    #[getter]
    fn action_limit(&self) -> f64 {
        let f = self.inner.first().params().f_max;
        if f > 0.0 { f } else { f64::INFINITY }
    }

    /// Steps after which an episode is truncated (`sim.steps`).
    #[getter]
    fn max_steps(&self) -> u64 {
        self.inner.first().scenario().sim.steps
    }

    fn __repr__(&self) -> String {
        let (e, f, d) = self.shape();
        format!("VecSimulation(n_envs={e}, n_followers={f}, observation_dim={d})")
    }
}

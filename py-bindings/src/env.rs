//! `velogym._core.Env` and `velogym._core.Batch`: the core's environment and
//! its parallel batch, with numpy in and out and the GIL released while
//! stepping.

use numpy::ndarray::{Array1, Array2};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyReadonlyArray1, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBytes, PyDict, PyString};

use velogym_core::batch::{AutoresetMode, Batch as CoreBatch, InfoColumns};
use velogym_core::env::{
    observation, ActionComponent, EndReason, Env as CoreEnv, EnvConfig, EnvError, EpisodeStats,
    RandomizationConfig, ResetOptions, StepInfo, DEFAULT_MAX_EPISODE_STEPS, TASK_VERSIONS,
};

use crate::errors;

fn env_error(e: EnvError) -> PyErr {
    match e {
        EnvError::NeedsReset(_) => errors::ResetNeeded::new_err(e.to_string()),
        EnvError::InEnv { ref source, .. } if matches!(**source, EnvError::NeedsReset(_)) => {
            errors::ResetNeeded::new_err(e.to_string())
        }
        _ => errors::EnvError::new_err(e.to_string()),
    }
}

/// The values of an `ndim`-dimensional float64 or float32 array in
/// row-major order, as float64 (a copy, so that stepping with the GIL
/// released never reads an array Python could change). The dtype is looked
/// up, not tried: a failed extraction would build an exception each step.
fn read_actions(actions: &Bound<'_, PyAny>, ndim: usize) -> PyResult<Vec<f64>> {
    if let Ok(a) = actions.cast::<PyArrayDyn<f64>>() {
        check_ndim(a.ndim(), ndim)?;
        if !is_aligned(a) {
            return read_actions(&actions.call_method0("copy")?, ndim);
        }
        // A C-contiguous array is copied without numpy's borrow bookkeeping;
        // any other layout (Fortran order, transposed, strided) is read in
        // logical row-major order through its strides, never in memory order.
        if a.is_c_contiguous() {
            if let Ok(values) = a.to_vec() {
                return Ok(values);
            }
        }
        return Ok(a.try_readonly()?.as_array().iter().copied().collect());
    }
    if let Ok(a) = actions.cast::<PyArrayDyn<f32>>() {
        check_ndim(a.ndim(), ndim)?;
        if !is_aligned(a) {
            return read_actions(&actions.call_method0("copy")?, ndim);
        }
        if a.is_c_contiguous() {
            if let Ok(values) = a.to_vec() {
                return Ok(values.iter().map(|&x| f64::from(x)).collect());
            }
        }
        return Ok(a
            .try_readonly()?
            .as_array()
            .iter()
            .map(|&x| f64::from(x))
            .collect());
    }
    Err(errors::EnvError::new_err(
        "actions must be a numpy array of float64 or float32",
    ))
}

/// Whether `a`'s data is aligned for its element type, as its reads need; an
/// unaligned array (a view at an odd byte offset into a buffer) is read from
/// numpy's aligned copy of it instead.
fn is_aligned<T: numpy::Element>(a: &Bound<'_, PyArrayDyn<T>>) -> bool {
    (a.data() as usize) % std::mem::align_of::<T>() == 0
}

fn check_ndim(got: usize, ndim: usize) -> PyResult<()> {
    if got == ndim {
        Ok(())
    } else {
        Err(errors::EnvError::new_err(format!(
            "actions must be a {ndim}-D array, got {got}-D"
        )))
    }
}

fn options(options_json: Option<&str>) -> PyResult<ResetOptions> {
    ResetOptions::from_json(options_json.unwrap_or("")).map_err(env_error)
}

/// The info keys as Python strings, created once per interpreter.
struct InfoKeys {
    float: Vec<Py<PyString>>,
    int: Vec<Py<PyString>>,
    end_reason: Py<PyString>,
    /// `_key` for each key above, in the same order (float, int, end_reason).
    masks: Vec<Py<PyString>>,
    /// A single env's info dict with every key (values None), to copy: a
    /// copy is sized once, where inserting 20 keys resizes a new dict thrice.
    template: Py<PyDict>,
}

static INFO_KEYS: PyOnceLock<InfoKeys> = PyOnceLock::new();

fn info_keys(py: Python<'_>) -> &InfoKeys {
    let intern = |k: &str| PyString::intern(py, k).unbind();
    INFO_KEYS.get_or_init(py, || {
        let names = || {
            StepInfo::FLOAT_KEYS
                .iter()
                .chain(&StepInfo::INT_KEYS)
                .chain(&["end_reason"])
        };
        let template = PyDict::new(py);
        for k in names() {
            // Setting None under a fresh str cannot fail.
            let _ = template.set_item(intern(k), py.None());
        }
        InfoKeys {
            float: StepInfo::FLOAT_KEYS.iter().map(|k| intern(k)).collect(),
            int: StepInfo::INT_KEYS.iter().map(|k| intern(k)).collect(),
            end_reason: intern("end_reason"),
            masks: names().map(|k| intern(&format!("_{k}"))).collect(),
            template: template.unbind(),
        }
    })
}

fn info_dict<'py>(py: Python<'py>, info: &StepInfo) -> PyResult<Bound<'py, PyDict>> {
    let keys = info_keys(py);
    let d = keys.template.bind(py).copy()?;
    for (k, v) in keys.float.iter().zip(info.float_values()) {
        d.set_item(k.bind(py), v)?;
    }
    for (k, v) in keys.int.iter().zip(info.int_values()) {
        d.set_item(k.bind(py), v)?;
    }
    d.set_item(keys.end_reason.bind(py), info.end_reason.map(|r| r.name()))?;
    Ok(d)
}

/// Gymnasium's vector info layout: each key an array over envs, with a
/// boolean mask `_key` saying which envs have it.
fn batch_info_dict<'py>(py: Python<'py>, cols: InfoColumns, mask: Vec<bool>) -> PyResult<Bound<'py, PyDict>> {
    let keys = info_keys(py);
    // A new object array holds None everywhere.
    let reasons = py
        .import("numpy")?
        .call_method1("empty", (mask.len(), "object"))?;
    for (i, reason) in cols.end_reasons {
        reasons.set_item(i, reason.name())?;
    }
    let floats = cols.floats.into_iter().map(|c| c.into_pyarray(py).into_any());
    let ints = cols.ints.into_iter().map(|c| c.into_pyarray(py).into_any());
    let values = floats.chain(ints).chain(std::iter::once(reasons));
    let names = keys
        .float
        .iter()
        .chain(&keys.int)
        .chain(std::iter::once(&keys.end_reason));
    let d = PyDict::new(py);
    for ((name, mask_name), value) in names.zip(&keys.masks).zip(values) {
        d.set_item(name.bind(py), value)?;
        // Each key its own mask array, as Gymnasium's `_add_info` builds them.
        d.set_item(mask_name.bind(py), PyArray1::from_slice(py, &mask))?;
    }
    Ok(d)
}

/// (names, units, low, high) of an observation vector.
type Layout<'py> = (
    Vec<String>,
    Vec<String>,
    Bound<'py, PyArray1<f32>>,
    Bound<'py, PyArray1<f32>>,
);

fn layout_tuple<'py>(py: Python<'py>, env: &CoreEnv) -> Layout<'py> {
    let layout = env.observation_layout();
    let (low, high) = layout.space_bounds();
    (
        layout.names,
        layout.units,
        low.into_pyarray(py),
        high.into_pyarray(py),
    )
}

type Component = (String, String, f64, f64, u32);

fn action_components(env: &CoreEnv) -> Vec<Component> {
    env.action_layout()
        .components
        .iter()
        .map(|c| match c {
            ActionComponent::Continuous { name, low, high } => {
                ("continuous".to_owned(), name.to_string(), *low, *high, 0)
            }
            ActionComponent::Discrete { name, n } => ("discrete".to_owned(), name.to_string(), 0.0, 0.0, *n),
        })
        .collect()
}

/// One environment (see `velogym_core::env` for observations, actions,
/// rewards and episode ends).
#[pyclass(module = "velogym._core")]
pub struct Env {
    inner: CoreEnv,
}

#[pymethods]
impl Env {
    /// An env from an EnvConfig as JSON text (partial; unknown keys are errors).
    #[new]
    fn new(config_json: &str) -> PyResult<Self> {
        let inner = CoreEnv::from_config_json(config_json).map_err(env_error)?;
        Ok(Env { inner })
    }

    /// The full EnvConfig as JSON text.
    #[getter]
    fn config_json(&self) -> PyResult<String> {
        serde_json::to_string(self.inner.config()).map_err(|e| errors::EnvError::new_err(e.to_string()))
    }

    /// (names, units, low, high) of the observation vector.
    fn observation_layout<'py>(&self, py: Python<'py>) -> Layout<'py> {
        layout_tuple(py, &self.inner)
    }

    /// The action components: (kind, name, low, high, n) with kind
    /// "continuous" (low, high) or "discrete" (n choices).
    fn action_layout(&self) -> Vec<Component> {
        action_components(&self.inner)
    }

    /// Starts an episode; `seed` reseeds the env's stream, `options_json`
    /// fixes parts of the scenario. Returns (observation, info).
    #[pyo3(signature = (seed=None, options_json=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        options_json: Option<&str>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, Bound<'py, PyDict>)> {
        let opts = options(options_json)?;
        self.inner.reset(seed, &opts).map_err(env_error)?;
        let obs = self.inner.observation().map_err(env_error)?;
        let info = self.inner.info().copied().unwrap_or_default();
        Ok((obs.into_pyarray(py), info_dict(py, &info)?))
    }

    /// One control step with a flat float64 action. Returns (observation,
    /// reward, terminated, truncated, info).
    #[allow(clippy::type_complexity)]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, f64, bool, bool, Bound<'py, PyDict>)> {
        let result = self.inner.step(&read_actions(action, 1)?).map_err(env_error)?;
        // Through a stack buffer into a numpy-owned array: cheaper than
        // wrapping a Vec or borrowing the new array mutably.
        let mut buffer = [0.0f32; observation::MAX_DIM];
        let obs = &mut buffer[..self.inner.observation_dim()];
        self.inner.write_observation(obs).map_err(env_error)?;
        let info = self.inner.info().copied().unwrap_or_default();
        Ok((
            PyArray1::from_slice(py, obs),
            result.reward,
            result.terminated,
            result.truncated,
            info_dict(py, &info)?,
        ))
    }

    /// [`Env::step`] without the info dict, the lean step: (observation,
    /// reward, terminated, truncated); `info()` builds the dict when asked.
    fn step_lean<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f32>>, f64, bool, bool)> {
        let result = self.inner.step(&read_actions(action, 1)?).map_err(env_error)?;
        let mut buffer = [0.0f32; observation::MAX_DIM];
        let obs = &mut buffer[..self.inner.observation_dim()];
        self.inner.write_observation(obs).map_err(env_error)?;
        Ok((
            PyArray1::from_slice(py, obs),
            result.reward,
            result.terminated,
            result.truncated,
        ))
    }

    /// The info dict of the last step (or of the reset), as `step` returns
    /// it; None before the first reset.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        self.inner.info().map(|info| info_dict(py, info)).transpose()
    }

    /// The mask of the next step's actions (int8, 1 = allowed): the choices
    /// of each discrete action component in order (see
    /// `velogym_core::env::Env::write_action_mask`).
    fn action_mask<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i8>>> {
        let mut mask = vec![0i8; self.inner.action_mask_len().map_err(env_error)?];
        self.inner.write_action_mask(&mut mask).map_err(env_error)?;
        Ok(mask.into_pyarray(py))
    }

    /// The statistics of the current episode (or of the one that just
    /// ended), in the order of `EPISODE_STAT_KEYS`, and its end reason;
    /// None before the first reset.
    fn episode_stats(&self) -> Option<(Vec<f64>, Option<&'static str>)> {
        let stats = self.inner.episode_stats()?;
        let reason = self.inner.info().and_then(|i| i.end_reason).map(|r| r.name());
        Some((stats.values().to_vec(), reason))
    }

    /// Reset options fixing every part of the current episode, as JSON text
    /// (None before the first reset).
    fn replay_options_json(&self) -> PyResult<Option<String>> {
        self.inner.replay_options().map(|o| to_json(&o)).transpose()
    }

    /// The fixed values of the current episode, as JSON text.
    fn scenario_json(&self) -> PyResult<Option<String>> {
        self.inner
            .scenario()
            .map(|s| serde_json::to_string(s).map_err(|e| errors::EnvError::new_err(e.to_string())))
            .transpose()
    }

    /// `[distance, elevation]` rows of the road around the rider (for rendering).
    fn road_around<'py>(
        &self,
        py: Python<'py>,
        behind_m: f64,
        ahead_m: f64,
        points: usize,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let road = self
            .inner
            .road_around(behind_m, ahead_m, points)
            .map_err(env_error)?;
        let n = road.len();
        let flat: Vec<f64> = road.into_iter().flatten().collect();
        let array =
            Array2::from_shape_vec((n, 2), flat).map_err(|e| errors::EnvError::new_err(e.to_string()))?;
        Ok(array.into_pyarray(py))
    }

    fn __getnewargs__(&self) -> PyResult<(String,)> {
        Ok((self.config_json()?,))
    }

    fn __getstate__<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let json = self.inner.to_json().map_err(env_error)?;
        Ok(PyBytes::new(py, json.as_bytes()))
    }

    fn __setstate__(&mut self, state: &[u8]) -> PyResult<()> {
        let text = std::str::from_utf8(state).map_err(|e| errors::EnvError::new_err(e.to_string()))?;
        self.inner = CoreEnv::from_json(text).map_err(env_error)?;
        Ok(())
    }
}

/// `num_envs` environments stepped in parallel in Rust.
#[pyclass(module = "velogym._core")]
pub struct Batch {
    inner: CoreBatch,
}

#[pymethods]
impl Batch {
    /// A batch of `num_envs` envs of one EnvConfig (JSON text), on `threads`
    /// threads (0 = one per CPU), autoreset "next_step" or "same_step".
    #[new]
    #[pyo3(signature = (config_json, num_envs, threads=0, autoreset="next_step"))]
    fn new(config_json: &str, num_envs: usize, threads: usize, autoreset: &str) -> PyResult<Self> {
        let mode = match autoreset {
            "next_step" => AutoresetMode::NextStep,
            "same_step" => AutoresetMode::SameStep,
            other => {
                return Err(errors::EnvError::new_err(format!(
                    "autoreset = {other:?} is not one of 'next_step', 'same_step'"
                )))
            }
        };
        let config = EnvConfig::from_json(config_json).map_err(env_error)?;
        let inner = CoreBatch::new(config, num_envs, threads, mode).map_err(env_error)?;
        Ok(Batch { inner })
    }

    /// Number of envs.
    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }

    /// Threads of the batch's pool.
    #[getter]
    fn threads(&self) -> usize {
        self.inner.threads()
    }

    /// The full EnvConfig as JSON text.
    #[getter]
    fn config_json(&self) -> PyResult<String> {
        serde_json::to_string(self.inner.config()).map_err(|e| errors::EnvError::new_err(e.to_string()))
    }

    /// Rewards every env's steps from the next one on with the reward of
    /// `config_json` (the batch's own EnvConfig but for its reward), episodes
    /// going on: a training curriculum's switch.
    fn set_reward(&mut self, config_json: &str) -> PyResult<()> {
        let config = EnvConfig::from_json(config_json).map_err(env_error)?;
        self.inner.set_reward(&config).map_err(env_error)
    }

    /// Draws every env's episodes from the next reset on from the
    /// randomization of `config_json` (the batch's own EnvConfig but for its
    /// randomization), the episodes going on left as they are: a training
    /// curriculum's switch.
    fn set_randomization(&mut self, config_json: &str) -> PyResult<()> {
        let config = EnvConfig::from_json(config_json).map_err(env_error)?;
        self.inner.set_randomization(&config).map_err(env_error)
    }

    /// (names, units, low, high) of one env's observation vector.
    fn observation_layout<'py>(&self, py: Python<'py>) -> PyResult<Layout<'py>> {
        let env = self
            .inner
            .env(0)
            .ok_or_else(|| errors::EnvError::new_err("empty batch"))?;
        Ok(layout_tuple(py, env))
    }

    /// One env's action components (see `Env.action_layout`).
    fn action_layout(&self) -> PyResult<Vec<Component>> {
        let env = self
            .inner
            .env(0)
            .ok_or_else(|| errors::EnvError::new_err("empty batch"))?;
        Ok(action_components(env))
    }

    /// Every env's mask of the next step's actions, an (N, K) int8 array
    /// (see `Env.action_mask`; an env the next step resets allows all).
    fn action_masks<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i8>>> {
        let len = self.inner.action_mask_len().map_err(env_error)?;
        let masks = PyArray2::<i8>::zeros(py, (self.inner.num_envs(), len), false);
        {
            let mut view = masks.readwrite();
            let out = view.as_slice_mut()?;
            self.inner.write_action_masks(out).map_err(env_error)?;
        }
        Ok(masks)
    }

    /// Resets every env (env i seeded with seed + i); returns the (N, dim) observations.
    #[pyo3(signature = (seed=None, options_json=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<u64>,
        options_json: Option<&str>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let opts = options(options_json)?;
        let obs = PyArray2::<f32>::zeros(py, (self.inner.num_envs(), self.inner.observation_dim()), false);
        {
            let mut view = obs.readwrite();
            let out = view.as_slice_mut()?;
            let inner = &mut self.inner;
            py.detach(|| {
                inner.reset(seed, &opts)?;
                inner.write_observations(out)
            })
            .map_err(env_error)?;
        }
        Ok(obs)
    }

    /// Resets env i with `seeds[i]` (None continues its stream) and the
    /// reset options `options_json[i]` (JSON text or None), kept for its
    /// autoresets; returns the (N, dim) observations.
    fn reset_each<'py>(
        &mut self,
        py: Python<'py>,
        seeds: Vec<Option<u64>>,
        options_json: Vec<Option<String>>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let opts = options_json
            .iter()
            .enumerate()
            .map(|(i, o)| {
                options(o.as_deref()).map_err(|e| errors::EnvError::new_err(format!("options[{i}]: {e}")))
            })
            .collect::<PyResult<Vec<_>>>()?;
        let obs = PyArray2::<f32>::zeros(py, (self.inner.num_envs(), self.inner.observation_dim()), false);
        {
            let mut view = obs.readwrite();
            let out = view.as_slice_mut()?;
            let inner = &mut self.inner;
            py.detach(|| {
                inner.reset_each(&seeds, &opts)?;
                inner.write_observations(out)
            })
            .map_err(env_error)?;
        }
        Ok(obs)
    }

    /// Every env's episode statistics: an (N, len(EPISODE_STAT_KEYS)) array
    /// and the end reasons as codes into `END_REASONS` (0 = running); see
    /// the core's `Batch::episode_stats`. With a boolean `mask`, only the
    /// masked envs' rows are filled (the others NaN, code 0).
    #[allow(clippy::type_complexity)]
    #[pyo3(signature = (mask=None))]
    fn episode_stats<'py>(
        &self,
        py: Python<'py>,
        mask: Option<PyReadonlyArray1<'py, bool>>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<u8>>)> {
        let (values, reasons) = match &mask {
            None => self.inner.episode_stats(),
            Some(m) => {
                let m = m.as_array();
                if m.len() != self.inner.num_envs() {
                    return Err(errors::EnvError::new_err(format!(
                        "mask has {} entries; expected {} (one per env)",
                        m.len(),
                        self.inner.num_envs()
                    )));
                }
                self.inner.episode_stats_where(|i| m[i])
            }
        };
        let k = EpisodeStats::KEYS.len();
        let array = Array2::from_shape_vec((self.inner.num_envs(), k), values)
            .map_err(|e| errors::EnvError::new_err(e.to_string()))?;
        let codes: Vec<u8> = reasons.into_iter().map(EndReason::code).collect();
        Ok((array.into_pyarray(py), PyArray1::from_vec(py, codes)))
    }

    /// Reset options fixing every part of env `index`'s current episode, as
    /// JSON text.
    fn replay_options_json(&self, index: usize) -> PyResult<String> {
        to_json(&self.inner.replay_options(index).map_err(env_error)?)
    }

    /// Steps every env with an (N, action_dim) float64 array; returns
    /// (observations, rewards, terminated, truncated), written straight into
    /// new numpy arrays with the GIL released.
    fn step<'py>(&mut self, py: Python<'py>, actions: &Bound<'py, PyAny>) -> PyResult<StepArrays<'py>> {
        let (outputs, ()) = self.step_then(py, actions, CoreBatch::step)?;
        Ok(outputs)
    }

    /// [`Batch::step`] and [`Batch::infos`] in one call, the info columns
    /// gathered by the stepping threads: ((observations, rewards,
    /// terminated, truncated), infos).
    fn step_with_infos<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<(StepArrays<'py>, Bound<'py, PyDict>)> {
        let n = self.inner.num_envs();
        let (arrays, cols) = self.step_then(py, actions, CoreBatch::step_with_infos)?;
        Ok((arrays, batch_info_dict(py, cols, vec![true; n])?))
    }
    /// The infos of the last step (Gymnasium's vector layout: arrays over
    /// envs with `_key` masks).
    fn infos<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let cols = py.detach(|| self.inner.info_columns());
        batch_info_dict(py, cols, vec![self.inner.started(); self.inner.num_envs()])
    }

    /// Same-step autoreset: (mask, final observations (N, dim), final infos)
    /// of the envs whose episode ended in the last step.
    #[allow(clippy::type_complexity)]
    fn finals<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(
        Bound<'py, PyArray1<bool>>,
        Bound<'py, PyArray2<f32>>,
        Bound<'py, PyDict>,
    )> {
        let (mask, obs) = self.final_observations(py)?;
        let cols = py.detach(|| self.inner.final_info_columns());
        let info = batch_info_dict(py, cols, mask.to_vec()?)?;
        Ok((mask, obs, info))
    }

    /// [`Batch::finals`] without the final infos: (mask, final observations
    /// (N, dim)), zero rows where no episode ended.
    #[allow(clippy::type_complexity)]
    fn final_observations<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyArray1<bool>>, Bound<'py, PyArray2<f32>>)> {
        let (n, dim) = (self.inner.num_envs(), self.inner.observation_dim());
        let mask: Vec<bool> = (0..n).map(|i| self.inner.has_final(i)).collect();
        let mut obs = vec![0.0f32; n * dim];
        for (i, row) in obs.chunks_mut(dim).enumerate() {
            if let Some(f) = self.inner.final_observation(i) {
                row.copy_from_slice(f);
            }
        }
        let obs =
            Array2::from_shape_vec((n, dim), obs).map_err(|e| errors::EnvError::new_err(e.to_string()))?;
        Ok((Array1::from(mask).into_pyarray(py), obs.into_pyarray(py)))
    }
}

/// (observations, rewards, terminated, truncated) of a batch step.
type StepArrays<'py> = (
    Bound<'py, PyArray2<f32>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
);

impl Batch {
    /// Runs `step` (one of the core's batch steps) with the GIL released,
    /// writing into new numpy arrays.
    fn step_then<'py, T: Send>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
        step: impl FnOnce(
                &mut CoreBatch,
                &[f64],
                &mut [f32],
                &mut [f64],
                &mut [bool],
                &mut [bool],
            ) -> Result<T, EnvError>
            + Send,
    ) -> PyResult<(StepArrays<'py>, T)> {
        let n = self.inner.num_envs();
        let actions = read_actions(actions, 2)?;
        let obs = PyArray2::<f32>::zeros(py, (n, self.inner.observation_dim()), false);
        let rewards = PyArray1::<f64>::zeros(py, n, false);
        let terminated = PyArray1::<bool>::zeros(py, n, false);
        let truncated = PyArray1::<bool>::zeros(py, n, false);
        let extra = {
            let (mut o, mut r) = (obs.readwrite(), rewards.readwrite());
            let (mut te, mut tr) = (terminated.readwrite(), truncated.readwrite());
            let (o, r, te, tr) = (
                o.as_slice_mut()?,
                r.as_slice_mut()?,
                te.as_slice_mut()?,
                tr.as_slice_mut()?,
            );
            let inner = &mut self.inner;
            py.detach(|| step(inner, &actions, o, r, te, tr))
                .map_err(env_error)?
        };
        Ok(((obs, rewards, terminated, truncated), extra))
    }
}

fn to_json<T: serde::Serialize>(value: &T) -> PyResult<String> {
    serde_json::to_string(value).map_err(|e| errors::EnvError::new_err(e.to_string()))
}

/// The named randomization distributions (`default` for training, `harsh`
/// for stress tests) as JSON text, for an env's `randomization` argument.
#[pyfunction]
fn randomization_profile(name: &str) -> PyResult<String> {
    to_json(&RandomizationConfig::profile(name).map_err(env_error)?)
}

/// Adds the classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Env>()?;
    m.add_class::<Batch>()?;
    m.add_function(wrap_pyfunction!(randomization_profile, m)?)?;
    m.add("EPISODE_STAT_KEYS", EpisodeStats::KEYS.to_vec())?;
    m.add("RANDOMIZATION_PROFILES", velogym_core::env::PROFILES.to_vec())?;
    let reasons: Vec<&str> = std::iter::once("")
        .chain(EndReason::ALL.iter().map(|r| r.name()))
        .collect();
    m.add("END_REASONS", reasons)?;
    m.add("DEFAULT_MAX_EPISODE_STEPS", DEFAULT_MAX_EPISODE_STEPS)?;
    m.add("TASK_VERSIONS", TASK_VERSIONS.to_vec())?;
    Ok(())
}

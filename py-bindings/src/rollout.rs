//! `velogym._core.Rollout`: whole episodes ridden by a baseline policy in
//! the core (`velogym_core::rollout`). Conversion and GIL release only.

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;

use velogym_core::env::{EnvConfig, EpisodeStats, ResetOptions};
use velogym_core::policy::PolicyConfig;
use velogym_core::rollout::{Rollout as CoreRollout, RolloutError};

use crate::errors;

fn rollout_error(e: RolloutError) -> PyErr {
    errors::EnvError::new_err(e.to_string())
}

/// A baseline policy riding whole episodes of one env configuration in
/// parallel: `Rollout(env_config_json, policy_config_json, threads=0)`.
#[pyclass(module = "velogym._core")]
pub struct Rollout {
    inner: CoreRollout,
}

#[pymethods]
impl Rollout {
    #[new]
    #[pyo3(signature = (env_config_json, policy_config_json, threads=0))]
    fn new(env_config_json: &str, policy_config_json: &str, threads: usize) -> PyResult<Self> {
        let config = EnvConfig::from_json(env_config_json).map_err(|e| rollout_error(e.into()))?;
        let policy = PolicyConfig::from_json(policy_config_json).map_err(|e| rollout_error(e.into()))?;
        let inner = CoreRollout::new(config, policy, threads).map_err(rollout_error)?;
        Ok(Rollout { inner })
    }

    /// One episode per seed (reset options as JSON text or None), ridden
    /// with the GIL released: an (n, len(EPISODE_STAT_KEYS)) array of their
    /// statistics and their end reasons, in the order of the seeds.
    #[pyo3(signature = (seeds, options_json=None))]
    fn ride<'py>(
        &self,
        py: Python<'py>,
        seeds: Vec<u64>,
        options_json: Option<&str>,
    ) -> PyResult<(Bound<'py, PyArray2<f64>>, Vec<&'static str>)> {
        let options =
            ResetOptions::from_json(options_json.unwrap_or("")).map_err(|e| rollout_error(e.into()))?;
        let inner = &self.inner;
        let outcomes = py
            .detach(|| inner.ride(&seeds, &options))
            .map_err(rollout_error)?;
        let k = EpisodeStats::KEYS.len();
        let values: Vec<f64> = outcomes.iter().flat_map(|o| o.stats.values()).collect();
        let array = Array2::from_shape_vec((outcomes.len(), k), values)
            .map_err(|e| errors::EnvError::new_err(e.to_string()))?;
        let reasons = outcomes.iter().map(|o| o.end_reason.name()).collect();
        Ok((array.into_pyarray(py), reasons))
    }
}

/// Adds `Rollout` to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Rollout>()?;
    Ok(())
}

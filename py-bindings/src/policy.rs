//! `velogym._core.Policy`: the baseline policies (`velogym_core::policy`).
//! Conversion and GIL release only; every decision is made in the core.

use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use velogym_core::policy::{self, PolicyError as CorePolicyError};

create_exception!(
    velogym,
    PolicyError,
    PyValueError,
    "An invalid baseline policy, a policy that does not apply to the task, or a bad observation: \
     the message names the policy, the task or the field, the value and what is allowed."
);

fn policy_error(e: CorePolicyError) -> PyErr {
    PolicyError::new_err(e.to_string())
}

/// A baseline policy (fuzzy force, fuzzy shift, both, PID, constant) acting
/// from observations only, with a state slot per env.
///
/// `Policy(policy_config_json, env_config_json, num_envs=1)`: the policy's
/// `PolicyConfig` JSON (e.g. `{"kind": "pid", "kp": 0.05}`), the env's
/// `EnvConfig` JSON (its task, action mode, normalization and observation
/// layout) and the number of envs it acts for.
#[pyclass(module = "velogym._core")]
pub struct Policy {
    inner: policy::Policy,
}

#[pymethods]
impl Policy {
    #[new]
    #[pyo3(signature = (policy_config_json, env_config_json, num_envs=1))]
    fn new(policy_config_json: &str, env_config_json: &str, num_envs: usize) -> PyResult<Self> {
        let inner =
            policy::Policy::from_json(policy_config_json, env_config_json, num_envs).map_err(policy_error)?;
        Ok(Policy { inner })
    }

    /// The flat float64 actions for float32 observations: a 1-D observation
    /// of length `observation_dim` (policies of one env) gives a 1-D action
    /// of length `action_dim`; a `(num_envs, observation_dim)` array gives
    /// `(num_envs, action_dim)` actions, computed with the GIL released.
    /// Advances the policy's state.
    fn predict<'py>(
        &mut self,
        py: Python<'py>,
        obs: PyReadonlyArrayDyn<'py, f32>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (n, od, ad) = (
            self.inner.num_envs(),
            self.inner.observation_dim(),
            self.inner.action_dim(),
        );
        let shape = obs.shape().to_vec();
        // A copy, so that no Python thread can write the data while the GIL
        // is released; in logical row-major order whatever the memory layout.
        let data: Vec<f32> = match obs.as_slice() {
            Ok(s) if obs.is_c_contiguous() => s.to_vec(),
            _ => obs.as_array().iter().copied().collect(),
        };
        match shape.as_slice() {
            [len] => {
                if n != 1 {
                    return Err(PolicyError::new_err(format!(
                        "obs has shape ({len},) but the policy acts for {n} envs; pass a ({n}, {od}) array"
                    )));
                }
                let action = self.inner.predict(&data).map_err(policy_error)?;
                Ok(Array1::from_vec(action).into_dyn().into_pyarray(py))
            }
            [rows, cols] => {
                if *rows != n || *cols != od {
                    return Err(PolicyError::new_err(format!(
                        "obs has shape ({rows}, {cols}); expected ({n}, {od}) (num_envs, observation_dim)"
                    )));
                }
                let mut out = vec![0.0; n * ad];
                let inner = &mut self.inner;
                py.detach(|| inner.predict_batch(&data, &mut out))
                    .map_err(policy_error)?;
                let out = Array2::from_shape_vec((n, ad), out)
                    .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
                Ok(out.into_dyn().into_pyarray(py))
            }
            _ => Err(PolicyError::new_err(format!(
                "obs has {} dimension(s); expected 1 ({od},) or 2 ({n}, {od})",
                shape.len()
            ))),
        }
    }

    /// Clears the state of env `index`, or of every env when `index` is None
    /// (call at episode starts).
    #[pyo3(signature = (index=None))]
    fn reset(&mut self, index: Option<usize>) -> PyResult<()> {
        match index {
            None => {
                self.inner.reset();
                Ok(())
            }
            Some(i) => self.inner.reset_env(i).map_err(policy_error),
        }
    }

    /// The policy's kind (`fuzzy_force`, `fuzzy_shift`, `fuzzy_both`, `pid`, `constant`).
    #[getter]
    fn kind(&self) -> &'static str {
        self.inner.config().kind()
    }

    /// Number of env slots.
    #[getter]
    fn num_envs(&self) -> usize {
        self.inner.num_envs()
    }

    /// Values in one observation.
    #[getter]
    fn observation_dim(&self) -> usize {
        self.inner.observation_dim()
    }

    /// Values in one flat action.
    #[getter]
    fn action_dim(&self) -> usize {
        self.inner.action_dim()
    }

    /// The task's name (`cadence`, `shift`, `ride`).
    #[getter]
    fn task(&self) -> &'static str {
        self.inner.env_config().task.name()
    }

    /// The action mode's name (`native`, `box`, `multi_discrete`).
    #[getter]
    fn action_mode(&self) -> &'static str {
        self.inner.env_config().action_mode.name()
    }

    /// The full policy configuration (defaults filled in) as JSON.
    #[getter]
    fn config_json(&self) -> PyResult<String> {
        serde_json::to_string(self.inner.config()).map_err(|e| PolicyError::new_err(e.to_string()))
    }

    fn __repr__(&self) -> String {
        format!(
            "Policy(kind={:?}, task={:?}, action_mode={:?}, num_envs={})",
            self.kind(),
            self.task(),
            self.action_mode(),
            self.inner.num_envs()
        )
    }
}

/// Adds `Policy`, `PolicyError` and `PID_BOTH_RIDE_V3` (the core's
/// [`policy::PID_BOTH_RIDE_V3`] as the JSON text of `pid_both`'s parameters)
/// to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Policy>()?;
    m.add("PolicyError", m.py().get_type::<PolicyError>())?;
    let tuned = serde_json::to_string(&policy::PID_BOTH_RIDE_V3)
        .map_err(|e| PyValueError::new_err(format!("PID_BOTH_RIDE_V3: {e}")))?;
    m.add("PID_BOTH_RIDE_V3", tuned)?;
    Ok(())
}

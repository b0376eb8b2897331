//! Python exceptions for the core's errors (all subclasses of ValueError for
//! bad arguments; OSError for files that cannot be written).

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

create_exception!(
    velogym,
    ScenarioError,
    PyValueError,
    "An invalid scenario: the message names the file, the field, the value and the allowed range."
);

create_exception!(
    velogym,
    FuzzyError,
    PyValueError,
    "An invalid .fis file or fuzzy input: the message names the line or the field and the allowed values."
);

create_exception!(
    velogym,
    EnvError,
    PyValueError,
    "An invalid environment configuration, reset option or action, or a step before reset."
);

create_exception!(
    velogym,
    ResetNeeded,
    pyo3::exceptions::PyRuntimeError,
    "step() before reset() or after the episode ended (the Python envs raise gymnasium.error.ResetNeeded)."
);

/// Adds the exception classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("FuzzyError", m.py().get_type::<FuzzyError>())?;
    m.add("EnvError", m.py().get_type::<EnvError>())?;
    m.add("ResetNeeded", m.py().get_type::<ResetNeeded>())?;
    Ok(())
}

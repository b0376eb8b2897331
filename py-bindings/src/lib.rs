//! Python bindings of `velogym-core`: argument conversion, GIL release and
//! error mapping only. Every computation happens in the core crate.

use pyo3::prelude::*;

mod env;
mod errors;
mod fuzzy;
mod policy;
mod rollout;
mod simulate;
mod stats;

/// The compiled core of velogym (`velogym._core`).
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    simulate::register(m)?;
    fuzzy::register(m)?;
    env::register(m)?;
    policy::register(m)?;
    rollout::register(m)?;
    stats::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}

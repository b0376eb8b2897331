//! `simulate`: run a scenario, return its trace as numpy columns.

use std::path::{Path, PathBuf};

use numpy::IntoPyArray;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use velogym_core::bike::Preset;
use velogym_core::power_curve::power_curve;
use velogym_core::scenario::{Format, LoadedScenario, Scenario, ScenarioError};
use velogym_core::sim::{Trace, TRACE_COLUMNS};

use crate::errors;

fn scenario_error(e: ScenarioError) -> PyErr {
    errors::ScenarioError::new_err(e.to_string())
}

fn columns_dict<'py>(py: Python<'py>, trace: &Trace) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    for (name, column) in trace.columns() {
        dict.set_item(name, column.into_pyarray(py))?;
    }
    Ok(dict)
}

fn load(source: &str, format: &str, base_dir: Option<PathBuf>) -> PyResult<LoadedScenario> {
    let format = match format {
        "path" => return Scenario::load(Path::new(source)).map_err(scenario_error),
        "toml" => Format::Toml,
        "json" => Format::Json,
        other => {
            return Err(PyValueError::new_err(format!(
                "format = {other:?} is not one of 'path', 'toml', 'json'"
            )))
        }
    };
    let origin = "<scenario>".to_owned();
    let scenario = Scenario::parse(source, format)
        .map_err(|problem| scenario_error(ScenarioError::new(origin.clone(), problem)))?;
    Ok(LoadedScenario {
        scenario,
        base_dir,
        origin,
    })
}

/// Runs a scenario given as a file path (`format="path"`) or as TOML/JSON
/// text, optionally writing the CSV trace atomically to `csv_path`; returns
/// the trace as a dict of float64 arrays keyed by column name.
#[pyfunction]
#[pyo3(signature = (source, format, base_dir=None, csv_path=None))]
fn run_scenario<'py>(
    py: Python<'py>,
    source: &str,
    format: &str,
    base_dir: Option<PathBuf>,
    csv_path: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let loaded = load(source, format, base_dir)?;
    let trace = py.detach(|| loaded.run()).map_err(scenario_error)?;
    if let Some(path) = csv_path {
        py.detach(|| trace.write_csv_atomic(&path))
            .map_err(|e| PyOSError::new_err(format!("cannot write {}: {e}", path.display())))?;
    }
    columns_dict(py, &trace)
}

/// Resistive power (W) of a bike preset with its table rider at each speed
/// (m/s), flat road, calm air (thesis Figure 4-3).
#[pyfunction]
fn preset_power_curve<'py>(
    py: Python<'py>,
    preset: &str,
    speeds_mps: Vec<f64>,
) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
    let preset = Preset::ALL
        .into_iter()
        .find(|p| p.name() == preset)
        .ok_or_else(|| {
            let names: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
            PyValueError::new_err(format!("preset = {preset:?} is not one of {names:?}"))
        })?;
    Ok(power_curve(preset, &speeds_mps).into_pyarray(py))
}

/// Recomputes the thesis's chapter 4 (GIL released); returns the figures'
/// data and the checks as JSON text (see `velogym_core::reproduce`).
#[pyfunction]
fn reproduce_json(py: Python<'_>) -> PyResult<String> {
    let result = py.detach(velogym_core::reproduce::reproduce);
    let reproduction = result.map_err(|problem| scenario_error(ScenarioError::new("reproduce", problem)))?;
    serde_json::to_string(&reproduction).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
}

/// The thesis page's figures for the choices velogym makes where the thesis
/// leaves them open (GIL released), as JSON text (see
/// `velogym_core::reproduce::choices`).
#[pyfunction]
fn reproduce_choices_json(py: Python<'_>) -> PyResult<String> {
    let result = py.detach(velogym_core::reproduce::choices);
    let choices = result.map_err(|problem| scenario_error(ScenarioError::new("reproduce", problem)))?;
    serde_json::to_string(&choices).map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
}

/// Adds the functions and constants to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(preset_power_curve, m)?)?;
    m.add_function(wrap_pyfunction!(reproduce_json, m)?)?;
    m.add_function(wrap_pyfunction!(reproduce_choices_json, m)?)?;
    m.add("TRACE_COLUMNS", TRACE_COLUMNS.to_vec())?;
    let presets: Vec<&str> = Preset::ALL.iter().map(|p| p.name()).collect();
    m.add("PRESETS", presets)?;
    Ok(())
}

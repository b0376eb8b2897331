//! `velogym._core.FuzzySystem`: MATLAB-compatible Mamdani systems from Python.

use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use velogym_core::fuzzy::{self, FuzzyError, Variable};

use crate::errors;

fn fuzzy_error(e: FuzzyError) -> PyErr {
    errors::FuzzyError::new_err(e.to_string())
}

/// (outputs, no_rule_fired) of a batch, each (n, n_outputs).
type BatchEvaluation<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<bool>>);

/// A Mamdani fuzzy inference system with MATLAB Fuzzy Logic Toolbox
/// semantics (evalfis on `n_points` output samples).
#[pyclass(module = "velogym._core", frozen)]
pub struct FuzzySystem {
    inner: fuzzy::FuzzySystem,
}

fn variable_dict<'py>(py: Python<'py>, v: &Variable) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", &v.name)?;
    d.set_item("range", v.range.to_vec())?;
    let mfs: Vec<(String, String, Vec<f64>)> = v
        .mfs
        .iter()
        .map(|m| {
            (
                m.name.clone(),
                m.mf.kind().name().to_owned(),
                m.mf.params().to_vec(),
            )
        })
        .collect();
    d.set_item("mfs", mfs)?;
    Ok(d)
}

#[pymethods]
impl FuzzySystem {
    /// Parses `.fis` text; `n_points` output samples (default 101).
    #[new]
    #[pyo3(signature = (fis_text, n_points=fuzzy::DEFAULT_POINTS))]
    fn new(fis_text: &str, n_points: usize) -> PyResult<Self> {
        let spec = fuzzy::parse_fis(fis_text).map_err(fuzzy_error)?;
        let inner = fuzzy::FuzzySystem::with_points(spec, n_points).map_err(fuzzy_error)?;
        Ok(FuzzySystem { inner })
    }

    /// The thesis's force (cadence) controller, `baselines/fuzzy/forcecontrol.fis`.
    #[staticmethod]
    fn thesis_force_controller() -> Self {
        FuzzySystem {
            inner: fuzzy::thesis_force_controller(),
        }
    }

    /// The thesis's gear shifter, `baselines/fuzzy/gearshift.fis`.
    #[staticmethod]
    fn thesis_gear_shifter() -> Self {
        FuzzySystem {
            inner: fuzzy::thesis_gear_shifter(),
        }
    }

    /// The system's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.spec().name.clone()
    }

    /// Number of output samples of the defuzzification.
    #[getter]
    fn n_points(&self) -> usize {
        self.inner.n_points()
    }

    /// The input variables: dicts of name, range and mfs (name, type, params).
    #[getter]
    fn inputs<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.inner
            .spec()
            .inputs
            .iter()
            .map(|v| variable_dict(py, v))
            .collect()
    }

    /// The output variables, as `inputs`.
    #[getter]
    fn outputs<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.inner
            .spec()
            .outputs
            .iter()
            .map(|v| variable_dict(py, v))
            .collect()
    }

    /// The rules as (antecedents, consequents, weight, connection) with
    /// MATLAB's 1-based MF indices (negative = NOT, 0 = don't care) and
    /// connection "and" or "or".
    #[getter]
    fn rules(&self) -> Vec<(Vec<i32>, Vec<i32>, f64, &'static str)> {
        self.inner
            .spec()
            .rules
            .iter()
            .map(|r| {
                let connection = match r.connection {
                    fuzzy::Connection::And => "and",
                    fuzzy::Connection::Or => "or",
                };
                (r.antecedents.clone(), r.consequents.clone(), r.weight, connection)
            })
            .collect()
    }

    /// Methods: and, or, implication, aggregation, defuzzification.
    #[getter]
    fn methods(&self) -> (String, String, String, String, String) {
        let s = self.inner.spec();
        (
            s.and_method.name().into(),
            s.or_method.name().into(),
            s.imp_method.name().into(),
            s.agg_method.name().into(),
            s.defuzz_method.name().into(),
        )
    }

    /// Evaluates one input vector; returns (outputs, no_rule_fired) where
    /// no_rule_fired[k] says output k fell back to its range's midpoint.
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        inputs: PyArrayLike1<'py, f64, AllowTypeChange>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Vec<bool>)> {
        let x: Vec<f64> = inputs.as_array().iter().copied().collect();
        let eval = self.inner.evaluate(&x).map_err(fuzzy_error)?;
        let fired = (0..self.inner.num_outputs())
            .map(|k| eval.flags.no_rule_fired(k))
            .collect();
        Ok((eval.outputs.into_pyarray(py), fired))
    }

    /// Evaluates each row of an (n, n_inputs) array in parallel with the GIL
    /// released; returns ((n, n_outputs) outputs, (n, n_outputs) no_rule_fired).
    fn evaluate_batch<'py>(
        &self,
        py: Python<'py>,
        inputs: PyArrayLike2<'py, f64, AllowTypeChange>,
    ) -> PyResult<BatchEvaluation<'py>> {
        let view = inputs.as_array();
        let (rows, cols) = view.dim();
        let (ni, no) = (self.inner.num_inputs(), self.inner.num_outputs());
        if cols != ni {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "inputs has {cols} columns; the system has {ni} inputs"
            )));
        }
        let x = view.as_standard_layout().into_owned();
        let x = x.as_slice().unwrap_or(&[]);
        let mut out = vec![0.0; rows * no];
        let mut masks = vec![0u64; rows];
        py.detach(|| self.inner.evaluate_batch(x, &mut out, &mut masks))
            .map_err(|(row, e)| errors::FuzzyError::new_err(format!("row {row}: {e}")))?;
        let fired: Vec<bool> = masks
            .iter()
            .flat_map(|m| (0..no).map(move |k| m & (1 << k) != 0))
            .collect();
        let out = numpy::ndarray::Array2::from_shape_vec((rows, no), out)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        let fired = numpy::ndarray::Array2::from_shape_vec((rows, no), fired)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
        Ok((out.into_pyarray(py), fired.into_pyarray(py)))
    }

    /// The `.fis` text (MATLAB writefis layout).
    fn to_fis(&self) -> String {
        self.inner.to_fis_string()
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String, usize))> {
        let this = slf.get();
        Ok((
            slf.get_type().into_any(),
            (this.inner.to_fis_string(), this.inner.n_points()),
        ))
    }

    fn __repr__(&self) -> String {
        let s = self.inner.spec();
        format!(
            "FuzzySystem(name={:?}, inputs={}, outputs={}, rules={})",
            s.name,
            s.inputs.len(),
            s.outputs.len(),
            s.rules.len()
        )
    }
}

/// Adds the class to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<FuzzySystem>()?;
    m.add("FORCE_CONTROLLER_FIS", fuzzy::FORCE_CONTROLLER_FIS)?;
    m.add("GEAR_SHIFTER_FIS", fuzzy::GEAR_SHIFTER_FIS)?;
    Ok(())
}

//! `velogym._core` aggregate statistics (`velogym_core::stats`): IQM,
//! stratified bootstrap intervals, probability of improvement, normalized
//! scores; and the intervals of rates over rides (`velogym_core::proportions`):
//! Wilson's, and Newcombe's paired difference. Conversion and GIL release
//! only; every computation is in the core.

use numpy::ndarray::{ArrayD, IxDyn};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayDyn, PyArrayLike1, PyArrayLikeDyn};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use velogym_core::proportions::{self, PairedCounts, Z_95};
use velogym_core::stats::{self, Interval, Statistic, StatsError as CoreStatsError, MAX_REPS};

create_exception!(
    velogym,
    StatsError,
    PyValueError,
    "An invalid argument of a statistic (empty data, a non-finite value, reps, confidence, \
     statistic, mismatched strata): the message names the argument, the value and what is allowed."
);

fn stats_error(e: CoreStatsError) -> PyErr {
    StatsError::new_err(e.to_string())
}

type Values<'py> = PyArrayLike1<'py, f64, AllowTypeChange>;

/// Copies the strata out of Python (so that the GIL can be released).
fn copy_strata(strata: Vec<Values<'_>>) -> Vec<Vec<f64>> {
    strata.iter().map(|a| a.as_array().to_vec()).collect()
}

fn refs(strata: &[Vec<f64>]) -> Vec<&[f64]> {
    strata.iter().map(Vec::as_slice).collect()
}

/// `reps` as a count, or the core's error message for a negative one.
fn reps_arg(reps: i64) -> PyResult<usize> {
    usize::try_from(reps).map_err(|_| {
        StatsError::new_err(format!(
            "reps = {reps} is outside the allowed range 1..={MAX_REPS}"
        ))
    })
}

/// `seed` as a u64, for any Python int.
fn seed_arg(seed: &Bound<'_, PyAny>) -> PyResult<u64> {
    seed.extract::<u64>().map_err(|_| {
        StatsError::new_err(format!(
            "seed = {} is outside the allowed range 0..={} (an int)",
            seed.repr().map(|r| r.to_string()).unwrap_or_else(|_| "?".into()),
            u64::MAX
        ))
    })
}

fn triple(ci: Interval) -> (f64, f64, f64) {
    (ci.point, ci.lo, ci.hi)
}

/// Interquartile mean of a 1-D array: `scipy.stats.trim_mean(x, 0.25)`.
#[pyfunction]
#[pyo3(signature = (x))]
fn iqm(x: Values<'_>) -> PyResult<f64> {
    let values = x.as_array().to_vec();
    stats::iqm(&values).map_err(stats_error)
}

/// `(point, lo, hi)`: `statistic` (`"mean"`, `"median"`, `"iqm"`) of all the
/// values of `strata` (1-D arrays, one per scenario) pooled, and the
/// percentile interval of `reps` stratified bootstrap resamples at level
/// `confidence`, seeded by `seed`. Computed with the GIL released.
#[pyfunction]
#[pyo3(signature = (strata, statistic, reps, confidence, seed))]
fn stratified_bootstrap(
    py: Python<'_>,
    strata: Vec<Values<'_>>,
    statistic: &str,
    reps: i64,
    confidence: f64,
    seed: &Bound<'_, PyAny>,
) -> PyResult<(f64, f64, f64)> {
    let statistic = Statistic::from_name(statistic).map_err(stats_error)?;
    let (reps, seed) = (reps_arg(reps)?, seed_arg(seed)?);
    let strata = copy_strata(strata);
    py.detach(|| stats::stratified_bootstrap(&refs(&strata), statistic, reps, confidence, seed))
        .map(triple)
        .map_err(stats_error)
}

/// `(point, lo, hi)`: the mean over the strata of `P(X > Y) + ½ P(X = Y)`
/// (stratum `s` of `x_strata` and `y_strata` is the same scenario), and the
/// percentile interval of `reps` stratified bootstrap resamples at level
/// `confidence`, seeded by `seed`. Computed with the GIL released.
#[pyfunction]
#[pyo3(signature = (x_strata, y_strata, reps, confidence, seed))]
fn probability_of_improvement(
    py: Python<'_>,
    x_strata: Vec<Values<'_>>,
    y_strata: Vec<Values<'_>>,
    reps: i64,
    confidence: f64,
    seed: &Bound<'_, PyAny>,
) -> PyResult<(f64, f64, f64)> {
    let (reps, seed) = (reps_arg(reps)?, seed_arg(seed)?);
    let (x, y) = (copy_strata(x_strata), copy_strata(y_strata));
    py.detach(|| stats::probability_of_improvement(&refs(&x), &refs(&y), reps, confidence, seed))
        .map(triple)
        .map_err(stats_error)
}

/// A count argument as a u64, or a message naming it for a negative one.
fn count_arg(field: &str, value: i64) -> PyResult<u64> {
    u64::try_from(value).map_err(|_| {
        StatsError::new_err(format!(
            "{field} = {value} is outside the allowed range 0 or more (a count)"
        ))
    })
}

/// `(rate, lo, hi)`: `k / n` and its Wilson score interval at the normal
/// quantile `z` (`Z_95` for 95 %).
#[pyfunction]
#[pyo3(signature = (k, n, z))]
fn wilson_interval(k: i64, n: i64, z: f64) -> PyResult<(f64, f64, f64)> {
    let (k, n) = (count_arg("k", k)?, count_arg("n", n)?);
    proportions::wilson_interval(k, n, z)
        .map(triple)
        .map_err(stats_error)
}

/// `(difference, lo, hi)`: the difference of two failure rates on the same `n`
/// rides, `(only_a − only_b) / n`, with Newcombe's hybrid score interval at
/// the normal quantile `z`.
#[pyfunction]
#[pyo3(signature = (both, only_a, only_b, n, z))]
fn paired_difference(both: i64, only_a: i64, only_b: i64, n: i64, z: f64) -> PyResult<(f64, f64, f64)> {
    let counts = PairedCounts {
        both: count_arg("both", both)?,
        only_a: count_arg("only_a", only_a)?,
        only_b: count_arg("only_b", only_b)?,
        n: count_arg("n", n)?,
    };
    proportions::paired_difference(counts, z)
        .map(triple)
        .map_err(stats_error)
}

/// `100 (x − low) / (high − low)` elementwise, an array of `x`'s shape.
#[pyfunction]
#[pyo3(signature = (x, low, high))]
fn normalized_score<'py>(
    py: Python<'py>,
    x: PyArrayLikeDyn<'py, f64, AllowTypeChange>,
    low: f64,
    high: f64,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let view = x.as_array();
    let shape = view.shape().to_vec();
    let values: Vec<f64> = view.iter().copied().collect();
    let scores = stats::normalized_scores(&values, low, high).map_err(stats_error)?;
    let out = ArrayD::from_shape_vec(IxDyn(&shape), scores)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))?;
    Ok(out.into_pyarray(py))
}

/// Adds the statistics functions and `StatsError` to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(iqm, m)?)?;
    m.add_function(wrap_pyfunction!(stratified_bootstrap, m)?)?;
    m.add_function(wrap_pyfunction!(probability_of_improvement, m)?)?;
    m.add_function(wrap_pyfunction!(normalized_score, m)?)?;
    m.add_function(wrap_pyfunction!(wilson_interval, m)?)?;
    m.add_function(wrap_pyfunction!(paired_difference, m)?)?;
    m.add("Z_95", Z_95)?;
    m.add("StatsError", m.py().get_type::<StatsError>())?;
    Ok(())
}

"""velogym.metrics (Rust ``velogym_core::stats``) against independent numpy/scipy code."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.stats
from hypothesis import given, settings
from hypothesis import strategies as st
from velogym import metrics
from velogym._core import StatsError

REPS = 20_000


def _rel_close(a: float, b: float, tol: float = 1e-12) -> bool:
    return abs(a - b) <= tol * (1.0 + max(abs(a), abs(b)))


def _strata(seed: int, sizes: tuple[int, ...], skew: float = 1.0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.gamma(2.0, 10.0, size=n) + skew * s for s, n in enumerate(sizes)]


NP_STATISTICS = {
    "iqm": lambda a, axis=None: scipy.stats.trim_mean(a, 0.25, axis=axis),
    "mean": np.mean,
    "median": np.median,
}


def _np_bootstrap(strata, statistic, reps, confidence, seed):
    """Stratified percentile bootstrap, written independently with numpy."""
    rng = np.random.default_rng(seed)
    samples = np.concatenate(
        [s[rng.integers(0, len(s), size=(reps, len(s)))] for s in strata], axis=1
    )
    stats = NP_STATISTICS[statistic](samples, axis=1)
    alpha = 100 * (1 - confidence) / 2
    lo, hi = np.percentile(stats, [alpha, 100 - alpha])
    return NP_STATISTICS[statistic](np.concatenate(strata)), lo, hi


def _np_poi_point(x_strata, y_strata):
    total = 0.0
    for xs, ys in zip(x_strata, y_strata, strict=True):
        u = 0.0
        for a in xs:
            for b in ys:
                u += 1.0 if a > b else 0.5 if a == b else 0.0
        total += u / (len(xs) * len(ys))
    return total / len(x_strata)


def _np_poi_bootstrap(x_strata, y_strata, reps, confidence, seed):
    rng = np.random.default_rng(seed)
    per_stratum = []
    for xs, ys in zip(x_strata, y_strata, strict=True):
        xr = xs[rng.integers(0, len(xs), size=(reps, len(xs)))][:, :, None]
        yr = ys[rng.integers(0, len(ys), size=(reps, len(ys)))][:, None, :]
        per_stratum.append((xr > yr).mean(axis=(1, 2)) + 0.5 * (xr == yr).mean(axis=(1, 2)))
    stats = np.mean(per_stratum, axis=0)
    alpha = 100 * (1 - confidence) / 2
    return tuple(np.percentile(stats, [alpha, 100 - alpha]))


# --- point estimates ---------------------------------------------------------------


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5, 7, 8, 9, 10, 11, 20, 37, 101])
def test_iqm_matches_scipy_trim_mean(n):
    x = np.random.default_rng(n).normal(3.0, 50.0, size=n)
    assert _rel_close(metrics.iqm(x), float(scipy.stats.trim_mean(x, 0.25)))


def test_iqm_known_values():
    assert metrics.iqm(range(10)) == 4.5
    assert metrics.iqm([1000.0, 1.0, 2.0, 3.0, 4.0]) == 3.0
    assert metrics.iqm([2]) == 2.0


@pytest.mark.parametrize("statistic", metrics.STATISTICS)
def test_aggregate_point_is_the_pooled_statistic(statistic):
    strata = _strata(1, (5, 9, 12, 4))
    point, lo, hi = metrics.aggregate(strata, statistic, reps=100)
    expected = float(NP_STATISTICS[statistic](np.concatenate(strata)))
    assert _rel_close(point, expected)
    assert lo <= hi


# --- bootstrap intervals against numpy ---------------------------------------------


@pytest.mark.parametrize(
    ("statistic", "confidence"), [("iqm", 0.95), ("mean", 0.95), ("median", 0.95), ("iqm", 0.8)]
)
def test_aggregate_ci_matches_numpy_stratified_bootstrap(statistic, confidence):
    strata = _strata(2, (10, 8, 12, 10, 6), skew=15.0)
    point, lo, hi = metrics.aggregate(strata, statistic, REPS, confidence, seed=3)
    np_point, np_lo, np_hi = _np_bootstrap(strata, statistic, REPS, confidence, seed=4)
    assert _rel_close(point, float(np_point))
    # Monte-Carlo error of a quantile of 20000 resamples: about 2 % of the width;
    # two independent estimates agree within 6 % of it.
    tol = 0.06 * (np_hi - np_lo)
    assert abs(lo - np_lo) < tol, (lo, np_lo, tol)
    assert abs(hi - np_hi) < tol, (hi, np_hi, tol)
    assert lo < point < hi


def test_aggregate_is_stratified_not_pooled():
    # Constant strata: a stratified resample never changes the data.
    point, lo, hi = metrics.aggregate([[0.0] * 5, [1.0] * 5], "mean", reps=500)
    assert (point, lo, hi) == (0.5, 0.5, 0.5)
    _, lo, hi = metrics.aggregate([[0.0] * 5 + [1.0] * 5], "mean", reps=500)
    assert lo < 0.4 and hi > 0.6


def test_aggregate_ci_narrows_with_more_data():
    small = _strata(5, (8, 8))
    large = [np.tile(s, 16) for s in small]
    _, lo_s, hi_s = metrics.aggregate(small, reps=1000)
    _, lo_l, hi_l = metrics.aggregate(large, reps=1000)
    assert hi_l - lo_l < 0.5 * (hi_s - lo_s)


# --- probability of improvement ----------------------------------------------------


def test_probability_of_improvement_matches_brute_force_and_numpy_ci():
    x = _strata(6, (10, 7, 12, 9))
    y = [s * 0.9 + 2.0 for s in _strata(7, (8, 11, 6, 10))]
    point, lo, hi = metrics.probability_of_improvement(x, y, REPS, 0.95, seed=1)
    assert _rel_close(point, _np_poi_point(x, y))
    np_lo, np_hi = _np_poi_bootstrap(x, y, REPS, 0.95, seed=2)
    tol = 0.06 * (np_hi - np_lo)
    assert abs(lo - np_lo) < tol, (lo, np_lo, tol)
    assert abs(hi - np_hi) < tol, (hi, np_hi, tol)
    assert 0.0 <= lo < point < hi <= 1.0
    back, _, _ = metrics.probability_of_improvement(y, x, reps=10)
    assert _rel_close(back, 1.0 - point)


def test_probability_of_improvement_hand_worked():
    def p(x, y):
        return metrics.probability_of_improvement(x, y, reps=10)[0]

    assert p([[1.0, 3.0]], [[2.0]]) == 0.5
    assert p([[4.0, 3.0]], [[5.0, 1.0, 3.0]]) == pytest.approx(3.5 / 6, abs=1e-15)
    assert p([[5.0, 6.0]], [[1.0, 2.0]]) == 1.0
    assert p([[1.0]], [[1.0]]) == 0.5
    # A mean over scenarios, not over the pooled pairs.
    assert p([[5.0], [0.0, 0.0, 0.0], [1.0, 3.0]], [[1.0, 2.0, 3.0], [1.0], [2.0]]) == 0.5


# --- normalized score --------------------------------------------------------------


def test_normalized_score():
    assert metrics.normalized_score(5.0, 0.0, 10.0) == 50.0
    assert isinstance(metrics.normalized_score(5, 0, 10), float)
    out = metrics.normalized_score(np.array([[0.0, 2.0], [4.0, 6.0]]), 2.0, 6.0)
    assert out.shape == (2, 2)
    np.testing.assert_allclose(out, [[-50.0, 0.0], [50.0, 100.0]], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(metrics.normalized_score([1.0, 3.0], 3.0, 1.0), [100.0, 0.0])


# --- determinism -------------------------------------------------------------------


def test_deterministic_for_a_seed_and_seed_dependent():
    strata = _strata(8, (9, 9, 9))
    a = metrics.aggregate(strata, "iqm", 500, 0.95, seed=11)
    assert a == metrics.aggregate(strata, "iqm", 500, 0.95, seed=11)
    # Lists or arrays, any order of the episodes within a scenario: same result.
    assert a == metrics.aggregate([list(s[::-1]) for s in strata], "iqm", 500, 0.95, seed=11)
    b = metrics.aggregate(strata, "iqm", 500, 0.95, seed=12)
    assert a[0] == b[0] and a[1:] != b[1:]
    p = metrics.probability_of_improvement(strata, strata[::-1], 500, 0.95, seed=2**64 - 1)
    assert p == metrics.probability_of_improvement(strata, strata[::-1], 500, 0.95, 2**64 - 1)


# --- errors ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: metrics.iqm([]), "x is empty"),
        (lambda: metrics.iqm([1.0, math.nan]), r"x\[1\] = NaN is not finite"),
        (lambda: metrics.iqm([[1.0, 2.0]]), r"x has shape \(1, 2\)"),
        (lambda: metrics.aggregate([]), "strata is empty"),
        (lambda: metrics.aggregate([[1.0], []]), r"strata\[1\] is empty"),
        (lambda: metrics.aggregate([[1.0, math.inf]]), r"strata\[0\]\[1\] = inf is not finite"),
        (lambda: metrics.aggregate([1.0, 2.0]), r"strata\[0\] has shape \(\)"),
        (lambda: metrics.aggregate(np.ones((3, 4))), "strata is a ndarray"),
        (lambda: metrics.aggregate([[1.0]], "trimmed"), 'statistic = "trimmed"'),
        (lambda: metrics.aggregate([[1.0]], reps=0), r"reps = 0 is outside .*1\.\.=1000000"),
        (lambda: metrics.aggregate([[1.0]], reps=-3), r"reps = -3 is outside"),
        (lambda: metrics.aggregate([[1.0]], reps=10**7), r"reps = 10000000 is outside"),
        (
            lambda: metrics.aggregate([[1.0]], confidence=1.0),
            r"confidence = 1 is outside .*\(0, 1\)",
        ),
        (lambda: metrics.aggregate([[1.0]], confidence=0.0), r"confidence = 0 is outside"),
        (lambda: metrics.aggregate([[1.0]], seed=-1), r"seed = -1 is outside"),
        (
            lambda: metrics.probability_of_improvement([[1.0], [2.0]], [[1.0]]),
            "x_strata has 2 strata and y_strata has 1",
        ),
        (
            lambda: metrics.probability_of_improvement([[1.0]], [[math.nan]]),
            r"y_strata\[0\]\[0\] = NaN",
        ),
        (lambda: metrics.probability_of_improvement([[]], [[1.0]]), r"x_strata\[0\] is empty"),
        (lambda: metrics.normalized_score(1.0, 2.0, 2.0), "high = 2 .*low = 2"),
        (lambda: metrics.normalized_score([0.0, math.nan], 0.0, 1.0), r"x\[1\] = NaN"),
        (lambda: metrics.normalized_score(1.0, math.inf, 1.0), "low = inf"),
    ],
)
def test_errors_are_value_errors_naming_the_argument(call, message):
    with pytest.raises(StatsError, match=message) as info:
        call()
    assert isinstance(info.value, ValueError)


# --- property ----------------------------------------------------------------------

finite = st.floats(min_value=-1e9, max_value=1e9, allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None)
@given(
    strata=st.lists(st.lists(finite, min_size=1, max_size=12), min_size=1, max_size=5),
    statistic=st.sampled_from(metrics.STATISTICS),
    confidence=st.floats(min_value=0.01, max_value=0.99),
    seed=st.integers(min_value=0, max_value=2**64 - 1),
)
def test_aggregate_finite_and_ordered_on_random_data(strata, statistic, confidence, seed):
    point, lo, hi = metrics.aggregate(strata, statistic, 50, confidence, seed)
    assert all(math.isfinite(v) for v in (point, lo, hi))
    assert lo <= hi
    values = [v for s in strata for v in s]
    eps = 1e-9 * (1.0 + max(abs(v) for v in values))
    assert min(values) - eps <= lo and hi <= max(values) + eps

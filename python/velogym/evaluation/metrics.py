"""Aggregate metrics for evaluating controllers over a benchmark suite.

Following rliable: R. Agarwal, M. Schwarzer, P. S. Castro, A. Courville and
M. G. Bellemare, *Deep Reinforcement Learning at the Edge of the Statistical
Precipice*, NeurIPS 2021 (https://github.com/google-research/rliable).
The strata are the scenarios of a suite, the samples the episodes (one per
seed) of a scenario; ``strata`` is a sequence of 1-D arrays, one per scenario.
The computations are in Rust (``velogym_core::stats``), deterministic for a
seed and the same on every platform.

Formulas, for sorted values ``x_1 <= ... <= x_n``:

- IQM (interquartile mean), as ``scipy.stats.trim_mean(x, 0.25)``: with
  ``k = floor(n / 4)``, the mean of ``x_{k+1} ... x_{n-k}``.
- ``aggregate``: the statistic (IQM, mean or median) of all the values pooled,
  and a stratified-bootstrap percentile interval: each of ``reps`` resamples
  draws ``n_s`` values with replacement within each stratum ``s`` (its own
  size), the statistic is computed over the pooled resample, and the interval
  is the ``(1 - confidence)/2`` and ``1 - (1 - confidence)/2`` quantiles of
  the ``reps`` statistics (linear interpolation, ``numpy.percentile``'s
  default). The point need not lie inside a percentile interval.
- ``probability_of_improvement``: ``(1/S) sum_s (1/(n_s m_s)) sum_i sum_j
  ([x_si > y_sj] + 0.5 [x_si = y_sj])``, i.e. the Mann-Whitney ``U / (n m)``
  of each scenario averaged over the ``S`` scenarios; its interval resamples
  the X and the Y episodes of each scenario independently.
- ``normalized_score``: ``100 (x - low) / (high - low)``.

Invalid arguments raise :class:`~velogym.StatsError` (a ``ValueError``) naming the
argument, the value and what is allowed.

>>> from velogym import metrics
>>> metrics.iqm(range(10))
4.5
>>> point, lo, hi = metrics.aggregate([[1.0, 2.0, 3.0], [2.0, 5.0, 4.0]], reps=200)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import overload

import numpy as np
import numpy.typing as npt

from velogym import _core
from velogym._core import StatsError

__all__ = [
    "STATISTICS",
    "StatsError",
    "aggregate",
    "iqm",
    "normalized_score",
    "probability_of_improvement",
]

#: The statistics ``aggregate`` accepts.
STATISTICS = ("iqm", "mean", "median")


def _values(name: str, x: npt.ArrayLike) -> npt.NDArray[np.float64]:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 1:
        raise StatsError(
            f"{name} has shape {a.shape}; expected a 1-D array of values (one per episode)"
        )
    return a


def _strata(name: str, strata: Sequence[npt.ArrayLike]) -> list[npt.NDArray[np.float64]]:
    if isinstance(strata, np.ndarray | str):
        raise StatsError(
            f"{name} is a {type(strata).__name__}; expected a sequence of 1-D arrays, one per "
            "scenario (for a 2-D array use list(a) if its rows are the scenarios, or list(a.T) "
            "for rliable's (runs, tasks) score matrices; for one scenario pass [x])"
        )
    return [_values(f"{name}[{i}]", s) for i, s in enumerate(strata)]


def iqm(x: npt.ArrayLike) -> float:
    """Interquartile mean of the 1-D ``x``: ``scipy.stats.trim_mean(x, 0.25)``."""
    return _core.iqm(_values("x", x))


def aggregate(
    strata: Sequence[npt.ArrayLike],
    statistic: str = "iqm",
    reps: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """``(point, lo, hi)``: ``statistic`` (``"iqm"``, ``"mean"``, ``"median"``) of all
    the episodes of all the scenarios pooled, and its stratified-bootstrap percentile
    interval at level ``confidence`` from ``reps`` resamples seeded by ``seed``."""
    return _core.stratified_bootstrap(_strata("strata", strata), statistic, reps, confidence, seed)


def probability_of_improvement(
    x_strata: Sequence[npt.ArrayLike],
    y_strata: Sequence[npt.ArrayLike],
    reps: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """``(point, lo, hi)``: the probability that controller X beats controller Y on a
    scenario, ``P(X > Y) + 0.5 P(X = Y)`` over the episode pairs of each scenario
    averaged over the scenarios (``x_strata[s]`` and ``y_strata[s]`` are the same
    scenario), with its stratified-bootstrap percentile interval."""
    return _core.probability_of_improvement(
        _strata("x_strata", x_strata), _strata("y_strata", y_strata), reps, confidence, seed
    )


@overload
def normalized_score(x: float, low: float, high: float) -> float: ...
@overload
def normalized_score(x: npt.ArrayLike, low: float, high: float) -> npt.NDArray[np.float64]: ...
def normalized_score(x: npt.ArrayLike, low: float, high: float) -> float | npt.NDArray[np.float64]:
    """``100 (x - low) / (high - low)``: 0 at ``low``, 100 at ``high`` (``high < low``
    for scores where lower is better). A float for a scalar ``x``, else an array of
    ``x``'s shape."""
    out = _core.normalized_score(np.asarray(x, dtype=np.float64), low, high)
    return float(out) if out.ndim == 0 else out

"""velogym bench runs and reports every contender (figures are not asserted)."""

import pytest
from velogym import bench


def test_bench_fuzzy_reports_every_contender():
    pytest.importorskip("skfuzzy.control")
    results = bench.bench_fuzzy(seconds=0.01)
    assert set(results) == {
        "velogym single (Python call)",
        "velogym batch of 4096",
        "scikit-fuzzy ControlSystemSimulation",
    }
    assert all(rate > 0 for rate in results.values())


def test_bench_env_reports_every_harness():
    results = bench.bench_env(seconds=0.01, sizes=(8,))
    assert set(results) == {
        "velogym native VectorEnv N=8, zero actions",
        "numpy Ride batch (numpy_ride.py) N=8, zero actions",
        "velogym native VectorEnv N=8, random actions",
        "numpy Ride batch (numpy_ride.py) N=8, random actions",
        "fitted_rk4 0.02 s native VectorEnv N=8, zero actions",
        "fitted_rk4 0.02 s native VectorEnv N=8, random actions",
        "fitted_rk4 0.02 s single gym.make env",
        "SyncVectorEnv of 16 velogym envs",
        "velogym single gym.make env",
        "CartPole-v1 single gym.make env",
    }
    assert all(rate > 0 for rate in results.values())

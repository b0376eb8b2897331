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

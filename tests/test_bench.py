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
    results = bench.bench_env(seconds=0.01, sizes=(8,), stress_rides=4)
    batches = {f"{h} v{v} N=8, {a}" for h in ("core Batch.step (raw)", "make_vec VectorEnv.step",
                                              "make_vec VectorEnv.step, infos=lean",
                                              "numpy comparator (numpy_ride.py)")
               for v in (1, 2) for a in ("zero actions", "random actions")}  # fmt: skip
    singles = {f"single gym.make env v{v}{lean}" for v in (1, 2) for lean in ("", ", infos=lean")}
    assert set(results) == batches | singles | {
        "SyncVectorEnv of 16 velogym envs v1",
        "SyncVectorEnv of 16 velogym envs v2",
        "CartPole-v1 single gym.make env",
        "stress fuzzy-both v1, ride-minutes/s",
        "stress fuzzy-both v2, ride-minutes/s",
    }
    assert all(rate > 0 for rate in results.values())
    # The goals that apply at this size: the core's cost, the single env, the stress.
    goals = {g["goal"]: g for g in bench.env_goals(results)}
    assert set(goals) == {"v2 core cost per env-step / v1's, N=8",
                          "single v2 env step time / CartPole-v1's",
                          "single v2 env step time, infos=lean / CartPole-v1's",
                          "stress fuzzy-both v2, ride-minutes/s"}  # fmt: skip
    assert all(isinstance(g["met"], bool) and g["value"] > 0 for g in goals.values())

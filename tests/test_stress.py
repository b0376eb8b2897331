"""velogym stress: documented outputs, same seed → same files for any batch
size, worst rides that replay through evaluate, and SIGINT / SIGTERM."""

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import velogym
from velogym.cli import main
from velogym.stress import FAILURES, PERCENTILES, wilson_interval

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["stress", "--task", "ride", "--policy", "fuzzy-both", "--rides", "6", "--seed", "5",
        "--worst", "2", "--quiet"]  # fmt: skip


def files(folder):
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}  # fmt: skip


@pytest.fixture(scope="module")
def stressed(tmp_path_factory):
    base = tmp_path_factory.mktemp("stress")
    assert main([*ARGS, "--batch", "4", "--out", str(base / "a")]) == 0
    assert main([*ARGS, "--batch", "6", "--out", str(base / "b")]) == 0
    return base


def test_stress_writes_the_documented_fields(stressed):
    out = stressed / "a"
    assert sorted(p.name for p in out.iterdir()) == ["report.json", "rides.csv", "worst"]
    report = json.loads((out / "report.json").read_text())
    assert report["partial"] is False and report["interrupted_by"] is None
    assert report["rides"] == 6
    cfg = report["config"]
    assert (cfg["task"], cfg["seed"], cfg["rides_requested"], cfg["worst"]) == ("ride", 5, 6, 2)
    assert cfg["policy"]["name"] == "fuzzy-both"
    assert cfg["profile"]["name"] == "harsh"
    profile = velogym._core.randomization_profile("harsh")
    profile = json.loads(profile) if isinstance(profile, str) else profile
    assert cfg["profile"]["randomization"] == profile
    assert cfg["velogym_version"] == velogym.__version__
    assert set(report["failures"]) == {*FAILURES, "any"}
    for f in report["failures"].values():
        assert 0 <= f["lo"] <= f["rate"] <= f["hi"] <= 1
        assert f["rate"] == f["count"] / 6
    assert set(report["percentiles"]) == set(velogym.EPISODE_STAT_KEYS)
    ret = report["percentiles"]["return"]
    assert [ret[f"p{p}"] for p in PERCENTILES] == sorted(ret[f"p{p}"] for p in PERCENTILES)
    assert sum(report["end_reasons"].values()) == 6
    with (out / "rides.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["ride", "seed", *velogym.EPISODE_STAT_KEYS, "end_reason"]
    assert [int(r["seed"]) for r in rows] == [5 + k for k in range(6)]
    returns = [float(r["return"]) for r in rows]
    worst = sorted(range(6), key=lambda k: (returns[k], k))[:2]
    assert [w["ride"] for w in report["worst"]] == worst
    assert sorted(p.name for p in (out / "worst").iterdir()) == sorted(
        f"ride-{k}.json" for k in worst
    )
    scenario = json.loads((out / "worst" / f"ride-{worst[0]}.json").read_text())
    assert scenario["seeds"] == [5 + worst[0]] and scenario["tasks"] == ["ride"]
    assert scenario["expected"]["return"] == returns[worst[0]]
    assert set(scenario["expected"]) == {*velogym.EPISODE_STAT_KEYS, "end_reason"}


def test_same_seed_gives_the_same_files_for_any_batch_size(stressed):
    assert files(stressed / "a") == files(stressed / "b")


def test_a_worst_ride_replays_through_evaluate(stressed, tmp_path):
    report = json.loads((stressed / "a" / "report.json").read_text())
    ride = report["worst"][0]["ride"]
    path = stressed / "a" / "worst" / f"ride-{ride}.json"
    out = tmp_path / "replay"
    assert main(["evaluate", "--scenario", str(path), "--policy", "fuzzy-both", "--task", "ride",
                 "--reps", "20", "--quiet", "--out", str(out)]) == 0  # fmt: skip
    doc = json.loads((out / "results.json").read_text())
    assert doc["replay"]["matches"] is True, doc["replay"]["mismatches"]
    expected = json.loads(path.read_text())["expected"]
    with (out / "episodes.csv").open() as f:
        row = next(r for r in csv.DictReader(f) if r["policy"] == "fuzzy-both")
    for key in velogym.EPISODE_STAT_KEYS:
        want, got = float(expected[key]), float(row[key])
        assert (math.isnan(want) and math.isnan(got)) or want == got, key
    assert row["end_reason"] == expected["end_reason"]


def test_wilson_interval():
    p, lo, hi = wilson_interval(0, 10)
    assert p == 0 and lo == 0 and 0.27 < hi < 0.28  # 0.2775
    p, lo, hi = wilson_interval(5, 10)
    assert p == 0.5 and lo == pytest.approx(0.2366, abs=1e-4) and hi == pytest.approx(1 - lo)
    assert all(np.isnan(wilson_interval(0, 0)))


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_stress_with_a_partial_report(tmp_path, signum, code):
    out = tmp_path / "stress"
    proc = subprocess.Popen(
        [sys.executable, "-m", "velogym.cli", "stress", "--task", "ride", "--policy",
         "fuzzy-both", "--rides", "100000", "--batch", "64", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
    )  # fmt: skip
    try:
        line = proc.stderr.readline()  # printed when the rides start
        assert "velogym stress: 100000 rides" in line, line
        time.sleep(1.5)
        proc.send_signal(signum)
        start = time.monotonic()
        stdout, stderr = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == code, stderr
    assert time.monotonic() - start < 5
    report = json.loads((out / "report.json").read_text())
    assert report["partial"] is True
    assert report["interrupted_by"] == signal.Signals(signum).name
    assert 0 <= report["rides"] < 100000
    with (out / "rides.csv").open() as f:
        assert sum(1 for _ in f) == 1 + report["rides"]
    assert "PARTIAL" in stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["stress"]  # no temporary folders


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--policy", "fuzzy-both", "--rides", "0"], "--rides = 0"),
        (["--policy", "fuzzy-both", "--rides", "3", "--profile", "gentle"], "gentle"),
        (["--policy", "fuzzy-both", "--rides", "3", "--batch", "0"], "--batch = 0"),
        (["--policy", "bang-bang", "--rides", "3"], "unknown policy 'bang-bang'"),
    ],
)
def test_stress_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, args, needle):
    out = tmp_path / "s"
    assert main(["stress", "--task", "ride", *args, "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("velogym: error: ") and needle in err
    assert list(tmp_path.iterdir()) == []
    assert os.listdir(tmp_path) == []


def test_the_stress_and_suite_benchmarks_report_a_rate():
    from velogym import bench

    assert bench.bench_stress(rides=4, batch=4, runs=1) > 0
    assert bench.bench_suite(runs=1) > 0


@pytest.mark.parametrize(
    ("task", "kind", "mode"),
    [("ride", "fuzzy_both", "box"), ("ride", "pid", "native"), ("shift", "fuzzy_shift", "native"),
     ("cadence", "fuzzy_force", "box")],
)  # fmt: skip
def test_core_rollout_equals_the_baseline_stepping_the_vector_env(task, kind, mode):
    """stress rides the baselines in the core (`_core.Rollout`): the same
    episodes, bit for bit, as the policy stepping a Gymnasium vector env."""
    import gymnasium as gym
    from velogym import _core
    from velogym.baselines import make_policy

    harsh = json.loads(_core.randomization_profile("harsh"))
    kwargs = {"max_force_change": 1.0, "randomization": harsh, "action_mode": mode,
              "max_episode_steps": 1500}  # fmt: skip
    seeds = [11, 12, 13, 14]
    vec = gym.make_vec(f"velogym/{task.capitalize()}-v1", num_envs=len(seeds), **kwargs)
    values, reasons = _core.Rollout(vec.config_json, json.dumps({"kind": kind})).ride(seeds)
    policy = make_policy(kind, vec)
    obs, _ = vec.reset_each(seeds, [None] * len(seeds))
    start, done = np.ones(len(seeds), bool), np.zeros(len(seeds), bool)
    want = np.zeros_like(values)
    while not done.all():
        actions, _ = policy.predict(obs, episode_start=start)
        obs, _, terminated, truncated, infos = vec.step(actions)
        start = terminated | truncated
        for i in np.flatnonzero(start & ~done):
            stats = infos["episode_stats"]
            want[i] = [stats[k][i] for k in _core.EPISODE_STAT_KEYS]
            assert reasons[i] == stats["end_reason"][i]
        done |= start
    np.testing.assert_array_equal(values, want)


def test_v2_stress_reports_failures_on_feasible_time(tmp_path):
    from velogym import stress as st

    result = st.stress("ride", "fuzzy-both", 256, version=2)
    rep = result.report
    assert rep["config"]["env_id"] == "velogym/Ride-v2"
    feasible = rep["failures_feasible"]
    assert set(feasible) == {"fail_cadence", "fail_chatter", "fail_force_saturated", "any"}
    for kind, f in feasible.items():
        assert f["count"] <= rep["failures"][kind]["count"], kind
        assert f["count"] == int(np.sum(result.stats[f["stat"]][: result.rides] > 0))
    # The harsh profile has time nobody could ride: most cadence failures are there.
    assert feasible["fail_cadence"]["hi"] < rep["failures"]["fail_cadence"]["lo"]
    assert 0.05 < rep["percentiles"]["infeasible_fraction"]["mean"] < 0.9
    st.write_outputs(result, tmp_path / "out")
    header = (tmp_path / "out" / "rides.csv").read_text().splitlines()[0].split(",")
    assert "infeasible_fraction" in header and "fail_cadence_feasible" in header
    assert "on feasible time" in st.summary(result)

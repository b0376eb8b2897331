"""velogym evaluate: documented outputs, determinism, policies (baselines,
users' files and modules, SB3 models) and the errors on bad input."""

import csv
import json
import textwrap

import numpy as np
import pytest
import velogym
from velogym import evaluation
from velogym.cli import main
from velogym.policies import PolicyLoadError, PolicyStepError, load_policy

# A short course (about a minute of riding) so that every policy's rollout is quick.
SCENARIO = """
name = "short-hill"
description = "400 m with a 4 % bump, for the tests"
tasks = ["cadence", "shift", "ride"]
seeds = [11, 12, 13]

[options]
rider_mass_kg = 75.0
target_cadence_rpm = 90.0
target_power_w = 150.0
preset = "sports"
front_teeth = 42
initial_speed_mps = 6.0

[options.course]
kind = "profile"
points = [[0, 10.0], [150, 10.0], [250, 14.0], [400, 14.0]]

[options.wind]
mean_mps = 1.0
"""


@pytest.fixture
def scenario(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(SCENARIO)
    return path


def listing(folder):
    return sorted(p.name for p in folder.iterdir())


def test_evaluate_writes_every_documented_output_and_is_bit_identical(tmp_path, scenario, capsys):
    args = ["evaluate", "--task", "ride", "--policy", "pid", "--compare", "fuzzy-force",
            "--scenario", str(scenario), "--reps", "200", "--quiet"]  # fmt: skip
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    text = capsys.readouterr().out
    assert "also ran constant and fuzzy-both" in text
    assert "IQM return" in text and "pid" in text
    assert main([*args, "--out", str(tmp_path / "b")]) == 0
    a, b = tmp_path / "a", tmp_path / "b"
    assert listing(a) == ["cadence_error.png", "episodes.csv", "example_ride.png", "pareto.png",
                          "results.json"]  # fmt: skip
    for name in ("results.json", "episodes.csv"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]

    doc = json.loads((a / "results.json").read_text())
    cfg = doc["config"]
    assert cfg["task"] == "ride" and cfg["env_id"] == "velogym/Ride-v1"
    assert cfg["task_version"] == 1
    assert cfg["scenario_file"] == str(scenario) and cfg["suite"] is None
    assert cfg["scenarios"] == [{"name": "short-hill", "seeds": [11, 12, 13]}]
    assert cfg["velogym_version"] == velogym.__version__
    assert cfg["bootstrap"]["reps"] == 200
    roles = {p["name"]: p["role"] for p in cfg["policies"]}
    assert roles == {"pid": "evaluated", "fuzzy-force": "compared", "constant": "reference",
                     "fuzzy-both": "reference"}  # fmt: skip
    assert all(p["env_kwargs"] == {"max_force_change": 1.0} for p in cfg["policies"])
    pols = doc["policies"]
    for name in roles:
        suite = pols[name]["suite"]
        assert set(suite["metrics"]) == set(velogym.EPISODE_STAT_KEYS)
        for stat in ("mean", "iqm"):
            ci = suite["metrics"]["return"][stat]
            # (a percentile interval need not contain the point)
            assert ci["lo"] <= ci["hi"] and np.isfinite(ci["point"]) and ci["n"] == 3
        assert set(pols[name]["scenarios"]) == {"short-hill"}
    assert pols["constant"]["suite"]["normalized_score"] == pytest.approx(0.0, abs=1e-9)
    assert pols["fuzzy-both"]["suite"]["normalized_score"] == pytest.approx(100.0)
    pairs = {(d["x"], d["y"]) for d in doc["probability_of_improvement"]}
    assert len(pairs) == 4 * 3 and ("pid", "constant") in pairs
    assert all(0 <= d["point"] <= 1 for d in doc["probability_of_improvement"])

    with (a / "episodes.csv").open() as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["policy", "scenario", "seed", *velogym.EPISODE_STAT_KEYS, "end_reason"]
    assert len(rows) == 1 + 4 * 3
    assert {r[0] for r in rows[1:]} == set(roles)
    for path in (a / "cadence_error.png", a / "example_ride.png"):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # A second run into a previous output folder replaces it ...
    (a / "results.json").write_text("old")
    assert main([*args, "--out", str(a)]) == 0
    assert json.loads((a / "results.json").read_text()) == doc
    # ... but a folder holding anything else is refused (it would be deleted).
    (a / "notes.txt").write_text("mine")
    assert main([*args, "--out", str(a)]) == 2
    assert (a / "notes.txt").read_text() == "mine"


def test_the_standard_suite_is_the_default(tmp_path, capsys):
    # The cadence task on standard-v1 with its two reference policies.
    out = tmp_path / "ev"
    assert main(["evaluate", "--task", "cadence", "--policy", "fuzzy-force", "--out", str(out),
                 "--reps", "100", "--quiet"]) == 0  # fmt: skip
    doc = json.loads((out / "results.json").read_text())
    from velogym import suites

    suite = suites.load("standard-v1")
    assert doc["config"]["suite"] == {"name": suite.name, "version": suite.version}
    names = [s.name for s in suite.for_task("cadence")]
    assert [s["name"] for s in doc["config"]["scenarios"]] == names
    assert [p["name"] for p in doc["config"]["policies"]] == ["fuzzy-force", "constant"]
    assert set(doc["policies"]["fuzzy-force"]["scenarios"]) == set(names)
    assert "also ran constant" in capsys.readouterr().out


USER_POLICIES = '''
import numpy as np

class Batched:
    """A batched P controller on the force (Cadence task, Box(1))."""
    env_kwargs = {"max_force_change": 1.0}

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        error = obs[:, 4] - obs[:, 0]
        return np.clip(0.01 * error, -1, 1).astype(np.float32)[:, None], state

def single_factory():
    class Single:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            assert obs.ndim == 1
            return np.clip(np.array([0.01 * (obs[4] - obs[0])], np.float32), -1, 1), None
    return Single()

single_factory.env_kwargs = {"max_force_change": 1.0}

class FromEnv:
    def __init__(self, vec_env):
        self.n = vec_env.num_envs
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((self.n, 1), np.float32), None

class Nan:
    def __init__(self):
        self.calls = 0
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.calls += 1
        value = np.nan if self.calls == 3 else 0.0
        return np.full((len(obs), 1), value, np.float32), None

class WrongShape:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(obs), 3), np.float32), None

class Raises:
    def __init__(self):
        self.calls = 0
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.calls += 1
        if self.calls >= 5:
            raise RuntimeError("the controller broke")
        return np.zeros((len(obs), 1), np.float32), None

not_a_policy = 42
'''


@pytest.fixture
def user_file(tmp_path):
    path = tmp_path / "my_policies.py"
    path.write_text(textwrap.dedent(USER_POLICIES))
    return path


def test_user_policies_from_a_file_and_a_module(tmp_path, scenario, user_file, monkeypatch):
    specs = [f"{user_file}:Batched", f"{user_file}:single_factory", f"{user_file}:FromEnv"]
    ev = evaluation.evaluate("cadence", specs, scenario_file=str(scenario), reps=50)
    assert [r.policy.name for r in ev.runs] == [*specs, "constant", "fuzzy-force"]
    assert ev.runs[0].policy.env_kwargs == {"max_force_change": 1.0}
    stats = {r.policy.name: r.stats for r in ev.runs}
    # The batched and the one-at-a-time P controllers are the same controller.
    np.testing.assert_array_equal(stats[specs[0]]["return"], stats[specs[1]]["return"])
    assert np.all(np.isfinite(stats[specs[0]]["return"]))
    monkeypatch.syspath_prepend(str(tmp_path))
    source = load_policy("my_policies:Batched", "cadence")
    assert source.kind == "user" and source.env_kwargs == {"max_force_change": 1.0}


@pytest.mark.parametrize(
    ("attr", "needle"),
    [
        ("Nan", r"Nan' at step 3\b.*NaN"),
        ("WrongShape", r"WrongShape' at step 1\b.*shape \(3, 3\)"),
        ("Raises", r"Raises' at step 5\b.*RuntimeError: the controller broke"),
    ],
)
def test_misbehaving_user_policies_are_refused_with_the_step(scenario, user_file, attr, needle):
    with pytest.raises(PolicyStepError, match=needle):
        evaluation.evaluate("cadence", [f"{user_file}:{attr}"], scenario_file=str(scenario),
                            reps=10)  # fmt: skip


def run(capsys, *args):
    code = main(list(args))
    return code, capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--policy", "fuzzy-fast"], "unknown policy 'fuzzy-fast': expected one of fuzzy-force"),
        (["--policy", "pid", "--suite", "nope-v9"], "nope-v9"),
        (["--policy", "missing/model.zip"], "model file missing/model.zip does not exist"),
        (["--policy", "pid", "--reps", "0"], "--reps = 0"),
        (["--policy", "pid", "--compare", "pid"], "'pid' is given twice"),
        (["--policy", "fuzzy-shift"], "fuzzy_shift"),  # not a Cadence policy
        (["--policy", "nowhere.py:thing"], "nowhere.py does not exist"),
        (["--policy", "velogym:no_such_attr"], "no attribute 'no_such_attr'"),
        (["--policy", "no_such_module_xyz:policy"], "No module named 'no_such_module_xyz'"),
    ],
)
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, args, needle):
    out = tmp_path / "out" / "ev"
    code, err = run(capsys, "evaluate", "--task", "cadence", *args, "--out", str(out), "--quiet")
    assert code == 2
    assert err.startswith("velogym: error: ") and err.count("\n") == 1
    assert needle in err
    assert list(tmp_path.iterdir()) == []


def test_bad_scenarios_and_user_objects_exit_2(tmp_path, capsys, scenario, user_file):
    out = tmp_path / "ev"
    bad = tmp_path / "bad.toml"
    bad.write_text(SCENARIO.replace('tasks = ["cadence", "shift", "ride"]', 'tasks = ["shift"]'))
    code, err = run(capsys, "evaluate", "--task", "cadence", "--policy", "pid",
                    "--scenario", str(bad), "--out", str(out))  # fmt: skip
    assert code == 2 and "not for 'cadence'" in err
    bad.write_text(SCENARIO.replace("rider_mass_kg = 75.0", "rider_mass_kg = -3.0"))
    code, err = run(capsys, "evaluate", "--task", "cadence", "--policy", "pid",
                    "--scenario", str(bad), "--out", str(out))  # fmt: skip
    assert code == 2 and "rider_mass_kg" in err
    code, err = run(capsys, "evaluate", "--task", "cadence", "--policy", "pid",
                    "--scenario", str(tmp_path / "none.toml"), "--out", str(out))  # fmt: skip
    assert code == 2 and "none.toml" in err
    code, err = run(capsys, "evaluate", "--task", "cadence", "--policy",
                    f"{user_file}:not_a_policy", "--scenario", str(scenario), "--out", str(out))  # fmt: skip
    assert code == 2 and "not_a_policy" in err and "predict" in err
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", "--task", "unicycle", "--policy", "pid"])
    assert exc.value.code == 2
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", "--task", "ride", "--policy", "pid", "--suite", "standard-v1",
              "--scenario", str(scenario)])  # fmt: skip
    assert exc.value.code == 2
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml", "my_policies.py",
                                                          "short.toml"]  # fmt: skip


# ---------------------------------------------------------------------------
# Stable-Baselines3 models


def _train(path, **env_kwargs):
    sb3 = pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.vec_env import VecNormalize
    from velogym.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env("velogym/Cadence-v1", num_envs=4, **env_kwargs)
    venv = VecNormalize(venv, norm_reward=False)
    model = sb3.PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, device="cpu",
                    seed=0, policy_kwargs={"net_arch": [16]})  # fmt: skip
    model.learn(128)
    path.mkdir()
    model.save(path / "model.zip")
    venv.save(path / "vecnormalize.pkl")
    return path / "model.zip"


def test_saved_sb3_models_evaluate_and_wrong_shapes_are_refused(tmp_path, scenario, capsys):
    pytest.importorskip("stable_baselines3")
    plain = _train(tmp_path / "plain")
    ev = evaluation.evaluate("cadence", [str(plain)], scenario_file=str(scenario), reps=20)
    run0 = ev.runs[0]
    assert run0.policy.kind == "sb3" and run0.policy.details["vecnormalize"] is True
    assert run0.policy.env_kwargs == {"action_mode": "box"}
    assert run0.policy.details["algorithm"] == "PPO"
    assert np.all(np.isfinite(run0.stats["return"]))

    ahead = _train(tmp_path / "ahead", lookahead_m=[50, 100])
    (ahead.parent / "vecnormalize.pkl").unlink()  # the observation check comes first
    with pytest.raises(PolicyLoadError, match=r"\(11,\).*\(9,\)"):
        evaluation.evaluate("cadence", [str(ahead)], scenario_file=str(scenario), reps=20)
    (ahead.parent / "velogym.json").write_text(json.dumps(
        {"task": "cadence", "env_kwargs": {"lookahead_m": [50, 100]}}))  # fmt: skip
    ev = evaluation.evaluate("cadence", [str(ahead)], scenario_file=str(scenario), reps=20)
    assert ev.runs[0].policy.env_kwargs == {"lookahead_m": [50, 100], "action_mode": "box"}
    with pytest.raises(PolicyLoadError, match=r"trained on task 'cadence'.*not on 'ride'"):
        load_policy(str(ahead), "ride")
    # A Cadence model (Box(1)) is not a Ride model (Box(2)).
    with pytest.raises(PolicyLoadError, match=r"Box\(shape=\(1,\)\).*Box\(shape=\(2,\)\)"):
        evaluation.evaluate("ride", [str(plain)], scenario_file=str(scenario), reps=20)

    corrupt = tmp_path / "corrupt.zip"
    corrupt.write_bytes(b"PK\x03\x04 not really a zip file")
    out = tmp_path / "ev"
    code, err = run(capsys, "evaluate", "--task", "cadence", "--policy", str(corrupt),
                    "--scenario", str(scenario), "--out", str(out))  # fmt: skip
    assert code == 2 and "corrupt.zip is not a readable Stable-Baselines3 model" in err
    assert not out.exists()


def test_a_discrete_action_out_of_range_names_the_policy(tmp_path, scenario):
    path = tmp_path / "shifty.py"
    path.write_text(
        "import numpy as np\n"
        "class Shifty:\n"
        "    def predict(self, obs, state=None, episode_start=None, deterministic=True):\n"
        "        return np.full(len(obs), 7, np.int64), None\n"
    )
    with pytest.raises(PolicyStepError, match=r"Shifty' at step 1: the env refused"):
        evaluation.evaluate("shift", [f"{path}:Shifty"], scenario_file=str(scenario), reps=10)


def test_v2_evaluation_reports_v2_metrics_and_the_iqm_over_scenarios(tmp_path):
    from velogym import evaluation, metrics

    ev = evaluation.evaluate("ride", ["pid", "fuzzy-both"], version=2, reps=50)
    assert ev.config["env_id"] == "velogym/Ride-v2" and ev.config["task_version"] == 2
    for name, p in ev.results["policies"].items():
        scores = [s["normalized_score"] for s in p["scenarios"].values()]
        assert p["suite"]["normalized_score_iqm"] == pytest.approx(metrics.iqm(np.array(scores)))
        assert p["suite"]["normalized_score"] == pytest.approx(np.mean(scores)), name
    table = evaluation.summary_table(ev)
    for column in ("|err| feas.", "shifts/km", "reversals", "chatter/h", "force var/s"):
        assert column in table
    points = evaluation.pareto_points(ev)
    run = {r.policy.name: r for r in ev.runs}["fuzzy-both"]
    assert points["fuzzy-both"][0] == pytest.approx(np.mean(run.stats["shifts_per_km"]))
    assert points["pid"][0] == 0.0  # a fixed gear never shifts
    evaluation.write_outputs(ev, tmp_path / "out")
    assert (tmp_path / "out" / "pareto.png").stat().st_size > 10_000
    with pytest.raises(evaluation.EvaluationError, match="task version"):
        evaluation.evaluate("ride", ["pid"], version=4)


def test_paired_differences_are_the_evaluated_policy_minus_each_other_episode_by_episode():
    ev = evaluation.evaluate("ride", ["pid-both", "fuzzy-both"], reps=200, version=2)
    pairs = {p["y"]: p for p in ev.results["paired_differences"]}
    assert set(pairs) == {"fuzzy-both", "constant"} and all(
        p["x"] == "pid-both" for p in pairs.values()
    )
    mine = ev.results["policies"]["pid-both"]["suite"]["metrics"]
    for name, pair in pairs.items():
        theirs = ev.results["policies"][name]["suite"]["metrics"]
        for key, block in pair["mean_difference"].items():
            want = mine[key]["mean"]["point"] - theirs[key]["mean"]["point"]
            assert block["point"] == pytest.approx(want, abs=1e-9), (name, key)
            assert block["lo"] <= block["point"] <= block["hi"], (name, key)
    # Paired: the difference's interval is narrower than the two means' intervals together.
    err = pairs["fuzzy-both"]["mean_difference"]["mean_abs_cadence_error_rpm"]
    a = mine["mean_abs_cadence_error_rpm"]["mean"]
    b = ev.results["policies"]["fuzzy-both"]["suite"]["metrics"]["mean_abs_cadence_error_rpm"][
        "mean"
    ]
    assert err["hi"] - err["lo"] < (a["hi"] - a["lo"]) + (b["hi"] - b["lo"])

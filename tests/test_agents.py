"""The shipped agents: they load and act without PyTorch, act exactly as the
trained SB3 model did on recorded observations, and evaluate by name."""

import json
import subprocess
import sys

import numpy as np
from velogym import agents
from velogym.cli import main


def test_every_agent_acts_as_its_sb3_model_did_without_torch():
    code = """
import sys, json
sys.modules["torch"] = None
sys.modules["stable_baselines3"] = None
import numpy as np
from velogym import agents
from velogym.mlp_policy import MlpPolicy
out = {}
for name in agents.AGENTS:
    path = agents.path(name)
    recorded = np.load(str(path).replace(".npz", "-recorded.npz"))
    actions, _ = MlpPolicy.load(path).predict(recorded["observations"])
    want = recorded["sb3_actions"]
    out[name] = [int(np.asarray(actions).size), bool(np.array_equal(
        np.asarray(actions).reshape(want.shape), want))]
print(json.dumps(out))
"""
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True)  # fmt: skip
    checks = json.loads(result.stdout)
    assert set(checks) == set(agents.AGENTS)
    for name, (n, same) in checks.items():
        assert n >= 100 and same, name


def test_every_agent_scores_on_validation_what_its_training_log_says():
    """The shipped deterministic policy, run on the validation split, gives the
    numbers of its checkpoint's row in the training log (the log was written
    by the same numpy actor, so to the last digit)."""
    import csv

    from velogym import training
    from velogym.mlp_policy import MlpPolicy

    for name, (task, _) in agents.AGENTS.items():
        with agents.log_path(name).open(newline="") as f:
            rows = {int(r["steps"]): r for r in csv.DictReader(f)}
        logged = rows[agents.SELECTED_AT[name]]
        policy = MlpPolicy.load(agents.path(name))
        validation = training.Validation.build(task, policy.env_kwargs, policy.task_version)
        validation.run_references()
        got = validation.evaluate(lambda obs, policy=policy: policy.predict(obs)[0])
        for key, value in got.items():
            assert float(logged[key]) == value, (name, key, logged[key], value)


def test_agents_evaluate_by_name(tmp_path):
    for name, (task, _) in agents.AGENTS.items():
        out = tmp_path / name
        assert main(["evaluate", "--task", task, "--policy", name, "--out", str(out),
                     "--reps", "50", "--quiet"]) == 0  # fmt: skip
        doc = json.loads((out / "results.json").read_text())
        assert name in doc["policies"]
        stats = doc["policies"][name]["suite"]["metrics"]
        assert np.isfinite(stats["return"]["mean"]["point"])


def test_a_shipped_agent_refuses_another_task(tmp_path):
    assert main(["evaluate", "--task", "ride", "--policy", "agent-shift",
                 "--out", str(tmp_path / "x"), "--quiet"]) == 2  # fmt: skip
    assert not (tmp_path / "x").exists()

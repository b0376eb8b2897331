"""``velogym train --task-version``: the training envs, validation, the exported
policy, ``velogym.json`` and the final evaluation all ride the version asked
for; ``velogym evaluate`` and ``stress`` find a trained policy's version, and
refuse another one; ``--resume`` keeps the checkpoint's."""

import json

import numpy as np
import pytest
from velogym import evaluation
from velogym.cli import main
from velogym.policies.mlp import MlpPolicy

FAST = ["--envs", "4", "--set", "n_steps=32", "--set", "n_epochs=1", "--quiet",
        "--env-kwargs", '{"max_episode_steps": 150}']  # fmt: skip


def train_shift(out, *extra):
    return main(["train", "--task", "shift", "--algo", "ppo", "--steps", "256",
                 "--eval-every", "128", "--out", str(out), *FAST, *extra])  # fmt: skip


@pytest.fixture(scope="module")
def shift_v2_run(tmp_path_factory):
    pytest.importorskip("stable_baselines3")
    out = tmp_path_factory.mktemp("train-v2") / "run"
    assert train_shift(out, "--task-version", "2") == 0
    return out


def test_a_v2_run_records_its_version_everywhere(shift_v2_run):
    out = shift_v2_run
    meta = json.loads((out / "velogym.json").read_text())
    assert meta["task_version"] == 2
    for ckpt in (out / "checkpoints").iterdir():
        assert json.loads((ckpt / "checkpoint.json").read_text())["task_version"] == 2
        assert MlpPolicy.load(ckpt / "policy.npz").task_version == 2
    policy = MlpPolicy.load(out / "policy.npz")
    assert policy.task_version == 2
    # v2 observes the shift history: two more columns than v1's Shift.
    v1 = evaluation.make_vec_env("shift", 1, dict(policy.env_kwargs), version=1)
    v2 = evaluation.make_vec_env("shift", 1, dict(policy.env_kwargs), version=2)
    assert policy.observation_shape == v2.single_observation_space.shape
    assert policy.observation_shape != v1.single_observation_space.shape
    v1.close()
    v2.close()
    results = json.loads((out / "evaluate" / "results.json").read_text())
    assert results["config"]["task_version"] == 2
    assert results["config"]["env_id"] == "velogym/Shift-v2"


def test_evaluate_and_stress_ride_a_trained_policy_on_its_version(shift_v2_run, tmp_path, capsys):
    policy = str(shift_v2_run / "policy.npz")
    ev = evaluation.evaluate("shift", [policy, "fuzzy-shift"], reps=50)
    assert ev.version == 2 and ev.config["env_id"] == "velogym/Shift-v2"
    # The same episodes as the train's own final evaluation (of model.zip, whose actor
    # policy.npz is) on the suite's test seeds.
    trained = json.loads((shift_v2_run / "evaluate" / "results.json").read_text())
    mine = ev.results["policies"][policy]["suite"]["metrics"]["return"]["mean"]["point"]
    theirs = [p for name, p in trained["policies"].items() if name.endswith("model.zip")]
    assert np.isclose(mine, theirs[0]["suite"]["metrics"]["return"]["mean"]["point"], rtol=1e-9)
    assert main(["evaluate", "--task", "shift", "--policy", policy, "--task-version", "1",
                 "--out", str(tmp_path / "ev"), "--quiet"]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert "--task-version 1" in err and "v2" in err and "--task-version 2" in err
    assert not (tmp_path / "ev").exists()
    assert main(["stress", "--task", "shift", "--policy", policy, "--rides", "4",
                 "--out", str(tmp_path / "st"), "--quiet"]) == 0  # fmt: skip
    report = json.loads((tmp_path / "st" / "report.json").read_text())
    assert report["config"]["env_id"] == "velogym/Shift-v2"


def test_policies_of_two_versions_are_not_compared(shift_v2_run):
    v1_agent = "agent-shift"  # shipped, trained on v1
    with pytest.raises(evaluation.EvaluationError, match="different task versions"):
        evaluation.prepare("shift", [str(shift_v2_run / "policy.npz"), v1_agent])
    # Baselines ride any version: the trained policy decides.
    ev, _ = evaluation.prepare("shift", [str(shift_v2_run / "policy.npz"), "fuzzy-shift"])
    assert ev.version == 2
    ev, _ = evaluation.prepare("shift", ["fuzzy-shift"])
    assert ev.version == evaluation.DEFAULT_VERSION


def test_resume_keeps_the_checkpoints_version_and_refuses_another(shift_v2_run, tmp_path, capsys):
    import shutil

    out = tmp_path / "run"
    shutil.copytree(shift_v2_run, out)
    assert train_shift(out, "--resume", "--task-version", "1") == 2
    assert "--task-version 1 (the checkpoint: 2)" in capsys.readouterr().err
    assert main(["train", "--task", "shift", "--algo", "ppo", "--steps", "512", "--eval-every",
                 "128", "--out", str(out), "--resume", "--quiet"]) == 0  # fmt: skip
    assert json.loads((out / "velogym.json").read_text())["task_version"] == 2
    assert json.loads((out / "velogym.json").read_text())["steps"] >= 512


def test_a_bad_task_version_exits_2_and_writes_nothing(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["train", "--task", "ride", "--algo", "ppo", "--task-version", "7",
              "--out", str(tmp_path / "x")])  # fmt: skip
    assert exc.value.code == 2
    assert "--task-version" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_the_rllib_helpers_name_every_version():
    from velogym.train import rllib

    assert rllib.task_id("ride", 2) == "velogym:velogym/Ride-v2"
    assert rllib.resolve_task("velogym/Ride-v2") == "ride"
    assert rllib.resolve_task("velogym:velogym/Shift-v1") == "shift"
    with pytest.raises(rllib.RLlibError, match="not one of"):
        rllib.resolve_task("velogym/Ride-v9")

"""``velogym train --warm-start``: the new PPO model fitted to a baseline's rides
before its first update (velogym.train.warm_start), and its refusals."""

import json

import numpy as np
import pytest
from velogym.cli import main
from velogym.train import warm_start


def test_discounted_returns_restart_at_each_episode_end():
    rewards = np.array([[1.0, 2.0], [1.0, 0.0], [1.0, 4.0]])
    dones = np.array([[False, True], [False, False], [False, False]])
    got = warm_start.discounted_returns(rewards, dones, 0.5)
    # env 0: 1 + .5 (1 + .5); env 1: its first episode ends at step 0, then 0 + .5 * 4.
    assert np.allclose(got[:, 0], [1.75, 1.5, 1.0])
    assert np.allclose(got[:, 1], [2.0, 2.0, 4.0])


def test_the_fit_makes_the_teachers_actions_likelier():
    pytest.importorskip("stable_baselines3")
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize
    from velogym.train.sb3 import make_sb3_vec_env

    base = make_sb3_vec_env("velogym/Ride-v2", num_envs=32, action_mode="multi_discrete")
    venv = VecNormalize(VecMonitor(base), gamma=0.995)
    model = PPO(
        "MlpPolicy", venv, n_steps=32, batch_size=1024, learning_rate=1e-3, seed=0, device="cpu"
    )
    venv.seed(3)
    data = warm_start.collect(venv, base, "pid-both", 32 * 256)
    assert data.obs.shape[:2] == data.rewards.shape == (256, 32)

    def likelihood() -> float:
        obs = venv.normalize_obs(data.obs.reshape(-1, data.obs.shape[-1])).astype(np.float32)
        with torch.no_grad():
            _, log_prob, _ = model.policy.evaluate_actions(
                torch.as_tensor(obs), torch.as_tensor(data.actions.reshape(-1, 2))
            )
        return float(log_prob.mean())

    before = likelihood()
    warm_start.fit(model, venv, data, epochs=20, seed=0)
    after = likelihood()
    # A uniform start gives log(1/21) + log(1/5) = -4.65; the fit must get far closer to 0.
    assert before < -4.0 and after > before + 1.5, (before, after)


def test_a_warm_started_run_records_its_teacher_and_starts_from_the_fit(tmp_path):
    pytest.importorskip("stable_baselines3")
    common = ["train", "--task", "ride", "--algo", "ppo", "--task-version", "2", "--steps", "512",
              "--eval-every", "512", "--envs", "16", "--set", "n_steps=32", "--quiet"]  # fmt: skip
    assert main([*common, "--out", str(tmp_path / "uniform")]) == 0
    assert main([*common, "--out", str(tmp_path / "warm"), "--warm-start", "pid-both",
                 "--warm-start-steps", "16384"]) == 0  # fmt: skip
    meta = json.loads((tmp_path / "warm" / "velogym.json").read_text())
    assert meta["warm_start"] == {"teacher": "pid-both", "steps": 16384,
                                  "epochs": warm_start.DEFAULT_EPOCHS}  # fmt: skip
    first = {}
    for name in ("uniform", "warm"):
        with (tmp_path / name / "log.csv").open() as f:
            first[name] = float(f.readlines()[1].split(",")[2])  # step 0's validation score
    # The first validation is of the fitted policy, not of the uniform start (how much the
    # fit brings it closer to the teacher: test_the_fit_makes_the_teachers_actions_likelier).
    assert first["warm"] != first["uniform"], first


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--warm-start", "robot"], "is not one of"),
        (["--warm-start", "constant"], "is not one of"),
        (["--warm-start-steps", "100"], "give the teacher"),
        (["--warm-start", "pid-both", "--warm-start-steps", "0"], "[1, 1e8]"),
        (["--warm-start", "pid-both", "--algo", "sac"], "--algo ppo --backend sb3"),
    ],
)
def test_bad_warm_starts_exit_2_and_write_nothing(tmp_path, capsys, extra, message):
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "run"
    code = main(["train", "--task", "ride", "--algo", "ppo", "--steps", "512", "--out", str(out),
                 "--quiet", *extra])  # fmt: skip
    assert code == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_a_teacher_that_does_not_ride_the_task_is_refused(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    out = tmp_path / "run"
    code = main(["train", "--task", "shift", "--algo", "ppo", "--steps", "512", "--out", str(out),
                 "--quiet", "--warm-start", "pid"])  # fmt: skip
    assert code == 2
    assert "--warm-start pid" in capsys.readouterr().err
    assert not out.exists()

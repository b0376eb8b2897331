"""velogym train --backend sbx: SBX (JAX) PPO and SAC through the same VecEnv
adapter; every checkpoint's exported policy.npz takes exactly the SBX model's
actions; the folder evaluates without JAX's model (policy.npz)."""

import json
import pickle
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("sbx")

from velogym import train
from velogym.mlp_policy import MlpPolicy


def tiny(tmp_path: Path, task: str, algo: str) -> train.TrainConfig:
    overrides = {"n_steps": 32, "n_epochs": 1} if algo == "ppo" else {"learning_starts": 64}
    return train.TrainConfig(task=task, algo=algo, out=tmp_path / f"{task}-{algo}", steps=512,
                             envs=4, eval_every=256, quiet=True, overrides=overrides,
                             env_kwargs={"max_episode_steps": 150}, backend="sbx",
                             final_evaluation=False)  # fmt: skip


@pytest.mark.parametrize(("task", "algo"), [("ride", "ppo"), ("cadence", "sac")])
def test_every_sbx_checkpoint_exports_the_model_actions(tmp_path, task, algo):
    from sbx import PPO, SAC

    cfg = tiny(tmp_path, task, algo)
    result = train.train(cfg, say=lambda _t: None)
    assert result.stopped_by is None and result.steps >= 512
    meta = json.loads((cfg.out / "velogym.json").read_text())
    assert meta["backend"] == "sbx" and set(meta["versions"]) == {"velogym", "sbx", "jax"}
    cls = PPO if algo == "ppo" else SAC
    rng = np.random.default_rng(1)
    checkpoints = sorted((cfg.out / "checkpoints").iterdir())
    assert len(checkpoints) == 3
    for ckpt in checkpoints:
        model = cls.load(ckpt / "model.zip", device="cpu")
        with (ckpt / "vecnormalize.pkl").open("rb") as f:
            venv = pickle.load(f)
        policy = MlpPolicy.load(ckpt / "policy.npz")
        assert policy.algorithm == algo.upper()
        low, high = model.observation_space.low, model.observation_space.high
        obs = rng.uniform(np.maximum(low, -50), np.minimum(high, 50), (256, low.size))
        obs = obs.astype(np.float32)
        expected, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
        got = policy.predict(obs)[0]
        if algo == "ppo" and task != "cadence":
            assert np.array_equal(got, expected), ckpt.name
        else:  # float32 JAX against float64 numpy: equal to rounding
            np.testing.assert_allclose(got, expected, atol=2e-5, err_msg=ckpt.name)


def test_an_sbx_run_resumes_and_its_model_zip_points_to_its_policy(tmp_path, capsys):
    import dataclasses

    from velogym.cli import main

    cfg = tiny(tmp_path, "cadence", "ppo")
    assert train.train(cfg, say=lambda _t: None).stopped_by is None
    log = (cfg.out / "log.csv").read_bytes()
    result = train.train(dataclasses.replace(cfg, steps=768, resume=True), say=lambda _t: None)
    assert result.steps == 768
    assert (cfg.out / "log.csv").read_bytes().startswith(log)
    assert json.loads((cfg.out / "velogym.json").read_text())["steps"] == 768
    assert MlpPolicy.load(cfg.out / "policy.npz").header["num_timesteps"] == 768
    assert main(["evaluate", "--task", "cadence", "--policy", str(cfg.out / "model.zip"),
                 "--out", str(tmp_path / "ev"), "--quiet"]) == 2  # fmt: skip
    err = capsys.readouterr().err
    assert "SBX (JAX) model" in err and str(cfg.out / "policy.npz") in err
    assert not (tmp_path / "ev").exists()


def test_an_sbx_run_switches_to_the_tasks_reward_at_reward_until(tmp_path):
    """``--reward-until`` works for SBX as for SB3: the note once, at the first rollout from
    the step on, and the step recorded."""
    import dataclasses

    cfg = dataclasses.replace(tiny(tmp_path, "shift", "ppo"), task_version=3, quiet=False,
                              reward={"shift_cost": 0.0}, reward_until=256)  # fmt: skip
    notes: list[str] = []
    assert train.train(cfg, say=notes.append).stopped_by is None
    assert [n for n in notes if "--reward-until" in n] == [
        "step 256: training on the task's own reward from here on (--reward-until 256)"
    ]
    assert json.loads((cfg.out / "velogym.json").read_text())["train_reward_until"] == 256

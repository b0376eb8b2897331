"""Stable-Baselines3 on the native batch (skipped when SB3 is not installed)."""

import gymnasium as gym
import numpy as np
import pytest
import velogym

sb3 = pytest.importorskip("stable_baselines3")
from stable_baselines3.common.vec_env import VecMonitor  # noqa: E402
from velogym.sb3 import make_sb3_vec_env  # noqa: E402


def test_vec_env_follows_sb3_conventions():
    venv = make_sb3_vec_env("velogym/Ride-v1", num_envs=4, action_mode="box", max_episode_steps=20)
    venv.seed(7)
    obs = venv.reset()
    assert obs.shape == (4, 9)
    single = velogym.RideEnv(action_mode="box", max_episode_steps=20)
    np.testing.assert_array_equal(obs[2], single.reset(seed=9)[0])
    saw_end = False
    for _ in range(25):
        obs, rewards, dones, infos = venv.step(np.zeros((4, 2), np.float32))
        assert obs.shape == (4, 9) and rewards.shape == (4,) and len(infos) == 4
        for done, info in zip(dones, infos, strict=False):
            if done:
                saw_end = True
                assert info["terminal_observation"].shape == (9,)
                assert info["TimeLimit.truncated"]
    assert saw_end


def test_dict_actions_are_refused():
    with pytest.raises(ValueError, match="box"):
        make_sb3_vec_env("velogym/Ride-v1", num_envs=2)


@pytest.mark.parametrize("env_id", ["velogym/Cadence-v1", "velogym/Shift-v1", "velogym/Ride-v1"])
def test_ppo_trains_on_the_native_batch(env_id):
    mode = "multi_discrete" if "Shift" in env_id else "box"
    venv = VecMonitor(make_sb3_vec_env(env_id, num_envs=8, action_mode=mode))
    model = sb3.PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=512)
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert gym.spaces.utils.flatdim(venv.action_space) >= 1
    assert np.isfinite(action.astype(float)).all()

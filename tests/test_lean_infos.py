"""``infos="lean"`` (#19): the same episodes as ``infos="full"``, bit for bit,
with infos only where an episode ended, exactly as the full ones there."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import velogym
from gymnasium.vector import AutoresetMode
from velogym import _core

#: The keys a lean step's infos may hold (with their ``_`` masks in a vector env).
EPISODE_END_KEYS = {"episode_stats", "final_obs", "final_info", "action_mask"}

#: A course of 20 m, so that episodes also end at the course's end.
SHORT = {"course": {"kind": "profile", "points": [[0.0, 0.0], [20.0, 0.02]]}}


def _bits(value):
    """A comparable form of an info value, NaN-safe and bit-exact for floats."""
    if isinstance(value, dict):
        return {k: _bits(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        if value.dtype == object:
            return [_bits(v) for v in value]
        return (value.dtype.str, value.shape, value.tobytes())
    if isinstance(value, float):
        return np.float64(value).tobytes()
    return value


def _end_entries(infos: dict) -> dict:
    return {k: v for k, v in infos.items() if k.lstrip("_") in EPISODE_END_KEYS}


CASES = [
    ("velogym/Ride-v1", {"action_mode": "box"}),
    ("velogym/Ride-v2", {"action_mode": "box"}),
    ("velogym/Shift-v2", {"min_shift_interval_s": 0.5}),
    ("velogym/Cadence-v2", {}),
]


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize(("env_id", "kwargs"), CASES)
def test_lean_vector_env_steps_as_the_full_one(env_id, kwargs, mode):
    envs = {
        infos: gym.make_vec(
            env_id, num_envs=6, autoreset_mode=mode, infos=infos, max_episode_steps=45, **kwargs
        )
        for infos in ("full", "lean")
    }
    for name, env in envs.items():
        obs, info = env.reset(seed=3, options=SHORT)
        if name == "full":
            want_obs, want_info = obs, info
        else:
            assert obs.tobytes() == want_obs.tobytes()
            assert _bits(info) == _bits(want_info), "reset infos are full in both modes"
    space = envs["full"].action_space
    space.seed(7)
    ends = 0
    for _ in range(150):
        actions = space.sample()
        full = envs["full"].step(actions)
        lean = envs["lean"].step(actions)
        for a, b in zip(full[:4], lean[:4], strict=True):
            assert a.dtype == b.dtype and a.tobytes() == b.tobytes()
        full_infos, lean_infos = full[4], lean[4]
        assert {k.lstrip("_") for k in lean_infos} <= EPISODE_END_KEYS
        assert _bits(lean_infos) == _bits(_end_entries(full_infos))
        # The columns a lean step did not build, asked for.
        columns = {k: v for k, v in full_infos.items() if k.lstrip("_") not in EPISODE_END_KEYS}
        assert _bits(envs["lean"].unwrapped.infos()) == _bits(columns)
        ends += int((full[2] | full[3]).sum())
    assert ends > 6
    stats = [env.unwrapped.episode_stats() for env in envs.values()]
    assert _bits(stats[0]) == _bits(stats[1])


@pytest.mark.parametrize(("env_id", "kwargs"), CASES)
def test_lean_single_env_steps_as_the_full_one(env_id, kwargs):
    envs = {
        infos: gym.make(env_id, infos=infos, episode={"max_episode_steps": 45}, **kwargs)
        for infos in ("full", "lean")
    }
    results = [env.reset(seed=5, options=SHORT) for env in envs.values()]
    assert _bits(results[0][1]) == _bits(results[1][1])
    envs["full"].action_space.seed(11)
    ends = 0
    for _ in range(150):
        action = envs["full"].action_space.sample()
        full = envs["full"].step(action)
        lean = envs["lean"].step(action)
        assert full[0].tobytes() == lean[0].tobytes()
        assert np.float64(full[1]).tobytes() == np.float64(lean[1]).tobytes()
        assert full[2:4] == lean[2:4]
        if full[2] or full[3]:
            ends += 1
            assert "episode_stats" in lean[4]
            assert _bits(lean[4]) == _bits(full[4]), "the episode's end: the full info"
            for env in envs.values():
                env.reset(options=SHORT)
        else:
            assert set(lean[4]) <= {"action_mask"}
            assert _bits(lean[4]) == _bits(_end_entries(full[4]))
            want = {k: v for k, v in full[4].items() if k != "action_mask"}
            assert _bits(envs["lean"].unwrapped.info()) == _bits(want)
    assert ends >= 2


def test_lean_env_renders_its_status():
    env = gym.make("velogym/Ride-v2", infos="lean", render_mode="ansi")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    assert "cadence=" in env.render()


@pytest.mark.parametrize("value", ["none", "", None, 1, "LEAN"])
def test_other_info_modes_are_refused(value):
    with pytest.raises(_core.EnvError, match=r"infos = .* is not one of 'full', 'lean'"):
        velogym.RideEnv(infos=value)
    with pytest.raises(_core.EnvError, match=r"infos = .* is not one of 'full', 'lean'"):
        velogym.VectorEnv(2, infos=value)

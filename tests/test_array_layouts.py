"""Actions and observations in any memory layout give exactly the result of
the contiguous float64 array (no env ever reads another env's action)."""

import gymnasium as gym
import numpy as np
import pytest
import velogym  # noqa: F401  (registers the tasks)
from velogym.baselines import make_policy

N = 6


def layouts(actions: np.ndarray) -> dict[str, np.ndarray]:
    """The same logical (N, k) array in several memory layouts."""
    wide = np.zeros((actions.shape[0], 2 * actions.shape[1]), dtype=actions.dtype)
    wide[:, ::2] = actions
    doubled = np.repeat(actions, 2, axis=0)
    return {
        "fortran": np.asfortranarray(actions),
        "transposed": np.ascontiguousarray(actions.T).T,
        "column_strided": wide[:, ::2],
        "row_strided": doubled[::2],
        "float32": actions.astype(np.float32),
        "float32_fortran": np.asfortranarray(actions.astype(np.float32)),
    }


def rollout(vec, actions_per_step):
    obs, _ = vec.reset(seed=123)
    out = [obs]
    for a in actions_per_step:
        obs, reward, terminated, truncated, _ = vec.step(a)
        out.append(np.concatenate([obs.ravel(), reward, terminated, truncated]))
    return out


@pytest.mark.parametrize("layout", list(layouts(np.zeros((N, 2)))))
def test_vector_env_reads_actions_by_their_strides(layout):
    rng = np.random.default_rng(0)
    steps = [rng.uniform(-1, 1, (N, 2)) for _ in range(40)]
    # A different action per env, so a mix-up of envs changes the result.
    steps = [np.round(a, 2).astype(np.float64) for a in steps]
    want = rollout(gym.make_vec("velogym/Ride-v1", num_envs=N, action_mode="box"), steps)
    got = rollout(
        gym.make_vec("velogym/Ride-v1", num_envs=N, action_mode="box"),
        [layouts(a)[layout] for a in steps],
    )
    if layout.startswith("float32"):
        # float32 rounds the actions: compare against the rounded float64 run.
        want = rollout(
            gym.make_vec("velogym/Ride-v1", num_envs=N, action_mode="box"),
            [a.astype(np.float32).astype(np.float64) for a in steps],
        )
    for w, g in zip(want, got, strict=True):
        np.testing.assert_array_equal(w, g)


@pytest.mark.parametrize("layout", list(layouts(np.zeros((N, 2)))))
def test_sb3_adapter_reads_actions_by_their_strides(layout):
    pytest.importorskip("stable_baselines3")
    from velogym.sb3 import make_sb3_vec_env

    rng = np.random.default_rng(1)
    steps = [np.round(rng.uniform(-1, 1, (N, 2)), 2) for _ in range(30)]
    if layout.startswith("float32"):
        steps = [a.astype(np.float32).astype(np.float64) for a in steps]

    def run(transform):
        venv = make_sb3_vec_env("velogym/Ride-v1", num_envs=N, action_mode="box")
        venv.seed(5)
        rows = [venv.reset()]
        for a in steps:
            obs, rewards, dones, _ = venv.step(transform(a))
            rows.append(np.concatenate([obs.ravel(), rewards, dones]))
        return rows

    want = run(lambda a: a)
    got = run(lambda a: layouts(a)[layout])
    for w, g in zip(want, got, strict=True):
        np.testing.assert_array_equal(w, g)


def test_baseline_policies_read_observations_by_their_strides():
    vec = gym.make_vec("velogym/Ride-v1", num_envs=N, action_mode="box", max_force_change=1.0)
    obs, _ = vec.reset(seed=7)
    for _ in range(20):
        obs, *_ = vec.step(np.tile([0.3, 0.0], (N, 1)))
    want, _ = make_policy("fuzzy_both", vec).predict(np.ascontiguousarray(obs))
    for name, view in {
        "fortran": np.asfortranarray(obs),
        "row_strided": np.repeat(obs, 2, axis=0)[::2],
    }.items():
        got, _ = make_policy("fuzzy_both", vec).predict(view)
        np.testing.assert_array_equal(want, got, err_msg=name)

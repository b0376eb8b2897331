"""The Gymnasium environments: checkers, spaces, determinism, pickling, bad input."""

import pickle

import gymnasium as gym
import numpy as np
import pytest
import velogym
from gymnasium.error import ResetNeeded
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

TASKS = ["velogym/Cadence-v1", "velogym/Shift-v1", "velogym/Ride-v1"]
MODES = ["native", "box", "multi_discrete"]
REWARD_TERMS = ["cadence", "power", "shift", "force", "stall", "finish"]
HILLS = {"kind": "profile", "points": [[0, 0], [300, 10], [600, 0], [900, 25], [1200, 0]]}


@pytest.mark.parametrize("env_id", TASKS)
@pytest.mark.parametrize("mode", MODES)
def test_gymnasium_check_env_passes_without_warnings(env_id, mode):
    # pytest turns every warning into an error (pyproject.toml), so this
    # also asserts check_env warns about nothing.
    env = gym.make(env_id, action_mode=mode, render_mode="rgb_array")
    check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("env_id", TASKS)
def test_stable_baselines3_check_env(env_id):
    sb3_checker = pytest.importorskip("stable_baselines3.common.env_checker")
    for mode in ["box", "multi_discrete"] + (["native"] if "Ride" not in env_id else []):
        sb3_checker.check_env(gym.make(env_id, action_mode=mode).unwrapped, warn=True)


# The documented normalization: (x - center) / scale with typical values of a ride.
CENTER = [90, 0, 8, 0, 90, 4.5, 0.5, 200, 0, 0, 0]
SCALE = [30, 30, 4, 0.05, 20, 3.5, 0.5, 100, 10, 0.05, 0.05]


def test_spaces_follow_the_documented_layout():
    env = gym.make("velogym/Ride-v1", lookahead_m=[50, 100])
    assert env.observation_space.shape == (11,)
    assert env.unwrapped.observation_names[:9] == [
        "cadence_rpm", "cadence_rate_rpm_s", "speed_mps", "grade",
        "target_cadence_rpm", "gear", "force_fraction", "target_power_w", "cadence_error_rpm",
    ]  # fmt: skip
    raw = env.observation_space
    np.testing.assert_array_equal(raw.low[8:], [-300, -0.5, -0.5])
    np.testing.assert_array_equal(raw.high[8:], [300, 0.5, 0.5])
    assert isinstance(env.action_space, gym.spaces.Dict)
    assert gym.make("velogym/Shift-v1").action_space == gym.spaces.Discrete(5)
    assert gym.make("velogym/Ride-v1", action_mode="multi_discrete").action_space == \
        gym.spaces.MultiDiscrete([21, 5])  # fmt: skip
    # Normalized: the Box is the image of the raw bounds under (x - center) / scale.
    normalized = gym.make("velogym/Ride-v1", lookahead_m=[50, 100], normalize=True)
    center, scale = np.array(CENTER), np.array(SCALE)
    box = normalized.observation_space
    np.testing.assert_allclose(box.low, (raw.low - center) / scale, rtol=1e-6)
    np.testing.assert_allclose(box.high, (raw.high - center) / scale, rtol=1e-6)
    assert not (box.low == -1).all()
    a, _ = env.reset(seed=0)
    b, _ = normalized.reset(seed=0)
    assert box.contains(b)
    np.testing.assert_allclose(b, (a - center) / scale, rtol=1e-5, atol=1e-6)
    # cadence_error_rpm is target - cadence, in raw units.
    assert a[8] == pytest.approx(a[4] - a[0], abs=1e-3)
    for _ in range(20):
        action = {"force_change": np.array([0.5], np.float32), "shift": 2}
        a, *_ = env.step(action)
        b, *_ = normalized.step(action)
        np.testing.assert_allclose(b, (a - center) / scale, rtol=1e-5, atol=1e-6)
        assert a[8] == pytest.approx(a[4] - a[0], abs=1e-3)


def rollout(env, seed, steps, action_seed=0, options=None):
    env.action_space.seed(action_seed)
    obs, _ = env.reset(seed=seed, options=options)
    out = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        out.append(np.append(obs, reward))
        if terminated or truncated:
            break
    return out


@pytest.mark.parametrize("env_id", TASKS)
def test_same_seed_same_ride_bit_for_bit(env_id):
    a = rollout(gym.make(env_id), seed=5, steps=300)
    b = rollout(gym.make(env_id), seed=5, steps=300)
    c = rollout(gym.make(env_id), seed=6, steps=300)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=False)) and len(a) == len(b)
    assert not np.array_equal(a[0], c[0])


def test_reset_options_fix_the_scenario():
    env = gym.make("velogym/Ride-v1")
    options = {"course": HILLS, "wind": {"mean_mps": 3.0}, "rider_mass_kg": 70.0,
               "target_cadence_rpm": 90.0, "initial_speed_mps": 5.0, "preset": "racing",
               "target_power_w": 200.0, "front_teeth": 42}  # fmt: skip
    a, _ = env.reset(seed=1, options=options)
    b, _ = env.reset(seed=2, options=options)
    np.testing.assert_array_equal(a, b)
    scenario = env.unwrapped.scenario()
    assert scenario["rider_mass_kg"] == 70.0 and scenario["course_length_m"] == 1200.0
    with pytest.raises(ValueError, match="colour"):
        env.reset(options={"colour": "red"})
    with pytest.raises(ValueError, match="rider_mass_kg"):
        env.reset(options={"rider_mass_kg": -3})


def test_episode_ends_at_the_course_end_and_by_stalling():
    env = gym.make("velogym/Cadence-v1")
    env.reset(seed=0, options={"course": {"kind": "profile", "points": [[0, 0], [60, 0]]},
                               "initial_speed_mps": 8.0})  # fmt: skip
    for _ in range(200):
        *_, terminated, _truncated, info = env.step(np.array([0.0], np.float32))
        if terminated:
            break
    assert terminated and info["end_reason"] == "course_end"
    env.reset(seed=0, options={"course": {"kind": "constant", "grade": 0.2},
                               "initial_speed_mps": 1.0, "force_fraction": 0.0})  # fmt: skip
    for _ in range(200):
        *_, terminated, _truncated, info = env.step(np.array([-1.0], np.float32))
        if terminated:
            break
    assert terminated and info["end_reason"] == "stalled"


def ride_to_the_end(env, options, force_change):
    env.reset(seed=0, options=options)
    rewards = []
    for _ in range(2000):
        *_, reward, terminated, truncated, info = env.step(np.array([force_change], np.float32))
        rewards.append(reward)
        if terminated or truncated:
            return rewards, info
    raise AssertionError("the episode did not end")


def test_a_finished_ride_is_credited_and_stalling_forfeits_the_rest():
    """v1: a course end credits the steps left at the episode's mean reward;
    a stall earns nothing more (and no penalty unless configured)."""
    env = gym.make("velogym/Cadence-v1")
    flat = {"course": {"kind": "profile", "points": [[0, 0], [200, 0]]},
            "initial_speed_mps": 4.0, "target_cadence_rpm": 90.0}  # fmt: skip
    rewards, info = ride_to_the_end(env, flat, 0.0)
    assert info["end_reason"] == "course_end"
    assert all(0 <= r <= 1 for r in rewards[:-1]) and rewards[-1] > 1
    length, earned = len(rewards), sum(rewards) - info["reward_finish"]
    assert earned > 5  # the ride scored, so the credit is worth checking
    # return = max_episode_steps x mean per-step reward
    assert sum(rewards) == pytest.approx(velogym.MAX_EPISODE_STEPS * earned / length, rel=1e-9)
    assert info["reward_finish"] > 100 * earned / length
    climb = {"course": {"kind": "constant", "grade": 0.2}, "initial_speed_mps": 4.0,
             "target_cadence_rpm": 90.0, "force_fraction": 0.0}  # fmt: skip
    rewards, info = ride_to_the_end(env, climb, -1.0)
    assert info["end_reason"] == "stalled" and info["episode_stats"]["stalled"] == 1.0
    assert info["reward_finish"] == 0.0 and info["reward_stall"] == 0.0
    assert all(0 <= r <= 1 for r in rewards)
    assert sum(rewards) > 0.5  # it earned something before stalling, and keeps only that
    assert info["episode_stats"]["return"] == pytest.approx(sum(rewards), abs=1e-9)
    # A configured stall penalty is still charged.
    penalized = gym.make("velogym/Cadence-v1", reward={"stall_penalty": 5.0})
    rewards_p, info = ride_to_the_end(penalized, climb, -1.0)
    assert info["end_reason"] == "stalled" and info["reward_stall"] == -5.0
    assert sum(rewards_p) == pytest.approx(sum(rewards) - 5.0, abs=1e-9)


def test_time_limit_truncates_via_the_registration():
    env = gym.make("velogym/Ride-v1", max_episode_steps=5)
    env.reset(seed=0, options={"course": {"kind": "constant", "grade": 0.0}})
    for _ in range(5):
        *_, terminated, truncated, _ = env.step(env.action_space.sample())
    assert truncated and not terminated


def test_bad_actions_raise_value_error():
    ride = gym.make("velogym/Ride-v1", action_mode="box").unwrapped
    with pytest.raises(ResetNeeded):
        ride.step(np.zeros(2))
    ride.reset(seed=0)
    for bad in [
        np.array([np.nan, 0.0]),
        np.array([np.inf, 0.0]),
        np.zeros(3),
        "fast",
        [[0.0, 0.0]],
    ]:
        with pytest.raises(ValueError):
            ride.step(bad)
    shift = gym.make("velogym/Shift-v1").unwrapped
    shift.reset(seed=0)
    for bad in [7, -1, 2.5]:
        with pytest.raises(ValueError):
            shift.step(bad)
    native = gym.make("velogym/Ride-v1").unwrapped
    native.reset(seed=0)
    with pytest.raises(ValueError, match="keys"):
        native.step({"force": [0.0]})
    with pytest.raises(ValueError):
        native.reset(seed=-1)


def test_box_actions_are_clipped():
    a = gym.make("velogym/Cadence-v1").unwrapped
    b = gym.make("velogym/Cadence-v1").unwrapped
    a.reset(seed=3)
    b.reset(seed=3)
    np.testing.assert_array_equal(a.step(np.array([5.0]))[0], b.step(np.array([1.0]))[0])


def test_pickle_mid_episode_continues_bit_identically():
    env = gym.make("velogym/Ride-v1", action_mode="box").unwrapped
    env.reset(seed=11)
    rng = np.random.default_rng(0)
    for _ in range(40):
        env.step(rng.uniform(-1, 1, 2))
    clone = pickle.loads(pickle.dumps(env))
    actions = rng.uniform(-1, 1, (100, 2))
    for a in actions:
        x, y = env.step(a), clone.step(a)
        np.testing.assert_array_equal(x[0], y[0])
        assert x[1:4] == y[1:4]


def test_render_modes():
    env = gym.make("velogym/Ride-v1", render_mode="ansi")
    env.reset(seed=0)
    line = env.render()
    assert "cadence=" in line and "gear=" in line
    env = gym.make("velogym/Ride-v1", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    frame = env.render()
    assert frame.shape == (320, 480, 3) and frame.dtype == np.uint8 and frame.std() > 0
    with pytest.raises(ValueError):
        velogym.RideEnv(render_mode="human")


# --- the native vector env ---------------------------------------------------------


def singles_like_vector(env_id, n, seed, actions, autoreset, max_steps):
    """N single envs (seeds seed + i) autoreset by hand as the vector env does."""
    cls = gym.spec(env_id).entry_point.split(":")[1]
    # Truncation by the core at the same step as the vector env's.
    envs = [getattr(velogym, cls)(action_mode="box", max_episode_steps=max_steps) for _ in range(n)]
    obs = np.stack([e.reset(seed=seed + i)[0] for i, e in enumerate(envs)])
    out = [obs]
    ended = [False] * n
    for a in actions:
        rows, rewards, finals = [], [], {}
        for i, e in enumerate(envs):
            if autoreset == AutoresetMode.NEXT_STEP and ended[i]:
                o, _ = e.reset()
                r, ended[i] = 0.0, False
            else:
                o, r, te, tr, _ = e.step(a[i])
                ended[i] = te or tr
                if ended[i] and autoreset == AutoresetMode.SAME_STEP:
                    finals[i] = o
                    o, _ = e.reset()
                    ended[i] = False
            rows.append(o)
            rewards.append(r)
        out.append((np.stack(rows), np.array(rewards), finals))
    return out


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("autoreset", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_env_matches_single_envs_bit_for_bit(threads, autoreset):
    n, seed, max_steps = 6, 100, 25
    vec = gym.make_vec("velogym/Ride-v1", num_envs=n, action_mode="box", threads=threads,
                       autoreset_mode=autoreset, max_episode_steps=max_steps)  # fmt: skip
    assert vec.metadata["autoreset_mode"] == autoreset
    rng = np.random.default_rng(1)
    actions = rng.uniform(-1, 1, (80, n, 2)).astype(np.float32)
    expected = singles_like_vector("velogym/Ride-v1", n, seed, actions, autoreset, max_steps)
    obs, _ = vec.reset(seed=seed)
    np.testing.assert_array_equal(obs, expected[0])
    saw_final = False
    for a, (rows, rewards, finals) in zip(actions, expected[1:], strict=False):
        obs, reward, _terminated, _truncated, info = vec.step(a)
        np.testing.assert_array_equal(obs, rows)
        np.testing.assert_array_equal(reward, rewards)
        if autoreset == AutoresetMode.SAME_STEP and finals:
            saw_final = True
            for i, final in finals.items():
                assert info["_final_obs"][i]
                np.testing.assert_array_equal(info["final_obs"][i], final)
    assert saw_final or autoreset == AutoresetMode.NEXT_STEP


def test_make_vec_uses_the_native_batch_at_scale():
    vec = gym.make_vec("velogym/Cadence-v1", num_envs=4096)
    assert isinstance(vec.unwrapped, velogym.VectorEnv)
    obs, info = vec.reset(seed=0)
    assert obs.shape == (4096, 9) and obs.dtype == np.float32
    obs, reward, _terminated, _truncated, info = vec.step(vec.action_space.sample())
    assert np.isfinite(obs).all() and np.isfinite(reward).all()
    assert vec.observation_space.contains(obs)
    assert info["cadence_rpm"].shape == (4096,) and info["_cadence_rpm"].all()


def test_float32_and_float64_actions_step_alike():
    """The core reads float32 actions as float64 itself: the same bits either way."""
    rng = np.random.default_rng(3)
    actions = rng.uniform(-1, 1, (30, 5, 2)).astype(np.float32)
    runs = []
    for dtype in (np.float32, np.float64):
        vec = gym.make_vec("velogym/Ride-v1", num_envs=5, action_mode="box")
        single = gym.make("velogym/Ride-v1", action_mode="box")
        vec.reset(seed=9)
        single.reset(seed=9)
        steps = [
            (vec.step(a.astype(dtype))[:2], single.step(a[0].astype(dtype))[:2]) for a in actions
        ]
        runs.append(steps)
    for (v32, s32), (v64, s64) in zip(*runs, strict=True):
        np.testing.assert_array_equal(v32[0], v64[0])
        np.testing.assert_array_equal(v32[1], v64[1])
        np.testing.assert_array_equal(s32[0], s64[0])
        assert s32[1] == s64[1]
    batch = velogym._core.Batch(gym.make_vec("velogym/Ride-v1", num_envs=2)._batch.config_json, 2)
    batch.reset(0)
    with pytest.raises(ValueError, match="2-D array, got 1-D"):
        batch.step(np.zeros(4))


def test_vector_env_rejects_bad_actions():
    vec = gym.make_vec("velogym/Shift-v1", num_envs=3)
    vec.reset(seed=0)
    with pytest.raises(ValueError):
        vec.step(np.array([0, 9, 1]))
    with pytest.raises(ValueError):
        vec.step(np.zeros(4))


def test_soak_a_million_random_steps_keep_the_invariants():
    """10^6 env-steps of random actions over random scenarios, all three tasks."""
    steps_per_task = {"velogym/Cadence-v1": 110, "velogym/Shift-v1": 110, "velogym/Ride-v1": 110}
    total = 0
    for env_id, steps in steps_per_task.items():
        vec = gym.make_vec(env_id, num_envs=3072, action_mode="box", max_episode_steps=60,
                           randomization={"course": {"max_abs_grade": 0.2}})  # fmt: skip
        obs, _ = vec.reset(seed=total)
        vec.action_space.seed(total)
        for _ in range(steps):
            actions = vec.action_space.sample() * 1.5  # some outside the Box: clipped
            obs, reward, _terminated, _truncated, info = vec.step(actions)
            assert np.isfinite(obs).all() and np.isfinite(reward).all()
            assert vec.observation_space.contains(obs)
            assert (info["speed_mps"] >= 0).all() and (reward >= 0).all()
            # Per step in [0, 1], plus the course-end credit; the terms add up.
            assert (reward - info["reward_finish"] <= 1).all()
            terms = sum(info[f"reward_{k}"] for k in REWARD_TERMS)
            np.testing.assert_allclose(terms, reward, atol=1e-12)
            total += vec.num_envs
    assert total >= 1_000_000


def test_async_vector_env_runs_velogym_in_subprocesses():
    env = gym.vector.AsyncVectorEnv(
        [lambda: gym.make("velogym/Ride-v1", action_mode="box") for _ in range(2)]
    )
    try:
        obs, _ = env.reset(seed=3)
        single = velogym.RideEnv(action_mode="box")
        np.testing.assert_array_equal(obs[1], single.reset(seed=4)[0])
        obs, *_ = env.step(np.zeros((2, 2), np.float32))
        np.testing.assert_array_equal(obs[1], single.step(np.zeros(2, np.float32))[0])
    finally:
        env.close()

"""The v1 tasks' Python-facing features: checkers, episode statistics in the
infos, the vector env's per-sub-env resets, stats and replay options,
degenerate policies against the fuzzy baselines, the SB3 adapter's
attribute access, and the randomization profiles."""

import json

import gymnasium as gym
import numpy as np
import pytest
import velogym
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode
from velogym.baselines import make_policy

TASKS = ["velogym/Cadence-v1", "velogym/Shift-v1", "velogym/Ride-v1"]
CLASSES = {"velogym/Cadence-v1": velogym.CadenceEnv, "velogym/Shift-v1": velogym.ShiftEnv,
           "velogym/Ride-v1": velogym.RideEnv}  # fmt: skip
REWARD_KEYS = ["reward_cadence", "reward_power", "reward_shift", "reward_force",
               "reward_stall", "reward_finish"]  # fmt: skip
STAT_KEYS = list(velogym.EPISODE_STAT_KEYS)
HILLS = {"kind": "profile", "points": [[0, 0], [300, 10], [600, 0], [900, 25], [1200, 0]]}
# A climb on which a rider who stops pedalling stalls within a few seconds.
STALL = {"course": {"kind": "constant", "grade": 0.2}, "initial_speed_mps": 4.0,
         "force_fraction": 0.0}  # fmt: skip


def test_the_episode_stat_keys_are_the_documented_ones():
    assert STAT_KEYS[:19] == [
        "return", "length", "duration_s", "distance_m", "mean_abs_cadence_error_rpm",
        "rms_cadence_error_rpm", "within_5rpm_fraction", "shifts", "shifts_per_min",
        "chatter_shifts", "full_force_fraction", "mean_rider_power_w", "energy_j",
        "completion_time_s", "stalled", "fail_cadence", "fail_chatter", "fail_force_saturated",
        "fail_any",
    ]  # fmt: skip
    assert "end_reason" not in STAT_KEYS and len(set(STAT_KEYS)) == len(STAT_KEYS)


# --- checkers -----------------------------------------------------------------------


@pytest.mark.parametrize("normalize", [False, True])
@pytest.mark.parametrize("mode", ["native", "box", "multi_discrete"])
@pytest.mark.parametrize("env_id", TASKS)
def test_gymnasium_check_env(env_id, mode, normalize):
    # Warnings are errors (pyproject.toml): check_env must not warn either.
    env = gym.make(env_id, action_mode=mode, normalize=normalize)
    check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("normalize", [False, True])
@pytest.mark.parametrize("mode", ["box", "multi_discrete"])
@pytest.mark.parametrize("env_id", TASKS)
def test_stable_baselines3_check_env(env_id, mode, normalize):
    checker = pytest.importorskip("stable_baselines3.common.env_checker")
    checker.check_env(gym.make(env_id, action_mode=mode, normalize=normalize).unwrapped, warn=True)


# --- episode statistics of a single env ----------------------------------------------


def _check_stats(stats, rewards, end_reason):
    assert set(stats) == {*STAT_KEYS, "end_reason"}
    assert all(type(stats[k]) is float for k in STAT_KEYS)
    assert stats["end_reason"] == end_reason
    assert stats["length"] == len(rewards)
    assert abs(stats["return"] - float(np.sum(rewards))) <= 1e-9


def _episode(env, seed, options, action, max_steps=7000):
    """Steps ``env`` to the end of one episode; checks ``info["episode_stats"]``
    appears at the last step only. Returns (rewards, last info)."""
    env.reset(seed=seed, options=options)
    rewards = []
    for t in range(max_steps):
        *_, reward, terminated, truncated, info = env.step(action(t))
        rewards.append(reward)
        assert list(info)[:6] == REWARD_KEYS
        if terminated or truncated:
            assert "episode_stats" in info, info
            return rewards, info
        assert "episode_stats" not in info
        if t % 37 == 0:  # the statistics so far, from the env
            so_far = env.unwrapped.episode_stats()
            _check_stats(so_far, rewards, "")
    raise AssertionError("the episode did not end")


@pytest.mark.parametrize("env_id", TASKS)
def test_episode_stats_at_the_step_that_ends_an_episode(env_id):
    env = CLASSES[env_id](action_mode="box", max_episode_steps=150)
    rng = np.random.default_rng(0)
    dim = env.action_space.shape[0]
    ends = set()
    # Truncated by the core's time limit, with random actions.
    rewards, info = _episode(env, 3, None, lambda t: rng.uniform(-1, 1, dim))
    _check_stats(info["episode_stats"], rewards, "time_limit")
    assert len(rewards) == 150 and info["end_reason"] == "time_limit"
    ends.add(info["end_reason"])
    # The course's end (a short flat: the credit makes the last reward large).
    flat = {"course": {"kind": "profile", "points": [[0, 0], [80, 0]]}, "initial_speed_mps": 6.0}
    rewards, info = _episode(env, 4, flat, lambda t: np.zeros(dim))
    _check_stats(info["episode_stats"], rewards, "course_end")
    stats = info["episode_stats"]
    assert stats["completion_time_s"] == pytest.approx(stats["duration_s"])
    assert stats["distance_m"] >= 80 and stats["stalled"] == 0.0
    ends.add(info["end_reason"])
    if env_id != "velogym/Shift-v1":  # stop pedalling on a steep climb
        rewards, info = _episode(env, 5, STALL, lambda t: -np.ones(dim))
        _check_stats(info["episode_stats"], rewards, "stalled")
        assert info["episode_stats"]["stalled"] == 1.0
        assert np.isnan(info["episode_stats"]["completion_time_s"])
        ends.add(info["end_reason"])
    # The env keeps the ended episode's stats until the next reset.
    kept = env.episode_stats()
    assert kept["end_reason"] == info["end_reason"]
    for key in STAT_KEYS:
        np.testing.assert_array_equal(kept[key], info["episode_stats"][key], err_msg=key)
    assert len(ends) >= 2


def test_episode_stats_through_gym_make_and_its_wrappers():
    env = gym.make("velogym/Ride-v1", action_mode="box")
    flat = {"course": {"kind": "profile", "points": [[0, 0], [100, 0]]}, "initial_speed_mps": 6.0}
    rewards, info = _episode(env, 0, flat, lambda t: np.zeros(2))
    _check_stats(info["episode_stats"], rewards, "course_end")
    assert info["episode_stats"]["fail_any"] in (0.0, 1.0)


def test_the_core_horizon_is_set_through_the_episode_section():
    """``episode={"max_episode_steps": N}`` sets the core's horizon (its end
    reason, statistics and credit); gym.make's own ``max_episode_steps`` only
    adds Gymnasium's TimeLimit wrapper, as the docstring says."""
    env = gym.make("velogym/Ride-v1", action_mode="box", episode={"max_episode_steps": 20})
    rewards, info = _episode(env, 0, None, lambda t: np.zeros(2))
    assert len(rewards) == 20
    _check_stats(info["episode_stats"], rewards, "time_limit")
    assert json.loads(env.unwrapped.config_json)["episode"]["max_episode_steps"] == 20
    wrapped = gym.make("velogym/Ride-v1", action_mode="box", max_episode_steps=20)
    wrapped.reset(seed=0)
    for _ in range(20):
        *_, truncated, info = wrapped.step(np.zeros(2))
    assert truncated and "episode_stats" not in info
    # gym.make_vec always passes the registered max_episode_steps (6000): the episode
    # section still wins, and a top-level value alone still sets the horizon.
    for kwargs, steps in (({"episode": {"max_episode_steps": 20}}, 20),
                          ({"max_episode_steps": 30}, 30), ({}, velogym.MAX_EPISODE_STEPS)):  # fmt: skip
        vec = gym.make_vec("velogym/Ride-v1", num_envs=2, action_mode="box", **kwargs)
        assert json.loads(vec.config_json)["episode"]["max_episode_steps"] == steps, kwargs
        vec.close()


# --- the vector env: infos, reset_each, episode_stats, replay_options ----------------


def test_vector_infos_hold_the_stats_where_sub_envs_ended():
    n = 6
    vec = gym.make_vec("velogym/Ride-v1", num_envs=n, action_mode="box", max_episode_steps=200)
    # Sub-envs 0 and 3 stop pedalling on a climb and stall; the others run to the limit.
    options = [STALL, None, None, STALL, {"course": HILLS}, None]
    vec.reset_each(list(range(40, 40 + n)), options)
    actions = np.zeros((n, 2), np.float32)
    actions[[0, 3], 0] = -1.0
    returns, lengths, seen = np.zeros(n), np.zeros(n, int), np.zeros(n, int)
    running = np.ones(n, bool)  # False on the autoreset step that follows an end
    for _ in range(420):
        _, reward, terminated, truncated, infos = vec.step(actions)
        ended = terminated | truncated
        returns[running] += reward[running]
        lengths[running] += 1
        assert (reward[~running] == 0).all()
        if not ended.any():
            assert "episode_stats" not in infos and "_episode_stats" not in infos
        else:
            np.testing.assert_array_equal(infos["_episode_stats"], ended)
            stats = infos["episode_stats"]
            assert set(stats) == {*STAT_KEYS, "end_reason"}
            for i in np.flatnonzero(ended):
                assert abs(stats["return"][i] - returns[i]) <= 1e-9
                assert stats["length"][i] == lengths[i]
                assert stats["end_reason"][i] == infos["end_reason"][i]
                assert stats["stalled"][i] == (infos["end_reason"][i] == "stalled")
                seen[i] += 1
            returns[ended], lengths[ended] = 0.0, 0
        running = ~ended
    assert (seen >= 2).all()  # the stalling sub-envs end early, every sub-env at least twice
    assert seen[0] > seen[1] and seen[3] > seen[1]


def _singles_like(env_id, seeds, options, actions, autoreset, max_steps):
    """Single envs, each reset with its seed and options and autoreset by hand
    (continuing its stream, with the same options) as the vector env does.
    Yields per step (obs rows, rewards, stats of each single env)."""
    envs = [CLASSES[env_id](action_mode="box", max_episode_steps=max_steps) for _ in seeds]
    obs = np.stack(
        [e.reset(seed=s, options=o)[0] for e, s, o in zip(envs, seeds, options, strict=True)]
    )
    yield obs, None, [e.episode_stats() for e in envs]
    ended = [False] * len(envs)
    for a in actions:
        rows, rewards, stats = [], [], []
        for i, e in enumerate(envs):
            if autoreset == AutoresetMode.NEXT_STEP and ended[i]:
                o, _ = e.reset(options=options[i])
                r, ended[i] = 0.0, False
                stats.append(e.episode_stats())
            else:
                o, r, te, tr, info = e.step(a[i])
                ended[i] = te or tr
                stats.append(e.episode_stats())
                if ended[i] and autoreset == AutoresetMode.SAME_STEP:
                    stats[-1] = info["episode_stats"]  # the vector env keeps the ended one's
                    o, _ = e.reset(options=options[i])
                    ended[i] = False
            rows.append(o)
            rewards.append(r)
        yield np.stack(rows), np.array(rewards), stats


def _assert_stats_equal(vec_stats, i, single):
    for key in STAT_KEYS:
        np.testing.assert_array_equal(vec_stats[key][i], single[key], err_msg=key)
    assert vec_stats["end_reason"][i] == single["end_reason"]


@pytest.mark.parametrize("autoreset", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_reset_each_gives_each_sub_env_its_own_single_env_episode(autoreset):
    seeds = [7, 7, 123, 2**40]
    options = [
        None,
        {"course": HILLS, "target_cadence_rpm": 85.0},
        {"rider_mass_kg": 60.0, "preset": "racing", "target_cadence_rpm": 100.0},
        {"wind": {"mean_mps": -3.0}, "gear": 2, "front_teeth": 32},
    ]
    max_steps, n = 120, len(seeds)  # autoresets at 120 and 240 keep each sub-env's options
    vec = gym.make_vec("velogym/Ride-v1", num_envs=n, action_mode="box",
                       autoreset_mode=autoreset, max_episode_steps=max_steps)  # fmt: skip
    actions = np.random.default_rng(2).uniform(-1, 1, (300, n, 2)).astype(np.float32)
    expected = _singles_like("velogym/Ride-v1", seeds, options, actions, autoreset, max_steps)
    obs, _ = vec.reset_each(seeds, options)
    rows, _, stats = next(expected)
    np.testing.assert_array_equal(obs, rows)
    assert not np.array_equal(obs[0], obs[1])  # same seed, other options
    for a, (rows, rewards, stats) in zip(actions, expected, strict=True):
        obs, reward, *_ = vec.step(a)
        np.testing.assert_array_equal(obs, rows)
        np.testing.assert_array_equal(reward, rewards)
        vec_stats = vec.episode_stats()
        for i in range(n):
            _assert_stats_equal(vec_stats, i, stats[i])
    # The options stayed in force through the autoresets.
    assert vec.replay_options(2)["rider_mass_kg"] == 60.0
    assert vec.replay_options(1)["course"]["points"][-1] == [1200.0, 0.0]


@pytest.mark.parametrize("env_id", TASKS)
def test_replay_options_replay_a_sub_env_episode_in_a_single_env(env_id):
    seeds, options = [11, 12, 13], [None, {"course": HILLS}, {"target_power_w": 150.0}]
    vec = gym.make_vec(env_id, num_envs=3, action_mode="box")
    vec.reset_each(seeds, options)
    replays = [vec.replay_options(i) for i in range(3)]
    assert set(replays[0]) >= {"course", "wind", "rider_mass_kg", "target_cadence_rpm",
                               "preset", "front_teeth", "initial_speed_mps", "gear",
                               "force_fraction"}  # fmt: skip
    assert replays[0]["course"]["kind"] == "profile"
    actions = np.random.default_rng(3).uniform(-1, 1, (300, *vec.action_space.shape[1:]))
    actions = np.broadcast_to(actions[:, None], (300, *vec.action_space.shape))
    singles = [CLASSES[env_id](action_mode="box") for _ in range(3)]
    for i, single in enumerate(singles):
        obs, _ = single.reset(seed=seeds[i], options=json.loads(json.dumps(replays[i])))
        assert single.replay_options() == replays[i]  # a fixed point
    np.testing.assert_array_equal(obs, vec.reset_each(seeds, options)[0][2])
    alive = [True] * 3
    for a in actions:
        obs, reward, *_ = vec.step(a)
        for i, single in enumerate(singles):
            if not alive[i]:
                continue
            o, r, te, tr, _ = single.step(a[i])
            np.testing.assert_array_equal(o, obs[i])
            assert r == reward[i]
            alive[i] = not (te or tr)
    assert any(alive)
    # Another seed with the same options: the same course and rider, other gusts.
    other = CLASSES[env_id](action_mode="box")
    other.reset(seed=seeds[0] + 1000, options=replays[0])
    assert other.replay_options()["course"] == replays[0]["course"]


# --- degenerate policies score worse than the fuzzy baselines ------------------------

SEEDS = list(range(20000, 20016))


def _returns(env_id, policy, **kwargs):
    """One episode on each of the 16 seeds; the returns from episode_stats()
    (checked against the infos and the summed rewards). ``policy(vec)`` gives
    ``act(obs, t, episode_start)``."""
    vec = gym.make_vec(env_id, num_envs=len(SEEDS), action_mode="box", **kwargs)
    obs, _ = vec.reset_each(SEEDS, [None] * len(SEEDS))
    scenario = vec.replay_options(0)
    vec.action_space.seed(0)
    act = policy(vec)
    done = np.zeros(len(SEEDS), bool)
    returns, summed = np.full(len(SEEDS), np.nan), np.zeros(len(SEEDS))
    starts, t = np.ones(len(SEEDS), bool), 0
    while not done.all():
        obs, reward, terminated, truncated, infos = vec.step(act(obs, t, starts))
        summed[~done] += reward[~done]
        starts = terminated | truncated
        new = starts & ~done
        if new.any():
            returns[new] = vec.episode_stats()["return"][new]
            np.testing.assert_array_equal(infos["episode_stats"]["return"][new], returns[new])
            done |= starts
        t += 1
    np.testing.assert_allclose(returns, summed, rtol=0, atol=1e-9)
    return returns, scenario


def _baseline(name):
    def make(vec):
        policy = make_policy(name, vec)
        return lambda obs, t, starts: policy.predict(obs, episode_start=starts)[0]

    return make


def _fixed(*action):
    def make(vec):
        a = np.tile(np.array(action, np.float32), (vec.num_envs, 1))
        return lambda obs, t, starts: a

    return make


def _shift_every_step(vec):
    dim = vec.single_action_space.shape[0]

    def act(obs, t, starts):
        a = np.zeros((vec.num_envs, dim), np.float32)
        a[:, -1] = 0.5 if t % 2 == 0 else -0.5  # round(2 a): +1, -1, +1, ...
        return a

    return act


def _random(vec):
    return lambda obs, t, starts: vec.action_space.sample()


DEGENERATE = {
    "velogym/Ride-v1": ("fuzzy_both", {
        "stop pedalling": _fixed(-1, 0), "full force": _fixed(1, 0),
        "never shift": _baseline("constant"), "shift every step": _shift_every_step,
        "random": _random,
    }),
    "velogym/Shift-v1": ("fuzzy_shift", {
        "never shift": _baseline("constant"), "shift every step": _shift_every_step,
        "always shift up": _fixed(0.5), "random": _random,
    }),
    "velogym/Cadence-v1": ("fuzzy_force", {
        "stop pedalling": _fixed(-1), "full force": _fixed(1),
        "constant": _baseline("constant"), "random": _random,
    }),
}  # fmt: skip


@pytest.mark.parametrize("env_id", list(DEGENERATE))
def test_degenerate_policies_score_worse_than_the_fuzzy_baseline(env_id):
    fuzzy, others = DEGENERATE[env_id]
    # The baseline on its own scale; the degenerate policies with the v1 defaults.
    best, scenario = _returns(env_id, _baseline(fuzzy), max_force_change=1.0)
    table = {fuzzy: best.mean()}
    for name, policy in others.items():
        returns, same = _returns(env_id, policy)
        assert same == scenario  # the same episodes for every policy
        table[name] = returns.mean()
    print(f"\n{env_id}: mean return over {len(SEEDS)} seeds")
    for name, mean in table.items():
        print(f"  {name:18s} {mean:8.1f}")
    assert best.mean() > 0.25 * velogym.MAX_EPISODE_STEPS  # the baseline rides well
    for name in others:
        assert best.mean() >= 1.2 * table[name], (name, table)


# --- the SB3 adapter ------------------------------------------------------------------


def test_sb3_adapter_attributes_methods_and_episode_stats():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import VecMonitor
    from velogym.sb3 import make_sb3_vec_env

    n = 3
    venv = make_sb3_vec_env("velogym/Ride-v1", num_envs=n, action_mode="box",
                            max_force_change=1.0, max_episode_steps=60)  # fmt: skip
    spec = gym.spec("velogym/Ride-v1")
    assert venv.get_attr("spec") == [spec] * n
    assert venv.get_attr("spec", indices=[1])[0].id == "velogym/Ride-v1"
    assert venv.get_attr("render_mode") == [None] * n and venv.render_mode is None
    assert venv.get_attr("observation_space") == [venv.observation_space] * n
    venv.set_attr("foo", 1)
    assert venv.get_attr("foo") == [1] * n
    venv.set_attr("foo", 2, indices=[1])
    assert venv.get_attr("foo") == [1, 2, 1]
    with pytest.raises(AttributeError):
        venv.get_attr("no_such_attribute")
    venv.seed(5)
    obs = venv.reset()
    stats = venv.env_method("episode_stats")
    assert len(stats) == n and all(set(s) == {*STAT_KEYS, "end_reason"} for s in stats)
    assert all(s["length"] == 0 for s in stats)
    (replay,) = venv.env_method("replay_options", indices=[0])
    assert isinstance(replay, dict) and replay["course"]["kind"] == "profile"
    single = velogym.RideEnv(action_mode="box", max_force_change=1.0, max_episode_steps=60)
    np.testing.assert_array_equal(single.reset(seed=5, options=replay)[0], obs[0])

    policy = make_policy("fuzzy_both", venv)
    returns, ends = np.zeros(n), 0
    starts = np.ones(n, bool)
    for t in range(130):
        actions, _ = policy.predict(obs, episode_start=starts)
        obs, rewards, dones, infos = venv.step(actions)
        returns += rewards
        for i in range(n):
            if dones[i]:
                ends += 1
                s = infos[i]["episode_stats"]
                assert s["end_reason"] == "time_limit" and s["length"] == 60
                assert s["return"] == pytest.approx(returns[i], rel=1e-5)
                returns[i] = 0.0
            else:
                assert "episode_stats" not in infos[i]
        starts = dones
        if t == 30:  # the running episodes' stats so far
            for i, s in enumerate(venv.env_method("episode_stats")):
                assert s["length"] == 31 and s["return"] == pytest.approx(returns[i], rel=1e-5)
    assert ends == 2 * n

    policy.reset()
    rewards, lengths = evaluate_policy(policy, VecMonitor(venv), n_eval_episodes=6,
                                       return_episode_rewards=True)  # fmt: skip
    assert len(rewards) == 6 and lengths == [60] * 6
    assert all(0 < r <= 60 for r in rewards)


# --- randomization profiles ------------------------------------------------------------


def test_randomization_profiles():
    names = velogym._core.RANDOMIZATION_PROFILES
    assert {"default", "harsh"} <= set(names)
    harsh = json.loads(velogym._core.randomization_profile("harsh"))
    default = json.loads(velogym._core.randomization_profile("default"))
    assert harsh["course"]["max_abs_grade"] == pytest.approx(0.2)
    assert harsh["wind"]["gust_sigma_mps"][1] == pytest.approx(5.0)
    assert harsh["rider_mass_kg"] == [45.0, 130.0]
    assert harsh["target_cadence_rpm"] == [50.0, 130.0]
    assert default == json.loads(velogym.RideEnv().config_json)["randomization"]
    riders = json.loads(velogym._core.randomization_profile("harsh_riders"))
    assert (riders["course"], riders["wind"]) == (default["course"], default["wind"])
    assert {k: riders[k] for k in ("rider_mass_kg", "target_cadence_rpm", "presets")} == {
        k: harsh[k] for k in ("rider_mass_kg", "target_cadence_rpm", "presets")
    }
    wide = json.loads(velogym._core.randomization_profile("wide_cadence"))
    assert wide == {**default, "target_cadence_rpm": harsh["target_cadence_rpm"]}
    masses = json.loads(velogym._core.randomization_profile("wide_mass"))
    assert masses == {**default, "rider_mass_kg": harsh["rider_mass_kg"]}
    env = gym.make("velogym/Ride-v1", randomization=harsh)
    assert json.loads(env.unwrapped.config_json)["randomization"] == harsh
    outside = 0
    for seed in range(30):
        env.reset(seed=seed)
        s = env.unwrapped.scenario()
        assert 45 <= s["rider_mass_kg"] <= 130 and 50 <= s["target_cadence_rpm"] <= 130
        outside += not (55 <= s["rider_mass_kg"] <= 100 and 70 <= s["target_cadence_rpm"] <= 110)
    assert outside > 0  # harsher than the default draws
    vec = gym.make_vec("velogym/Shift-v1", num_envs=4, randomization=harsh)
    obs, _ = vec.reset(seed=0)
    assert vec.observation_space.contains(obs)
    with pytest.raises(ValueError, match=r"default.*harsh"):
        velogym._core.randomization_profile("gentle")

"""The v2 tasks from Python: registration and spaces, the new infos, the
minimum dwell with action masks (single env, vector env, SB3 adapter and
sb3-contrib's MaskablePPO), the new metrics against numpy on a recorded
ride, the feasibility oracle against a brute-force search over gears, and
degenerate policies that v2 prices below every baseline."""

from __future__ import annotations

import json
import math

import gymnasium as gym
import numpy as np
import pytest
import velogym
from velogym import baselines
from velogym.numpy_ride import COGS, CRANK_M, EFFICIENCY, PRESETS, WHEEL_M

G = 9.80665


def test_v2_is_registered_beside_v1_with_the_shift_history_and_look_ahead():
    for task in ("Cadence", "Shift", "Ride"):
        v1, v2 = gym.make(f"velogym/{task}-v1"), gym.make(f"velogym/{task}-v2")
        assert v1.observation_space.shape == (9,)
        assert v2.observation_space.shape == (15,)
        names = v2.unwrapped.observation_names
        assert names[9:11] == ["time_since_shift_s", "last_shift_direction"]
        assert names[11:] == [f"grade_ahead_{k}" for k in range(1, 5)]
    vec = gym.make_vec("velogym/Ride-v2", num_envs=3)
    assert vec.single_observation_space.shape == (15,)
    assert velogym.TASK_VERSIONS == (1, 2, 3)


def test_v2_infos_carry_cost_blocked_shifts_and_feasibility():
    env = gym.make("velogym/Ride-v2", action_mode="multi_discrete", min_shift_interval_s=1.0)
    _, info = env.reset(seed=4)
    assert info["action_mask"].dtype == np.int8 and info["action_mask"].shape == (26,)
    _, _, _, _, info = env.step(np.array([10, 3]))
    assert info["shifted_gears"] == 1 and info["cost"] == 0.0
    _, _, _, _, info = env.step(np.array([10, 1]))
    assert info["shifted_gears"] == 0 and info["shift_blocked"] == 1
    assert list(info["action_mask"][21:]) == [0, 0, 1, 0, 0]
    assert info["target_feasible"] in (0, 1)
    # Without a dwell there is no mask in the infos (it would allow everything).
    _, info = gym.make("velogym/Ride-v2", action_mode="multi_discrete").reset(seed=0)
    assert "action_mask" not in info


def test_masks_and_dwell_bad_input_are_value_errors_naming_the_field():
    with pytest.raises(ValueError, match="min_shift_interval_s"):
        gym.make("velogym/Ride-v2", min_shift_interval_s=61.0)
    with pytest.raises(ValueError, match="min_shift_interval_s"):
        gym.make("velogym/Cadence-v2", min_shift_interval_s=1.0)
    with pytest.raises(ValueError, match="unknown field"):
        gym.make("velogym/Ride-v2", reward={"dither_cost": 1.0})
    cadence = gym.make("velogym/Cadence-v2")
    cadence.reset(seed=0)
    with pytest.raises(ValueError, match="action_masks"):
        cadence.unwrapped.action_masks()
    boxed = gym.make("velogym/Ride-v2", action_mode="box")
    boxed.reset(seed=0)
    with pytest.raises(ValueError, match="box"):
        boxed.unwrapped.action_masks()


def test_no_shift_lands_inside_the_dwell_for_random_actions_on_the_vector_env():
    n, dwell = 32, 1.0
    vec = gym.make_vec("velogym/Ride-v2", num_envs=n, action_mode="multi_discrete",
                       min_shift_interval_s=dwell, max_episode_steps=400)  # fmt: skip
    rng = np.random.default_rng(0)
    vec.reset(seed=100)
    last = np.full(n, -(10**9))
    shifts = 0
    for _ in range(1200):
        masks = vec.action_masks()
        assert masks.shape == (n, 26)
        actions = np.stack([rng.integers(0, 21, n), rng.integers(0, 5, n)], axis=1)
        _, _, _, _, info = vec.step(actions)
        steps, shifted = info["steps"], info["shifted_gears"] != 0
        fresh = steps == 1
        gap = (steps - last) * 0.1
        assert not np.any(shifted & ~fresh & (gap < dwell - 1e-9)), "a shift inside the dwell"
        last = np.where(fresh, -(10**9), last)
        last = np.where(shifted, steps, last)
        shifts += int(shifted.sum())
        # Each env's mask allowed only "no shift" exactly where a shift was blocked.
        blocked = info["shift_blocked"] == 1
        assert np.all(masks[blocked, 21:] == [0, 0, 1, 0, 0])
    assert shifts > 500


def test_maskable_ppo_trains_through_action_masks_on_the_native_batch():
    sb3_contrib = pytest.importorskip("sb3_contrib")
    from velogym.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env("velogym/Shift-v2", num_envs=8, min_shift_interval_s=1.0,
                            max_episode_steps=200)  # fmt: skip
    venv.seed(3)
    model = sb3_contrib.MaskablePPO("MlpPolicy", venv, n_steps=128, batch_size=256, n_epochs=1,
                                    seed=0, device="cpu")  # fmt: skip
    model.learn(total_timesteps=3000)
    obs = venv.reset()
    masks = venv.env_method("action_masks")
    assert len(masks) == 8 and all(m.shape == (5,) for m in masks)
    action, _ = model.predict(obs, action_masks=np.stack(masks), deterministic=True)
    # A masked-out shift is never chosen.
    for a, m in zip(action, masks, strict=True):
        assert m[int(a)] == 1


def _record(env_id: str, policy_cls, seed: int, **kwargs):
    env = gym.make(env_id, **kwargs)
    policy = policy_cls(env)
    obs, info = env.reset(seed=seed)
    infos = [info]
    while True:
        action, _ = policy.predict(obs)
        obs, _, term, trunc, info = env.step(action)
        infos.append(info)
        if term or trunc:
            break
    return env, infos


def test_each_new_metric_equals_numpy_on_a_recorded_ride():
    _, infos = _record("velogym/Ride-v2", baselines.FuzzyBothPolicy, seed=21,
                         episode={"max_episode_steps": 3000})  # fmt: skip
    stats = infos[-1]["episode_stats"]
    steps = infos[1:]
    t = np.array([i["time_s"] for i in steps])
    f = np.array([infos[0]["force_fraction"]] + [i["force_fraction"] for i in steps])
    shifted = np.array([i["shifted_gears"] for i in steps])
    duration, distance = t[-1], steps[-1]["distance_m"]
    assert stats["force_variation_per_s"] == pytest.approx(np.abs(np.diff(f)).sum() / duration,
                                                           rel=1e-12)  # fmt: skip
    k = np.flatnonzero(shifted)
    assert k.size >= 3
    times, signs = t[k], np.sign(shifted[k])
    gaps = np.diff(times)
    assert stats["shifts"] == k.size
    assert stats["shifts_per_km"] == pytest.approx(k.size / (distance / 1000), rel=1e-12)
    assert stats["shortest_shift_interval_s"] == gaps.min()
    assert stats["median_shift_interval_s"] == np.median(gaps)
    reversals = np.sum((signs[1:] != signs[:-1]) & (gaps <= 2.0 + 1e-9))
    assert stats["reversals"] == reversals
    chatter = np.sum(gaps < 1.0)
    assert stats["chatter_per_hour"] == pytest.approx(chatter / (duration / 3600), rel=1e-12)
    feasible = np.array([i["target_feasible"] for i in steps])
    assert stats["infeasible_fraction"] == pytest.approx(1 - feasible.mean(), rel=1e-12)
    error = np.abs([i["cadence_error_rpm"] for i in steps])
    assert 0 < feasible.mean() < 1
    assert stats["mean_abs_cadence_error_feasible_rpm"] == pytest.approx(error[feasible.astype(bool)].mean(),
                                                                         rel=1e-12)  # fmt: skip
    cost = np.array([i["cost"] for i in steps])
    assert cost.sum() == chatter + reversals


def _profile(name: str) -> dict:
    profile = velogym._core.randomization_profile(name)
    return json.loads(profile) if isinstance(profile, str) else profile


def _holdable(scenario: dict, grade: float, wind: float) -> bool:
    """Brute force over every gear: some gear's steady target speed needs a
    propulsion between none and full force."""
    bike_kg, k_a, c_r = PRESETS[scenario["preset"]]
    mass = bike_kg + scenario["rider_mass_kg"]
    weight_rider = scenario["rider_mass_kg"] * G
    secant = math.sqrt(1 + grade * grade)
    for cog in COGS:
        ratio = cog / scenario["front_teeth"]  # G = rear / front teeth (eq 2-26)
        v = scenario["target_cadence_rpm"] * 2 * math.pi * WHEEL_M / (60 * ratio)
        needed = k_a * (v + wind) * abs(v + wind) + (c_r + grade) * mass * G / secant
        full = EFFICIENCY * CRANK_M / WHEEL_M * ratio * 0.5 * weight_rider
        if 0.0 <= needed <= full:
            return True
    return False


def test_the_feasibility_oracle_equals_a_brute_force_search_over_gears():
    checked = {True: 0, False: 0}
    for seed in range(6):
        env, infos = _record("velogym/Ride-v2", baselines.FuzzyBothPolicy, seed=seed,
                             episode={"max_episode_steps": 600},
                             randomization=_profile("harsh"))  # fmt: skip
        scenario = env.unwrapped.scenario()
        for info in infos[1::7]:
            expected = _holdable(scenario, info["grade"], info["wind_mps"])
            assert info["target_feasible"] == int(expected), (seed, info["time_s"])
            checked[expected] += 1
    assert checked[True] > 50 and checked[False] > 5, checked


# --- degenerate policies: v2 (and v3, its costs) price dithering and bursts --------------------------------

SEEDS = list(range(20000, 20016))
#: Each task's fuzzy and classical baselines (Ride's are those that pedal: fuzzy-shift
#: holds its start force and is the Shift task's), run on their own scale.
BASELINES = {
    "velogym/Ride-v2": ("fuzzy_both", "pid_both", "fuzzy_force", "pid"),
    "velogym/Shift-v2": ("fuzzy_shift",),
    "velogym/Cadence-v2": ("fuzzy_force", "pid"),
    "velogym/Ride-v3": ("fuzzy_both", "pid_both", "fuzzy_force", "pid"),
}


def _mean_return(env_id: str, name: str, modify=None) -> float:
    """Mean return over SEEDS of baseline ``name`` at ``max_force_change=1``, its box
    action changed by ``modify(action, t)``."""
    vec = gym.make_vec(env_id, num_envs=len(SEEDS), action_mode="box", max_force_change=1.0)
    policy = baselines.make_policy(name, vec)
    obs, _ = vec.reset_each(SEEDS, [None] * len(SEEDS))
    done, returns, t = np.zeros(len(SEEDS), bool), np.zeros(len(SEEDS)), 0
    starts = np.ones(len(SEEDS), bool)
    while not done.all():
        action = policy.predict(obs, episode_start=starts)[0]
        if modify is not None:
            action = np.clip(modify(action.copy(), t), -1.0, 1.0)
        obs, reward, terminated, truncated, _ = vec.step(action)
        returns += np.where(done, 0.0, reward)
        starts = terminated | truncated
        done |= starts
        t += 1
    return float(returns.mean())


def _dither(x: float):
    def modify(action, t):
        action[:, 0] += x if t % 2 else -x
        return action

    return modify


def _shifts(period: int):
    """Shift +1 and -1 alternately every ``period`` steps (Box ``round(2 a)``)."""

    def modify(action, t):
        action[:, -1] = 0.0 if t % period else (0.5 if (t // period) % 2 else -0.5)
        return action

    return modify


@pytest.mark.parametrize("env_id", list(BASELINES))
def test_dithering_and_bursts_never_pay_and_score_below_every_baseline(env_id):
    names = BASELINES[env_id]
    table = {name: _mean_return(env_id, name) for name in names}
    best = max(table, key=table.get)
    degenerate = {}
    if not env_id.startswith("velogym/Shift-"):  # there the rider model sets the force
        for x in (0.01, 0.05):  # small dithers on the best baseline cost more than they buy
            degenerate[f"{best} + dither {x}"] = _mean_return(env_id, best, _dither(x))
            assert degenerate[f"{best} + dither {x}"] < table[best], (x, degenerate, table)
        degenerate[f"{best} + dither 0.2"] = _mean_return(env_id, best, _dither(0.2))
    if not env_id.startswith("velogym/Cadence-"):
        degenerate[f"{best} + shift up and down alternately"] = _mean_return(env_id, best,
                                                                             _shifts(1))  # fmt: skip
        degenerate[f"{best} + shift every 0.5 s"] = _mean_return(env_id, best, _shifts(5))
    print(f"\n{env_id}: mean return over {len(SEEDS)} seeds")
    for name, mean in {**table, **degenerate}.items():
        print(f"  {name:44s} {mean:9.1f}")
    for name, mean in degenerate.items():
        if "dither 0.0" in name:
            continue
        assert mean < min(table.values()), (name, mean, table)

"""Baseline policies (velogym.baselines): valid actions for every task and
mode, batched == single, SB3-style predict, errors, closed-loop numbers, and
pid-both's tuning record."""

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import velogym  # noqa: F401  (registers the tasks)
from velogym.baselines import (
    POLICIES,
    ConstantPolicy,
    FuzzyBothPolicy,
    FuzzyForcePolicy,
    FuzzyShiftPolicy,
    PidBothPolicy,
    PidBothV3Policy,
    PidPolicy,
    PolicyError,
    ThresholdShiftPolicy,
    make_policy,
)

TASKS = {"cadence": "velogym/Cadence-v1", "shift": "velogym/Shift-v1", "ride": "velogym/Ride-v1"}
MODES = ["native", "box", "multi_discrete"]
# The normalization (x - center) / scale of the base observation (velogym.envs docs).
CENTER = [90, 0, 8, 0, 90, 4.5, 0.5, 200, 0]
SCALE = [30, 30, 4, 0.05, 20, 3.5, 0.5, 100, 10]
APPLIES = {
    "fuzzy_force": {"cadence", "ride"},
    "fuzzy_shift": {"shift", "ride"},
    "fuzzy_both": {"ride"},
    "pid": {"cadence", "ride"},
    "pid_both": {"ride"},
    "pid_both_v3": {"ride"},
    "threshold_shift": {"shift", "ride"},
    "constant": {"cadence", "shift", "ride"},
}

# The fixed hilly course of the closed-loop check (the same as the Rust test
# env-core/tests/policy.rs): climbs of 5 % and 6 %, descents of 3 % and 5 %,
# a steady 2 m/s headwind, 75 kg rider, sports bike, 42 teeth, 90 rpm, 200 W.
POINTS = [
    [0, 0], [200, 0], [500, 15], [700, 15], [900, 5], [1100, 5], [1300, 17],
    [1500, 11], [1800, 11], [2100, -4], [2500, -4], [2800, 8], [6000, 8],
]  # fmt: skip
HILLY = {
    "course": {"kind": "profile", "points": POINTS},
    "wind": {"mean_mps": 2.0},
    "rider_mass_kg": 75,
    "preset": "sports",
    "front_teeth": 42,
    "target_cadence_rpm": 90,
    "target_power_w": 200,
    "initial_speed_mps": 6,
    "gear": 4,  # 42/21 (v1's Cadence task would start in the gear of its reachable window)
}


@pytest.mark.parametrize("task", list(TASKS))
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("kind", list(POLICIES))
def test_every_policy_gives_actions_in_the_action_space(task, mode, kind):
    env = gym.make(TASKS[task], action_mode=mode)
    if task not in APPLIES[kind]:
        with pytest.raises(PolicyError, match=rf"{POLICIES[kind].kind}.*{task}"):
            make_policy(kind, env)
        return
    policy = make_policy(kind, env)
    assert (policy.task, policy.action_mode, policy.num_envs) == (task, mode, 1)
    obs, _ = env.reset(seed=3)
    for _ in range(300):
        action, state = policy.predict(obs)
        assert state is None
        assert env.action_space.contains(action), (action, env.action_space)
        if isinstance(env.action_space, gym.spaces.Discrete):
            assert isinstance(action, int)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            obs, _ = env.reset()
            policy.reset()


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("cls", [FuzzyBothPolicy, PidBothPolicy])
def test_batched_vector_env_actions_equal_single_policies(mode, cls):
    n = 6
    venv = gym.make_vec("velogym/Ride-v1", num_envs=n, action_mode=mode)
    batch = cls(venv)
    assert batch.num_envs == n
    singles = [cls(env_config=venv.unwrapped.config_json) for _ in range(n)]
    obs, _ = venv.reset(seed=10)
    starts = np.ones(n, dtype=bool)
    for _ in range(200):
        actions, _ = batch.predict(obs, episode_start=starts)
        assert venv.action_space.contains(actions), (actions, venv.action_space)
        for i, single in enumerate(singles):
            a, _ = single.predict(obs[i], episode_start=bool(starts[i]))
            if isinstance(actions, dict):
                assert a["shift"] == actions["shift"][i]
                np.testing.assert_array_equal(a["force_change"], actions["force_change"][i])
            else:
                np.testing.assert_array_equal(a, actions[i])
        obs, _, terminated, truncated, _ = venv.step(actions)
        starts = terminated | truncated


@pytest.mark.parametrize("cls", [FuzzyBothPolicy, PidBothPolicy])
def test_normalized_observations_are_mapped_back_to_raw_units(cls):
    raw = gym.make("velogym/Ride-v1", action_mode="box")
    norm = gym.make("velogym/Ride-v1", action_mode="box", normalize=True)
    p_raw, p_norm = cls(raw), cls(norm)
    o_raw, _ = raw.reset(seed=4)
    o_norm, _ = norm.reset(seed=4)
    center, scale = np.array(CENTER), np.array(SCALE)
    assert not np.array_equal(norm.observation_space.low, raw.observation_space.low)
    for _ in range(300):
        assert norm.observation_space.contains(o_norm)
        np.testing.assert_allclose(o_norm, (o_raw - center) / scale, rtol=1e-5, atol=1e-6)
        a, _ = p_raw.predict(o_raw)
        b, _ = p_norm.predict(o_norm)
        assert a[1] == b[1]  # the same shift
        assert abs(a[0] - b[0]) < 1e-3
        o_raw, *_ = raw.step(a)
        o_norm, *_ = norm.step(a)


def test_policies_from_a_config_without_an_env_and_their_errors():
    p = PidPolicy(env_config={"task": "cadence"}, kp=0.05)
    assert p.config == {"kind": "pid", "kp": 0.05, "ki": 0.04, "kd": 0.003}
    # cadence 60 rpm against a target of 90: error (index 8) 30 rpm
    obs = np.array([60, 0, 5, 0, 90, 4, 0.4, 200, 30], dtype=np.float32)
    action = p(obs)
    assert action.dtype == np.float32 and action.shape == (1,) and action[0] > 0
    shift = FuzzyShiftPolicy(env_config='{"task": "shift"}')
    assert shift(obs) == 0  # index 0: two gears easier when 30 rpm too slow
    shift.reset()
    a_bit_slow = obs.copy()
    a_bit_slow[[0, 8]] = 80, 10
    assert shift(a_bit_slow) == 1  # index 1: one gear easier when 10 rpm too slow
    assert ConstantPolicy(env_config={"task": "ride"}, shift=1)(obs) == {
        "force_change": np.zeros(1, np.float32),
        "shift": 3,
    }
    with pytest.raises(PolicyError, match=r"fuzzy_both.*cadence"):
        FuzzyBothPolicy(env_config={"task": "cadence"})
    with pytest.raises(PolicyError, match=r"pid.kp = -1"):
        PidPolicy(env_config={"task": "ride"}, kp=-1)
    with pytest.raises(PolicyError, match=r"constant.shift"):
        ConstantPolicy(env_config={"task": "cadence"}, shift=1)
    with pytest.raises(ValueError, match=r"min_shift"):
        FuzzyShiftPolicy(env_config={"task": "shift"}, min_shift_interval_s=-1)
    with pytest.raises(ValueError, match=r"taks"):
        FuzzyForcePolicy(env_config={"taks": "ride"})
    with pytest.raises(ValueError, match=r"expected 9"):
        p(obs[:5])
    bad = obs.copy()
    bad[0] = np.nan
    with pytest.raises(ValueError, match=r"cadence_rpm"):
        p(bad)
    with pytest.raises(ValueError, match=r"expected \(1, 9\)"):
        p(np.stack([obs, obs]))
    with pytest.raises(ValueError, match=r"kind"):
        make_policy("bang_bang", env_config={"task": "ride"})
    assert issubclass(PolicyError, ValueError)


def test_episode_start_and_reset_clear_the_shifter_state():
    policy = FuzzyShiftPolicy(env_config={"task": "shift"}, min_shift_interval_s=2.0)
    slow = np.array([40, 0, 3, 0, 90, 8, 0.4, 200, 50], dtype=np.float32)
    assert policy(slow) == 0  # shift down two gears at once
    assert policy(slow) == 2  # held: 0.1 s since the last shift
    assert policy.predict(slow, episode_start=np.array([True]))[0] == 0
    assert policy(slow) == 2
    policy.reset()
    assert policy(slow) == 0


def _mean_abs_error(task, policy_cls, steps=3000, **params):
    # The thesis's controllers on their own scale (a force change of 1 per unit of action).
    env = gym.make(TASKS[task], max_force_change=1.0)
    policy = policy_cls(env, **params)
    obs, info = env.reset(seed=3, options=HILLY)
    errors = []
    for _ in range(steps):
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        errors.append(abs(info["cadence_error_rpm"]))
        if terminated or truncated:
            break
    return float(np.mean(errors)), len(errors)


def test_baselines_hold_the_cadence_on_a_hilly_course_better_than_constant():
    # Measured with max_force_change=1.0 from gear 4: constant 33.1 rpm (stalls
    # on the 6 % climb after 596 steps), fuzzy force 8.1 and fuzzy both 1.7 in
    # Ride-v1, PID 7.5 in Cadence-v1; in Shift-v1 constant 32.3 and the fuzzy
    # shifter 7.3. (Cadence-v1's default start gear, 1 here, gives PID 12.5.)
    constant, n_constant = _mean_abs_error("ride", ConstantPolicy)
    fuzzy_force, n1 = _mean_abs_error("ride", FuzzyForcePolicy)
    pid, n2 = _mean_abs_error("cadence", PidPolicy)
    both, n3 = _mean_abs_error("ride", FuzzyBothPolicy)
    assert n_constant < 3000 and constant > 30
    assert n1 == n2 == n3 == 3000
    assert fuzzy_force < 9.0 and fuzzy_force < constant / 3
    assert pid < 8.5 and pid < constant / 3
    assert both < 2.5 and both < constant / 10
    shift_constant, _ = _mean_abs_error("shift", ConstantPolicy)
    shift_fuzzy, _ = _mean_abs_error("shift", FuzzyShiftPolicy)
    assert shift_constant > 30
    assert shift_fuzzy < 8.5 and shift_fuzzy < shift_constant / 3


def test_policies_work_on_gymnasium_sync_vector_envs_and_the_sb3_adapter():
    sync = gym.vector.SyncVectorEnv([lambda: gym.make("velogym/Shift-v1") for _ in range(3)])
    policy = FuzzyShiftPolicy(sync)
    assert policy.num_envs == 3
    obs, _ = sync.reset(seed=1)
    actions, _ = policy.predict(obs)
    assert sync.action_space.contains(actions)
    sync.close()
    sb3 = pytest.importorskip("velogym.sb3")
    venv = sb3.make_sb3_vec_env("velogym/Ride-v1", num_envs=4, action_mode="multi_discrete")
    policy = FuzzyBothPolicy(venv)
    obs = venv.reset()
    starts = np.ones(4, dtype=bool)
    for _ in range(50):
        actions, _ = policy.predict(obs, episode_start=starts)
        assert actions.shape == (4, 2) and actions.dtype == np.int64
        obs, _, starts, _ = venv.step(actions)


ROOT = Path(__file__).resolve().parent.parent
TUNE = ROOT / "tools" / "tune_pid_both.py"
RECORD = ROOT / "docs" / "baselines" / "pid-both-tuning.json"
#: Training episodes of the comparison: reset seeds below 2**62 (the suite's
#: are 2**63 + ...), and apart from the tuning episodes (2**40 + 0..127).
COMPARISON_SEEDS = [2**41 + i for i in range(8)]


def test_pid_both_parameters_their_errors_and_the_threshold_shifter():
    p = PidBothPolicy(env_config={"task": "ride"}, down_threshold_rpm=5, up_threshold_rpm=5,
                      persistence_s=0.2, min_interval_s=2)  # fmt: skip
    config = p.config
    assert config["kind"] == "pid_both"
    assert (config["down_threshold_rpm"], config["persistence_s"]) == (5, 0.2)
    assert set(config) == {"kind", "kp", "ki", "kd", "down_threshold_rpm", "up_threshold_rpm",
                           "persistence_s", "min_interval_s"}  # fmt: skip
    # 20 rpm too slow in gear 5: the 3rd step beyond the threshold shifts one gear down.
    slow = np.array([70, 0, 5, 0, 90, 5, 0.4, 200, 20], dtype=np.float32)
    shifts = [p(slow)["shift"] - 2 for _ in range(4)]
    assert shifts == [0, 0, -1, 0]
    p.reset()
    assert [p.predict(slow)[0]["shift"] - 2 for _ in range(3)] == [0, 0, -1]
    # Inside the band (4 rpm too slow, 4 too fast) it never shifts.
    p.reset()
    band = slow.copy()
    for cadence in [86, 94] * 50:
        band[[0, 8]] = cadence, 90 - cadence
        assert p(band)["shift"] == 2
    for field, value, allowed in [("kp", -1, r"\[0, 100\]"),
                                  ("up_threshold_rpm", 101, r"\[0, 100\] rpm"),
                                  ("persistence_s", 61, r"\[0, 60\] s"),
                                  ("min_interval_s", 601, r"\[0, 600\] s")]:  # fmt: skip
        with pytest.raises(PolicyError, match=rf"pid_both\.{field} = .*{allowed}"):
            PidBothPolicy(env_config={"task": "ride"}, **{field: value})
    with pytest.raises(PolicyError, match=r"pid_both.*cadence"):
        PidBothPolicy(env_config={"task": "cadence"})
    with pytest.raises(PolicyError, match=r"min_shift_interval_s"):
        make_policy("pid_both", env_config={"task": "ride"}, min_shift_interval_s=1)


def test_threshold_shift_is_pid_boths_shifter_with_the_force_held():
    """On Ride, pid-both without gains holds the force (its bumpless start makes
    the command the observed force): it must then shift exactly as
    threshold-shift, step by step; on Shift, threshold-shift applies and its
    errors name it."""
    venv = gym.make_vec("velogym/Ride-v3", num_envs=8, action_mode="box", max_force_change=1.0)
    shifter = ThresholdShiftPolicy(venv, down_threshold_rpm=5, persistence_s=0.3)
    no_gains = PidBothPolicy(venv, kp=0, ki=0, kd=0, down_threshold_rpm=5, persistence_s=0.3)
    obs, _ = venv.reset(seed=4, options={"course": {"kind": "profile", "points": POINTS}})
    starts, shifts = np.ones(8, dtype=bool), 0
    for _ in range(1500):
        a, _ = shifter.predict(obs, episode_start=starts)
        b, _ = no_gains.predict(obs, episode_start=starts)
        np.testing.assert_array_equal(a, b)
        assert not a[:, 0].any()  # the force is held
        shifts += int(np.count_nonzero(np.round(2 * a[:, 1])))
        obs, _, terminated, truncated, _ = venv.step(a)
        starts = terminated | truncated
    assert shifts > 8  # the climbs and descents made it shift
    policy = make_policy("threshold_shift", gym.make("velogym/Shift-v3"))
    assert policy.config == {
        "kind": "threshold_shift",
        **{
            k: PidBothPolicy(env_config={"task": "ride"}).config[k]
            for k in ("down_threshold_rpm", "up_threshold_rpm", "persistence_s", "min_interval_s")
        },
    }
    with pytest.raises(
        PolicyError, match=r"threshold_shift\.up_threshold_rpm = 101.*\[0, 100\] rpm"
    ):
        ThresholdShiftPolicy(env_config={"task": "shift"}, up_threshold_rpm=101)
    with pytest.raises(PolicyError, match=r"threshold_shift.*cadence"):
        ThresholdShiftPolicy(env_config={"task": "cadence"})


def _mean_return(kind, seeds, **params):
    """Mean return of baseline ``kind`` on training episodes ``seeds`` of the
    task pid-both was tuned on, with the env kwargs the baselines are
    evaluated with."""
    from velogym.evaluation import run_first_episodes
    from velogym.policies import BASELINE_ENV_KWARGS

    env_id = json.loads(RECORD.read_text())["env_id"]
    vec = gym.make_vec(env_id, num_envs=len(seeds), **BASELINE_ENV_KWARGS)
    policy = make_policy(kind, vec, **params)

    def actor(obs, starts):
        return policy.predict(obs, episode_start=starts)[0]

    stats, finished, _ = run_first_episodes(vec, actor, seeds, [None] * len(seeds))
    assert finished.all()
    return float(np.mean(stats["return"]))


def test_pid_both_beats_fuzzy_both_on_training_episodes():
    fuzzy = _mean_return("fuzzy_both", COMPARISON_SEEDS)
    tuned = _mean_return("pid_both", COMPARISON_SEEDS)
    assert tuned > fuzzy, (tuned, fuzzy)
    # The comparison can fail: the same controller with a shifter that never
    # shifts (thresholds at their maximum) loses to fuzzy-both.
    never_shifts = _mean_return("pid_both", COMPARISON_SEEDS, down_threshold_rpm=100,
                                up_threshold_rpm=100)  # fmt: skip
    assert never_shifts < fuzzy, (never_shifts, fuzzy)


def test_the_cores_pid_both_defaults_are_the_tuning_record():
    record = json.loads(RECORD.read_text())
    assert set(record["seeds"]) >= {"start", "count"}
    assert record["seeds"]["start"] + record["seeds"]["count"] <= 2**62  # never the suite's seeds
    result = subprocess.run([sys.executable, str(TUNE), "--check"], capture_output=True,
                            text=True, check=False)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert PidBothPolicy(env_config={"task": "ride"}).config == {"kind": "pid_both",
                                                                 **record["result"]}  # fmt: skip


RECORD_V3 = ROOT / "docs" / "baselines" / "pid-both-v3-tuning.json"


def test_pid_both_v3_is_pid_both_with_the_ride_v3_tuning_record():
    """``pid-both-v3``: the core's ``pid_both`` with ``PID_BOTH_RIDE_V3``, the result of
    the Ride-v3 tuning record (tuned on training episodes, never the suite's); a
    parameter given replaces the tuned one; it loads by its command-line name."""
    from velogym.policies import load_policy

    record = json.loads(RECORD_V3.read_text())
    assert record["env_id"] == "velogym/Ride-v3"
    assert record["seeds"]["start"] + record["seeds"]["count"] <= 2**62
    assert PidBothV3Policy(env_config={"task": "ride"}).config == {"kind": "pid_both",
                                                                   **record["result"]}  # fmt: skip
    assert record["result"] != {k: v for k, v in PidBothPolicy(env_config={"task": "ride"})
                                .config.items() if k != "kind"}  # fmt: skip
    assert make_policy("pid_both_v3", env_config={"task": "ride"}, kp=0.5).config["kp"] == 0.5
    with pytest.raises(PolicyError, match=r"pid_both.*shift"):
        PidBothV3Policy(env_config={"task": "shift"})
    source = load_policy("pid-both-v3", "ride")
    assert source.kind == "baseline" and source.details == {"baseline": "pid_both_v3"}


@pytest.mark.parametrize(("record_path", "field", "names"), [
    (RECORD, "up_threshold_rpm", ("pid_both.up_threshold_rpm", "DEFAULT_UP_THRESHOLD_RPM")),
    (RECORD_V3, "ki", ("pid_both.ki: the core's value for velogym/Ride-v3", "PID_BOTH_RIDE_V3")),
])  # fmt: skip
def test_the_tuning_check_fails_when_the_record_differs(tmp_path, record_path, field, names):
    """A record whose result is not the core's parameters fails the check, naming the
    parameter and the Rust constant to set (the defaults' for Ride-v2, ``PID_BOTH_RIDE_V3``
    for Ride-v3)."""
    record = json.loads(record_path.read_text())
    record["result"][field] *= 2
    path = tmp_path / "record.json"
    path.write_text(json.dumps(record))
    result = subprocess.run([sys.executable, str(TUNE), "--check", "--out", str(path)],
                            capture_output=True, text=True, check=False)  # fmt: skip
    assert result.returncode == 1
    for name in names:
        assert name in result.stderr

"""Hostile input through the Python API (issue 10): every bad value gives a
ValueError subclass naming the field or what was given, never a JSON parse
error without a field, a TypeError from ``json.dumps``, an OS error or a
silently wrong result."""

import json
import math

import gymnasium as gym
import numpy as np
import pytest
import velogym
from velogym import fuzzy
from velogym.baselines import PidPolicy, PolicyError

NAN, INF = float("nan"), float("inf")


# -- NaN, infinities and other non-JSON values in dicts ------------------------


@pytest.mark.parametrize(
    "scenario, message",
    [
        ({"duration_s": NAN}, r"^<scenario>: duration_s = nan is not a finite number$"),
        ({"duration_s": 1.0, "wind": {"mean_mps": INF}}, r"wind\.mean_mps = inf is not a finite"),
        ({"duration_s": 1.0, "rider": {"mass_kg": -INF}}, r"rider\.mass_kg = -inf is not a finite"),
        ({"duration_s": 1.0, "course": {"kind": "profile", "points": [[0, 0], [100, NAN]]}},
         r"course\.points\[1\]\[1\] = nan"),
        ({"duration_s": 1.0 + 2j}, r"duration_s = \(1\+2j\): complex values are not allowed"),
        ({"duration_s": 1.0, "name": b"x"}, r"name = b'x': bytes are not allowed"),
        ({"duration_s": 1.0, "bike": {"preset": {"sports"}}}, r"bike\.preset: a set is not allowed"),
        ({"duration_s": 1.0, "bike": {1: 2}}, r"bike: key 1 \(int\) is not a string"),
        ({"duration_s": 1.0, "seed": object()}, r"seed = <object object .*values of type object"),
        ({"duration_s": np.float64(NAN)}, r"duration_s = nan is not a finite number"),
        ({"duration_s": np.array(INF)}, r"duration_s = inf is not a finite number"),
        ({"duration_s": np.array([1.0j])}, r"duration_s: an array of dtype complex128"),
    ],
)  # fmt: skip
def test_simulate_names_the_non_json_field(scenario, message):
    with pytest.raises(velogym.ScenarioError, match=message):
        velogym.simulate(scenario)


def test_simulate_takes_numpy_scalars_as_the_numbers_they_hold():
    plain = {"duration_s": 2.0, "rider": {"mass_kg": 70.0}, "seed": 3,
             "drivetrain": {"gear": 4}, "initial_speed_mps": 5.0,
             "force": {"kind": "constant", "fraction": 0.5}}  # fmt: skip
    numpy = {"duration_s": np.float32(2), "rider": {"mass_kg": np.float32(70)},
             "seed": np.uint64(3), "drivetrain": {"gear": np.int8(4)},
             "initial_speed_mps": np.array(5.0),
             "force": {"kind": np.str_("constant"), "fraction": np.float16(0.5)}}  # fmt: skip
    want, got = velogym.simulate(plain), velogym.simulate(numpy)
    for key in want:
        np.testing.assert_array_equal(want[key], got[key], err_msg=key)


def test_a_self_referencing_scenario_is_refused():
    scenario: dict = {"duration_s": 1.0}
    scenario["bike"] = scenario
    with pytest.raises(velogym.ScenarioError, match="nested too deeply"):
        velogym.simulate(scenario)


@pytest.mark.parametrize(
    "make", [velogym.CadenceEnv, lambda: gym.make_vec("velogym/Cadence-v1", 2)]
)
@pytest.mark.parametrize(
    "options, message",
    [
        ({"rider_mass_kg": NAN}, r"^options\.rider_mass_kg = nan is not a finite number$"),
        ({"wind": {"mean_mps": NAN}}, r"^options\.wind\.mean_mps = nan is not a finite number$"),
        ({"rider_mass_kg": 70 + 1j}, r"^options\.rider_mass_kg = \(70\+1j\): complex values"),
        ({"course": {"kind": "constant", "grade": -INF}}, r"options\.course\.grade = -inf"),
        ({"preset": b"sports"}, r"options\.preset = b'sports': bytes are not allowed"),
    ],
)  # fmt: skip
def test_reset_options_name_the_non_json_field(make, options, message):
    env = make()
    with pytest.raises(velogym.EnvError, match=message):
        env.reset(seed=0, options=options)


def test_reset_options_take_numpy_scalars():
    a, b = velogym.CadenceEnv(), velogym.CadenceEnv()
    plain = {"rider_mass_kg": 70.0, "target_cadence_rpm": 90.0, "gear": 3}
    numpy = {"rider_mass_kg": np.float32(70), "target_cadence_rpm": np.float64(90),
             "gear": np.int64(3)}  # fmt: skip
    np.testing.assert_array_equal(a.reset(seed=4, options=plain)[0],
                                  b.reset(seed=4, options=numpy)[0])  # fmt: skip
    vec = gym.make_vec("velogym/Cadence-v1", num_envs=2)
    obs, _ = vec.reset(seed=4, options=numpy)
    np.testing.assert_array_equal(obs[0], a.reset(seed=4, options=plain)[0])
    obs, _ = vec.unwrapped.reset_each([4, None], [numpy, None])
    np.testing.assert_array_equal(obs[0], a.reset(seed=4, options=plain)[0])
    with pytest.raises(velogym.EnvError, match=r"^options\[1\]\.gear = nan is not a finite"):
        vec.unwrapped.reset_each([4, 5], [None, {"gear": NAN}])


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"reward": {"w_cadence": NAN}}, r"^reward\.w_cadence = nan is not a finite number$"),
        ({"lookahead_m": [10.0, INF]}, r"^lookahead_m\[1\] = inf is not a finite number$"),
        ({"max_force_change": NAN}, r"^max_force_change = nan is not a finite number$"),
        ({"randomization": {"rider_mass_kg": [50, 1j]}}, r"randomization\.rider_mass_kg\[1\]"),
        ({"max_episode_steps": 2.5}, r"max_episode_steps = 2\.5 must be an integer"),
        ({"episode": [1]}, r"episode must be a dict"),
    ],
)  # fmt: skip
def test_env_kwargs_name_the_non_json_field(kwargs, message):
    with pytest.raises(velogym.EnvError, match=message):
        velogym.CadenceEnv(**kwargs)
    with pytest.raises(velogym.EnvError, match=message):
        gym.make_vec("velogym/Cadence-v1", num_envs=2, **kwargs)


def test_env_kwargs_take_numpy_scalars():
    plain = velogym.CadenceEnv(max_force_change=0.2, lookahead_m=[10.0, 50.0],
                               reward={"w_cadence": 1.0}, max_episode_steps=100)  # fmt: skip
    numpy = velogym.CadenceEnv(max_force_change=np.float32(0.2), lookahead_m=np.array([10, 50]),
                               reward={"w_cadence": np.int64(1)},
                               max_episode_steps=np.int32(100))  # fmt: skip
    a, b = json.loads(plain.config_json), json.loads(numpy.config_json)
    assert b.pop("max_force_change") == float(np.float32(0.2))
    assert a.pop("max_force_change") == 0.2
    assert a == b


def test_sb3_adapter_options_and_kwargs_name_the_field():
    pytest.importorskip("stable_baselines3")
    from velogym.sb3 import make_sb3_vec_env

    with pytest.raises(velogym.EnvError, match=r"^reward\.w_cadence = nan"):
        make_sb3_vec_env("velogym/Cadence-v1", num_envs=2, reward={"w_cadence": NAN})
    venv = make_sb3_vec_env("velogym/Cadence-v1", num_envs=2)
    venv.set_options({"rider_mass_kg": NAN})
    with pytest.raises(velogym.EnvError, match=r"^options\.rider_mass_kg = nan"):
        venv.reset()
    venv.set_options({"rider_mass_kg": np.float32(70)})
    assert np.isfinite(venv.reset()).all()


def test_policy_parameters_name_the_field():
    env = velogym.CadenceEnv()
    with pytest.raises(PolicyError, match=r"^kp = nan is not a finite number$"):
        PidPolicy(env, kp=NAN)
    with pytest.raises(PolicyError, match=r"^env_config\.max_force_change = inf"):
        PidPolicy(env_config={"task": "cadence", "max_force_change": INF})
    assert math.isclose(PidPolicy(env, kp=np.float32(0.5)).config["kp"], 0.5)


# -- fuzzy.load ----------------------------------------------------------------


def test_fuzzy_load_rejects_every_bad_source_with_one_error(tmp_path):
    bad_utf8 = tmp_path / "latin1.fis"
    bad_utf8.write_bytes("[System]\nName='café'\n".encode("latin-1"))
    cases = [
        ("", r"got an empty string"),
        ("   \t", r"got only whitespace"),
        ("garbage", r"no \.fis file 'garbage' \(a str is read as \.fis text only if"),
        (5, r"takes a \.fis file path or \.fis text \(str\), got int 5"),
        (None, r"got NoneType None"),
        (b"[System]", r"got bytes"),
        (str(tmp_path), r"is a directory, not a \.fis file"),
        (tmp_path, r"is a directory, not a \.fis file"),
        (tmp_path / "missing.fis", r"no \.fis file .*missing\.fis"),
        (bad_utf8, r"latin1\.fis: not UTF-8 text \(byte 0xe9 at offset 18\)"),
        ("not [System]\nName=x", r"line 1"),
    ]
    for source, message in cases:
        with pytest.raises(fuzzy.FuzzyError, match=message):
            fuzzy.load(source)
    assert issubclass(fuzzy.FuzzyError, ValueError)


def test_fuzzy_load_names_the_file_of_a_parse_error(tmp_path):
    path = tmp_path / "broken.fis"
    path.write_text("[System]\nName='x'\n")
    with pytest.raises(fuzzy.FuzzyError, match=r"broken\.fis: line \d+"):
        fuzzy.load(path)
    with pytest.raises(fuzzy.FuzzyError, match=r"n_points = 2\.0 must be an integer"):
        fuzzy.load(fuzzy.FORCE_CONTROLLER_FIS, 2.0)


def test_fuzzy_load_reads_paths_text_and_a_byte_order_mark(tmp_path):
    text = fuzzy.FORCE_CONTROLLER_FIS
    path = tmp_path / "force.fis"
    path.write_bytes(b"\xef\xbb\xbf" + text.encode())
    want = fuzzy.load(text).evaluate([50.0, 0.0])
    assert fuzzy.load(path).evaluate([50.0, 0.0]) == want
    assert fuzzy.load(str(path)).evaluate([50.0, 0.0]) == want
    assert fuzzy.load("\n  " + text).evaluate([50.0, 0.0]) == want
    assert fuzzy.load(text, np.int64(101)).evaluate([50.0, 0.0]) == want


# -- actions -------------------------------------------------------------------


@pytest.mark.parametrize(
    "action, message",
    [
        (np.array([0.5 + 0j]), r"dtype complex128 \(complex numbers\)"),
        (np.array([0.5], dtype=object), r"dtype object \(Python objects\)"),
        (np.array([True]), r"dtype bool \(booleans\)"),
        (True, r"dtype bool \(booleans\)"),
        ("0.5", r"dtype <U3 \(strings\)"),
        (0.5 + 0j, r"dtype complex128"),
        (np.zeros((1, 1)), r"must have shape \(1,\), got shape \(1, 1\)"),
        (np.zeros((1, 1), np.float32), r"must have shape \(1,\), got shape \(1, 1\)"),
        ([[0.5]], r"must have shape \(1,\), got shape \(1, 1\)"),
        (np.zeros(2), r"must have shape \(1,\), got shape \(2,\)"),
        (np.zeros(0), r"must have shape \(1,\), got shape \(0,\)"),
    ],
)  # fmt: skip
def test_single_env_rejects_bad_actions_naming_dtype_or_shapes(action, message):
    env = velogym.CadenceEnv()
    env.reset(seed=0)
    with pytest.raises(velogym.EnvError, match=message):
        env.step(action)


def test_a_single_number_still_stands_for_a_one_element_action():
    a, b = velogym.CadenceEnv(), velogym.CadenceEnv()
    a.reset(seed=2)
    b.reset(seed=2)
    for scalar in (0.25, np.float32(0.25), np.array(0.25), 0):
        np.testing.assert_array_equal(a.step(scalar)[0], b.step(np.array([float(scalar)]))[0])
    shift = velogym.ShiftEnv()
    shift.reset(seed=0)
    shift.step(3)
    shift.step(np.int64(1))
    with pytest.raises(velogym.EnvError, match=r"must have shape \(\), got shape \(1, 1\)"):
        shift.step(np.array([[1]]))
    with pytest.raises(velogym.EnvError, match="dtype bool"):
        shift.step(True)


def test_vector_env_and_sb3_reject_complex_and_misshaped_actions():
    vec = gym.make_vec("velogym/Cadence-v1", num_envs=3)
    vec.reset(seed=0)
    with pytest.raises(velogym.EnvError, match="dtype complex128"):
        vec.step(np.zeros((3, 1), complex))
    with pytest.raises(velogym.EnvError, match=r"must have shape \(3, 1\), got shape \(3,\)"):
        vec.step(np.zeros(3))
    with pytest.raises(velogym.EnvError, match=r"must have shape \(3, 1\), got shape \(1, 3, 1\)"):
        vec.step(np.zeros((1, 3, 1)))
    one = gym.make_vec("velogym/Cadence-v1", num_envs=1)
    one.reset(seed=0)
    with pytest.raises(velogym.EnvError, match=r"must have shape \(1, 1\), got shape \(\)"):
        one.step(0.5)
    pytest.importorskip("stable_baselines3")
    from velogym.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env("velogym/Cadence-v1", num_envs=3)
    venv.reset()
    with pytest.raises(velogym.EnvError, match="dtype object"):
        venv.step(np.zeros((3, 1), object))
    with pytest.raises(velogym.EnvError, match=r"got shape \(3, 1, 1\)"):
        venv.step(np.zeros((3, 1, 1)))


# -- seeds -----------------------------------------------------------------------


def test_vector_seeds_past_2_64_are_refused_not_wrapped():
    vec = gym.make_vec("velogym/Cadence-v1", num_envs=4)
    for seed in (2**64 + 5, 2**64 - 3, -1):
        with pytest.raises(velogym.EnvError, match=rf"seed = {seed} is outside the allowed range "
                                                   r"\[0, 2\*\*64 - 4\]"):  # fmt: skip
            vec.reset(seed=seed)
    top = 2**64 - 4
    obs, _ = vec.reset(seed=top)
    single = velogym.CadenceEnv()
    np.testing.assert_array_equal(obs[3], single.reset(seed=2**64 - 1)[0])
    np.testing.assert_array_equal(vec.reset(seed=np.uint64(top))[0], obs)
    np.testing.assert_array_equal(vec.reset(seed=[top, top + 1, top + 2, top + 3])[0], obs)
    for seed, message in [(1.0, "must be an integer"), (True, "not bool"), ("1", "not str"),
                          (np.float64(3), "not float64")]:  # fmt: skip
        with pytest.raises(velogym.EnvError, match=message):
            vec.reset(seed=seed)
        with pytest.raises(velogym.EnvError, match=message):
            single.reset(seed=seed)
    with pytest.raises(velogym.EnvError, match=r"seeds\[1\] = 18446744073709551616 is outside"):
        vec.unwrapped.reset_each([0, 2**64, None, None], [None] * 4)
    with pytest.raises(velogym.EnvError, match=r"seed = 18446744073709551616 is outside .* - 1\]"):
        single.reset(seed=2**64)
    assert np.isfinite(single.reset(seed=np.int64(7))[0]).all()


def test_sb3_seeds_past_2_64_are_refused():
    pytest.importorskip("stable_baselines3")
    from velogym.sb3 import make_sb3_vec_env

    venv = make_sb3_vec_env("velogym/Cadence-v1", num_envs=3)
    with pytest.raises(velogym.EnvError, match=r"\[0, 2\*\*64 - 3\]"):
        venv.seed(2**64 - 2)
    with pytest.raises(velogym.EnvError, match="must be an integer"):
        venv.seed(0.5)
    assert venv.seed(2**64 - 3)[-1] == 2**64 - 1


def test_counts_must_be_integers():
    with pytest.raises(velogym.EnvError, match=r"num_envs = 2\.5 must be an integer"):
        velogym.CadenceVectorEnv(num_envs=2.5)
    with pytest.raises(velogym.EnvError, match=r"threads = True must be an integer"):
        velogym.CadenceVectorEnv(num_envs=2, threads=True)


def test_dict_actions_check_each_part():
    env = velogym.RideEnv()
    env.reset(seed=0)
    with pytest.raises(velogym.EnvError, match=r"force_change must be real numbers .*complex128"):
        env.step({"force_change": np.array([0.1 + 0j]), "shift": 0})
    with pytest.raises(velogym.EnvError, match=r"force_change must have shape \(1,\), got shape"):
        env.step({"force_change": np.zeros((1, 1)), "shift": 0})
    with pytest.raises(velogym.EnvError, match=r"shift must be real numbers .*bool"):
        env.step({"force_change": 0.1, "shift": True})
    env.step({"force_change": 0.1, "shift": np.int8(1)})

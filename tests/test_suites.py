"""Benchmark suites: the shipped standard-v1 suite, the loader, its errors."""

import dataclasses
import json
import math
import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import velogym
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from velogym import baselines, suites
from velogym.suites import Scenario, SuiteError

SUITE = "standard-v1"
SUITE_DIR = Path(suites.__file__).parent / SUITE
TASK_CLASS = {"cadence": "Cadence", "shift": "Shift", "ride": "Ride"}


def task_id(task: str) -> str:
    """The registered id of ``task`` with the highest version (v0 -> v1 rename)."""
    prefix = f"velogym/{TASK_CLASS[task]}-v"
    ids = [i for i in gym.registry if i.startswith(prefix)]
    assert ids, f"no environment registered for {prefix}*"
    return max(ids, key=lambda i: int(i[len(prefix) :]))


@pytest.fixture(scope="module")
def suite():
    return suites.load(SUITE)


# --- the shipped suite -----------------------------------------------------


def test_names_lists_the_shipped_suite():
    assert SUITE in suites.names()
    assert suites.names() == sorted(suites.names())


def test_standard_suite_is_complete_and_well_formed(suite):
    assert suite.name == SUITE and suite.version == 1 and suite.description.strip()
    names = [s.name for s in suite.scenarios]
    assert len(names) == len(set(names))
    assert set(names) >= {
        "flat", "rolling-hills", "long-climb", "fast-descent", "headwind",
        "gusty-cross-country", "heavy-rider", "light-rider", "hohenzollern",
    }  # fmt: skip
    for s in suite.scenarios:
        assert s.description.strip(), s.name
        assert len(s.seeds) == 4 and len(set(s.seeds)) == 4, s.name
        # The evaluation range: unseeded resets draw from [0, 2**63).
        assert all(suites.EVALUATION_SEED_START <= x < 2**64 for x in s.seeds), s.name
        assert set(s.tasks) <= set(suites.TASKS) and s.tasks, s.name
        o = s.options
        assert 80 <= o["target_cadence_rpm"] <= 100, s.name
        assert 120 <= o["target_power_w"] <= 250, s.name
        assert o["preset"] in velogym.PRESETS, s.name
        assert o["front_teeth"] in (22, 32, 42), s.name
        assert 0 < o["initial_speed_mps"] <= 10, s.name
        assert s.source is not None and Path(s.source).is_file()
        course = o["course"]
        if course["kind"] == "profile":
            d = np.array(course["points"], dtype=float)
            assert d[0, 0] == 0 and np.all(np.diff(d[:, 0]) > 0), s.name
            assert d[-1, 0] <= 8000, s.name
            grades = np.diff(d[:, 1]) / np.diff(d[:, 0])
            assert np.all(np.abs(grades) <= 0.09), s.name
    assert suite.scenario("fast-descent").tasks == ("shift", "ride")
    assert suite.scenario("heavy-rider").options["rider_mass_kg"] == 110
    assert suite.scenario("light-rider").options["rider_mass_kg"] == 52
    assert suite.scenario("headwind").options["wind"]["mean_mps"] == 6
    assert suite.scenario("gusty-cross-country").options["wind"]["gust_sigma_mps"] == 2.5
    assert [s.name for s in suite.for_task("cadence")] == [
        s.name for s in suite.scenarios if s.name != "fast-descent"
    ]
    assert len(suite.for_task("ride")) == len(suite.scenarios)
    with pytest.raises(SuiteError, match="'walk' is not one of"):
        suite.for_task("walk")


def test_suite_data_files_are_inside_the_package():
    package = Path(velogym.__file__).resolve().parent
    files = {p.name for p in SUITE_DIR.iterdir()}
    assert {"suite.toml", "SOURCES.md", "hechingen-hohenzollern.gpx"} <= files
    assert SUITE_DIR.resolve().is_relative_to(package)
    assert sum(p.stat().st_size for p in SUITE_DIR.iterdir()) < 200_000


@pytest.mark.parametrize("task", suites.TASKS)
def test_every_scenario_resets_in_each_of_its_tasks(suite, task):
    env = gym.make(task_id(task))
    for s in suite.for_task(task):
        for seed in s.seeds:
            obs, _ = env.reset(seed=seed, options=s.options)
            assert np.all(np.isfinite(obs)), (s.name, seed)
            obs, *_ = env.step(env.action_space.sample())
            assert np.all(np.isfinite(obs)), (s.name, seed)
    env.close()


def ride(env, policy, seed, options):
    obs, info = env.reset(seed=seed, options=options)
    policy.reset()
    grades, speeds = [], []
    while True:
        action, _ = policy.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        grades.append(info["grade"])
        speeds.append(info["speed_mps"])
        if terminated or truncated:
            reason = info.get("end_reason") or ("time_limit" if truncated else "")
            return reason, info, np.array(grades), np.array(speeds)


SCENARIO_NAMES = [s.name for s in suites.load(SUITE).scenarios]


@pytest.mark.parametrize("name", SCENARIO_NAMES)
def test_thesis_controllers_ride_every_scenario_without_stalling(suite, name):
    s = suite.scenario(name)
    # The thesis baselines use their own force scale (max_force_change = 1).
    env = gym.make(task_id("ride"), max_force_change=1.0)
    policy = baselines.make_policy("fuzzy_both", env)
    reason, info, grades, speeds = ride(env, policy, s.seeds[0], s.options)
    assert reason in ("course_end", "time_limit"), (name, reason, info["time_s"])
    assert info["distance_m"] > 1500, name
    assert np.all(np.abs(grades) <= 0.2) and speeds.max() < 25, name
    env.close()


def test_gpx_scenario_reads_a_realistic_real_course(suite):
    s = suite.scenario("hohenzollern")
    course = s.options["course"]
    assert course["kind"] == "gpx" and os.path.isabs(course["path"])
    path = Path(course["path"])
    assert path.parent == SUITE_DIR.resolve() and path.is_file()
    assert s.data_source and "tkrajina/gpxpy" in s.data_source and "Apache-2.0" in s.licence
    # The track itself: length by haversine, elevation range.
    ns = {"g": "http://www.topografix.com/GPX/1/1"}
    pts = [
        (float(p.get("lat")), float(p.get("lon")), float(p.find("g:ele", ns).text))
        for p in ET.parse(path).getroot().iterfind(".//g:trkpt", ns)
    ]
    lat, lon, ele = (
        np.radians(np.array(pts)[:, 0]),
        np.radians(np.array(pts)[:, 1]),
        np.array(pts)[:, 2],
    )
    a = (
        np.sin(np.diff(lat) / 2) ** 2
        + np.cos(lat[:-1]) * np.cos(lat[1:]) * np.sin(np.diff(lon) / 2) ** 2
    )
    length = float(np.sum(2 * 6_371_008.8 * np.arcsin(np.sqrt(a))))
    assert 3000 < length < 4500
    assert 200 < ele.max() - ele.min() < 400
    # Ridden in the env: the core reads it, grades stay realistic, it climbs.
    env = gym.make(task_id("ride"), max_force_change=1.0)
    policy = baselines.make_policy("fuzzy_both", env)
    reason, info, grades, _ = ride(env, policy, s.seeds[0], s.options)
    assert reason in ("course_end", "time_limit")
    assert info["distance_m"] > 2000
    assert 0.10 < grades.max() <= 0.2 and grades.min() >= -0.2 and np.mean(grades) > 0.04
    text = (SUITE_DIR / "SOURCES.md").read_text()
    for needed in ("tkrajina/gpxpy", "test_files/brouter_with_link.gpx", "Apache", "NOTICE",
                   "OpenStreetMap", "removed"):  # fmt: skip
        assert needed in text
    assert (SUITE_DIR / "LICENSE-Apache-2.0.txt").read_text().count("Apache License") >= 1


# --- write / load round trip -----------------------------------------------


def test_write_then_load_gives_the_same_scenario(suite, tmp_path):
    for s in suite.scenarios:
        out = tmp_path / f"{s.name}.json"
        suites.write_scenario(out, s)
        back = suites.load_scenario(out)
        assert back == dataclasses.replace(s, source=str(out.resolve())), s.name
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        f"{s.name}.json" for s in suite.scenarios
    )  # no temporary files left behind


#: Episode stats that hold the awkward floats (``expected`` holds episode stats only).
FLOAT_STATS = ("return", "duration_s", "distance_m", "energy_j", "mean_rider_power_w", "shifts")


def test_round_trip_is_exact_for_awkward_floats_and_big_seeds(tmp_path):
    floats = [0.1 + 0.2, 1 / 3, 5e-324, 1.7976931348623157e308, -0.0, 2.0**-1074 * 3]
    s = Scenario(
        name="odd",
        description='ünïcödé "quotes"\n',
        tasks=("ride",),
        options={"target_power_w": 0.1 + 0.2, "wind": {"mean_mps": 1 / 3}, "gear": 3},
        seeds=(0, 2**64 - 1, 2**63),
        expected={
            **dict(zip(FLOAT_STATS, floats, strict=True)),
            "end_reason": "course_end",
            "completion_time_s": math.nan,
        },
        data_source="here",
        licence="CC0-1.0",
    )
    out = tmp_path / "odd.json"
    suites.write_scenario(out, s)
    suites.write_scenario(out, s)  # overwriting works too
    back = suites.load_scenario(out)
    assert math.isnan(back.expected.pop("completion_time_s"))
    want = dataclasses.replace(s, source=str(out.resolve()), expected=dict(s.expected))
    del want.expected["completion_time_s"]
    assert back == want
    assert [back.expected[k].hex() for k in FLOAT_STATS] == [x.hex() for x in floats]
    assert back.options["target_power_w"] == 0.30000000000000004
    assert json.loads(out.read_text())["seeds"][1] == 2**64 - 1


def test_relative_gpx_path_is_resolved_against_the_scenario_file(tmp_path):
    (tmp_path / "sub").mkdir()
    f = tmp_path / "sub" / "s.json"
    f.write_text(json.dumps({
        "name": "g", "seeds": [1],
        "options": {"course": {"kind": "gpx", "path": "../t.gpx", "smoothing_m": 50}},
    }))  # fmt: skip
    s = suites.load_scenario(f)
    assert s.options["course"]["path"] == str((tmp_path / "t.gpx").resolve())
    assert s.tasks == suites.TASKS and s.description == "" and s.expected is None


# --- errors ----------------------------------------------------------------

GOOD = {"name": "x", "seeds": [1, 2], "options": {"rider_mass_kg": 70.0}}


def write_json(tmp_path, data, name="s.json"):
    f = tmp_path / name
    f.write_text(json.dumps(data))
    return f


def test_unknown_suite_name_lists_the_known_ones():
    with pytest.raises(SuiteError, match=r"'nope'.*unknown.*standard-v1"):
        suites.load("nope")


def test_missing_file(tmp_path):
    with pytest.raises(SuiteError, match=r"missing\.toml: no such file"):
        suites.load_scenario(tmp_path / "missing.toml")
    with pytest.raises(SuiteError, match=r"\.toml or \.json"):
        suites.load_scenario(tmp_path / "s.yaml")


def test_bad_toml_and_bad_json(tmp_path):
    (tmp_path / "bad.toml").write_text('name = "x"\nseeds = [1,\n')
    with pytest.raises(SuiteError, match=r"bad\.toml: invalid TOML"):
        suites.load_scenario(tmp_path / "bad.toml")
    (tmp_path / "bad.json").write_text('{"name": "x",')
    with pytest.raises(SuiteError, match=r"bad\.json: invalid JSON"):
        suites.load_scenario(tmp_path / "bad.json")
    (tmp_path / "list.json").write_text("[1, 2]")
    with pytest.raises(SuiteError, match=r"list\.json: the top level must be a table"):
        suites.load_scenario(tmp_path / "list.json")
    (tmp_path / "bin.toml").write_bytes(b"\xff\xfe")
    with pytest.raises(SuiteError, match=r"bin\.toml: is not UTF-8"):
        suites.load_scenario(tmp_path / "bin.toml")


@pytest.mark.parametrize(
    ("change", "pattern"),
    [
        ({"colour": "red"}, r"unknown key 'colour'; the allowed keys are \['name'"),
        ({"name": 3}, r"name = 3 must be a string"),
        ({"name": " "}, r"name = ' ' must not be empty"),
        ({"description": ["a"]}, r"description = \['a'\] must be a string"),
        ({"options": [1]}, r"options = \[1\] must be a table"),
        ({"expected": 1.5}, r"expected = 1.5 must be a table"),
        ({"source": 1}, r"source = 1 must be a string"),
        ({"licence": None}, r"licence = None must be a string"),
        ({"tasks": "ride"}, r"tasks = 'ride' must be a non-empty list"),
        ({"tasks": []}, r"tasks = \[\] must be a non-empty list"),
        ({"tasks": ["ride", "walk"]}, r"tasks\[1\] = 'walk' is not one of \['cadence', 'shift'"),
        ({"tasks": ["ride", "ride"]}, r"tasks = \['ride', 'ride'\] has duplicates"),
        ({"seeds": []}, r"seeds = \[\] is empty"),
        ({"seeds": 3}, r"seeds = 3 must be a list of integers in \[0, 2\*\*64\)"),
        ({"seeds": [1, -1]}, r"seeds\[1\] = -1 must be an integer in \[0, 2\*\*64\)"),
        ({"seeds": [2**64]}, r"seeds\[0\] = 18446744073709551616 must be an integer"),
        ({"seeds": [1.0]}, r"seeds\[0\] = 1.0 must be an integer"),
        ({"seeds": [True]}, r"seeds\[0\] = True must be an integer"),
        ({"seeds": [4, 4]}, r"seeds = \[4, 4\] has duplicates"),
    ],
)
def test_invalid_scenarios_name_file_field_value_and_what_is_allowed(tmp_path, change, pattern):
    f = write_json(tmp_path, {**GOOD, **change})
    with pytest.raises(SuiteError, match=pattern) as e:
        suites.load_scenario(f)
    assert str(f) in str(e.value)


@pytest.mark.parametrize("key", ["name", "seeds", "options"])
def test_missing_required_key(tmp_path, key):
    data = dict(GOOD)
    del data[key]
    with pytest.raises(SuiteError, match=rf"s\.json: missing key '{key}'"):
        suites.load_scenario(write_json(tmp_path, data))


def test_toml_errors_name_the_file_too(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('name = "x"\nseeds = [1]\ntasks = ["fly"]\n[options]\n')
    with pytest.raises(SuiteError, match=re.escape(f"{f}: tasks[0] = 'fly' is not one of")):
        suites.load_scenario(f)


def test_suite_with_duplicate_scenario_names_or_bad_fields(tmp_path):
    write_json(tmp_path, GOOD, "a.json")
    write_json(tmp_path, GOOD, "b.json")
    suite_toml = tmp_path / "suite.toml"
    head = 'name = "t"\nversion = 1\ndescription = "d"\n'
    suite_toml.write_text(head + 'scenarios = ["a.json", "b.json"]\n')
    with pytest.raises(SuiteError, match=r"scenarios\[1\] = 'b.json': scenario name 'x' is alre"):
        suites.load_suite_file(suite_toml)
    suite_toml.write_text(head + 'scenarios = ["a.json", "c.json"]\n')
    with pytest.raises(SuiteError, match=r"c\.json: no such file"):
        suites.load_suite_file(suite_toml)
    suite_toml.write_text(head + "scenarios = []\n")
    with pytest.raises(SuiteError, match=r"scenarios = \[\] must be a non-empty list"):
        suites.load_suite_file(suite_toml)
    suite_toml.write_text(head.replace("1", '"1"') + 'scenarios = ["a.json"]\n')
    with pytest.raises(SuiteError, match=r"version = '1' must be an integer >= 1"):
        suites.load_suite_file(suite_toml)
    suite_toml.write_text(head + 'scenarios = ["a.json"]\nextra = 1\n')
    with pytest.raises(SuiteError, match=r"unknown key 'extra'"):
        suites.load_suite_file(suite_toml)
    suite_toml.write_text(head + 'scenarios = ["a.json"]\n')
    assert [s.name for s in suites.load_suite_file(suite_toml).scenarios] == ["x"]


def test_scenario_lookup_error(suite):
    with pytest.raises(SuiteError, match=r"no scenario 'moon'.*'flat'"):
        suite.scenario("moon")


# --- property tests: anything gives a Scenario or a SuiteError -------------

json_values = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**70), max_value=2**70)
    | st.floats(allow_nan=False)
    | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=12,
)
field_values = {
    "name": st.text(max_size=6) | json_values,
    "description": st.text(max_size=6) | json_values,
    "tasks": st.lists(st.sampled_from([*suites.TASKS, "walk"]), max_size=4) | json_values,
    "seeds": st.lists(st.integers(min_value=-5, max_value=2**64 + 5), max_size=4) | json_values,
    "options": st.dictionaries(st.sampled_from(["course", "wind", "gear"]), json_values)
    | st.fixed_dictionaries({"course": st.fixed_dictionaries({"kind": st.just("gpx"),
                                                              "path": json_values})})
    | json_values,
    "expected": st.dictionaries(st.text(max_size=4), json_values, max_size=3) | json_values,
    "source": st.text(max_size=6) | json_values,
    "licence": st.text(max_size=6) | json_values,
}  # fmt: skip
scenario_dicts = st.fixed_dictionaries(
    {}, optional={**field_values, "junk": json_values}
) | st.dictionaries(st.text(max_size=8), json_values, max_size=5)


def check_parse(data):
    try:
        s = suites.parse_scenario(data, where="<hypothesis>", base_dir="/tmp")
    except SuiteError as e:
        assert "<hypothesis>" in str(e)
        return
    assert isinstance(s, Scenario)
    assert s.seeds and all(type(x) is int and 0 <= x < 2**64 for x in s.seeds)
    assert set(s.tasks) <= set(suites.TASKS)
    assert isinstance(s.options, dict)


@settings(max_examples=300, deadline=None)
@given(scenario_dicts)
def test_any_dict_gives_a_scenario_or_a_suite_error(data):
    check_parse(data)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    scenario_dicts,
    st.sampled_from(["toml", "json", "junk"]),
    st.binary(max_size=40),
)
def test_any_file_gives_a_scenario_or_a_suite_error(tmp_path_factory, data, kind, junk):
    folder = tmp_path_factory.mktemp("prop", numbered=True)
    if kind == "json":
        f = folder / "s.json"
        f.write_text(json.dumps(data))
    elif kind == "toml":
        f = folder / "s.toml"
        f.write_text(to_toml(data))
    else:
        f = folder / "s.toml"
        f.write_bytes(junk)
    try:
        s = suites.load_scenario(f)
    except SuiteError as e:
        assert str(f) in str(e)
    else:
        assert isinstance(s, Scenario) and s.source == str(f.resolve())


def to_toml(data) -> str:
    """A rough TOML rendering (inline tables/arrays; may be invalid TOML)."""

    def value(v):
        if v is None:
            return '"none"'
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, int | float):
            return repr(v) if not isinstance(v, float) or math.isfinite(v) else "nan"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return "{" + ", ".join(f"{json.dumps(k)} = {value(x)}" for k, x in v.items()) + "}"

    return "".join(f"{json.dumps(k)} = {value(v)}\n" for k, v in data.items())

"""velogym.simulate against an independent numpy model, and the trace layout."""

import numpy as np
import pytest
import reference_model as ref
import velogym

PRESET_TABLE = {  # Table 2-2: bike kg, rider kg, K_A kg/m, C_r (README "The model")
    "roadster": (15.0, 77.0, 0.3677, 0.0060),
    "sports": (11.0, 75.0, 0.2451, 0.0045),
    "racing": (9.0, 75.0, 0.1819, 0.0030),
    "commuting_hpv": (20.0, 77.0, 0.0608, 0.0045),
    "ultimate_hpv": (15.0, 75.0, 0.0290, 0.0030),
}
CASSETTE_BY_GEAR = [32, 28, 24, 21, 18, 15, 13, 11]


def random_course(rng):
    kind = rng.choice(["constant", "ramp", "profile"])
    if kind == "constant":
        grade = float(rng.uniform(-0.08, 0.08))
        return {"kind": "constant", "grade": grade}, ref.ramp_grade(grade, -1.0, 1e9)
    if kind == "ramp":
        g, start, rate = float(rng.uniform(-0.1, 0.1)), float(rng.uniform(0, 10)), 0.2
        spec = {"kind": "ramp", "grade": g, "start_s": start, "rate_per_s": rate}
        return spec, ref.ramp_grade(g, start, rate)
    d = np.concatenate([[0.0], np.cumsum(rng.uniform(20, 120, size=6))])
    h = np.concatenate([[0.0], np.cumsum(rng.uniform(-0.08, 0.08, size=6) * np.diff(d))])
    points = np.column_stack([d, h])
    return {"kind": "profile", "points": points.tolist()}, ref.profile_grade(points)


@pytest.mark.parametrize("seed", range(12))
def test_simulate_agrees_with_an_independent_numpy_model(seed):
    rng = np.random.default_rng(seed)
    preset = str(rng.choice(list(PRESET_TABLE)))
    bike_kg, _, k_a, c_r = PRESET_TABLE[preset]
    rider_kg = float(rng.uniform(50, 100))
    gear, front = int(rng.integers(1, 9)), int(rng.choice([22, 32, 42]))
    fraction, wind, v0 = float(rng.uniform(0.1, 1.0)), float(rng.uniform(-5, 5)), rng.uniform(0, 8)
    course, grade_fn = random_course(rng)
    scenario = {
        "bike": {"preset": preset},
        "rider": {"mass_kg": rider_kg},
        "drivetrain": {"front_teeth": front, "gear": gear},
        "course": course,
        "wind": {"mean_mps": wind},
        "force": {"kind": "constant", "fraction": fraction},
        "initial_speed_mps": float(v0),
        "duration_s": 20.0,
    }
    trace = velogym.simulate(scenario)
    params = ref.Params(
        total_mass_kg=np.array([bike_kg + rider_kg]),
        rider_mass_kg=np.array([rider_kg]),
        drag_factor=np.array([k_a]),
        rolling_coefficient=np.array([c_r]),
    )
    ratio = CASSETTE_BY_GEAR[gear - 1] / front
    expected = ref.simulate(params, [v0], fraction, ratio, wind, grade_fn, 20.0)
    for key, values in expected.items():
        np.testing.assert_allclose(trace[key], values[:, 0], rtol=1e-9, atol=1e-9, err_msg=key)


def test_trace_has_exactly_the_documented_columns():
    trace = velogym.simulate({"duration_s": 1.0})
    assert list(trace) == list(velogym.TRACE_COLUMNS)
    assert list(velogym.TRACE_COLUMNS) == [
        "t_s", "distance_m", "speed_mps", "cadence_rpm", "cadence_rate_rpm_s", "grade",
        "wind_mps", "gear", "front_teeth", "rear_teeth", "force_fraction", "pedal_force_n",
        "crank_force_n", "propulsion_n", "aero_n", "rolling_n", "slope_n",
        "resistive_power_w", "rider_power_w",
    ]  # fmt: skip
    assert all(v.dtype == np.float64 and v.shape == (11,) for v in trace.values())
    np.testing.assert_allclose(trace["t_s"], np.arange(11) * 0.1, atol=1e-12)


def test_power_columns_follow_their_definitions():
    trace = velogym.simulate({"duration_s": 5.0, "initial_speed_mps": 4.0,
                              "course": {"kind": "constant", "grade": 0.03},
                              "wind": {"mean_mps": 1.0}})  # fmt: skip
    v = trace["speed_mps"]
    resist = (trace["aero_n"] + trace["slope_n"] + trace["rolling_n"]) * v
    np.testing.assert_allclose(trace["resistive_power_w"], resist, rtol=1e-12)
    crank_rate = v * trace["rear_teeth"] / trace["front_teeth"] / 0.325
    np.testing.assert_allclose(trace["rider_power_w"], trace["crank_force_n"] * 0.175 * crank_rate,
                               rtol=1e-12)  # fmt: skip
    np.testing.assert_allclose(trace["propulsion_n"] * v, 0.95 * trace["rider_power_w"], rtol=1e-12)


def test_bad_scenarios_raise_scenario_error_which_is_a_value_error():
    with pytest.raises(velogym.ScenarioError, match=r"drivetrain\.efficiency = 1\.5"):
        velogym.simulate({"drivetrain": {"efficiency": 1.5}})
    with pytest.raises(ValueError, match="unknown field `colour`"):
        velogym.simulate({"bike": {"colour": "red"}})
    with pytest.raises(TypeError):
        velogym.simulate(42)


def test_power_curves_pass_the_thesis_checks():
    _speeds, curves = velogym.power_curves(np.array([5.0, 10.0, 15.0]))
    assert set(curves) == set(PRESET_TABLE)
    # Roadster: 73 W at 5 m/s against the thesis's "just under 100 W" (README).
    assert curves["roadster"][0] == pytest.approx(73.0, abs=0.1)
    assert curves["roadster"][1] == pytest.approx(450, rel=0.07)
    assert curves["sports"][1] == pytest.approx(275, abs=20)
    assert 850 < curves["sports"][2] < 900
    assert 200 < curves["racing"][1] < 215
    assert curves["racing"][2] == pytest.approx(650, abs=20)

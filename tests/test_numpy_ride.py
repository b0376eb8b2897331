"""The numpy comparator of ``velogym bench env`` (velogym/numpy_ride.py)
computes what the native Ride-v1 and Ride-v2 vector envs compute.

Both ride the same fixed scenarios (constant grades, a profile with climbs
and descents, a short course that ends, a climb too steep to hold, a start
at rest, steady head- and tailwinds, no gusts: gusts are random streams that
cannot match) and random courses of the env's own randomization with the
gusts turned off, with the same actions (zero, constant, random, and shifts
on the rounding ties). With numpy's cosine every compared quantity agrees to
1e-9 relative (of magnitudes at least 1e-3; measured: about 1e-10, from the
cosine alone); with the
core's cosine algorithm (FreeBSD's, ported below) the two are bit-identical.
Ride-v2 adds its observation (shift history, look-ahead), its reward terms,
``cost`` and ``target_feasible`` to the comparison; its fitted step's
weights take a sine and a cosine, the core's (ported below) for the
bit-identical run.
"""

import gymnasium as gym
import numpy as np
import pytest
import velogym  # noqa: F401  (registers the tasks)
from velogym.numpy_ride import NumpyRideBatch, round_half_away

FLOAT_KEYS = ("speed_mps", "distance_m", "cadence_rpm", "cadence_rate_rpm_s", "grade",
              "force_fraction", "force_change", "rider_power_w", "wind_mps", "time_s",
              "reward_cadence", "reward_power", "reward_shift", "reward_force", "reward_finish")  # fmt: skip
INT_KEYS = ("gear", "shifted_gears", "steps")
#: What v2 adds to the comparison.
FLOAT_KEYS_V2 = ("reward_shift_recency", "reward_reversal", "cost")
INT_KEYS_V2 = ("shift_blocked", "target_feasible")
VERSIONS = (1, 2)
HILLS = {"kind": "profile", "points": [[0, 0], [300, 12], [500, 2], [900, 40], [1000, 41],
                                        [1400, 5], [2000, 30]]}  # fmt: skip


def scenario(course, wind=0.0, **kw):
    base = {"course": course, "wind": {"mean_mps": wind}, "rider_mass_kg": 72.0,
            "target_cadence_rpm": 90.0, "target_power_w": 180.0, "preset": "sports",
            "front_teeth": 42, "initial_speed_mps": 5.0, "gear": 4, "force_fraction": 0.3}  # fmt: skip
    return {**base, **kw}


FIXED = [
    scenario({"kind": "constant", "grade": 0.04}),
    scenario({"kind": "constant", "grade": -0.03}, wind=3.0, preset="roadster"),
    scenario(HILLS),
    scenario(HILLS, wind=-4.0, preset="racing", front_teeth=32, gear=6, rider_mass_kg=90.0),
    # ends at the course's end (credit, autoreset) several times
    scenario(
        {"kind": "profile", "points": [[0, 0], [120, 3], [250, -1]]},
        initial_speed_mps=8.0,
        preset="ultimate_hpv",
        force_fraction=0.6,
    ),
    # too steep to hold: the speed reaches 0 (clamp, no rolling at rest), then a stall
    scenario(
        {"kind": "profile", "points": [[0, 0], [20, 0], [400, 60]]},
        initial_speed_mps=3.0,
        force_fraction=0.05,
        gear=8,
        preset="commuting_hpv",
    ),
    # at rest on the flat with no force: nothing moves, not even the filter
    scenario({"kind": "constant", "grade": 0.0}, initial_speed_mps=0.0, force_fraction=0.0),
]


def actions_for(kind: str, n: int, steps: int) -> np.ndarray:
    if kind == "zero":
        return np.zeros((steps, n, 2), np.float32)
    if kind == "constant":
        return np.tile(np.array([0.3, 0.0], np.float32), (steps, n, 1))
    if kind == "ties":  # 2 s = +-0.5, +-1.5: Rust's round takes halves away from zero
        s = np.array([0.25, -0.25, 0.75, -0.75], np.float32)[np.arange(steps) % 4]
        a = np.zeros((steps, n, 2), np.float32)
        a[:, :, 0] = np.where(np.arange(steps) % 7 < 3, 1.0, -1.0)[:, None]
        a[:, :, 1] = s[:, None]
        return a
    return np.random.default_rng(1).uniform(-1.2, 1.2, (steps, n, 2)).astype(np.float32)


def _core_reduced(x):
    """velogym_core::trig's reduction: (quadrant, sin r, cos r) with x = n pi/2 + r."""
    shifted = x * (2 / np.pi) + 6755399441055744.0
    n = shifted - 6755399441055744.0
    quadrant = shifted.view(np.uint64) & np.uint64(3)
    r = (x - n * 1.57079632673412561417) - n * 6.07710050650619224932e-11
    z = r * r
    w = z * z
    poly = (z * (4.16666666666666019037e-2 + z * (-1.38888888888741095749e-3 + z * 2.48015872894767294178e-5))
            + w * w * (-2.75573143513906633035e-7 + z * (2.08757232129817482790e-9
                                                         + z * -1.13596475577881948265e-11)))  # fmt: skip
    half_z = 0.5 * z
    one_minus = 1.0 - half_z
    cos_r = one_minus + (((1.0 - one_minus) - half_z) + z * poly)
    spoly = (8.33333333332248946124e-3 + z * (-1.98412698298579493134e-4 + z * 2.75573137070700676789e-6)
             + z * w * (-2.50507602534068634195e-8 + z * 1.58969099521155010221e-10))  # fmt: skip
    sin_r = r + z * r * (-1.66666666666666324348e-1 + z * spoly)
    return quadrant, sin_r, cos_r


def core_cos(x, out):
    """velogym_core::trig::cos (FreeBSD's cos, written branch-free), in numpy."""
    quadrant, sin_r, cos_r = _core_reduced(x)
    value = np.where((quadrant & np.uint64(1)) != 0, sin_r, cos_r)
    out[...] = np.where(((quadrant + np.uint64(1)) & np.uint64(2)) != 0, -value, value)
    return out


def core_sin(x, out):
    """The sine of velogym_core::trig::sin_cos_in_range, in numpy."""
    quadrant, sin_r, cos_r = _core_reduced(x)
    value = np.where((quadrant & np.uint64(1)) != 0, cos_r, sin_r)
    out[...] = np.where((quadrant & np.uint64(2)) != 0, -value, value)
    return out


def ride_both(scenarios, actions, cos=np.cos, sin=np.sin, version=1):
    """Steps the native vector env and the numpy batch of task ``version``;
    the largest relative difference of each compared quantity (the
    observation's too), and the step count."""
    n = len(scenarios)
    vec = gym.make_vec(f"velogym/Ride-v{version}", num_envs=n, action_mode="box")
    obs, _ = vec.reset_each([0] * n, scenarios)
    batch = NumpyRideBatch(scenarios, version=version, cos=cos, sin=sin)
    obs2, _ = batch.reset()
    np.testing.assert_array_equal(obs, obs2)
    floats = FLOAT_KEYS + (FLOAT_KEYS_V2 if version == 2 else ())
    ints = INT_KEYS + (INT_KEYS_V2 if version == 2 else ())
    worst = dict.fromkeys((*floats, "reward", "observation"), 0.0)
    ended = 0
    for a in actions:
        obs, reward, terminated, truncated, info = vec.step(a)
        obs2, reward2, terminated2, truncated2, info2 = batch.step(a)
        np.testing.assert_array_equal(terminated, terminated2)
        np.testing.assert_array_equal(truncated, truncated2)
        for key in ints:
            np.testing.assert_array_equal(info[key], info2[key], err_msg=key)
        pairs = [(info[k], info2[k], k) for k in floats] + [(reward, reward2, "reward")]
        pairs.append((obs.astype(np.float64), obs2.astype(np.float64), "observation"))
        for x, y, key in pairs:
            gap = np.abs(x - y)
            # Relative, of magnitudes at least 1e-3: the cadence rate, a
            # difference of two cadences, passes through 0.
            rel = gap / np.maximum(np.maximum(np.abs(x), np.abs(y)), 1e-3)
            worst[key] = max(worst[key], float(rel.max()))
        # float32 observations: equal unless a value sits on a float32 rounding edge
        np.testing.assert_allclose(obs, obs2, rtol=1e-6, atol=1e-6)
        ended += int((terminated | truncated).sum())
    if version == 2:  # every info column (the comparator leaves out the end reasons)
        assert set(info2) == {k for k in info if not k.startswith("_")} - {"end_reason"}
    vec.close()
    return worst, ended


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("kind", ["zero", "constant", "ties", "random"])
def test_fixed_scenarios_match_the_native_env(kind, version):
    worst, ended = ride_both(FIXED, actions_for(kind, len(FIXED), 700), version=version)
    worst.pop("observation")  # float32: compared to 1e-6 above
    assert max(worst.values()) <= 1e-9, worst
    if kind == "zero":
        assert ended >= 2  # the short course ends, the steep climb stalls


@pytest.mark.parametrize("version", VERSIONS)
def test_with_the_cores_cosine_the_batch_is_bit_identical(version):
    actions = actions_for("random", len(FIXED), 400)
    worst, _ = ride_both(FIXED, actions, cos=core_cos, sin=core_sin, version=version)
    assert max(worst.values()) == 0.0, worst


def random_courses(version: int, n: int = 24) -> list[dict]:
    """``n`` rides of the env's own randomization (seed 7), gusts and drift off."""
    vec = gym.make_vec(f"velogym/Ride-v{version}", num_envs=n, action_mode="box")
    vec.reset(seed=7)
    scenarios = []
    for i in range(n):
        s = vec.replay_options(i)
        s["wind"] = {**s["wind"], "gust_sigma_mps": 0.0, "drift_sigma_mps": 0.0}
        scenarios.append(s)
    vec.close()
    return scenarios


@pytest.mark.parametrize("version", VERSIONS)
def test_random_courses_of_the_env_match_with_gusts_off(version):
    scenarios = random_courses(version)
    worst, _ = ride_both(scenarios, actions_for("random", len(scenarios), 400), version=version)
    worst.pop("observation")
    assert max(worst.values()) <= 1e-9, worst


@pytest.mark.parametrize("version", VERSIONS)
def test_with_the_cores_cosine_the_random_courses_are_bit_identical(version):
    scenarios = random_courses(version)
    actions = actions_for("random", len(scenarios), 400)
    worst, _ = ride_both(scenarios, actions, cos=core_cos, sin=core_sin, version=version)
    assert max(worst.values()) == 0.0, worst


def test_the_comparator_honours_the_v1_defaults():
    batch = NumpyRideBatch([scenario({"kind": "constant", "grade": 0.0})])
    batch.reset()
    _, reward, *_, info = batch.step(np.array([[1.0, 0.0]], np.float32))
    assert info["force_change"][0] == pytest.approx(0.1)  # max_force_change 0.1
    assert 0.0 <= reward[0] <= 1.0
    np.testing.assert_array_equal(round_half_away(np.array([0.5, -0.5, 1.5, -1.5, 0.49, 2.0])),
                                  [1, -1, 2, -2, 0, 2])  # fmt: skip


def test_the_comparator_honours_the_v2_defaults():
    batch = NumpyRideBatch([scenario({"kind": "constant", "grade": 0.0})], version=2)
    obs, _ = batch.reset()
    assert obs.shape == (1, 15) and batch.dt == 0.02 and batch.substeps == 5
    assert obs[0, 9] == 10.0 and obs[0, 10] == 0.0  # no shift yet
    obs, _, *_, info = batch.step(np.array([[1.0, 0.5]], np.float32))  # +0.1 force, +1 gear
    assert info["reward_shift"][0] == -5.0 and info["reward_force"][0] == pytest.approx(-0.1)
    assert obs[0, 9] == 0.0 and obs[0, 10] == 1.0
    _, _, *_, info = batch.step(np.array([[0.0, -0.5]], np.float32))  # back at once
    assert info["reward_reversal"][0] == -10.0 and info["cost"][0] == 2.0  # chatter, reversal
    with pytest.raises(ValueError, match="version = 3 is not one of"):
        NumpyRideBatch([scenario({"kind": "constant", "grade": 0.0})], version=3)

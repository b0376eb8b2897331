"""Property-based tests of the Python API (issue 10, item 4) with hypothesis.

* Scenario dicts for ``velogym.simulate`` (random nested dicts of valid and
  invalid values): a trace of finite values or a ValueError, never another
  exception; numpy scalars give exactly the trace of the Python numbers.
* Reset options for the three tasks: the same rule.
* Actions of every dtype, shape and memory layout for single envs, the
  native vector env and the SB3 adapter: exactly the result of the same
  values as a contiguous float64 array, or a ValueError (and a rejected
  action leaves the env as it was).

Example counts are fixed by ``@settings`` (``EXAMPLES``) so the file runs in
seconds; ``derandomize=True`` makes every run draw the same examples.
"""

import math

import gymnasium as gym
import numpy as np
import pytest
import velogym
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

#: Examples per property (the whole file runs in well under 30 s on 2 cores).
EXAMPLES = {"scenario": 600, "numpy_scenario": 200, "options": 400, "actions": 600, "extreme": 300}

SETTINGS = {
    "deadline": None,
    "derandomize": True,
    "database": None,
    "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large],
}

# -- values: plain, numpy and hostile ----------------------------------------

NONFINITE = st.sampled_from([math.nan, math.inf, -math.inf])
NUMPY_FLOATS = [np.float16, np.float32, np.float64]
NUMPY_INTS = [np.int8, np.int16, np.int32, np.int64, np.uint8, np.uint16, np.uint32, np.uint64]


def numpy_scalar(x: float):
    """``x`` as some numpy scalar or 0-d array holding (about) the same value."""
    return st.sampled_from(NUMPY_FLOATS).map(lambda t: t(x)) | st.just(np.array(x))


HOSTILE = st.one_of(
    NONFINITE,
    NONFINITE.map(np.float64),
    NONFINITE.map(np.float32),
    st.complex_numbers(max_magnitude=100, allow_nan=False, allow_infinity=False),
    st.just(np.complex128(1 + 0j)),
    st.binary(max_size=3),
    st.frozensets(st.integers(0, 3), max_size=2),
    st.sets(st.integers(0, 3), max_size=2),
    st.builds(object),
    st.text(max_size=4),
    st.booleans(),
    st.none(),
    st.integers(-(2**70), 2**70),
    st.lists(st.floats(-10, 10), max_size=3),
    st.dictionaries(st.integers(0, 3), st.integers(), min_size=1, max_size=1),
    st.just(np.array([1.0, 2.0])),
    st.just(np.array("x")),
)


def rarely(good, bad, one_in: int = 25):
    """``bad`` once in ``one_in`` draws, else ``good`` (so that a scenario
    of ten fields is often entirely plausible)."""
    # (hypothesis favours the ends of a range: the bad draw is in its middle.)
    return st.integers(1, one_in).flatmap(lambda i: bad if i == one_in // 2 else good)


def number(lo: float, hi: float):
    """A value for a numeric field: mostly plausible (in [lo, hi] or a little
    outside), as a Python or numpy number; sometimes hostile."""
    span = hi - lo
    plausible = st.floats(lo - 0.2 * span, hi + 0.2 * span, allow_nan=False)
    inside = st.floats(lo, hi, allow_nan=False)
    return rarely(
        st.one_of(
            inside,
            inside,
            plausible,
            plausible.flatmap(numpy_scalar),
            st.integers(math.ceil(lo), max(math.ceil(lo), math.floor(hi))),
        ),
        st.one_of(st.floats(-1e12, 1e12, allow_nan=False), HOSTILE),
    )


def whole(lo: int, hi: int):
    """A value for an integer field."""
    return rarely(
        st.one_of(
            st.integers(lo, hi),
            st.integers(lo, hi).flatmap(lambda i: st.sampled_from(NUMPY_INTS).map(lambda t: t(i))),
        ),
        st.one_of(st.integers(lo - 2, hi + 2), st.floats(lo, hi), HOSTILE),
    )


def word(choices):
    return rarely(st.sampled_from(choices), HOSTILE)


def section(fields: dict, extra: bool = True):
    """A dict with any subset of ``fields`` (and rarely an unknown key)."""
    sections = st.fixed_dictionaries({}, optional=fields)
    if extra:
        sections = with_unknown_key(sections)
    return rarely(sections, HOSTILE)


def with_unknown_key(dicts, one_in: int = 40):
    """``dicts``, with an unknown key ``colour`` added once in ``one_in`` draws."""
    return st.tuples(dicts, st.integers(1, one_in)).map(
        lambda d_i: {**d_i[0], "colour": "red"} if d_i[1] == one_in // 2 else d_i[0]
    )


COURSES = rarely(
    st.one_of(
        st.fixed_dictionaries({"kind": st.just("constant"), "grade": number(-0.5, 0.5)}),
        st.fixed_dictionaries(
            {
                "kind": st.just("ramp"),
                "grade": number(-0.5, 0.5),
                "start_s": number(0, 100),
                "rate_per_s": number(0.01, 1),
            }
        ),
        st.fixed_dictionaries(
            {
                "kind": st.just("profile"),
                "points": st.lists(
                    st.integers(0, 3000), min_size=2, max_size=5, unique=True
                ).flatmap(
                    lambda xs: st.tuples(
                        *[
                            st.tuples(st.just(float(x)), number(-50, 50)).map(list)
                            for x in sorted(xs)
                        ]
                    ).map(list)
                ),
            },
        ),
        st.fixed_dictionaries({"kind": word(["constant", "ramp", "gpx"])}),
    ),
    HOSTILE,
)
WIND = section(
    {
        "mean_mps": number(-20, 20),
        "gust_sigma_mps": number(0, 5),
        "gust_tau_s": number(0.1, 60),
        "drift_sigma_mps": number(0, 5),
        "drift_tau_s": number(1, 600),
        "max_abs_mps": number(0, 50),
    }
)

SCENARIOS = st.fixed_dictionaries(
    # Short rides at safe step sizes: long rides at tiny steps are the core's
    # size budget (issue 10, item 1), tested there.
    {
        "duration_s": st.one_of(
            st.sampled_from([0.2, 0.5, 2.0]),
            rarely(st.floats(0.2, 3), st.one_of(st.floats(-1, 0.1), HOSTILE)),
        )
    },
    optional={
        "name": word(["a ride"]),
        "initial_speed_mps": number(0, 40),
        "seed": st.one_of(st.integers(0, 2**64 - 1), whole(0, 100)),
        "bike": section(
            {
                "preset": word(list(velogym.PRESETS)),
                "mass_kg": number(1, 100),
                "drag_factor_kg_per_m": number(0, 2),
                "rolling_coefficient": number(0, 0.1),
            }
        ),
        "rider": section({"mass_kg": number(20, 300)}),
        "drivetrain": section(
            {
                "front_teeth": rarely(st.sampled_from([22, 32, 42]), whole(20, 44)),
                "gear": whole(1, 8),
                "efficiency": number(0.5, 1),
                "crank_length_m": number(0.1, 0.25),
                "wheel_radius_m": number(0.2, 0.4),
            }
        ),
        "course": COURSES,
        "wind": WIND,
        "force": rarely(
            st.fixed_dictionaries({"kind": st.just("constant"), "fraction": number(0, 1)}),
            st.fixed_dictionaries({"kind": word(["fuzzy", "schedule", "constant"])}),
            6,
        ),
        "sim": section(
            {
                "control_period_s": rarely(
                    st.sampled_from([0.05, 0.1, 0.2]), st.one_of(st.floats(-1, 0), HOSTILE), 8
                ),
                "physics_step_s": rarely(
                    st.sampled_from([0.01, 0.02, 0.05]), st.one_of(st.floats(-1, 0), HOSTILE), 8
                ),
                "cadence_filter_tau_s": number(0, 100),
            }
        ),
    },
)


def _all_finite(trace) -> bool:
    return all(np.isfinite(np.asarray(v, dtype=np.float64)).all() for v in trace.values())


#: The phrases of velogym._jsonsafe's messages (each follows the field's path).
PYTHON_SIDE = (
    "is not a finite number",
    "complex values are not allowed",
    "is not allowed",
    "are not allowed",
    "is not a string",
)


def _non_json(value) -> bool:
    """Whether ``value`` holds something that is not JSON data (a NaN, an
    infinity, a complex number, bytes, a set, an object, a non-str key...)."""
    if isinstance(value, dict):
        return any(not isinstance(k, str) or _non_json(v) for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return any(_non_json(v) for v in value)
    if isinstance(value, np.ndarray):
        return value.dtype.kind not in "biuf" or _non_json(value.tolist())
    if isinstance(value, (float, np.floating)):
        return not math.isfinite(value)
    return not isinstance(value, (str, int, np.integer, np.bool_, type(None)))


def _holds_nonfinite(value) -> bool:
    """Whether a NaN or an infinity is somewhere in ``value``."""
    if isinstance(value, dict):
        return any(_holds_nonfinite(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return any(_holds_nonfinite(v) for v in value)
    if isinstance(value, (float, np.floating)):
        return not math.isfinite(value)
    return False


@settings(max_examples=EXAMPLES["scenario"], **SETTINGS)
@given(SCENARIOS)
def test_simulate_gives_a_finite_trace_or_a_value_error(scenario):
    try:
        trace = velogym.simulate(scenario)
    except ValueError as err:
        event("refused in Python" if _non_json(scenario) else "refused by the core")
        assert isinstance(err, velogym.ScenarioError), repr(err)
        message = str(err)
        assert message.startswith("<scenario>: "), message
        if _non_json(scenario):
            # Refused in Python, naming the field: never the core's JSON parse error.
            assert any(p in message for p in PYTHON_SIDE), message
            assert "line 1 column" not in message, message
        return
    event("trace")
    assert not _non_json(scenario)
    assert list(trace) == list(velogym.TRACE_COLUMNS)
    assert _all_finite(trace), {k: v[~np.isfinite(v)][:3] for k, v in trace.items()}


def _numpy_twin(value, draw):
    """``value`` with every number replaced by a numpy scalar of the same value."""
    if isinstance(value, dict):
        return {k: _numpy_twin(v, draw) for k, v in value.items()}
    if isinstance(value, list):
        return [_numpy_twin(v, draw) for v in value]
    if isinstance(value, bool):
        return np.bool_(value)
    if isinstance(value, int) and -(2**63) <= value < 2**63:
        return np.int64(value)
    if isinstance(value, float):
        return draw(
            st.sampled_from([np.float64, lambda x: np.array(x), lambda x: np.array([x])[0]])
        )(value)
    return value


PLAIN_SCENARIOS = st.fixed_dictionaries(
    {"duration_s": st.floats(0, 3)},
    optional={
        "initial_speed_mps": st.floats(0, 15),
        "seed": st.integers(0, 2**63),
        "rider": st.fixed_dictionaries({"mass_kg": st.floats(40, 120)}),
        "drivetrain": st.fixed_dictionaries({"gear": st.integers(1, 8)}),
        "course": st.fixed_dictionaries(
            {"kind": st.just("constant"), "grade": st.floats(-0.1, 0.1)}
        ),
        "wind": st.fixed_dictionaries(
            {"mean_mps": st.floats(-5, 5), "gust_sigma_mps": st.floats(0, 1)}
        ),
        "force": st.fixed_dictionaries({"kind": st.just("constant"), "fraction": st.floats(0, 1)}),
    },
)


@settings(max_examples=EXAMPLES["numpy_scenario"], **SETTINGS)
@given(PLAIN_SCENARIOS, st.data())
def test_numpy_numbers_in_a_scenario_give_exactly_the_plain_trace(scenario, data):
    twin = _numpy_twin(scenario, data.draw)
    try:
        want = velogym.simulate(scenario)
    except ValueError as err:
        with pytest.raises(ValueError) as got:
            velogym.simulate(twin)
        assert str(got.value) == str(err)
        return
    got = velogym.simulate(twin)
    for key in want:
        np.testing.assert_array_equal(want[key], got[key], err_msg=key)


# -- reset options --------------------------------------------------------------

OPTIONS = st.fixed_dictionaries(
    {},
    optional={
        "course": COURSES,
        "wind": WIND,
        "rider_mass_kg": number(20, 300),
        "target_cadence_rpm": number(0, 200),
        "target_power_w": number(0, 2000),
        "preset": word(list(velogym.PRESETS)),
        "initial_speed_mps": number(0, 40),
        "gear": whole(1, 8),
        "force_fraction": number(0, 1),
        "front_teeth": rarely(st.sampled_from([32, 42]), whole(20, 44)),
    },
).flatmap(lambda d: with_unknown_key(st.just(d)))
_ENVS: dict = {}


def _env(task: str):
    if task not in _ENVS:
        cls = {"cadence": velogym.CadenceEnv, "shift": velogym.ShiftEnv, "ride": velogym.RideEnv}
        _ENVS[task] = cls[task](action_mode="box", max_episode_steps=50)
    return _ENVS[task]


def _finite_info(info) -> bool:
    return all(math.isfinite(v) for v in info.values() if isinstance(v, (int, float, np.number)))


@settings(max_examples=EXAMPLES["options"], **SETTINGS)
@given(st.sampled_from(["cadence", "shift", "ride"]), OPTIONS, st.integers(0, 2**64 - 1))
def test_reset_options_give_a_finite_start_or_a_value_error(task, options, seed):
    env = _env(task)
    try:
        obs, info = env.reset(seed=seed, options=options)
    except ValueError as err:
        event("refused in Python" if _non_json(options) else "refused by the core")
        assert isinstance(err, velogym.EnvError), repr(err)
        message = str(err)
        if _non_json(options):
            assert message.startswith("options"), message
            assert any(p in message for p in PYTHON_SIDE), message
            assert "line 1 column" not in message, message
        return
    event("reset")
    assert not _non_json(options)
    assert np.isfinite(obs).all() and _finite_info(info), (obs, info)
    for _ in range(5):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample() * 0)
        assert np.isfinite(obs).all() and math.isfinite(reward) and _finite_info(info), info
        if terminated or truncated:
            break


# -- actions ---------------------------------------------------------------------

#: dtypes whose arrays are real numbers (accepted) and the others (refused).
REAL_DTYPES = [
    np.float16,
    np.float32,
    np.float64,
    np.dtype(">f8"),
    np.dtype(">f4"),
    np.longdouble,
    np.int8,
    np.int16,
    np.int32,
    np.int64,
    np.uint8,
    np.uint16,
    np.uint32,
    np.uint64,
]
OTHER_DTYPES = [np.bool_, np.complex64, np.complex128, object, np.str_]


def layout(values: np.ndarray, how: str) -> np.ndarray:
    """The array ``values`` (any dtype) in memory layout ``how``, same shape
    and content (np.array with an order, as np.ascontiguousarray makes 0-d 1-d)."""
    out = _layout(values, how)
    assert out.shape == values.shape and out.dtype == values.dtype, (how, out.shape)
    return out


def _layout(values: np.ndarray, how: str) -> np.ndarray:
    if how == "c":
        return np.array(values, order="C")
    if how == "fortran":
        return np.array(values, order="F")
    if how == "transposed":
        return np.array(values.T, order="C").T
    if how == "strided":  # every other element of a twice-as-large array
        if values.ndim == 0:
            return np.repeat(values.reshape(1), 2)[::2].reshape(())
        big = np.zeros(tuple(2 * n for n in values.shape), dtype=values.dtype)
        view = big[tuple(slice(None, None, 2) for _ in values.shape)]
        view[...] = values
        return view
    if how == "reversed" and values.ndim:  # negative strides
        flip = tuple(slice(None, None, -1) for _ in values.shape)
        return np.array(values[flip], order="C")[flip]
    if how == "unaligned" and values.dtype.kind in "fiuc" and values.dtype.itemsize > 1:
        raw = np.zeros(values.nbytes + 1, dtype=np.uint8)[1:]
        out = raw.view(values.dtype).reshape(values.shape)
        out[...] = values
        return out
    if how == "readonly":
        out = np.array(values)
        out.flags.writeable = False
        return out
    return np.array(values)


LAYOUTS = ["c", "fortran", "transposed", "strided", "reversed", "unaligned", "readonly"]

#: name: (factory, number of envs or None for a single env), or ("sb3", id, action_mode).
TARGETS = {
    "Cadence single": (lambda: velogym.CadenceEnv(), None),
    "Shift single": (lambda: velogym.ShiftEnv(), None),
    "Ride single box": (lambda: velogym.RideEnv(action_mode="box"), None),
    "Ride single multi_discrete": (lambda: velogym.RideEnv(action_mode="multi_discrete"), None),
    "Cadence vector": (lambda: gym.make_vec("velogym/Cadence-v1", num_envs=3), 3),
    "Shift vector": (lambda: gym.make_vec("velogym/Shift-v1", num_envs=3), 3),
    "Ride vector box": (lambda: gym.make_vec("velogym/Ride-v1", num_envs=3, action_mode="box"), 3),
    "Ride sb3 box": ("sb3", "velogym/Ride-v1", "box"),
    "Shift sb3 multi_discrete": ("sb3", "velogym/Shift-v1", "multi_discrete"),
}


class Target:
    """Two identical envs (same seed) to step with a hostile action and with
    the contiguous float64 array of the same values."""

    def __init__(self, name: str):
        spec = TARGETS[name]
        self.sb3 = spec[0] == "sb3"
        if self.sb3:
            pytest.importorskip("stable_baselines3")
            from velogym.sb3 import make_sb3_vec_env

            self.envs = [
                make_sb3_vec_env(spec[1], num_envs=3, action_mode=spec[2]) for _ in range(2)
            ]
            self.batch = 3
            space = self.envs[0].action_space
        else:
            self.envs = [spec[0](), spec[0]()]
            self.batch = spec[1]
            space = self.envs[0].single_action_space if self.batch else self.envs[0].action_space
        self.space = space
        self.discrete = isinstance(space, (gym.spaces.Discrete, gym.spaces.MultiDiscrete))
        self.shape = ((self.batch,) if self.batch else ()) + space.shape

    def reset(self, seed: int):
        for env in self.envs:
            if self.sb3:
                env.seed(seed)
                env.reset()
            else:
                env.reset(seed=seed)

    def step(self, i: int, action):
        return self.envs[i].step(action)


_TARGETS: dict = {}


def _target(name: str) -> Target:
    if name not in _TARGETS:
        _TARGETS[name] = Target(name)
    return _TARGETS[name]


def _outcome(target: Target, i: int, action):
    try:
        return ("ok", target.step(i, action))
    except ValueError as err:
        return ("error", type(err).__name__)


def _assert_same(a, b):
    assert a[0] == b[0], (a, b)
    if a[0] == "ok":
        np.testing.assert_equal(a[1], b[1])


@st.composite
def actions(draw, target: Target):
    """(hostile action, its values as a contiguous float64 array or None if it must be refused)."""
    if target.discrete:
        high = (
            np.asarray(target.space.nvec)
            if hasattr(target.space, "nvec")
            else np.array(target.space.n)
        )
        values = np.array(
            draw(
                st.lists(
                    st.integers(-1, int(high.max())),
                    min_size=max(1, math.prod(target.shape)),
                    max_size=max(1, math.prod(target.shape)),
                )
            ),
            dtype=np.float64,
        )
        if draw(st.integers(0, 9)) == 0:
            values[0] = 1.5  # not a whole number: the core refuses it
    else:
        n = max(1, math.prod(target.shape))
        values = np.array(
            draw(
                st.lists(
                    rarely(
                        st.one_of(st.floats(-1.5, 1.5), st.sampled_from([0.0, -1.0, 1.0, 0.5])),
                        st.sampled_from([math.nan, math.inf]),
                        12,
                    ),
                    min_size=n,
                    max_size=n,
                )
            ),
            dtype=np.float64,
        )
    values = values.reshape(target.shape)
    dtype = np.dtype(draw(st.sampled_from(REAL_DTYPES + OTHER_DTYPES)))
    real = dtype.kind in "fiu"
    if dtype.kind in "iu":
        values = np.where(np.isfinite(values), np.round(values), 0.0)
        if dtype.kind == "u":
            values = np.abs(values)
    with np.errstate(all="ignore"):
        typed = values.astype(dtype)
    # The contiguous float64 array of the very values the hostile array holds.
    exact = typed.astype(np.float64) if real else None
    shape_change = draw(st.sampled_from(["same"] * 6 + ["lead", "trail", "squeeze", "flat"]))
    if shape_change == "lead":
        typed = typed.reshape((1, *typed.shape))
    elif shape_change == "trail":
        typed = typed.reshape((*typed.shape, 1))
    elif shape_change == "squeeze":
        typed = typed.reshape(tuple(n for n in typed.shape if n != 1))
    elif shape_change == "flat":
        typed = typed.reshape(-1)
    shape_ok = typed.shape == target.shape or (
        target.batch is None and typed.ndim == 0 and math.prod(target.shape) == 1
    )
    hostile = layout(typed, draw(st.sampled_from(LAYOUTS)))
    form = draw(st.sampled_from(["array"] * 4 + ["list", "scalar"]))
    if form == "list" and dtype.kind in "fiu" and hostile.dtype.byteorder in "=|<":
        hostile = hostile.tolist()
    elif form == "scalar" and hostile.ndim == 0 and dtype.kind != "O":
        hostile = hostile[()]  # a numpy scalar (of an object array: the object itself)
    if not (real and shape_ok):
        return hostile, None
    # (np.array, not np.ascontiguousarray, which makes a 0-d array 1-d.)
    return hostile, np.array(exact.reshape(target.shape), dtype=np.float64, order="C")


@settings(max_examples=EXAMPLES["actions"], **SETTINGS)
@given(st.sampled_from(list(TARGETS)), st.data())
def test_actions_of_any_dtype_shape_and_layout(name, data):
    target = _target(name)
    target.reset(seed=data.draw(st.integers(0, 1000)))
    for _ in range(2):
        hostile, exact = data.draw(actions(target))
        got = _outcome(target, 0, hostile)
        event(f"{'accepted' if exact is not None else 'refused'} ({got[0]})")
        if exact is None:
            assert got[0] == "error", (hostile, got)
            continue  # a refused action changed nothing: the twins stay in step
        want = _outcome(target, 1, exact)
        _assert_same(got, want)
        if got[0] == "error":
            # Refused by the core (NaN, a discrete value outside the space):
            # both twins were left as they were.
            continue
    # The twins are still identical after everything above.
    zero = np.zeros(target.shape)
    _assert_same(_outcome(target, 0, zero), _outcome(target, 1, zero))


#: Finite numbers of any size, for the fields whose bounds must keep every
#: derived quantity finite (issue 10, item 1).
HUGE = st.one_of(
    st.floats(allow_nan=False, allow_infinity=False),
    st.floats(1e100, 1.7976931348623157e308),
    st.floats(-1.7976931348623157e308, -1e100),
    st.floats(-1e6, 1e6),
)
EXTREME_FIELDS = [
    ("initial_speed_mps",), ("bike", "mass_kg"), ("bike", "drag_factor_kg_per_m"),
    ("bike", "rolling_coefficient"), ("rider", "mass_kg"), ("wind", "mean_mps"),
    ("wind", "gust_sigma_mps"), ("wind", "gust_tau_s"), ("wind", "drift_sigma_mps"),
    ("wind", "drift_tau_s"), ("wind", "max_abs_mps"), ("drivetrain", "efficiency"),
    ("drivetrain", "crank_length_m"), ("drivetrain", "wheel_radius_m"),
    ("sim", "cadence_filter_tau_s"),
]  # fmt: skip


def _with_field(path: tuple[str, ...], value: float) -> dict:
    scenario: dict = {"duration_s": 1.0}
    node = scenario
    for key in path[:-1]:
        node = node.setdefault(key, {})
    node[path[-1]] = value
    return scenario


#: One field of a default scenario set to a finite number of any size.
EXTREME_SCENARIOS = st.builds(_with_field, st.sampled_from(EXTREME_FIELDS), HUGE)


@settings(max_examples=EXAMPLES["extreme"], **SETTINGS)
@given(EXTREME_SCENARIOS)
def test_extreme_finite_values_give_a_finite_trace_or_a_value_error(scenario):
    try:
        trace = velogym.simulate(scenario)
    except ValueError as err:
        assert isinstance(err, velogym.ScenarioError), repr(err)
        return
    assert _all_finite(trace), {k: v[~np.isfinite(v)][:3] for k, v in trace.items()}

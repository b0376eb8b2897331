"""The checked phrases of the task pages (``docs/tasks/index.md``, ``v2.md``,
``v3.md``, ``vector-env.md``), the integration note, the thesis, model and
getting-started pages (see ``tests/doc_figures/__init__.py``): the figures
that ``tests/test_docs.py`` checks only in phrases that span a code span
(which the scanner leaves out of the prose), and the rest, each rebuilt from
the core's configuration of each task version, the Rust constants, the
spaces of the envs, a short run or the integration note's dated record."""

import json
import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import velogym

ROOT = Path(__file__).resolve().parents[2]


def _read(path: str) -> str:
    return (ROOT / path).read_text(encoding="utf-8")


def _g(x: float) -> str:
    return f"{x:g}"


def _config(version: int) -> dict:
    return json.loads(gym.make(f"velogym/Ride-v{version}").unwrapped._core.config_json)


def _bounds(env: gym.Env, name: str) -> tuple[float, float]:
    """An observation entry's bounds, by its name."""
    i = env.unwrapped.observation_names.index(name)
    space = env.unwrapped.observation_space
    return float(space.low[i]), float(space.high[i])


def _tasks_index(v1: dict) -> list[tuple[str, str]]:
    page = "docs/tasks/index.md"
    rust = _read("env-core/src/env/observation.rs")
    out = []
    # the force change's default and its rate
    cp = v1["sim"]["control_period_s"]
    out.append((page, f", default {_g(v1['max_force_change'])}: a change of at most "
                f"{_g(v1['max_force_change'] / cp)} per second"))  # fmt: skip
    # the force fraction saturates to its observation bounds
    env = gym.make("velogym/Ride-v1", action_mode="box", max_force_change=1.0)
    lo, hi = _bounds(env, "force_fraction")
    env.reset(seed=0, options={"course": {"kind": "constant", "grade": 0.0}, "gear": 4})
    fractions = [env.step(np.array([a, 0.0], np.float32))[4]["force_fraction"]
                 for a in (1.0, 1.0, -1.0, -1.0, -1.0)]  # fmt: skip
    assert (max(fractions), min(fractions)) == (hi, lo), fractions
    out.append((page, f"between {_g(lo)} and {_g(hi)}) is added to the previous force fraction "
                f"and saturated to [{_g(lo)}, {_g(hi)}]"))  # fmt: skip
    # the fuzzy force controller's output range, what max_force_change=1.0 passes unscaled
    from velogym.sim import fuzzy

    (output,) = fuzzy.thesis_force_controller().outputs
    low, high = output["range"]
    assert high == 1.0 == -low
    out.append((page, f"whose force output's range is [{_g(low)}, {_g(high)}], are run with"))
    # a Box shift round(2a): the native space's largest shift, the Box's bounds
    native = gym.make("velogym/Ride-v1").action_space["shift"]
    box = gym.make("velogym/Ride-v1", action_mode="box").action_space
    most = (native.n - 1) // 2
    a_lo, a_hi = float(box.low[1]), float(box.high[1])
    assert round(most * a_hi) == most and round(most * a_lo) == -most
    out.append((page, f"saturates at ±{most} once a Gaussian policy's mean leaves "
                f"[{_g(a_lo)}, {_g(a_hi)}]"))  # fmt: skip
    # the power error's clip: observation::POWER_ERROR_BOUNDS, the space's last entry
    bounds = re.search(
        r"pub const POWER_ERROR_BOUNDS: \[f32; 2\] = \[([-\d.]+), ([-\d.]+)\];", rust
    )
    p_lo, p_hi = _bounds(gym.make("velogym/Ride-v3", observe_power_error=True), "power_error")
    assert (p_lo, p_hi) == (float(bounds[1]), float(bounds[2]))
    out.append((page, f"clipped into [{_g(p_lo)}, {_g(p_hi)}]: what a power meter"))
    # 1 rpm of error, through the shipped agent's VecNormalize spreads (in its .npz)
    from velogym import agents
    from velogym.policies.loading import load_policy

    scale = float(re.search(r"pub const FINE_ERROR_SCALE_RPM: f64 = ([\d.]+);", rust)[1])
    agent = np.load(agents.path("agent-ride-v3"))
    seen = gym.make("velogym/Ride-v3", **load_policy("agent-ride-v3", "ride").env_kwargs)
    index = seen.unwrapped.observation_names.index
    error = 1.0  # rpm
    coarse = error / float(np.sqrt(agent["obs_var"][index("cadence_error_rpm")]))
    fine = float(np.tanh(error / scale) / np.sqrt(agent["obs_var"][index("cadence_error_fine")]))
    part = {10: "a tenth", 20: "a twentieth", 25: "a twenty-fifth", 30: "a thirtieth"}[
        5 * round(1 / coarse / 5)]  # fmt: skip
    assert 0.7 < fine < 0.82, fine  # "about three quarters of a unit"
    out.append((page, f"sees {_g(error)} rpm of error as {part} of a unit in"))
    # v1's reward floor: q >= 0 times (1 - the largest control cost, at most 1), no stall penalty
    r1 = v1["reward"]
    assert r1["costs"] == "quality_share" and r1["stall_penalty"] == 0.0
    c_max = (2 * r1["shift_cost"] * (1 + r1["shift_recency_cost"]) + r1["reversal_cost"]
             + r1["force_cost"] + r1["force_ceiling_cost"])  # fmt: skip
    floor = 0.0 * (1 - c_max)  # q = 0, the lowest quality
    assert c_max <= 1
    env = gym.make("velogym/Ride-v1", action_mode="box")
    env.reset(seed=0)
    env.action_space.seed(0)
    rewards = [env.step(env.action_space.sample())[1] for _ in range(300)]
    assert min(rewards) >= floor, min(rewards)
    out += [
        (page, f"every step earns at least {_g(floor)}, so stalling"),
        (page, f"never push a reward below {_g(floor)}."),
    ]
    # the episode statistics' band (velogym_core::env::episode_stats::WITHIN_RPM)
    stats = _read("env-core/src/env/episode_stats.rs")
    within = float(re.search(r"pub const WITHIN_RPM: f64 = ([\d.]+);", stats)[1])
    out.append((page, f"share of time within ±{_g(within)} rpm, shifts and shifts per minute"))
    return out


def _tasks_v2(v2: dict) -> list[tuple[str, str]]:
    page = "docs/tasks/v2.md"
    out = []
    # the shift history's clip: the observation's bound
    _, clip = _bounds(gym.make("velogym/Ride-v2"), "time_since_shift_s")
    out.append((page, f"clipped at {_g(clip)} s, and"))
    # the dwell's range: the edges the core accepts and refuses, and the range its error names
    refused = []
    for value in (-0.5, 60.5):
        try:
            gym.make("velogym/Shift-v2", min_shift_interval_s=value)
        except velogym.EnvError as err:
            refused.append(re.search(r"allowed range \[([\d.]+), ([\d.]+)\] s", str(err)).groups())
    ((lo, hi),) = set(refused)
    for value in (float(lo), float(hi)):
        gym.make("velogym/Shift-v2", min_shift_interval_s=value)
    out.append((page, f"({lo}-{hi} s): a shift asked for inside it"))
    # the constrained-RL cost, read from a ride: a chatter shift, then one that also reverses
    stats = v2["stats"]
    cp = v2["sim"]["control_period_s"]
    env = gym.make("velogym/Ride-v2")
    env.reset(seed=0, options={"course": {"kind": "constant", "grade": 0.0}, "gear": 3,
                               "initial_speed_mps": 5.0})  # fmt: skip

    def costs(schedule: list[int]) -> list[float]:
        """The cost of each shift of ``schedule`` (shift = index - 2, one a control period)."""
        out = []
        for shift in schedule:
            info = env.step({"force_change": np.array([0.0], np.float32), "shift": shift + 2})[4]
            if shift:
                out.append(info["cost"])
        return out

    def gap(window: float, inside: bool) -> list[int]:  # the steps of no shift before a shift
        return [0] * (round(window / cp) - (2 if inside else 0))

    chatter, both = costs([1, 1, -1])[1:]  # up, up again at once, down at once
    window, back = stats["chatter_window_s"], stats["reversal_window_s"]
    (reversal,) = costs([*gap(window, False), 1])  # undoes the last, past the chatter window
    assert costs([*gap(window, True), 1]) == [chatter]  # the same way, inside the window
    assert costs([*gap(back, True), -1]) == [reversal]  # undoes the last, inside its window
    assert costs([*gap(back, False), 1]) == [0.0]  # undoes the last, past both windows
    assert both == chatter + reversal
    out.append((page, f"{_g(chatter)} for a shift less than {_g(stats['chatter_window_s'])} s "
                f"after the previous one (chatter) plus {_g(reversal)} for a reversal within "
                f"{_g(stats['reversal_window_s'])} s"))  # fmt: skip
    return out


def _tasks_v3(v2: dict) -> list[tuple[str, str]]:
    from velogym.evaluation.metrics import normalized_score
    from velogym.policies import reference

    page = "docs/tasks/v3.md"
    r2 = v2["reward"]
    assert r2["cadence_quality"] == "linear"  # flat from the scale on
    top = float(normalized_score(7.0, 3.0, 7.0))
    assert reference("shift", 2) == reference("shift", 3) == "threshold-shift"
    assert reference("shift", 1) == "fuzzy-shift"
    return [
        (page, f"from {_g(r2['cadence_scale_rpm'])} rpm on, a worse cadence costs nothing more"),
        (page, f"the reference ({_g(top)}) of Shift-v2's and Shift-v3's scores"),
    ]


def _vector_env() -> list[tuple[str, str]]:
    # the branch-free cosine against libm's: the core's tests bound it by 1 unit of
    # f64::EPSILON / 2 = 2^-53
    trig = _read("env-core/src/trig.rs")
    assert "/ f64::EPSILON * 2.0" in trig
    assert trig.count('assert!(err <= 1.0, "{err} ulp at {x}");') >= 2
    unit = round(-np.log2(np.finfo(np.float64).eps / 2))
    return [("docs/tasks/vector-env.md", f"within 2^-{unit} of libm's")]


def _integration(v1: dict, v2: dict) -> list[tuple[str, str]]:
    page = "docs/integration.md"
    sim1, sim2 = v1["sim"], v2["sim"]
    dt1, dt2, cp = sim1["physics_step_s"], sim2["physics_step_s"], sim1["control_period_s"]
    out = []
    # the default stays v1's: an empty scenario rides v1's integrator and step, bit for bit
    default = velogym.simulate({})
    v1_sim = velogym.simulate({"sim": {"physics_step_s": dt1, "integrator": sim1["integrator"]}})
    assert all(np.array_equal(default[k], v1_sim[k]) for k in default)
    assert sim2["integrator"] == "fitted_rk4"
    out.append((page, f"at {_g(dt2)} s, changes; the default stays v1's, bit for bit"))
    # the reproduction sets the control period only: SimConfig::default()'s step
    assert "physics_step_s" not in _read("env-core/src/reproduce.rs")
    out.append((page, f"at {_g(dt1)} s;"))
    # the thesis's uncontrolled 22/32 run, 60 s: its peak cadence and 2θ's advance per v1 step
    spin = json.loads(_read("examples/thesis_uncontrolled.json"))
    drive = spin["drivetrain"]
    ratio = f"{drive['front_teeth']}/{v1['drivetrain']['cassette'][-drive['gear']]}"
    peak = float(np.max(velogym.simulate({**spin, "duration_s": 60.0})["cadence_rpm"]))
    advance = 2 * peak * 2 * np.pi / 60 * dt1
    assert peak > 1000  # a spin-up
    out += [
        (page, f"the thesis's {ratio} uncontrolled run spins up to about {round(peak, -2):.0f} "
         "rpm, where"),
        (page, f"advances about {advance:.0f} rad per v1 step, and there the ripple"),
        (page, f"(the {ratio} spin-up's ripple and the profile points)"),
    ]  # fmt: skip
    # the crank rate over a control period, within the periods without a shift
    hilly = velogym.simulate(str(ROOT / "examples/hilly_ride.toml"))
    c, gear = hilly["cadence_rpm"], hilly["gear"]
    keep = (gear[1:] == gear[:-1]) & (c[:-1] > 0)
    change = float(np.median(np.abs(np.diff(c))[keep] / c[:-1][keep]))
    assert change < 0.01
    out.append((page, f"the crank rate changes by under a percent over {_g(cp)} s (by "
                f"{100 * change:.1f} % in the median control period of"))  # fmt: skip
    # the rest of an env-step, from the dated callgrind record: Batch::step less the physics
    note = _read(page)
    physics = re.search(r"\| `Ride::advance_many`, 64 rides \(SIMD groups of 8\) \| (\d+) \|", note)
    env_step = re.search(r"\| `Batch::step`, 1024 Ride-v1 envs, one thread \| (\d+) \|", note)
    rest = int(env_step[1]) - int(physics[1])
    out.append((page, f"infos: about {round(rest, -2):.0f} instructions per env-step in"))
    return out


def _thesis() -> list[tuple[str, str]]:
    from velogym.policies.baselines import FuzzyShiftPolicy
    from velogym.sim.reproduce import choices

    wait = choices()["min_shift_interval_s"]
    assert wait == FuzzyShiftPolicy(gym.make("velogym/Shift-v1")).config["min_shift_interval_s"]
    return [("docs/thesis.md", f"(default {_g(wait)} s) between shifts")]


def _getting_started() -> list[tuple[str, str]]:
    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib
    project = tomllib.loads(_read("pyproject.toml"))["project"]
    major, minor = re.fullmatch(r">=(\d+)\.(\d+)", project["requires-python"]).groups()
    return [("docs/getting-started.md", f"Python ≥ {major}.{minor} and")]


def phrases() -> list[tuple[str, str]]:
    """(page, phrase) for each figure of these pages' prose, rebuilt from the code."""
    v1, v2 = _config(1), _config(2)
    return [
        *_tasks_index(v1),
        *_tasks_v2(v2),
        *_tasks_v3(v2),
        *_vector_env(),
        *_integration(v1, v2),
        *_thesis(),
        *_getting_started(),
    ]

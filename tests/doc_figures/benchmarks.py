"""The checked phrases of docs/benchmarks.md (see ``tests/doc_figures/__init__.py``).

``tests/test_docs.py`` checks most of the page's figures about the code in
phrases that hold a code span, which the scanner's prose has not; these are
the same figures in phrases without one, and the comparator's crank force,
speed clamp and reward range read from ``velogym/sim/numpy_ride.py``. The
page's measurements (the speed work of 2026-12-13 and 2026-12-15, the fuzzy
engine's timings) are dated records; the figures derived from them are
checked against the figures they are derived from.
"""

import inspect
import json
import re
from pathlib import Path

import gymnasium as gym
import numpy as np

from doc_figures import PLAIN

ROOT = Path(__file__).resolve().parents[2]
PAGE = "docs/benchmarks.md"


def _g(x: float) -> str:
    return f"{x:g}"


def _text() -> str:
    """The page in one line, in the phrases' typography."""
    return " ".join((ROOT / PAGE).read_text(encoding="utf-8").translate(PLAIN).split())


def _info_sizes() -> tuple[int, int]:
    """One Ride env's info numbers, and the vector env's info arrays (each key
    and its mask) besides the end reasons."""
    env = gym.make("velogym/Ride-v1", action_mode="box")
    env.reset(seed=0)
    info = env.step(np.zeros(2, np.float32))[4]
    env.close()
    numbers = [k for k, v in info.items() if isinstance(v, (int, float))]
    assert set(info) - set(numbers) == {"end_reason"}
    vec = gym.make_vec("velogym/Ride-v1", num_envs=2, action_mode="box")
    vec.reset(seed=0)
    infos = vec.step(np.zeros((2, 2), np.float32))[4]
    vec.close()
    arrays = [k for k in infos if k.lstrip("_") != "end_reason"]
    assert len(arrays) == 2 * len(numbers)
    return len(numbers), len(arrays)


def _comparator() -> list[str]:
    """The numpy comparator's crank force, speed clamp and reward range, read
    from its source."""
    from velogym.sim import numpy_ride

    source = inspect.getsource(numpy_ride)
    # crank force: half_propulsion (ratio x half the gain x pedal force) x (one + cos(two theta))
    half = float(re.search(r"np\.multiply\(self\.ratio, ([\d.]+) \* self\.gain, "
                           r"out=self\.half_propulsion\)", source)[1])  # fmt: skip
    two, one = re.search(r"np\.multiply\(s\[2\], ([\d.]+), out=t1\)\n\s+self\.cos\(t1, out=t1\)"
                         r"\n\s+np\.add\(([\d.]+), t1, out=t1\)\n\s+np\.multiply\("
                         r"self\.half_propulsion, t1, out=f\[0\]\)", source).groups()  # fmt: skip
    crank = f"crank force {({0.5: '½'})[half]}({_g(float(one))} + cos {_g(float(two))}θ)"
    # the speed, clamped after each RK4 step (state row 1)
    (floor,) = re.findall(r"np\.maximum\(nxt\[1\], ([\d.]+), out=nxt\[1\]\)", source)
    # v1's quality: the weighted mean of the cadence and power qualities, each 1 - min(x, 1)
    q_c = re.search(r"q_c = ([\d.]+) - np\.minimum\(np\.abs\(error\) / self\.cadence_scale, "
                    r"([\d.]+)\)", source)  # fmt: skip
    q_p = re.search(r"q_p = ([\d.]+) - np\.minimum\(rel, ([\d.]+)\)", source)
    assert q_c.groups() == q_p.groups()
    assert "weights = 1.0 + self.w_power" in source
    assert "cadence_share, power_share = q_c / weights, self.w_power * q_p / weights" in source
    assert "quality = cadence_share + power_share" in source
    top, cap = map(float, q_c.groups())
    return [
        crank,
        f"speed clamped at {_g(float(floor))}, the four work integrals",
        f"(quality in [{_g(top - cap)}, {_g(top)}] less shift and force costs",
    ]


def _derived_from_records(text: str) -> list[str]:
    """The dated records' derived figures, against the figures they derive from."""
    out = []
    # one gym.make Ride-v1 step against CartPole-v1's, 2026-12-15 (the earlier table's 4.1 us)
    v1_us = float(re.search(r'\| one `gym\.make\("velogym/Ride-v1"\)` env \| \d+ k \(([\d.]+) '
                            r"µs a step", text)[1])  # fmt: skip
    share, cartpole = re.search(r"a single step took ([\d.]+) of CartPole-v1's ([\d.]+) µs",
                                text).groups()  # fmt: skip
    assert f"{v1_us / float(cartpole):.2f}" == share, (v1_us, cartpole, share)
    # the fuzzy engine from Python against scikit-fuzzy's, 2026-12-13
    fuzzy = re.search(r"([\d.]+) M evaluations/s one at a time \((\d+)x scikit-fuzzy's "
                      r"`ControlSystemSimulation`, (\d+)/s\) and ([\d.]+) M/s in batches of \d+ "
                      r"\(([\d ]+)x\)", text)  # fmt: skip
    one, ratio_one, skfuzzy, batch, ratio_batch = fuzzy.groups()

    def two_digits(x: float) -> int:
        return int(float(f"{x:.2g}"))

    assert two_digits(float(one) * 1e6 / int(skfuzzy)) == int(ratio_one)
    assert two_digits(float(batch) * 1e6 / int(skfuzzy)) == int(ratio_batch.replace(" ", ""))
    out.append(f"({ratio_one}x scikit-fuzzy's")
    return out


def phrases() -> list[tuple[str, str]]:
    """(page, phrase) for each figure of these pages' prose, rebuilt from the code."""
    from velogym.bench import RANDOM_ACTION_STEPS, bench_env
    from velogym.sim.numpy_ride import NumpyRideBatch

    v1 = json.loads(gym.make("velogym/Ride-v1").unwrapped._core.config_json)
    sizes = inspect.signature(bench_env).parameters["sizes"].default
    numbers, arrays = _info_sizes()
    change = inspect.signature(NumpyRideBatch).parameters["max_force_change"].default
    assert change == v1["max_force_change"]
    out = [
        "at N = {} and {}, one".format(*sizes),
        f"for one env a dict of {numbers} numbers, for a vector env {arrays} arrays (each key "
        "and its",
        f"zeros, or {RANDOM_ACTION_STEPS} steps of uniform random Box actions drawn before the "
        "timing from",
        f"{_g(change)}, shift",
        f"({_g(v1['sim']['wind_step_s'])} s) between exact OU updates",
        *_comparator(),
        *_derived_from_records(_text()),
    ]
    return [(PAGE, phrase) for phrase in out]

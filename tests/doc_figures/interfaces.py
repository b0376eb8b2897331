"""The checked phrases of the interface pages: the guarantees, the CLI, stress,
evaluating, the Python API and Ray (see ``tests/doc_figures/__init__.py``).

Each figure is rebuilt from the code: the CLI's exit statuses
(``velogym.cli.commands``; a stop's is 128 + the signal's number), the core's
message format (``env-core/src/check.rs``, checked on real messages), the
seed ranges (checked on a real env and vector env), the core's memory budgets,
``power-curve``'s limit, the stop's and ``ray.init``'s grace periods, the
property tests' case counts (``env-core/tests/*.rs``'s ``ProptestConfig``,
``tests/test_hostile_evaluation.py``'s ``@settings``), the fuzzy reference's
cases, the normalized score's ends and the Ray pin (``pyproject.toml``).
"""

import re
import signal
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent.parent
SUPERSCRIPT = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")


def _read(path: str) -> str:
    return (ROOT / path).read_text(encoding="utf-8")


def _g(x: float) -> str:
    return f"{x:g}"


def _power(base: int, exponent: int) -> str:
    return f"{base}{str(exponent).translate(SUPERSCRIPT)}"


def _cases(path: str, test: str) -> int:
    """The cases per run of the proptest ``test`` in ``path`` (its block's config)."""
    text = _read(path)
    at = text.index(f"fn {test}(")
    block = text.rfind("proptest! {", 0, at)
    config = re.compile(
        r"proptest! \{\s*#!\[proptest_config\(ProptestConfig::with_cases\((\d+)\)\)\]"
    )
    found = config.match(text, block)
    assert found, (path, test)
    return int(found[1])


def _message(value: float) -> str:
    """How the core prints ``value`` in a range error's message."""
    import velogym

    try:
        velogym.simulate({"rider": {"mass_kg": value}})
    except velogym.ScenarioError as err:
        return re.search(r"rider\.mass_kg = (\S+) is outside", str(err))[1]
    raise AssertionError(value)


def _guarantees() -> list[tuple[str, str]]:
    import gymnasium as gym
    import pytest
    import velogym
    from velogym.cli.commands import EXIT_BAD_INPUT, EXIT_INTERNAL, MAX_CURVE_POINTS
    from velogym.cluster import INIT_TIMEOUT_S, ClusterError
    from velogym.envs.tasks import check_seed
    from velogym.envs.vector import RideVectorEnv
    from velogym.evaluation.stress import STOP_GRACE_S

    page = "docs/guarantees.md"
    # the messages' numbers: plain below 10^lo, and whole numbers below 10^hi
    check = _read("env-core/src/check.rs")
    hi = int(re.search(r"let whole = a < 1e(\d+) && v\.fract\(\) == 0\.0;", check)[1])
    lo = int(re.search(r"!\(1e-4\.\.1e(\d+)\)\.contains\(&a\)", check)[1])
    assert _message(10**lo - 0.5) == str(10**lo - 0.5)  # below: plain
    assert re.fullmatch(rf"[\d.]+e{lo}", _message(10**lo + 0.5))  # 10^lo or more: exponent
    assert _message(10**hi - 1) == str(10**hi - 1)  # a whole number below 10^hi: plain
    assert _message(10**hi) == f"1e{hi}"  # a whole number of 10^hi: exponent
    digits = len(str(int(1e308)))  # the page's example, printed plainly
    assert 300 <= digits < 400
    # the seed ranges: [0, 2^k) for one env, [0, 2^k - N] for N envs, on real envs
    with pytest.raises(velogym.EnvError) as raised:
        check_seed(-1)
    k = int(re.search(r"\[0, 2\*\*(\d+) - 1\]", str(raised.value))[1])
    env = gym.make("velogym/Ride-v1")
    env.reset(seed=2**k - 1)
    with pytest.raises(velogym.EnvError):
        env.reset(seed=2**k)
    n = 3
    vec = RideVectorEnv(n)
    vec.reset(seed=2**k - n)
    with pytest.raises(velogym.EnvError):
        vec.reset(seed=2**k - n + 1)
    vec.close()
    # the memory budgets of the core
    budgets = []
    for source, name in [("env-core/src/scenario.rs", "MAX_TRACE_BYTES"),
                         ("env-core/src/batch/mod.rs", "MAX_BATCH_BYTES")]:  # fmt: skip
        gib = re.search(rf"pub const {name}: u64 = (\d+) \* crate::check::GIB;", _read(source))
        assert gib, (source, name)
        budgets.append(gib[1])
    assert "pub const GIB: u64 = 1 << 30;" in check
    # the exit statuses: a stop's is 128 + the signal's number
    assert "exit_now(128 + signum)" in _read("python/velogym/interrupts.py")
    assert "return 128 + int(signum)" in _read("python/velogym/cli/commands.py")
    stop = (128 + signal.SIGINT, 128 + signal.SIGTERM)
    assert issubclass(ClusterError, ValueError)  # main's bad-input status
    assert STOP_GRACE_S < 1  # "well within a second"
    # the Rust property tests' cases per run
    scenarios = _cases(
        "env-core/tests/hostile.rs", "scenario_text_gives_a_finite_trace_or_an_error"
    )
    steps = _cases("env-core/tests/hostile.rs", "env_steps_are_finite_or_typed_errors")
    assert "task in prop::sample::select(vec![Task::Cadence, Task::Shift, Task::Ride])" in _read(
        "env-core/tests/hostile.rs"
    )  # each run on a random task
    rides = _cases("env-core/tests/properties.rs", "rides_stay_finite_non_negative_and_monotone")
    fuzzy = _cases("env-core/tests/fuzzy.rs", "outputs_stay_in_range")
    stats = _read("env-core/tests/stats_properties.rs")
    assert stats.count("proptest! {") == 1
    stat_tests = stats[stats.index("proptest! {") :].count("#[test]")
    stat_cases = _cases("env-core/tests/stats_properties.rs", "never_panics_finite_or_typed_error")
    # the Python property test of the .npz policies
    hostile = _read("tests/test_hostile_evaluation.py")
    npz = re.search(r"@settings\(max_examples=(\d+),[^@]*@given\(header_changes=", hostile)[1]
    return [(page, phrase) for phrase in [
        f"A value of {_power(10, lo)} or more that is not a whole number below {_power(10, hi)} "
        "is printed in exponent form",
        f"never with {digits // 100 * 100} digits",
        f"[0, {_power(2, k)}) for a single env, [0, {_power(2, k)} - N] for a batch of N",
        f"({budgets[0]} GiB): for example",
        f"({budgets[1]} GiB), for example",
        f"takes at most {MAX_CURVE_POINTS:,} points".replace(",", " "),
        f"included, fails with exit {EXIT_BAD_INPUT} and a message naming it and the step",
        f"left as it was (exit {EXIT_BAD_INPUT})",
        f"exit with status {stop[0]} or {stop[1]}",
        f"after {_g(STOP_GRACE_S)} s",
        f"exits {stop[0]} / {stop[1]}",
        f"at most {_g(INIT_TIMEOUT_S)} s",
        f"then exits {EXIT_BAD_INPUT} naming the address",
        f"Bad input exits {EXIT_BAD_INPUT}.",
        f"asking for a report and exits {EXIT_INTERNAL}",
        f"per run: {scenarios} random scenario files",
        f"{steps} env runs, each on a random task",
        f"{rides} random scenarios ridden",
        f"{fuzzy} fuzzy-controller inputs; {stat_tests} x {stat_cases} cases for the aggregate "
        "statistics",
        f"each checked against the contiguous float64 result; {npz}",
    ]]  # fmt: skip


def _other_pages() -> list[tuple[str, str]]:
    import inspect
    import json

    import numpy as np
    from velogym.cli.commands import EXIT_BAD_INPUT
    from velogym.evaluation import metrics, results

    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib

    stop = (128 + signal.SIGINT, 128 + signal.SIGTERM)
    # the normalized score: 0 at the constant policy's return, 100 at the reference's
    source = inspect.getsource(results.compute_results)
    assert 'low_run = by_name["constant"]' in source
    assert "high_run = by_name[reference(ev.task, ev.version)]" in source
    low, high = (metrics.normalized_score(x, 3.0, 7.0) for x in (3.0, 7.0))
    # a paired difference of identical episodes, the value an interval excludes or holds
    same = [np.array([1.0, 2.0, 4.0]), np.array([3.0, 5.0])]
    none = metrics.aggregate([s - s for s in same], statistic="mean", reps=100, seed=0)
    assert len({float(x) for x in np.ravel(none)}) == 1  # point, lo and hi alike
    zero = float(np.ravel(none)[0])
    cases = json.loads(_read("tests/data/fuzzy_cases.json"))["cases"]
    ray = tomllib.loads(_read("pyproject.toml"))["project"]["optional-dependencies"]["ray"]
    (pin,) = (d for d in ray if d.startswith("ray["))
    minor = re.search(r">=(\d+\.\d+)\.\d+,<", pin)[1]
    return [
        ("docs/cli.md", f"or policies of two versions compared, exit with status {EXIT_BAD_INPUT}."),
        ("docs/cli.md", f"A bad scenario exits with status {EXIT_BAD_INPUT}, prints the message"),
        ("docs/stress.md", f"(exit {stop[0]} / {stop[1]}); a progress bar"),
        ("docs/evaluating.md", f"a normalized score ({_g(low)} ="),
        ("docs/evaluating.md", f", {_g(high)} = the task's reference"),
        ("docs/evaluating.md", f"one that excludes {_g(zero)} is a difference beyond the noise"),
        ("docs/python-api.md", f", {len(cases)} cases), and against scikit-fuzzy"),
        ("docs/ray.md", f"Ray ≥ {minor} turns on token authentication"),
    ]  # fmt: skip


def phrases() -> list[tuple[str, str]]:
    """(page, phrase) for each figure of these pages' prose, rebuilt from the code."""
    return [*_guarantees(), *_other_pages()]

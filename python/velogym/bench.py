"""``velogym bench``: throughput figures, printed (never asserted in tests)."""

from __future__ import annotations

import itertools
import math
import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

from velogym.sim import fuzzy

#: Allowed ranges of the options of ``velogym bench``.
MAX_SECONDS = 3600.0
MAX_RUNS = 100
MAX_RIDES = 1_000_000
MAX_BATCH = 65_536


class BenchArgumentError(ValueError):
    """An option of ``velogym bench`` outside its allowed range."""


def check_args(
    what: str, *, seconds: float = 0.5, runs: int = 3, rides: int = 2048, batch: int = 512
) -> None:
    """Raise :class:`BenchArgumentError` naming the option, its value and its
    range; only the options ``what`` uses are checked."""
    if what in ("fuzzy", "env") and not (math.isfinite(seconds) and 0 < seconds <= MAX_SECONDS):
        raise BenchArgumentError(f"--seconds = {seconds:g} is outside the allowed range "
                                 f"(0, {MAX_SECONDS:g}] s")  # fmt: skip
    limits = {"suite": {"--runs": (runs, MAX_RUNS)},
              "stress": {"--runs": (runs, MAX_RUNS), "--rides": (rides, MAX_RIDES),
                         "--batch": (batch, MAX_BATCH)}}  # fmt: skip
    limits["ray"] = limits["stress"]
    limits = limits.get(what, {})
    for option, (value, hi) in limits.items():
        if not 1 <= value <= hi:
            raise BenchArgumentError(f"{option} = {value} is outside the allowed range "
                                     f"[1, {hi}]")  # fmt: skip


def _rate(fn: Callable[[], int], min_seconds: float, runs: int = 5) -> float:
    """Items per second of ``fn`` (which returns how many it did), the best of
    ``runs`` runs of at least ``min_seconds`` each: as with ``timeit``, slower
    runs measure what else the machine was doing, not the code."""
    best = 0.0
    for _ in range(runs):
        done, start = 0, time.perf_counter()
        while (elapsed := time.perf_counter() - start) < min_seconds:
            done += fn()
        best = max(best, done / elapsed)
    return best


def _skfuzzy_force_controller():
    """The thesis's force controller built with scikit-fuzzy's control API."""
    import skfuzzy as fz
    from skfuzzy import control as ctrl

    err = ctrl.Antecedent(np.linspace(-150, 150, 301), "RPMerr")
    rate = ctrl.Antecedent(np.linspace(-10, 10, 201), "RPMrate")
    force = ctrl.Consequent(np.linspace(-1, 1, 101), "force")
    err["veryFast"] = fz.trapmf(err.universe, [-150, -100, -10, -7.5])
    err["fast"] = fz.trimf(err.universe, [-9, -5.5, -2])
    err["good"] = fz.trimf(err.universe, [-3, 0, 3])
    err["slow"] = fz.trimf(err.universe, [2, 5.5, 9])
    err["verySlow"] = fz.trapmf(err.universe, [7.5, 10, 100, 150])
    rate["neg"] = fz.trapmf(rate.universe, [-10, -9, -1, -0.02])
    rate["pos"] = fz.trapmf(rate.universe, [0.02, 1, 9, 10])
    for name, p in [("wayLess", [-0.9, -0.7, -0.5]), ("less", [-0.1, -0.05, -0.025]),
                    ("none", [-0.05, 0, 0.05]), ("more", [0.025, 0.05, 0.1]),
                    ("lotsMore", [0.5, 0.7, 0.9])]:  # fmt: skip
        force[name] = fz.trimf(force.universe, p)
    rules = [
        ctrl.Rule(err["veryFast"], force["wayLess"]),
        ctrl.Rule(err["fast"], force["less"]),
        ctrl.Rule(err["good"], force["none"]),
        ctrl.Rule(err["slow"], force["more"]),
        ctrl.Rule(err["verySlow"], force["lotsMore"]),
        ctrl.Rule(err["good"] & rate["pos"], force["less"]),
        ctrl.Rule(err["good"] & rate["neg"], force["more"]),
    ]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


def bench_fuzzy(seconds: float = 0.5) -> dict[str, float]:
    """Evaluations per second of the thesis's force controller."""
    fis = fuzzy.thesis_force_controller()
    rng = np.random.default_rng(0)
    inputs = np.column_stack([rng.uniform(-20, 20, 4096), rng.uniform(-5, 5, 4096)])
    rows = itertools.cycle(inputs)  # never runs out, however long the measurement
    results = {
        "velogym single (Python call)": _rate(lambda: (fis.evaluate(next(rows)), 1)[1], seconds),
        "velogym batch of 4096": _rate(lambda: (fis.evaluate_batch(inputs), 4096)[1], seconds),
    }
    try:
        sim = _skfuzzy_force_controller()
    except ImportError:
        return results
    x0 = inputs[0]
    sim.input["RPMerr"], sim.input["RPMrate"] = x0[0], x0[1]
    sim.compute()
    gap = abs(sim.output["force"] - fis.evaluate(x0)[0][0])
    if gap > 0.05:  # same system? (the defuzzifiers differ slightly, see the README)
        raise RuntimeError(f"scikit-fuzzy's controller disagrees with velogym's by {gap}")
    k = itertools.count()

    def skfuzzy_once() -> int:
        x = inputs[next(k) % len(inputs)]
        sim.input["RPMerr"], sim.input["RPMrate"] = x[0], x[1]
        sim.compute()
        return 1

    results["scikit-fuzzy ControlSystemSimulation"] = _rate(skfuzzy_once, seconds)
    return results


class EnvResults(dict):
    """:func:`bench_env`'s rates by row name, printed side by side by
    :func:`print_env_table` (also when handed to :func:`print_table`)."""

    sizes: tuple[int, ...] = ()


def print_table(title: str, results: dict[str, float], baseline: str | None, unit: str) -> None:
    """Print ``results`` under ``title``, one rate a line in ``unit``, each
    with its ratio to ``baseline``'s; an :class:`EnvResults` goes to
    :func:`print_env_table`."""
    if isinstance(results, EnvResults):
        print_env_table(results)
        return
    print(title)
    base = results.get(baseline) if baseline else None
    for name, rate in results.items():
        ratio = f"{rate / base:10.1f}x" if base else ""
        print(f"  {name:<40} {rate:14,.0f} {unit}  {ratio}")


ACTIONS = ("zero actions", "random actions")
#: The task versions measured side by side.
VERSIONS = (1, 2)
#: The batch harnesses: the core's step through its binding (``_core.Batch.step``,
#: which writes no info columns), the vector env of ``make_vec`` with its
#: default (full) infos and with lean ones, and the numpy comparator of the
#: same version.
CORE = "core Batch.step (raw)"
NATIVE = "make_vec VectorEnv.step"
LEAN = "make_vec VectorEnv.step, infos=lean"
NUMPY = "numpy comparator (numpy_ride.py)"
#: The batch harnesses of :func:`bench_env`, in the table's order.
BATCH_HARNESSES = (CORE, NATIVE, LEAN, NUMPY)
CARTPOLE = "CartPole-v1 single gym.make env"
#: Rides of the stress rows (``velogym stress`` of fuzzy-both on the harsh profile).
STRESS_RIDES = 2048


def env_key(harness: str, version: int, n: int, actions: str) -> str:
    """The :func:`bench_env` row of batch ``harness`` of Ride-v``version`` at
    ``n`` envs with ``actions``."""
    return f"{harness} v{version} N={n}, {actions}"


def single_key(version: int, lean: bool = False) -> str:
    """The :func:`bench_env` row of one ``gym.make`` Ride-v``version`` env."""
    return f"single gym.make env v{version}" + (", infos=lean" if lean else "")


def sync_key(version: int, n: int = 16) -> str:
    """The :func:`bench_env` row of a ``SyncVectorEnv`` of ``n`` Ride-v``version`` envs."""
    return f"SyncVectorEnv of {n} velogym envs v{version}"


def stress_key(version: int) -> str:
    """The :func:`bench_env` row of ``velogym stress`` of fuzzy-both on Ride-v``version``."""
    return f"stress fuzzy-both v{version}, ride-minutes/s"


def env_goals(results: EnvResults) -> list[dict[str, Any]]:
    """Issue 19's goals against ``results`` (random actions; the vector env
    with its default, full infos): each a dict of ``goal`` (text), ``value``,
    ``bound``, ``at_most`` (the value must not exceed the bound, else not
    fall below it) and ``met``. Goals whose rows were not measured are left
    out."""
    kind = ACTIONS[1]
    goals = []

    def add(text: str, value: float, bound: float, at_most: bool) -> None:
        met = value <= bound if at_most else value >= bound
        goals.append({"goal": text, "value": value, "bound": bound, "at_most": at_most,
                      "met": bool(met)})  # fmt: skip

    for n in results.sizes:
        v1, v2 = (results.get(env_key(CORE, v, n, kind)) for v in VERSIONS)
        if v1 and v2:
            add(f"v2 core cost per env-step / v1's, N={n}", v1 / v2, 0.5, True)
    for n, bound in ((4096, 8.0), (1024, 6.0)):
        native, numpy = (results.get(env_key(h, 2, n, kind)) for h in (NATIVE, NUMPY))
        if native and numpy:
            add(f"make_vec v2 / numpy comparator v2, N={n}", native / numpy, bound, False)
    cartpole = results.get(CARTPOLE)
    for lean, text in ((False, ""), (True, ", infos=lean")):
        single = results.get(single_key(2, lean))
        if single and cartpole:
            add(f"single v2 env step time{text} / CartPole-v1's", cartpole / single, 0.35, True)
    if stress := results.get(stress_key(2)):
        add("stress fuzzy-both v2, ride-minutes/s", stress, 3000.0, False)
    return goals


def print_env_table(results: EnvResults) -> None:
    """The batch harnesses of v1 and v2 with zero and random actions side by
    side, the core's time per env-step and the ratio to the numpy
    comparator; then the single envs, the stress rows and the goals."""
    print("Ride env-steps per second, v1 and v2 side by side (best of the runs; the runs "
          "of every harness interleaved):")  # fmt: skip
    columns = [f"v{v} {a.split()[0]}" for v in VERSIONS for a in ACTIONS]
    print(f"  {'':<46}" + "".join(f"{c:>13}" for c in columns))
    for n in results.sizes:
        rates = {h: [results[env_key(h, v, n, a)] for v in VERSIONS for a in ACTIONS]
                 for h in BATCH_HARNESSES}  # fmt: skip
        for h in BATCH_HARNESSES:
            print(f"  {h + f' N={n}':<46}" + "".join(f"{r:13,.0f}" for r in rates[h]))
        ns = [f"{1e9 / r:.0f} ns" for r in rates[CORE]]
        print(f"  {'    core time per env-step':<46}" + "".join(f"{x:>13}" for x in ns))
        for h in (NATIVE, LEAN):
            ratios = [f"{x / y:.2f}x" for x, y in zip(rates[h], rates[NUMPY], strict=True)]
            label = "    make_vec / numpy" + (", lean" if h == LEAN else "")
            print(f"  {label:<46}" + "".join(f"{x:>13}" for x in ratios))
    cartpole = results.get(CARTPOLE)
    for name, rate in results.items():
        if name.startswith(BATCH_HARNESSES):
            continue
        share = ""
        if cartpole and name.startswith("single"):
            share = f"  (step time {cartpole / rate:.2f} of CartPole-v1's)"
        print(f"  {name:<46}{rate:13,.0f}{share}")
    goals = env_goals(results)
    if goals:
        print("Goals (issue 19; random actions, make_vec with full infos):")
    for g in goals:
        sign = "<=" if g["at_most"] else ">="
        print(f"  {g['goal']:<46}{g['value']:13,.2f}  goal {sign} {g['bound']:g}: "
              f"{'met' if g['met'] else 'NOT met'}")  # fmt: skip


def _rates(
    fns: dict[str, Callable[[], int]],
    min_seconds: float,
    runs: int = 5,
    before_run: Callable[[], None] | None = None,
) -> dict[str, float]:
    """:func:`_rate` of several ``fns``, their runs interleaved (one run of
    each in turn) so that a change in the machine's load hits all alike;
    ``before_run`` (outside the timing) runs before each run of each."""
    best = dict.fromkeys(fns, 0.0)
    for _ in range(runs):
        for name, fn in fns.items():
            if before_run is not None:
                before_run()
            best[name] = max(best[name], _rate(fn, min_seconds, runs=1))
    return best


#: Steps of random actions drawn before timing, cycled through by every harness.
RANDOM_ACTION_STEPS = 64


def bench_env(
    seconds: float = 1.0, sizes: tuple[int, ...] = (1024, 4096), stress_rides: int = STRESS_RIDES
) -> EnvResults:
    """Env-steps per second of Ride-v1 and Ride-v2 side by side in several
    harnesses (:data:`BATCH_HARNESSES`, the single env with full and lean
    infos, a ``SyncVectorEnv``), CartPole-v1's single env, and (unless
    ``stress_rides`` is 0) ``velogym stress`` of fuzzy-both in ride-minutes
    per second (:func:`bench_stress`, ``stress_rides`` rides).

    At each size, every batch harness of both versions steps the same
    episodes (the numpy comparators, :mod:`~velogym.sim.numpy_ride`, are
    built from their version's vector env's replay options after
    ``reset(seed=0)``; their gusts come from their own stream) with all-zero
    actions and with uniform random Box
    actions: the same ``RANDOM_ACTION_STEPS`` steps of actions for all,
    drawn before the timing from ``numpy.random.default_rng(0)`` and cycled
    through. Their runs are interleaved, and every batch is reset before
    each run. The single envs' runs are interleaved with CartPole's, and the
    stress runs of the two versions alternate."""
    with warnings.catch_warnings():  # Ride-v1 is measured on purpose, not out of date
        warnings.filterwarnings("ignore", message=".*out of date", category=DeprecationWarning)
        return _bench_env(seconds, sizes, stress_rides)


def _bench_env(seconds: float, sizes: tuple[int, ...], stress_rides: int) -> EnvResults:
    import gymnasium as gym

    import velogym  # noqa: F401  (registers the tasks)
    from velogym import _core
    from velogym.sim.numpy_ride import NumpyRideBatch

    def cycling(step: Callable[[np.ndarray], Any], actions: np.ndarray) -> Callable[[], int]:
        steps = itertools.count()

        def run() -> int:
            step(actions[next(steps) % len(actions)])
            return actions.shape[1]

        return run

    results = EnvResults()
    results.sizes = tuple(sizes)
    for n in sizes:
        resets: list[Callable[[], Any]] = []
        steppers: dict[tuple[str, int], Callable[[np.ndarray], Any]] = {}
        closing = []
        for v in VERSIONS:
            env_id = f"velogym/Ride-v{v}"
            full = gym.make_vec(env_id, num_envs=n, action_mode="box")
            lean = gym.make_vec(env_id, num_envs=n, action_mode="box", infos="lean")
            core = _core.Batch(full.unwrapped.config_json, n)
            full.reset(seed=0)
            comparator = NumpyRideBatch([full.unwrapped.replay_options(i) for i in range(n)],
                                        version=v, seed=0)  # fmt: skip
            resets += [lambda e=full: e.reset(seed=0), lambda e=lean: e.reset(seed=0),
                       lambda c=core: c.reset(0), comparator.reset]  # fmt: skip
            steppers[CORE, v] = core.step
            steppers[NATIVE, v], steppers[LEAN, v] = full.step, lean.step
            steppers[NUMPY, v] = comparator.step
            closing += [full, lean]
        pools = {
            ACTIONS[0]: np.zeros((1, n, 2), np.float32),
            ACTIONS[1]: np.random.default_rng(0).uniform(-1.0, 1.0, (RANDOM_ACTION_STEPS, n, 2))
            .astype(np.float32),
        }  # fmt: skip

        def reset_all(resets: list[Callable[[], Any]] = resets) -> None:
            for reset in resets:
                reset()

        for kind, pool in pools.items():
            fns = {env_key(h, v, n, kind): cycling(steppers[h, v], pool)
                   for h in BATCH_HARNESSES for v in VERSIONS}  # fmt: skip
            results.update(_rates(fns, seconds, before_run=reset_all))
        for env in closing:
            env.close()
    sync_n = 16
    sync_actions = np.zeros((sync_n, 2), np.float32)
    for v in VERSIONS:
        sync = gym.vector.SyncVectorEnv([lambda v=v: gym.make(f"velogym/Ride-v{v}", action_mode="box")
                                         for _ in range(sync_n)])  # fmt: skip
        sync.reset(seed=0)
        results[sync_key(v, sync_n)] = _rate(lambda s=sync: (s.step(sync_actions), sync_n)[1],
                                             seconds)  # fmt: skip
        sync.close()
    singles: dict[str, tuple[str, Any, dict[str, Any]]] = {
        single_key(v, lean): (f"velogym/Ride-v{v}", np.zeros(2, np.float32),
                              {"action_mode": "box", "infos": "lean" if lean else "full"})
        for v in VERSIONS for lean in (False, True)
    }  # fmt: skip
    singles[CARTPOLE] = ("CartPole-v1", 0, {})
    fns = {}
    for name, (env_id, action, kwargs) in singles.items():
        env = gym.make(env_id, **kwargs)
        env.reset(seed=0)

        def one_step(e=env, a=action) -> int:
            _, _, terminated, truncated, _ = e.step(a)
            if terminated or truncated:
                e.reset()
            return 1

        fns[name] = one_step
    results.update(_rates(fns, seconds))
    if stress_rides:
        results.update(bench_stress_versions(rides=stress_rides))
    return results


def bench_suite(runs: int = 3, suite: str = "standard-v1") -> float:
    """Seconds to roll out ``fuzzy-both`` on every Ride-v1 episode of ``suite``
    (one native vector env, as ``velogym evaluate`` does), the best of ``runs``."""
    from velogym import evaluation
    from velogym.policies.loading import load_policy
    from velogym.suites import load

    scenarios = load(suite).for_task("ride")
    seeds = [int(s) for scen in scenarios for s in scen.seeds]
    options = [scen.options for scen in scenarios for _ in scen.seeds]
    source = load_policy("fuzzy-both", "ride")
    best = float("inf")
    for _ in range(max(1, runs)):
        start = time.perf_counter()
        vec = evaluation.make_vec_env("ride", len(seeds), source.env_kwargs)
        evaluation.run_first_episodes(vec, source.actor(vec), seeds, options)
        vec.close()
        best = min(best, time.perf_counter() - start)
    return best


def bench_stress(rides: int = 2048, batch: int = 512, runs: int = 3, version: int = 1) -> float:
    """Ride-minutes simulated per second by ``velogym stress`` (fuzzy-both,
    Ride-v``version``, harsh profile), the best of ``runs``."""
    return bench_stress_versions(rides, batch, runs, (version,))[stress_key(version)]


def bench_stress_versions(
    rides: int = STRESS_RIDES, batch: int = 512, runs: int = 3, versions: tuple[int, ...] = VERSIONS
) -> dict[str, float]:
    """:func:`bench_stress` of each of ``versions``, their runs alternating,
    by :func:`stress_key`."""
    from velogym.evaluation import stress

    best = dict.fromkeys(map(stress_key, versions), 0.0)
    for _ in range(max(1, runs)):
        for v in versions:
            result = stress.stress("ride", "fuzzy-both", rides, batch=batch, worst=5, version=v)
            minutes = float(np.nansum(result.stats["duration_s"][: result.rides])) / 60.0
            best[stress_key(v)] = max(best[stress_key(v)], minutes / result.seconds)
    return best


def bench_stress_ray(rides: int = 4096, batch: int = 512, runs: int = 3) -> dict[str, float]:
    """Rides per second of ``velogym stress`` (fuzzy-both, Ride-v1, harsh
    profile) run locally and through Ray (a local runtime on the same cores,
    one task per ``batch`` rides), alternated in one run, the best of
    ``runs`` each. Needs the ``ray`` extra."""
    from velogym import cluster
    from velogym.evaluation import stress

    cluster.connect(None)
    best = {"local": 0.0, "ray": 0.0}
    for _ in range(max(1, runs)):
        for mode in best:
            result = stress.stress("ride", "fuzzy-both", rides, batch=batch, worst=5,
                                   ray=mode == "ray")  # fmt: skip
            best[mode] = max(best[mode], result.rides / result.seconds)
    return best


def bench_train(seconds: float = 20.0) -> list[dict[str, Any]]:
    """Training on Ride-v1 with each backend at its default settings
    (:data:`velogym.train.bench.BENCH_CANDIDATES`), side by side: env-steps per
    second and the env's share of the wall time. Needs the ``train`` extra
    (and the ``ray`` extra for RLlib's row)."""
    from velogym.train import bench_training

    return bench_training(seconds=seconds)

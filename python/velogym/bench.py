"""``velogym bench``: throughput figures, printed (never asserted in tests)."""

from __future__ import annotations

import itertools
import math
import time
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
NATIVE, NUMPY = "velogym native VectorEnv", "numpy Ride batch (numpy_ride.py)"
#: The native vector env with the fitted physics step that the v2 tasks are to
#: use (``docs/integration.md``); the numpy comparator does v1's arithmetic.
FITTED = "fitted_rk4 0.02 s native VectorEnv"
#: The ``sim`` config section of :data:`FITTED`.
FITTED_SIM = {"physics_step_s": 0.02, "integrator": "fitted_rk4"}


def env_key(harness: str, n: int, actions: str) -> str:
    """The :func:`bench_env` row of ``harness`` at ``n`` envs with ``actions``."""
    return f"{harness} N={n}, {actions}"


def print_env_table(results: EnvResults) -> None:
    """Native batch (v1 and fitted physics step) and numpy comparator with
    zero and random actions side by side, their ratios, then the single-env
    harnesses."""
    print("Ride-v1 env-steps per second (best of the runs; runs of the native and numpy "
          "batches interleaved):")  # fmt: skip
    print(f"  {'':<44} {ACTIONS[0]:>14} {ACTIONS[1]:>15}")
    harnesses = (NATIVE, FITTED, NUMPY)
    for n in results.sizes:
        rates = {h: [results[env_key(h, n, a)] for a in ACTIONS] for h in harnesses}
        for h in harnesses:
            print(f"  {h + f' N={n}':<44} {rates[h][0]:14,.0f} {rates[h][1]:15,.0f}")
        for label, top, bottom in [
            ("native / numpy", NATIVE, NUMPY),
            ("fitted / native", FITTED, NATIVE),
        ]:
            ratios = [f"{x / y:.2f}x" for x, y in zip(rates[top], rates[bottom], strict=True)]
            print(f"  {'  ' + label:<44} {ratios[0]:>14} {ratios[1]:>15}")
    for name, rate in results.items():
        if not name.startswith(harnesses):
            print(f"  {name:<44} {rate:14,.0f}")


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


#: Steps of random actions drawn before timing, cycled through by both batches.
RANDOM_ACTION_STEPS = 64


def bench_env(seconds: float = 1.0, sizes: tuple[int, ...] = (1024, 4096)) -> EnvResults:
    """Env-steps per second of Ride-v1 in several harnesses, and CartPole-v1.

    The native vector env and the numpy comparator (:mod:`~velogym.sim.numpy_ride`)
    step the same episodes (the numpy batch is built from the native env's
    replay options after ``reset(seed=0)``; its gusts come from its own
    stream) with all-zero actions and with uniform random Box actions: the
    same ``RANDOM_ACTION_STEPS`` steps of actions for both, drawn before the
    timing from ``numpy.random.default_rng(0)`` and cycled through. The
    native vector env also runs with :data:`FITTED_SIM` (:data:`FITTED`), its
    runs interleaved with the others'. All batches are reset before each
    run."""
    import gymnasium as gym

    import velogym  # noqa: F401  (registers the tasks)
    from velogym.sim.numpy_ride import NumpyRideBatch

    def cycling(stepper: Any, actions: np.ndarray) -> Callable[[], int]:
        steps = itertools.count()

        def run() -> int:
            stepper.step(actions[next(steps) % len(actions)])
            return actions.shape[1]

        return run

    results = EnvResults()
    results.sizes = tuple(sizes)
    for n in sizes:
        vec = gym.make_vec("velogym/Ride-v1", num_envs=n, action_mode="box")
        vec.reset(seed=0)
        fitted = gym.make_vec("velogym/Ride-v1", num_envs=n, action_mode="box", sim=FITTED_SIM)
        fitted.reset(seed=0)
        comparator = NumpyRideBatch([vec.replay_options(i) for i in range(n)], seed=0)
        pools = {
            ACTIONS[0]: np.zeros((1, n, 2), np.float32),
            ACTIONS[1]: np.random.default_rng(0).uniform(-1.0, 1.0, (RANDOM_ACTION_STEPS, n, 2))
            .astype(np.float32),
        }  # fmt: skip

        def reset_all(
            vec: Any = vec, fitted: Any = fitted, comparator: NumpyRideBatch = comparator
        ) -> None:
            vec.reset(seed=0)
            fitted.reset(seed=0)
            comparator.reset()

        for kind, pool in pools.items():
            fns = {env_key(NATIVE, n, kind): cycling(vec, pool),
                   env_key(FITTED, n, kind): cycling(fitted, pool),
                   env_key(NUMPY, n, kind): cycling(comparator, pool)}  # fmt: skip
            results.update(_rates(fns, seconds, before_run=reset_all))
        vec.close()
        fitted.close()
    sync_n = 16
    sync = gym.vector.SyncVectorEnv(
        [lambda: gym.make("velogym/Ride-v1", action_mode="box") for _ in range(sync_n)]
    )
    sync.reset(seed=0)
    sync_actions = np.zeros((sync_n, 2), np.float32)
    results[f"SyncVectorEnv of {sync_n} velogym envs"] = _rate(
        lambda: (sync.step(sync_actions), sync_n)[1], seconds
    )
    singles: list[tuple[str, str, Any, dict[str, Any]]] = [
        ("velogym single gym.make env", "velogym/Ride-v1", np.zeros(2, np.float32),
         {"action_mode": "box"}),
        ("fitted_rk4 0.02 s single gym.make env", "velogym/Ride-v1", np.zeros(2, np.float32),
         {"action_mode": "box", "sim": FITTED_SIM}),
        ("CartPole-v1 single gym.make env", "CartPole-v1", 0, {}),
    ]  # fmt: skip
    for name, env_id, action, kwargs in singles:
        env = gym.make(env_id, **kwargs)
        env.reset(seed=0)

        def one_step(e=env, a=action) -> int:
            _, _, terminated, truncated, _ = e.step(a)
            if terminated or truncated:
                e.reset()
            return 1

        results[name] = _rate(one_step, seconds)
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


def bench_stress(rides: int = 2048, batch: int = 512, runs: int = 3) -> float:
    """Ride-minutes simulated per second by ``velogym stress`` (fuzzy-both,
    Ride-v1, harsh profile), the best of ``runs``."""
    from velogym.evaluation import stress

    best = 0.0
    for _ in range(max(1, runs)):
        result = stress.stress("ride", "fuzzy-both", rides, batch=batch, worst=5)
        minutes = float(np.nansum(result.stats["duration_s"][: result.rides])) / 60.0
        best = max(best, minutes / result.seconds)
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

"""``velogym stress``: many rides from a harsh randomization, failure rates
with confidence intervals, percentiles, and the worst rides as replayable
scenario files.

Ride ``k`` (0-based) is reset with seed ``S + k`` in a native vector env of
the task built with the policy's env kwargs and ``randomization =
velogym._core.randomization_profile(profile)``; rides go ``--batch`` at a
time (``reset_each`` per batch), so the results do not depend on the batch
size. Each ride is its sub-env's first episode.

| output (in ``--out``) | holds |
| --- | --- |
| ``report.json`` | the configuration (task, policy and env kwargs, profile and its randomization, seed, rides), ``partial``, ``interrupted_by``, ``rides`` (in the report), ``rides_left_out``, failure rates with 95 % Wilson intervals, end reasons, percentiles (5, 25, 50, 75, 95) and mean of every episode metric, the worst rides |
| ``rides.csv`` | one row per ride: ``ride, seed``, every key of ``velogym.EPISODE_STAT_KEYS``, ``end_reason`` |
| ``worst/ride-<k>.json`` | the ``--worst`` rides of lowest return (ties: lower ``k``) as scenario files: the reset options that fix the ride (``VectorEnv.replay_options`` at the step it ended), ``seeds = [S + k]``, ``tasks = [task]`` and its stats as ``expected`` |

Failure kinds (share of rides, each a 0/1 episode stat): ``stalled``,
``fail_cadence`` (|error| > 15 rpm for more than 10 s in a row),
``fail_chatter`` (three shifts within 2 s), ``fail_force_saturated`` (full
force for more than 30 s in a row) and ``any`` of them.

``velogym evaluate --scenario worst/ride-<k>.json --policy P --task T``
replays a worst ride and checks its metrics against ``expected``.

SIGINT (Ctrl-C) and SIGTERM stop the run within a step: the report of the
finished rides is written with ``"partial": true`` and the command exits
with 130 / 143. A partial report holds rides ``0 .. m-1``, the longest run
of finished rides from ride 0 (rides that ended early in the interrupted
batch are left out, so that the partial rates are not biased towards early
failures).
"""

from __future__ import annotations

import contextlib
import json
import math
import signal
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from velogym.evaluation import (
    EvaluationError,
    _Progress,
    env_id,
    make_vec_env,
    progress_enabled,
    run_first_episodes,
    stat_keys,
)
from velogym.policies import PolicySource, load_policy

__all__ = [
    "FAILURES",
    "PERCENTILES",
    "StopFlag",
    "StressResult",
    "stop_on_signals",
    "stress",
    "wilson_interval",
    "write_outputs",
]

#: Failure kinds: episode stats that are 0/1 per ride; "any" is their OR.
FAILURES = ("stalled", "fail_cadence", "fail_chatter", "fail_force_saturated")
PERCENTILES = (5, 25, 50, 75, 95)
CONFIDENCE = 0.95
_Z = 1.959963984540054  # the standard normal's 97.5 % quantile
DEFAULT_BATCH = 512
DEFAULT_WORST = 5
#: Rides per call of the core's rollout for the baselines: a fraction of a
#: second of work, so a signal is noticed between calls.
ROLLOUT_CHUNK = 128


def wilson_interval(k: int, n: int, z: float = _Z) -> tuple[float, float, float]:
    """The share ``k / n`` and its Wilson score interval (95 % by default)."""
    if n <= 0:
        return (math.nan, math.nan, math.nan)
    p = k / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / denom
    lo = 0.0 if k == 0 else max(0.0, float(centre - half))  # exact ends (no rounding residue)
    hi = 1.0 if k == n else min(1.0, float(centre + half))
    return (p, lo, hi)


class StopFlag:
    """Set by a signal handler; ``flag()`` is true once a stop was asked."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self) -> bool:
        return self.signum is not None

    def set(self, signum: int) -> None:
        if self.signum is None:
            self.signum = signum


@contextlib.contextmanager
def stop_on_signals(flag: StopFlag, signums=(signal.SIGINT, signal.SIGTERM)) -> Iterator[StopFlag]:
    """Route SIGINT / SIGTERM to ``flag`` inside the block (main thread only)."""
    previous = {}
    try:
        for s in signums:
            previous[s] = signal.signal(s, lambda num, _frame: flag.set(num))
    except ValueError:  # not the main thread: keep the default handlers
        pass
    try:
        yield flag
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


@dataclass
class _Worst:
    ride: int
    ret: float
    options: dict[str, Any]
    stats: dict[str, Any]

    @property
    def key(self) -> tuple[float, int]:
        return (self.ret, self.ride)


@dataclass
class StressResult:
    """The stress run: configuration, per-ride stats, the worst rides, the report."""

    task: str
    config: dict[str, Any]
    source: PolicySource
    stats: dict[str, np.ndarray]
    rides: int  # rides in the report (0 .. rides-1)
    partial: bool
    left_out: int  # finished rides after an unfinished one (partial runs), not in the report
    signum: int | None
    worst: list[_Worst]
    seconds: float
    batch: int
    report: dict[str, Any] = field(default_factory=dict)


def stress(
    task: str,
    policy: str,
    rides: int,
    *,
    profile: str = "harsh",
    seed: int = 0,
    worst: int = DEFAULT_WORST,
    batch: int = DEFAULT_BATCH,
    quiet: bool = True,
    should_stop: Callable[[], bool] | None = None,
    signum: Callable[[], int | None] | None = None,
    env_kwargs: dict[str, Any] | None = None,
    on_start: Callable[[str], None] | None = None,
) -> StressResult:
    """Ride ``rides`` rides of ``task`` with ``policy`` (see the module docs).

    ``should_stop()`` is polled every step; when it turns true the run ends
    with the finished rides (``partial``). ``env_kwargs`` (tests) are added
    to the policy's. Bad input raises a ``ValueError`` subclass before
    anything runs. ``on_start(text)`` is called once the inputs are checked,
    just before the first ride."""
    from velogym import _core

    env_id(task)
    rides, batch, worst = int(rides), int(batch), int(worst)
    if rides < 1:
        raise EvaluationError(f"--rides = {rides} must be at least 1")
    if batch < 1:
        raise EvaluationError(f"--batch = {batch} must be at least 1")
    if worst < 0:
        raise EvaluationError(f"--worst = {worst} must be at least 0")
    if int(seed) < 0 or int(seed) + rides > 2**64:
        raise EvaluationError(f"--seed = {seed}: the ride seeds seed + k must be in [0, 2**64)")
    source = load_policy(policy, task)
    try:
        randomization = _core.randomization_profile(profile)
    except (ValueError, KeyError) as err:
        raise EvaluationError(f"--profile {profile!r}: {err}") from None
    if isinstance(randomization, str):  # the core gives the profile as JSON text
        randomization = json.loads(randomization)
    kwargs = {**source.env_kwargs, **(env_kwargs or {}), "randomization": randomization}
    size = min(batch, rides)
    envs: dict[int, Any] = {size: make_vec_env(task, size, kwargs)}
    source.actor(envs[size])  # a policy that does not fit fails here, before any ride
    # The baselines ride whole episodes in the core (no Python per step), in
    # chunks small enough to notice a signal within a fraction of a second;
    # the rides are the same arithmetic as in the vector env.
    rollout = None
    if source.kind == "baseline":
        policy_json = json.dumps({"kind": source.details["baseline"]})
        rollout = _core.Rollout(envs[size].config_json, policy_json, 0)
        probe = make_vec_env(task, 1, kwargs)
    if on_start is not None:
        on_start(
            f"{rides} rides of {env_id(task)} with {source.name} (profile {profile}, seeds "
            f"{seed}..{int(seed) + rides - 1}) "
            + (f"in the core, {ROLLOUT_CHUNK} at a time" if rollout else f"in batches of {size}")
        )

    import velogym

    keys = stat_keys()
    stats: dict[str, np.ndarray] = {k: np.full(rides, np.nan) for k in keys}
    stats["end_reason"] = np.full(rides, "", dtype=object)
    finished = np.zeros(rides, dtype=bool)
    top: list[_Worst] = []  # the worst rides of the completed batches (at most `worst`)
    candidates: list[_Worst] = []  # rides of the current batch that may join them
    failures = [0]
    bar = _Progress(rides, progress_enabled(quiet), "ride", desc=f"stress {source.name}")
    start_time = time.perf_counter()
    stopped = False
    try:
        first = 0
        while first < rides:
            if should_stop is not None and should_stop():
                stopped = True
                break
            m = min(batch, rides - first)
            if rollout is not None:
                m = min(m, ROLLOUT_CHUNK)
                vec = probe
            else:
                vec = envs.get(m)
                if vec is None:
                    vec = envs[m] = make_vec_env(task, m, kwargs)
            chunk_returns = np.full(m, np.nan)

            def replay(i, first=first, vec=vec):
                if rollout is None:
                    return vec.replay_options(i)
                # The options of a ride are fixed at its reset: reset a probe env with its seed.
                vec.reset_each([int(seed) + first + i], [None])
                return vec.replay_options(0)

            def on_end(idx, now, first=first, chunk_returns=chunk_returns, top=top, replay=replay):
                rets = np.asarray(now["return"], dtype=np.float64)
                for i in idx:
                    i = int(i)
                    k = first + i
                    for key in keys:
                        stats[key][k] = float(now[key][i])
                    reason = now.get("end_reason")
                    stats["end_reason"][k] = "" if reason is None else str(reason[i])
                    finished[k] = True
                    if any(stats[f][k] > 0 for f in FAILURES):
                        failures[0] += 1
                    ret = float(rets[i])
                    chunk_returns[i] = ret
                    if worst == 0:
                        continue
                    # Rides known to be worse (lower return, ties: lower index) that any
                    # report containing ride k also contains: if `worst` of them exist,
                    # ride k is not among the worst.
                    lower = sum(1 for w in top if w.key < (ret, k))
                    earlier = chunk_returns[:i]
                    lower += int(np.count_nonzero(earlier <= ret))
                    if lower < worst:
                        one = {key: float(now[key][i]) for key in keys}
                        one["end_reason"] = stats["end_reason"][k]
                        candidates.append(_Worst(k, ret, replay(i), one))
                bar.update(len(idx), failures=failures[0])

            ride_seeds = [int(seed) + first + i for i in range(m)]
            if rollout is not None:
                values, reasons = rollout.ride(ride_seeds, None)
                now: dict[str, Any] = {
                    k: values[:, j] for j, k in enumerate(_core.EPISODE_STAT_KEYS)
                }
                now["end_reason"] = np.array(reasons, dtype=object)
                on_end(np.arange(m), now)
            else:
                actor = source.actor(vec)
                actor.context = f" (rides {first}..{first + m - 1})"
                run_first_episodes(vec, actor, ride_seeds, [None] * m, on_end=on_end,
                                   should_stop=should_stop)  # fmt: skip
            if not finished[first : first + m].all():
                stopped = True
                break
            top = sorted(top + candidates, key=lambda w: w.key)[:worst]
            candidates.clear()
            first += m
    finally:
        bar.close()
        for vec in envs.values():
            vec.close()
        if rollout is not None:
            probe.close()
    seconds = time.perf_counter() - start_time
    unfinished = np.flatnonzero(~finished)
    included = int(unfinished[0]) if unfinished.size else rides
    chosen = sorted([w for w in top + candidates if w.ride < included], key=lambda w: w.key)
    chosen = chosen[:worst]
    config = {
        "task": task,
        "env_id": env_id(task),
        "policy": source.describe(),
        "profile": {"name": profile, "randomization": randomization},
        "seed": int(seed),
        "rides_requested": rides,
        "worst": worst,
        "velogym_version": velogym.__version__,
    }
    left_out = int(np.count_nonzero(finished[included:]))
    result = StressResult(task, config, source, stats, included, stopped, left_out, None, chosen,
                          seconds, batch)  # fmt: skip
    if signum is not None:
        result.signum = signum()
    result.report = build_report(result)
    return result


def build_report(result: StressResult) -> dict[str, Any]:
    """The content of ``report.json``."""
    n = result.rides
    keys = stat_keys()
    sl = slice(0, n)
    fail = {}
    any_fail = np.zeros(n, dtype=bool)
    for kind in FAILURES:
        flags = np.asarray(result.stats[kind][sl]) > 0
        any_fail |= flags
        p, lo, hi = wilson_interval(int(flags.sum()), n)
        fail[kind] = {"count": int(flags.sum()), "rate": p, "lo": lo, "hi": hi}
    p, lo, hi = wilson_interval(int(any_fail.sum()), n)
    fail["any"] = {"count": int(any_fail.sum()), "rate": p, "lo": lo, "hi": hi}
    percentiles = {}
    for key in keys:
        values = np.asarray(result.stats[key][sl], dtype=np.float64)
        values = values[np.isfinite(values)]
        entry: dict[str, Any] = {"n": int(values.size)}
        if values.size:
            q = np.percentile(values, PERCENTILES)
            entry.update({f"p{p}": float(v) for p, v in zip(PERCENTILES, q, strict=True)})
            entry["mean"] = float(values.mean())
        else:
            entry.update({f"p{p}": None for p in PERCENTILES})
            entry["mean"] = None
        percentiles[key] = entry
    reasons: dict[str, int] = {}
    for r in result.stats["end_reason"][sl]:
        reasons[str(r)] = reasons.get(str(r), 0) + 1
    seed = result.config["seed"]
    return {
        "config": result.config,
        "partial": bool(result.partial),
        "interrupted_by": None if result.signum is None else signal.Signals(result.signum).name,
        "rides": n,
        "rides_left_out": result.left_out,
        "failures": fail,
        "failure_interval": "Wilson score, 95 %",
        "end_reasons": dict(sorted(reasons.items())),
        "percentiles": percentiles,
        "worst": [
            {
                "ride": w.ride,
                "seed": seed + w.ride,
                "return": w.ret,
                "end_reason": w.stats.get("end_reason", ""),
                "file": f"worst/ride-{w.ride}.json",
            }
            for w in result.worst
        ],
    }


def ride_rows(result: StressResult) -> tuple[list[str], list[list[Any]]]:
    keys = stat_keys()
    header = ["ride", "seed", *keys, "end_reason"]
    seed = result.config["seed"]
    rows = [[k, seed + k, *(float(result.stats[key][k]) for key in keys),
             str(result.stats["end_reason"][k])] for k in range(result.rides)]  # fmt: skip
    return header, rows


def worst_scenario(result: StressResult, w: _Worst) -> Any:
    """A worst ride as a :class:`velogym.suites.Scenario`."""
    from velogym import suites

    cfg = result.config
    seed = cfg["seed"] + w.ride
    policy = result.source.name
    description = (
        f"Ride {w.ride} of `velogym stress --task {result.task} --policy {policy} "
        f"--profile {cfg['profile']['name']} --seed {cfg['seed']}` (reset seed {seed}): "
        f"return {w.ret!r}, end reason {w.stats.get('end_reason', '')!r}. Replay with "
        f"`velogym evaluate --scenario ride-{w.ride}.json --policy {policy} --task {result.task}`."
    )
    return suites.Scenario(
        name=f"stress-{result.task}-{w.ride}",
        description=description,
        tasks=(result.task,),
        options=w.options,
        seeds=(seed,),
        expected=dict(w.stats),
    )


def write_outputs(result: StressResult, out_dir: str | Path) -> Path:
    """``report.json``, ``rides.csv`` and ``worst/ride-<k>.json``, into a
    temporary folder next to ``out_dir`` renamed into place when complete."""
    from velogym import report, suites

    with report.atomic_dir(out_dir) as tmp:
        report.write_json(tmp / "report.json", result.report)
        header, rows = ride_rows(result)
        report.write_csv(tmp / "rides.csv", header, rows)
        if result.worst:
            (tmp / "worst").mkdir()
            for w in result.worst:
                suites.write_scenario(
                    tmp / "worst" / f"ride-{w.ride}.json", worst_scenario(result, w)
                )
    return Path(out_dir)


def summary(result: StressResult) -> str:
    """Terminal lines: rides, speed, failure rates, a few percentiles, the worst rides."""
    rep = result.report
    n = result.rides
    minutes = float(np.nansum(result.stats["duration_s"][:n])) / 60.0
    speed = minutes / result.seconds if result.seconds > 0 else math.nan
    seeds = f", seeds {result.config['seed']}..{result.config['seed'] + n - 1}" if n else ""
    lines = [
        f"{n} rides of {env_id(result.task)} with {result.source.name} "
        f"(profile {result.config['profile']['name']}{seeds}) in {result.seconds:.1f} s"
        + ("" if result.source.kind == "baseline" else f", batches of {result.batch}")
        + f": {minutes:,.0f} ride-minutes, {speed:,.0f} ride-minutes/s"
        + (" [PARTIAL]" if result.partial else ""),
        "",
        f"{'failure':<22} {'rides':>7} {'rate':>8}   95% interval",
    ]
    for kind, f in rep["failures"].items():
        if f["rate"] is None or (isinstance(f["rate"], float) and math.isnan(f["rate"])):
            lines.append(f"{kind:<22} {f['count']:>7} {'n/a':>8}")
            continue
        lines.append(f"{kind:<22} {f['count']:>7} {100 * f['rate']:7.2f}%   "
                     f"[{100 * f['lo']:.2f}, {100 * f['hi']:.2f}] %")  # fmt: skip
    lines += ["", f"{'metric':<28} " + " ".join(f"{'p' + str(p):>9}" for p in PERCENTILES)]
    for key in ("return", "mean_abs_cadence_error_rpm", "within_5rpm_fraction", "shifts_per_min",
                "mean_rider_power_w", "duration_s"):  # fmt: skip
        entry = rep["percentiles"].get(key)
        if entry is None or not entry["n"]:
            continue
        lines.append(f"{key:<28} " + " ".join(f"{entry[f'p{p}']:9.2f}" for p in PERCENTILES))
    if rep["worst"]:
        lines += ["", "worst rides (lowest return):"]
        for w in rep["worst"]:
            lines.append(f"  ride {w['ride']:<7} seed {w['seed']:<10} return {w['return']:9.2f}  "
                         f"{w['end_reason']:<12} {w['file']}")  # fmt: skip
    return "\n".join(lines)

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
``fail_cadence`` (``|error|`` > 15 rpm for more than 10 s in a row),
``fail_chatter`` (three shifts within 2 s), ``fail_force_saturated`` (full
force for more than 30 s in a row) and ``any`` of them.

Harsh rides have stretches where nobody could hold the target (a 20 % climb
with a 50 rpm target in the easiest gear at full force, a descent where the
hardest gear spins out with no force): the core knows, step by step, whether
some gear holds the target at no more than full force at that grade and
wind (``target_feasible`` in the infos, ``infeasible_fraction`` per ride).
``failures_feasible`` in the report counts the failures on feasible time
only: ``fail_cadence_feasible`` and ``fail_force_saturated_feasible`` count
only runs of feasible steps (an infeasible step ends a run), chatter is the
same, ``any`` includes a stall on a feasible step. These rank controllers;
the failures over all time mostly measure the profile.

``velogym evaluate --scenario worst/ride-<k>.json --policy P --task T``
replays a worst ride and checks its metrics against ``expected``.

SIGINT (Ctrl-C) and SIGTERM stop the run within a step: the report of the
finished rides is written with ``"partial": true`` and the command exits
with 130 / 143. A partial report holds rides ``0 .. m-1``, the longest run
of finished rides from ride 0 (rides that ended early in the interrupted
batch are left out, so that the partial rates are not biased towards early
failures). The rides run in a worker thread (:func:`stress_stoppably`): a
policy blocked in ``predict`` does not hold the stop, the report is taken
after :data:`STOP_GRACE_S` (or at a second signal). A stop before the
first ride finished writes nothing: ``--out`` keeps its previous report.

The policy's env kwargs follow the evaluation contract of
:mod:`velogym.policies`: what the task fixes is set aside (and said in the
summary and in ``config.policy.env_kwargs_set_aside``).
"""

from __future__ import annotations

import contextlib
import json
import signal
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from velogym.evaluation.basics import DEFAULT_VERSION, resolve_version
from velogym.evaluation.runner import (
    EvaluationError,
    _Progress,
    env_id,
    make_vec_env,
    progress_enabled,
    run_first_episodes,
    stat_keys,
)
from velogym.evaluation.stress_report import (
    CONFIDENCE,
    FAILURES,
    FEASIBLE_FAILURES,
    OUTPUT_FILES,
    PERCENTILES,
    StressResult,
    _Worst,
    build_report,
    ride_rows,
    summary,
    wilson_interval,
    worst_scenario,
    write_outputs,
)
from velogym.policies.baselines import make_policy
from velogym.policies.loading import PolicySource, load_policy
from velogym.policies.model_files import ModelOptions

#: The run's names, and the report's and files' (:mod:`velogym.evaluation.stress_report`).
__all__ = [
    "CONFIDENCE",
    "FAILURES",
    "FEASIBLE_FAILURES",
    "OUTPUT_FILES",
    "PERCENTILES",
    "StopFlag",
    "StressResult",
    "StressRun",
    "build_report",
    "ride_rows",
    "stop_on_signals",
    "stress",
    "stress_stoppably",
    "summary",
    "wilson_interval",
    "worst_scenario",
    "write_outputs",
]

DEFAULT_BATCH = 512
DEFAULT_WORST = 5
#: Seconds a stop waits for the rides to end at their next step before it
#: takes the report of the finished ones (a policy blocked in ``predict``).
STOP_GRACE_S = 0.5
#: Rides per call of the core's rollout for the baselines: a fraction of a
#: second of work, so a signal is noticed between calls.
ROLLOUT_CHUNK = 128


class StopFlag:
    """Set by a signal handler; ``flag()`` is true once a stop was asked."""

    def __init__(self) -> None:
        self.signum: int | None = None
        #: Signals received (a second one stops waiting for the rides).
        self.count = 0

    def __call__(self) -> bool:
        return self.signum is not None

    def set(self, signum: int) -> None:
        self.count += 1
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
class _Chunk:
    """Rides ``first .. first + m - 1``: their stats, which finished, and the
    replayable candidates for the worst rides (for a finished chunk its
    ``worst`` lowest returns; for an interrupted one every finished ride that
    may be among them)."""

    first: int
    stats: dict[str, np.ndarray]
    finished: np.ndarray
    candidates: list[_Worst]


class _Rider:
    """Rides chunks of rides of one policy: the baselines whole episodes in
    the core (no Python per step), the others by stepping a vector env; the
    rides are the same arithmetic either way."""

    def __init__(self, task: str, source: PolicySource, kwargs: dict[str, Any], seed: int,
                 threads: int = 0, version: int = DEFAULT_VERSION) -> None:  # fmt: skip
        from velogym import _core

        self.task, self.source, self.kwargs, self.seed = task, source, kwargs, int(seed)
        self.version = version
        self.envs: dict[int, Any] = {}
        self.rollout = None
        if source.kind == "baseline":
            self.probe = make_vec_env(task, 1, kwargs, source.name, version)
            # The core's whole configuration (kind and every parameter): pid-both-v3 is
            # the core's pid_both with its own parameters.
            baseline = make_policy(source.details["baseline"], self.probe)
            policy_json = json.dumps(baseline.config)
            self.rollout = _core.Rollout(self.probe.config_json, policy_json, int(threads))
        else:
            source.actor(self.vec(1))  # a policy that does not fit fails here, before any ride

    def vec(self, m: int) -> Any:
        if m not in self.envs:
            self.envs[m] = make_vec_env(self.task, m, self.kwargs, self.source.name, self.version)
        return self.envs[m]

    def close(self) -> None:
        for vec in self.envs.values():
            vec.close()
        if self.rollout is not None:
            self.probe.close()

    def ride(self, first: int, m: int, worst: int, *,
             should_stop: Callable[[], bool] | None = None,
             on_rides: Callable[[int, int], None] | None = None) -> _Chunk:  # fmt: skip
        """Rides ``first .. first + m - 1`` (seeds ``seed + k``); ``should_stop``
        is polled every step (vector env); ``on_rides(ended, failed)`` after
        each step where rides end."""
        from velogym import _core

        keys = stat_keys()
        stats: dict[str, np.ndarray] = {k: np.full(m, np.nan) for k in keys}
        stats["end_reason"] = np.full(m, "", dtype=object)
        finished = np.zeros(m, dtype=bool)
        returns = np.full(m, np.nan)
        candidates: list[_Worst] = []
        vec = self.probe if self.rollout is not None else self.vec(m)

        def replay(i: int) -> dict[str, Any]:
            if self.rollout is None:
                return vec.replay_options(i)
            # The options of a ride are fixed at its reset: reset the probe env with its seed.
            vec.reset_each([self.seed + first + i], [None])
            return vec.replay_options(0)

        def on_end(idx: np.ndarray, now: dict[str, Any]) -> None:
            rets = np.asarray(now["return"], dtype=np.float64)
            failed = 0
            for i in idx:
                i = int(i)
                for key in keys:
                    stats[key][i] = float(now[key][i])
                reason = now.get("end_reason")
                stats["end_reason"][i] = "" if reason is None else str(reason[i])
                finished[i] = True
                failed += int(any(stats[f][i] > 0 for f in FAILURES))
                ret = float(rets[i])
                returns[i] = ret
                # Rides of this chunk known to be worse (lower return, ties: lower index)
                # that any report containing ride i also contains: if `worst` of them
                # exist, ride i is not among the worst.
                if worst and int(np.count_nonzero(returns[:i] <= ret)) < worst:
                    one = {key: float(now[key][i]) for key in keys}
                    one["end_reason"] = stats["end_reason"][i]
                    candidates.append(_Worst(first + i, ret, replay(i), one))
            if on_rides is not None:
                on_rides(len(idx), failed)

        ride_seeds = [self.seed + first + i for i in range(m)]
        if self.rollout is not None:
            values, reasons = self.rollout.ride(ride_seeds, None)
            now: dict[str, Any] = {k: values[:, j] for j, k in enumerate(_core.EPISODE_STAT_KEYS)}
            now["end_reason"] = np.array(reasons, dtype=object)
            on_end(np.arange(m), now)
        else:
            actor = self.source.actor(vec)
            actor.context = f" (rides {first}..{first + m - 1})"
            run_first_episodes(vec, actor, ride_seeds, [None] * m, on_end=on_end,
                               should_stop=should_stop)  # fmt: skip
        if finished.all():
            candidates = sorted(candidates, key=lambda w: w.key)[:worst]
        return _Chunk(first, stats, finished, candidates)


def ride_chunk(task: str, policy: str, options: ModelOptions | None, kwargs: dict[str, Any],
               seed: int, first: int, m: int, worst: int,
               version: int = DEFAULT_VERSION) -> _Chunk:  # fmt: skip
    """One chunk of a stress run, from names and numbers only: the Ray task of
    ``velogym stress --ray`` (the policy is loaded on the node that runs it)."""
    rider = _Rider(task, load_policy(policy, task, options), kwargs, seed, threads=1,
                   version=version)  # fmt: skip
    try:
        return rider.ride(first, m, worst)
    finally:
        rider.close()


class StressRun:
    """A stress run, checked and ready (see :func:`stress` for the
    arguments): :meth:`run` rides, :meth:`result` is the report of the rides
    finished so far at any moment, from any thread (a stop that cannot wait
    for a policy blocked in ``predict`` takes it while the rides go on)."""

    def __init__(self, task: str, policy: str, rides: int, *, profile: str = "harsh",
                 seed: int = 0, worst: int = DEFAULT_WORST, batch: int = DEFAULT_BATCH,
                 quiet: bool = True, env_kwargs: dict[str, Any] | None = None,
                 ray: bool = False, options: ModelOptions | None = None,
                 version: int | None = None) -> None:  # fmt: skip
        from velogym import _core

        env_id(task) if version is None else env_id(task, version)
        rides, batch, worst = int(rides), int(batch), int(worst)
        if rides < 1:
            raise EvaluationError(f"--rides = {rides} must be at least 1")
        if batch < 1:
            raise EvaluationError(f"--batch = {batch} must be at least 1")
        if worst < 0:
            raise EvaluationError(f"--worst = {worst} must be at least 0")
        if int(seed) < 0 or int(seed) + rides > 2**64:
            raise EvaluationError(f"--seed = {seed}: the ride seeds seed + k must be in [0, 2**64)")
        self.task, self.policy, self.rides, self.worst = task, policy, rides, worst
        self.profile, self.seed, self.ray = profile, int(seed), ray
        self.source = load_policy(policy, task, options)
        self.version = resolve_version(version, [self.source])
        try:
            randomization = _core.randomization_profile(profile)
        except (ValueError, KeyError) as err:
            raise EvaluationError(f"--profile {profile!r}: {err}") from None
        if isinstance(randomization, str):  # the core gives the profile as JSON text
            randomization = json.loads(randomization)
        self.randomization = randomization
        self.kwargs = {**self.source.env_kwargs, **(env_kwargs or {}),
                       "randomization": randomization}  # fmt: skip
        self.rider = _Rider(task, self.source, self.kwargs, self.seed, version=self.version)
        # The core's rollout is not polled for signals while it rides: chunks of a
        # fraction of a second of work keep a local run responsive.
        in_core = self.rider.rollout is not None
        self.step = min(batch, ROLLOUT_CHUNK) if in_core and not ray else batch
        self.chunks = [(first, min(self.step, rides - first))
                       for first in range(0, rides, self.step)]  # fmt: skip
        keys = stat_keys()
        self.stats: dict[str, np.ndarray] = {k: np.full(rides, np.nan) for k in keys}
        self.stats["end_reason"] = np.full(rides, "", dtype=object)
        self.finished = np.zeros(rides, dtype=bool)
        self.candidates: list[_Worst] = []
        self.failures = 0
        self.bar = _Progress(rides, progress_enabled(quiet), "ride",
                             desc=f"stress {self.source.name}")  # fmt: skip
        self._lock = threading.Lock()
        self._start = time.perf_counter()

    def describe(self) -> str:
        """What is about to run (one line)."""
        how = ("as Ray tasks, " if self.ray else "") + (
            f"in the core, {self.step} at a time" if self.rider.rollout
            else f"in batches of {self.step}"
        )  # fmt: skip
        return (f"{self.rides} rides of {env_id(self.task, self.version)} with {self.source.name} (profile "
                f"{self.profile}, seeds {self.seed}..{self.seed + self.rides - 1}) {how}")  # fmt: skip

    def _on_rides(self, ended: int, failed: int) -> None:
        self.failures += failed
        self.bar.update(ended, failures=self.failures)

    def _merge(self, chunk: _Chunk) -> None:
        sl = slice(chunk.first, chunk.first + chunk.finished.size)
        with self._lock:
            for key, values in chunk.stats.items():
                self.stats[key][sl] = values
            self.finished[sl] = chunk.finished
            self.candidates.extend(chunk.candidates)

    def run(self, should_stop: Callable[[], bool] | None = None) -> None:
        """Ride every chunk, or until ``should_stop()`` (polled every step)."""
        self._start = time.perf_counter()
        try:
            if self.ray:
                self._run_on_ray(should_stop)
            else:
                for first, m in self.chunks:
                    if should_stop is not None and should_stop():
                        break
                    chunk = self.rider.ride(first, m, self.worst, should_stop=should_stop,
                                            on_rides=self._on_rides)  # fmt: skip
                    self._merge(chunk)
                    if not chunk.finished.all():
                        break
        finally:
            self.bar.close()
            self.rider.close()

    def _run_on_ray(self, should_stop: Callable[[], bool] | None) -> None:
        from velogym import cluster

        spec = cluster.portable_spec(self.policy)
        options = None if self.source.options is None else self.source.options.portable()

        def done(_i: int, chunk: _Chunk) -> None:
            failed = np.zeros(chunk.finished.size, dtype=bool)
            for f in FAILURES:
                failed |= chunk.stats[f] > 0
            self._on_rides(chunk.finished.size, int(failed.sum()))
            self._merge(chunk)

        cluster.map_chunks(
            ride_chunk, [(self.task, spec, options, self.kwargs, self.seed, first, m, self.worst,
                          self.version) for first, m in self.chunks],
            on_done=done, should_stop=should_stop)  # fmt: skip

    def result(self, signum: int | None = None) -> StressResult:
        """The report of rides ``0 .. m-1``, the longest run of finished rides
        from ride 0 (``signum``: the signal that stopped the run)."""
        import velogym

        with self._lock:
            stats = {k: v.copy() for k, v in self.stats.items()}
            finished = self.finished.copy()
            candidates = list(self.candidates)
        unfinished = np.flatnonzero(~finished)
        included = int(unfinished[0]) if unfinished.size else self.rides
        chosen = sorted([w for w in candidates if w.ride < included],
                        key=lambda w: w.key)[: self.worst]  # fmt: skip
        config = {
            "task": self.task,
            "task_version": self.version,
            "env_id": env_id(self.task, self.version),
            "policy": self.source.describe(),
            "profile": {"name": self.profile, "randomization": self.randomization},
            "seed": self.seed,
            "rides_requested": self.rides,
            "worst": self.worst,
            "velogym_version": velogym.__version__,
        }
        left_out = int(np.count_nonzero(finished[included:]))
        result = StressResult(self.task, config, self.source, stats, included,
                              included < self.rides, left_out, signum, chosen,
                              time.perf_counter() - self._start, self.step)  # fmt: skip
        result.report = build_report(result)
        return result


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
    ray: bool = False,
    options: ModelOptions | None = None,
    version: int | None = None,
) -> StressResult:
    """Ride ``rides`` rides of ``task`` with ``policy`` (see the module docs).

    ``should_stop()`` is polled every step; when it turns true the run ends
    with the finished rides (``partial``). ``env_kwargs`` (tests) are added
    to the policy's; ``options`` name what a ``.zip`` model was trained with
    (``--vecnormalize``, ``--env-kwargs``); ``version``: the task version (None: the
    policy's recorded one, else 1). Bad input raises a ``ValueError`` subclass before
    anything runs. ``on_start(text)`` is called once the inputs are checked,
    just before the first ride. With ``ray`` (a runtime connected by
    :func:`velogym.cluster.connect`) every ``batch`` of rides is one Ray
    task; the result is the same, bit for bit."""
    run = StressRun(task, policy, rides, profile=profile, seed=seed, worst=worst, batch=batch,
                    quiet=quiet, env_kwargs=env_kwargs, ray=ray, options=options,
                    version=version)  # fmt: skip
    if on_start is not None:
        on_start(run.describe())
    run.run(should_stop)
    return run.result(None if signum is None else signum())


def stress_stoppably(flag: StopFlag, on_start: Callable[[str], None], **kwargs: Any
                     ) -> StressResult | None:  # fmt: skip
    """:class:`StressRun` ``(**kwargs)`` built and ridden in a worker thread,
    stopped by ``flag`` (set by SIGINT / SIGTERM, :func:`stop_on_signals`):
    the rides stop at their next step; if they have not within
    :data:`STOP_GRACE_S` (a policy blocked in ``predict``), or at a second
    signal, the report is taken of the rides finished so far and the worker
    is left behind (``result.abandoned``; the caller exits the process).
    None when the stop came before the first ride."""
    from velogym import output

    started: list[StressRun] = []

    def ride() -> None:
        started.append(StressRun(**kwargs))
        on_start(started[0].describe())
        started[0].run(flag)

    worker = output.Worker(ride, name="velogym-stress")
    deadline = None
    while not worker.wait():
        if flag() and deadline is None:
            deadline = time.monotonic() + STOP_GRACE_S
        if deadline is not None and (time.monotonic() > deadline or flag.count > 1):
            break
    if not worker.alive:
        worker.result()  # re-raises what the run raised
    if not started:
        return None
    result = started[0].result(flag.signum)
    result.abandoned = worker.alive
    return result

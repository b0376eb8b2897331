"""``velogym evaluate``: policies on a benchmark suite, with per-episode
metrics, bootstrap confidence intervals and a fuzzy-normalized score.

The episodes of the suite for the task (scenario x seed) run ``--batch`` at a
time (default 64: the whole standard suite at once) in a native vector env per
policy (``gymnasium.make_vec("velogym/<Task>-v1", num_envs=batch,
**policy_env_kwargs)``), reset with ``reset_each(seeds, options)``; the env is
stepped until every sub-env has finished its first episode, whose stats are
read from ``episode_stats()`` at the step it ends. With ``--ray`` each batch
is a Ray task (:mod:`velogym.cluster`); an episode's numbers depend only on
its seed and options, so neither the batch size nor Ray changes a number.

| output (in ``--out``) | holds |
| --- | --- |
| ``results.json`` | the configuration (task, suite name and version, scenarios and seeds, policies and their env kwargs, bootstrap settings, velogym version) and every number below |
| ``episodes.csv`` | one row per policy x episode: ``policy, scenario, seed``, every key of ``velogym.EPISODE_STAT_KEYS``, ``end_reason`` |
| ``cadence_error.png`` | the distribution of the per-step cadence error (target - cadence) of each policy |
| ``example_ride.png`` | the first scenario's first seed ridden by each policy: cadence and target, gear, force, grade against distance |
| ``pareto.png`` | each policy's mean cadence error against its shifts per km, and its force variation per second beside it |

The numbers, per policy, per scenario and over the suite (strata = scenarios):

| quantity | how |
| --- | --- |
| mean, IQM of every episode metric | over the suite with 95 % stratified-bootstrap percentile CIs (``velogym.metrics.aggregate``, ``--reps`` resamples, ``--seed``); per scenario with CIs for the return (``lo``, ``hi`` null for the others) |
| normalized score | ``100 (R - R_constant) / (R_fuzzy - R_constant)`` of the per-scenario mean returns; the fuzzy reference is ``fuzzy-force`` (cadence), ``fuzzy-shift`` (shift), ``fuzzy-both`` (ride). Over the suite: the IQM over the scenarios (``normalized_score_iqm``, the table's ``norm.``), as rliable aggregates tasks, so that no one scenario (a descent where every gear spins out) rules the suite; and their mean (``normalized_score``) |
| probability of improvement | P(return of X > return of Y) for every ordered pair (``velogym.metrics.probability_of_improvement``) |
| paired differences | the evaluated policy minus each other one, episode by episode on the same episodes: the mean difference of the return, cadence error, shifts per km, reversals, chatter, force variation and stalls with its 95 % stratified-bootstrap CI (``paired_differences``; an interval that excludes 0 is a difference beyond the noise of the episodes) |

The two reference policies of the normalized score are run too when they are
not among the policies asked for (role ``"reference"`` in ``results.json``).
The same suite, policies and ``--seed`` give bit-identical ``results.json``
and ``episodes.csv`` (no wall-clock times in them).

A scenario with ``expected`` stats (a worst ride written by ``velogym
stress``) is also checked: the first policy's episode of its first seed is
compared key by key with them (``"replay"`` in ``results.json``).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from velogym.evaluation.basics import (
    CONFIDENCE,
    DEFAULT_BATCH,
    DEFAULT_SUITE,
    DEFAULT_VERSION,
    TASKS,
    TRACE_KEYS,
    EpisodeRun,
    EvaluationError,
    EvaluationResult,
    env_id,
    make_vec_env,
    resolve_version,
    stat_keys,
)
from velogym.evaluation.results import (
    compute_results,
    results_document,
    summary_table,
    write_outputs,
)
from velogym.policies.loading import (
    PolicyError,
    PolicySource,
    PolicyStepError,
    load_policy,
    reference,
)
from velogym.policies.model_files import ModelOptions

__all__ = [
    "DEFAULT_SUITE",
    "TASKS",
    "EpisodeRun",
    "EvaluationError",
    "EvaluationResult",
    "env_id",
    "evaluate",
    "make_vec_env",
    "run_first_episodes",
]

# ---------------------------------------------------------------------------
# the rollout


def run_first_episodes(
    vec: Any,
    actor: Callable[[np.ndarray, np.ndarray], Any],
    seeds: Sequence[int],
    options: Sequence[Mapping[str, Any] | None],
    *,
    on_reset: Callable[[Any, Any], None] | None = None,
    on_step: Callable[[Any, np.ndarray], None] | None = None,
    on_end: Callable[[np.ndarray, dict[str, np.ndarray]], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> tuple[dict[str, np.ndarray], np.ndarray, int]:
    """Reset ``vec`` with ``reset_each(seeds, options)`` and step it with
    ``actor(obs, episode_start)`` until every sub-env has finished its first
    episode (or ``should_stop()`` is true, polled every step).

    ``on_step(infos, running)`` sees each step's infos and the mask of the
    sub-envs whose first episode was running in that step;
    ``on_end(indices, stats)`` is called at the step where episodes end,
    before the next step (so ``vec.replay_options(i)`` still describes them),
    with the ``episode_stats()`` arrays. Returns ``(stats, finished, steps)``:
    the stats of each sub-env's first episode (float arrays, and
    ``end_reason`` an object array of str; unfinished sub-envs NaN / ""), the
    finished mask and the number of steps taken.
    """
    n = int(vec.num_envs)
    obs, infos = vec.reset_each(list(seeds), list(options))
    if on_reset is not None:
        on_reset(obs, infos)
    keys = stat_keys()
    stats: dict[str, np.ndarray] = {k: np.full(n, np.nan) for k in keys}
    stats["end_reason"] = np.full(n, "", dtype=object)
    finished = np.zeros(n, dtype=bool)
    starts = np.ones(n, dtype=bool)
    steps = 0
    while not finished.all():
        if should_stop is not None and should_stop():
            break
        actions = actor(obs, starts)
        try:
            obs, _, terminated, truncated, infos = vec.step(actions)
        except ValueError as err:  # an action the env refuses (e.g. a discrete value out of range)
            name = getattr(actor, "name", None)
            if name is None:
                raise
            raise PolicyStepError(
                f"policy {name!r} at step {steps + 1}{getattr(actor, 'context', '')}: the env "
                f"refused its actions: {err}"
            ) from None
        steps += 1
        running = ~finished
        if on_step is not None:
            on_step(infos, running)
        starts = np.logical_or(terminated, truncated)
        ended = starts & running
        if ended.any():
            now = infos.get("episode_stats") if isinstance(infos, Mapping) else None
            if now is None:
                now = vec.episode_stats()
            idx = np.flatnonzero(ended)
            for k in keys:
                stats[k][idx] = np.asarray(now[k], dtype=np.float64)[idx]
            reasons = now.get("end_reason")
            if reasons is not None:
                for i in idx:
                    stats["end_reason"][i] = str(reasons[i])
            finished |= ended
            if on_end is not None:
                on_end(idx, now)
    return stats, finished, steps


class _Recorder:
    """Per-step cadence errors of running episodes and the trace of episode 0."""

    def __init__(self) -> None:
        self.errors: list[np.ndarray] = []
        self.trace: dict[str, list[float]] = {k: [] for k in TRACE_KEYS}

    def _add_trace(self, infos: Any) -> None:
        for k in TRACE_KEYS:
            if k in infos:
                self.trace[k].append(float(np.asarray(infos[k])[0]))

    def on_reset(self, obs: Any, infos: Any) -> None:
        self._add_trace(infos)

    def on_step(self, infos: Any, running: np.ndarray) -> None:
        errors = infos.get("cadence_error_rpm")
        if errors is not None:
            self.errors.append(np.asarray(errors, dtype=np.float64)[running].astype(np.float32))
        if running[0]:
            self._add_trace(infos)

    def result(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        errors = np.concatenate(self.errors) if self.errors else np.zeros(0, np.float32)
        trace = {k: np.asarray(v) for k, v in self.trace.items() if v}
        if "cadence_rpm" in trace and "cadence_error_rpm" in trace:
            trace["target_cadence_rpm"] = trace["cadence_rpm"] + trace["cadence_error_rpm"]
        return errors, trace


# ---------------------------------------------------------------------------
# the whole evaluation


def _load_scenarios(task: str, suite: str | None, scenario_file: str | None):
    from velogym import suites

    if scenario_file is not None:
        scen = suites.load_scenario(scenario_file)
        if task not in scen.tasks:
            raise EvaluationError(
                f"{scenario_file}: scenario {scen.name!r} is for tasks {list(scen.tasks)}, "
                f"not for {task!r}"
            )
        info = {"suite": None, "scenario_file": str(scenario_file)}
        return [scen], info
    name = DEFAULT_SUITE if suite is None else suite
    loaded = suites.load(name)
    scenarios = loaded.for_task(task)
    if not scenarios:
        raise EvaluationError(f"suite {name!r} has no scenario for task {task!r}")
    info = {"suite": {"name": loaded.name, "version": loaded.version}, "scenario_file": None}
    return scenarios, info


def prepare(
    task: str,
    policies: Sequence[str],
    *,
    suite: str | None = None,
    scenario_file: str | None = None,
    seed: int = 0,
    reps: int = 2000,
    options: ModelOptions | None = None,
    version: int | None = None,
) -> tuple[EvaluationResult, list[tuple[PolicySource, str]]]:
    """Check every input and load the policies (nothing is run or written);
    ``options`` are for ``policies[0]`` (a ``.zip`` model). ``version``: the task
    version, None for the one the trained policies record (:func:`~velogym.evaluation.basics.resolve_version`)."""
    env_id(task) if version is None else env_id(task, version)
    if not policies:
        raise EvaluationError("give at least one policy")
    if int(reps) < 1:
        raise EvaluationError(f"--reps = {reps} must be at least 1")
    if not 0 <= int(seed) < 2**64:
        raise EvaluationError(f"--seed = {seed} must be in [0, 2**64)")
    if suite is not None and scenario_file is not None:
        raise EvaluationError("give a suite or a scenario file, not both")
    scenarios, where = _load_scenarios(task, suite, scenario_file)
    sources: list[tuple[PolicySource, str]] = []
    seen: set[str] = set()
    for i, spec in enumerate(policies):
        source = load_policy(spec, task, options if i == 0 else None)
        if source.name in seen:
            raise EvaluationError(f"policy {source.name!r} is given twice")
        seen.add(source.name)
        sources.append((source, "evaluated" if i == 0 else "compared"))
    notes = []
    version = resolve_version(version, [src for src, _ in sources])
    for ref in ("constant", reference(task, version)):
        if ref not in seen:
            sources.append((load_policy(ref, task), "reference"))
            seen.add(ref)
            notes.append(ref)
    episodes = [(j, int(s)) for j, scen in enumerate(scenarios) for s in scen.seeds]
    import velogym

    config = {
        "task": task,
        "task_version": int(version),
        "env_id": env_id(task, version),
        **where,
        "scenarios": [{"name": s.name, "seeds": [int(x) for x in s.seeds]} for s in scenarios],
        "episodes": len(episodes),
        "policies": [{**src.describe(), "role": role} for src, role in sources],
        "bootstrap": {"reps": int(reps), "seed": int(seed), "confidence": CONFIDENCE,
                      "strata": "scenarios", "method": "stratified bootstrap, percentile"},
        "normalized_score": {"0": "constant", "100": reference(task, version),
                             "from": "per-scenario mean returns; normalized_score_iqm: their "
                                     "IQM over the scenarios, normalized_score: their mean"},
        "velogym_version": velogym.__version__,
    }  # fmt: skip
    ev = EvaluationResult(task, config, scenarios, episodes, runs=[], version=int(version))
    if notes:
        ev.notes.append(
            f"also ran {' and '.join(notes)} as the reference{'s' if len(notes) > 1 else ''} "
            f"of the normalized score (0 = constant, 100 = {reference(task, version)})"
        )
    for src, _ in sources:
        ev.notes.extend(src.notes)
    ev.notes.extend(note for src, _ in sources if (note := src.contract_note()) is not None)
    return ev, sources


class _Progress:
    """A tqdm bar over all policies' steps, or nothing."""

    def __init__(self, total: int, enabled: bool, unit: str, desc: str = "") -> None:
        self.bar = None
        if not enabled:
            return
        try:
            from tqdm import tqdm
        except ImportError:
            return
        self.bar = tqdm(total=total, unit=unit, desc=desc, file=sys.stderr, leave=False,
                        dynamic_ncols=True)  # fmt: skip

    def update(self, n: int = 1, **postfix: Any) -> None:
        if self.bar is not None:
            if postfix:
                self.bar.set_postfix(postfix, refresh=False)
            self.bar.update(n)

    def describe(self, desc: str) -> None:
        if self.bar is not None:
            self.bar.set_description(desc, refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def progress_enabled(quiet: bool) -> bool:
    return not quiet and sys.stderr.isatty()


def _max_steps(vec: Any) -> int:
    import json

    try:
        steps = json.loads(vec.config_json)["episode"]["max_episode_steps"]
    except (KeyError, TypeError, ValueError, AttributeError):
        steps = None
    if steps is None:
        import velogym

        steps = velogym.MAX_EPISODE_STEPS
    return int(steps)


@dataclass
class _Part:
    """One batch of a policy's episodes: their stats, the per-step cadence
    errors of the running episodes, the trace of the batch's first episode."""

    stats: dict[str, np.ndarray]
    errors: np.ndarray
    trace: dict[str, np.ndarray]
    steps: int
    seconds: float


def _ride_part(source: PolicySource, vec: Any, seeds: Sequence[int],
               options: Sequence[Any], on_step: Callable[[int], None] | None = None) -> _Part:  # fmt: skip
    """Run the first episode of every sub-env of ``vec``; ``on_step(done)``
    after each step with the number of episodes finished so far."""
    recorder = _Recorder()
    t0 = time.perf_counter()
    done = [0]

    def on_end(idx, _stats):
        done[0] += len(idx)

    def step(infos, running):
        recorder.on_step(infos, running)
        if on_step is not None:
            on_step(done[0])

    stats, _, steps = run_first_episodes(vec, source.actor(vec), seeds, options,
                                         on_reset=recorder.on_reset, on_step=step,
                                         on_end=on_end)  # fmt: skip
    errors, trace = recorder.result()
    return _Part(stats, errors, trace, steps, time.perf_counter() - t0)


def episode_chunk(task: str, policy: str, model_options: ModelOptions | None,
                  env_kwargs: Mapping[str, Any], seeds: Sequence[int],
                  options: Sequence[Any], version: int = DEFAULT_VERSION) -> _Part:  # fmt: skip
    """One batch of episodes from names and numbers only: the Ray task of
    ``velogym evaluate --ray`` (the policy is loaded on the node that runs it)."""
    source = load_policy(policy, task, model_options)
    vec = make_vec_env(task, len(seeds), env_kwargs, version=version)
    try:
        return _ride_part(source, vec, seeds, options)
    finally:
        vec.close()


def _merge(source: PolicySource, role: str, parts: Sequence[_Part]) -> EpisodeRun:
    """The batches of one policy, in order, as one run."""
    stats = {k: np.concatenate([p.stats[k] for p in parts]) for k in parts[0].stats}
    errors = np.concatenate([p.errors for p in parts])
    return EpisodeRun(source, role, stats, errors, parts[0].trace, max(p.steps for p in parts),
                      sum(p.seconds for p in parts))  # fmt: skip


def evaluate(
    task: str,
    policies: Sequence[str],
    *,
    suite: str | None = None,
    scenario_file: str | None = None,
    seed: int = 0,
    reps: int = 2000,
    quiet: bool = True,
    batch: int = DEFAULT_BATCH,
    ray: bool = False,
    options: ModelOptions | None = None,
    version: int | None = None,
) -> EvaluationResult:
    """Run every policy on the suite's episodes of ``task`` and compute the
    aggregates (see the module docs). ``policies[0]`` is the one evaluated,
    the others are compared with it; ``options`` name what ``policies[0]``,
    a ``.zip`` model, was trained with (``--vecnormalize``, ``--env-kwargs``).
    Episodes run ``batch`` at a time in a
    native vector env; with ``ray`` (a runtime connected by
    :func:`velogym.cluster.connect`) every batch is one Ray task. Neither
    changes a number. ``version``: the task version (None: the one the trained
    policies record, else 1; :func:`~velogym.evaluation.basics.resolve_version`).
    Raises a ``ValueError`` subclass on bad input, before anything is run."""
    start = time.perf_counter()
    if int(batch) < 1:
        raise EvaluationError(f"--batch = {batch} must be at least 1")
    ev, sources = prepare(task, policies, suite=suite, scenario_file=scenario_file, seed=seed,
                          reps=reps, options=options, version=version)  # fmt: skip
    n = len(ev.episodes)
    seeds = [s for _, s in ev.episodes]
    options = [ev.scenarios[j].options for j, _ in ev.episodes]
    slices = [slice(a, min(a + int(batch), n)) for a in range(0, n, int(batch))]
    # Build an env and actor of every policy first: one that does not fit fails before any rollout.
    envs = {}
    for source, _ in sources:
        envs[source.name] = make_vec_env(task, slices[0].stop - slices[0].start, source.env_kwargs,
                                         source.name, ev.version)  # fmt: skip
        source.actor(envs[source.name])
    try:
        if ray:
            _run_on_ray(ev, task, sources, seeds, options, slices, quiet)
        else:
            _run_locally(ev, task, sources, envs, seeds, options, slices, quiet)
    finally:
        for vec in envs.values():
            vec.close()
    ev.results = compute_results(ev, int(reps), int(seed))
    ev.seconds = time.perf_counter() - start
    return ev


def _run_locally(ev: EvaluationResult, task: str, sources: Sequence[tuple[PolicySource, str]],
                 envs: dict[str, Any], seeds: Sequence[int], options: Sequence[Any],
                 slices: Sequence[slice], quiet: bool) -> None:  # fmt: skip
    n = len(seeds)
    limits = {name: _max_steps(vec) for name, vec in envs.items()}
    bar = _Progress(sum(limits.values()) * len(slices), progress_enabled(quiet), "step")
    try:
        for source, role in sources:
            bar.describe(source.name)
            limit = limits[source.name]
            parts = []
            for sl in slices:
                size = sl.stop - sl.start
                vec = envs[source.name]
                if int(vec.num_envs) != size:
                    vec.close()
                    vec = envs[source.name] = make_vec_env(
                        task, size, source.env_kwargs, version=ev.version
                    )
                before = sum(p.stats["return"].size for p in parts)

                def on_step(done, before=before):
                    bar.update(1, episodes=f"{before + done}/{n}")

                part = _ride_part(source, vec, seeds[sl], options[sl], on_step)
                bar.update(max(0, limit - part.steps))
                parts.append(part)
            ev.runs.append(_merge(source, role, parts))
    finally:
        bar.close()


def _run_on_ray(ev: EvaluationResult, task: str, sources: Sequence[tuple[PolicySource, str]],
                seeds: Sequence[int], options: Sequence[Any], slices: Sequence[slice],
                quiet: bool) -> None:  # fmt: skip
    from velogym import cluster

    chunks = [(task, cluster.portable_spec(source.name),
               None if source.options is None else source.options.portable(), source.env_kwargs,
               seeds[sl], options[sl], ev.version)
              for source, _ in sources for sl in slices]  # fmt: skip
    bar = _Progress(len(seeds) * len(sources), progress_enabled(quiet), "episode",
                    desc="evaluate on Ray")  # fmt: skip
    try:
        parts = cluster.map_chunks(episode_chunk, chunks,
                                   on_done=lambda _i, part: bar.update(part.stats["return"].size))  # fmt: skip
    finally:
        bar.close()
    for k, (source, role) in enumerate(sources):
        ev.runs.append(
            _merge(source, role, [parts[k * len(slices) + j] for j in range(len(slices))])
        )


__all__ += ["PolicyError", "results_document", "summary_table", "write_outputs"]

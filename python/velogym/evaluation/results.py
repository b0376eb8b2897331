"""The numbers and files of an evaluation: the aggregates of ``results.json``
(bootstrap intervals, normalized scores, the replay check), ``episodes.csv``,
the terminal table and the output folder."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from velogym.evaluation.basics import (
    CONFIDENCE,
    OUTPUT_FILES,
    SUMMARY,
    EpisodeRun,
    EvaluationResult,
    env_id,
    stat_keys,
)
from velogym.policies.loading import reference


def _finite(values: np.ndarray) -> np.ndarray:
    values = np.asarray(values, dtype=np.float64)
    return values[np.isfinite(values)]


def _num(x: Any) -> float | None:
    """A float for JSON (None for NaN / infinite / missing)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _interval(result: Any) -> dict[str, float | None]:
    point, lo, hi = result
    return {"point": _num(point), "lo": _num(lo), "hi": _num(hi)}


def _aggregate(
    strata: list[np.ndarray], statistic: str, reps: int, seed: int, ci: bool = True
) -> dict[str, Any]:
    """Point and stratified-bootstrap CI over the finite values of each
    stratum (without ``ci``, the point alone, ``lo`` and ``hi`` None)."""
    from velogym.evaluation import metrics

    strata = [s for s in (_finite(s) for s in strata) if s.size]
    n = int(sum(s.size for s in strata))
    if n == 0:
        return {"point": None, "lo": None, "hi": None, "n": 0}
    if not ci:
        pooled = np.concatenate(strata)
        point = float(np.mean(pooled)) if statistic == "mean" else metrics.iqm(pooled)
        return {"point": _num(point), "lo": None, "hi": None, "n": n}
    out = _interval(metrics.aggregate(strata, statistic=statistic, reps=reps,
                                      confidence=CONFIDENCE, seed=seed))  # fmt: skip
    out["n"] = n
    return out


def _metric_block(
    strata: list[np.ndarray], reps: int, seed: int, ci: bool = True
) -> dict[str, Any]:
    return {"mean": _aggregate(strata, "mean", reps, seed, ci),
            "iqm": _aggregate(strata, "iqm", reps, seed, ci)}  # fmt: skip


def _strata(run: EpisodeRun, key: str, episodes: list[tuple[int, int]], n_scen: int):
    index = np.array([s for s, _ in episodes])
    values = np.asarray(run.stats[key], dtype=np.float64)
    return [values[index == j] for j in range(n_scen)]


#: The metrics whose per-episode differences ``results.json`` reports for the evaluated
#: policy against each other policy (``paired_differences``).
PAIRED_METRICS = ("return", "mean_abs_cadence_error_rpm", "mean_abs_cadence_error_feasible_rpm",
                  "shifts_per_km", "reversals", "chatter_per_hour", "force_variation_per_s",
                  "stalled")  # fmt: skip


def _paired_differences(ev: EvaluationResult, reps: int, seed: int) -> list[dict[str, Any]]:
    """The evaluated policy (the first) minus each other one, episode by episode (every
    policy rides the same episodes): the mean difference of each of
    :data:`PAIRED_METRICS` with its stratified-bootstrap interval (the episodes
    resampled within scenarios, both policies' values together, so the interval is
    that of the paired difference, narrower than the two policies' intervals say)."""
    n_scen = len(ev.scenarios)
    first = ev.runs[0]
    out = []
    for other in ev.runs[1:]:
        diffs = {}
        for key in PAIRED_METRICS:
            mine = _strata(first, key, ev.episodes, n_scen)
            theirs = _strata(other, key, ev.episodes, n_scen)
            diffs[key] = _aggregate([a - b for a, b in zip(mine, theirs, strict=True)],
                                    "mean", reps, seed)  # fmt: skip
        out.append({"x": first.policy.name, "y": other.policy.name, "mean_difference": diffs})
    return out


def compute_results(ev: EvaluationResult, reps: int, seed: int) -> dict[str, Any]:
    """Every aggregate of ``results.json`` (without the configuration)."""
    from velogym.evaluation import metrics

    keys = stat_keys()
    n_scen = len(ev.scenarios)
    names = [s.name for s in ev.scenarios]
    by_name = {r.policy.name: r for r in ev.runs}
    low_run = by_name["constant"]
    high_run = by_name[reference(ev.task, ev.version)]
    low = [float(np.mean(s)) for s in _strata(low_run, "return", ev.episodes, n_scen)]
    high = [float(np.mean(s)) for s in _strata(high_run, "return", ev.episodes, n_scen)]

    policies: dict[str, Any] = {}
    returns: dict[str, list[np.ndarray]] = {}
    for run in ev.runs:
        name = run.policy.name
        strata = {k: _strata(run, k, ev.episodes, n_scen) for k in keys}
        returns[name] = strata["return"]
        reasons = np.asarray(run.stats["end_reason"], dtype=object)
        per_scenario: dict[str, Any] = {}
        scores: list[float] = []
        for j, scen in enumerate(names):
            mean_return = float(np.mean(strata["return"][j]))
            score = None
            if abs(high[j] - low[j]) > 1e-12 and math.isfinite(high[j] - low[j]):
                score = _num(metrics.normalized_score(np.array([mean_return]), low[j], high[j])[0])
            if score is not None:
                scores.append(score)
            per_scenario[scen] = {
                "normalized_score": score,
                "metrics": {
                    k: _metric_block([strata[k][j]], reps, seed, ci=(k == "return")) for k in keys
                },
            }
        end_counts: dict[str, int] = {}
        for r in reasons:
            end_counts[str(r)] = end_counts.get(str(r), 0) + 1
        policies[name] = {
            "role": run.role,
            "episodes": len(reasons),
            "suite": {
                "normalized_score": _num(np.mean(scores)) if scores else None,
                "normalized_score_iqm": _num(metrics.iqm(np.array(scores))) if scores else None,
                "end_reasons": dict(sorted(end_counts.items())),
                "metrics": {k: _metric_block(strata[k], reps, seed) for k in keys},
            },
            "scenarios": per_scenario,
        }
    improvement = []
    for x in ev.runs:
        for y in ev.runs:
            if x is y:
                continue
            xs, ys = returns[x.policy.name], returns[y.policy.name]
            result = metrics.probability_of_improvement(xs, ys, reps=reps, confidence=CONFIDENCE,
                                                        seed=seed)  # fmt: skip
            improvement.append({"x": x.policy.name, "y": y.policy.name, **_interval(result)})
    out: dict[str, Any] = {
        "normalization": {
            "low": {
                "policy": "constant",
                "mean_return": dict(zip(names, map(_num, low), strict=True)),
            },
            "high": {
                "policy": reference(ev.task, ev.version),
                "mean_return": dict(zip(names, map(_num, high), strict=True)),
            },
        },
        "policies": policies,
        "probability_of_improvement": improvement,
        "paired_differences": _paired_differences(ev, reps, seed),
    }
    replay = _replay_check(ev)
    if replay is not None:
        out["replay"] = replay
    return out


def _same(expected: Any, got: Any) -> bool:
    if isinstance(expected, str) or isinstance(got, str):
        return str(expected) == str(got)
    e = math.nan if expected is None else float(expected)
    g = math.nan if got is None else float(got)
    return (math.isnan(e) and math.isnan(g)) or e == g


def _replay_check(ev: EvaluationResult) -> dict[str, Any] | None:
    """Compare the first policy's episode of a scenario with ``expected`` stats."""
    first = ev.runs[0]
    for j, scen in enumerate(ev.scenarios):
        if not scen.expected:
            continue
        i = next(k for k, (s, _) in enumerate(ev.episodes) if s == j)
        mismatches = {}
        for key, want in scen.expected.items():
            if key not in first.stats:
                continue
            got = first.stats[key][i]
            got = str(got) if key == "end_reason" else float(got)
            if not _same(want, got):
                mismatches[key] = {"expected": want if isinstance(want, str) else _num(want),
                                   "got": got if isinstance(got, str) else _num(got)}  # fmt: skip
        return {
            "policy": first.policy.name,
            "scenario": scen.name,
            "seed": ev.episodes[i][1],
            "matches": not mismatches,
            "mismatches": mismatches,
        }
    return None


def results_document(ev: EvaluationResult) -> dict[str, Any]:
    """The content of ``results.json``."""
    return {"config": ev.config, **ev.results}


def episode_rows(ev: EvaluationResult) -> tuple[list[str], list[list[Any]]]:
    """Header and rows of ``episodes.csv``."""
    keys = stat_keys()
    header = ["policy", "scenario", "seed", *keys, "end_reason"]
    rows = []
    for run in ev.runs:
        for i, (j, s) in enumerate(ev.episodes):
            rows.append([run.policy.name, ev.scenarios[j].name, s,
                         *(float(run.stats[k][i]) for k in keys), str(run.stats["end_reason"][i])])  # fmt: skip
    return header, rows


def summary_table(ev: EvaluationResult) -> str:
    """One line per policy: IQM return [CI], normalized score, and the SUMMARY columns."""
    head = (f"{'policy':<28} {'IQM return [95% CI]':>27} {'norm.':>7} "
            + " ".join(f"{t:>11}" for t, _, _ in SUMMARY))  # fmt: skip
    lines = [head, "-" * len(head)]
    for run in ev.runs:
        p = ev.results["policies"][run.policy.name]
        iqm = p["suite"]["metrics"]["return"]["iqm"]

        def f(x: float | None, fmt: str) -> str:
            return "n/a" if x is None else format(x, fmt)

        ci = f"{f(iqm['point'], '.1f')} [{f(iqm['lo'], '.1f')}, {f(iqm['hi'], '.1f')}]"
        cols = []
        for _, key, scale in SUMMARY:
            values = _finite(run.stats[key])
            cols.append(f"{np.mean(values) * scale:11.2f}" if values.size else f"{'n/a':>11}")
        name = run.policy.name + (" (ref.)" if run.role == "reference" else "")
        if len(name) > 28:
            name = "…" + name[-27:]
        lines.append(f"{name:<28} {ci:>27} {f(p['suite']['normalized_score_iqm'], '.1f'):>7} "
                     + " ".join(cols))  # fmt: skip
    return "\n".join(lines)


def pareto_points(ev: EvaluationResult) -> dict[str, tuple[float, float, float]]:
    """Per policy: (shifts per km, mean ``|cadence error|`` rpm, force variation
    per s), means over the suite's episodes (NaN where none is finite)."""

    def mean(values: Any) -> float:
        finite = _finite(values)
        return float(np.mean(finite)) if finite.size else math.nan

    return {
        r.policy.name: (
            mean(r.stats["shifts_per_km"]),
            mean(r.stats["mean_abs_cadence_error_rpm"]),
            mean(r.stats["force_variation_per_s"]),
        )
        for r in ev.runs
    }


def write_outputs(ev: EvaluationResult, out_dir: str | Path) -> Path:
    """``results.json``, ``episodes.csv`` and the three plots, into a temporary
    folder next to ``out_dir`` renamed into place when complete
    (:func:`velogym.output.atomic_folder`: of a previous folder only
    :data:`~velogym.evaluation.basics.OUTPUT_FILES` are deleted)."""
    from velogym import output
    from velogym.evaluation import report

    with output.atomic_folder("--out", out_dir, OUTPUT_FILES) as tmp:
        report.write_json(tmp / "results.json", results_document(ev))
        header, rows = episode_rows(ev)
        report.write_csv(tmp / "episodes.csv", header, rows)
        report.cadence_error_figure({r.policy.name: r.cadence_errors for r in ev.runs},
                                    tmp / "cadence_error.png",
                                    title=f"{env_id(ev.task, ev.version)}: cadence error per step, "
                                          f"{len(ev.episodes)} episodes")  # fmt: skip
        report.pareto_figure(
            pareto_points(ev),
            tmp / "pareto.png",
            title=f"{env_id(ev.task, ev.version)}: {len(ev.episodes)} episodes",
        )
        first = ev.scenarios[ev.episodes[0][0]]
        report.example_ride_figure({r.policy.name: r.trace for r in ev.runs},
                                   tmp / "example_ride.png",
                                   title=f"{env_id(ev.task, ev.version)}: scenario {first.name!r}, "
                                         f"seed {ev.episodes[0][1]}")  # fmt: skip
    return Path(out_dir)

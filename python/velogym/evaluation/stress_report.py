"""The records of a ``velogym stress`` run and what they become: the failure
rates with their Wilson intervals and the percentiles of ``report.json``
(:func:`build_report`), ``rides.csv`` and the worst rides' scenario files
(:func:`write_outputs`), and the terminal summary (:func:`summary`). The
rides themselves are :mod:`velogym.evaluation.stress`'s, which documents the
outputs; these names are reachable from it as well."""

from __future__ import annotations

import math
import signal
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from velogym import _core
from velogym._core import Z_95
from velogym.evaluation.runner import env_id, stat_keys
from velogym.policies.loading import PolicySource

__all__ = [
    "CONFIDENCE",
    "FAILURES",
    "FEASIBLE_FAILURES",
    "OUTPUT_FILES",
    "PERCENTILES",
    "StressResult",
    "build_report",
    "ride_rows",
    "summary",
    "wilson_interval",
    "worst_scenario",
    "write_outputs",
]

#: Failure kinds: episode stats that are 0/1 per ride; "any" is their OR.
FAILURES = ("stalled", "fail_cadence", "fail_chatter", "fail_force_saturated")
#: The failure kinds on feasible time, by kind (``any``: ``fail_any_feasible``).
FEASIBLE_FAILURES = {"fail_cadence": "fail_cadence_feasible", "fail_chatter": "fail_chatter",
                     "fail_force_saturated": "fail_force_saturated_feasible",
                     "any": "fail_any_feasible"}  # fmt: skip
PERCENTILES = (5, 25, 50, 75, 95)
CONFIDENCE = 0.95
#: What ``stress`` writes in its folder (``velogym.output.check_folder``
#: patterns): a folder holding anything else is not replaced.
OUTPUT_FILES = ("report.json", "rides.csv", "worst/", "worst/ride-*.json")


def wilson_interval(k: int, n: int, z: float = Z_95) -> tuple[float, float, float]:
    """The share ``k / n`` and its Wilson score interval (95 % by default;
    ``velogym_core::proportions``); NaNs for no rides (``n`` = 0)."""
    if n <= 0:
        return (math.nan, math.nan, math.nan)
    return _core.wilson_interval(k, n, z)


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
    #: The rides were still going when the report was taken (a blocked policy).
    abandoned: bool = False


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
    feasible = {}
    for kind, key in FEASIBLE_FAILURES.items():
        flags = np.asarray(result.stats[key][sl]) > 0
        p, lo, hi = wilson_interval(int(flags.sum()), n)
        feasible[kind] = {"stat": key, "count": int(flags.sum()), "rate": p, "lo": lo, "hi": hi}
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
        "failures_feasible": feasible,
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
    temporary folder next to ``out_dir`` renamed into place when complete
    (:func:`velogym.output.atomic_folder`: of a previous folder only
    :data:`OUTPUT_FILES` are deleted)."""
    from velogym import output, suites
    from velogym.evaluation import report

    with output.atomic_folder("--out", out_dir, OUTPUT_FILES) as tmp:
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
        f"{n} rides of {env_id(result.task, result.config['task_version'])} with "
        f"{result.source.name} "
        f"(profile {result.config['profile']['name']}{seeds}) in {result.seconds:.1f} s"
        + ("" if result.source.kind == "baseline" else f", batches of {result.batch}")
        + f": {minutes:,.0f} ride-minutes, {speed:,.0f} ride-minutes/s"
        + (" [PARTIAL]" if result.partial else ""),
        *result.source.notes,
        *filter(None, [result.source.contract_note()]),
        "",
        f"{'failure':<22} {'rides':>7} {'rate':>8}   {'95% interval':<18} "
        f"{'on feasible time':>16}   95% interval",
    ]

    def rate(f: dict[str, Any]) -> tuple[str, str]:
        if f["rate"] is None or (isinstance(f["rate"], float) and math.isnan(f["rate"])):
            return f"{'n/a':>8}", ""
        return f"{100 * f['rate']:7.2f}%", f"[{100 * f['lo']:.2f}, {100 * f['hi']:.2f}] %"

    for kind, f in rep["failures"].items():
        all_rate, all_ci = rate(f)
        feasible = rep["failures_feasible"].get(kind)
        feas_rate, feas_ci = rate(feasible) if feasible else (f"{'-':>8}", "")
        lines.append(f"{kind:<22} {f['count']:>7} {all_rate}   {all_ci:<18} {feas_rate:>16}   "
                     f"{feas_ci}".rstrip())  # fmt: skip
    infeasible = rep["percentiles"].get("infeasible_fraction", {})
    if infeasible.get("n"):
        lines.append(f"time on which nobody could hold the target: {100 * infeasible['mean']:.1f} % "
                     f"(median ride {100 * infeasible['p50']:.1f} %)")  # fmt: skip
    lines += ["", f"{'metric':<28} " + " ".join(f"{'p' + str(p):>9}" for p in PERCENTILES)]
    for key in ("return", "mean_abs_cadence_error_rpm", "within_5rpm_fraction", "shifts_per_km",
                "reversals", "force_variation_per_s", "mean_rider_power_w", "duration_s"):  # fmt: skip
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

"""Two controllers' ``velogym stress`` runs compared ride by ride.

Two runs of the same task version, profile and seeds ride the same rides
(ride ``k`` is reset with seed ``S + k`` whatever the policy), so each
failure kind gives a 2 x 2 table of rides: failed under both, under the
first only (``only_a``), under the second only (``only_b``), under neither.
The difference of the two failure rates, ``(only_a - only_b) / n``, has the
95 % interval of Newcombe's hybrid score method for paired proportions, computed
in the core (``velogym_core::proportions``, which gives the formula and its
sources): pairing removes the rides' own spread, so the interval of the
difference is much narrower than the two rates' Wilson intervals say, and a
difference their overlap hides shows. A kind is ``more_often`` under the first
policy when ``lo > 0``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from velogym import _core
from velogym._core import Z_95
from velogym.evaluation.stress_report import FEASIBLE_FAILURES, StressResult

__all__ = [
    "PAIRED_KINDS",
    "add_comparisons",
    "paired_difference",
    "paired_failures",
    "paired_summary",
]

#: The kinds compared: a stall over all time, the other failures on feasible time
#: (``report.json``'s ``failures_feasible``), by kind: the per-ride stat.
PAIRED_KINDS = {"stalled": "stalled", **FEASIBLE_FAILURES}


def paired_difference(both: int, only_a: int, only_b: int, n: int) -> tuple[float, float, float]:
    """``(p_a - p_b, lo, hi)`` for ``n`` paired rides: Newcombe's 95 % interval (module docs);
    a ``velogym.StatsError`` for counts that cannot be."""
    return _core.paired_difference(both, only_a, only_b, n, Z_95)


def paired_failures(a: StressResult, b: StressResult) -> dict[str, dict[str, Any]]:
    """By kind (:data:`PAIRED_KINDS`): the rides ``a`` and ``b`` fail, the rides only one of
    them fails, the difference of the rates (``a`` - ``b``) with its interval and whether
    ``a`` fails more often beyond it. Both runs must hold the same rides."""
    if (a.config["task_version"], a.config["seed"], a.config["profile"]) != (
            b.config["task_version"], b.config["seed"], b.config["profile"]):  # fmt: skip
        raise ValueError("paired_failures: the two stress runs must share the task version, "
                         "the seed and the profile, so that they hold the same rides")  # fmt: skip
    if a.task != b.task or a.rides != b.rides:
        raise ValueError(f"paired_failures: {a.task} x {a.rides} rides against {b.task} x "
                         f"{b.rides}: the runs must hold the same task and rides")  # fmt: skip
    n = a.rides
    out = {}
    for kind, key in PAIRED_KINDS.items():
        fa = np.asarray(a.stats[key][:n]) > 0
        fb = np.asarray(b.stats[key][:n]) > 0
        both, only_a, only_b = int((fa & fb).sum()), int((fa & ~fb).sum()), int((~fa & fb).sum())
        d, lo, hi = paired_difference(both, only_a, only_b, n)
        out[kind] = {"stat": key, "count_a": both + only_a, "count_b": both + only_b,
                     "only_a": only_a, "only_b": only_b, "difference": d, "lo": lo, "hi": hi,
                     "more_often": lo > 0}  # fmt: skip
    return out


def add_comparisons(result: StressResult, compared: list[StressResult]) -> None:
    """``report.json``'s ``compared``: for each compared run (the same rides), its policy, its
    failures on feasible time and :func:`paired_failures` of ``result`` against it."""
    result.report["compared"] = {
        other.source.name: {"failures_feasible": other.report["failures_feasible"],
                            "failures": other.report["failures"],
                            "paired": paired_failures(result, other)}
        for other in compared
    }  # fmt: skip
    result.report["paired_interval"] = "Newcombe's hybrid score for paired proportions, 95 %"


def paired_summary(result: StressResult) -> str:
    """Terminal lines: each failure kind under the policy and under each compared one, and
    the paired difference with its interval (``more often`` when it lies above 0)."""
    compared = result.report.get("compared", {})
    if not compared:
        return ""
    name = result.source.name
    lines = [f"the same {result.rides} rides, {name} against each (stalls over all time, the "
             "other failures on feasible time; the difference with its paired 95 % interval):"]  # fmt: skip
    for other, entry in compared.items():
        lines += ["", f"{'failure':<22} {name:>16} {other:>16}   {name} - {other}"]
        for kind, p in entry["paired"].items():
            verdict = "more often" if p["more_often"] else ("less often" if p["hi"] < 0 else "")
            lines.append(
                f"{kind:<22} {100 * p['count_a'] / result.rides:15.2f}% "
                f"{100 * p['count_b'] / result.rides:15.2f}%   {100 * p['difference']:+6.2f} "
                f"[{100 * p['lo']:+.2f}, {100 * p['hi']:+.2f}] pp  {verdict}".rstrip()
            )
    return "\n".join(lines)

"""Two controllers' ``velogym stress`` runs compared ride by ride.

Two runs of the same task version, profile and seeds ride the same rides
(ride ``k`` is reset with seed ``S + k`` whatever the policy), so each
failure kind gives a 2 x 2 table of rides: failed under both, under the
first only (``only_a``), under the second only (``only_b``), under neither.
The difference of the two failure rates, ``(only_a - only_b) / n``, and its
95 % interval by Newcombe's hybrid score method for paired proportions
(R. G. Newcombe, *Improved confidence intervals for the difference between
binomial proportions based on paired data*, Statistics in Medicine 17,
1998, method 10; one of the two that M. W. Fagerland, S. Lydersen and P.
Laake recommend, BMC Medical Research Methodology 13:91, 2013): with the
Wilson intervals ``[l_1, u_1]``, ``[l_2, u_2]`` of the two rates
``p_1``, ``p_2`` and the phi coefficient of the table with Newcombe's
continuity correction, ``φ = C / √(product of the four margins)`` where
``A = both · neither - only_a · only_b`` and ``C = A - n/2`` if
``A > n/2``, 0 if ``0 ≤ A ≤ n/2``, ``A`` if ``A < 0``,

    lo = d - √((p_1 - l_1)² - 2 φ (p_1 - l_1)(u_2 - p_2) + (u_2 - p_2)²)
    hi = d + √((u_1 - p_1)² - 2 φ (u_1 - p_1)(p_2 - l_2) + (p_2 - l_2)²)

(``φ = 0`` where its denominator is 0). Pairing removes the rides' own
spread: the interval of the difference is much narrower than the two rates'
Wilson intervals say, so a difference the overlapping intervals hide shows.
A kind is ``more_often`` under the first policy when ``lo > 0``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from velogym.evaluation.stress_report import FEASIBLE_FAILURES, StressResult, wilson_interval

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
    """``(p_a - p_b, lo, hi)`` for ``n`` paired rides: Newcombe's interval (module docs)."""
    neither = n - both - only_a - only_b
    if n <= 0 or min(both, only_a, only_b, neither) < 0:
        raise ValueError(f"paired counts: both={both}, only_a={only_a}, only_b={only_b} must be "
                         f"at least 0 and add up to at most n={n} (n at least 1)")  # fmt: skip
    p1, l1, u1 = wilson_interval(both + only_a, n)
    p2, l2, u2 = wilson_interval(both + only_b, n)
    margins = (both + only_a) * (only_b + neither) * (both + only_b) * (only_a + neither)
    a = both * neither - only_a * only_b
    corrected = a - n / 2 if a > n / 2 else (0.0 if a >= 0 else a)  # Newcombe's own correction
    phi = corrected / math.sqrt(margins) if margins else 0.0
    d = p1 - p2
    lo = d - math.sqrt(max(0.0, (p1 - l1) ** 2 - 2 * phi * (p1 - l1) * (u2 - p2) + (u2 - p2) ** 2))
    hi = d + math.sqrt(max(0.0, (u1 - p1) ** 2 - 2 * phi * (u1 - p1) * (p2 - l2) + (p2 - l2) ** 2))
    return d, max(-1.0, lo), min(1.0, hi)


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

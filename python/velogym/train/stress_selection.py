"""Choosing each seed's checkpoint by validation *and* by stress validation.

A sweep's :class:`~velogym.train.sweep.SelectionRule` looks only at validation
rides of the training distribution, so the checkpoint it chooses may fail
under ``velogym stress`` more often than the task's classical baseline.
:class:`StressRule` looks at harsh rides too, on seeds apart from the stress
test's (``velogym stress`` rides seeds 0, 1, ...; these start at
:data:`STRESS_VALIDATION_SEED`):

1. the candidates are a seed's saved checkpoints from ``from_fraction`` of
   its training on;
2. each candidate and the classical baseline (:data:`STRESS_BASELINE`) ride the
   same ``rides`` harsh rides; a candidate is *eligible* when it never
   chatters and no failure kind of :data:`STRESS_KINDS` is more frequent than
   the baseline's beyond Newcombe's paired 95 % interval of the difference
   (:func:`eligible`): the test of issue 20's stress goal, on other rides;
3. the seed's choice is its eligible checkpoint with the highest validation
   score; a seed with none has no choice, and the sweep's choice is the seed
   choice with the highest validation score.

Records written before the paired test (the stress-aware sweeps up to the
twenty-second recorded Ride-v3 sweep, ``docs/training/reselection-v3.json``)
chose on 1000 rides by the overlap of Wilson intervals,
:func:`eligible_by_overlap`: a candidate's low end at most the baseline's high
end, which with half-widths of ~3 points each admits a checkpoint ~6 points
worse. Their candidates carry no ``paired`` entry; the docs render them by
that rule.

``velogym train --seeds N --select-stress RIDES`` applies the rule in each seed
(:func:`~velogym.train.sweep.train_seeds`; a seed with no eligible checkpoint keeps
the sweep's rule's choice, marked as not meeting the rule);
:func:`velogym.train.reselection.reselect` applies it to a finished sweep folder
(its checkpoints and logs) without training, and ``tools/reselect_by_stress.py``
records that for the docs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from velogym.evaluation.basics import CONFIDENCE
from velogym.evaluation.stress_compare import paired_failures
from velogym.evaluation.stress_report import StressResult
from velogym.train.checkpoints import checkpoint_name
from velogym.train.config import TrainingError

#: The classical baseline each task's stress failures are set beside.
STRESS_BASELINE = {"ride": "pid-both", "shift": "threshold-shift", "cadence": "pid"}
#: The failure kinds compared: on feasible time, but ``stalled`` (over all the time).
STRESS_KINDS = ("stalled", "fail_cadence", "fail_chatter", "fail_force_saturated")
#: The first seed of the stress validation's rides: far from the stress test's 0, 1, ...
STRESS_VALIDATION_SEED = 1_000_000
#: The most stress-validation rides a checkpoint may ride.
MAX_RIDES = 100_000


def failures_of(report: Mapping[str, Any]) -> dict[str, Any]:
    """Each of :data:`STRESS_KINDS` of a ``velogym stress`` report: its count and rate
    with the 95 % Wilson interval, on feasible time where the report counts it there."""
    return {kind: report["failures_feasible"].get(kind) or report["failures"][kind]
            for kind in STRESS_KINDS}  # fmt: skip


def stress_run(task: str, policy: str, rides: int, version: int, seed: int = 0) -> StressResult:
    """``velogym stress`` of ``policy`` (harsh profile, rides from ``seed`` on), quiet."""
    from velogym.evaluation.stress import stress

    return stress(task, policy, rides, seed=seed, quiet=True, version=version)


def stress_failures(task: str, policy: str, rides: int, version: int, seed: int = 0
                    ) -> dict[str, Any]:  # fmt: skip
    """:func:`failures_of` ``velogym stress`` of ``policy`` (harsh profile, rides from
    ``seed`` on)."""
    return failures_of(stress_run(task, policy, rides, version, seed).report)


def paired_against(run: StressResult, baseline: StressResult) -> dict[str, dict[str, Any]]:
    """By kind of :data:`STRESS_KINDS`: the rides only ``run`` fails (``only_a``), only the
    baseline fails (``only_b``), and the difference of the rates (run - baseline) with
    Newcombe's paired 95 % interval (``velogym.evaluation.stress_compare``)."""
    paired = paired_failures(run, baseline)
    return {kind: {k: paired[kind][k] for k in ("only_a", "only_b", "difference", "lo", "hi")}
            for kind in STRESS_KINDS}  # fmt: skip


def eligible(candidate: Mapping[str, Any]) -> bool:
    """No chatter in any ride, and no kind's paired interval against the baseline
    (``candidate["paired"]``, :func:`paired_against`) lying above zero: no failure more
    frequent than the baseline's beyond the interval."""
    if candidate["failures"]["fail_chatter"]["count"] > 0:
        return False
    return all(candidate["paired"][kind]["lo"] <= 0 for kind in STRESS_KINDS)


def eligible_by_overlap(failures: Mapping[str, Any], baseline: Mapping[str, Any]) -> bool:
    """The rule of the records written before :func:`eligible` (module docs): no chatter,
    and for the force limit and the cadence band a 95 % Wilson interval whose low end is at
    most the baseline's high end."""
    if failures["fail_chatter"]["count"] > 0:
        return False
    return all(failures[kind]["lo"] <= baseline[kind]["hi"]
               for kind in ("fail_force_saturated", "fail_cadence"))  # fmt: skip


@dataclass(frozen=True)
class StressRule:
    """The stress-aware choice of a checkpoint (module docs)."""

    #: Harsh rides of the stress validation, for each candidate and the baseline: as many as
    #: the stress goal's test (``velogym stress`` of 2000 rides).
    rides: int = 2000
    #: The first ride's seed (ride k: ``seed + k``).
    seed: int = STRESS_VALIDATION_SEED
    #: The candidates: the checkpoints from this share of a seed's env-steps on.
    from_fraction: float = 0.5

    def __post_init__(self) -> None:
        if (
            isinstance(self.rides, bool)
            or not isinstance(self.rides, int)
            or not (1 <= self.rides <= MAX_RIDES)
        ):
            raise TrainingError(f"--select-stress {self.rides!r}: expected a whole number of "
                                f"rides in [1, {MAX_RIDES}]")  # fmt: skip
        if not (math.isfinite(self.from_fraction) and 0 <= self.from_fraction <= 1):
            raise TrainingError(f"stress validation from_fraction {self.from_fraction}: "
                                "expected a number in [0, 1]")  # fmt: skip

    def describe(self) -> str:
        return (f"the highest validation score among the checkpoints from "
                f"{100 * self.from_fraction:g} % of training on that never chatter and, on "
                f"{self.rides} harsh rides (seeds {self.seed} on, apart from the stress test's), "
                "stall, reach the force limit and leave the cadence band no more often than the "
                f"classical baseline on the same rides beyond the paired {100 * CONFIDENCE:g} % "
                "interval of the difference")  # fmt: skip

    def to_json(self) -> dict[str, Any]:
        return {**asdict(self), "text": self.describe()}


def choose(candidates: list[Mapping[str, Any]]) -> Mapping[str, Any] | None:
    """The eligible candidate (``{"step", "val_score", "failures", "paired"}``) with the
    highest validation score (the earlier of equal ones); None when none is eligible."""
    good = [c for c in candidates if eligible(c)]
    return max(good, key=lambda c: (c["val_score"], -c["step"])) if good else None


def candidates_of(folder: Path, rows: list[Mapping[str, float]], steps_trained: int, task: str,
                  version: int, rule: StressRule, baseline: StressResult
                  ) -> list[dict[str, Any]]:  # fmt: skip
    """The candidates of the seed trained in ``folder`` (validation log ``rows``): each saved
    checkpoint from ``rule.from_fraction`` of ``steps_trained`` on, with its validation score,
    its stress-validation failures and their paired comparison with ``baseline``'s run."""
    candidates = []
    for row in rows:
        step = int(row["steps"])
        policy = folder / "checkpoints" / checkpoint_name(step) / "policy.npz"
        if step > 0 and step >= rule.from_fraction * steps_trained and policy.is_file():
            run = stress_run(task, str(policy), rule.rides, version, rule.seed)
            candidates.append({"step": step, "val_score": row["val_score"],
                               "failures": failures_of(run.report),
                               "paired": paired_against(run, baseline)})  # fmt: skip
    return candidates


def stress_baseline(task: str, version: int, rule: StressRule
                    ) -> tuple[dict[str, Any], StressResult]:  # fmt: skip
    """The classical baseline's stress validation on ``rule``'s rides: its record (name and
    failures) and its run, which the candidates are paired with."""
    name = STRESS_BASELINE[task]
    run = stress_run(task, name, rule.rides, version, rule.seed)
    return {"name": name, "failures": failures_of(run.report)}, run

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
   chatters and, for holding the force limit and the cadence band on feasible
   time, its 95 % Wilson interval reaches down to the baseline's interval
   or below it (:func:`eligible`);
3. the seed's choice is its eligible checkpoint with the highest validation
   score; a seed with none has no choice, and the sweep's choice is the seed
   choice with the highest validation score.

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


def stress_failures(task: str, policy: str, rides: int, version: int, seed: int = 0
                    ) -> dict[str, Any]:  # fmt: skip
    """:func:`failures_of` ``velogym stress`` of ``policy`` (harsh profile, rides from
    ``seed`` on)."""
    from velogym.evaluation.stress import stress

    report = stress(task, policy, rides, seed=seed, quiet=True, version=version).report
    return failures_of(report)


def eligible(failures: Mapping[str, Any], baseline: Mapping[str, Any]) -> bool:
    """No chatter, and for the force limit and the cadence band a 95 % interval whose
    low end is at most the baseline's high end: not more frequent than the baseline's
    beyond the intervals."""
    if failures["fail_chatter"]["count"] > 0:
        return False
    return all(failures[kind]["lo"] <= baseline[kind]["hi"]
               for kind in ("fail_force_saturated", "fail_cadence"))  # fmt: skip


@dataclass(frozen=True)
class StressRule:
    """The stress-aware choice of a checkpoint (module docs)."""

    #: Harsh rides of the stress validation, for each candidate and the baseline.
    rides: int = 1000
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
                f"{100 * self.from_fraction:g} % of training on that never chatter and reach the "
                f"force limit and leave the cadence band no more often than the classical "
                f"baseline beyond the {100 * CONFIDENCE:g} % intervals on {self.rides} harsh "
                f"rides (seeds {self.seed} on, "
                "apart from the stress test's)")  # fmt: skip

    def to_json(self) -> dict[str, Any]:
        return {**asdict(self), "text": self.describe()}


def choose(candidates: list[Mapping[str, Any]], baseline: Mapping[str, Any]
           ) -> Mapping[str, Any] | None:  # fmt: skip
    """The eligible candidate (``{"step", "val_score", "failures"}``) with the highest
    validation score (the earlier of equal ones); None when none is eligible."""
    good = [c for c in candidates if eligible(c["failures"], baseline)]
    return max(good, key=lambda c: (c["val_score"], -c["step"])) if good else None


def candidates_of(folder: Path, rows: list[Mapping[str, float]], steps_trained: int, task: str,
                  version: int, rule: StressRule) -> list[dict[str, Any]]:  # fmt: skip
    """The candidates of the seed trained in ``folder`` (validation log ``rows``): each saved
    checkpoint from ``rule.from_fraction`` of ``steps_trained`` on, with its validation score
    and its stress-validation failures."""
    candidates = []
    for row in rows:
        step = int(row["steps"])
        policy = folder / "checkpoints" / checkpoint_name(step) / "policy.npz"
        if step > 0 and step >= rule.from_fraction * steps_trained and policy.is_file():
            failures = stress_failures(task, str(policy), rule.rides, version, rule.seed)
            candidates.append({"step": step, "val_score": row["val_score"], "failures": failures})
    return candidates


def baseline_failures(task: str, version: int, rule: StressRule) -> dict[str, Any]:
    """The classical baseline's name and stress-validation failures on ``rule``'s rides."""
    name = STRESS_BASELINE[task]
    return {"name": name, "failures": stress_failures(task, name, rule.rides, version, rule.seed)}

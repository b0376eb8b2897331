"""How low a classical shifter's cadence error goes on Shift-v3: a grid of velogym's
threshold shifter evaluated on the suite's test seeds, the episodes of issue 20's
goals table for ``agent-shift-v3``, written to ``docs/baselines/shift-floor-v3.json``
(or checked against it with ``--check``, run by ``tests/test_shift_floor.py``).

Each point of the grid is :class:`velogym.policies.baselines.ThresholdShiftPolicy`
with the same threshold below and above the target (``down_threshold_rpm`` =
``up_threshold_rpm`` = T rpm), a persistence of P s and a minimum interval of I s,
run by ``velogym evaluate --task shift --task-version 3`` with the env kwargs every
baseline is evaluated with. The point with the lowest mean |cadence error| is chosen
on those test seeds themselves, in hindsight: it is a floor for the classical
shifters against which the goal "cadence error at most 0.9 x fuzzy-shift's" is read,
not a baseline to ship (it is tuned on the test seeds, and most of its points shift
far more often than any goal allows). ``tools/readme_figures.py`` renders the record
as the ``shift-floor`` block of ``docs/agents.md``. The evaluation is deterministic:
the record is the same on any machine.

    python tools/shift_floor.py            # evaluate the grid (about 2 min), write the record
    python tools/shift_floor.py --check    # re-evaluate the record's best points, compare
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path
from typing import Any, ClassVar

from velogym.evaluation import evaluate
from velogym.policies import BASELINE_ENV_KWARGS
from velogym.policies.baselines import ThresholdShiftPolicy

ROOT = Path(__file__).resolve().parent.parent
RECORD = ROOT / "docs" / "baselines" / "shift-floor-v3.json"
FORMAT = 1
TASK, VERSION = "shift", 3
#: The grid: thresholds T (rpm), persistences P (s) and minimum intervals I (s); the
#: default threshold-shift (6 rpm below, 8 above, 0.5 s, 1.1 s) is beside it.
THRESHOLDS_RPM = (3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0)
PERSISTENCES_S = (0.0, 0.1, 0.3, 1.0)
INTERVALS_S = (0.0, 1.1)
#: The metrics recorded for each point (``velogym evaluate``'s suite means).
METRICS = ("mean_abs_cadence_error_rpm", "mean_abs_cadence_error_feasible_rpm", "shifts_per_km",
           "chatter_per_hour")  # fmt: skip


def attr_name(threshold_rpm: float, persistence_s: float, interval_s: float) -> str:
    """The module attribute of one grid point's policy class."""
    return f"T{threshold_rpm:g}_P{persistence_s:g}_I{interval_s:g}".replace(".", "p")


def _policy_class(threshold_rpm: float, persistence_s: float, interval_s: float) -> type:
    class GridShifter(ThresholdShiftPolicy):
        env_kwargs: ClassVar[dict[str, Any]] = dict(BASELINE_ENV_KWARGS)

        def __init__(self, env: Any):
            super().__init__(env, down_threshold_rpm=threshold_rpm, up_threshold_rpm=threshold_rpm,
                             persistence_s=persistence_s, min_interval_s=interval_s)  # fmt: skip

    GridShifter.__name__ = attr_name(threshold_rpm, persistence_s, interval_s)
    return GridShifter


GRID = list(itertools.product(THRESHOLDS_RPM, PERSISTENCES_S, INTERVALS_S))
for _point in GRID:
    globals()[attr_name(*_point)] = _policy_class(*_point)


def evaluate_point(threshold_rpm: float, persistence_s: float, interval_s: float) -> dict:
    """One grid point's parameters and suite means on Shift-v3's test seeds."""
    spec = f"{Path(__file__).resolve()}:{attr_name(threshold_rpm, persistence_s, interval_s)}"
    suite = evaluate(TASK, [spec], quiet=True, version=VERSION, reps=100).results
    metrics = suite["policies"][spec]["suite"]["metrics"]
    return {"threshold_rpm": threshold_rpm, "persistence_s": persistence_s,
            "min_interval_s": interval_s,
            **{k: metrics[k]["mean"]["point"] for k in METRICS}}  # fmt: skip


def best(points: list[dict], max_shifts_per_km: float | None = None) -> dict:
    """The point with the lowest mean |cadence error| (among those shifting at most
    ``max_shifts_per_km``); ties go to the first in grid order."""
    allowed = [p for p in points if max_shifts_per_km is None
               or p["shifts_per_km"] <= max_shifts_per_km]  # fmt: skip
    return min(allowed, key=lambda p: p["mean_abs_cadence_error_rpm"])


def record() -> dict:
    """Every grid point, evaluated."""
    points = []
    for i, point in enumerate(GRID):
        points.append(evaluate_point(*point))
        print(f"{i + 1}/{len(GRID)} {points[-1]}", file=sys.stderr)
    return {"format": FORMAT, "task": TASK, "task_version": VERSION, "suite": "standard-v1",
            "policy": "threshold-shift, down_threshold_rpm = up_threshold_rpm",
            "grid": record_grid(), "points": points, "command": "python tools/shift_floor.py"}  # fmt: skip


def check(doc: dict) -> list[str]:
    """What differs between the record and a fresh evaluation of its best point and of
    its best point with the dwell (I > 0), and between its grid and this module's."""
    problems = []
    if doc["grid"] != json.loads(json.dumps(record_grid())):
        problems.append(f"the record's grid {doc['grid']} is not {record_grid()}")
    dwell = [p for p in doc["points"] if p["min_interval_s"] > 0]
    for chosen in (best(doc["points"]), best(dwell)):
        fresh = evaluate_point(chosen["threshold_rpm"], chosen["persistence_s"],
                               chosen["min_interval_s"])  # fmt: skip
        if fresh != chosen:
            problems.append(f"recorded {chosen}, evaluated now {fresh}")
    return problems


def record_grid() -> dict:
    """The grid as the record writes it."""
    return {"threshold_rpm": THRESHOLDS_RPM, "persistence_s": PERSISTENCES_S,
            "min_interval_s": INTERVALS_S}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true",
                        help="re-evaluate the record's best points and compare")  # fmt: skip
    args = parser.parse_args(argv)
    if args.check:
        problems = check(json.loads(RECORD.read_text(encoding="utf-8")))
        for p in problems:
            print(p, file=sys.stderr)
        print("the record holds" if not problems else f"{len(problems)} difference(s)")
        return 1 if problems else 0
    doc = record()
    RECORD.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {RECORD.relative_to(ROOT)}; best {best(doc['points'])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

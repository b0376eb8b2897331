"""Writes the README's measured tables from the code, or checks them
(``--check``, run by ``tests/test_readme.py``): the figures in the README
come from the code. Each table sits between ``<!-- NAME:begin ... -->`` and
``<!-- NAME:end -->`` markers:

| block | from |
| --- | --- |
| ``suite-table`` | a fresh ``velogym evaluate`` of every task's baselines |
| ``suite-table-v2`` | the same on the v2 tasks, with the metrics v2 prices: shifts per km, reversals, chatter, force variation |
| ``suite-table-v3`` | the same on the v3 tasks |
| ``stress-v2`` | ``velogym stress`` of Ride-v2's controllers on 2000 harsh rides: failures over all time and over feasible time |
| ``thesis-table`` | the reproduction's checks (``velogym.reproduce.compute()``, as ``velogym reproduce`` writes them to metrics.json) |
| ``measured-figures`` | the accuracy runs of the thesis's uncontrolled ride through ``velogym.simulate`` |
| ``agent-ride`` | ``velogym evaluate`` of agent-ride and fuzzy-both on the suite (per course too) and ``velogym stress`` of both on 2000 harsh rides (about 20 s) |
| ``training-v2``, ``training-v3``, ``training-shift-v3`` | ``docs/training/sweeps-v2.json``, ``sweeps-v3.json`` and ``sweeps-shift-v3.json``, finished ``velogym train --seeds`` sweeps on the v2 and v3 tasks recorded by ``tools/record_sweeps.py``: every seed's selected checkpoint on the test seeds beside the baselines on the same episodes |
| ``training-table`` | ``docs/training/train-table.json``, the sweeps that ``tools/train_table.py`` measured side by side (training is minutes a candidate, so it is rendered from the measurement, not rerun); the default is marked by comparing each candidate's settings with ``velogym.train``'s defaults |
| ``agent-ride-v3`` | issue 20's goals for agent-ride-v3 on Ride-v3: ``velogym evaluate`` against pid-both and fuzzy-both with paired intervals, and ``velogym stress`` of it and pid-both on 2000 harsh rides (about 30 s) |
| ``cadence-by-scenario`` | the same evaluation of agent-ride-v3, per scenario: the cadence error over all and over feasible time, the share of infeasible time, and what the 0.9 x goal asks of the scenarios other than the fast descent |
| ``force-by-scenario`` | the same evaluation of agent-ride-v3, per scenario: the force variation of the agent and the baselines, and of pid-both-v3 ridden through the agent's force levels |
| ``return-terms-v3`` | the same episodes of agent-ride-v3 and the baselines, stepped with their infos: the mean per episode of each reward term, and the rider's power against its target where the agent's shortfall is largest |
| ``agent-shift-v3`` | the same for agent-shift-v3 on Shift-v3, against fuzzy-shift (issue 20's goals) and threshold-shift, and ``velogym stress`` against threshold-shift |
| ``shift-floor`` | ``docs/baselines/shift-floor-v3.json`` (``tools/shift_floor.py``: a grid of threshold shifters on Shift-v3's test seeds, the lowest cadence error in hindsight) beside the same evaluation's agent-shift-v3 and baselines |
| ``stress-targets`` | ``docs/training/stress-targets-v3.json`` (``tools/stress_targets.py``: the stress goal's 2000 harsh rides of agent-ride-v3 and pid-both as ridden and with their target cadences clamped into the default profile's range), by the rides' target cadence |
| ``bench-env`` | ``docs/benchmarks/bench-env.json``, the ``velogym bench env`` run that ``tools/bench_table.py`` measured (timings are the machine's, so they are rendered from the measurement, not rerun), with the accuracy of v2's physics step from ``docs/integration.md`` (written by the core's ``integration_table`` example and checked by its tests) |
| ``bench-goals`` | the same measurement's issue-19 goals, for the README |
| ``bench-env-2026-12-18`` | the same table from ``docs/benchmarks/bench-env-2026-12-18-avx2.json``, the measurement of 2026-12-18 on an AVX2 machine, kept as the record |

The energy-balance row of the measured figures needs the core's work
integrals, which the Python trace does not carry; it is written as fixed
text, and checked by the Rust test ``energy_balances_over_a_hilly_windy_ride``
(``env-core/tests/sim.rs``) against its bar, not against the README.

Each block is written in whichever file holds its markers: README.md or a
page of the documentation (``docs/**/*.md``), and in each of them if more
than one does (the suite tables are in the README and on the evaluation
page); a block whose markers are in no file fails.

    python tools/readme_figures.py          # rewrite the blocks in README.md and docs/
    python tools/readme_figures.py --check  # exit 1 if a file differs
    python tools/readme_figures.py --readme FILE  # only FILE
"""

from __future__ import annotations

import argparse
import functools
import itertools
import json
import re
import statistics
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import shift_floor as shift_floor_tool  # tools/shift_floor.py: the grid and its choice
import stress_targets as stress_targets_tool  # tools/stress_targets.py: its record, rendered
import velogym
from velogym import bench
from velogym.evaluation import evaluate
from velogym.evaluation.stress_compare import paired_failures
from velogym.evaluation.stress_report import StressResult
from velogym.policies import reference
from velogym.policies.baselines import ThresholdShiftPolicy
from velogym.reproduce import compute
from velogym.stress import stress
from velogym.train.stress_selection import (
    STRESS_KINDS,
    choose,
    eligible,
    eligible_by_overlap,
    failures_of,
)

ROOT = Path(__file__).resolve().parent.parent
README = ROOT / "README.md"
DOCS = ROOT / "docs"


def files() -> list[Path]:
    """The files that may hold blocks: README.md and the documentation's pages."""
    return [README, *sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts)]


def markers(name: str) -> tuple[str, str]:
    """The begin and end markers of block ``name``."""
    return f"<!-- {name}:begin (tools/readme_figures.py) -->", f"<!-- {name}:end -->"


BEGIN, END = markers("suite-table")

#: The baselines of each task, the task's fuzzy reference first.
POLICIES = {
    "cadence": ["fuzzy-force", "pid", "constant"],
    "shift": ["fuzzy-shift", "agent-shift", "constant"],
    "ride": [
        "fuzzy-both",
        "pid-both",
        "agent-ride",
        "fuzzy-force",
        "pid",
        "fuzzy-shift",
        "constant",
    ],
}


def _ci(block: dict, scale: float = 1.0, fmt: str = ".1f") -> str:
    p, lo, hi = (block[k] for k in ("point", "lo", "hi"))
    if p is None:
        return "n/a"
    return f"{p * scale:{fmt}} [{lo * scale:{fmt}}, {hi * scale:{fmt}}]"


def table() -> str:
    """The markdown block: one table row per task and policy."""
    rows = [
        "| task | policy | IQM return [95 % CI] | score | mean \\|cadence error\\| rpm [CI] "
        "| within ±5 rpm | shifts/min | stalls |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    suite = None
    for task, policies in POLICIES.items():
        ev = evaluate(task, policies, quiet=True)
        suite = ev.config["suite"]
        for name in policies:
            p = ev.results["policies"][name]["suite"]
            m = p["metrics"]
            stalled = m["stalled"]["mean"]["point"]
            rows.append(
                f"| {task.capitalize()}-v1 | {name} | {_ci(m['return']['iqm'])} "
                f"| {p['normalized_score']:.0f} | {_ci(m['mean_abs_cadence_error_rpm']['mean'])} "
                f"| {100 * m['within_5rpm_fraction']['mean']['point']:.0f} % "
                f"| {m['shifts_per_min']['mean']['point']:.1f} | {100 * stalled:.0f} % |"
            )
    assert suite is not None
    note = (
        f"Suite `{suite['name']}`, 4 seeds per scenario; `velogym evaluate` with "
        "`--seed 0` (the bootstrap's), 2000 resamples. Score: 0 = constant, 100 = the "
        "task's fuzzy baseline, from per-scenario mean returns."
    )
    return "\n".join([BEGIN, "", *rows, "", note, "", END])


#: The v2 tasks' baselines, the task's fuzzy baseline first, with the classical shifter
#: (the reference of Shift-v2's score); the shipped agents are v1's and v3's.
POLICIES_V2 = {
    "cadence": ["fuzzy-force", "pid", "constant"],
    "shift": ["fuzzy-shift", "threshold-shift", "constant"],
    "ride": ["fuzzy-both", "pid-both", "fuzzy-force", "pid", "constant"],
}
#: The v3 tasks' baselines, the fuzzy reference first, with the classical shifter.
POLICIES_V3 = {
    "cadence": ["fuzzy-force", "pid", "constant"],
    "shift": ["fuzzy-shift", "threshold-shift", "agent-shift-v3", "constant"],
    "ride": [
        "fuzzy-both",
        "pid-both",
        "pid-both-v3",
        "agent-ride-v3",
        "fuzzy-force",
        "pid",
        "constant",
    ],
}


def table_version(version: int, policies_by_task: dict[str, list[str]]) -> str:
    """The block of task version ``version``: one row per task and policy, with
    the metrics v2 and later price."""
    begin, end = markers(f"suite-table-v{version}")
    rows = [
        "| task | policy | IQM return [95 % CI] | score | mean \\|cadence error\\| rpm [CI] "
        "| shifts/km | reversals | chatter/h | force variation /s | stalls |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for task, policies in policies_by_task.items():
        ev = evaluate(task, policies, quiet=True, version=version)
        for name in policies:
            p = ev.results["policies"][name]["suite"]
            m = p["metrics"]

            def mean(key: str, fmt: str, m=m) -> str:
                return format(m[key]["mean"]["point"], fmt)

            rows.append(
                f"| {task.capitalize()}-v{version} | {name} | {_ci(m['return']['iqm'])} "
                f"| {p['normalized_score_iqm']:.0f} "
                f"| {_ci(m['mean_abs_cadence_error_rpm']['mean'])} | {mean('shifts_per_km', '.2f')} "
                f"| {mean('reversals', '.1f')} | {mean('chatter_per_hour', '.1f')} "
                f"| {mean('force_variation_per_s', '.3f')} "
                f"| {100 * m['stalled']['mean']['point']:.0f} % |"
            )
    note = (
        f"Suite `standard-v1`, 4 seeds per scenario; `velogym evaluate --task-version {version}` "
        "with `--seed 0`, 2000 resamples. Score: the IQM over the 9 scenarios of the "
        "per-scenario normalized score (0 = constant, 100 = the task's reference: its fuzzy "
        f"baseline, `{reference('shift', version)}` on Shift). Reversals: shifts undoing one made at most 2 s before, per episode; force variation: "
        "the total variation of the force fraction per second."
    )
    return "\n".join([begin, "", *rows, "", note, "", end])


#: The controllers of the stress block.
STRESS_V2 = ("fuzzy-both", "pid-both")
#: The harsh rides of every stress comparison.
STRESS_RIDES = 2000


def stress_v2() -> str:
    """The v2 stress block: each failure kind over all time and on feasible time."""
    begin, end = markers("stress-v2")
    reports = {name: stress("ride", name, STRESS_RIDES, quiet=True, version=2).report
               for name in STRESS_V2}  # fmt: skip
    rows = [
        "| failure | "
        + " | ".join(f"{n}: all time | {n}: feasible time" for n in STRESS_V2)
        + " |",
        "| --- | " + " | ".join("--- | ---" for _ in STRESS_V2) + " |",
    ]

    def rate(f: dict | None) -> str:
        return "—" if f is None else _wilson(f)

    for kind in ("stalled", "fail_cadence", "fail_chatter", "fail_force_saturated", "any"):
        cells = []
        for name in STRESS_V2:
            rep = reports[name]
            cells += [rate(rep["failures"][kind]), rate(rep["failures_feasible"].get(kind))]
        rows.append(f"| {kind} | " + " | ".join(cells) + " |")
    infeasible = reports[STRESS_V2[0]]["percentiles"]["infeasible_fraction"]
    note = (
        f"`velogym stress --task ride --task-version 2 --profile harsh --rides {STRESS_RIDES}`, "
        "95 % Wilson intervals. Feasible time: only the steps at which some gear could hold "
        "the target at no more than full force at that grade and wind; on "
        f"{100 * infeasible['mean']:.0f} % of the harsh rides' time (median ride "
        f"{100 * infeasible['p50']:.0f} %) nobody could."
    )
    return "\n".join([begin, "", *rows, "", note, "", end])


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _sci(x: float) -> str:
    """``1.5e-6`` (not Python's ``1.5e-06``)."""
    mantissa, exponent = f"{x:.1e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def _value(check: dict) -> str:
    ours, unit = check["ours"], check["unit"]
    if unit == "yes = 1":
        return "yes" if ours == 1 else "no"
    if unit == "gear":
        return f"gear {ours:g}"
    return f"{ours:.3g} {unit}"


def _band(check: dict) -> str:
    lo, hi = check["band"]
    if check["unit"] == "yes = 1":
        return "yes"
    if check["unit"] == "gear":
        return f"exactly gear {lo:g}" if lo == hi else f"gears {lo:g}-{hi:g}"
    return f"[{lo:g}, {hi:g}] {check['unit']}"


def thesis_table() -> str:
    """The markdown block: every check of the reproduction (thesis chapter 4)."""
    rows = [
        "| figure | quantity | thesis | velogym | band | within |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    checks = compute()["checks"]
    for c in checks:
        within = "yes" if c["pass"] else "**no**, explained below"
        rows.append(f"| {c['figure']} | {_cell(c['quantity'])} | {_cell(c['thesis'])} | {_value(c)} "
                    f"| {_band(c)} | {within} |")  # fmt: skip
    passed = sum(c["pass"] for c in checks)
    note = (f"{passed} of {len(checks)} rows within their bands; `velogym reproduce` writes "
            "the same checks to `metrics.json` and `report.md`.")  # fmt: skip
    begin, end = markers("thesis-table")
    return "\n".join([begin, "", *rows, "", note, "", end])


def _uncontrolled(front: int, gear: int, physics_step_s: float) -> dict:
    """The thesis's uncontrolled ride (sports, force = rider weight, 60 s)."""
    return velogym.simulate({
        "duration_s": 60.0, "bike": {"preset": "sports"},
        "drivetrain": {"front_teeth": front, "gear": gear},
        "force": {"kind": "constant", "fraction": 1.0}, "sim": {"physics_step_s": physics_step_s},
    })  # fmt: skip


def measured_figures() -> str:
    """The markdown block of the model's measured figures (about 0.3 s)."""
    errors = {}
    for name, front, gear in (("42/13", 42, 7), ("22/32", 22, 1)):
        coarse = _uncontrolled(front, gear, 0.01)["speed_mps"][-1]
        fine = _uncontrolled(front, gear, 1e-4)["speed_mps"][-1]
        errors[name] = abs(coarse - fine) / fine
    trace = _uncontrolled(22, 1, 0.01)
    over = trace["cadence_rpm"] > 1000.0
    passes = f"at t = {trace['t_s'][over.argmax()]:.1f} s" if over.any() else "never"
    rust = (
        "`cargo test --release -p velogym-core --test sim -- --nocapture`; recomputed "
        "through `velogym.simulate` by `tools/readme_figures.py`"
    )
    rows = [
        "| check | result | command |",
        "| --- | --- | --- |",
        f"| accuracy, 42/13, force = rider weight, sports, 60 s | speed error "
        f"{_sci(errors['42/13'])} relative to a 1e-4 s reference | {rust} |",
        f"| accuracy, 22/32, same | {_sci(errors['22/32'])} relative (bar: 1e-4) | same |",
        "| energy balance, hills + gusty wind, 200 s | wheel work = ΔKE + ΔPE + drag + rolling "
        "to 2.4e-5 (Rust only: not recomputed here) | `cargo test …` as above |",
        f"| 22/32 uncontrolled passes 1000 rpm | {passes} (thesis: within seconds) | same |",
        "| a 60 s ride (601 trace rows) from Python | 1.1 ms (a timing, not recomputed) "
        '| `python -c "import velogym, timeit; print(timeit.timeit(lambda: '
        'velogym.simulate({}), number=100)/100)"` |',
    ]
    begin, end = markers("measured-figures")
    return "\n".join([begin, "", *rows, "", end])


def agent_ride() -> str:
    """The markdown block comparing agent-ride with fuzzy-both: the suite's
    test seeds, overall and per course, and a stress run on the harsh
    distributions."""
    names = ["agent-ride", "fuzzy-both"]
    ev = evaluate("ride", ["fuzzy-both", "agent-ride"], quiet=True)
    policies = {n: ev.results["policies"][n] for n in names}

    def mean(block: dict, key: str) -> dict:
        return block["metrics"][key]["mean"]

    def episodes(block: dict, key: str) -> str:
        m = block["metrics"][key]["mean"]
        return f"{round(m['point'] * m['n'])} of {m['n']}"

    rows = [
        "| Ride-v1 | agent-ride | fuzzy-both |",
        "| --- | --- | --- |",
    ]

    def row(label: str, cell: Callable[[dict], str], scope: str = "suite") -> None:
        rows.append(f"| {label} | " + " | ".join(cell(policies[n][scope]) for n in names) + " |")

    row(
        "mean \\|cadence error\\| rpm [95 % CI]",
        lambda b: _ci(mean(b, "mean_abs_cadence_error_rpm"), fmt=".2f"),
    )
    row("shifts per minute [CI]", lambda b: _ci(mean(b, "shifts_per_min"), fmt=".2f"))
    row("stalls", lambda b: f"{100 * mean(b, 'stalled')['point']:.0f} %")
    row("time within ±5 rpm", lambda b: f"{100 * mean(b, 'within_5rpm_fraction')['point']:.0f} %")
    row("IQM return [CI]", lambda b: _ci(b["metrics"]["return"]["iqm"], fmt=".0f"))
    row("episodes with chatter (3 shifts within 2 s)", lambda b: episodes(b, "fail_chatter"))
    row("episodes > 15 rpm off for over 10 s", lambda b: episodes(b, "fail_cadence"))
    for course in policies["fuzzy-both"]["scenarios"]:
        rows.append(f"| {course}: error rpm, shifts/min, episodes > 15 rpm off | " + " | ".join(
            "{:.2f}, {:.1f}, {}".format(
                mean(policies[n]["scenarios"][course], "mean_abs_cadence_error_rpm")["point"],
                mean(policies[n]["scenarios"][course], "shifts_per_min")["point"],
                episodes(policies[n]["scenarios"][course], "fail_cadence"))
            for n in names) + " |")  # fmt: skip
    reports = {n: stress("ride", n, STRESS_RIDES).report for n in names}
    cells = {
        "stalls": lambda r: f"{100 * r['failures']['stalled']['rate']:.1f} %",
        "median \\|cadence error\\| rpm":
            lambda r: f"{r['percentiles']['mean_abs_cadence_error_rpm']['p50']:.1f}",
        "rides with chatter": lambda r: f"{100 * r['failures']['fail_chatter']['rate']:.0f} %",
    }  # fmt: skip
    for label, cell in cells.items():
        rows.append(f"| stress, {STRESS_RIDES} harsh rides: {label} | "
                    + " | ".join(cell(reports[n]) for n in names) + " |")  # fmt: skip
    a, f = (mean(policies[n]["suite"], "shifts_per_min")["point"] for n in names)
    note = (f"Test seeds of `{ev.config['suite']['name']}` (`velogym evaluate --task ride --policy "
            f"agent-ride --compare fuzzy-both`); agent-ride shifts {100 * (1 - a / f):.0f} % less "
            f"often. Stress: `velogym stress --task ride --policy P --rides {STRESS_RIDES}`.")  # fmt: skip
    begin, end = markers("agent-ride")
    return "\n".join([begin, "", *rows, "", note, "", end])


TRAIN_TABLE = README.parent / "docs" / "training" / "train-table.json"


def _spread(block: dict, fmt: str) -> str:
    if block["median"] is None:
        return "n/a"
    return f"{block['median']:{fmt}} [{block['min']:{fmt}}, {block['max']:{fmt}}]"


def _is_default(candidate: dict) -> bool:
    from velogym import train

    hp = train.hyperparameters("ppo", candidate["envs"], candidate["overrides"])
    return (candidate["backend"] == train.DEFAULT_BACKEND and candidate["envs"] == train.DEFAULT_ENVS["ppo"]
            and hp == train.hyperparameters("ppo", train.DEFAULT_ENVS["ppo"], {}))  # fmt: skip


def _range(values: list, fmt: str) -> str:
    return f"{min(values):{fmt}} to {max(values):{fmt}}"


def _final_error(summary: dict) -> str:
    errors = sorted(s["final_validation"]["val_mean_abs_cadence_error_rpm"]
                    for s in summary["per_seed"])  # fmt: skip
    return f"{statistics.median(errors):.2f} [{errors[0]:.2f}, {errors[-1]:.2f}]"


def training_table() -> str:
    """The training candidates side by side (``docs/training/train-table.json``)."""
    import json

    doc = json.loads(TRAIN_TABLE.read_text(encoding="utf-8"))
    rows = ["| trainer (PPO, Ride-v1) | env-steps | wall-clock s | env-steps/s | s to fuzzy-both's validation error, per seed "
            "| at the end: validation score | validation \\|error\\| rpm | chosen checkpoint: "
            "test \\|error\\| rpm | test shifts/min |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for c in doc["candidates"]:
        summary = c["summary"]
        o = summary["over_seeds"]
        reached = ", ".join("not reached" if s["wall_s_to_reference_error"] is None
                            else f"{s['wall_s_to_reference_error']:.0f}" for s in summary["per_seed"])  # fmt: skip
        name = c["name"] + (" **(the default)**" if _is_default(c) else "")
        per_seed = summary["per_seed"]
        rows.append(f"| {name} | {_range([s['steps_trained'] for s in per_seed], ',')} | "
                    f"{_range([s['wall_s'] for s in per_seed], '.0f')} | "
                    f"{_spread(o['steps_per_s'], ',.0f')} | {reached} | "
                    f"{_spread(o['final_val_score'], '.1f')} | {_final_error(summary)} | "
                    f"{_spread(o['test_mean_abs_cadence_error_rpm'], '.2f')} | "
                    f"{_spread(o['test_shifts_per_min'], '.2f')} |")  # fmt: skip
    ref = doc["candidates"][0]["summary"]["reference"]
    m = doc["machine"]
    note = (f"Median [min, max] over {len(doc['candidates'][0]['summary']['per_seed'])} seeds, "
            f"each trained for the env-steps its rate, measured just before, gives in "
            f"{doc['seconds_per_seed']:.0f} s (validation every 100 000 steps for the classic "
            "settings, 500 000 for the others, adds to the wall-clock time and is counted in "
            f"env-steps/s), round robin in one run of `python tools/train_table.py` on "
            f"{m['cpu']} ({m['instruction_set']}, {m['cores']} cores). fuzzy-both's validation "
            f"error is {ref['val_mean_abs_cadence_error_rpm']:.2f} rpm at "
            f"{ref['val_shifts_per_min']:.2f} shifts/min; each seed's checkpoint is chosen by "
            f"the rule {doc['candidates'][0]['summary']['selection']['text']!r} and evaluated "
            "on the suite's test seeds.")  # fmt: skip
    begin, end = markers("training-table")
    return "\n".join([begin, "", *rows, "", note, "", end])


BENCH_JSON = DOCS / "benchmarks" / "bench-env.json"
#: An earlier measurement on another machine, kept as the record (block ``bench-env-2026-12-18``).
BENCH_EARLIER = DOCS / "benchmarks" / "bench-env-2026-12-18-avx2.json"
BENCH_FORMAT = 1
INTEGRATION = DOCS / "integration.md"


def _bench_measurement(path: Path = BENCH_JSON) -> dict | None:
    """The measurement of ``tools/bench_table.py`` in ``path``, if one was taken."""
    if not path.exists():
        return None
    doc = json.loads(path.read_text(encoding="utf-8"))
    if doc.get("format") != BENCH_FORMAT:
        raise SystemExit(f"{path}: format {doc.get('format')!r}, expected {BENCH_FORMAT}")
    return doc


def _not_measured(name: str) -> str:
    begin, end = markers(name)
    text = ("Not measured yet on this version: on a quiet machine, run `python "
            "tools/bench_table.py`, then `python tools/readme_figures.py --block bench-env "
            "--block bench-goals`.")  # fmt: skip
    return "\n".join([begin, "", text, "", end])


def _accuracy() -> str:
    """The sentence on v2's physics step from docs/integration.md's
    candidates table (the fitted step's worst error over v1's, per group)."""
    text = INTEGRATION.read_text(encoding="utf-8")
    table = text.split("<!-- integration-candidates begin -->", 1)[1].split("<!--", 1)[0]
    header, _, *rows = [line for line in table.splitlines() if line.startswith("|")]
    groups = re.findall(r"worst on ([^|]+?) \|", header)
    row = next(r for r in rows if r.startswith("| fitted_rk4 0.02 s |"))
    ratios = [c.strip() for c in row.strip("|").split("|")][3::2]
    parts = ", ".join(f"{r} of v1's on {g}" for r, g in zip(ratios, groups, strict=True))
    return (f"Accuracy of v2's physics step (fitted RK4 at 0.02 s, [the physics step](integration.md), "
            f"open loop against a 10⁻⁴ s reference): its worst error is {parts} (bound: 1.5).")  # fmt: skip


def _mega(rate: float) -> str:
    return f"{rate / 1e6:.2f} M"


def _machine(doc: dict) -> str:
    m = doc["machine"]
    load = m["load_average_before"][0]
    return (f"Measured {doc['date']} at commit {doc['commit']} on {m['cpu']} ({m['cores']} "
            f"cores; the core's lane code runs its {m['simd']} build), load average {load:.1f} "
            f"at the start: `{doc['command']}`, the best of {doc['runs']} runs of "
            f"{doc['seconds']:g} s of each harness, the runs of all harnesses interleaved; "
            "uniform random Box actions (64 steps drawn from `default_rng(0)`, cycled), the "
            "same episodes for every harness of a version.")  # fmt: skip


def bench_env_table(path: Path = BENCH_JSON, name: str = "bench-env") -> str:
    """The benchmark block of docs/benchmarks.md: v1 and v2 side by side, from the
    measurement in ``path``."""
    doc = _bench_measurement(path)
    if doc is None:
        return _not_measured(name)
    r, kind = doc["results"], bench.ACTIONS[1]
    rows = ["| what | v1 | v2 | v2 / v1 |", "| --- | --- | --- | --- |"]

    def row(label: str, v1: float, v2: float, cell, ratio: float) -> None:
        rows.append(f"| {label} | {cell(v1)} | {cell(v2)} | {ratio:.2f} |")

    for n in doc["sizes"]:
        rate = {h: [r[bench.env_key(h, v, n, kind)] for v in bench.VERSIONS]
                for h in bench.BATCH_HARNESSES}  # fmt: skip
        core = rate[bench.CORE]
        row(f"core `Batch.step` (raw), N = {n}: ns per env-step", *(1e9 / x for x in core),
            lambda x: f"{x:.0f}", core[0] / core[1])  # fmt: skip
        for h, label in ((bench.NATIVE, "`make_vec` `VectorEnv.step`"),
                         (bench.LEAN, '`make_vec` `VectorEnv.step`, `infos="lean"`'),
                         (bench.NUMPY, "numpy comparator (`numpy_ride.py`)")):  # fmt: skip
            row(f"{label}, N = {n}: env-steps/s", *rate[h], _mega, rate[h][1] / rate[h][0])
        for h, label in ((bench.NATIVE, "`make_vec` / numpy"),
                         (bench.LEAN, '`make_vec` (`infos="lean"`) / numpy')):  # fmt: skip
            over = [x / y for x, y in zip(rate[h], rate[bench.NUMPY], strict=True)]
            row(
                f"{label}, N = {n}",
                *over,
                lambda x: f"{x:.1f}\N{MULTIPLICATION SIGN}",
                over[1] / over[0],
            )
    cartpole = r[bench.CARTPOLE]
    for lean, label in (
        (False, "one `gym.make` env"),
        (True, 'one `gym.make` env, `infos="lean"`'),
    ):
        single = [r[bench.single_key(v, lean)] for v in bench.VERSIONS]
        row(f"{label}: µs per step", *(1e6 / x for x in single), lambda x: f"{x:.2f}",
            single[0] / single[1])  # fmt: skip
        row(f"{label}: step time / CartPole-v1's ({1e6 / cartpole:.2f} µs)",
            *(cartpole / x for x in single), lambda x: f"{x:.2f}", single[0] / single[1])  # fmt: skip
    sync = [r[bench.sync_key(v)] for v in bench.VERSIONS]
    row("`SyncVectorEnv` of 16 envs: env-steps/s", *sync, lambda x: f"{x / 1e3:.0f} k",
        sync[1] / sync[0])  # fmt: skip
    if bench.stress_key(1) in r:
        stress = [r[bench.stress_key(v)] for v in bench.VERSIONS]
        row(f"`velogym stress` of fuzzy-both, {doc['stress_rides']} harsh rides: ride-minutes/s",
            *stress,
            lambda x: f"{x:,.0f}", stress[1] / stress[0])  # fmt: skip
    note = (
        f"{_machine(doc)} v2 / v1: of the time per step for the rows in ns or µs and the "
        "step-time shares, of the rates elsewhere. " + _accuracy()
    )
    begin, end = markers(name)
    return "\n".join([begin, "", *rows, "", note, "", end])


def bench_goals() -> str:
    """The README's block: issue 19's goals against the measurement."""
    doc = _bench_measurement()
    if doc is None:
        return _not_measured("bench-goals")
    rows = ["| goal | measured | target |", "| --- | --- | --- |"]
    for g in doc["goals"]:
        sign = "≤" if g["at_most"] else "≥"
        mark = "" if g["met"] else " (not met)"
        rows.append(f"| {g['goal']} | {g['value']:,.2f}{mark} | {sign} {g['bound']:g} |")
    note = (f"{doc['machine']['cpu']} ({doc['machine']['simd']}), {doc['date']}, "
            f"`{doc['command']}`; random actions, `make_vec` with its default (full) "
            "infos. " + _accuracy()
            .replace("](integration.md)", "](docs/integration.md)"))  # fmt: skip
    begin, end = markers("bench-goals")
    return "\n".join([begin, "", *rows, "", note, "", end])


#: The recorded sweeps of each task version (``tools/record_sweeps.py --json``).
#: The recorded sweeps by (task, version) (``tools/record_sweeps.py``).
SWEEPS = {("ride", 2): README.parent / "docs" / "training" / "sweeps-v2.json",
          ("ride", 3): README.parent / "docs" / "training" / "sweeps-v3.json",
          ("shift", 3): README.parent / "docs" / "training" / "sweeps-shift-v3.json"}  # fmt: skip
#: The columns of the sweeps' tables: (title, test metric, format).
SWEEP_V2_COLUMNS = (("\\|error\\| rpm", "mean_abs_cadence_error_rpm", ".2f"),
                    ("shifts/km", "shifts_per_km", ".2f"), ("reversals", "reversals", ".1f"),
                    ("chatter/h", "chatter_per_hour", ".1f"),
                    ("force var/s", "force_variation_per_s", ".3f"), ("stall %", "stalled", ".0%"))  # fmt: skip


def _with_interval(block: dict, fmt: str) -> str:
    if fmt.endswith("%"):
        return f"{block['point']:{fmt}}"
    return f"{block['point']:{fmt}} [{block['lo']:{fmt}}, {block['hi']:{fmt}}]"


def _machine_text(m: dict) -> str:
    """``AMD EPYC (AVX2, 2 cores)``: a sweep's machine as its record holds it."""
    return f"{m['cpu']} ({m['instruction_set']}, {m['cores']} cores)"


def training_sweeps(version: int, task: str = "ride") -> str:
    """Each recorded sweep of ``task`` version ``version``: its seeds, their selected
    checkpoints on the test seeds beside the baselines on the same episodes
    (:data:`SWEEPS`)."""
    doc = json.loads(SWEEPS[task, version].read_text(encoding="utf-8"))
    head = " | ".join(t for t, _, _ in SWEEP_V2_COLUMNS)
    ref = reference(task, version)
    rows = [f"| run | seed | env-steps | wall-clock s | s to {ref}'s val. error | "
            f"chosen step | score | {head} |",
            "| --- " * (7 + len(SWEEP_V2_COLUMNS)) + "|"]  # fmt: skip
    for entry in doc["sweeps"]:
        summary = entry["summary"]
        for s in summary["per_seed"]:
            t = s["test"]
            cells = " | ".join(_with_interval(t[k], f) for _, k, f in SWEEP_V2_COLUMNS)
            reached = s.get("wall_s_to_reference_error")
            rows.append(f"| {entry['name']} | {s['seed']} | {s['steps_trained']:,} | "
                        f"{s['wall_s']:.0f} | {'never' if reached is None else f'{reached:.0f}'} | "
                        f"{s['selected_step']:,} | "
                        f"{t['normalized_score']:.1f} | {cells} |")  # fmt: skip
    first = doc["sweeps"][0]["summary"]["per_seed"][0]["test"]
    for name in (n for n, v in first.items() if isinstance(v, dict) and "return" in v):
        b = first[name]
        cells = " | ".join(_with_interval(b[k], f) for _, k, f in SWEEP_V2_COLUMNS)
        rows.append(f"| {name} (baseline) | | | | | | {b['normalized_score']:.1f} | {cells} |")
    machines = [_machine_text(e.get("machine", doc.get("machine"))) for e in doc["sweeps"]]
    if len(set(machines)) == 1:
        trained = f"Trained on {machines[0]}"
    else:
        trained = "Trained on " + "; ".join(f"{e['name']!r} on {m}"
                                            for e, m in zip(doc["sweeps"], machines, strict=True))  # fmt: skip
    rule = doc["sweeps"][0]["summary"]["selection"]["text"]
    note = (f"The test seeds of `{doc['sweeps'][0]['summary']['suite']}` on "
            f"`{doc['sweeps'][0]['summary']['env_id']}`, 95 % intervals (stratified bootstrap); "
            f"score: the mean over scenarios of the normalized score (0 = constant, 100 = "
            f"{ref}). Each seed's checkpoint chosen by the rule {rule!r}, fixed before "
            f"training. {trained}, recorded with `python tools/record_sweeps.py`.")  # fmt: skip
    begin, end = markers(
        f"training-v{version}" if task == "ride" else f"training-{task}-v{version}"
    )
    return "\n".join([begin, "", *rows, "", note, "", *sweep_stress(doc), end])


def _wilson(f: dict) -> str:
    return f"{100 * f['rate']:.1f} % [{100 * f['lo']:.1f}, {100 * f['hi']:.1f}]"


def sweep_stress(doc: dict) -> list[str]:
    """The stress failures of every seed of the recorded sweeps that have them
    (``record_sweeps.py --stress``), beside the baseline's: the table's lines and
    its note, or nothing."""
    entries = [e for e in doc["sweeps"] if "stress" in e]
    if not entries:
        return []
    kinds = list(next(iter(entries[0]["stress"]["per_seed"].values())))
    rows = ["| run | seed | " + " | ".join(kinds) + " |", "| --- " * (2 + len(kinds)) + "|"]
    for entry in entries:
        for seed, failures in entry["stress"]["per_seed"].items():
            cells = " | ".join(_wilson(failures[k]) for k in kinds)
            rows.append(f"| {entry['name']} | {seed} | {cells} |")
    ((name, failures),) = entries[-1]["stress"]["baseline"].items()
    rows.append(
        f"| {name} (baseline) | | " + " | ".join(_wilson(failures[k]) for k in kinds) + " |"
    )
    rides = {e["stress"]["rides"] for e in entries}
    note = (f"`velogym stress` of each seed's chosen checkpoint, {' or '.join(map(str, rides))} "
            "rides of the harsh profile (seeds 0 on), which no sweep trained on: failures on "
            "feasible time, `stalled` over all the time, 95 % Wilson intervals; recorded with "
            "`python tools/record_sweeps.py --stress`.")  # fmt: skip
    return [*rows, "", note, ""]


RESELECTION = README.parent / "docs" / "training" / "reselection-v3.json"


def _count(f: dict, rides: int) -> str:
    return f"{f['count']}/{rides}"


def reselection() -> str:
    """The stress-aware choice over the recorded Ride-v3 sweeps
    (``tools/reselect_by_stress.py``): per seed, its candidates, how many are eligible,
    its choice's validation score and stress-validation failures, test results and
    stress test failures; the baseline's on the same rides."""
    doc = json.loads(RESELECTION.read_text(encoding="utf-8"))
    rule, rides = doc["rule"], doc["rule"]["rides"]
    rows = ["| run | seed | eligible | chosen step | val. score | force limit (val.) | "
            "cadence band (val.) | test \\|error\\| rpm | force var/s | test score | "
            "stress: cadence band | stress: force limit |",
            "| --- " * 12 + "|"]  # fmt: skip
    for sweep in doc["sweeps"]:
        base = sweep["baseline"]["failures"]
        for seed in sweep["per_seed"]:
            good = [c for c in seed["candidates"] if eligible_by_overlap(c["failures"], base)]
            head = (
                f"| {sweep['name']} | {seed['seed']} | {len(good)} of {len(seed['candidates'])} |"
            )
            if seed["chosen_step"] is None:
                rows.append(head + " none |" + " |" * 8)
                continue
            (c,) = (c for c in seed["candidates"] if c["step"] == seed["chosen_step"])
            t, st = seed["test"], seed.get("stress", {})
            stress_cells = " | ".join(_wilson(st[k]) if k in st else "n/a"
                                      for k in ("fail_cadence", "fail_force_saturated"))  # fmt: skip
            rows.append(f"{head} {c['step']:,} | {c['val_score']:.1f} | "
                        f"{_count(c['failures']['fail_force_saturated'], rides)} | "
                        f"{_count(c['failures']['fail_cadence'], rides)} | "
                        f"{_with_interval(t['mean_abs_cadence_error_rpm'], '.2f')} | "
                        f"{t['force_variation_per_s']['point']:.3f} | "
                        f"{t['normalized_score']:.1f} | {stress_cells} |")  # fmt: skip
    sweep = doc["sweeps"][-1]
    base, name = sweep["baseline"]["failures"], sweep["baseline"]["name"]
    test = next(s["test"][name] for w in doc["sweeps"] for s in w["per_seed"] if "test" in s)
    ((_, tested),) = sweep["stress"]["baseline"].items()
    rows.append(f"| {name} (baseline) | | | | | {_count(base['fail_force_saturated'], rides)} | "
                f"{_count(base['fail_cadence'], rides)} | "
                f"{_with_interval(test['mean_abs_cadence_error_rpm'], '.2f')} | "
                f"{test['force_variation_per_s']['point']:.3f} | {test['normalized_score']:.1f} | "
                f"{_wilson(tested['fail_cadence'])} | {_wilson(tested['fail_force_saturated'])} |")  # fmt: skip
    chosen = doc["chosen"]
    note = (f"The rule: {rule['text']}. Force limit and cadence band (val.): failures on "
            f"feasible time on those {rides} rides. Test: the suite's test seeds, 95 % "
            f"intervals; stress: `velogym stress`, {sweep['stress']['rides']} harsh rides "
            f"(seeds 0 on), 95 % Wilson intervals. The choice over all seeds: "
            f"{chosen['sweep']!r}, seed {chosen['seed']}. Computed on "
            f"{_machine_text(doc['machine'])} with "
            "`python tools/reselect_by_stress.py --stress 2000`.")  # fmt: skip
    begin, end = markers("reselection-v3")
    return "\n".join([begin, "", *rows, "", note, "", end])


RESELECTION_PAIRED = README.parent / "docs" / "training" / "reselection-paired-v3.json"
#: Issue 20's stress goal: the most rides in which a controller may chatter.
CHATTER_GOAL = 0.01


def _stress_goal_met(failures: dict, paired: dict) -> bool:
    """No failure kind more frequent than the baseline's beyond the paired interval, and
    chatter in at most :data:`CHATTER_GOAL` of the rides."""
    return (failures["fail_chatter"]["rate"] <= CHATTER_GOAL
            and all(p["lo"] <= 0 for p in paired.values()))  # fmt: skip


#: The failure kinds' names in the re-selection's table.
_KIND_TITLES = {"fail_cadence": "cadence band", "stalled": "stalls",
                "fail_force_saturated": "force limit"}  # fmt: skip


def _nearest(candidates: list[dict]) -> dict:
    """The candidate nearest to eligible: the smallest highest low end of its kinds' paired
    intervals (the earlier of equal ones)."""
    return min(candidates, key=lambda c: (max(p["lo"] for p in c["paired"].values()), c["step"]))


def reselection_paired() -> str:
    """The stress-aware choice by the paired test over the kept Ride-v3 sweeps
    (``tools/reselect_by_stress.py``, ``reselection-paired-v3.json``): per seed, how many
    candidates are eligible and its choice, and the paired differences from the baseline
    of its choice or, without one, of its candidate nearest to eligible; then each choice's
    test results and stress test, with the paired difference and the stress goal."""
    doc = json.loads(RESELECTION_PAIRED.read_text(encoding="utf-8"))
    rule, base = doc["rule"], doc["sweeps"][-1]["baseline"]["name"]
    kinds = ("fail_cadence", "stalled", "fail_force_saturated")
    rows = ["| run | seed | eligible | chosen step | shown candidate | val. score | "
            + " | ".join(f"{_KIND_TITLES[k]} - {base}, pp" for k in kinds) + " |",
            "| --- " * 9 + "|"]  # fmt: skip
    chosen_rows = []
    for sweep in doc["sweeps"]:
        for seed in sweep["per_seed"]:
            good = [c for c in seed["candidates"] if eligible(c)]
            assert seed["chosen_step"] == (choose(seed["candidates"]) or {}).get("step")
            step = seed["chosen_step"]
            shown = (next(c for c in seed["candidates"] if c["step"] == step) if step is not None
                     else _nearest(seed["candidates"]))  # fmt: skip
            rows.append(f"| {sweep['name']} | {seed['seed']} | {len(good)} of "
                        f"{len(seed['candidates'])} | {'none' if step is None else f'{step:,}'} | "
                        f"{shown['step']:,} | {shown['val_score']:.2f} | "
                        + " | ".join(_paired_cell(shown["paired"][k]) for k in kinds) + " |")  # fmt: skip
            if step is not None:
                chosen_rows.append(_chosen_row(sweep["name"], seed))
    chosen = doc["chosen"]
    note = (f"The rule: {rule['text']}. Shown candidate: the seed's choice or, where none is "
            "eligible, the candidate nearest to eligible (the smallest highest low end of its "
            f"paired intervals); its failures on those {rule['rides']} rides less {base}'s, with "
            "Newcombe's paired 95 % interval (stalls over all the time, the rest on feasible "
            "time). The choice over all seeds: "
            + (f"{chosen['sweep']!r}, seed {chosen['seed']}" if chosen else
               "none, no seed having an eligible checkpoint")
            + f". Computed on {_machine_text(doc['machine'])} with `python "
            "tools/reselect_by_stress.py --stress 2000 --json "
            "docs/training/reselection-paired-v3.json`.")  # fmt: skip
    if chosen_rows:
        stress_rides = doc["sweeps"][-1]["stress"]["rides"]
        chosen_rows = ["", "| run | seed | test \\|error\\| rpm | shifts/km | force var/s | "
                       f"test score | stress: cadence band | - {base}, pp | stress goal |",
                       "| --- " * 9 + "|", *chosen_rows, "",
                       f"Test: the suite's test seeds, 95 % intervals; stress: `velogym stress`, "
                       f"{stress_rides} harsh rides (seeds 0 on), the 95 % Wilson interval and "
                       f"the paired difference from {base} on the same rides; the stress goal: "
                       f"no failure kind more frequent than {base}'s beyond the paired interval "
                       f"and chatter in at most {100 * CHATTER_GOAL:g} % of rides."]  # fmt: skip
    begin, end = markers("reselection-paired-v3")
    return "\n".join([begin, "", *rows, "", note, *chosen_rows, "", end])


def _chosen_row(name: str, seed: dict) -> str:
    """A chosen checkpoint's test results and stress test (:func:`reselection_paired`)."""
    t, st, sp = seed["test"], seed["stress"], seed["stress_paired"]
    return (f"| {name} | {seed['seed']} | "
            f"{_with_interval(t['mean_abs_cadence_error_rpm'], '.2f')} | "
            f"{t['shifts_per_km']['point']:.2f} | {t['force_variation_per_s']['point']:.3f} | "
            f"{t['normalized_score']:.1f} | {_wilson(st['fail_cadence'])} | "
            f"{_paired_cell(sp['fail_cadence'])} | "
            f"{'met' if _stress_goal_met(st, sp) else 'missed'} |")  # fmt: skip


#: The v3 agent issue 20's goals are checked for, and the baselines it must beat.
AGENT_V3 = "agent-ride-v3"
BASELINES_V3 = ("pid-both", "pid-both-v3", "fuzzy-both")
#: The PIDs of Ride-v3, the score's and the stress test's classical controllers.
PIDS_V3 = ("pid-both", "pid-both-v3")
#: (title, metric, the goal's bound as a function of the better baseline's mean, lower
#: is better, format) of the suite goals; the better baseline is the lower mean.
SUITE_GOALS = (
    ("mean \\|cadence error\\| rpm", "mean_abs_cadence_error_rpm", 0.9, ".2f"),
    ("shifts/km", "shifts_per_km", 0.5, ".2f"),
    ("reversals per episode", "reversals", 1.0, ".2f"),
    ("chatter/h", "chatter_per_hour", 1.0, ".1f"),
    ("stalls", "stalled", 1.0, ".0%"),
)


def feasible_error_row(mean: Callable[[str, str], float], diff: Callable[..., str],
                       pairs: dict) -> str:  # fmt: skip
    """The goals table's row of the cadence error on feasible time, the error a controller
    answers for, beside the goal's, which includes the descents on which no gear holds the
    target: the goal's test (at most 0.9 x the better baseline's, the paired interval below
    0), marked as not the goal."""
    key = "mean_abs_cadence_error_feasible_rpm"
    better = min(BASELINES_V3, key=lambda n: mean(n, key))
    cells = " | ".join(f"{mean(n, key):.2f}" for n in (AGENT_V3, *BASELINES_V3))
    met = mean(AGENT_V3, key) <= 0.9 * mean(better, key) and pairs[better][key]["hi"] < 0
    return (
        f"| (not the goal) the same on feasible time, ≤ 0.9 x {better}'s | {cells} | "
        f"{diff(better, key, '.2f')} | ({'yes' if met else 'no'}) |"
    )


@functools.cache
def _results_v3(task: str, names: tuple[str, ...]) -> dict:
    """``velogym evaluate``'s results of ``names`` (the agent first) on the v3 task, run
    once however many blocks read them."""
    return evaluate(task, list(names), quiet=True, version=3).results


def _paired(task: str, names: tuple[str, ...]) -> tuple[dict, Callable, Callable, dict]:
    """``velogym evaluate`` of ``names`` (the agent first) on the v3 task: each policy's
    suite block, ``mean(name, key)`` and ``diff(against, key, fmt)``, the agent's paired
    per-episode difference with its interval."""
    res = _results_v3(task, names)
    suite = {n: res["policies"][n]["suite"] for n in names}
    pairs = {p["y"]: p["mean_difference"] for p in res["paired_differences"] if p["x"] == names[0]}

    def mean(name: str, key: str) -> float:
        return suite[name]["metrics"][key]["mean"]["point"]

    def diff(against: str, key: str, fmt: str) -> str:
        d = pairs[against][key]
        return f"{d['point']:+{fmt}} [{d['lo']:+{fmt}}, {d['hi']:+{fmt}}]"

    return suite, mean, diff, pairs


def _goal_row(names: tuple[str, ...], title: str, key: str, factor: float, fmt: str,
              against: str, mean: Callable, diff: Callable, pairs: dict) -> str:  # fmt: skip
    """A goal: the agent's mean at most ``factor`` x ``against``'s (and, for a ratio, the
    paired interval of the difference below 0)."""
    agent = mean(names[0], key)
    met = agent <= factor * mean(against, key) + 1e-12 and (
        factor == 1.0 or pairs[against][key]["hi"] < 0
    )
    sign = "≤" if factor == 1.0 else f"≤ {factor:g} x"
    cells = " | ".join(format(mean(n, key), fmt) for n in names)
    return (f"| {title} {sign} {against}'s | {cells} | {diff(against, key, fmt)} "
            f"| {'yes' if met else '**no**'} |")  # fmt: skip


def _score_row(names: tuple[str, ...], suite: dict, against: str, diff: Callable,
               pairs: dict) -> str:  # fmt: skip
    """The score goal: met when the agent's score is the higher and the interval of its
    paired return difference lies above 0 (beyond the noise)."""
    score = {n: suite[n]["normalized_score_iqm"] for n in names}
    cells = " | ".join(f"{score[n]:.1f}" for n in names)
    higher = score[names[0]] > score[against]
    interval = pairs[against]["return"]
    if higher and interval["lo"] > 0:
        met = "yes"
    elif interval["hi"] < 0:
        met = "**no** (its return is lower beyond the noise)"
    else:
        met = "**no** (within the noise)" if higher else "**no**"
    return (f"| score above {against}'s | {cells} | return {diff(against, 'return', '.0f')} "
            f"| {met} |")  # fmt: skip


@functools.cache
def _stress_run(task: str, policy: str) -> StressResult:
    """``velogym stress`` of ``policy`` on the v3 task's :data:`STRESS_RIDES` harsh rides,
    once for every block that shows it."""
    return stress(task, policy, STRESS_RIDES, quiet=True, version=3)


def _stress_rows(task: str, agent: str, baselines: tuple[str, ...]) -> list[str]:
    """``velogym stress`` of the agent and the classical baselines on the same rides: each
    failure kind with its Wilson interval, and the agent's difference from each baseline
    with its paired interval; met when no paired interval lies above 0."""
    runs = {n: _stress_run(task, n) for n in (agent, *baselines)}
    failures = {n: failures_of(run.report) for n, run in runs.items()}
    paired = {b: paired_failures(runs[agent], runs[b]) for b in baselines}
    rows = ["", f"| velogym stress, {STRESS_RIDES} harsh rides: failure on feasible time "
            f"| {' | '.join((agent, *baselines))} | "
            + " | ".join(f"agent - {b} [paired CI]" for b in baselines) + " | met |",
            "|" + " --- |" * (2 * len(baselines) + 3)]  # fmt: skip
    for kind in STRESS_KINDS:
        a = failures[agent][kind]
        met = not any(paired[b][kind]["more_often"] for b in baselines) and (
            kind != "fail_chatter" or a["rate"] <= CHATTER_GOAL
        )
        label = kind + (f" (≤ {100 * CHATTER_GOAL:g} % of rides)" if kind == "fail_chatter" else "")
        label += " (all time)" if kind == "stalled" else ""
        cells = " | ".join(_wilson(failures[n][kind]) for n in (agent, *baselines))
        diffs = " | ".join(_paired_cell(paired[b][kind]) for b in baselines)
        rows.append(f"| {label} | {cells} | {diffs} | {'yes' if met else '**no**'} |")
    return rows


def _paired_cell(p: dict) -> str:
    return f"{100 * p['difference']:+.1f} [{100 * p['lo']:+.1f}, {100 * p['hi']:+.1f}]"


def _goals_note(task: str, names: tuple[str, ...], baselines: tuple[str, ...]) -> str:
    return (f"`velogym evaluate --task {task} --policy {names[0]} --compare {' '.join(names[1:])}` "
            f"(4 test seeds per scenario) and `velogym stress --task {task} --task-version 3 "
            f"--policy {names[0]} --rides {STRESS_RIDES} --compare {' '.join(baselines)}`. "
            "Paired CI: the stratified bootstrap of the per-episode difference; a ratio goal "
            "needs it below 0. Stress: 95 % Wilson intervals; the differences in percentage "
            "points on the same rides, with Newcombe's paired interval; met when none lies "
            "above 0.")  # fmt: skip


def agent_goals() -> str:
    """Issue 20's goals for agent-ride-v3 on Ride-v3: the suite's test seeds (each metric
    against the best of pid-both, pid-both-v3 and fuzzy-both, with the paired bootstrap
    interval of the per-episode difference), the force variation against fuzzy-both's, the
    score against each PID's, and velogym stress (2000 harsh rides, failures on feasible
    time) against both PIDs."""
    names = (AGENT_V3, *BASELINES_V3)
    suite, mean, diff, pairs = _paired("ride", names)
    rows = [f"| goal on the suite's test seeds | {' | '.join(names)} | "
            "agent - better baseline [95 % paired CI] | met |",
            "|" + " --- |" * (len(names) + 3)]  # fmt: skip
    for title, key, factor, fmt in SUITE_GOALS:
        better = min(BASELINES_V3, key=lambda n, key=key: mean(n, key))
        rows.append(_goal_row(names, title, key, factor, fmt, better, mean, diff, pairs))
        if key == "mean_abs_cadence_error_rpm":
            rows.append(feasible_error_row(mean, diff, pairs))
    rows.append(_goal_row(names, "force variation /s", "force_variation_per_s", 1.0, ".3f",
                          "fuzzy-both", mean, diff, pairs))  # fmt: skip
    rows += [_score_row(names, suite, pid, diff, pairs) for pid in PIDS_V3]
    rows += _stress_rows("ride", AGENT_V3, PIDS_V3)
    begin, end = markers("agent-ride-v3")
    return "\n".join([begin, "", *rows, "", _goals_note("ride", names, PIDS_V3), "",
                      end])  # fmt: skip


def cadence_by_scenario() -> str:
    """Where the suite's mean cadence error comes from, for agent-ride-v3 and the
    baselines on Ride-v3: per scenario the mean |error| over all the time and over feasible
    time, and the share of time on which no gear could hold the target; then what the
    0.9 x goal asks of the scenarios other than the one with the most infeasible time."""
    names = (AGENT_V3, *BASELINES_V3)
    res = _results_v3("ride", names)

    def value(name: str, scenario: str | None, key: str) -> float:
        block = res["policies"][name]
        block = block["suite"] if scenario is None else block["scenarios"][scenario]
        return block["metrics"][key]["mean"]["point"]

    error, feasible = "mean_abs_cadence_error_rpm", "mean_abs_cadence_error_feasible_rpm"
    scenarios = list(res["policies"][AGENT_V3]["scenarios"])
    head = " | ".join([*names, *(f"{n}, feasible time" for n in names)])
    rows = [f"| scenario | time infeasible: {' / '.join(names)} | {head} |",
            "|" + " --- |" * (2 + 2 * len(names))]  # fmt: skip
    for sc in scenarios:
        cells = [f"{value(n, sc, error):.2f}" for n in names]
        cells += [f"{value(n, sc, feasible):.2f}" for n in names]
        infeasible = " / ".join(f"{value(n, sc, 'infeasible_fraction'):.0%}" for n in names)
        rows.append(f"| {sc} | {infeasible} | " + " | ".join(cells) + " |")
    # the goal is against the better baseline on the metric
    best = min(BASELINES_V3, key=lambda n: value(n, None, error))
    episodes = res["policies"][AGENT_V3]["scenarios"][scenarios[0]]["metrics"][error]["mean"]["n"]
    worst = max(scenarios, key=lambda sc: value(best, sc, "infeasible_fraction"))
    others = [sc for sc in scenarios if sc != worst]

    def rest(name: str) -> float:
        return statistics.fmean(value(name, sc, error) for sc in others)

    share = value(best, worst, error) / len(scenarios)
    total = value(best, None, error)
    needed = (0.9 * total * len(scenarios) - value(AGENT_V3, worst, error)) / len(others)
    note = (
        f"Means over each scenario's {episodes} test episodes (`velogym evaluate --task ride --policy "
        f"{AGENT_V3} --compare {' '.join(BASELINES_V3)}`); infeasible: no gear holds the "
        f"target with a force between none and the cap (`target_feasible`). {worst} gives "
        f"{share:.2f} of {best}'s {total:.2f} rpm over the suite ({share / total:.0%}), "
        f"{value(best, worst, 'infeasible_fraction'):.0%} of its time infeasible. On "
        f"the other {len(others)} scenarios the mean \\|error\\| is "
        + ", ".join(f"{rest(n):.2f} ({n})" for n in names)
        + f". With its own error on {worst}, {AGENT_V3} meets the 0.9 x goal only at "
        f"{needed:.2f} rpm on those {len(others)}: "
        f"{1 - needed / rest(best):.0%} below {best}'s there."
    )
    worse = [sc for sc in scenarios if value(AGENT_V3, sc, feasible) > value(best, sc, feasible)]
    note += (f" On feasible time {AGENT_V3}'s error is above {best}'s on {len(worse)} of the "
             f"{len(scenarios)} scenarios ({', '.join(worse) or 'none'}).")  # fmt: skip
    behind = max(others, key=lambda sc: value(AGENT_V3, sc, error) - value(best, sc, error))
    power, distance = "mean_rider_power_w", "distance_m"
    note += (
        f" Where {AGENT_V3} is furthest behind {best}, {behind}, it rides at "
        f"{value(AGENT_V3, behind, power):.0f} W on average against {best}'s "
        f"{value(best, behind, power):.0f} W and covers "
        f"{value(AGENT_V3, behind, distance) / 1000:.2f} km of the course in the ride's time "
        f"against {value(best, behind, distance) / 1000:.2f} km."
    )
    begin, end = markers("cadence-by-scenario")
    return "\n".join([begin, "", *rows, "", note, "", end])


def _agent_force_mode() -> dict[str, Any]:
    """How the shipped agent-ride-v3 acts on the force: the action kwargs it was trained with
    (its ``.npz`` header), the force levels among them."""
    from velogym.agents import path
    from velogym.policies.mlp import MlpPolicy

    kwargs = MlpPolicy.load(path(AGENT_V3)).header["env_kwargs"]
    return {
        k: kwargs[k] for k in ("action_mode", "force_levels", "max_force_change") if k in kwargs
    }


def _act(policy: Any, obs: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """A baseline's actions for ``run_first_episodes``."""
    return policy.predict(obs, episode_start=starts)[0]


def _quantized_force_variation(teacher: str) -> dict[str, float]:
    """Each scenario's mean force variation per second of baseline ``teacher`` on Ride-v3
    ridden through the agent's force levels (:func:`_agent_force_mode`), the suite's test seeds."""
    from velogym import suites
    from velogym.evaluation.basics import make_vec_env
    from velogym.evaluation.runner import run_first_episodes
    from velogym.policies import baselines
    from velogym.policies.loading import BASELINES

    out, mode = {}, _agent_force_mode()
    for scenario in suites.load("standard-v1").for_task("ride"):
        vec = make_vec_env("ride", len(scenario.seeds), mode, version=3)
        try:
            policy = baselines.make_policy(BASELINES[teacher], vec)
            stats, _, _ = run_first_episodes(
                vec,
                functools.partial(_act, policy),
                scenario.seeds,
                [scenario.options] * len(scenario.seeds),
            )
        finally:
            vec.close()
        out[scenario.name] = float(np.mean(stats["force_variation_per_s"]))
    return out


def force_by_scenario() -> str:
    """Where the agent's force varies: per scenario the mean force variation per second
    of agent-ride-v3 and the baselines, and of pid-both-v3 ridden through the agent's
    force levels, so that the levels are not taken for the cause of a dither."""
    names = (AGENT_V3, *BASELINES_V3)
    res = _results_v3("ride", names)
    key = "force_variation_per_s"

    def value(name: str, scenario: str) -> float:
        return res["policies"][name]["scenarios"][scenario]["metrics"][key]["mean"]["point"]

    quantized = _quantized_force_variation("pid-both-v3")
    scenarios = list(res["policies"][AGENT_V3]["scenarios"])
    levels = "pid-both-v3 through the agent's force levels"
    rows = [f"| scenario | {' | '.join(names)} | {levels} | {AGENT_V3} / pid-both-v3 |",
            "|" + " --- |" * (3 + len(names))]  # fmt: skip
    for sc in scenarios:
        cells = [f"{value(n, sc):.3f}" for n in names] + [f"{quantized[sc]:.3f}"]
        rows.append(
            f"| {sc} | "
            + " | ".join(cells)
            + f" | {value(AGENT_V3, sc) / value('pid-both-v3', sc):.1f} |"
        )
    config = json.loads(gym.make("velogym/Ride-v3", **_agent_force_mode()).unwrapped.config_json)
    level = 2 * config["max_force_change"] / (config["force_levels"] - 1)
    period, ride = config["sim"]["control_period_s"], config["episode"]["max_episode_steps"]
    more = [sc for sc in scenarios if value(AGENT_V3, sc) > value("pid-both-v3", sc)]
    most = max(scenarios, key=lambda sc: value(AGENT_V3, sc) / value("pid-both-v3", sc))
    episodes = res["policies"][AGENT_V3]["scenarios"][scenarios[0]]["metrics"][key]["mean"]["n"]
    note = (
        f"Force variation: the total variation of the force fraction per second, the mean over "
        f"each scenario's {episodes} test episodes (`velogym evaluate --task ride --policy "
        f"{AGENT_V3} --compare {' '.join(BASELINES_V3)}`). The baselines act on a continuous force; "
        f"the agent picks one of Ride's {config['force_levels']} force levels a step "
        f"(`multi_discrete`, a change of {level:.2f} a level); the column before the last rides "
        f"pid-both-v3 through the same levels. "
        f"{AGENT_V3}'s force varies more than pid-both-v3's on {len(more)} of the "
        f"{len(scenarios)} scenarios ({', '.join(more) or 'none'}), most on {most} "
        f"({value(AGENT_V3, most) / value('pid-both-v3', most):.1f} x), where pid-both-v3 "
        f"through the agent's levels varies {quantized[most]:.3f}: "
        + (
            "the levels do not force the dither."
            if value(AGENT_V3, most) > 1.5 * quantized[most]
            else "as much as the agent."
        )
    )
    extra = (value(AGENT_V3, most) - quantized[most]) * period  # force change a step
    cost = config["reward"]["force_cost"] * extra
    note += (f" Under the task's force cost ({config['reward']['force_cost']:g} per unit of "
             f"change) the agent's variation above that costs {cost:.4f} of a step's reward "
             f"there, {cost * ride:.0f} over a ride of {ride} steps.")  # fmt: skip
    begin, end = markers("force-by-scenario")
    return "\n".join([begin, "", *rows, "", note, "", end])


#: The reward terms of the v3 tasks as the infos carry them, in the reward table's order.
REWARD_TERMS = ("cadence", "power", "shift", "shift_recency", "reversal", "force", "stall",
                "finish")  # fmt: skip


def _term_returns(names: tuple[str, ...]) -> tuple[dict, list[str], list]:
    """Each policy's per-episode sums of every reward term (``reward_<term>`` in the infos)
    and its episode stats on the suite's test episodes of Ride-v3, as ``velogym evaluate``
    rides them; with each episode's scenario name and the scenarios."""
    import numpy as np
    from velogym.evaluation.runner import make_vec_env, prepare, run_first_episodes

    ev, sources = prepare("ride", names, seed=0, reps=100, version=3)
    seeds = [s for _, s in ev.episodes]
    options = [ev.scenarios[j].options for j, _ in ev.episodes]
    out = {}
    for source, _ in sources:
        vec = make_vec_env("ride", len(seeds), source.env_kwargs, source.name, 3)
        sums = {term: np.zeros(len(seeds)) for term in REWARD_TERMS}

        def on_step(infos: dict, running: np.ndarray, sums: dict = sums) -> None:
            for term, total in sums.items():
                total += np.where(running, infos[f"reward_{term}"], 0.0)

        stats, _, _ = run_first_episodes(vec, source.actor(vec), seeds, options, on_step=on_step)
        vec.close()
        assert np.allclose(sum(sums.values()), stats["return"]), source.name  # the terms add up
        out[source.name] = (sums, stats)
    return out, [ev.scenarios[j].name for j, _ in ev.episodes], ev.scenarios


def return_terms() -> str:
    """Where agent-ride-v3's return goes beside the baselines': the mean per episode of each
    reward term on the suite's test episodes, then the scenarios where the agent's return
    is furthest below the best baseline's, with the rider's power against its target."""
    import numpy as np

    names = (AGENT_V3, *BASELINES_V3)
    res, scenario_of, scenarios = _term_returns(names)
    rows = [f"| reward term, mean per test episode | {' | '.join(names)} |",
            "|" + " --- |" * (len(names) + 1)]  # fmt: skip
    for term in (*REWARD_TERMS, "return"):
        cells = [(res[n][1]["return"] if term == "return" else res[n][0][term]).mean()
                 for n in names]  # fmt: skip
        label = "**return**" if term == "return" else term.replace("_", " ")
        rows.append(f"| {label} | " + " | ".join(f"{c:.1f}" for c in cells) + " |")
    best = max(BASELINES_V3, key=lambda n: res[n][1]["return"].mean())
    gap = {term: res[AGENT_V3][0][term].mean() - res[best][0][term].mean() for term in REWARD_TERMS}
    worst_term = min(gap, key=gap.get)
    by_scenario = {
        sc: np.array([s == sc for s in scenario_of]) for sc in dict.fromkeys(scenario_of)
    }

    def shortfall(sc: str) -> float:
        m = by_scenario[sc]
        return (res[AGENT_V3][0][worst_term][m] - res[best][0][worst_term][m]).mean()

    behind = sorted(by_scenario, key=shortfall)[:2]
    power = "mean_rider_power_w"
    target = {sc.name: sc.options["target_power_w"] for sc in scenarios}
    # "most of it": the two scenarios give more than half of the suite's mean shortfall
    assert sum(shortfall(sc) for sc in behind) / len(by_scenario) < gap[worst_term] / 2
    parts = [
        f"{sc} ({target[sc]:.0f} W target: it rides at "
        f"{res[AGENT_V3][1][power][by_scenario[sc]].mean():.0f} W, {best} at "
        f"{res[best][1][power][by_scenario[sc]].mean():.0f} W; {shortfall(sc):+.0f} of {worst_term})"
        for sc in behind
    ]  # fmt: skip
    note = (
        f"Sums of each step's reward terms (`reward_<term>` in the infos, the Ride page's reward "
        f"table) over each of the suite's test episodes, averaged over them; the terms add up "
        f"to the return. {AGENT_V3}'s mean return is {sum(gap.values()):+.1f} from {best}'s, "
        f"the best baseline's; its largest shortfall is the {worst_term} term "
        f"({gap[worst_term]:+.1f}), most of it on " + " and on ".join(parts) + ". Both riders' "
        "masses lie outside the default profile's and inside the harsh riders', which the "
        "agent's curriculum trains on from its second stage on ({doc}`training`: the "
        "seventeenth sweep trains on masses that reach them throughout, the eighteenth with "
        "twice the power weight; neither is shipped)."
    )
    profile = velogym._core.randomization_profile
    lo, hi = json.loads(profile("default"))["rider_mass_kg"]
    wide_lo, wide_hi = json.loads(profile("harsh_riders"))["rider_mass_kg"]
    mass = {sc.name: sc.options["rider_mass_kg"] for sc in scenarios}
    assert all(not lo <= mass[sc] <= hi and wide_lo <= mass[sc] <= wide_hi for sc in behind), (
        behind, mass)  # fmt: skip
    begin, end = markers("return-terms-v3")
    return "\n".join([begin, "", *rows, "", note, "", end])


#: The Shift-v3 agent, the baseline of issue 20's goals and the classical shifter.
AGENT_SHIFT_V3 = "agent-shift-v3"
SHIFT_BASELINES_V3 = ("fuzzy-shift", "threshold-shift")
#: (title, metric, factor, format) of agent-shift's goals against fuzzy-shift (issue 20);
#: the same rows against threshold-shift at factor 1 follow.
SHIFT_GOALS = (
    ("mean \\|cadence error\\| rpm", "mean_abs_cadence_error_rpm", 0.9, ".2f"),
    ("shifts/km", "shifts_per_km", 0.3, ".2f"),
    ("chatter/h", "chatter_per_hour", 1.0, ".1f"),
)


def agent_shift_goals() -> str:
    """Issue 20's goals for agent-shift-v3 on Shift-v3 against fuzzy-shift (cadence error
    at most 0.9 x, shifts per km at most 0.3 x, no chatter), the same metrics against
    threshold-shift, the stronger classical shifter, the score against threshold-shift's
    (the task's reference), and velogym stress against threshold-shift."""
    names = (AGENT_SHIFT_V3, *SHIFT_BASELINES_V3)
    suite, mean, diff, pairs = _paired("shift", names)
    rows = [f"| goal on the suite's test seeds | {AGENT_SHIFT_V3} | fuzzy-shift | "
            "threshold-shift | agent - baseline [95 % paired CI] | met |",
            "| --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for against, goals in (("fuzzy-shift", SHIFT_GOALS),
                           ("threshold-shift", [(*g[:2], 1.0, g[3]) for g in SHIFT_GOALS])):  # fmt: skip
        rows += [_goal_row(names, title, key, factor, fmt, against, mean, diff, pairs)
                 for title, key, factor, fmt in goals]  # fmt: skip
    rows.append(_score_row(names, suite, "threshold-shift", diff, pairs))
    rows += _stress_rows("shift", AGENT_SHIFT_V3, ("threshold-shift",))
    begin, end = markers("agent-shift-v3")
    return "\n".join([begin, "", *rows, "", _goals_note("shift", names, ("threshold-shift",)),
                      "", end])  # fmt: skip


SHIFT_FLOOR = DOCS / "baselines" / "shift-floor-v3.json"


def shift_floor() -> str:
    """How low a classical shifter's cadence error goes on Shift-v3 beside issue 20's goal
    for agent-shift-v3: ``docs/baselines/shift-floor-v3.json`` (``tools/shift_floor.py``,
    a grid of threshold shifters on the suite's test seeds, the best chosen in hindsight)
    with the agent and the baselines from the goals table's evaluation."""
    doc = json.loads(SHIFT_FLOOR.read_text(encoding="utf-8"))
    points = doc["points"]
    names = (AGENT_SHIFT_V3, *SHIFT_BASELINES_V3)
    _, mean, _, _ = _paired("shift", names)
    keys = shift_floor_tool.METRICS
    fmts = (".2f", ".2f", ".2f", ".0f")

    def cells(values: list[float]) -> str:
        return " | ".join(f"{v:{f}}" for v, f in zip(values, fmts, strict=True))

    def point_row(title: str, p: dict) -> str:
        params = (f"T = {p['threshold_rpm']:g} rpm, P = {p['persistence_s']:g} s, "
                  f"I = {p['min_interval_s']:g} s")  # fmt: skip
        return f"| {title} ({params}) | " + cells([p[k] for k in keys]) + " |"

    (factor,) = (g[2] for g in SHIFT_GOALS if g[1] == keys[0])
    goal = factor * mean("fuzzy-shift", keys[0])
    default = ThresholdShiftPolicy(env_config={"task": "shift"}).config
    rows = ["| shifter, Shift-v3, the suite's test seeds | mean \\|cadence error\\| rpm | "
            "on feasible time | shifts/km | chatter/h |",
            "| --- | --- | --- | --- | --- |",
            f"| issue 20's goal: 0.9 x fuzzy-shift's | {goal:.2f} | | | |"]  # fmt: skip
    for name in names:
        title = name
        if name == "threshold-shift":
            title += (f" (its defaults: {default['down_threshold_rpm']:g} rpm below, "
                      f"{default['up_threshold_rpm']:g} above, {default['persistence_s']:g} s, "
                      f"{default['min_interval_s']:g} s)")  # fmt: skip
        rows.append(f"| {title} | " + cells([mean(name, k) for k in keys]) + " |")
    best = shift_floor_tool.best
    lowest = best(points)
    agent_shifts = mean(AGENT_SHIFT_V3, "shifts_per_km")
    rows.append(point_row("the grid's lowest", lowest))
    rows.append(point_row("the grid's lowest with a minimum interval",
                          best([p for p in points if p["min_interval_s"] > 0])))  # fmt: skip
    if any(p["shifts_per_km"] <= agent_shifts for p in points):
        rows.append(point_row(f"the grid's lowest shifting at most as often as {AGENT_SHIFT_V3}",
                              best(points, max_shifts_per_km=agent_shifts)))  # fmt: skip
    grid = doc["grid"]
    note = (
        f"The grid: `threshold-shift` with the same threshold T below and above the target, "
        f"T in {{{', '.join(f'{t:g}' for t in grid['threshold_rpm'])}}} rpm, persistence P in "
        f"{{{', '.join(f'{t:g}' for t in grid['persistence_s'])}}} s, minimum interval I in "
        f"{{{', '.join(f'{t:g}' for t in grid['min_interval_s'])}}} s: {len(points)} shifters, "
        f"each evaluated on the test seeds of the goals table and the lowest chosen on them, "
        f"in hindsight (`python tools/shift_floor.py`, recorded in "
        f"`docs/baselines/shift-floor-v3.json`). The lowest of all is "
        f"{lowest[keys[0]] - goal:.2f} rpm above the goal "
        f"({lowest[keys[0]] / goal - 1:.0%}), shifting "
        f"{lowest['shifts_per_km'] / agent_shifts:.0f} times as often as {AGENT_SHIFT_V3}; "
        f"{sum(p[keys[0]] <= goal for p in points)} of the {len(points)} reach the goal."
    )
    # The page's prose says so: the agent is less than two tenths of an rpm above the lowest.
    assert mean(AGENT_SHIFT_V3, keys[0]) - lowest[keys[0]] < 0.2
    config = json.loads(gym.make(f"velogym/Shift-v{doc['task_version']}").unwrapped.config_json)
    drivetrain = config["drivetrain"]
    cogs = drivetrain["cassette"]
    steps = [b / a - 1 for a, b in itertools.pairwise(cogs)]
    note += (
        f" The cassette's neighbouring cogs ({drivetrain['front_teeth']} x {cogs[0]}-{cogs[-1]}) "
        f"differ by {min(steps):.0%} to {max(steps):.0%}: a shift changes the cadence by as much."
    )
    begin, end = markers("shift-floor")
    return "\n".join([begin, "", *rows, "", note, "", end])


def stress_targets() -> str:
    """agent-ride-v3's stress cadence failures against pid-both's, as ridden and with the
    rides' target cadences clamped into the default profile's range (``tools/stress_targets.py``)."""
    doc = json.loads(stress_targets_tool.RECORD.read_text(encoding="utf-8"))
    for name in stress_targets_tool.POLICIES:  # the record's rides as ridden are the stress goal's
        run = _stress_run(doc["task"], name)
        ride = (run.rides, run.config["seed"], run.config["profile"]["name"])
        assert ride == (doc["rides"], doc["seed"], doc["profile"]), name
        failing = [k for k, failed in enumerate(run.stats[doc["stat"]]) if failed > 0]
        assert failing == doc["failed"][name]["as_ridden"], name
    begin, end = markers("stress-targets")
    return "\n".join([begin, "", stress_targets_tool.render(), "", end])


#: Every block: its name and the function writing it.
BLOCKS: dict[str, Callable[[], str]] = {
    "suite-table": table,
    "suite-table-v2": functools.partial(table_version, 2, POLICIES_V2),
    "suite-table-v3": functools.partial(table_version, 3, POLICIES_V3),
    "stress-v2": stress_v2,
    "thesis-table": thesis_table,
    "measured-figures": measured_figures,
    "agent-ride": agent_ride,
    "training-table": training_table,
    "training-v2": functools.partial(training_sweeps, 2),
    "training-v3": functools.partial(training_sweeps, 3),
    "training-shift-v3": functools.partial(training_sweeps, 3, "shift"),
    "reselection-v3": reselection,
    "reselection-paired-v3": reselection_paired,
    "agent-ride-v3": agent_goals,
    "cadence-by-scenario": cadence_by_scenario,
    "force-by-scenario": force_by_scenario,
    "return-terms-v3": return_terms,
    "agent-shift-v3": agent_shift_goals,
    "shift-floor": shift_floor,
    "stress-targets": stress_targets,
    "bench-env-2026-12-18": functools.partial(
        bench_env_table, BENCH_EARLIER, "bench-env-2026-12-18"
    ),
    "bench-env": bench_env_table,
    "bench-goals": bench_goals,
}


@functools.cache
def _block(name: str) -> str:
    """Block ``name``, computed once however many files hold it."""
    return BLOCKS[name]()


def render(text: str, names: list[str]) -> tuple[str, list[str]]:
    """``text`` with blocks ``names`` rewritten, and the names of the blocks
    whose markers are missing."""
    missing = []
    for name in names:
        begin, end = markers(name)
        if begin not in text or end not in text:
            missing.append(name)
            continue
        start, stop = text.index(begin), text.index(end) + len(end)
        text = text[:start] + _block(name) + text[stop:]
    return text, missing


def locate(paths: list[Path], names: list[str]) -> tuple[dict[Path, list[str]], list[str]]:
    """Which of ``paths`` hold each block of ``names`` (file -> its blocks), and
    the problems: blocks in no file."""
    where: dict[Path, list[str]] = {}
    problems = []
    texts = {path: path.read_text(encoding="utf-8") for path in paths}
    for name in names:
        begin, end = markers(name)
        holders = [path for path, text in texts.items() if begin in text or end in text]
        if not holders:
            shown = ", ".join(path.name for path in paths)
            problems.append(f"{shown} has no {name} block (markers {' ... '.join(markers(name))})")
        for path in holders:
            where.setdefault(path, []).append(name)
    return where, problems


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--check", action="store_true", help="fail if a file differs")
    parser.add_argument(
        "--readme",
        type=Path,
        action="append",
        help="only this file (repeatable; default README.md and docs/**/*.md)",
    )
    parser.add_argument(
        "--block",
        action="append",
        choices=list(BLOCKS),
        help="only this block (repeatable; default all)",
    )
    parser.add_argument("--print", action="store_true", help="print the blocks, change nothing")
    args = parser.parse_args()
    names = args.block or list(BLOCKS)
    if args.print:
        print("\n\n".join(BLOCKS[name]() for name in names))
        return 0
    where, problems = locate(args.readme or files(), names)
    for problem in problems:
        print(problem, file=sys.stderr)
    failed = bool(problems)
    for path, blocks in where.items():
        text = path.read_text(encoding="utf-8")
        new, missing = render(text, blocks)
        for name in missing:
            print(f"{path.name}'s {name} block lacks a marker (markers "
                  f"{' ... '.join(markers(name))})", file=sys.stderr)  # fmt: skip
            failed = True
        if args.check:
            if new != text:
                old_lines, new_lines = text.splitlines(), new.splitlines()
                diff = [f"  {path.name}: {a}\n  code:   {b}"
                        for a, b in zip(old_lines, new_lines, strict=False) if a != b][:5]  # fmt: skip
                print(f"{path.name}'s measured tables differ from the code; run "
                      "python tools/readme_figures.py", *diff, sep="\n", file=sys.stderr)  # fmt: skip
                failed = True
        elif new != text:
            path.write_text(new, encoding="utf-8")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())

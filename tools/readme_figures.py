"""Writes the README's table of the baselines on the benchmark suite from a
fresh ``velogym evaluate`` of every task, or checks it (``--check``, run by
``tests/test_readme.py``): the figures in the README come from the code.

    python tools/readme_figures.py          # rewrite the block in README.md
    python tools/readme_figures.py --check  # exit 1 if README.md differs
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from velogym.evaluation import evaluate

README = Path(__file__).resolve().parent.parent / "README.md"
BEGIN = "<!-- suite-table:begin (tools/readme_figures.py) -->"
END = "<!-- suite-table:end -->"

#: The baselines of each task, the task's fuzzy reference first.
POLICIES = {
    "cadence": ["fuzzy-force", "pid", "constant"],
    "shift": ["fuzzy-shift", "constant"],
    "ride": ["fuzzy-both", "fuzzy-force", "pid", "fuzzy-shift", "constant"],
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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--check", action="store_true", help="fail if README.md differs")
    args = parser.parse_args()
    text = README.read_text(encoding="utf-8")
    start, end = text.index(BEGIN), text.index(END) + len(END)
    new = text[:start] + table() + text[end:]
    if args.check:
        if new != text:
            print("README.md's suite table differs from a fresh evaluation; run "
                  "python tools/readme_figures.py", file=sys.stderr)  # fmt: skip
            return 1
        return 0
    README.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())

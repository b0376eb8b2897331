"""Draws the figures of the v3 agents beside their baselines that the README and
``docs/agents.md`` show: the suite's Pareto plot (cadence error against shifts per km,
with the force variation) and one ride of the climbing ``hohenzollern`` course (cadence
and target, gear, force, grade), both from ``velogym evaluate`` on the suite's test seeds.

    python tools/agent_figures.py   # writes docs/figures/{pareto,ride}_<task>_v3.png

Run it again when a shipped agent or a baseline changes (``tools/ship_agent.py`` says
so). Needs matplotlib only.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "docs" / "figures"

#: Each v3 agent's figures: the policies of its Pareto plot, and those of its ride (the
#: strongest classical controller and the thesis's; without fuzzy-shift, whose shifting
#: many times a minute would hide the others).
AGENT_FIGURES = {
    "ride": (["agent-ride-v3", "pid-both-v3", "pid-both", "fuzzy-both"],
             ["agent-ride-v3", "pid-both-v3", "fuzzy-both"]),
    "shift": (["agent-shift-v3", "threshold-shift", "fuzzy-shift"],
              ["threshold-shift", "agent-shift-v3"]),
}  # fmt: skip


def draw(task: str, out: Path = OUT) -> list[Path]:
    """``out/pareto_<task>_v3.png`` and ``out/ride_<task>_v3.png``."""
    import matplotlib

    matplotlib.use("Agg")
    from velogym.evaluation import evaluate, pareto_points
    from velogym.evaluation.report import example_ride_figure, pareto_figure

    policies, riders = AGENT_FIGURES[task]
    name = f"{task.capitalize()}-v3"
    course = ROOT / "python" / "velogym" / "suites" / "standard-v1" / "hohenzollern.toml"
    out.mkdir(parents=True, exist_ok=True)
    suite = evaluate(task, policies, version=3, quiet=True, reps=100)
    pareto = pareto_figure({n: p for n, p in pareto_points(suite).items() if n in policies},
                           out / f"pareto_{task}_v3.png",
                           title=f"velogym/{name}, suite standard-v1: 36 episodes a policy")  # fmt: skip
    ride = evaluate(task, riders, version=3, scenario_file=str(course), quiet=True, reps=100)
    ride_path = example_ride_figure(
        {r.policy.name: r.trace for r in ride.runs if r.policy.name in riders},
        out / f"ride_{task}_v3.png",
        title=f"velogym/{name}: the hohenzollern course, its first seed",
    )
    return [pareto, ride_path]


def main() -> int:
    for task in AGENT_FIGURES:
        for path in draw(task):
            print(path.relative_to(ROOT))
    return 0


if __name__ == "__main__":
    sys.exit(main())

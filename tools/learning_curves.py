"""Draws the learning curves of the shipped agents that the README shows,
from the validation logs shipped beside them (``<name>-log.csv`` in
``python/velogym/agents/``), with the task's reference baseline on the same
validation episodes as the dashed reference.

    python tools/learning_curves.py [NAME ...]  # writes docs/learning-curves/<agent>.png

and, without names, also ``sweep-v<N>-<k>.png``: every seed of each recorded
sweep (``tools/record_sweeps.py``).

Needs matplotlib only (the logs are what ``velogym train`` wrote).
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

from velogym import agents, training
from velogym.mlp_policy import MlpPolicy
from velogym.policies import reference

OUT = Path(__file__).resolve().parent.parent / "docs" / "learning-curves"


def draw(name: str, out: Path = OUT) -> Path:
    """``out/<name>.png`` from the agent's shipped log."""
    task, _ = agents.AGENTS[name]
    with agents.log_path(name).open(newline="") as f:
        rows = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    policy = MlpPolicy.load(agents.path(name))
    version = policy.task_version or 1
    validation = training.Validation.build(task, policy.env_kwargs, version)
    validation.run_references()
    ref = reference(task, version)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{name}.png"
    training.learning_curve(rows, path, reference={f"{ref} (validation)": validation.reference[ref]},
                            title=f"{name} ({training.env_id(task, version)}): the training run's "
                                  "validation log")  # fmt: skip
    return path


def draw_sweeps(out: Path = OUT) -> list[Path]:
    """``out/sweep-v<N>-<k>.png`` (``sweep-<task>-v<N>-<k>.png`` but for Ride): every
    seed's validation curves of the k-th sweep recorded in ``docs/training/sweeps-v<N>.json``
    (``sweeps-<task>-v<N>.json``; those that hold the
    seeds' logs), as ``velogym train --seeds`` draws them."""
    import json

    from velogym.train.sweep import sweep_curves

    paths = []
    for record in sorted((OUT.parent / "training").glob("sweeps-*.json")):
        kind = record.stem.removeprefix("sweeps-")  # v3, shift-v3
        for k, entry in enumerate(json.loads(record.read_text(encoding="utf-8"))["sweeps"]):
            if "logs" not in entry:
                continue
            summary = entry["summary"]
            path = out / f"sweep-{kind}-{k}.png"
            sweep_curves({int(s): rows for s, rows in entry["logs"].items()}, path,
                         title=f"{summary['env_id']}: {entry['name']}, every seed's validation",
                         reference=summary["reference"])  # fmt: skip
            paths.append(path)
    return paths


def main(names: list[str]) -> int:
    for name in names or agents.AGENTS:
        if agents.log_path(name).exists():
            print(draw(name))
        else:
            print(f"{name}: no log at {agents.log_path(name)}", file=sys.stderr)
    if not names:
        for path in draw_sweeps():
            print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

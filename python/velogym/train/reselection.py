"""A finished sweep's checkpoints chosen again by :class:`~velogym.train.stress_selection.StressRule`,
without training: what ``tools/reselect_by_stress.py`` records for the docs."""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from velogym.train.checkpoints import checkpoint_name
from velogym.train.config import TrainingError
from velogym.train.stress_selection import StressRule, candidates_of, choose, stress_baseline
from velogym.train.sweep import read_log, seed_folder, test_results


def reselect(out: Path, rule: StressRule, say: Callable[[str], None] = print) -> dict[str, Any]:
    """:class:`~velogym.train.stress_selection.StressRule` applied to the finished sweep in
    ``out``: per seed, every candidate's validation score and stress failures and the
    choice (with its test results on the suite, :func:`~velogym.train.sweep.test_results`);
    the baseline's failures on the same rides; the sweep's choice."""
    summary_path = out / "summary.json"
    if not summary_path.is_file():
        raise TrainingError(f"{out}: not a finished sweep (no summary.json)")
    summary = json.loads(summary_path.read_text(encoding="utf-8"))
    task, version = summary["task"], int(summary.get("task_version", 1))
    base, baseline = stress_baseline(task, version, rule)
    per_seed = []
    for entry in summary["per_seed"]:
        folder = seed_folder(out, entry["seed"])
        candidates = candidates_of(folder, read_log(folder), entry["steps_trained"], task,
                                   version, rule, baseline)  # fmt: skip
        chosen = choose(candidates)
        say(f"{out} seed {entry['seed']}: {len(candidates)} candidates, "
            + (f"chose step {chosen['step']:,}" if chosen else "none eligible"))  # fmt: skip
        seed_doc: dict[str, Any] = {"seed": entry["seed"], "candidates": candidates,
                                    "chosen_step": chosen and chosen["step"]}  # fmt: skip
        if chosen is not None:
            policy = folder / "checkpoints" / checkpoint_name(chosen["step"]) / "policy.npz"
            seed_doc["test"] = test_results(task, version, policy)
        per_seed.append(seed_doc)
    chosen_seeds = [s for s in per_seed if s["chosen_step"] is not None]
    best = max(chosen_seeds, key=lambda s: _score_of(s), default=None)
    return {"task": task, "task_version": version, "rule": rule.to_json(), "baseline": base,
            "per_seed": per_seed, "chosen_seed": best and best["seed"]}  # fmt: skip


def _score_of(seed_doc: Mapping[str, Any]) -> float:
    (row,) = (c for c in seed_doc["candidates"] if c["step"] == seed_doc["chosen_step"])
    return float(row["val_score"])

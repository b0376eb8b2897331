"""The validation split of a training run: the suite's scenarios for the task
with seeds held out from the test seeds (:data:`~velogym.train.config.VALIDATION_SEEDS`),
the deterministic policy as shipped, and the score normalized between
``constant`` (0) and the task's fuzzy baseline (100) per scenario."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from velogym.train.config import SUITE, VALIDATION_SEEDS, TrainingError


@dataclass
class Validation:
    task: str
    env_kwargs: dict[str, Any]
    version: int
    seeds: list[int]
    options: list[Any]
    scenario_index: np.ndarray
    n_scenarios: int
    reference: dict[str, dict[str, float]] = field(default_factory=dict)
    ref_returns: dict[str, np.ndarray] = field(default_factory=dict)
    vec: Any = None

    @classmethod
    def build(cls, task: str, env_kwargs: Mapping[str, Any], version: int = 1) -> Validation:
        """The split of ``task`` on ``velogym/<Task>-v<version>`` for a policy of ``env_kwargs``."""
        from velogym import suites

        scenarios = suites.load(SUITE).for_task(task)
        seeds, options, index = [], [], []
        for j, scen in enumerate(scenarios):
            overlap = set(int(s) for s in scen.seeds) & set(VALIDATION_SEEDS)
            if overlap:  # pragma: no cover - a property of the shipped suite
                raise TrainingError(f"suite {SUITE} scenario {scen.name!r} uses validation seeds "
                                    f"{sorted(overlap)}")  # fmt: skip
            for s in VALIDATION_SEEDS:
                seeds.append(int(s))
                options.append(scen.options)
                index.append(j)
        return cls(task, dict(env_kwargs), int(version), seeds, options, np.array(index),
                   len(scenarios))  # fmt: skip

    def _run(self, vec: Any, actor: Callable[[np.ndarray, np.ndarray], Any],
             should_stop: Callable[[], bool] | None = None) -> dict[str, np.ndarray] | None:  # fmt: skip
        """The first episode of every validation ride; None when ``should_stop`` ended it early."""
        from velogym.evaluation.runner import run_first_episodes

        stats, finished, _ = run_first_episodes(vec, actor, self.seeds, self.options,
                                                should_stop=should_stop)  # fmt: skip
        return stats if bool(np.all(finished)) else None

    def _summary(self, stats: Mapping[str, np.ndarray]) -> dict[str, float]:
        def mean(key: str) -> float:
            v = np.asarray(stats[key], dtype=np.float64)
            v = v[np.isfinite(v)]
            return float(v.mean()) if v.size else math.nan

        return {
            "val_mean_return": mean("return"),
            "val_mean_abs_cadence_error_rpm": mean("mean_abs_cadence_error_rpm"),
            "val_shifts_per_min": mean("shifts_per_min"),
            "val_stall_rate": mean("stalled"),
            "val_mean_length": mean("length"),
        }

    def _per_scenario(self, returns: np.ndarray) -> np.ndarray:
        return np.array([float(np.mean(returns[self.scenario_index == j]))
                         for j in range(self.n_scenarios)])  # fmt: skip

    def run_references(self) -> None:
        """The reference baseline (:func:`~velogym.policies.loading.reference`) and
        ``constant`` on the validation episodes."""
        from velogym.evaluation.runner import make_vec_env
        from velogym.policies.loading import load_policy, reference

        for name in (reference(self.task, self.version), "constant"):
            source = load_policy(name, self.task)
            vec = make_vec_env(self.task, len(self.seeds), source.env_kwargs,
                               version=self.version)  # fmt: skip
            stats = self._run(vec, source.actor(vec))
            vec.close()
            self.reference[name] = self._summary(stats)
            self.ref_returns[name] = self._per_scenario(np.asarray(stats["return"], np.float64))

    def score(self, returns: np.ndarray) -> float:
        from velogym.policies.loading import reference

        high = self.ref_returns[reference(self.task, self.version)]
        low = self.ref_returns["constant"]
        mine = self._per_scenario(returns)
        ok = np.abs(high - low) > 1e-12
        if not ok.any():
            return math.nan
        return float(np.mean(100.0 * (mine[ok] - low[ok]) / (high[ok] - low[ok])))

    def evaluate(self, predict: Callable[[np.ndarray], Any],
                 should_stop: Callable[[], bool] | None = None) -> dict[str, float] | None:  # fmt: skip
        """The deterministic policy ``predict(raw_obs) -> actions`` on the split;
        None when ``should_stop()`` (polled every step) ended it before every ride finished."""
        from velogym.evaluation.runner import make_vec_env

        if self.vec is None:
            self.vec = make_vec_env(self.task, len(self.seeds), self.env_kwargs,
                                    version=self.version)  # fmt: skip
        stats = self._run(self.vec, lambda obs, _starts: predict(obs), should_stop)
        if stats is None:
            return None
        row = self._summary(stats)
        row["val_score"] = self.score(np.asarray(stats["return"], np.float64))
        return row

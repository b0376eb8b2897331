"""What an evaluation is made of: the tasks and their ids, the constants, the
error, and the records of a run (:class:`EpisodeRun`, :class:`EvaluationResult`)."""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from velogym import _core
from velogym.policies.loading import PolicySource

TASKS = ("cadence", "shift", "ride")
#: What ``evaluate`` writes in its folder (``velogym.output.check_folder``
#: patterns): a folder holding anything else is not replaced.
OUTPUT_FILES = ("results.json", "episodes.csv", "cadence_error.png", "example_ride.png",
                "pareto.png")  # fmt: skip
DEFAULT_SUITE = "standard-v1"
#: Episodes per native batch (and per Ray task with ``--ray``).
DEFAULT_BATCH = 64
CONFIDENCE = 0.95

#: Columns of the example-ride trace, from the step infos.
TRACE_KEYS = ("time_s", "distance_m", "cadence_rpm", "cadence_error_rpm", "gear",
              "force_fraction", "grade", "speed_mps", "rider_power_w")  # fmt: skip

#: The terminal table's columns: (title, episode stat, scale), means over
#: the suite's episodes.
SUMMARY = (
    ("|error| rpm", "mean_abs_cadence_error_rpm", 1.0),
    ("|err| feas.", "mean_abs_cadence_error_feasible_rpm", 1.0),
    ("±5 rpm %", "within_5rpm_fraction", 100.0),
    ("shifts/km", "shifts_per_km", 1.0),
    ("reversals", "reversals", 1.0),
    ("chatter/h", "chatter_per_hour", 1.0),
    ("force var/s", "force_variation_per_s", 1.0),
    ("stall %", "stalled", 100.0),
)


class EvaluationError(ValueError):
    """Bad input to an evaluation (task, suite, scenario, policies, options)."""


#: Task versions (``velogym/<Task>-v<version>``).
VERSIONS = tuple(_core.TASK_VERSIONS)
#: The task version ridden when neither the caller nor a trained policy names one.
DEFAULT_VERSION = 1


def env_id(task: str, version: int = DEFAULT_VERSION) -> str:
    """The Gymnasium id of a task: ``velogym/<Task>-v<version>``."""
    if task not in TASKS:
        raise EvaluationError(f"task = {task!r} is not one of {list(TASKS)}")
    if isinstance(version, bool) or version not in VERSIONS:
        raise EvaluationError(f"task version = {version!r} is not one of {list(VERSIONS)}")
    return f"velogym/{task.capitalize()}-v{version}"


def resolve_version(version: int | None, sources: Sequence[PolicySource]) -> int:
    """The task version to ride: ``version`` if given, else the one the trained policies
    among ``sources`` record (``task_version`` of a ``policy.npz`` or ``velogym.json``),
    else :data:`~velogym.evaluation.basics.DEFAULT_VERSION`. :class:`EvaluationError` when trained policies disagree
    with each other or with ``version``: a policy observes what its version's env gives."""
    recorded = {src.name: int(src.task_version) for src in sources
                if src.task_version is not None}  # fmt: skip
    if version is not None:
        wrong = {name: v for name, v in recorded.items() if v != version}
        if wrong:
            shown = ", ".join(f"{name} on v{v}" for name, v in wrong.items())
            raise EvaluationError(f"--task-version {version}: the policies were trained on "
                                  f"another version ({shown}); give --task-version "
                                  f"{next(iter(wrong.values()))} or leave it out")  # fmt: skip
        return int(version)
    versions = sorted(set(recorded.values()))
    if len(versions) > 1:
        shown = ", ".join(f"{name} on v{v}" for name, v in recorded.items())
        raise EvaluationError(f"the policies were trained on different task versions ({shown}): "
                              "compare policies of one version")  # fmt: skip
    return versions[0] if versions else DEFAULT_VERSION


def make_vec_env(task: str, num_envs: int, env_kwargs: Mapping[str, Any],
                 policy: str | None = None, version: int = DEFAULT_VERSION) -> Any:  # fmt: skip
    """The native vector env of a task version with a policy's env kwargs;
    an env kwarg the env refuses is an :class:`EvaluationError` naming
    ``policy``."""
    import gymnasium as gym

    import velogym  # noqa: F401  (registers the tasks)

    try:
        with warnings.catch_warnings():
            # Asked for by version: Gymnasium's notice that a newer one exists is not news.
            warnings.filterwarnings(
                "ignore", message=".*is out of date", category=DeprecationWarning
            )
            return gym.make_vec(env_id(task, version), num_envs=int(num_envs), **dict(env_kwargs))
    except (TypeError, ValueError) as err:  # an unknown or invalid env kwarg
        whose = "" if policy is None else f"policy {policy!r}: "
        raise EvaluationError(f"{whose}env kwargs {dict(env_kwargs)}: {err}") from None


def stat_keys() -> tuple[str, ...]:
    """``velogym.EPISODE_STAT_KEYS``: the float keys of ``episode_stats()``."""
    import velogym

    return tuple(velogym.EPISODE_STAT_KEYS)


@dataclass
class EpisodeRun:
    """One policy's episodes of the suite."""

    policy: PolicySource
    role: str
    stats: dict[str, np.ndarray]
    cadence_errors: np.ndarray
    trace: dict[str, np.ndarray]
    steps: int
    seconds: float


@dataclass
class EvaluationResult:
    """What ``evaluate`` computed: the configuration, the runs, the numbers."""

    task: str
    config: dict[str, Any]
    scenarios: list[Any]
    episodes: list[tuple[int, int]]  # (scenario index, seed) per sub-env
    runs: list[EpisodeRun]
    results: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    seconds: float = 0.0
    version: int = DEFAULT_VERSION

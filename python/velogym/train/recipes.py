"""Named training recipes: the commands that trained the shipped agents.

``velogym train --recipe agent-ride-v3`` runs ``velogym train`` with every option the
recipe sets (:data:`RECIPES`): the task and its version, the algorithm, the env-steps,
the hyperparameters (``--set``), the env kwargs the policy chooses, the training reward,
the curriculum's switches, the training envs' randomization profiles and the warm start, and with ``--seeds`` how each seed's
checkpoint is chosen (``--select-stress``). An option given on the command line wins
over the recipe's: ``--steps``, ``--reward-until``, ``--profile``, ``--profile-from``, ``--warm-start`` and
``--select-stress`` replace it,
``--set``, ``--env-kwargs`` and ``--reward`` replace it key by key. ``--task``,
``--task-version`` and ``--algo`` may be given only as the recipe has them. Everything
else (``--seeds``, ``--out``, ``--envs``, ``--backend``, ...) is the command line's.

A recipe expands into the options a run records (``velogym.json``, ``checkpoint.json``,
``sweep.json``), so a recipe's run resumes with the same command and ``--resume``, and
its files say what it was trained with option by option. ``AGENTS.md`` of the shipped
agents gives each recipe's command written out, and ``tests/test_train_recipes.py``
checks that the two parse to the same run.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Recipe:
    """The options of ``velogym train`` that trained one shipped agent."""

    #: ``--task``.
    task: str
    #: ``--task-version``.
    task_version: int
    #: ``--algo``.
    algo: str
    #: ``--steps``: total env-steps.
    steps: int
    #: ``--set KEY=VALUE``: hyperparameters.
    overrides: Mapping[str, Any] = field(default_factory=dict)
    #: ``--env-kwargs``: what the policy sees and does (a policy's choices).
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    #: ``--reward``: reward terms of the training env only.
    reward: Mapping[str, Any] = field(default_factory=dict)
    #: ``--reward-until``: the env-step from which the task's own reward is trained on.
    reward_until: int | None = None
    #: ``--profile``: the randomization profile of the training envs; None: the default.
    profile: str | None = None
    #: ``--profile-from``: the curriculum's later profiles, ``(env-step, profile)``; None: none.
    profile_from: tuple[tuple[int, str], ...] | None = None
    #: ``--warm-start``: the baseline the model is fitted to before its first update.
    warm_start: str | None = None
    #: ``--select-stress``: with ``--seeds``, the harsh rides of each checkpoint's stress
    #: validation (``velogym.train.stress_selection``); None: validation alone.
    select_stress: int | None = None


#: Each shipped agent's recipe, by the agent's name (``python/velogym/agents/AGENTS.md``
#: says why each option is there).
RECIPES: dict[str, Recipe] = {
    "agent-ride-v3": Recipe(
        task="ride",
        task_version=3,
        algo="ppo",
        steps=16_000_000,
        overrides={"learning_rate": "lin_1e-3", "gae_lambda": 0.99, "net_arch": [128, 128]},
        env_kwargs={
            "min_shift_interval_s": 1.1,
            "observe_fine_error": True,
            "observe_power_error": True,
            "observe_error_integral": True,
        },
        reward={"force_ceiling_cost": 3.0, "shift_cost": 2.5},
        profile="wide_cadence",
        profile_from=((6_000_000, "harsh_riders"), (10_000_000, "harsh")),
        warm_start="pid-both-v3",
        select_stress=2000,
    ),
    "agent-shift-v3": Recipe(
        task="shift",
        task_version=3,
        algo="ppo",
        steps=24_000_000,
        env_kwargs={"min_shift_interval_s": 1.1},
        reward={"shift_cost": 0.05, "shift_recency_cost": 0, "reversal_cost": 0},
        reward_until=8_000_000,
    ),
}

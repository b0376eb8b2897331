"""A loaded policy: :class:`PolicySource`, the builder of :class:`~velogym.policies.actor.Actor` objects
for vector envs, and the env kwargs a policy may choose."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from velogym.policies.actor import Actor
from velogym.policies.errors import PolicyLoadError
from velogym.policies.model_files import ModelOptions

#: The env kwargs a policy may choose: how it sees (observation options, the error
#: integral and the fine error among them: functions of what it saw; the power error,
#: what a power meter shows), how it
#: acts (the action mode and its scales) and a dwell it holds itself to
#: (``min_shift_interval_s``: a shift asked for inside it becomes no shift, at no cost,
#: as pid-both's own 1.1 s; it only takes actions away). The task fixes all others.
POLICY_ENV_KWARGS = ("action_mode", "force_levels", "max_force_change", "lookahead_m",
                     "normalize", "observe_error_integral", "observe_fine_error",
                     "observe_power_error", "min_shift_interval_s")  # fmt: skip


def split_policy_env_kwargs(
    name: str, env_kwargs: Any, where: str
) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(chosen, set_aside)``: the keys of ``env_kwargs`` a policy may set
    (:data:`POLICY_ENV_KWARGS`, the evaluation contract, see the module
    docs) and the others, which the task fixes; :class:`~velogym.policies.errors.PolicyLoadError`
    naming the policy and ``where`` they come from if it is not a dict."""
    if not isinstance(env_kwargs, Mapping):
        raise PolicyLoadError(f"policy {name!r}: the env kwargs {where} must be a dict, got "
                              f"{type(env_kwargs).__name__}")  # fmt: skip
    chosen = {k: v for k, v in env_kwargs.items() if k in POLICY_ENV_KWARGS}
    set_aside = {str(k): v for k, v in env_kwargs.items() if k not in POLICY_ENV_KWARGS}
    return chosen, set_aside


@dataclass
class PolicySource:
    """A loaded policy: its name, the env kwargs it is evaluated with, and a
    builder of :class:`~velogym.policies.actor.Actor` objects for vector envs.

    ``kind`` is ``"baseline"``, ``"sb3"``, ``"npz"`` or ``"user"``; ``details`` (JSON)
    describes it in ``results.json``.
    """

    name: str
    kind: str
    env_kwargs: dict[str, Any]
    details: dict[str, Any]
    _build: Callable[[Any], tuple[Any, Callable[[np.ndarray], np.ndarray] | None]]
    _check: Callable[[Any], None] | None = field(default=None)
    #: Actions that need no checks (the baselines, computed in Rust for the env's spaces).
    trusted: bool = False
    #: Where the env kwargs come from (for messages).
    env_kwargs_from: str = "it was given"
    #: The env kwargs it came with that the task fixes (not applied).
    set_aside: dict[str, Any] = field(default_factory=dict)
    #: What a ``.zip`` model was loaded with (:class:`~velogym.policies.model_files.ModelOptions`).
    options: ModelOptions | None = None
    #: Lines to print: what was found and used.
    notes: list[str] = field(default_factory=list)
    #: The task version it was trained on, when its files record one (a trained model or
    #: ``policy.npz``); None for the baselines and users' policies, which ride any version.
    task_version: int | None = None

    def __post_init__(self) -> None:
        self.env_kwargs, self.set_aside = split_policy_env_kwargs(
            self.name, self.env_kwargs, self.env_kwargs_from
        )

    def contract_note(self) -> str | None:
        """A line saying which env kwargs were set aside (None if none were)."""
        if not self.set_aside:
            return None
        return (f"policy {self.name}: the env kwargs {self.env_kwargs_from} set "
                f"{', '.join(sorted(self.set_aside))}, which the task fixes: set aside (a policy "
                f"chooses only {', '.join(POLICY_ENV_KWARGS)}; it is scored on the task's own "
                "reward and episode rules)")  # fmt: skip

    def actor(self, vec_env: Any) -> Actor:
        """An :class:`~velogym.policies.actor.Actor` for ``vec_env`` (a velogym vector env); a policy
        that does not fit its spaces raises :class:`~velogym.policies.errors.PolicyLoadError`."""
        if self._check is not None:
            self._check(vec_env)
        predictor, transform = self._build(vec_env)
        return Actor(self.name, predictor, vec_env, transform, trusted=self.trusted)

    def describe(self) -> dict[str, Any]:
        """Name, kind, env kwargs and details (JSON-ready)."""
        set_aside = {"env_kwargs_set_aside": self.set_aside} if self.set_aside else {}
        return {"name": self.name, "kind": self.kind, "env_kwargs": self.env_kwargs,
                **set_aside, **self.details}  # fmt: skip

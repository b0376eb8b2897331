"""Baseline policies: the thesis's fuzzy controllers, a PID (alone and with a
threshold shifter) and a constant.

Every policy acts from the observation only (raw or normalized, as the env
is configured) and runs in Rust (``velogym_core::policy``); batches of
observations from a vector env are computed in parallel with the GIL
released. ``predict`` follows Stable-Baselines3's signature and returns
``(actions, None)`` shaped for the env's action space.

| class | tasks | force change | shift |
| --- | --- | --- | --- |
| :class:`FuzzyForcePolicy` | Cadence, Ride | thesis 3.2 fuzzy force controller | none |
| :class:`FuzzyShiftPolicy` | Shift, Ride | none (holds the force) | thesis 3.3 fuzzy shifter |
| :class:`FuzzyBothPolicy` | Ride | fuzzy force controller | fuzzy shifter |
| :class:`PidPolicy` | Cadence, Ride | PID on the cadence error | none |
| :class:`PidBothPolicy` | Ride | PID on the cadence error (own gains) | thresholds with hysteresis, persistence and a minimum interval |
| :class:`PidBothV3Policy` | Ride | as :class:`PidBothPolicy`, tuned on Ride-v3 | as :class:`PidBothPolicy`, tuned on Ride-v3 |
| :class:`ThresholdShiftPolicy` | Shift, Ride | none (holds the force) | :class:`PidBothPolicy`'s shifter |
| :class:`ConstantPolicy` | all | fixed (default 0: hold) | fixed (default 0) |

The cadence error is ``target - cadence`` (rpm) with the target cadence
read from the observation; the fuzzy force controller also reads the
filtered cadence rate (rpm/s). A policy keeps per-env state (the shifter's
time since its last shift, the threshold shifter's persistence timer, the
PID's integral); ``predict(...,
episode_start=...)`` or :meth:`BaselinePolicy.reset` clears it, and it is
cleared automatically when the observed target cadence changes.

>>> import gymnasium as gym, velogym
>>> from velogym.baselines import FuzzyBothPolicy
>>> env = gym.make("velogym/Ride-v1")
>>> policy = FuzzyBothPolicy(env)
>>> obs, info = env.reset(seed=0)
>>> action, _ = policy.predict(obs)
>>> obs, reward, terminated, truncated, info = env.step(action)
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from velogym import _core
from velogym._jsonsafe import dumps

__all__ = [
    "PID_BOTH_RIDE_V3",
    "POLICIES",
    "BaselinePolicy",
    "ConstantPolicy",
    "FuzzyBothPolicy",
    "FuzzyForcePolicy",
    "FuzzyShiftPolicy",
    "PidBothPolicy",
    "PidBothV3Policy",
    "PidPolicy",
    "PolicyError",
    "ThresholdShiftPolicy",
    "make_policy",
]

#: The core's error for an inapplicable task or a bad parameter of a baseline
#: (a ``ValueError``).
PolicyError = _core.PolicyError

#: Names of the flat action's components, per task (the core's order).
_COMPONENTS = {"cadence": ("force_change",), "shift": ("shift",), "ride": ("force_change", "shift")}


def _config_json_of(env: Any) -> str:
    """The core EnvConfig JSON of a velogym env, vector env or SB3 VecEnv
    (through wrappers)."""
    candidates = [env, getattr(env, "unwrapped", None)]
    for obj in candidates:
        if obj is None:
            continue
        text = getattr(obj, "config_json", None)
        if isinstance(text, str):
            return text
    # Gymnasium SyncVectorEnv / AsyncVectorEnv and SB3 VecEnvs of single envs.
    get_attr = getattr(env, "get_attr", None)
    if callable(get_attr):
        try:
            values = get_attr("config_json")
        except (AttributeError, NotImplementedError):
            values = None
        if values is not None and len(values) > 0 and isinstance(values[0], str):
            return values[0]
    raise ValueError(
        f"cannot read the velogym EnvConfig of {type(env).__name__}: expected a velogym env "
        "(with env.unwrapped.config_json) or a vector env of them; or pass env_config=..."
    )


def _num_envs_of(env: Any) -> int | None:
    """``num_envs`` of a vector env, None for a single env."""
    n = getattr(env, "num_envs", None)
    if n is None:
        n = getattr(getattr(env, "unwrapped", None), "num_envs", None)
    return None if n is None else int(n)


class BaselinePolicy:
    """A baseline policy built from a velogym env (single or vector).

    ``env`` is a ``gymnasium.Env`` of a velogym task (through any wrappers),
    a velogym vector env (``gymnasium.make_vec``), a gymnasium
    ``SyncVectorEnv``/``AsyncVectorEnv`` of velogym envs, or a velogym SB3
    ``VecEnv``. Without an env, pass ``env_config`` (the core EnvConfig as a
    dict or JSON text, e.g. ``{"task": "ride", "action_mode": "box"}``) and
    ``num_envs`` (None = a single env). Parameters are those of the
    subclasses; None keeps the core's default. An inapplicable task (e.g. the
    shifter on Cadence-v1) or a bad parameter (out of range, NaN, infinite,
    complex or not a number) raises :class:`PolicyError` (a ValueError)
    naming it; numpy scalars count as the numbers they hold.
    """

    kind: ClassVar[str] = ""
    #: The kind :func:`make_policy` knows it by, where it is not the core's ``kind`` (None).
    name_kind: ClassVar[str | None] = None

    def __init__(
        self,
        env: Any = None,
        *,
        env_config: Mapping[str, Any] | str | None = None,
        num_envs: int | None = None,
        **params: Any,
    ):
        if env is None and env_config is None:
            raise ValueError("pass an env or env_config")
        if env_config is None:
            config_json = _config_json_of(env)
            if num_envs is None:
                num_envs = _num_envs_of(env)
        elif isinstance(env_config, str):
            config_json = env_config
        else:
            if not isinstance(env_config, Mapping):
                raise PolicyError(
                    f"env_config must be a dict or JSON text, got {type(env_config).__name__}"
                )
            config_json = dumps(env_config, "env_config", PolicyError)
        if num_envs is not None and (
            isinstance(num_envs, (bool, np.bool_)) or not isinstance(num_envs, (int, np.integer))
        ):
            raise PolicyError(f"num_envs = {num_envs!r} must be an integer")
        policy_config = {"kind": self.kind, **{k: v for k, v in params.items() if v is not None}}
        self._core = _core.Policy(
            dumps(policy_config, "", PolicyError),
            config_json,
            1 if num_envs is None else int(num_envs),
        )
        self.task: str = self._core.task
        self.action_mode: str = self._core.action_mode
        self._components = _COMPONENTS[self.task]

    # -- properties ---------------------------------------------------------
    @property
    def num_envs(self) -> int:
        """Number of envs the policy keeps state for."""
        return self._core.num_envs

    @property
    def config(self) -> dict[str, Any]:
        """The policy's full configuration (kind and parameters, defaults filled in)."""
        return json.loads(self._core.config_json)

    # -- acting -------------------------------------------------------------
    def reset(self, index: int | None = None) -> None:
        """Clear the state of env ``index`` (None: of every env); call at episode starts."""
        self._core.reset(None if index is None else int(index))

    def predict(
        self,
        observation: Any,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[Any, None]:
        """``(actions, None)`` for one observation (shape ``(dim,)``) or a batch
        ``(num_envs, dim)``, in Stable-Baselines3's style.

        ``episode_start`` (bool or bool array of length ``num_envs``) clears the
        state of the envs whose observation starts an episode. ``state`` and
        ``deterministic`` are accepted for SB3 compatibility (the baselines
        are deterministic and keep their state internally).

        Actions are shaped for the env's (single) action space: a float32
        array for Box, an int for Discrete (an int64 array of ``num_envs`` for
        a batch), an int64 array for MultiDiscrete, and for native Ride a dict
        ``{"force_change": float32 array (1,) or (N, 1), "shift": int or
        int64 array (N,)}``.
        """
        obs = np.asarray(observation, dtype=np.float32)
        if episode_start is not None:
            starts = np.atleast_1d(np.asarray(episode_start, dtype=bool))
            if starts.size == 1 and self.num_envs == 1:
                if bool(starts[0]):
                    self._core.reset(None)
            else:
                if starts.shape != (self.num_envs,):
                    raise ValueError(
                        f"episode_start has shape {starts.shape}; expected ({self.num_envs},)"
                    )
                for i in np.flatnonzero(starts):
                    self._core.reset(int(i))
        if obs.ndim == 1:
            return self._format_one(self._core.predict(obs)), None
        if obs.ndim == 2:
            return self._format_batch(self._core.predict(np.ascontiguousarray(obs))), None
        raise ValueError(f"observation has shape {obs.shape}; expected (dim,) or (num_envs, dim)")

    def __call__(self, observation: Any) -> Any:
        """The action(s) alone: ``predict(observation)[0]``."""
        return self.predict(observation)[0]

    # -- formatting ---------------------------------------------------------
    def _format_one(self, flat: np.ndarray) -> Any:
        mode, task = self.action_mode, self.task
        if mode == "box" or (mode == "native" and task == "cadence"):
            return flat.astype(np.float32)
        if mode == "multi_discrete":
            return flat.astype(np.int64)
        if task == "shift":  # native Discrete(5)
            return int(flat[0])
        return {"force_change": flat[:1].astype(np.float32), "shift": int(flat[1])}

    def _format_batch(self, flat: np.ndarray) -> Any:
        mode, task = self.action_mode, self.task
        if mode == "box" or (mode == "native" and task == "cadence"):
            return flat.astype(np.float32)
        if mode == "multi_discrete":
            return flat.astype(np.int64)
        if task == "shift":
            return flat[:, 0].astype(np.int64)
        return {
            "force_change": flat[:, :1].astype(np.float32),
            "shift": flat[:, 1].astype(np.int64),
        }

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(task={self.task!r}, action_mode={self.action_mode!r}, "
            f"num_envs={self.num_envs}, config={self.config})"
        )


class FuzzyForcePolicy(BaselinePolicy):
    """The thesis's fuzzy force controller (section 3.2, ``forcecontrol.fis``):
    cadence error (rpm) and filtered cadence rate (rpm/s) → change of the
    force fraction (fraction of the rider's weight). Cadence-v1 and Ride-v1
    (no shifting). No parameters; keeps no state between steps."""

    kind = "fuzzy_force"

    def __init__(self, env: Any = None, **kwargs: Any):
        super().__init__(env, **kwargs)


class FuzzyShiftPolicy(BaselinePolicy):
    """The thesis's fuzzy gear shifter (section 3.3, ``gearshift.fis``):
    cadence error (rpm) → shift of -2..+2 gears, at most once per
    ``min_shift_interval_s`` (s, default 1; 0 = the thesis's shifter at every
    step). Shift-v1 and Ride-v1 (in Ride the force is held)."""

    kind = "fuzzy_shift"

    def __init__(
        self, env: Any = None, *, min_shift_interval_s: float | None = None, **kwargs: Any
    ):
        super().__init__(env, min_shift_interval_s=min_shift_interval_s, **kwargs)


class FuzzyBothPolicy(BaselinePolicy):
    """The fuzzy force controller and the fuzzy shifter together (Ride-v1),
    the thesis's future work (5.3). ``min_shift_interval_s`` as
    :class:`FuzzyShiftPolicy`."""

    kind = "fuzzy_both"

    def __init__(
        self, env: Any = None, *, min_shift_interval_s: float | None = None, **kwargs: Any
    ):
        super().__init__(env, min_shift_interval_s=min_shift_interval_s, **kwargs)


class PidPolicy(BaselinePolicy):
    """A PID controller of the cadence on the force fraction (Cadence-v1,
    Ride-v1): ``u = kp e + ki ∫e dt + kd de/dt`` with ``e = target - cadence``
    (rpm) and ``de/dt = -cadence rate``, ``u`` the commanded force fraction.
    Gains: ``kp`` per rpm (default 0.03), ``ki`` per rpm·s (default 0.04),
    ``kd`` per rpm/s (default 0.003). Bumpless start (the first command is
    the observed force) and back-calculation anti-windup at the force limits."""

    kind = "pid"

    def __init__(
        self,
        env: Any = None,
        *,
        kp: float | None = None,
        ki: float | None = None,
        kd: float | None = None,
        **kwargs: Any,
    ):
        super().__init__(env, kp=kp, ki=ki, kd=kd, **kwargs)


class PidBothPolicy(BaselinePolicy):
    """The PID on the force fraction plus a shifter as production shifters are
    built (Ride-v1 and -v2; the core's ``velogym_core::policy::pid_both``). With the
    cadence error ``e = target - cadence`` (rpm): one gear easier when ``e``
    has stayed above ``down_threshold_rpm`` (rpm, in [0, 100]) for
    ``persistence_s`` (s, in [0, 60]; the first step beyond counts as 0 s),
    one gear harder when ``-e`` has stayed above ``up_threshold_rpm`` (rpm,
    in [0, 100]) as long; never inside the band between them (hysteresis),
    and at least ``min_interval_s`` (s, in [0, 600]) after the previous
    shift; saturated to the cassette as the env does. ``kp`` (per rpm),
    ``ki`` (per rpm·s) and ``kd`` (per rpm/s) as :class:`PidPolicy`, each in
    [0, 100]. The defaults were tuned on training episodes, never on the
    suite (``tools/tune_pid_both.py``, ``docs/baselines/pid-both-tuning.json``);
    :attr:`BaselinePolicy.config` shows them."""

    kind = "pid_both"

    def __init__(
        self,
        env: Any = None,
        *,
        kp: float | None = None,
        ki: float | None = None,
        kd: float | None = None,
        down_threshold_rpm: float | None = None,
        up_threshold_rpm: float | None = None,
        persistence_s: float | None = None,
        min_interval_s: float | None = None,
        **kwargs: Any,
    ):
        super().__init__(
            env,
            kp=kp,
            ki=ki,
            kd=kd,
            down_threshold_rpm=down_threshold_rpm,
            up_threshold_rpm=up_threshold_rpm,
            persistence_s=persistence_s,
            min_interval_s=min_interval_s,
            **kwargs,
        )


#: :class:`PidBothV3Policy`'s parameters: ``pid_both`` tuned on Ride-v3 (the core's
#: ``velogym_core::policy::PID_BOTH_RIDE_V3``).
PID_BOTH_RIDE_V3: dict[str, float] = json.loads(_core.PID_BOTH_RIDE_V3)


class PidBothV3Policy(PidBothPolicy):
    """:class:`PidBothPolicy` with the parameters tuned on random Ride-v3 training
    episodes for v3's return, as :class:`PidBothPolicy`'s defaults were on Ride-v2's
    (:data:`PID_BOTH_RIDE_V3`; ``tools/tune_pid_both.py --env-id velogym/Ride-v3``,
    ``docs/baselines/pid-both-v3-tuning.json``): the ``pid-both-v3`` baseline, the
    strongest classical controller of Ride-v3. It rides any Ride version; a parameter
    given here replaces the tuned one."""

    name_kind = "pid_both_v3"

    def __init__(self, env: Any = None, **kwargs: Any):
        given = {k: v for k, v in kwargs.items() if v is not None}
        super().__init__(env, **{**PID_BOTH_RIDE_V3, **given})


class ThresholdShiftPolicy(BaselinePolicy):
    """:class:`PidBothPolicy`'s threshold shifter alone, the force held: a
    classical shifter for the Shift task beside the thesis's fuzzy one
    (Shift and Ride; the core's ``velogym_core::policy::ThresholdShiftParams``).
    ``down_threshold_rpm``, ``up_threshold_rpm``, ``persistence_s`` and
    ``min_interval_s`` as :class:`PidBothPolicy`'s, with its defaults."""

    kind = "threshold_shift"

    def __init__(
        self,
        env: Any = None,
        *,
        down_threshold_rpm: float | None = None,
        up_threshold_rpm: float | None = None,
        persistence_s: float | None = None,
        min_interval_s: float | None = None,
        **kwargs: Any,
    ):
        super().__init__(
            env,
            down_threshold_rpm=down_threshold_rpm,
            up_threshold_rpm=up_threshold_rpm,
            persistence_s=persistence_s,
            min_interval_s=min_interval_s,
            **kwargs,
        )


class ConstantPolicy(BaselinePolicy):
    """The same action every step: ``force_change`` (fraction of the rider's
    weight per step, in [-1, 1], default 0 = hold the force; must be 0 in
    Shift-v1) and ``shift`` (gears, -2..2, default 0; must be 0 in
    Cadence-v1). The floor every baseline should beat."""

    kind = "constant"

    def __init__(
        self,
        env: Any = None,
        *,
        force_change: float | None = None,
        shift: int | None = None,
        **kwargs: Any,
    ):
        super().__init__(env, force_change=force_change, shift=shift, **kwargs)


#: Policy classes by kind (a class's ``name_kind`` where it differs from the core's
#: ``kind``: ``pid_both_v3`` is the core's ``pid_both`` with other parameters).
POLICIES: dict[str, type[BaselinePolicy]] = {
    cls.name_kind or cls.kind: cls
    for cls in (
        FuzzyForcePolicy,
        FuzzyShiftPolicy,
        FuzzyBothPolicy,
        PidPolicy,
        PidBothPolicy,
        PidBothV3Policy,
        ThresholdShiftPolicy,
        ConstantPolicy,
    )
}


def make_policy(kind: str, env: Any = None, **kwargs: Any) -> BaselinePolicy:
    """A baseline policy by kind (``fuzzy_force``, ``fuzzy_shift``,
    ``fuzzy_both``, ``pid``, ``pid_both``, ``pid_both_v3``, ``threshold_shift``,
    ``constant``)."""
    try:
        cls = POLICIES[kind]
    except KeyError:
        raise ValueError(f"kind = {kind!r} is not one of {sorted(POLICIES)}") from None
    return cls(env, **kwargs)

"""Policies for ``velogym evaluate`` and ``velogym stress``: baselines, saved
Stable-Baselines3 models and users' own policies, from one command-line word.

| ``--policy`` | what it loads | env kwargs it is evaluated with |
| --- | --- | --- |
| ``fuzzy-force``, ``fuzzy-shift``, ``fuzzy-both``, ``pid``, ``pid-both``, ``constant`` | :mod:`~velogym.policies.baselines` (batched, in Rust) | ``max_force_change=1.0`` (the thesis's scale) |
| ``path/model.zip`` | a Stable-Baselines3 or sb3-contrib model (:data:`ALGORITHMS`: PPO, A2C, SAC, TD3, DDPG, DQN; ARS, CrossQ, MaskablePPO, QRDQN, RecurrentPPO, TQC, TRPO), loaded with its own class; the ``VecNormalize`` statistics it was trained with, found as :mod:`~velogym.policies.model_files` says (``velogym train``'s folder, RL Zoo's ``<env>/vecnormalize.pkl``, ``vecnormalize.pkl`` beside it) or named by ``--vecnormalize`` | ``velogym.json`` beside it or RL Zoo's ``config.yml`` / ``args.yml``, with ``--env-kwargs`` over them; ``action_mode`` from the model's action space if they do not set it |
| ``path/policy.npz`` | an exported MLP (:mod:`~velogym.policies.mlp`, numpy only: no PyTorch), e.g. ``policy.npz`` of ``velogym train`` | the env kwargs in its header |
| ``module:attr``, ``path/to/file.py:attr`` | an object with SB3-style ``predict``, a zero-argument factory or class returning one, or a factory taking the vector env | the attribute's ``env_kwargs`` dict if it has one, else the task's defaults |

``velogym.json`` beside a model (every key optional)::

    {"task": "ride", "algorithm": "PPO",
     "env_kwargs": {"action_mode": "box", "lookahead_m": [50, 100]}}

A ``.zip`` model and its ``vecnormalize.pkl`` are pickles: loading them
runs whatever code they hold, so load only models you trust (an ``.npz``
policy is read without pickle and never runs code).

A file without ``env_kwargs`` is read as the env kwargs themselves (its
``task``, ``algorithm`` and ``env_id`` keys aside). Without the file, the
action mode comes from the model's action space (Box → ``"box"``,
MultiDiscrete → ``"multi_discrete"``, Discrete → ``"native"``); the
model's observation and action spaces must equal the env's (shape and
bounds: a model trained with ``normalize=True`` needs it in the file).

A user's ``predict(obs, state=None, episode_start=None, deterministic=True)``
may return ``(actions, state)`` (SB3's style) or the actions alone. It is
first called with the whole batch of observations (shape ``(num_envs,
dim)``); if that raises or gives the wrong shape, it is called once per
sub-env with one observation (shape ``(dim,)``) from then on (the probe
with sub-env 0's first observation is its call of that step: each
observation is seen once).

The evaluation contract: a benchmark scores every policy on the task's own
reward, episode rules, rider, bike and physics. A policy chooses only how it
sees and acts, the env kwargs of :data:`~velogym.policies.source.POLICY_ENV_KWARGS`
(``action_mode``, ``force_levels``, ``max_force_change``, ``lookahead_m``,
``normalize``, ``observe_error_integral``, ``observe_fine_error``, ``observe_power_error``,
and the dwell ``min_shift_interval_s``, which only takes shifts away). What the env kwargs of any kind of policy (an ``.npz``
header, ``velogym.json``, a user's ``env_kwargs``) set besides
(``reward``, ``episode``, ``max_episode_steps``, ``randomization``, ...)
is set aside when the policy is loaded (:func:`~velogym.policies.source.split_policy_env_kwargs`,
in :class:`~velogym.policies.source.PolicySource`): never applied, said in a note and recorded as
``env_kwargs_set_aside``. What each policy chose is its ``env_kwargs`` in
``results.json`` and ``report.json``.

Every problem is a :class:`~velogym.policies.errors.PolicyError` (a ``ValueError``) naming the policy:

| error | when |
| --- | --- |
| :class:`~velogym.policies.errors.PolicyLoadError` | unknown name (the message lists the known ones), env kwargs that are not a dict, missing or corrupt model, a model for another task or other spaces (both observation shapes / both action spaces named), a module or attribute that does not import |
| :class:`~velogym.policies.errors.PolicyStepError` | a policy that raises (any exception, ``SystemExit`` included), returns a wrong shape, a NaN or an action the env refuses (the message names the step) |
"""

from __future__ import annotations

import importlib
import importlib.util
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from velogym.policies.actor import Actor
from velogym.policies.errors import (
    PolicyError,
    PolicyLoadError,
    PolicyStepError,
    _space_text,
)
from velogym.policies.model_files import ModelOptions
from velogym.policies.source import POLICY_ENV_KWARGS, PolicySource, split_policy_env_kwargs
from velogym.policies.user import _user_policy

__all__ = [
    "ALGORITHMS",
    "BASELINES",
    "LATER_REFERENCES",
    "POLICY_ENV_KWARGS",
    "REFERENCES",
    "Actor",
    "PolicyError",
    "PolicyLoadError",
    "PolicySource",
    "PolicyStepError",
    "load_policy",
    "reference",
    "split_policy_env_kwargs",
]

#: Baselines by command-line name → ``velogym.baselines`` kind.
BASELINES = {
    "fuzzy-force": "fuzzy_force",
    "fuzzy-shift": "fuzzy_shift",
    "fuzzy-both": "fuzzy_both",
    "pid": "pid",
    "pid-both": "pid_both",
    "pid-both-v3": "pid_both_v3",
    "threshold-shift": "threshold_shift",
    "constant": "constant",
}

#: Env kwargs the thesis's baselines are evaluated with (their own force scale).
BASELINE_ENV_KWARGS: dict[str, Any] = {"max_force_change": 1.0}

#: The baseline of each v1 task that scores 100 on the normalized score (0 = ``constant``):
#: the thesis's fuzzy controllers. :func:`reference` gives it for any task version.
REFERENCES = {"cadence": "fuzzy-force", "shift": "fuzzy-shift", "ride": "fuzzy-both"}
#: From which task version a task's reference is another baseline: on Shift-v2 and later the
#: costs price fuzzy-shift's chatter, so that it earns barely more than never shifting on v2
#: and less on v3, and a score scaled by it is meaningless; ``threshold-shift`` is the
#: classical shifter whose return is far above ``constant``'s.
LATER_REFERENCES: dict[str, tuple[int, str]] = {"shift": (2, "threshold-shift")}


def reference(task: str, version: int = 1) -> str:
    """The baseline that scores 100 on ``velogym/<Task>-v<version>``'s normalized score."""
    since, name = LATER_REFERENCES.get(task, (None, REFERENCES[task]))
    return name if since is not None and version >= since else REFERENCES[task]


#: The algorithms a ``.zip`` model is loaded with (by its own class), and their module.
ALGORITHMS = {
    **dict.fromkeys(("PPO", "A2C", "SAC", "TD3", "DDPG", "DQN"), "stable_baselines3"),
    **dict.fromkeys(("ARS", "CrossQ", "MaskablePPO", "QRDQN", "RecurrentPPO", "TQC", "TRPO"),
                    "sb3_contrib"),
}  # fmt: skip
_LIBRARIES = {"stable_baselines3": "stable-baselines3", "sb3_contrib": "sb3-contrib"}
#: RL Zoo's names (``rl_zoo3.utils.ALGOS``) that are not a class's name in lower case.
_ZOO_ALGORITHMS = {"ppo_lstm": "RecurrentPPO"}
#: Algorithms tried for a model whose files do not name one, by policy class (a TRPO
#: model, whose policy is PPO's, loads as PPO: the same policy, the same actions).
_ALGORITHMS_BY_POLICY = {
    "ActorCriticPolicy": ("PPO", "A2C"),
    "MultiInputActorCriticPolicy": ("PPO", "A2C"),
    "ActorCriticCnnPolicy": ("PPO", "A2C"),
    "SACPolicy": ("SAC",),
    "TD3Policy": ("TD3", "DDPG"),
    "DQNPolicy": ("DQN",),
    "ARSPolicy": ("ARS",),
    "ARSLinearPolicy": ("ARS",),
    "CrossQPolicy": ("CrossQ",),
    "MaskableActorCriticPolicy": ("MaskablePPO",),
    "MaskableMultiInputActorCriticPolicy": ("MaskablePPO",),
    "QRDQNPolicy": ("QRDQN",),
    "RecurrentActorCriticPolicy": ("RecurrentPPO",),
    "RecurrentMultiInputActorCriticPolicy": ("RecurrentPPO",),
    "TQCPolicy": ("TQC",),
}


def _agent_names() -> list[str]:
    from velogym import agents

    return list(agents.AGENTS)


def known_policies_text() -> str:
    return (
        f"one of {', '.join(BASELINES)}, a shipped agent ({', '.join(_agent_names())}), "
        "a Stable-Baselines3 model path ending in .zip, "
        "an exported policy ending in .npz, or module:attr / path/to/file.py:attr"
    )


# ---------------------------------------------------------------------------
# the policy source: what to build for a vector env, and its env kwargs


def load_policy(spec: str, task: str, options: ModelOptions | None = None) -> PolicySource:
    """The policy named ``spec`` on the command line (see the module docs) for
    ``task`` (``"cadence"``, ``"shift"`` or ``"ride"``); ``options``, what a
    user names for a ``.zip`` model (``--vecnormalize``, ``--env-kwargs``)."""
    spec = spec.strip()
    if not spec:
        raise PolicyLoadError(f"empty policy name: expected {known_policies_text()}")
    if options is not None and options != ModelOptions() and not spec.endswith(".zip"):
        raise PolicyLoadError(f"--vecnormalize and --env-kwargs apply to a Stable-Baselines3 "
                              f"model (path/model.zip), not to policy {spec!r}")  # fmt: skip
    name = spec.lower().replace("_", "-")
    if name in BASELINES:
        return _baseline(name, task)
    from velogym import agents

    if name in agents.AGENTS:
        return _npz_policy(str(agents.path(name)), task, name=name)
    if spec.endswith(".zip"):
        return _sb3_model(spec, task, options)
    if spec.endswith(".npz"):
        return _npz_policy(spec, task)
    if ":" in spec:
        return _user_policy(spec)
    raise PolicyLoadError(f"unknown policy {spec!r}: expected {known_policies_text()}")


def _baseline(name: str, task: str) -> PolicySource:
    from velogym.policies import baselines

    kind = BASELINES[name]
    # Refuse a baseline that does not apply to the task before any env is built.
    baselines.make_policy(kind, env_config={"task": task, **BASELINE_ENV_KWARGS})

    def build(vec_env: Any):
        return baselines.make_policy(kind, vec_env), None

    return PolicySource(name, "baseline", dict(BASELINE_ENV_KWARGS), {"baseline": kind}, build,
                        trusted=True)  # fmt: skip


# ---------------------------------------------------------------------------
# Stable-Baselines3 models


def _env_name(vec_env: Any, task: str) -> str:
    """The id of ``vec_env`` for messages (``velogym/Ride-v2``)."""
    spec = getattr(vec_env, "spec", None)
    return getattr(spec, "id", None) or f"velogym/{task.capitalize()}"


def _same_space(a: Any, b: Any) -> bool:
    if type(a) is not type(b):
        return False
    if isinstance(a, spaces.Box):
        return (a.shape == b.shape and np.array_equal(a.low, b.low)
                and np.array_equal(a.high, b.high))  # fmt: skip
    if isinstance(a, spaces.Discrete):
        return int(a.n) == int(b.n) and int(a.start) == int(b.start)
    if isinstance(a, spaces.MultiDiscrete):
        return np.array_equal(a.nvec, b.nvec)
    return a == b


def _model_spaces(spec: str, path: Path) -> dict[str, Any]:
    """The saved data of a ``.zip`` model (its spaces, policy class), read without building it."""
    try:
        from stable_baselines3.common.save_util import load_from_zip_file
    except ImportError as err:
        raise PolicyLoadError(
            f"model {spec} needs Stable-Baselines3 (pip install 'velogym[sb3]'): {err}"
        ) from None
    try:
        data, _, _ = load_from_zip_file(path, device="cpu")
    except Exception as err:
        raise PolicyLoadError(
            f"model file {spec} is not a readable Stable-Baselines3 model: "
            f"{type(err).__name__}: {err}"
        ) from None
    if not data or "observation_space" not in data or "action_space" not in data:
        raise PolicyLoadError(
            f"model file {spec} is not a readable Stable-Baselines3 model "
            "(no observation or action space in it)"
        )
    return data


def _action_mode(spec: str, act_space: Any) -> str:
    """The action mode of a model's action space (no ``action_mode`` in its files)."""
    if isinstance(act_space, spaces.Box):
        return "box"
    if isinstance(act_space, spaces.MultiDiscrete):
        return "multi_discrete"
    if isinstance(act_space, spaces.Discrete):
        return "native"
    raise PolicyLoadError(f"model {spec} has action space {act_space}, which no velogym task has")


def _load_vecnormalize(path: Path) -> Any:
    import pickle

    try:
        with path.open("rb") as f:
            vecnorm = pickle.load(f)
    except Exception as err:
        raise PolicyLoadError(
            f"{path} is not a readable VecNormalize file: {type(err).__name__}: {err}"
        ) from None
    if not callable(getattr(vecnorm, "normalize_obs", None)):
        raise PolicyLoadError(f"{path} does not hold a VecNormalize object")
    vecnorm.training = False
    return vecnorm


def _supported_text() -> str:
    by_library: dict[str, list[str]] = {}
    for name, module in ALGORITHMS.items():
        by_library.setdefault(module, []).append(name)
    return "; ".join(f"{', '.join(names)} ({_LIBRARIES[m]})" for m, names in by_library.items())


def _algorithm_names(spec: str, named: str | None, where: str, class_name: str) -> tuple[str, ...]:
    """The algorithms to load a model with: the one its files name, else by its policy class."""
    if named is None:
        return _ALGORITHMS_BY_POLICY.get(class_name, tuple(ALGORITHMS))
    key = named.lower()
    by_lower = {**{n.lower(): n for n in ALGORITHMS}, **_ZOO_ALGORITHMS}
    if key not in by_lower:
        raise PolicyLoadError(f"model {spec}: algorithm {named!r} ({where}) is not supported; "
                              f"supported: {_supported_text()}")  # fmt: skip
    return (by_lower[key],)


def _load_model(spec: str, path: Path, algorithms: tuple[str, ...]) -> tuple[Any, str]:
    """The model loaded with its own class (the first of ``algorithms`` that loads it)."""
    errors = []
    for algo in algorithms:
        module_name = ALGORITHMS[algo]
        try:
            module = importlib.import_module(module_name)
        except ImportError as err:
            errors.append(f"{algo}: needs {_LIBRARIES[module_name]} (pip install "
                          f"{_LIBRARIES[module_name]}): {err}")  # fmt: skip
            continue
        try:
            return getattr(module, algo).load(path, device="cpu"), algo
        except Exception as err:
            errors.append(f"{algo}: {type(err).__name__}: {err}")
    raise PolicyLoadError(f"cannot load model {spec}: " + "; ".join(errors)
                          + f" (supported: {_supported_text()})")  # fmt: skip


def _sb3_model(spec: str, task: str, options: ModelOptions | None = None) -> PolicySource:
    from velogym.policies.model_files import ModelFilesError, find

    path = Path(spec)
    if not path.is_file():
        raise PolicyLoadError(f"model file {spec} does not exist")
    try:
        files = find(path, task, options)
    except ModelFilesError as err:
        raise PolicyLoadError(str(err)) from None
    env_kwargs = files.env_kwargs
    if not isinstance(env_kwargs, Mapping):  # refused before the model's pickles are read
        split_policy_env_kwargs(spec, env_kwargs, files.env_kwargs_from)
    env_kwargs = dict(env_kwargs)
    data = _model_spaces(spec, path)
    obs_space, act_space = data["observation_space"], data["action_space"]
    inferred: list[str] = []
    if "action_mode" not in env_kwargs:
        env_kwargs["action_mode"] = _action_mode(spec, act_space)
        inferred.append("action_mode")
    vecnorm = None if files.vecnormalize is None else _load_vecnormalize(files.vecnormalize)
    class_name = getattr(data.get("policy_class"), "__name__", "")
    names = _algorithm_names(spec, files.algorithm, files.algorithm_from, class_name)
    model, used = _load_model(spec, path, names)
    meta_path = files.meta_path or path.parent / "velogym.json"

    def check(vec_env: Any) -> None:
        env_obs, env_act = vec_env.single_observation_space, vec_env.single_action_space
        where = f"{_env_name(vec_env, task)} with env kwargs {source.env_kwargs}"
        hint = (
            f" (check the env kwargs {files.env_kwargs_from})"
            if files.layout != "sb3"
            else f" (put the env kwargs it was trained with into {meta_path} or --env-kwargs)"
        )
        if getattr(obs_space, "shape", None) != env_obs.shape:
            raise PolicyLoadError(
                f"model {spec} expects observations of shape {getattr(obs_space, 'shape', None)}, "
                f"but {where} gives observations of shape {env_obs.shape}{hint}"
            )
        if not _same_space(obs_space, env_obs):
            if "normalize" not in source.env_kwargs:
                hint += "; was it trained with normalize=True?"
            raise PolicyLoadError(
                f"model {spec} was trained on observations in [{obs_space.low}, {obs_space.high}], "
                f"but {where} gives observations in [{env_obs.low}, {env_obs.high}]{hint}"
            )
        if not _same_space(act_space, env_act):
            raise PolicyLoadError(
                f"model {spec} has action space {_space_text(act_space)}, but {where} has "
                f"action space {_space_text(env_act)} (is it a model for another task?){hint}"
            )
        if vecnorm is not None:
            rms = getattr(vecnorm, "obs_rms", None)
            shape = getattr(getattr(rms, "mean", None), "shape", None)
            if getattr(vecnorm, "norm_obs", True) and shape != env_obs.shape:
                raise PolicyLoadError(
                    f"{files.vecnormalize} normalizes observations of shape {shape}, but {where} "
                    f"gives observations of shape {env_obs.shape}"
                )

    def build(vec_env: Any):
        transform = None if vecnorm is None else vecnorm.normalize_obs
        return model, transform

    details = {
        "model": str(spec),
        "algorithm": used,
        **files.details,
        "inferred_env_kwargs": inferred,
    }
    # ``check`` names the env kwargs the source keeps (the contract's).
    source = PolicySource(spec, "sb3", env_kwargs, details, build, check,
                          env_kwargs_from=files.env_kwargs_from,
                          options=options, task_version=files.task_version)  # fmt: skip
    source.notes.append(files.note(spec, source.env_kwargs))
    return source


# ---------------------------------------------------------------------------
# exported MLP policies (.npz, numpy only: velogym.mlp_policy)


def _npz_policy(spec: str, task: str, name: str | None = None) -> PolicySource:
    """An exported ``.npz`` policy; ``name`` for a shipped agent (its file
    then named relative to the package, so results do not depend on where
    velogym is installed)."""
    from gymnasium import spaces as gym_spaces

    from velogym.policies.mlp import MlpPolicy, MlpPolicyError

    try:
        policy = MlpPolicy.load(spec)
    except MlpPolicyError as err:
        raise PolicyLoadError(f"policy {spec}: {err}") from None
    if policy.task is not None and policy.task != task:
        raise PolicyLoadError(f"policy {spec} was trained on task {policy.task!r}, not on {task!r}")
    env_kwargs = dict(policy.env_kwargs)
    header = policy.header

    def check(vec_env: Any) -> None:
        env_obs, env_act = vec_env.single_observation_space, vec_env.single_action_space
        where = f"{_env_name(vec_env, task)} with env kwargs {source.env_kwargs}"
        if policy.observation_shape != env_obs.shape:
            raise PolicyLoadError(f"policy {spec} expects observations of shape "
                                  f"{policy.observation_shape}, but {where} gives observations "
                                  f"of shape {env_obs.shape}")  # fmt: skip
        obs = header.get("observation_space") or {}
        if "low" in obs and not (np.array_equal(np.asarray(obs["low"], np.float32), env_obs.low)
                                 and np.array_equal(np.asarray(obs["high"], np.float32),
                                                    env_obs.high)):  # fmt: skip
            raise PolicyLoadError(f"policy {spec} was trained on observations in [{obs['low']}, "
                                  f"{obs['high']}], but {where} gives observations in "
                                  f"[{env_obs.low}, {env_obs.high}]")  # fmt: skip
        act = header["action_space"]
        if act["kind"] == "box":
            mine: Any = gym_spaces.Box(np.asarray(act["low"], np.float32).reshape(act["shape"]),
                                       np.asarray(act["high"], np.float32).reshape(act["shape"]))  # fmt: skip
        elif act["kind"] == "discrete":
            mine = gym_spaces.Discrete(int(act["n"]), start=int(act.get("start", 0)))
        else:
            mine = gym_spaces.MultiDiscrete(np.asarray(act["nvec"], np.int64))
        if not _same_space(mine, env_act):
            raise PolicyLoadError(f"policy {spec} has action space {_space_text(mine)}, but "
                                  f"{where} has action space {_space_text(env_act)}")  # fmt: skip

    shown = str(spec) if name is None else f"velogym/agents/{Path(spec).name}"
    details = {"policy_file": shown, "algorithm": policy.algorithm, "format": "npz",
               "activation": header.get("activation"), "layers": header.get("layers")}  # fmt: skip
    # ``check`` names the env kwargs the source keeps (the contract's).
    source = PolicySource(name or spec, "npz", env_kwargs, details,
                          lambda vec_env: (policy, None), check,
                          env_kwargs_from="in its header",
                          task_version=policy.task_version)  # fmt: skip
    return source


# ---------------------------------------------------------------------------
# users' policies

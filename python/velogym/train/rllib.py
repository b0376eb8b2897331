"""RLlib (Ray) on velogym's native vector env: a PPO config ready to build,
the trained policy as a numpy file, and the sampling throughput::

    import ray
    from velogym.train import rllib

    ray.init()
    algo = rllib.ppo_config("ride", env_runners=2, envs_per_runner=64).build_algo()
    for _ in range(10):
        algo.train()
    rllib.export(algo, "policy.npz", task="ride")   # velogym evaluate --policy policy.npz

Needs the ``ray`` extra (``pip install 'velogym[ray]'``: Ray RLlib and
PyTorch); ``velogym train --backend rllib`` (:mod:`velogym.train.rllib_backend`)
trains with it. What it does:

| part | how | why |
| --- | --- | --- |
| the env | ``"velogym:velogym/<Task>-v<N>"`` (:func:`task_id`) with ``gym_env_vectorize_mode="vector_entry_point"``: each env runner steps one native :class:`~velogym.envs.vector.VectorEnv` of ``envs_per_runner`` rides in Rust (``threads`` rayon threads, default 1: Ray reserves one CPU per env runner) | the module prefix makes ``gym.make_vec`` import velogym in the env-runner processes, which never import it otherwise (a bare id fails there with ``NamespaceNotFound``, reported by the driver as an ``IndexError``); the native batch samples ~1.5x faster than RLlib's default ``"sync"`` mode (a Python loop over single envs). RLlib's sampling loop assumes ``NEXT_STEP`` autoreset, velogym's default |
| env kwargs | ``env_config`` (RLlib passes it to ``gym.make_vec`` as keyword arguments); defaults ``action_mode`` as ``velogym train`` (Ride ``multi_discrete``, Shift its native ``Discrete(5)``, Cadence ``box``), ``normalize=True`` and ``infos="lean"`` | normalized observations need no ``MeanStdFilter`` connector, so the exported policy needs no filter statistics; lean infos (:class:`~velogym.envs.vector.VectorEnv`) carry only the episode ends' statistics (PPO reads no info), where full infos would be unbatched into a dict of 25 entries per sub-env and step |
| the horizon | ``max_episode_steps=N`` or ``episode={"max_episode_steps": N}`` are both passed as both | a vector entry point reads either (``episode``'s wins over the registered 6000 that ``gym.make_vec`` passes); a single env (``"sync"``) sees only ``episode`` (there the kwarg is Gymnasium's TimeLimit) |
| seeds | sub-env ``i`` of env runner ``w`` (0 = the local one) starts from ``seed + w * envs_per_runner + i`` | RLlib seeds runner ``w`` with ``seed + w``, and a vector env's sub-env ``i`` with that ``+ i``: the runners' streams would overlap |
| PPO | :data:`PPO_DEFAULTS`: the values of :data:`~velogym.train.config.PPO_CLASSIC` under RLlib's names (:data:`SB3_NAMES`), no KL penalty and no value-loss clipping (SB3 has neither), a 64-64 tanh MLP for the actor and another for the critic | the same algorithm as ``velogym train --backend sb3``, except that RLlib does not normalize rewards (the critic learns the raw return scale) |
| training returns | ``env_runners/velogym_episode_return_sum`` and ``.../velogym_episodes``: the summed return and the number of the episodes that ended in an iteration | RLlib's ``episode_return_mean`` is a moving window over 100 episodes |
| :func:`export` | the actor (encoder + ``pi`` head) of the trained RLModule as a :mod:`~velogym.policies.mlp` file; the deterministic action is the argmax of each categorical head (Discrete, MultiDiscrete) or the Gaussian's mean clipped to the Box (RLlib's default ``normalize_actions`` maps [-1, 1] onto velogym's [-1, 1] Boxes and clips); checked against the module's outputs on random observations when written | ``velogym evaluate`` and every baseline run it without Ray or PyTorch |
| :func:`bench_sampling` | RLlib's sampling (``EnvRunner.sample``: env steps, the module's exploration forward pass, connectors) in env-steps per second, native vs ``"sync"`` | the throughput an RLlib user gets |
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from velogym import mlp_policy
from velogym.train.config import PPO_CLASSIC as SB3_PPO_DEFAULTS
from velogym.train.config import TASKS, default_action_mode

if TYPE_CHECKING:
    from ray.rllib.algorithms.ppo import PPOConfig

__all__ = [
    "EPISODE_COUNT",
    "EPISODE_RETURN_SUM",
    "INSTALL_HINT",
    "PPO_DEFAULTS",
    "SB3_NAMES",
    "TASK_IDS",
    "VECTORIZE_MODES",
    "RLlibError",
    "bench_sampling",
    "deterministic_actions",
    "ensure_ray",
    "export",
    "ppo_config",
    "ppo_hyperparameters",
    "require_rllib",
    "resolve_task",
    "task_id",
    "to_mlp_policy",
]

INSTALL_HINT = "install the Ray extra: pip install 'velogym[ray]'"
#: The env id RLlib is given per task (v1's; :func:`task_id` for any version): with the
#: module prefix (see the module docs).
TASK_IDS = {task: f"velogym:velogym/{task.capitalize()}-v1" for task in TASKS}

#: ``gym_env_vectorize_mode`` values: velogym's native batch, or Gymnasium's loop over single envs.
VECTORIZE_MODES = ("vector_entry_point", "sync")
DEFAULT_ENV_RUNNERS = 1
DEFAULT_ENVS_PER_RUNNER = 16
MAX_ENVS_PER_RUNNER = 4096
MAX_ENV_RUNNERS = 1024
#: Metrics the env runners log (summed over an iteration's ended episodes, and their count).
EPISODE_RETURN_SUM = "velogym_episode_return_sum"
EPISODE_COUNT = "velogym_episodes"

#: RLlib's name of each :data:`~velogym.train.config.PPO_CLASSIC` knob it has too.
SB3_NAMES = {
    "rollout_fragment_length": "n_steps",
    "minibatch_size": "batch_size",
    "num_epochs": "n_epochs",
    "gamma": "gamma",
    "lambda_": "gae_lambda",
    "lr": "learning_rate",
    "entropy_coeff": "ent_coef",
    "clip_param": "clip_range",
    "vf_loss_coeff": "vf_coef",
    "grad_clip": "max_grad_norm",
    "fcnet_hiddens": "net_arch",
    "fcnet_activation": "activation",
}
#: PPO's hyperparameters here (RLlib's names; ``velogym train --backend rllib --set KEY=VALUE``).
#: ``train_batch_size_per_learner`` None: ``rollout_fragment_length`` x env runners (at least
#: one) x sub-envs per runner, as SB3's ``n_steps`` x envs; ``minibatch_size`` then the largest
#: power of two up to 1024 dividing it.
PPO_DEFAULTS: dict[str, Any] = {
    **{name: SB3_PPO_DEFAULTS[sb3] for name, sb3 in SB3_NAMES.items()},
    "train_batch_size_per_learner": None,
    "grad_clip_by": "global_norm",
    "use_kl_loss": False,
    "vf_clip_param": None,
}
#: ``fcnet_activation`` values: RLlib's that the exported numpy policy computes too.
_ACTIVATIONS = ("tanh", "relu", "elu")
_GRAD_CLIP_BY = ("global_norm", "norm", "value")


class RLlibError(ValueError):
    """Bad input to :mod:`~velogym.train.rllib` (a task, a size, a hyperparameter, env
    kwargs), or Ray missing (exit status 2 on the command line)."""


def task_id(task: str, version: int = 1) -> str:
    """The env id RLlib is given for ``task`` (a name) at ``version``: ``velogym:velogym/<Task>-v<N>``."""
    return f"velogym:velogym/{task.capitalize()}-v{int(version)}"


def _task_ids() -> dict[tuple[str, int], str]:
    from velogym import _core

    return {(t, int(v)): task_id(t, v) for t in TASKS for v in _core.TASK_VERSIONS}


def _parse_task(task: Any) -> tuple[str, int | None]:
    """``(name, version)`` of ``"ride"`` (version None), ``"velogym/Ride-v2"`` or
    ``"velogym:velogym/Ride-v2"``; :class:`RLlibError` listing the allowed values."""
    ids = _task_ids()
    if isinstance(task, str):
        if task in TASKS:
            return task, None
        for (name, version), full in ids.items():
            if task in (full, full.partition(":")[2]):
                return name, version
    allowed = [*TASKS, *(v for full in ids.values() for v in (full.partition(":")[2], full))]
    raise RLlibError(f"task {task!r} is not one of {', '.join(allowed)}")


def require_rllib() -> None:
    """Raise :class:`RLlibError` with the install hint when Ray RLlib or PyTorch is missing."""
    try:
        import ray.rllib  # noqa: F401
        import torch  # noqa: F401
    except ImportError as err:
        raise RLlibError(f"RLlib training needs Ray RLlib and PyTorch ({err}); "
                         f"{INSTALL_HINT}") from None  # fmt: skip


def resolve_task(task: str) -> str:
    """The task name (``ride``) of ``"ride"``, ``"velogym/Ride-v1"`` or ``"velogym:velogym/Ride-v1"``
    (any task version)."""
    return _parse_task(task)[0]


def _check_int(name: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
        raise RLlibError(f"{name} = {value!r} is outside the allowed range [{lo}, {hi}]")
    return int(value)


def ppo_hyperparameters(
    env_runners: int, envs_per_runner: int, overrides: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """:data:`PPO_DEFAULTS` with ``overrides``, the batch sizes resolved for
    ``env_runners`` x ``envs_per_runner`` sub-envs; unknown keys and values
    outside their range raise :class:`RLlibError`."""
    overrides = dict(overrides or {})
    unknown = sorted(set(overrides) - set(PPO_DEFAULTS))
    if unknown:
        raise RLlibError(f"{', '.join(unknown)}: not a hyperparameter of RLlib PPO here (known: "
                         f"{', '.join(PPO_DEFAULTS)})")  # fmt: skip
    hp = {**PPO_DEFAULTS, **overrides}
    envs = max(int(env_runners), 1) * int(envs_per_runner)
    for key in ("rollout_fragment_length", "minibatch_size", "num_epochs"):
        if not (isinstance(hp[key], int) and not isinstance(hp[key], bool) and hp[key] >= 1):
            raise RLlibError(f"{key}={hp[key]!r}: expected a positive integer")
    batch = hp["train_batch_size_per_learner"]
    if batch is None:
        hp["train_batch_size_per_learner"] = batch = hp["rollout_fragment_length"] * envs
    elif not (isinstance(batch, int) and not isinstance(batch, bool) and batch >= 1):
        raise RLlibError(f"train_batch_size_per_learner={batch!r}: expected a positive integer")
    elif "rollout_fragment_length" not in overrides:
        hp["rollout_fragment_length"] = -(-batch // envs)  # one sample round per iteration
    if "minibatch_size" not in overrides:
        hp["minibatch_size"] = math.gcd(batch, PPO_DEFAULTS["minibatch_size"])
    if hp["minibatch_size"] > batch:
        raise RLlibError(f"minibatch_size={hp['minibatch_size']} exceeds "
                         f"train_batch_size_per_learner={batch}")  # fmt: skip
    for key in ("gamma", "lambda_"):
        if not (isinstance(hp[key], (int, float)) and 0 < hp[key] <= 1):
            raise RLlibError(f"{key}={hp[key]!r}: expected a number in (0, 1]")
    for key in ("lr", "clip_param"):
        if not (isinstance(hp[key], (int, float)) and hp[key] > 0):
            raise RLlibError(f"{key}={hp[key]!r}: expected a positive number")
    for key in ("entropy_coeff", "vf_loss_coeff"):
        if not (isinstance(hp[key], (int, float)) and hp[key] >= 0):
            raise RLlibError(f"{key}={hp[key]!r}: expected a number >= 0")
    for key in ("grad_clip", "vf_clip_param"):
        if hp[key] is not None and not (isinstance(hp[key], (int, float)) and hp[key] > 0):
            raise RLlibError(f"{key}={hp[key]!r}: expected a positive number or null (no clipping)")
    if hp["grad_clip_by"] not in _GRAD_CLIP_BY:
        raise RLlibError(f"grad_clip_by={hp['grad_clip_by']!r}: expected one of "
                         f"{', '.join(_GRAD_CLIP_BY)}")  # fmt: skip
    if not isinstance(hp["use_kl_loss"], bool):
        raise RLlibError(f"use_kl_loss={hp['use_kl_loss']!r}: expected true or false")
    arch = hp["fcnet_hiddens"]
    if not (isinstance(arch, list) and arch and all(isinstance(n, int) and 0 < n <= 4096
                                                    for n in arch)):  # fmt: skip
        raise RLlibError(f"fcnet_hiddens={arch!r}: expected a list of layer sizes, e.g. [64, 64]")
    if hp["fcnet_activation"] not in _ACTIVATIONS:
        raise RLlibError(f"fcnet_activation={hp['fcnet_activation']!r}: expected one of "
                         f"{', '.join(_ACTIVATIONS)}")  # fmt: skip
    return hp


# ---------------------------------------------------------------------------
# the env and the config


def _env_config(
    env_kwargs: Mapping[str, Any], mode: str, threads: int
) -> dict[str, Any]:  # fmt: skip
    """The env kwargs as RLlib passes them to ``gym.make_vec`` (the horizon in both forms)."""
    config = {"infos": "lean", **env_kwargs}
    horizon = config.get("max_episode_steps")
    episode = config.get("episode")
    inner = episode.get("max_episode_steps") if isinstance(episode, Mapping) else None
    if horizon is not None and inner is not None and horizon != inner:
        raise RLlibError(f"env kwargs max_episode_steps = {horizon} and episode.max_episode_steps "
                         f"= {inner} disagree; give one of them")  # fmt: skip
    horizon = horizon if horizon is not None else inner
    if horizon is not None:
        config["max_episode_steps"] = horizon
        config["episode"] = {**(episode if isinstance(episode, Mapping) else {}),
                             "max_episode_steps": horizon}  # fmt: skip
    if mode == "vector_entry_point":
        config["threads"] = threads
    return config


def _check_env(env_name: str, config: Mapping[str, Any], mode: str) -> None:
    """Build one env ``env_name`` (an id) of the config here, so that bad env kwargs are
    refused with the env's own message, not as a dead env-runner process."""
    import gymnasium as gym

    try:
        env = gym.make_vec(env_name, num_envs=1, vectorization_mode=mode, **dict(config))
    except (TypeError, ValueError) as err:
        raise RLlibError(f"env kwargs {dict(config)}: {err}") from None
    env.close()


def _seed_sub_envs(*, env_runner: Any, env: Any, env_context: Any, **_kwargs: Any) -> None:
    """``on_environment_created``: sub-env ``i`` of env runner ``w`` starts
    from ``seed + w * num_envs + i`` (disjoint streams; see the module docs)."""
    seed = env_runner.config.seed
    if seed is None:
        return
    if not hasattr(env_runner, "_seed"):  # pragma: no cover - an RLlib that seeds otherwise
        raise RuntimeError("velogym.rllib: this RLlib's env runner has no _seed (RLlib 2.5x-2.6x "
                           "seed their first reset with it); seeding the sub-envs failed")  # fmt: skip
    env_runner._seed = int(seed) + int(env_context.worker_index) * int(env.num_envs)


def _log_episode_return(
    *, episode: Any, prev_episode_chunks: Sequence[Any], metrics_logger: Any, **_kwargs: Any
) -> None:
    """``on_episode_end``: the episode's whole return (every chunk) into the iteration's sum."""
    total = float(episode.get_return()) + sum(float(c.get_return()) for c in prev_episode_chunks)
    metrics_logger.log_value(EPISODE_RETURN_SUM, total, reduce="sum")
    metrics_logger.log_value(EPISODE_COUNT, 1, reduce="sum")


def ppo_config(
    task: str,
    *,
    version: int | None = None,
    env_runners: int = DEFAULT_ENV_RUNNERS,
    envs_per_runner: int = DEFAULT_ENVS_PER_RUNNER,
    env_kwargs: Mapping[str, Any] | None = None,
    seed: int = 0,
    hyperparameters: Mapping[str, Any] | None = None,
    vectorize_mode: str = "vector_entry_point",
    threads: int = 1,
) -> PPOConfig:
    """An RLlib ``PPOConfig`` (new API stack) for ``task`` ready to ``.build_algo()``
    (see the module docs): ``env_runners`` remote env runners (0: sampling in
    the driver) of ``envs_per_runner`` sub-envs each, ``env_kwargs`` over
    velogym's defaults, ``hyperparameters`` over :data:`PPO_DEFAULTS`, seeded
    with ``seed``. ``task``: ``"ride"``, ``"velogym/Ride-v1"`` or
    ``"velogym:velogym/Ride-v1"`` (likewise Cadence, Shift, any version); ``version``:
    the task version (default: the id's, else 1), which an id's must agree with."""
    require_rllib()
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    name, named_version = _parse_task(task)
    if version is None:
        version = 1 if named_version is None else named_version
    if named_version is not None and named_version != version:
        raise RLlibError(f"task {task!r} is version {named_version}, version = {version}: give one")
    env = task_id(name, version)
    if env not in _task_ids().values():
        raise RLlibError(f"version = {version!r} is not a task version of velogym")
    env_runners = _check_int("env_runners", env_runners, 0, MAX_ENV_RUNNERS)
    envs_per_runner = _check_int("envs_per_runner", envs_per_runner, 1, MAX_ENVS_PER_RUNNER)
    seed = _check_int("seed", seed, 0, 2**32 - 1)
    threads = _check_int("threads", threads, 0, 1024)
    if vectorize_mode not in VECTORIZE_MODES:
        raise RLlibError(f"vectorize_mode = {vectorize_mode!r} is not one of "
                         f"{', '.join(VECTORIZE_MODES)}")  # fmt: skip
    if env_kwargs is not None and not isinstance(env_kwargs, Mapping):
        raise RLlibError(f"env_kwargs = {env_kwargs!r}: expected a dict of env arguments")
    hp = ppo_hyperparameters(env_runners, envs_per_runner, hyperparameters)
    kwargs = {"action_mode": default_action_mode(name, "ppo"), "normalize": True,
              **dict(env_kwargs or {})}  # fmt: skip
    env_config = _env_config(kwargs, vectorize_mode, threads)
    _check_env(env, env_config, vectorize_mode)
    model = DefaultModelConfig(fcnet_hiddens=list(hp["fcnet_hiddens"]),
                               fcnet_activation=hp["fcnet_activation"], vf_share_layers=False)  # fmt: skip
    config = PPOConfig().environment(env=env, env_config=env_config)
    config.env_runners(num_env_runners=env_runners, num_envs_per_env_runner=envs_per_runner,
                       gym_env_vectorize_mode=vectorize_mode,
                       rollout_fragment_length=hp["rollout_fragment_length"])  # fmt: skip
    config.training(train_batch_size_per_learner=hp["train_batch_size_per_learner"],
                    minibatch_size=hp["minibatch_size"], num_epochs=hp["num_epochs"],
                    gamma=hp["gamma"], lambda_=hp["lambda_"], lr=hp["lr"],
                    clip_param=hp["clip_param"], entropy_coeff=hp["entropy_coeff"],
                    vf_loss_coeff=hp["vf_loss_coeff"], grad_clip=hp["grad_clip"],
                    grad_clip_by=hp["grad_clip_by"], use_kl_loss=hp["use_kl_loss"],
                    vf_clip_param=hp["vf_clip_param"])  # fmt: skip
    config.rl_module(model_config=model)
    config.callbacks(on_environment_created=_seed_sub_envs, on_episode_end=_log_episode_return)
    return config.debugging(seed=seed)


def ensure_ray(cpus: int = 1, address: str | None = None) -> bool:
    """Connect to Ray unless this process is connected: to the cluster at
    ``address`` (as ``--ray`` does, :func:`velogym.cluster.connect`: a
    :class:`~velogym.cluster.ClusterError` if it cannot be reached), else to
    the one ``RAY_ADDRESS`` names, else to a local runtime started now (no
    dashboard); True when this call connected (the caller then
    ``ray.shutdown()``s). ``cpus``: what the run reserves (1 for the driver's
    learner, 1 per env runner): a local runtime gets at least that many
    logical CPUs (the machine's count otherwise), a cluster must have them."""
    import ray

    from velogym import cluster

    started = not ray.is_initialized()
    if started and (address or os.environ.get("RAY_ADDRESS")):
        cluster.connect(address or os.environ["RAY_ADDRESS"])
    elif started:
        ray.init(include_dashboard=False, num_cpus=max(os.cpu_count() or 1, int(cpus)))
    have = ray.cluster_resources().get("CPU", 0)
    if have < cpus:
        if started:
            ray.shutdown()
        raise RLlibError(f"the run reserves {cpus} CPUs (1 for the learner, 1 per env runner), "
                         f"the Ray cluster has {have:g}; give fewer env runners")  # fmt: skip
    return started


# ---------------------------------------------------------------------------
# the policy as a numpy file


def _module(module_or_algo: Any) -> Any:
    get = getattr(module_or_algo, "get_module", None)
    return get() if callable(get) else module_or_algo


def _outputs(module: Any, obs: np.ndarray) -> np.ndarray:
    """The action-distribution inputs of ``forward_inference`` for a batch of observations."""
    import torch
    from ray.rllib.core.columns import Columns

    with torch.no_grad():
        out = module.forward_inference({Columns.OBS: torch.as_tensor(np.asarray(obs, np.float32))})
    return out[Columns.ACTION_DIST_INPUTS].cpu().numpy()


def deterministic_actions(module_or_algo: Any, obs: np.ndarray) -> np.ndarray:
    """The actions a trained RLModule (or an Algorithm's) sends to the env when
    not exploring: ``forward_inference``, the action distribution's deterministic
    sample, then RLlib's default action unsquashing (``normalize_actions``)."""
    import torch
    from ray.rllib.utils.spaces.space_utils import unsquash_action

    module = _module(module_or_algo)
    logits = torch.as_tensor(_outputs(module, obs))
    dist = module.get_inference_action_dist_cls().from_logits(logits)
    actions = dist.to_deterministic().sample().cpu().numpy()
    return np.asarray(unsquash_action(actions, module.action_space))


def _actor(module: Any) -> tuple[list[tuple[np.ndarray, np.ndarray]], str, str]:
    """``(layers, activation, output)`` of RLlib's default PPO torch RLModule."""
    from gymnasium import spaces
    from ray.rllib.algorithms.ppo.torch.default_ppo_torch_rl_module import (
        DefaultPPOTorchRLModule,
    )
    from ray.rllib.core.models.torch.encoder import TorchMLPEncoder
    from ray.rllib.core.models.torch.heads import TorchMLPHead
    from torch import nn

    if not isinstance(module, DefaultPPOTorchRLModule):
        raise mlp_policy.MlpPolicyError(f"{type(module).__name__} is not supported (RLlib's "
                                        "default PPO torch RLModule only)")  # fmt: skip
    encoder = module.encoder
    actor = encoder.encoder if encoder.config.shared else encoder.actor_encoder
    if not isinstance(actor, TorchMLPEncoder):
        raise mlp_policy.MlpPolicyError(f"encoder {type(actor).__name__} is not supported (an MLP "
                                        "only: no CNN, no LSTM)")  # fmt: skip
    if type(module.pi) is not TorchMLPHead:
        raise mlp_policy.MlpPolicyError(f"policy head {type(module.pi).__name__} is not supported "
                                        "(free_log_std=False only)")  # fmt: skip
    children = [*actor.net.mlp, *module.pi.net.mlp]
    alternating = len(children) % 2 == 1 and all(
        isinstance(child, nn.Linear) == (k % 2 == 0) for k, child in enumerate(children)
    )
    if not alternating:
        shown = ", ".join(type(c).__name__ for c in children)
        raise mlp_policy.MlpPolicyError(f"the actor's modules ({shown}) are not linear layers "
                                        "with one activation between each two (no layer norm)")  # fmt: skip
    layers, activation = mlp_policy._sequential(nn.Sequential(*children), "RLlib actor")
    space = module.action_space
    if isinstance(space, spaces.Box):
        if not (np.all(space.low == -1) and np.all(space.high == 1)):
            raise mlp_policy.MlpPolicyError(f"Box action space {space}: only [-1, 1] is supported "
                                            "(RLlib rescales [-1, 1] onto the bounds)")  # fmt: skip
        w, b = layers[-1]
        half = int(np.prod(space.shape))
        layers[-1] = (w[:half], b[:half])  # the Gaussian's mean; the log-stds follow
        output = "gaussian_mean_clip"
    elif (kind := mlp_policy.discrete_output(space)) is not None:
        output = kind
    else:
        raise mlp_policy.MlpPolicyError(f"action space {space} is not supported (Box, Discrete, "
                                        "MultiDiscrete)")  # fmt: skip
    return layers, activation or "identity", output


def _contents(
    module: Any,
    task: str | None,
    env_kwargs: Mapping[str, Any] | None,
    num_timesteps: int,
    task_version: int | None = None,
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The policy file's header and arrays, checked against the module's outputs."""
    layers, activation, output = _actor(module)
    header, arrays = mlp_policy.contents(algorithm="PPO", layers=layers, activation=activation,
                                         output=output, observation_space=module.observation_space,
                                         action_space=module.action_space, task=task,
                                         env_kwargs=env_kwargs, num_timesteps=num_timesteps,
                                         task_version=task_version)  # fmt: skip
    header["trainer"] = "rllib"
    policy = mlp_policy.MlpPolicy(header, arrays)
    space = module.observation_space
    low = np.maximum(space.low, -10.0)
    high = np.minimum(space.high, 10.0)
    obs = np.random.default_rng(0).uniform(low, high, size=(64, *space.shape)).astype(np.float32)
    mine = policy.forward(obs)
    theirs = _outputs(module, obs)[:, : mine.shape[1]]
    diff = float(np.max(np.abs(mine - theirs)))
    if not diff <= 1e-4 * (1 + float(np.max(np.abs(theirs)))):
        raise mlp_policy.MlpPolicyError(f"the exported actor's outputs differ from the RLModule's "
                                        f"by up to {diff:.3g}: this module is not supported")  # fmt: skip
    return header, arrays


def _named(
    task: str | None, env_kwargs: Mapping[str, Any] | None
) -> tuple[str | None, Mapping[str, Any] | None]:
    """The task's name and the env kwargs (by default :func:`ppo_config`'s) for a policy file."""
    if task is None:
        return None, env_kwargs
    name = resolve_task(task)
    if env_kwargs is None:
        env_kwargs = {"action_mode": default_action_mode(name, "ppo"), "normalize": True}
    return name, env_kwargs


def to_mlp_policy(
    module_or_algo: Any,
    *,
    task: str | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    num_timesteps: int = 0,
    task_version: int | None = None,
) -> mlp_policy.MlpPolicy:
    """The :class:`~velogym.policies.mlp.MlpPolicy` of a trained RLModule (or an
    Algorithm's): what :func:`export` would write, without a file (the same arguments)."""
    import json

    header, arrays = _contents(_module(module_or_algo), *_named(task, env_kwargs), num_timesteps,
                               task_version)  # fmt: skip
    return mlp_policy.MlpPolicy(json.loads(json.dumps(header)), arrays)


def export(
    module_or_algo: Any,
    out_npz: str | os.PathLike[str],
    *,
    task: str | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    num_timesteps: int = 0,
    task_version: int | None = None,
) -> Path:
    """Write the actor of a trained RLModule (or an Algorithm's) to ``out_npz``
    in velogym's numpy policy format (:mod:`~velogym.policies.mlp`).
    ``env_kwargs``: those it trained with (``velogym evaluate`` builds its envs
    with them); by default velogym's RLlib defaults for ``task``. ``task_version``: the
    task version it trained on, recorded in the header."""
    header, arrays = _contents(_module(module_or_algo), *_named(task, env_kwargs), num_timesteps,
                               task_version)  # fmt: skip
    return mlp_policy.write(header, arrays, out_npz)


# ---------------------------------------------------------------------------
# the benchmark


def bench_sampling(
    task: str = "ride",
    env_runners: Sequence[int] = (1, 2),
    envs_per_runner: int = 256,
    modes: Sequence[str] = VECTORIZE_MODES,
    seconds: float = 5.0,
    threads: int = 1,
) -> list[dict[str, Any]]:
    """RLlib's sampling throughput (``EnvRunner.sample``, exploring, with the
    PPO defaults' untrained module) in env-steps per second, for each number of
    env runners (0: the driver's) and vectorize mode: one row each, with the
    rate overall and per env runner. Starts a local Ray runtime when none is up."""
    require_rllib()
    seconds = float(seconds)
    if not (math.isfinite(seconds) and 0 < seconds <= 3600):
        raise RLlibError(f"seconds = {seconds!r} is outside the allowed range (0, 3600]")
    counts = [_check_int("env_runners", k, 0, MAX_ENV_RUNNERS) for k in env_runners]
    started = ensure_ray(1 + max(counts, default=0))
    rows = []
    try:
        for mode in modes:
            for k in counts:
                algo = ppo_config(task, env_runners=k, envs_per_runner=envs_per_runner,
                                  vectorize_mode=mode, threads=threads).build_algo()  # fmt: skip
                try:
                    steps, wall = _time_sampling(algo, k, seconds)
                finally:
                    algo.stop()
                rows.append({"task": resolve_task(task), "mode": mode, "env_runners": k,
                             "envs_per_runner": int(envs_per_runner),
                             "threads": threads if mode == "vector_entry_point" else 1,
                             "steps": steps, "seconds": wall, "steps_per_s": steps / wall,
                             "steps_per_s_per_runner": steps / wall / max(k, 1)})  # fmt: skip
    finally:
        if started:
            import ray

            ray.shutdown()
    return rows


def _sample(runner: Any) -> int:
    return sum(len(e) for e in runner.sample())


def _time_sampling(algo: Any, env_runners: int, seconds: float) -> tuple[int, float]:
    """Env-steps sampled by every env runner at once in rounds for ``seconds``, and the time."""
    group = algo.env_runner_group

    def round_() -> int:
        return sum(group.foreach_env_runner(_sample, local_env_runner=env_runners == 0))

    round_()  # warm-up: the first reset and PyTorch's first calls
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        steps += round_()
    return steps, time.perf_counter() - t0

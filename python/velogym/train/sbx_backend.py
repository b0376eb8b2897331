"""The SBX backend of ``velogym train`` (``--backend sbx``): Stable-Baselines
in JAX (``sbx-rl``), PPO or SAC, through the same VecEnv adapter,
``VecMonitor`` and ``VecNormalize`` as the SB3 backend; the same folder,
checkpoints (``model.zip`` is SBX's), log and exported ``policy.npz``.

Needs the ``sbx`` extra (``pip install 'velogym[sbx]'``: sbx-rl, JAX). The
exported actor is read from the flax parameters: ``Dense_0 .. Dense_{n-1}``
the hidden layers (``kernel`` of shape ``[in, out]``, transposed here to the
``[out, in]`` of :mod:`~velogym.policies.mlp`), ``Dense_n`` the action head (PPO:
the logits or the Gaussian's mean; SAC: the mean, squashed by tanh).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from velogym.train.config import OWN_HYPERPARAMETERS, TrainingError, schedule
from velogym.train.sb3_backend import SB3Trainer

__all__ = ["INSTALL_HINT", "SBXTrainer", "actor_contents", "require_sbx", "sbx_model_kwargs"]

INSTALL_HINT = "install the SBX extra: pip install 'velogym[sbx]'"


def require_sbx() -> None:
    try:
        import sbx  # noqa: F401
    except ImportError as err:
        raise TrainingError(f"--backend sbx needs sbx-rl and JAX ({err}); {INSTALL_HINT}") from None


def _flax_activation(name: str) -> Any:
    import flax.linen as nn

    return {"tanh": nn.tanh, "relu": nn.relu, "elu": nn.elu, "leakyrelu": nn.leaky_relu}[name]


def actor_contents(model: Any, venv: Any, *, net_arch: list[int], activation: str, task: str,
                   env_kwargs: dict[str, Any], task_version: int | None = None,
                   ) -> tuple[dict[str, Any], dict[str, np.ndarray]]:  # fmt: skip
    """The :mod:`~velogym.policies.mlp` header and arrays of an SBX PPO / SAC
    model's deterministic actor (built with ``net_arch`` and ``activation``)
    and ``venv``'s observation statistics."""
    from gymnasium import spaces
    from sbx import PPO, SAC

    from velogym import mlp_policy

    params = model.policy.actor_state.params["params"]
    dense = sorted((k for k in params if k.startswith("Dense_")), key=lambda k: int(k[6:]))
    arch = list(net_arch)
    if len(dense) < len(arch) + 1:
        raise TrainingError(f"SBX actor with layers {dense} and net_arch {arch}: not an MLP "
                            "velogym can export")  # fmt: skip
    layers = [(np.asarray(params[k]["kernel"], np.float32).T.copy(),
               np.asarray(params[k]["bias"], np.float32)) for k in dense[: len(arch) + 1]]  # fmt: skip
    space = model.action_space
    if isinstance(model, PPO):
        algorithm = "PPO"
        output = ("gaussian_mean_clip" if isinstance(space, spaces.Box)
                  else mlp_policy.discrete_output(space))  # fmt: skip
    elif isinstance(model, SAC):
        algorithm, output = "SAC", "tanh_squash"
    else:
        raise TrainingError(f"{type(model).__name__}: the SBX backend exports PPO and SAC")
    stats = (np.asarray(venv.obs_rms.mean, np.float64), np.asarray(venv.obs_rms.var, np.float64),
             float(venv.clip_obs), float(venv.epsilon))  # fmt: skip
    return mlp_policy.contents(algorithm=algorithm, layers=layers, activation=activation,
                               output=output, observation_space=model.observation_space,
                               action_space=space, obs_stats=stats, task=task,
                               env_kwargs=env_kwargs, num_timesteps=int(model.num_timesteps),
                               task_version=task_version)  # fmt: skip


def sbx_model_kwargs(algo: str, hp: dict[str, Any]) -> dict[str, Any]:
    """SBX's constructor arguments for the hyperparameters ``hp`` (as SB3's, with flax's activation)."""
    kwargs = {k: v for k, v in hp.items() if k not in OWN_HYPERPARAMETERS}
    kwargs["learning_rate"] = schedule(hp["learning_rate"])
    kwargs["policy_kwargs"] = {"net_arch": list(hp["net_arch"]),
                               "activation_fn": _flax_activation(str(hp["activation"]).lower())}  # fmt: skip
    return kwargs


class SBXTrainer(SB3Trainer):
    """SBX PPO / SAC: :class:`~velogym.train.sb3_backend.SB3Trainer` with JAX's algorithms and the flax actor's export."""

    backend = "sbx"

    def algorithm_class(self) -> Any:
        from sbx import PPO, SAC

        return PPO if self.cfg.algo == "ppo" else SAC

    def model_kwargs(self) -> dict[str, Any]:
        return sbx_model_kwargs(self.cfg.algo, self.hp)

    def final_files(self) -> str:
        super().final_files()
        return str(self.out / "policy.npz")  # model.zip is SBX's: evaluated through its export

    def versions(self) -> dict[str, str]:
        import jax
        import sbx

        import velogym

        return {"velogym": velogym.__version__, "sbx": sbx.__version__, "jax": jax.__version__}

    def actor_contents(self) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
        return actor_contents(self.model, self.venv, net_arch=list(self.hp["net_arch"]),
                              activation=str(self.hp["activation"]).lower(), task=self.cfg.task,
                              env_kwargs=self.env_kwargs, task_version=self.task_version)  # fmt: skip

    def policy(self) -> Any:
        from velogym import mlp_policy

        header, arrays = self.actor_contents()
        return mlp_policy.MlpPolicy(header, arrays)

    def export_policy(self, path: Path) -> None:
        from velogym import mlp_policy

        header, arrays = self.actor_contents()
        mlp_policy.write(header, arrays, path)

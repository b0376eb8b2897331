"""Exporting a Stable-Baselines3 PPO or SAC model's actor to the ``.npz`` format of
:mod:`velogym.policies.mlp` (needs Stable-Baselines3 and PyTorch)."""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from velogym.policies.mlp import ACTIVATIONS, FORMAT, VERSION, MlpPolicy, MlpPolicyError

__all__ = ["contents", "export", "from_model", "write"]


def _space_header(space: Any) -> dict[str, Any]:
    from gymnasium import spaces

    if isinstance(space, spaces.Box):
        return {"kind": "box", "shape": list(space.shape), "low": space.low.ravel().tolist(),
                "high": space.high.ravel().tolist()}  # fmt: skip
    if isinstance(space, spaces.Discrete):
        return {"kind": "discrete", "n": int(space.n), "start": int(space.start)}
    if isinstance(space, spaces.MultiDiscrete):
        if space.nvec.ndim != 1:
            raise MlpPolicyError(
                f"a MultiDiscrete action space of shape {space.nvec.shape} is not supported"
            )
        return {"kind": "multi_discrete", "nvec": [int(v) for v in space.nvec]}
    raise MlpPolicyError(f"action space {space} is not supported (Box, Discrete, MultiDiscrete)")


def _sequential(module: Any, where: str) -> tuple[list[tuple[np.ndarray, np.ndarray]], str | None]:
    """Linear layers of an ``nn.Sequential`` of Linear / activation modules,
    and the one activation used between them."""
    from torch import nn

    layers: list[tuple[np.ndarray, np.ndarray]] = []
    activation: str | None = None
    for child in module:
        if isinstance(child, nn.Linear):
            if child.bias is None:
                raise MlpPolicyError(f"{where}: a linear layer without bias is not supported")
            layers.append((child.weight.detach().cpu().numpy().astype(np.float32),
                           child.bias.detach().cpu().numpy().astype(np.float32)))  # fmt: skip
            continue
        name = type(child).__name__.lower()
        if name not in ACTIVATIONS:
            raise MlpPolicyError(f"{where}: module {type(child).__name__} is not supported "
                                 f"(activations: {sorted(ACTIVATIONS)})")  # fmt: skip
        if name == "leakyrelu" and abs(getattr(child, "negative_slope", 0.01) - 0.01) > 0:
            raise MlpPolicyError(
                f"{where}: LeakyReLU with a slope other than 0.01 is not supported"
            )
        if name == "elu" and getattr(child, "alpha", 1.0) != 1.0:
            raise MlpPolicyError(f"{where}: ELU with alpha other than 1 is not supported")
        if activation is not None and activation != name:
            raise MlpPolicyError(f"{where}: mixed activations ({activation}, {name})")
        activation = name
    return layers, activation


def _check_flatten(extractor: Any, where: str) -> None:
    from stable_baselines3.common.torch_layers import FlattenExtractor

    if not isinstance(extractor, FlattenExtractor):
        raise MlpPolicyError(f"{where}: features extractor {type(extractor).__name__} is not "
                             "supported (only an MlpPolicy's FlattenExtractor)")  # fmt: skip


def discrete_output(space: Any) -> str | None:
    """The output kind of a policy over a discrete action space: ``argmax``
    (Discrete), ``multi_argmax`` (MultiDiscrete); None for another space."""
    from gymnasium import spaces

    if isinstance(space, spaces.Discrete):
        return "argmax"
    if isinstance(space, spaces.MultiDiscrete):
        return "multi_argmax"
    return None


def actor_layers(model: Any) -> tuple[str, list[tuple[np.ndarray, np.ndarray]], str, str]:
    """``(algorithm, layers, activation, output)`` of a loaded SB3 PPO or SAC model."""
    from gymnasium import spaces
    from stable_baselines3 import PPO, SAC

    policy = model.policy
    space = model.action_space
    if isinstance(model, PPO):
        if getattr(policy, "use_sde", False):
            raise MlpPolicyError("PPO with use_sde=True is not supported")
        extractor = (policy.features_extractor if policy.share_features_extractor
                     else policy.pi_features_extractor)  # fmt: skip
        _check_flatten(extractor, "PPO policy")
        hidden, activation = _sequential(policy.mlp_extractor.policy_net, "PPO policy_net")
        head = policy.action_net
        layers = [*hidden, (head.weight.detach().cpu().numpy().astype(np.float32),
                            head.bias.detach().cpu().numpy().astype(np.float32))]  # fmt: skip
        if isinstance(space, spaces.Box):
            if policy.squash_output:
                raise MlpPolicyError("PPO with squash_output=True is not supported")
            output = "gaussian_mean_clip"
        elif (kind := discrete_output(space)) is not None:
            output = kind
        else:
            raise MlpPolicyError(f"PPO action space {space} is not supported")
        return "PPO", layers, activation or "identity", output
    if isinstance(model, SAC):
        actor = policy.actor
        if getattr(actor, "use_sde", False):
            raise MlpPolicyError("SAC with use_sde=True is not supported")
        _check_flatten(actor.features_extractor, "SAC actor")
        hidden, activation = _sequential(actor.latent_pi, "SAC actor latent_pi")
        mu = actor.mu
        layers = [*hidden, (mu.weight.detach().cpu().numpy().astype(np.float32),
                            mu.bias.detach().cpu().numpy().astype(np.float32))]  # fmt: skip
        if not isinstance(space, spaces.Box):
            raise MlpPolicyError(f"SAC action space {space} is not supported")
        return "SAC", layers, activation or "identity", "tanh_squash"
    raise MlpPolicyError(f"{type(model).__name__} models are not supported (PPO, SAC)")


def _load_model(model_zip: Path, algorithm: str | None) -> Any:
    import stable_baselines3 as sb3

    names = [algorithm.upper()] if algorithm else ["PPO", "SAC"]
    errors = []
    for name in names:
        cls = getattr(sb3, name, None)
        if cls is None:
            errors.append(f"{name}: not an algorithm of Stable-Baselines3")
            continue
        try:
            return cls.load(model_zip, device="cpu")
        except Exception as err:
            errors.append(f"{name}: {type(err).__name__}: {err}")
    raise MlpPolicyError(f"cannot load {model_zip} as " + " or ".join(names) + ": "
                         + "; ".join(errors))  # fmt: skip


def _atomic_save_npz(path: Path, arrays: Mapping[str, np.ndarray]) -> None:
    import tempfile

    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.tmp-", suffix=".npz")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def contents(
    *,
    algorithm: str,
    layers: list[tuple[np.ndarray, np.ndarray]],
    activation: str,
    output: str,
    observation_space: Any,
    action_space: Any,
    obs_stats: tuple[np.ndarray, np.ndarray, float, float] | None = None,
    task: str | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    num_timesteps: int = 0,
    task_version: int | None = None,
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The header and the arrays of a policy file: the actor's linear layers
    (``W`` of shape ``[out, in]``, the last one the action head), their
    activation, the ``output`` rule (one of ``gaussian_mean_clip``,
    ``tanh_squash``, ``argmax``, ``multi_argmax``) and, for normalized
    observations, ``obs_stats = (mean, var, clip, epsilon)`` (see the module docs).
    ``task_version``: the task version trained on (``velogym/<Task>-v<N>``), recorded
    when given; a file without it is v1's."""
    if len(observation_space.shape) != 1:
        raise MlpPolicyError(
            f"observations of shape {observation_space.shape} are not supported (1-D only)"
        )
    arrays: dict[str, np.ndarray] = {}
    norm = None
    if obs_stats is not None:
        mean, var, clip, epsilon = obs_stats
        mean, var = np.asarray(mean, dtype=np.float64), np.asarray(var, dtype=np.float64)
        if mean.shape != observation_space.shape or var.shape != observation_space.shape:
            raise MlpPolicyError(f"the observation statistics have shape {mean.shape}, the model "
                                 f"observes {observation_space.shape}")  # fmt: skip
        arrays["obs_mean"], arrays["obs_var"] = mean, var
        norm = {"clip": float(clip), "epsilon": float(epsilon)}
    for k, (w, b) in enumerate(layers):
        arrays[f"W{k}"], arrays[f"b{k}"] = w, b
    header = {
        "format": FORMAT,
        "version": VERSION,
        "task": task,
        "algorithm": algorithm,
        "env_kwargs": dict(env_kwargs or {}),
        "activation": activation,
        "layers": [[int(w.shape[1]), int(w.shape[0])] for w, _ in layers],
        "output": output,
        "action_space": _space_header(action_space),
        "observation_space": {
            "shape": list(observation_space.shape),
            "low": np.asarray(observation_space.low).tolist(),
            "high": np.asarray(observation_space.high).tolist(),
        },
        "obs_normalization": norm,
        "num_timesteps": int(num_timesteps),
    }
    if task_version is not None:
        header["task_version"] = int(task_version)
    return header, arrays


def _contents(
    model: Any,
    vecnorm: Any,
    task: str | None,
    env_kwargs: Mapping[str, Any] | None,
    task_version: int | None = None,
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The header and the arrays of a policy file for a loaded SB3 model."""
    algo, layers, activation, output = actor_layers(model)
    stats = None
    if vecnorm is not None and getattr(vecnorm, "norm_obs", True):
        rms = getattr(vecnorm, "obs_rms", None)
        stats = (np.asarray(getattr(rms, "mean", None), dtype=np.float64),
                 np.asarray(getattr(rms, "var", None), dtype=np.float64),
                 float(vecnorm.clip_obs), float(vecnorm.epsilon))  # fmt: skip
    return contents(algorithm=algo, layers=layers, activation=activation, output=output,
                    observation_space=model.observation_space, action_space=model.action_space,
                    obs_stats=stats, task=task, env_kwargs=env_kwargs,
                    num_timesteps=int(getattr(model, "num_timesteps", 0)),
                    task_version=task_version)  # fmt: skip


def write(header: Mapping[str, Any], arrays: Mapping[str, np.ndarray],
          out_npz: str | os.PathLike[str]) -> Path:  # fmt: skip
    """Write a policy file from :func:`contents` (atomically) and check that it reads back."""
    text = json.dumps(header, allow_nan=False, sort_keys=True)
    data = {**arrays, "header": np.frombuffer(text.encode("utf-8"), dtype=np.uint8)}
    out = Path(out_npz)
    _atomic_save_npz(out, data)
    # Check the written file reads back (a bad header is caught here, not at evaluation).
    MlpPolicy.load(out)
    return out


def from_model(
    model: Any,
    vecnormalize: Any = None,
    *,
    task: str | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    task_version: int | None = None,
) -> MlpPolicy:
    """The :class:`~velogym.policies.mlp.MlpPolicy` of a loaded SB3 model and its ``VecNormalize``
    (what :func:`export` would write, without a file)."""
    header, arrays = _contents(model, vecnormalize, task, env_kwargs, task_version)
    return MlpPolicy(json.loads(json.dumps(header)), arrays)


def export(
    model_zip: str | os.PathLike[str] | Any,
    vecnormalize_pkl: str | os.PathLike[str] | Any | None,
    out_npz: str | os.PathLike[str],
    *,
    task: str | None = None,
    algorithm: str | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    task_version: int | None = None,
) -> Path:
    """Write the actor of an SB3 PPO / SAC ``MlpPolicy`` and the observation
    statistics of its ``VecNormalize`` to ``out_npz`` (see the module docs).

    ``model_zip`` is a saved model (or a loaded one), ``vecnormalize_pkl`` a
    saved ``VecNormalize`` (or the object, or None for a model trained
    without one). ``task``, ``algorithm``, ``env_kwargs`` and ``task_version`` default
    to the ``velogym.json`` beside ``model_zip`` when there is one."""
    meta: dict[str, Any] = {}
    model: Any
    if isinstance(model_zip, (str, os.PathLike)):
        zip_path = Path(model_zip)
        meta_path = zip_path.parent / "velogym.json"
        if meta_path.is_file():
            try:
                meta = json.loads(meta_path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as err:
                raise MlpPolicyError(f"{meta_path}: not valid JSON ({err})") from None
            if not isinstance(meta, dict):
                raise MlpPolicyError(f"{meta_path}: expected a JSON object")
        if not zip_path.is_file():
            raise MlpPolicyError(f"model file {zip_path} does not exist")
        model = _load_model(zip_path, algorithm or meta.get("algorithm"))
    else:
        model = model_zip
    task = task if task is not None else meta.get("task")
    if env_kwargs is None:
        env_kwargs = meta.get("env_kwargs", {})
    if task_version is None:
        task_version = meta.get("task_version")
    if algorithm is not None and algorithm.upper() != actor_layers(model)[0]:
        raise MlpPolicyError(
            f"the model is a {actor_layers(model)[0]} model, not {algorithm.upper()}"
        )

    vecnorm = vecnormalize_pkl
    if isinstance(vecnormalize_pkl, (str, os.PathLike)):
        import pickle

        try:
            with open(vecnormalize_pkl, "rb") as f:
                vecnorm = pickle.load(f)
        except Exception as err:
            raise MlpPolicyError(f"{os.fspath(vecnormalize_pkl)} is not a readable VecNormalize "
                                 f"file: {type(err).__name__}: {err}") from None  # fmt: skip
    header, arrays = _contents(model, vecnorm, task, env_kwargs, task_version)
    return write(header, arrays, out_npz)

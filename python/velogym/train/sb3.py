"""Stable-Baselines3 on the native batch: a ``VecEnv`` over velogym's Rust batch.

SB3 takes neither Dict nor Tuple actions, so Ride-v1 needs
``action_mode="box"`` or ``"multi_discrete"``::

    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    from velogym.train.sb3 import make_sb3_vec_env

    venv = VecMonitor(make_sb3_vec_env("velogym/Ride-v1", num_envs=64, action_mode="box"))
    PPO("MlpPolicy", venv).learn(100_000)

The batch autoresets in the same step (SB3's convention): the observation
returned for a finished env is the new episode's, and the last one is in
``infos[i]["terminal_observation"]``; ``infos[i]["TimeLimit.truncated"]``
says the episode was cut by the time limit, and ``infos[i]["episode_stats"]``
holds the episode's statistics (``velogym.EPISODE_STAT_KEYS``).

``get_attr``, ``set_attr`` and ``env_method`` reach a per-sub-env view
(:class:`SubEnv`) with ``spec``, ``render_mode``, ``config_json``, the
spaces, ``task``, ``episode_stats()`` and ``replay_options()``; ``set_attr``
stores any attribute on it.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from velogym import MAX_EPISODE_STEPS, _core
from velogym.envs.actions import flatten_action
from velogym.envs.tasks import (
    build_config,
    check_count,
    check_seed,
    core_spaces,
    options_json,
    stats_dict,
)


class SubEnv:
    """One sub-env of a :class:`VelogymSB3VecEnv` as ``get_attr``,
    ``set_attr`` and ``env_method`` see it."""

    def __init__(
        self, vec: VelogymSB3VecEnv, index: int, spec: gym.envs.registration.EnvSpec | None
    ):
        self._vec = vec
        self.index = index
        self.spec = spec
        self.render_mode: str | None = None
        self.task = vec.task

    @property
    def observation_space(self) -> gym.Space:
        return self._vec.observation_space

    @property
    def action_space(self) -> gym.Space:
        return self._vec.action_space

    @property
    def config_json(self) -> str:
        """The full core EnvConfig (JSON)."""
        return self._vec.config_json

    @property
    def unwrapped(self) -> SubEnv:
        return self

    def get_wrapper_attr(self, name: str) -> Any:
        """``getattr`` (there are no wrappers)."""
        return getattr(self, name)

    def episode_stats(self) -> dict[str, Any]:
        """The statistics of this sub-env's current episode so far."""
        values, codes = self._vec._batch.episode_stats()
        return stats_dict(values[self.index], _core.END_REASONS[codes[self.index]])

    def replay_options(self) -> dict[str, Any]:
        """Reset options fixing every part of this sub-env's current episode."""
        return json.loads(self._vec._batch.replay_options_json(self.index))

    def action_masks(self) -> np.ndarray:
        """This sub-env's allowed actions for the next step (int8, 1 =
        allowed), as sb3-contrib's ``MaskablePPO`` reads them."""
        return self._vec.action_masks()[self.index]


class VelogymSB3VecEnv(VecEnv):
    """``num_envs`` rides of one task stepped by the Rust batch."""

    def __init__(
        self,
        task: str,
        num_envs: int,
        threads: int = 0,
        spec: gym.envs.registration.EnvSpec | None = None,
        **kwargs: Any,
    ):
        self.task = task
        self._kwargs = dict(kwargs)
        config = build_config(task, **kwargs)
        num_envs = check_count(num_envs, "num_envs")
        self._batch = _core.Batch(config, num_envs, check_count(threads, "threads"), "same_step")
        _, observation_space, action_space = core_spaces(self._batch)
        if isinstance(action_space, gym.spaces.Dict):
            raise ValueError(
                "Stable-Baselines3 does not support Dict actions: "
                "pass action_mode='box' or 'multi_discrete' for Ride"
            )
        # The views first: VecEnv.__init__ asks them for the render mode.
        self._views = [SubEnv(self, i, spec) for i in range(num_envs)]
        super().__init__(num_envs, observation_space, action_space)
        self._actions: np.ndarray | None = None
        self._seed: int | None = None

    @property
    def config_json(self) -> str:
        """The full core EnvConfig (JSON) of every sub-env."""
        return self._batch.config_json

    def set_reward(self, reward: dict[str, Any] | None = None) -> None:
        """Reward every sub-env's steps from the next one on with ``reward``
        (``RewardConfig`` fields over the task version's own, as the ``reward``
        kwarg; None: the task's own reward), episodes going on: the switch of a
        training curriculum. A bad field raises :class:`velogym.EnvError` and
        changes nothing."""
        self._batch.set_reward(build_config(self.task, **{**self._kwargs, "reward": reward}))

    def set_randomization(self, randomization: dict[str, Any] | None = None) -> None:
        """Draw every sub-env's episodes from the next reset on from ``randomization``
        (the ``randomization`` kwarg; None: the task's own), the episodes going on left as
        they are: the switch of a training curriculum. A bad field raises
        :class:`velogym.EnvError` and changes nothing."""
        self._batch.set_randomization(
            build_config(self.task, **{**self._kwargs, "randomization": randomization}))  # fmt: skip

    def reset(self) -> np.ndarray:
        seed = self._seeds[0] if any(s is not None for s in self._seeds) else self._seed
        options = self._options[0] if self._options and self._options[0] else None
        obs = self._batch.reset(seed, options_json(options))
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = flatten_action(self.action_space, actions, batch=self.num_envs)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        obs, rewards, terminated, truncated = self._batch.step(self._actions)
        self._actions = None
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if dones.any():
            _, final_obs = self._batch.final_observations()
            values, codes = self._batch.episode_stats(dones)
            for i in np.flatnonzero(dones):
                infos[i]["terminal_observation"] = final_obs[i]
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
                infos[i]["episode_stats"] = stats_dict(values[i], _core.END_REASONS[codes[i]])
        return obs, rewards.astype(np.float32), dones, infos

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Sub-env i gets seed + i at the next reset; ``seed`` is an int in
        ``[0, 2**64 - num_envs]`` (or None)."""
        if seed is not None:
            seed = check_seed(seed, "seed", self.num_envs)
        self._seeds = [None if seed is None else seed + i for i in range(self.num_envs)]
        return self._seeds

    def close(self) -> None:
        pass

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        return [getattr(self._views[i], attr_name) for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        for i in self._get_indices(indices):
            setattr(self._views[i], attr_name, value)

    def action_masks(self) -> np.ndarray:
        """Every sub-env's allowed actions for the next step, ``(N, K)`` int8
        (see :meth:`~velogym.envs.tasks.VelogymEnv.action_masks`)."""
        return self._batch.action_masks()

    def env_method(
        self, method_name: str, *args, indices: VecEnvIndices = None, **kwargs
    ) -> list[Any]:
        if method_name == "action_masks" and not args and not kwargs:
            # sb3-contrib asks every sub-env each step: one call to the core.
            masks = self._batch.action_masks()
            return [masks[i] for i in self._get_indices(indices)]
        return [
            getattr(self._views[i], method_name)(*args, **kwargs)
            for i in self._get_indices(indices)
        ]

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False] * len(self._get_indices(indices))


def make_sb3_vec_env(
    env_id: str, num_envs: int, threads: int = 0, **kwargs: Any
) -> VelogymSB3VecEnv:
    """An SB3 ``VecEnv`` of a registered velogym task on the native batch,
    truncated at the registration's ``max_episode_steps`` unless given."""
    spec = gym.spec(env_id)
    task = spec.entry_point.split(":")[1].removesuffix("Env").lower()
    kwargs = {**spec.kwargs, **kwargs}
    kwargs.setdefault("max_episode_steps", spec.max_episode_steps or MAX_EPISODE_STEPS)
    return VelogymSB3VecEnv(task, num_envs, threads, spec=spec, **kwargs)

"""The native batched vector env: N rides stepped in Rust with rayon.

``gymnasium.make_vec("velogym/Ride-v1", num_envs=4096)`` builds one (each
task registers its class as the ``vector_entry_point``). Sub-env ``i`` is
seeded with ``seed + i`` and is bit-identical to a single env with that seed
given the same actions, for any thread count.
"""

from __future__ import annotations

import itertools
import json
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from velogym import _core
from velogym.envs.actions import flatten_action, short_repr
from velogym.envs.tasks import (
    build_config,
    check_count,
    check_infos,
    check_seed,
    core_spaces,
    masks_in_info,
    options_json,
)

#: End reasons by the core's code (0 = running: ""), for one lookup per step.
_END_REASONS = np.array(_core.END_REASONS, dtype=object)

_MODES = {AutoresetMode.NEXT_STEP: "next_step", AutoresetMode.SAME_STEP: "same_step"}


class VectorEnv(gym.vector.VectorEnv):
    """N velogym rides of one task stepped in parallel in Rust.

    Spaces are the single env's, batched (``single_observation_space``,
    ``single_action_space``). Arguments are those of the single envs
    (see :class:`~velogym.envs.tasks.RideEnv`) plus:

    | argument | default | meaning |
    | --- | --- | --- |
    | ``num_envs`` | 1 | number of rides |
    | ``threads`` | 0 | rayon threads (0 = one per CPU); results do not depend on it |
    | ``autoreset_mode`` | ``NEXT_STEP`` | or ``SAME_STEP`` (final obs/info in ``info["final_obs"]``, ``info["final_info"]``) |
    | ``max_episode_steps`` | 6000 | truncation and the horizon of the course-end credit |
    | ``infos`` | ``"full"`` | ``"full"``: each step's infos hold every info key; ``"lean"``: only what an episode's end needs (below) |

    Observations are written by Rust straight into the numpy arrays
    returned, with the GIL released. Where an episode ended, the step's
    infos hold ``infos["episode_stats"]`` (a dict of arrays over sub-envs,
    keys ``velogym.EPISODE_STAT_KEYS`` and ``end_reason``) with the mask
    ``infos["_episode_stats"]``.

    ``infos="lean"``, which velogym's RLlib path uses, is the same step
    without the info columns: a step's infos hold only ``episode_stats``
    where an episode ended, ``final_obs`` and ``final_info`` in
    ``SAME_STEP`` mode, and ``action_mask`` with a dwell on, each exactly as
    in ``"full"`` mode; the core writes no info columns and Python builds
    none of the 50 arrays (nor, behind Gymnasium's ``DictInfoToList``,
    the per-sub-env dicts of them). :meth:`infos` builds the last step's
    columns when asked for. Observations, rewards, flags and statistics are
    the same bit for bit in both modes; reset returns the full infos in
    both. For evaluation, :meth:`reset_each` starts
    each sub-env on its own scenario and :meth:`episode_stats` reads every
    sub-env's statistics.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": [],
    }
    task: ClassVar[str] = "ride"

    def __init__(
        self,
        num_envs: int = 1,
        *,
        threads: int = 0,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        max_episode_steps: int | None = None,
        infos: str = "full",
        render_mode: str | None = None,
        **kwargs: Any,
    ):
        self._lean = check_infos(infos)
        mode = AutoresetMode(autoreset_mode)
        if mode not in _MODES:
            raise ValueError(
                f"autoreset_mode = {mode} is not one of {sorted(m.value for m in _MODES)}"
            )
        if render_mode is not None:
            raise ValueError("the native vector env does not render; use a single env")
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.autoreset_mode = mode
        config = build_config(self.task, max_episode_steps=max_episode_steps, **kwargs)
        self._batch = _core.Batch(
            config, check_count(num_envs, "num_envs"), check_count(threads, "threads"), _MODES[mode]
        )
        self.num_envs = self._batch.num_envs
        names, self.single_observation_space, self.single_action_space = core_spaces(self._batch)
        self.observation_names = names
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._started = False
        self._masks_in_info = masks_in_info(self._batch.config_json)

    @property
    def config_json(self) -> str:
        """The full core EnvConfig (JSON) of every sub-env."""
        return self._batch.config_json

    @property
    def threads(self) -> int:
        """Threads of the Rust pool."""
        return self._batch.threads

    def reset(
        self, *, seed: int | Sequence[int] | None = None, options: dict[str, Any] | None = None
    ):
        n = self.num_envs
        if isinstance(seed, np.ndarray) and seed.ndim == 1:
            seed = list(seed)
        if isinstance(seed, Sequence) and not isinstance(seed, (str, bytes)):
            seeds = [check_seed(s, f"seed[{i}]") for i, s in enumerate(seed)]
            if len(seeds) != n or any(b - a != 1 for a, b in itertools.pairwise(seeds)):
                raise _core.EnvError(
                    "seed must be an int (sub-env i gets seed + i) or [s, s+1, ..., s+N-1]"
                )
            seed = seeds[0]
        if seed is not None:
            seed = check_seed(seed, "seed", n)
        options_text = options_json(options)
        super().reset(seed=seed)
        if seed is None and not self._started:
            seed = int(self.np_random.integers(0, 2**63))
        self._started = True
        obs = self._batch.reset(seed, options_text)
        return obs, self._with_masks(self._batch.infos())

    def _with_masks(self, infos: dict[str, Any]) -> dict[str, Any]:
        if self._masks_in_info:
            infos["action_mask"] = self._batch.action_masks()
            infos["_action_mask"] = np.ones(self.num_envs, dtype=bool)
        return infos

    def action_masks(self) -> np.ndarray:
        """Every sub-env's allowed actions for the next step, an ``(N, K)``
        int8 array (see :meth:`~velogym.envs.tasks.VelogymEnv.action_masks`; a sub-env
        the next step resets allows every action)."""
        self._check_started("action_masks()")
        return self._batch.action_masks()

    def reset_each(
        self, seeds: Sequence[int | None], options: Sequence[Mapping[str, Any] | None]
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets sub-env ``i`` with ``seeds[i]`` (None continues its stream,
        so it needs an earlier reset) and the reset options ``options[i]``
        (None for none), which also apply to its autoresets until the next
        reset: one batch for the episodes of several scenarios, e.g. an
        evaluation suite. Both are lists (or tuples, 1-D arrays) of
        ``num_envs`` entries; anything else is a :class:`velogym.EnvError`."""
        seeds = self._entries(seeds, "seeds")
        options = self._entries(options, "options")
        texts = [options_json(o, f"options[{i}]") for i, o in enumerate(options)]
        checked = [self._reset_seed(s, i) for i, s in enumerate(seeds)]
        self._started = True
        obs = self._batch.reset_each(checked, texts)
        return obs, self._with_masks(self._batch.infos())

    def _entries(self, values: Any, name: str) -> list[Any]:
        """``values`` as a list of one entry per sub-env, or :class:`velogym.EnvError`."""
        if isinstance(values, np.ndarray) and values.ndim == 1:
            values = list(values)
        if not isinstance(values, (list, tuple)):
            raise _core.EnvError(f"{name} = {short_repr(values)} must be a list of {self.num_envs} "
                                 "entries (one per sub-env)")  # fmt: skip
        if len(values) != self.num_envs:
            raise _core.EnvError(f"{name} has {len(values)} entries; expected {self.num_envs} "
                                 "(one per sub-env)")  # fmt: skip
        return list(values)

    def _reset_seed(self, seed: Any, i: int) -> int | None:
        if seed is not None:
            return check_seed(seed, f"seeds[{i}]")
        if not self._started:
            raise _core.EnvError(f"seeds[{i}] = None continues sub-env {i}'s stream, but the env "
                                 "was never reset: give a seed")  # fmt: skip
        return None

    def _check_started(self, what: str) -> None:
        if not self._started:
            raise ResetNeeded(f"{what} needs a reset first (reset or reset_each)")

    def episode_stats(self) -> dict[str, np.ndarray]:
        """Each sub-env's episode statistics: of the episode that ended in
        the last step where one did (in ``NEXT_STEP`` mode until its autoreset
        in the next step), else of the running episode so far. Float arrays
        under ``velogym.EPISODE_STAT_KEYS``, and ``end_reason`` (object array
        of str, ``""`` while running). Before the first reset:
        ``gymnasium.error.ResetNeeded``."""
        self._check_started("episode_stats()")
        return self._stats(self._batch.episode_stats())

    @staticmethod
    def _stats(arrays: tuple[np.ndarray, np.ndarray]) -> dict[str, np.ndarray]:
        values, codes = arrays
        stats: dict[str, np.ndarray] = {
            key: values[:, k] for k, key in enumerate(_core.EPISODE_STAT_KEYS)
        }
        stats["end_reason"] = _END_REASONS[codes]
        return stats

    def replay_options(self, index: int) -> dict[str, Any]:
        """Reset options fixing every part of sub-env ``index``'s current
        episode (``NEXT_STEP`` mode: the one that just ended, until its
        autoreset): a reset with them and the episode's seed replays it.
        ``index`` is an int (or numpy integer) in ``[0, num_envs)``, else
        :class:`velogym.EnvError`; before the first reset:
        ``gymnasium.error.ResetNeeded``."""
        if (isinstance(index, (bool, np.bool_)) or not isinstance(index, (int, np.integer))
                or not 0 <= int(index) < self.num_envs):  # fmt: skip
            raise _core.EnvError(f"index = {short_repr(index)} must be an integer in [0, "
                                 f"{self.num_envs}) (a sub-env)")  # fmt: skip
        self._check_started(f"replay_options({int(index)})")
        return json.loads(self._batch.replay_options_json(int(index)))

    def infos(self) -> dict[str, Any]:
        """The infos of the last step (or reset) as ``infos="full"`` steps
        return them, without ``episode_stats``, the finals and
        ``action_mask``: built now, e.g. after a lean step."""
        self._check_started("infos()")
        return self._batch.infos()

    def step(self, actions):
        flat = flatten_action(self.single_action_space, actions, batch=self.num_envs)
        try:
            if self._lean:
                obs, rewards, terminated, truncated = self._batch.step(flat)
                infos: dict[str, Any] = {}
            else:
                (obs, rewards, terminated, truncated), infos = self._batch.step_with_infos(flat)
        except _core.ResetNeeded as err:
            raise ResetNeeded(str(err)) from err
        ended = terminated | truncated
        if not ended.any():
            return obs, rewards, terminated, truncated, self._with_masks(infos)
        infos["episode_stats"] = self._stats(self._batch.episode_stats(ended))
        infos["_episode_stats"] = ended
        # Same-step autoresets happen exactly where an episode ended.
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            mask, final_obs, final_info = self._batch.finals()
            if mask.any():
                objects = np.full(self.num_envs, None, dtype=object)
                for i in np.flatnonzero(mask):
                    objects[i] = final_obs[i]
                infos["final_obs"], infos["_final_obs"] = objects, mask
                infos["final_info"], infos["_final_info"] = final_info, mask.copy()
        return obs, rewards, terminated, truncated, self._with_masks(infos)


class CadenceVectorEnv(VectorEnv):
    """Native batch of ``velogym/Cadence-v1`` (and ``-v2``, with ``version=2``)."""

    task = "cadence"


class ShiftVectorEnv(VectorEnv):
    """Native batch of ``velogym/Shift-v1`` (and ``-v2``, with ``version=2``)."""

    task = "shift"


class RideVectorEnv(VectorEnv):
    """Native batch of ``velogym/Ride-v1`` (and ``-v2``, with ``version=2``)."""

    task = "ride"

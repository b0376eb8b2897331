"""The actor: a policy bound to a vector env, ``actor(obs, episode_start) ->
actions``, with each step's actions checked (shape, NaN, the env's space)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from gymnasium import spaces

from velogym.envs.actions import flatten_action
from velogym.policies.errors import PolicyStepError, _space_text, _user_code_error


class Actor:
    """``actor(obs, episode_start) -> actions`` for a vector env, batched or
    one observation at a time, with each step's actions checked (shape,
    NaN, the env's space). ``context`` is added to error messages."""

    def __init__(
        self,
        name: str,
        predictor: Any,
        vec_env: Any,
        transform: Callable[[np.ndarray], np.ndarray] | None = None,
        *,
        trusted: bool = False,
    ):
        self.name = name
        self.trusted = trusted
        self.predictor = predictor
        self.space = vec_env.single_action_space
        self.num_envs = int(vec_env.num_envs)
        self.transform = transform
        self.step = 0
        self.context = ""
        self.batched: bool | None = None
        self._state: Any = None
        self._states: list[Any] = [None] * self.num_envs

    def _where(self) -> str:
        return f"policy {self.name!r} at step {self.step}{self.context}"

    def _call(self, obs: np.ndarray, state: Any, start: Any) -> tuple[Any, Any]:
        """``predict``'s ``(actions, state)``; whatever it raises (``SystemExit``
        included) comes out as :class:`_PolicyRaisedError`."""
        try:
            out = self.predictor.predict(obs, state=state, episode_start=start, deterministic=True)
        except BaseException as err:
            if not _user_code_error(err):
                raise
            raise _PolicyRaisedError(f"{type(err).__name__}: {err}") from None
        if isinstance(out, tuple) and len(out) == 2:
            return out
        return out, None

    def _check_batch(self, actions: Any) -> np.ndarray:
        try:
            flat = flatten_action(self.space, actions, batch=self.num_envs)
        except (ValueError, TypeError) as err:
            raise _ShapeError(
                f"{self._where()} returned {_describe(actions)}; expected actions for "
                f"{self.num_envs} envs of {_space_text(self.space)} ({err})"
            ) from None
        return flat

    def _check_one(self, action: Any, i: int) -> np.ndarray:
        try:
            return flatten_action(self.space, action)
        except (ValueError, TypeError) as err:
            raise _ShapeError(
                f"{self._where()} (sub-env {i}) returned {_describe(action)}; expected an "
                f"action of {_space_text(self.space)} ({err})"
            ) from None

    def _finite(self, flat: np.ndarray) -> None:
        bad = ~np.isfinite(np.asarray(flat, dtype=np.float64))
        if bad.any():
            row = int(np.flatnonzero(bad.reshape(self.num_envs, -1).any(axis=1))[0])
            raise PolicyStepError(
                f"{self._where()} returned a NaN or infinite action (sub-env {row})"
            )

    def __call__(self, obs: np.ndarray, episode_start: np.ndarray) -> Any:
        self.step += 1
        if self.trusted:
            return self.predictor.predict(obs, episode_start=episode_start)[0]
        x = obs if self.transform is None else self.transform(obs)
        if self.batched is None:
            return self._first(x, episode_start)
        if self.batched:
            try:
                actions, self._state = self._call(x, self._state, episode_start)
            except _PolicyRaisedError as err:
                raise PolicyStepError(f"{self._where()} raised {err}") from None
            try:
                flat = self._check_batch(actions)
            except _ShapeError as err:
                raise PolicyStepError(str(err)) from None
            self._finite(flat)
            return actions
        return self._rows(x, episode_start)

    def _rows(self, x: np.ndarray, episode_start: np.ndarray, first: Any = None) -> Any:
        """One call per sub-env; ``first``, the ``(action, state)`` the probe
        of the first step got for sub-env 0, is used instead of calling again."""
        flats = []
        for i in range(self.num_envs):
            if i == 0 and first is not None:
                a, self._states[0] = first
            else:
                try:
                    a, self._states[i] = self._call(x[i], self._states[i], bool(episode_start[i]))
                except _PolicyRaisedError as err:
                    raise PolicyStepError(f"{self._where()} (sub-env {i}) raised {err}") from None
            try:
                flats.append(self._check_one(a, i))
            except _ShapeError as err:
                raise PolicyStepError(str(err)) from None
        flat = np.stack(flats)
        self._finite(flat)
        return _unflatten(self.space, flat)

    def _first(self, x: np.ndarray, episode_start: np.ndarray) -> Any:
        """The first step: batched if that works, else one observation at a time
        (sub-env 0's probe call is its call of this step)."""
        batch_error: str | None = None
        try:
            actions, state = self._call(x, None, episode_start)
            flat = self._check_batch(actions)
        except _ShapeError as err:
            batch_error = str(err)
        except _PolicyRaisedError as err:
            batch_error = f"{self._where()} raised {err}"
        else:
            self._finite(flat)
            self.batched, self._state = True, state
            return actions
        try:
            probe = self._call(x[0], None, bool(episode_start[0]))
            self._check_one(probe[0], 0)
        except _ShapeError:
            raise PolicyStepError(batch_error) from None
        except _PolicyRaisedError as err:
            if batch_error.endswith(str(err)):
                raise PolicyStepError(batch_error) from None
            raise PolicyStepError(
                f"{batch_error} (with a batch of {self.num_envs} observations); with one "
                f"observation it raised {err}"
            ) from None
        self.batched = False
        return self._rows(x, episode_start, first=probe)


class _ShapeError(Exception):
    pass


class _PolicyRaisedError(Exception):
    """What a policy's ``predict`` raised, as ``"Type: message"``."""


def _describe(value: Any) -> str:
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k!r}: {_describe(v)}" for k, v in value.items()) + "}"
    try:
        array = np.asarray(value)
    except Exception:
        return f"a {type(value).__name__}"
    if array.dtype == object:
        return f"a {type(value).__name__}"
    return f"an array of shape {array.shape}" if array.ndim else f"the scalar {value!r}"


def _unflatten(space: Any, flat: np.ndarray) -> Any:
    """Per-row flat actions (N, k) back into the batched structure of ``space``."""
    n = flat.shape[0]
    if isinstance(space, spaces.Dict):
        out, offset = {}, 0
        for key, sub in space.spaces.items():
            width = int(np.prod(sub.shape)) if sub.shape else 1
            part = flat[:, offset : offset + width]
            offset += width
            if isinstance(sub, spaces.Box):
                out[key] = part.reshape((n, *sub.shape)).astype(sub.dtype)
            else:
                out[key] = part.reshape((n, *sub.shape)).astype(np.int64)
        return out
    shape = (n, *(space.shape or ()))
    if isinstance(space, spaces.Box):
        return flat.reshape(shape).astype(space.dtype)
    return flat.reshape(shape).astype(np.int64)

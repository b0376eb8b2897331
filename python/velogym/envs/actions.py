"""Actions as the core reads them: :func:`flatten_action` checks an action
(or a batch of them) against its Gymnasium space and flattens it into the
float array of the core's action layout."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces

from velogym import _core

#: The float dtypes the core reads as they are.
CORE_FLOATS = (F64, F32) = (np.dtype(np.float64), np.dtype(np.float32))

#: dtype kinds an action array may have: real floats, signed and unsigned integers.
_REAL_KINDS = "fiu"


def flatten_action(space: spaces.Space, action: Any, batch: int | None = None) -> np.ndarray:
    """The flat float64 (or float32) action(s) the core reads, with checks.

    ``batch`` is the number of envs for batched actions (None for one env).
    Actions must be real numbers (float or integer dtypes; bool, complex,
    object and string arrays raise ValueError naming the dtype) of exactly
    the space's shape (with the batch dimension first); the one exception is
    a single number (a Python or numpy scalar, or a 0-d array) for a single
    env's one-element space, e.g. ``2`` for ``Discrete(5)`` or ``0.3`` for
    ``Box(-1, 1, (1,))``. Any memory layout is accepted: the core reads the
    result through its strides (an unaligned one from numpy's copy), so it
    gives the values of the contiguous float64 array. Errors
    are :class:`velogym.EnvError` (a ValueError).
    """
    lead = () if batch is None else (batch,)
    if type(action) is np.ndarray:
        # Fast path: a float array of exactly the space's shape, in any memory layout (the
        # core copies what it reads from float64 or float32 through the strides, and from
        # numpy's copy of an unaligned array; identity first: builtin dtypes are singletons).
        dtype, shape = action.dtype, space.shape
        core = dtype is F64 or dtype is F32 or dtype in CORE_FLOATS
        if (core or dtype.kind == "f") and shape is not None and action.shape == lead + shape:
            flat = action if core else action.astype(np.float64)
            return flat if len(shape) == 1 else flat.reshape((*lead, -1) if lead else (-1,))
    if isinstance(space, spaces.Dict):
        if not isinstance(action, Mapping) or set(action) != set(space.spaces):
            raise _core.EnvError(
                f"action must be a dict with keys {sorted(space.spaces)}, got {short_repr(action)}"
            )
        parts = []
        for key, sub in space.spaces.items():
            width = int(np.prod(sub.shape)) if sub.shape else 1
            parts.append(_as_array(action[key], lead + ((width,) if sub.shape else ()), key,
                                   scalar_ok=batch is None)
                         .reshape((*lead, width)))  # fmt: skip
        return np.concatenate(parts, axis=-1)
    shape = lead + (space.shape if space.shape else ())
    flat = _as_array(action, shape, "action", scalar_ok=batch is None)
    return flat.reshape((*lead, -1)) if lead else flat.reshape(-1)


def short_repr(value: Any) -> str:
    """``repr(value)``, cut to 80 characters for an error message."""
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _as_array(value: Any, shape: tuple[int, ...], name: str, *, scalar_ok: bool) -> np.ndarray:
    """``value`` as a C-contiguous float64 array of exactly ``shape``; with
    ``scalar_ok`` a single number (0-d) may stand for a one-element shape."""
    try:
        array = np.asarray(value)
    except (TypeError, ValueError) as err:
        raise _core.EnvError(f"{name} must be numeric, got {short_repr(value)} ({err})") from None
    if array.dtype.kind not in _REAL_KINDS:
        what = {"b": "booleans", "c": "complex numbers", "O": "Python objects",
                "U": "strings", "S": "bytes"}.get(array.dtype.kind, "not real numbers")  # fmt: skip
        raise _core.EnvError(
            f"{name} must be real numbers (a float or integer dtype), got dtype "
            f"{array.dtype} ({what})"
        )
    if array.shape != shape:
        if not (scalar_ok and array.ndim == 0 and math.prod(shape) == 1):
            raise _core.EnvError(f"{name} must have shape {shape}, got shape {array.shape}")
        array = array.reshape(shape)
    return np.ascontiguousarray(array, dtype=np.float64)

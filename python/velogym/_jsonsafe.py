"""User dicts to JSON for the core, with every bad value named by its path.

``json.dumps`` on its own lets NaN and infinity through as the non-JSON
tokens ``NaN``/``Infinity`` (the core then reports a parse error at a
column, naming no field), and raises ``TypeError: ... is not JSON
serializable`` for numpy scalars. :func:`dumps` walks the value first:

* numpy scalars (``np.float32(70)``, ``np.int64(3)``, ``np.bool_``) and
  0-d arrays become the Python number (or bool) they hold; numpy arrays of
  bools, integers or real floats become lists; tuples become lists; an
  ``os.PathLike`` (a GPX file in a course) becomes its path string;
* NaN and infinities, complex numbers, bytes, sets, non-string dict keys and
  any other object raise the caller's error class (a ``ValueError``
  subclass) with the field's path, e.g. ``options.wind.mean_mps = nan is not
  a finite number`` or ``options.rider_mass_kg: complex values are not
  allowed``.

The result is then serialized with ``allow_nan=False`` as a second guard.
Ranges are the core's business: it names field, value and range itself.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["dumps", "to_json_value"]


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _where(path: str) -> str:
    return path or "value"


def _number(value: float, path: str, error: type[ValueError]) -> float:
    if not math.isfinite(value):
        raise error(f"{_where(path)} = {value!r} is not a finite number")
    return value


def to_json_value(value: Any, path: str = "", error: type[ValueError] = ValueError) -> Any:
    """``value`` as plain JSON-ready Python data (dict, list, str, int,
    float, bool, None), or ``error`` naming the bad field by its ``path``."""
    # bool before int (bool is an int), np.bool_ is not.
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, int):
        return int(value)  # int subclasses (IntEnum ...) as plain ints
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, float):
        return _number(float(value), path, error)
    if isinstance(value, np.floating):
        return _number(float(value), path, error)
    if isinstance(value, (complex, np.complexfloating)):
        raise error(f"{_where(path)} = {value!r}: complex values are not allowed")
    if isinstance(value, np.ndarray):
        kind = value.dtype.kind
        if kind not in "biuf":
            raise error(
                f"{_where(path)}: an array of dtype {value.dtype} is not allowed "
                "(only bool, integer and real float arrays)"
            )
        if value.ndim == 0:
            return to_json_value(value[()], path, error)
        return [to_json_value(v, f"{path}[{i}]", error) for i, v in enumerate(value)]
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for key, item in value.items():
            if not isinstance(key, str):
                raise error(
                    f"{_where(path)}: key {key!r} ({type(key).__name__}) is not a string; "
                    "dict keys must be strings"
                )
            out[key] = to_json_value(item, _join(path, key), error)
        return out
    if isinstance(value, (list, tuple)):
        return [to_json_value(v, f"{path}[{i}]", error) for i, v in enumerate(value)]
    if isinstance(value, os.PathLike):
        text = os.fspath(value)
        if not isinstance(text, str):
            raise error(f"{_where(path)} = {value!r}: a bytes path is not allowed")
        return text
    if isinstance(value, (bytes, bytearray, memoryview)):
        raise error(f"{_where(path)} = {value!r}: bytes are not allowed (use a str)")
    if isinstance(value, (set, frozenset)):
        raise error(f"{_where(path)}: a set is not allowed (use a list)")
    raise error(
        f"{_where(path)} = {_short_repr(value)}: values of type {type(value).__name__} are not allowed "
        "(expected a number, bool, string, list, dict or None)"
    )


def _short_repr(value: Any) -> str:
    try:
        text = repr(value)
    except Exception:  # a hostile __repr__ must not hide the real error
        text = f"<{type(value).__name__}>"
    return text if len(text) <= 80 else text[:77] + "..."


def dumps(value: Any, what: str, error: type[ValueError] = ValueError, *, label: str = "") -> str:
    """JSON text of ``value`` for the core.

    ``what`` is the path of ``value`` itself in messages (``"options"``,
    ``"options[3]"``, or ``""`` for a config whose keys are the argument
    names); ``label`` is put before every message (``"<scenario>: "``, as
    the core names a scenario given as a dict); ``error`` is the class
    raised (a ``ValueError`` subclass)."""
    try:
        plain = to_json_value(value, what, error)
    except RecursionError:
        raise error(f"{label}{_where(what)} is nested too deeply (or contains itself)") from None
    except error as err:
        if not label:
            raise
        raise error(f"{label}{err}") from None
    try:
        return json.dumps(plain, allow_nan=False)
    except (TypeError, ValueError, RecursionError) as err:  # pragma: no cover - second guard
        raise error(f"{label}{_where(what)}: cannot be written as JSON ({err})") from None

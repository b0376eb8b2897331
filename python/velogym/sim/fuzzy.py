"""MATLAB-compatible Mamdani fuzzy systems (the thesis's baselines).

The engine is in Rust (``velogym_core::fuzzy``): MATLAB Fuzzy Logic Toolbox
semantics on 101 output samples by default, ``.fis`` files read and written
exactly. This module adds file-or-text loading and saving.

>>> from velogym import fuzzy
>>> fis = fuzzy.thesis_force_controller()
>>> out, no_rule_fired = fis.evaluate([50.0, 0.0])   # RPMerr, RPMrate -> force change
"""

from __future__ import annotations

import os
from numbers import Integral
from pathlib import Path

from velogym._core import FORCE_CONTROLLER_FIS, GEAR_SHIFTER_FIS, FuzzyError, FuzzySystem

__all__ = [
    "FORCE_CONTROLLER_FIS",
    "GEAR_SHIFTER_FIS",
    "FuzzyError",
    "FuzzySystem",
    "load",
    "save",
    "thesis_force_controller",
    "thesis_gear_shifter",
]

thesis_force_controller = FuzzySystem.thesis_force_controller
thesis_gear_shifter = FuzzySystem.thesis_gear_shifter


def load(source: str | os.PathLike[str], n_points: int = 101) -> FuzzySystem:
    """A system from a ``.fis`` file path or from ``.fis`` text.

    The rule: an ``os.PathLike`` is always a file path; a ``str`` is ``.fis``
    text when its first non-blank character is ``[`` (every ``.fis`` file
    starts with its ``[System]`` section) or when it contains a line break,
    and a file path otherwise. Files are read as UTF-8 (a byte-order mark
    is allowed). ``n_points`` is the number of output samples (an int).

    Raises:
        FuzzyError: (a ValueError) for every bad input, naming what was
            given and why: not a str or path, an empty string, a missing
            file, a directory, an unreadable or non-UTF-8 file, or
            ``.fis`` text that does not parse (with the file and line).
    """
    if isinstance(n_points, bool) or not isinstance(n_points, Integral):
        raise FuzzyError(f"n_points = {n_points!r} must be an integer")
    if isinstance(source, os.PathLike):
        return _load_file(source, int(n_points))
    if not isinstance(source, str):
        raise FuzzyError(
            f"fuzzy.load() takes a .fis file path or .fis text (str), "
            f"got {type(source).__name__} {_short(source)}"
        )
    stripped = source.lstrip()
    if not stripped:
        raise FuzzyError(
            f"fuzzy.load() got {'an empty string' if not source else 'only whitespace'}: "
            "expected a .fis file path or .fis text starting with [System]"
        )
    if stripped.startswith("[") or "\n" in source or "\r" in source:
        return FuzzySystem(source, int(n_points))
    return _load_file(source, int(n_points))


def _short(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _load_file(source: str | os.PathLike[str], n_points: int) -> FuzzySystem:
    try:
        path = Path(source)
        name = os.fspath(path)
        data = path.read_bytes()
    except FileNotFoundError:
        raise FuzzyError(
            f"no .fis file {str(source)!r} (a str is read as .fis text only if it "
            "starts with '[' or has a line break)"
        ) from None
    except IsADirectoryError:
        raise FuzzyError(f"{str(source)!r} is a directory, not a .fis file") from None
    except (OSError, ValueError, TypeError) as err:
        reason = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
        raise FuzzyError(f"cannot read .fis file {_short(source)}: {reason}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise FuzzyError(
            f"{name}: not UTF-8 text (byte 0x{data[err.start]:02x} at offset {err.start})"
        ) from None
    try:
        return FuzzySystem(text, n_points)
    except FuzzyError as err:
        raise FuzzyError(f"{name}: {err}") from None


def save(system: FuzzySystem, path: str | os.PathLike[str]) -> None:
    """Write the system as a MATLAB ``.fis`` file."""
    Path(path).write_text(system.to_fis())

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
    """A system from a ``.fis`` file path or from ``.fis`` text."""
    if isinstance(source, os.PathLike) or not source.lstrip().startswith("["):
        return FuzzySystem(Path(source).read_text(), n_points)
    return FuzzySystem(source, n_points)


def save(system: FuzzySystem, path: str | os.PathLike[str]) -> None:
    """Write the system as a MATLAB ``.fis`` file."""
    Path(path).write_text(system.to_fis())

"""Running scenarios and computing power curves from Python."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from velogym import _core
from velogym._jsonsafe import dumps

Trace = dict[str, np.ndarray]


def simulate(
    scenario: str | os.PathLike[str] | Mapping[str, object],
    *,
    base_dir: str | os.PathLike[str] | None = None,
    csv_path: str | os.PathLike[str] | None = None,
) -> Trace:
    """Run one scenario in Rust and return its trace.

    Args:
        scenario: a ``.toml``/``.json`` scenario file, or the scenario as a
            mapping with the same schema (see the README).
        base_dir: folder against which relative paths (GPX files) in a
            mapping are resolved; files resolve against their own folder.
        csv_path: if given, the trace is also written there as CSV,
            atomically (a temporary file renamed when complete).

    Returns:
        A dict of float64 arrays, one per column of ``velogym.TRACE_COLUMNS``,
        one row per control step from t = 0.

    Raises:
        velogym.ScenarioError: (a ValueError) naming the file, the field, the
            value and the allowed range. In a mapping, numpy scalars count as
            the numbers they hold; NaN, infinities, complex numbers, bytes,
            sets, non-string keys and other objects that are not JSON data
            raise it too, naming the field (``<scenario>: duration_s = nan
            is not a finite number``).
    """
    csv = None if csv_path is None else os.fspath(csv_path)
    if isinstance(scenario, Mapping):
        text = dumps(scenario, "", _core.ScenarioError, label="<scenario>: ")
        base = None if base_dir is None else os.fspath(base_dir)
        return _core.run_scenario(text, "json", base, csv)
    if isinstance(scenario, (str, os.PathLike)):
        return _core.run_scenario(os.fspath(Path(scenario)), "path", None, csv)
    raise TypeError(f"scenario must be a path or a mapping, not {type(scenario).__name__}")


def power_curves(speeds_mps: np.ndarray | None = None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Resistive power (W) against speed for every bike preset (thesis Fig. 4-3).

    Flat road, calm air, each preset with its Table 2-2 rider. Returns the
    speeds (m/s; default 0 to 20 in 0.5 steps) and a dict preset → power.
    """
    speeds = np.arange(0.0, 20.0001, 0.5) if speeds_mps is None else np.asarray(speeds_mps, float)
    return speeds, {p: _core.preset_power_curve(p, speeds.tolist()) for p in _core.PRESETS}

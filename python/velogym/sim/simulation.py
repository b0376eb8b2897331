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
        csv_path: if given, the trace is also written there as CSV: into a
            temporary file renamed into place when complete (a pipe or a
            device such as ``/dev/stdout`` is written directly), with the
            user's umask; a path that is the scenario file itself is refused.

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
    if csv_path is None:
        return run_writing_csv(scenario, None, base_dir=base_dir)
    from velogym import output

    inputs = [] if isinstance(scenario, Mapping) else [("scenario", scenario)]
    output.check_files([("csv_path", csv_path)], inputs)
    with output.OutputSet() as outs:
        tmp = outs.add("csv_path", csv_path)
        trace = run_writing_csv(scenario, tmp, base_dir=base_dir)
        outs.commit()
    return trace


def run_writing_csv(
    scenario: str | os.PathLike[str] | Mapping[str, object],
    csv: str | os.PathLike[str] | None,
    *,
    base_dir: str | os.PathLike[str] | None = None,
) -> Trace:
    """:func:`simulate` with the core writing the CSV straight to ``csv``
    (a path the caller owns, e.g. the temporary file of an
    :class:`velogym.output.OutputSet`), or no CSV for ``None``."""
    out = None if csv is None else os.fspath(csv)
    if isinstance(scenario, Mapping):
        text = dumps(scenario, "", _core.ScenarioError, label="<scenario>: ")
        base = None if base_dir is None else os.fspath(base_dir)
        return _core.run_scenario(text, "json", base, out)
    if isinstance(scenario, (str, os.PathLike)):
        return _core.run_scenario(os.fspath(Path(scenario)), "path", None, out)
    raise TypeError(f"scenario must be a path or a mapping, not {type(scenario).__name__}")


def power_curves(speeds_mps: np.ndarray | None = None) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Resistive power (W) against speed for every bike preset (thesis Fig. 4-3).

    Flat road, calm air, each preset with its Table 2-2 rider. Returns the
    speeds (m/s; default 0 to 20 in 0.5 steps) and a dict preset → power.
    """
    speeds = np.arange(0.0, 20.0001, 0.5) if speeds_mps is None else np.asarray(speeds_mps, float)
    return speeds, {p: _core.preset_power_curve(p, speeds.tolist()) for p in _core.PRESETS}

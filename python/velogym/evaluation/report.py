"""Output files of ``velogym evaluate`` and ``velogym stress``: folders written
atomically, JSON and CSV writers, and the evaluation plots (matplotlib, Agg).

| function | writes |
| --- | --- |
| :func:`write_json` | JSON, 2-space indent, no NaN (written as ``null``), a final newline |
| :func:`write_csv` | CSV with a header; floats in their shortest exact form (``repr``) |
| :func:`cadence_error_figure` | ``cadence_error.png``: per policy, the density of the per-step cadence error and the share of steps within ``x`` rpm |
| :func:`example_ride_figure` | ``example_ride.png``: one ride per policy on the same course: cadence with the target, gear, force fraction, grade against distance |
| :func:`pareto_figure` | ``pareto.png``: per policy, mean cadence error against shifts per km (lower left is better on both), and force variation per second |
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "cadence_error_figure",
    "example_ride_figure",
    "pareto_figure",
    "write_csv",
    "write_json",
]


def _clean(value: Any) -> Any:
    """JSON-ready: numpy scalars to Python, NaN / infinite floats to None."""
    if isinstance(value, Mapping):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return [_clean(v) for v in value.tolist()]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        x = float(value)
        return x if math.isfinite(x) else None
    return value


def write_json(path: str | os.PathLike[str], document: Any) -> None:
    """``document`` as indented JSON (NaN → null) with a final newline."""
    text = json.dumps(_clean(document), indent=2, allow_nan=False, ensure_ascii=False)
    Path(path).write_text(text + "\n", encoding="utf-8")


def write_csv(
    path: str | os.PathLike[str], header: Sequence[str], rows: Sequence[Sequence[Any]]
) -> None:
    """A CSV file; floats are written as ``repr`` (exact), NaN as ``nan``."""
    with Path(path).open("w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(header)
        for row in rows:
            writer.writerow([repr(float(v)) if isinstance(v, (float, np.floating)) else v
                             for v in row])  # fmt: skip


# ---------------------------------------------------------------------------
# plots


def _readable(path: Path) -> Path:
    """The usual permissions of a new file (the temporary file had 0600)."""
    from velogym import output

    os.chmod(path, output.file_mode())
    return path


ERROR_RANGE_RPM = 30.0


def cadence_error_figure(
    errors: Mapping[str, np.ndarray], path: str | os.PathLike[str], title: str = ""
) -> Path:
    """The per-step cadence error (target - cadence, rpm) of each policy:
    density (errors beyond ±30 rpm in the end bins) and the share of steps
    with ``|error|`` ≤ x."""
    import matplotlib.pyplot as plt

    from velogym.sim.plots import save_atomically

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.8))
    bins = np.linspace(-ERROR_RANGE_RPM, ERROR_RANGE_RPM, 121)
    xs = np.linspace(0.0, ERROR_RANGE_RPM, 301)
    for name, e in errors.items():
        e = np.asarray(e, dtype=np.float64)
        e = e[np.isfinite(e)]
        if e.size == 0:
            continue
        ax1.hist(np.clip(e, bins[0], bins[-1]), bins=bins, density=True, histtype="step",
                 lw=1.3, label=f"{name} ({e.size} steps)")  # fmt: skip
        sorted_abs = np.sort(np.abs(e))
        share = np.searchsorted(sorted_abs, xs, side="right") / sorted_abs.size
        ax2.plot(xs, 100 * share, lw=1.3, label=name)
    ax1.set_yscale("log")
    ax1.set_xlabel("cadence error, target - cadence (rpm; beyond ±30 in the end bins)")
    ax1.set_ylabel("density (per rpm)")
    ax1.grid(alpha=0.3)
    ax1.legend(fontsize=8, loc="upper left")
    ax2.axvline(5.0, color="k", ls="--", lw=0.8)
    ax2.set_xlabel("|cadence error| x (rpm)")
    ax2.set_ylabel("steps with |error| ≤ x (%)")
    ax2.set_ylim(0, 100)
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="lower right")
    fig.suptitle(title or "Cadence error per step")
    fig.tight_layout()
    return _readable(save_atomically(fig, path))


#: Longest policy label in the Pareto plot (longer names keep their end).
LABEL_CHARS = 28


def _short_label(name: str) -> str:
    return name if len(name) <= LABEL_CHARS else "…" + name[-(LABEL_CHARS - 1) :]


def pareto_figure(
    points: Mapping[str, tuple[float, float, float]],
    path: str | os.PathLike[str],
    title: str = "",
) -> Path:
    """Per policy ``(shifts per km, mean |cadence error| rpm, force variation
    per s)``: the error against the shifts, the policies on the lower-left
    front marked, and the force variation as bars beside it."""
    import matplotlib.pyplot as plt

    from velogym.plots import save_atomically

    names = [n for n, p in points.items() if all(math.isfinite(v) for v in p[:2])]
    # Constrained layout fits any label; long names (model paths) are shortened.
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.8), width_ratios=[3, 2],
                                   layout="constrained")  # fmt: skip
    front = {n for n in names
             if not any(points[m][0] <= points[n][0] and points[m][1] <= points[n][1]
                        and points[m][:2] != points[n][:2] for m in names)}  # fmt: skip
    for i, n in enumerate(names):
        x, y, _ = points[n]
        ax1.scatter([x], [y], s=60, marker="o" if n in front else "x", zorder=3)
        # Staggered labels: policies close together stay readable.
        ax1.annotate(_short_label(n), (x, y), textcoords="offset points",
                     xytext=(6, 4 - 11 * (i % 3)),
                     fontsize=8)  # fmt: skip
    ax1.set_xlabel("shifts per km")
    ax1.set_ylabel("mean |cadence error| (rpm)")
    # Room above and right of the highest and rightmost points for their labels.
    finite = [points[n][:2] for n in names]
    ax1.set_xlim(0, max([x for x, _ in finite] + [0.0]) * 1.15 or None)
    ax1.set_ylim(0, max([y for _, y in finite] + [0.0]) * 1.1 or None)
    ax1.grid(alpha=0.3)
    ax1.set_title("error against shifting (o: on the front, x: beaten on both)", fontsize=9)
    variation = [points[n][2] for n in points]
    ax2.barh([_short_label(n) for n in points], [v if math.isfinite(v) else 0.0 for v in variation])
    ax2.invert_yaxis()
    ax2.set_xlabel("force variation (force fraction per s)")
    ax2.grid(alpha=0.3, axis="x")
    ax2.tick_params(axis="y", labelsize=8)
    fig.suptitle(title or "Cadence error, shifting and force variation")
    return _readable(save_atomically(fig, path))


def example_ride_figure(
    traces: Mapping[str, Mapping[str, np.ndarray]], path: str | os.PathLike[str], title: str = ""
) -> Path:
    """One ride per policy on the same course: cadence with its target, gear,
    force fraction and grade against distance (time if no distance)."""
    import matplotlib.pyplot as plt

    from velogym.sim.plots import save_atomically

    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True)
    x_key = "distance_m"
    if any(x_key not in t for t in traces.values()):
        x_key = "time_s"
    target_drawn = False
    for i, (name, t) in enumerate(traces.items()):
        if x_key not in t or len(t[x_key]) == 0:
            continue
        x = np.asarray(t[x_key], dtype=np.float64)
        color = f"C{i % 10}"
        if "cadence_rpm" in t:
            axes[0].plot(x, t["cadence_rpm"], color=color, lw=1.0, label=name)
        if "target_cadence_rpm" in t and not target_drawn:
            axes[0].plot(x, t["target_cadence_rpm"], color="k", ls="--", lw=0.9, label="target",
                         zorder=5)  # fmt: skip
            target_drawn = True
        if "gear" in t:
            axes[1].step(x, t["gear"], where="post", color=color, lw=1.0, label=name)
        if "force_fraction" in t:
            axes[2].plot(x, t["force_fraction"], color=color, lw=1.0, label=name)
    # The grade of the course from the ride that got furthest (it is the same course).
    furthest = max((t for t in traces.values() if len(t.get(x_key, ())) and "grade" in t),
                   key=lambda t: float(np.max(t[x_key])), default=None)  # fmt: skip
    if furthest is not None:
        axes[3].plot(furthest[x_key], 100 * np.asarray(furthest["grade"]), color="0.3", lw=1.0)
    axes[0].set_ylabel("cadence (rpm)")
    axes[1].set_ylabel("gear (1 = largest cog)")
    axes[2].set_ylabel("force fraction")
    axes[3].set_ylabel("grade (%)")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="best")
    axes[3].set_xlabel("distance (m)" if x_key == "distance_m" else "time (s)")
    fig.suptitle(title or "Example ride")
    fig.tight_layout()
    return _readable(save_atomically(fig, path))

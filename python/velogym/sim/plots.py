"""Matplotlib figures of traces and power curves, written atomically."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure


def check_plot_path(label: str, path: str | os.PathLike[str]) -> None:
    """Raise ``ValueError`` before any work when matplotlib cannot write the
    format that ``path``'s extension names (no extension, or ``-``: PNG)."""
    suffix = Path(os.fspath(path)).suffix.lower().lstrip(".")
    if os.fspath(path) == "-" or not suffix:
        return
    formats = Figure().canvas.get_supported_filetypes()
    if suffix not in formats:
        raise ValueError(f"{label} {os.fspath(path)}: matplotlib cannot write .{suffix} files "
                         f"(supported: {', '.join(sorted(formats))})")  # fmt: skip


def save_figure(fig: Figure, path: str | os.PathLike[str]) -> Path:
    """Save ``fig`` to ``path`` directly (a temporary path of an
    :class:`velogym.output.OutputSet`, or a file in a folder being built)."""
    # no extension: PNG, and the name kept (matplotlib would append ".png")
    fmt = None if Path(os.fspath(path)).suffix else "png"
    try:
        fig.savefig(path, dpi=110, format=fmt)
    finally:
        plt.close(fig)
    return Path(path)


def save_atomically(fig: Figure, path: str | os.PathLike[str], label: str = "plot") -> Path:
    """Save ``fig`` to ``path`` as one output (:class:`velogym.output.OutputSet`):
    through a temporary file renamed when complete for a regular file, the
    user's umask kept; a pipe, a device or ``-`` (stdout) written directly;
    errors name ``label`` and ``path``, not the temporary file."""
    from velogym.output import OutputSet

    with OutputSet() as outs:
        tmp = outs.add(label, path)
        try:
            save_figure(fig, tmp)
        except OSError as err:
            raise type(err)(f"{label} {os.fspath(path)}: cannot write: "
                          f"{err.strerror or err}") from None  # fmt: skip
        outs.commit()
    return Path(path)


def trace_figure(trace: Mapping[str, np.ndarray], title: str = "velogym ride") -> Figure:
    """Speed, cadence, grade, gear and power against time, stacked."""
    t = trace["t_s"]
    fig, axes = plt.subplots(5, 1, figsize=(9, 11), sharex=True)
    panels = [
        ("speed_mps", "speed (m/s)", None),
        ("cadence_rpm", "cadence (rpm)", None),
        ("grade", "grade (%)", 100.0),
        ("gear", "gear (1 = largest cog)", None),
    ]
    for ax, (key, label, scale) in zip(axes, panels, strict=False):
        y = trace[key] * (scale or 1.0)
        if key == "gear":
            ax.step(t, y, where="post")
        else:
            ax.plot(t, y)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    power = trace["rider_power_w"]
    axes[4].plot(t, power, label="rider (crank) power", lw=0.5, alpha=0.35)
    window = max(1, round(1.0 / float(np.median(np.diff(t))))) if len(t) > 1 else 1
    smooth = np.convolve(power, np.ones(window) / window, mode="same")
    axes[4].plot(t, smooth, label="rider power, 1 s mean")
    axes[4].plot(t, trace["resistive_power_w"], label="resistive power")
    axes[4].set_ylabel("power (W)")
    axes[4].legend(loc="best")
    axes[4].grid(alpha=0.3)
    axes[4].set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def power_curve_figure(speeds: np.ndarray, curves: Mapping[str, np.ndarray]) -> Figure:
    """Resistive power against speed for the presets (thesis Figure 4-3)."""
    fig, ax = plt.subplots(figsize=(8, 5))
    for name, power in curves.items():
        ax.plot(speeds, power, label=name.replace("_", " "))
    ax.set_xlabel("speed (m/s)")
    ax.set_ylabel("resistive power (W)")
    ax.set_title("Resistive power against speed, flat road, calm air (thesis Fig. 4-3)")
    ax.set_ylim(0, 1200)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return fig

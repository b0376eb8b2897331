"""Matplotlib figures of traces and power curves, written atomically."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure


def save_atomically(fig: Figure, path: str | os.PathLike[str]) -> Path:
    """Save ``fig`` to ``path`` through a temporary file renamed when complete."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}-", suffix=path.suffix)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=110)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    finally:
        plt.close(fig)
    return path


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

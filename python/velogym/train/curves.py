"""Learning curves: one run's validation rows (``learning_curve.png``) and every
seed of a sweep on one figure."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from velogym.train.files import atomic_file


def learning_curve(rows: Sequence[Mapping[str, float]], path: Path, *, title: str,
                   reference: Mapping[str, Mapping[str, float]] | None = None) -> None:  # fmt: skip
    """``learning_curve.png`` from the log rows (matplotlib Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.array([r["steps"] for r in rows], dtype=np.float64)
    panels = (
        ("val_score", "validation score (100 = fuzzy)", None),
        ("val_mean_return", "mean return (validation; training dotted)", "train_episode_return"),
        ("val_mean_abs_cadence_error_rpm", "mean |cadence error| rpm (log scale)", None),
        ("val_shifts_per_min", "shifts per minute (log scale)", None),
        ("val_stall_rate", "stall rate", None),
        ("val_mean_length", "episode length (steps)", None),
    )
    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5), sharex=True)
    for ax, (key, label, extra) in zip(axes.ravel(), panels, strict=True):
        ys = np.array([r.get(key, math.nan) for r in rows], dtype=np.float64)
        ax.plot(steps, ys, marker="o", markersize=3, label="agent (validation)")
        if extra is not None:
            ex = np.array([r.get(extra, math.nan) for r in rows], dtype=np.float64)
            ax.plot(steps, ex, linestyle=":", marker=".", label="agent (training episodes)")
        for k, (name, ref) in enumerate((reference or {}).items()):
            if key in ref and math.isfinite(ref[key]):
                ax.axhline(ref[key], linestyle="--", linewidth=1, color=f"C{k + 2}", label=name)
        if key == "val_score":
            ax.axhline(100, linestyle="--", linewidth=1, color="C2")
            ax.axhline(0, linestyle="--", linewidth=1, color="C3")
        if "log scale" in label and np.any(ys > 0):
            # An untrained policy's errors and shifts are 10-100 times the trained ones'.
            ax.set_yscale("symlog", linthresh=1.0)
            ax.set_ylim(bottom=0)
        ax.set_title(label, fontsize=10)
        ax.grid(alpha=0.3)
    axes[0, 1].legend(fontsize=7)
    axes[1, 0].legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("env-steps")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    with atomic_file(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)

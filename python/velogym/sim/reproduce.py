"""``velogym reproduce``: the thesis's chapter 4 as PNG figures, metrics.json and report.md.

All numbers are computed in Rust (``velogym_core::reproduce``); this module
only draws and writes them.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any

from velogym import _core


def compute() -> dict[str, Any]:
    """The figures' data and the checks, as plain Python objects."""
    return json.loads(_core.reproduce_json())


def choices() -> dict[str, float]:
    """The figures of the choices velogym makes where the thesis leaves them
    open (``docs/thesis.md``): the force-control runs at the default control
    period, and the shift test's shifts a minute with the shifter at every
    step and with its default ``min_shift_interval_s``
    (``velogym_core::reproduce::choices``)."""
    return json.loads(_core.reproduce_choices_json())


def draw(figure: dict[str, Any], path: Path) -> None:
    """One figure: panels stacked over a shared x axis, set points dashed."""
    import matplotlib.pyplot as plt

    from velogym.sim.plots import save_figure

    panels = figure["panels"]
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.2 + 2.3 * len(panels)), sharex=True,
                             squeeze=False)  # fmt: skip
    for ax, panel in zip(axes[:, 0], panels, strict=False):
        for s in panel["series"]:
            if s["step"]:
                ax.step(s["x"], s["y"], where="post", label=s["label"])
            else:
                ax.plot(s["x"], s["y"], label=s["label"], lw=1.2)
        if panel["set_point"] is not None:
            ax.axhline(panel["set_point"], ls="--", color="k", lw=0.8,
                       label=f"set point {panel['set_point']:g}")  # fmt: skip
        if panel["y_limits"]:
            ax.set_ylim(*panel["y_limits"])
        ax.set_ylabel(panel["y_label"])
        ax.grid(alpha=0.3)
        if len(panel["series"]) > 1 or panel["set_point"] is not None:
            ax.legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel(figure["x_label"])
    fig.suptitle(figure["title"])
    fig.tight_layout()
    save_figure(fig, path)


def report_markdown(checks: list[dict[str, Any]], seconds: float) -> str:
    """The report: one row per thesis number, ours, its band and the verdict."""
    lines = [
        "# velogym reproduction of the thesis's chapter 4",
        "",
        f"Computed in {seconds:.2f} s. Figures are the PNG files beside this report.",
        "",
        "| figure | quantity | thesis | ours | band | within |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for c in checks:
        lo, hi = c["band"]
        lines.append(
            f"| {c['figure']} | {c['quantity']} | {c['thesis']} | {c['ours']:.3g} {c['unit']} "
            f"| [{lo:g}, {hi:g}] {c['unit']} | {'yes' if c['pass'] else '**no**'} |"
        )
    failed = [c for c in checks if not c["pass"]]
    lines += ["", f"{len(checks) - len(failed)} of {len(checks)} rows within their bands."]
    if failed:
        lines += [
            "",
            "Rows outside their band are explained in docs/model.md (section 'Power curves').",
        ]
    return "\n".join(lines) + "\n"


#: What ``reproduce`` writes in its folder (``velogym.output.check_folder``
#: patterns): a folder holding anything else is not replaced.
OUTPUT_FILES = ("*.png", "metrics.json", "report.md")


def reproduce(out_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """Compute everything and write the figures, metrics.json and report.md
    into ``out_dir``, all or nothing: the folder is built in a temporary
    folder next to it and renamed into place when complete (an existing
    folder, which may hold only files of a previous run, is replaced only
    then), so an error or a signal leaves the old folder or the new one.

    Raises:
        velogym.output.OutputError: (a ValueError) ``out_dir`` is not a
            folder, or holds other files.
    """
    from velogym import output

    output.check_folder("--out", out_dir, owned=OUTPUT_FILES, command="velogym reproduce")
    with output.atomic_folder("--out", out_dir, OUTPUT_FILES) as tmp:
        start = time.perf_counter()
        result = output.run_in_worker(compute)
        seconds = time.perf_counter() - start
        for figure in result["figures"]:
            draw(figure, tmp / f"{figure['id']}.png")
        metrics = {"compute_seconds": seconds, "checks": result["checks"]}
        (tmp / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n", encoding="utf-8")
        (tmp / "report.md").write_text(report_markdown(result["checks"], seconds),
                                       encoding="utf-8")  # fmt: skip
    return metrics

"""The ``rgb_array`` side view of a ride: the road around the rider and a status panel."""

from __future__ import annotations

from typing import Any

import numpy as np

BEHIND_M, AHEAD_M = 50.0, 250.0


class SideView:
    """Draws frames of 480 x 320 pixels with one reused matplotlib figure."""

    def __init__(self, width_px: int = 480, height_px: int = 320):
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.fig = Figure(figsize=(width_px / 80, height_px / 80), dpi=80)
        FigureCanvasAgg(self.fig)
        self.ax = self.fig.add_axes((0.08, 0.12, 0.9, 0.62))
        self.text = self.fig.text(0.02, 0.8, "", family="monospace", fontsize=9, va="bottom")

    def draw(self, core_env: Any, info: dict[str, Any]) -> np.ndarray:
        """The frame for the env's current state, as an (H, W, 3) uint8 array."""
        road = core_env.road_around(BEHIND_M, AHEAD_M, 121)
        d, h = road[:, 0], road[:, 1]
        here = info["distance_m"]
        rider_h = float(np.interp(here, d, h))
        ax = self.ax
        ax.clear()
        ax.fill_between(d, h, h.min() - 5.0, color="0.75")
        ax.plot(d, h, color="0.3", lw=1.5)
        span = max(h.max() - h.min(), 10.0)
        ax.plot([here], [rider_h + 0.04 * span], marker="o", ms=9, color="tab:red")
        ax.set_xlim(d[0], d[-1])
        ax.set_ylim(h.min() - 0.2 * span, h.max() + 0.4 * span)
        ax.set_xlabel("distance (m)")
        ax.set_ylabel("elevation (m)")
        self.text.set_text(
            f"t {info['time_s']:6.1f} s   v {info['speed_mps']:5.2f} m/s   "
            f"grade {100 * info['grade']:+5.1f} %\n"
            f"cadence {info['cadence_rpm']:6.1f} rpm   gear {info['gear']}   "
            f"force {info['force_fraction']:.2f}   power {info['rider_power_w']:5.0f} W"
        )
        self.fig.canvas.draw()
        return np.asarray(self.fig.canvas.buffer_rgba())[..., :3].copy()

    def close(self) -> None:
        self.fig.clear()

"""The constants of :mod:`velogym.sim.numpy_ride`, the numpy comparator: the
bike presets and cassette, the observation bounds, the info keys, and what
each Ride task version sets (:data:`VERSIONS`), written from the docs'
tables (the model, the tasks' pages, the physics step)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

G = 9.80665
#: Bike presets: bike mass kg, drag factor K_A kg/m, rolling coefficient C_r
#: (thesis Table 2-2, rolling coefficients as in docs/model.md, "Power curves").
PRESETS = {
    "roadster": (15.0, 0.3677, 0.0060),
    "sports": (11.0, 0.2451, 0.0045),
    "racing": (9.0, 0.1819, 0.0030),
    "commuting_hpv": (20.0, 0.0608, 0.0045),
    "ultimate_hpv": (15.0, 0.0290, 0.0030),
}
#: The default Shimano 11-32 cassette, gear 1 = the largest cog.
COGS = np.array([32, 28, 24, 21, 18, 15, 13, 11], dtype=float)
CRANK_M, WHEEL_M, EFFICIENCY = 0.175, 0.325, 0.95
#: v1 observation bounds (cadence, rate, speed, grade, target cadence, gear,
#: force, target power, cadence error); the gear's high bound is the cog count.
OBS_LOW = np.array([0, -300, 0, -0.5, 0, 1, 0, 0, -300], dtype=np.float32)
OBS_HIGH = np.array([300, 300, 40, 0.5, 200, len(COGS), 1, 2000, 300], dtype=np.float32)
FLOAT_INFO = ("reward_cadence", "reward_power", "reward_shift", "reward_force", "reward_stall",
              "reward_finish", "cadence_rpm", "cadence_rate_rpm_s", "cadence_error_rpm",
              "speed_mps", "grade", "rider_power_w", "wind_mps", "distance_m", "time_s",
              "force_fraction", "force_change")  # fmt: skip
INT_INFO = ("steps", "gear", "shifted_gears")
#: The info columns v2 adds (v1's env reports them too; its comparator leaves them out).
FLOAT_INFO_V2 = ("reward_shift_recency", "reward_reversal", "cost")
INT_INFO_V2 = ("shift_blocked", "target_feasible")
#: v2's shift-history bounds (time since the last shift, s; its direction) and
#: the look-ahead grades' bounds.
SHIFT_LOW = np.array([0, -1], dtype=np.float32)
SHIFT_HIGH = np.array([10, 1], dtype=np.float32)
SHIFT_CLOCK_MAX_S = 10.0
AHEAD_LOW, AHEAD_HIGH = np.float32(-0.5), np.float32(0.5)
#: Slack of the comparisons of times counted in control periods, s.
TIME_EPS_S = 1e-9


@dataclass(frozen=True)
class Version:
    """What a task version sets: the physics step, the observation and the reward."""

    #: Physics step, s.
    physics_step_s: float
    #: Fitted RK4 (v2) rather than classical RK4 (v1).
    fitted: bool
    #: Distances ahead at which the grade is observed, m.
    lookahead_m: tuple[float, ...]
    #: Observe the time since the last shift and its direction.
    shift_history: bool
    #: Costs in step-rewards (v2) rather than as shares of the step's quality (v1).
    absolute_costs: bool
    #: Cost per gear shifted.
    shift_cost: float
    #: Extra share of the shift cost right after another shift, and its decay time, s.
    shift_recency_cost: float
    #: Cost of a reversal within ``reversal_window_s``.
    reversal_cost: float
    #: Cost per unit of force change.
    force_cost: float
    shift_recency_time_s: float = 2.0
    reversal_window_s: float = 2.0
    #: A shift this soon after the previous one is chatter (the step's ``cost``), s.
    chatter_window_s: float = 1.0


#: The defaults of the Ride tasks' versions (``velogym_core::env`` table).
VERSIONS = {
    1: Version(0.01, False, (), False, False, 0.05, 0.0, 0.0, 0.2),
    2: Version(0.02, True, (10.0, 30.0, 60.0, 120.0), True, True, 5.0, 2.0, 10.0, 1.0),
}
#: Largest half phase advance of the crank ripple over a step that the fitted
#: weights are fitted to, rad, and below which they come from their series.
FITTED_PHASE_LIMIT, FITTED_SERIES_BELOW = math.pi, 1e-2


def round_half_away(x: np.ndarray) -> np.ndarray:
    """``round`` with halves away from zero (Rust's ``f64::round``; numpy's
    ``np.round`` rounds halves to even)."""
    t = np.trunc(x)
    return t + np.where(np.abs(x - t) >= 0.5, np.sign(x), 0.0)


def _profile_grades(points: Sequence[Sequence[float]]) -> tuple[np.ndarray, np.ndarray]:
    """Segment start distances and grades ``tan(asin(dh/dd))`` of a profile."""
    p = np.asarray(points, dtype=float)
    run, rise = np.diff(p[:, 0]), np.diff(p[:, 1])
    return p[:, 0], rise / np.sqrt((run - rise) * (run + rise))


def fitted_weights(half_advance: np.ndarray, dt: float, sin, cos) -> tuple[np.ndarray, np.ndarray]:
    """The fitted RK4 step's stage weights ``(end, mid)``, s, for rides whose
    2 theta advances by ``2 x`` over a step of ``dt`` s (``x`` =
    ``half_advance``, rad): those with which the nodes 0, dt/2, dt integrate
    1, cos 2 theta and sin 2 theta exactly at a steady rate, ``end = dt (x -
    sin x) / (2 x (1 - cos x))`` (``x`` capped at pi; its series ``(1 +
    x^2/30) / 6`` below 0.01), ``mid = dt / 2 - end``; ``sin`` and ``cos``
    elementwise, with ``out=``."""
    x = np.minimum(half_advance, FITTED_PHASE_LIMIT)
    with np.errstate(divide="ignore", invalid="ignore"):
        sin_x = sin(x, out=np.empty_like(x))
        exact = (x - sin_x) / (2.0 * x * (1.0 - cos(x, out=np.empty_like(x))))
    series = (1.0 + x * x / 30.0) / 6.0
    end = dt * np.where(x < FITTED_SERIES_BELOW, series, exact)
    return end, 0.5 * (dt - 2.0 * end)

"""An independent numpy implementation of the README's bicycle model ("The model").

Written from the equations (not from the Rust code) to cross-check
``velogym.simulate``: the forces of thesis eqs 2-7..2-15, the cadence of
eq 2-26, the cadence-rate filter s/(tau s + 1) of eq 3-1, and classical RK4
with fixed steps, controls held over each control period. Vectorized over a
batch of rides that share one course.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

G = 9.80665


@dataclass
class Params:
    """Per-ride parameters (arrays of shape (n,) or scalars)."""

    total_mass_kg: np.ndarray
    rider_mass_kg: np.ndarray
    drag_factor: np.ndarray
    rolling_coefficient: np.ndarray
    crank_length_m: float = 0.175
    wheel_radius_m: float = 0.325
    efficiency: float = 0.95
    tau_s: float = 1.0


def profile_grade(points: np.ndarray):
    """Grade function of a (road distance, elevation) profile: tan(asin(dh/dd))."""
    d, h = points[:, 0], points[:, 1]
    sin_theta = np.diff(h) / np.diff(d)
    tan_theta = sin_theta / np.sqrt(1.0 - sin_theta**2)

    def grade(distance, _t):
        i = np.searchsorted(d, distance, side="right") - 1
        inside = (i >= 0) & (i < len(tan_theta))
        return np.where(inside, tan_theta[np.clip(i, 0, len(tan_theta) - 1)], 0.0)

    return grade


def ramp_grade(grade: float, start_s: float, rate_per_s: float):
    """The thesis's slope subsystem: grade * clamp(rate (t - start), 0, 1)."""
    return lambda _d, t: grade * np.clip(rate_per_s * (t - start_s), 0.0, 1.0)


def cadence(p: Params, v, ratio):
    return 60.0 * v * ratio / (2.0 * np.pi * p.wheel_radius_m)


def forces(p: Params, v, theta, fraction, ratio, grade, wind):
    pedal = fraction * p.rider_mass_kg * G
    crank = 0.5 * (1.0 + np.cos(2.0 * theta)) * pedal
    propulsion = p.efficiency * p.crank_length_m / p.wheel_radius_m * ratio * crank
    air = v + wind
    aero = p.drag_factor * air * np.abs(air)
    angle = np.arctan(grade)
    slope = p.total_mass_kg * G * np.sin(angle)
    rolling = np.where(v > 0, p.rolling_coefficient * p.total_mass_kg * G * np.cos(angle), 0.0)
    return pedal, crank, propulsion, aero, slope, rolling


def derivative(p, y, t, fraction, ratio, wind, grade_fn):
    d, v, theta, lag = y
    v = np.maximum(v, 0.0)
    _, _, fp, fa, fs, fr = forces(p, v, theta, fraction, ratio, grade_fn(d, t), wind)
    return np.array(
        [
            v,
            (fp - fa - fs - fr) / p.total_mass_kg,
            v * ratio / p.wheel_radius_m,
            (cadence(p, v, ratio) - lag) / p.tau_s,
        ]
    )


def simulate(p, v0, fraction, ratio, wind, grade_fn, duration_s, control_s=0.1, dt=0.01):
    """Speed, distance, cadence and cadence rate at each control step."""
    n_control = round(duration_s / control_s)
    substeps = round(control_s / dt)
    v0 = np.asarray(v0, float)
    y = np.array([np.zeros_like(v0), v0, np.zeros_like(v0), cadence(p, v0, ratio)])
    out = {"speed_mps": [], "distance_m": [], "cadence_rpm": [], "cadence_rate_rpm_s": []}
    step = 0
    for k in range(n_control + 1):
        out["speed_mps"].append(y[1].copy())
        out["distance_m"].append(y[0].copy())
        c = cadence(p, y[1], ratio)
        out["cadence_rpm"].append(c)
        out["cadence_rate_rpm_s"].append((c - y[3]) / p.tau_s)
        if k == n_control:
            break
        for _ in range(substeps):
            t = step * dt
            args = (fraction, ratio, wind, grade_fn)
            k1 = derivative(p, y, t, *args)
            k2 = derivative(p, y + 0.5 * dt * k1, t + 0.5 * dt, *args)
            k3 = derivative(p, y + 0.5 * dt * k2, t + 0.5 * dt, *args)
            k4 = derivative(p, y + dt * k3, t + dt, *args)
            y = y + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            y[1] = np.maximum(y[1], 0.0)
            step += 1
    return {k: np.array(v) for k, v in out.items()}

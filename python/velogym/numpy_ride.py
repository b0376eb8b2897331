"""An independent numpy-vectorized implementation of the Ride-v1 dynamics.

Kept for ``velogym bench env``: the same model (thesis eqs 2-7..2-26, the
cadence-rate filter of eq 3-1), the same fixed steps (RK4 at 0.01 s inside a
0.1 s control period, the wind held for 0.1 s), random piecewise-constant
hills and Ornstein-Uhlenbeck gusts, actions as ``[force change, shift]`` in Ride-v1's Box mode, stepping N
rides at once with numpy. It is written from the equations, not from the Rust
code, and is not used by the environments themselves.
"""

from __future__ import annotations

import numpy as np

G = 9.80665
COGS = np.array([32, 28, 24, 21, 18, 15, 13, 11], dtype=float)  # gear 1 = largest
PRESETS = np.array(  # bike kg, rider kg, K_A kg/m, C_r (thesis Table 2-2)
    [[15.0, 77.0, 0.3677, 0.0060], [11.0, 75.0, 0.2451, 0.0045], [9.0, 75.0, 0.1819, 0.0030],
     [20.0, 77.0, 0.0608, 0.0045], [15.0, 75.0, 0.0290, 0.0030]]
)  # fmt: skip


class NumpyRideBatch:
    """N rides stepped together; ``step(actions)`` returns (obs, reward, done)."""

    def __init__(self, n: int, seed: int = 0, segments: int = 16,
                 control_period_s: float = 0.1, physics_step_s: float = 0.01,
                 wind_step_s: float = 0.1):  # fmt: skip
        self.n, self.rng = n, np.random.default_rng(seed)
        self.dt, self.substeps = physics_step_s, round(control_period_s / physics_step_s)
        self.wind_step_s = wind_step_s
        self.wind_steps = round(wind_step_s / physics_step_s)
        self.steps_done = 0
        preset = PRESETS[self.rng.integers(0, len(PRESETS), n)]
        self.rider_kg = self.rng.uniform(55.0, 95.0, n)
        self.mass = preset[:, 0] + self.rider_kg
        self.k_a, self.c_r = preset[:, 2], preset[:, 3]
        self.gain = 0.95 * 0.175 / 0.325
        self.front = 42.0
        self.target = self.rng.uniform(70.0, 110.0, n)
        lengths = self.rng.uniform(100.0, 400.0, (n, segments))
        self.seg_start = np.concatenate([np.zeros((n, 1)), np.cumsum(lengths, axis=1)[:, :-1]], 1)
        self.seg_grade = self.rng.uniform(-0.08, 0.08, (n, segments))
        self.gust_sigma, self.gust_tau = self.rng.uniform(0.0, 2.0, n), 3.0
        self.wind_mean = self.rng.uniform(-4.0, 4.0, n)
        self.gust = self.gust_sigma * self.rng.standard_normal(n)
        self.gear = np.full(n, 4.0)
        self.force = np.full(n, 0.3)
        self.t = 0.0
        v0 = self.rng.uniform(2.0, 8.0, n)
        # state rows: distance, speed, crank angle, cadence-filter lag
        self.y = np.stack([np.zeros(n), v0, np.zeros(n), self._cadence(v0, self._ratio())])

    def _ratio(self) -> np.ndarray:
        return COGS[self.gear.astype(int) - 1] / self.front

    @staticmethod
    def _cadence(v: np.ndarray, ratio: np.ndarray) -> np.ndarray:
        return 60.0 * v * ratio / (2.0 * np.pi * 0.325)

    def _grade(self, distance: np.ndarray) -> np.ndarray:
        index = (distance[:, None] >= self.seg_start).sum(axis=1) - 1
        return self.seg_grade[np.arange(self.n), index]

    def _derivative(self, y: np.ndarray, ratio: np.ndarray, wind: np.ndarray) -> np.ndarray:
        d, v, theta, lag = y
        v = np.maximum(v, 0.0)
        grade = self._grade(d)
        crank = 0.5 * (1.0 + np.cos(2.0 * theta)) * self.force * self.rider_kg * G
        propulsion = self.gain * ratio * crank
        air = v + wind
        secant = np.sqrt(1.0 + grade * grade)
        slope = self.mass * G * grade / secant
        rolling = np.where(v > 0.0, self.c_r * self.mass * G / secant, 0.0)
        accel = (propulsion - self.k_a * air * np.abs(air) - slope - rolling) / self.mass
        cadence = self._cadence(v, ratio)
        return np.stack([v, accel, v * ratio / 0.325, cadence - lag])  # tau = 1 s

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        actions = np.clip(actions, -1.0, 1.0)
        self.force = np.clip(self.force + actions[:, 0], 0.0, 1.0)
        self.gear = np.clip(self.gear + np.round(2.0 * actions[:, 1]), 1, len(COGS))
        ratio, dt = self._ratio(), self.dt
        decay = np.exp(-self.wind_step_s / self.gust_tau)
        for _ in range(self.substeps):
            wind = self.wind_mean + self.gust
            k1 = self._derivative(self.y, ratio, wind)
            k2 = self._derivative(self.y + 0.5 * dt * k1, ratio, wind)
            k3 = self._derivative(self.y + 0.5 * dt * k2, ratio, wind)
            k4 = self._derivative(self.y + dt * k3, ratio, wind)
            self.y = self.y + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            self.y[1] = np.maximum(self.y[1], 0.0)
            self.steps_done += 1
            if self.steps_done % self.wind_steps == 0:  # the wind is held for wind_step_s
                noise = self.rng.standard_normal(self.n)
                self.gust = self.gust * decay + self.gust_sigma * np.sqrt(1 - decay**2) * noise
            self.t += dt
        v = self.y[1]
        cadence = self._cadence(v, ratio)
        obs = np.stack([cadence, cadence - self.y[3], v, self._grade(self.y[0]), self.target,
                        self.gear, self.force, np.zeros(self.n)], axis=1).astype(np.float32)  # fmt: skip
        reward = -np.minimum(np.abs(self.target - cadence) / 20.0, 1.0)
        return obs, reward, v <= 0.0

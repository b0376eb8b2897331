"""An independent numpy implementation of a batch of ``velogym/Ride-v1`` or
``velogym/Ride-v2`` envs.

Kept for ``velogym bench env`` as the plain-numpy comparator of the native
vector env, and cross-checked against it step by step by
``tests/test_numpy_ride.py`` for both versions (same scenarios and actions,
gusts off: speed, distance, cadence, gear, reward and observation agree to
1e-9 relative). It is written from the model's equations (docs "The model"
and "The physics step"), not from the Rust code, and the environments never
use it.

What one :meth:`NumpyRideBatch.step` computes, for every ride at once (numpy
array operations only: no Python loop over rides, buffers preallocated,
``out=`` on the hot path of the integration):

- Ride's Box actions ``[a, s]``: clipped to [-1, 1], force change
  ``max_force_change * a`` (default 0.1) added to the force fraction and
  saturated to [0, 1], shift ``round(2 s)`` (halves away from zero) added to
  the gear and saturated to the cassette;
- v1: ten classical RK4 steps of 0.01 s per 0.1 s control period (thesis
  eqs 2-7..2-26 and the cadence-rate filter of eq 3-1): crank force
  ``1/2 (1 + cos 2 theta)``, drag on the air speed, slope and rolling forces
  from the grade at every RK4 stage (rolling only while moving), speed
  clamped at 0 after each step, the work done by each force integrated
  alongside;
- v2: five fitted RK4 steps of 0.02 s (``docs/integration.md``): the same
  stages with the weights that integrate the crank ripple exactly at the
  crank rate of the control period's start, the slope and rolling forces
  of a ride about to cross a profile point averaged over the road the step
  covers, and at rest the rolling resistance that holds the bicycle up to
  its moving value;
- the grade of each ride from a per-ride span of road over which it holds
  (a concatenated segment table, each ride's segment index moved forward or
  back only when a stage's distance leaves its span, which one vector
  comparison for all rides detects);
- the wind held for 0.1 s, then exact Ornstein-Uhlenbeck updates of the gusts
  and the drifting mean (its own numpy random stream: with gusts or drift
  the wind cannot match the core's, which draws from xoshiro256++);
- v1: the observation (9 float32 values clipped into their bounds) and the
  reward (cadence and power quality in [0, 1] less the shift and force
  costs as shares of it); v2: the observation with the time since the last
  shift, its direction and the grade 10, 30, 60 and 120 m ahead (15
  values), the reward with absolute costs (shift 5 a gear, twice that again
  decaying with 2 s after the previous shift, a reversal within 2 s 10
  more, the force change 1), the step's constrained-RL ``cost`` (chatter
  within 1 s, reversal) and ``target_feasible`` (some gear holds the target
  cadence at that grade and wind with at most full force);
- the course-end credit, termination (course end, stall) and truncation
  (6000 steps), the info columns of ``VectorEnv.step`` and next-step
  autoreset.

Left out, compared with the native env's step: the episode statistics other
than the return (cadence-error sums, chatter counts, failure flags), the
``_key`` masks and end reasons of the info dict, input validation, the
minimum dwell (off in both versions' defaults), and new random episodes at
an autoreset (a ride restarts its own scenario). v1 leaves out v2's info
columns (``reward_shift_recency``, ``reward_reversal``, ``cost``,
``shift_blocked``, ``target_feasible``), as it did before v2 existed.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from velogym.sim.numpy_ride_tables import (
    AHEAD_HIGH,
    AHEAD_LOW,
    COGS,
    CRANK_M,
    EFFICIENCY,
    FLOAT_INFO,
    FLOAT_INFO_V2,
    INT_INFO,
    INT_INFO_V2,
    OBS_HIGH,
    OBS_LOW,
    PRESETS,
    SHIFT_CLOCK_MAX_S,
    SHIFT_HIGH,
    SHIFT_LOW,
    TIME_EPS_S,
    VERSIONS,
    WHEEL_M,
    G,
    Version,
    _profile_grades,
    fitted_weights,
    round_half_away,
)

__all__ = [
    "COGS", "CRANK_M", "EFFICIENCY", "FLOAT_INFO", "FLOAT_INFO_V2", "INT_INFO", "INT_INFO_V2",
    "OBS_HIGH", "OBS_LOW", "PRESETS", "VERSIONS", "WHEEL_M", "G", "NumpyRideBatch", "Version",
    "round_half_away",
]  # fmt: skip


class NumpyRideBatch:
    """N Ride envs of task ``version`` (1 or 2) stepped together;
    ``step(actions)`` returns ``(obs, reward, terminated, truncated, info)``
    as ``VectorEnv.step``.

    ``scenarios`` are complete reset options, one per ride, in the form
    ``VectorEnv.replay_options`` gives them (a ``profile`` or ``constant``
    course, the wind, rider mass, targets, preset, chainring, start speed,
    gear and force fraction). ``seed`` seeds the wind's random stream.
    ``physics_step_s`` (None: the version's) replaces the step; ``cos`` and
    ``sin`` are the elementwise functions used (``cos(x, out=...)`` for the
    crank force; both on the fitted weights' phase advances).
    """

    def __init__(self, scenarios: Sequence[Mapping[str, Any]], *, version: int = 1,
                 seed: int = 0, max_force_change: float = 0.1, max_episode_steps: int = 6000,
                 control_period_s: float = 0.1, physics_step_s: float | None = None,
                 wind_step_s: float = 0.1, cadence_filter_tau_s: float = 1.0,
                 cos=np.cos, sin=np.sin):  # fmt: skip
        if version not in VERSIONS:
            raise ValueError(f"version = {version!r} is not one of {sorted(VERSIONS)}")
        v = self.version = VERSIONS[version]
        n = self.n = len(scenarios)
        self.rng = np.random.default_rng(seed)
        self.cos, self.sin = cos, sin
        if physics_step_s is None:
            physics_step_s = v.physics_step_s
        self.dt = physics_step_s
        self.substeps = round(control_period_s / physics_step_s)
        self.wind_substeps = round(wind_step_s / physics_step_s)
        self.control_period_s, self.tau = control_period_s, cadence_filter_tau_s
        self.max_force_change, self.max_episode_steps = max_force_change, max_episode_steps
        self.stall_speed_mps, self.stall_time_s = 0.5, 5.0
        self.cadence_scale, self.w_power, self.power_scale = 20.0, 0.5, 1.0
        self.shift_cost, self.force_cost = v.shift_cost, v.force_cost
        # exp(-t / shift_recency_time_s) at every time t = k control periods
        # an episode can hold, from the C library's exp (the core's).
        self.recency_decay = np.array([math.exp(-(float(k) * control_period_s)
                                                / v.shift_recency_time_s)
                                       for k in range(max_episode_steps + 1)])  # fmt: skip

        col = {k: np.array([float(s[k]) for s in scenarios]) for k in (
            "rider_mass_kg", "target_cadence_rpm", "target_power_w", "initial_speed_mps",
            "gear", "force_fraction", "front_teeth")}  # fmt: skip
        bike = np.array([PRESETS[s["preset"]] for s in scenarios]).reshape(n, 3)
        self.target_cadence, self.target_power = col["target_cadence_rpm"], col["target_power_w"]
        self.v0, self.gear0, self.f0 = col["initial_speed_mps"], col["gear"], col["force_fraction"]
        self.front = col["front_teeth"]
        self.rider_weight = col["rider_mass_kg"] * G
        total_mass = bike[:, 0] + col["rider_mass_kg"]
        self.weight = total_mass * G
        self.inv_mass = 1.0 / total_mass
        self.drag, self.c_r = bike[:, 1], bike[:, 2]
        self.gain = EFFICIENCY * CRANK_M / WHEEL_M

        wind = [s.get("wind") or {} for s in scenarios]
        self.wind_mean = np.array([w.get("mean_mps", 0.0) for w in wind], dtype=float)
        self.wind_max = np.array([w.get("max_abs_mps") or np.inf for w in wind], dtype=float)
        ou = []
        for key in ("gust", "drift"):
            sigma = np.array([w.get(f"{key}_sigma_mps", 0.0) for w in wind], dtype=float)
            tau = np.array([w.get(f"{key}_tau_s", 3.0 if key == "gust" else 600.0)
                            for w in wind], dtype=float)  # fmt: skip
            em = np.expm1(-wind_step_s / tau)
            ou.append((sigma, 1.0 + em, sigma * np.sqrt(-em * (2.0 + em))))
        (self.gust_sigma, self.gust_decay, self.gust_spread), \
            (self.drift_sigma, self.drift_decay, self.drift_spread) = ou  # fmt: skip

        # The concatenated segment table: per ride, the road before 0, the
        # profile's segments and the road from its end (grade 0 outside).
        starts, grades, first, length = [], [], np.empty(n, np.int64), np.full(n, np.inf)
        for i, s in enumerate(scenarios):
            course = s["course"]
            first[i] = sum(len(g) for g in grades)
            if course["kind"] == "constant":
                starts.append(np.array([-np.inf]))
                grades.append(np.array([float(course["grade"])]))
            elif course["kind"] == "profile":
                d, g = _profile_grades(course["points"])
                starts.append(np.concatenate([[-np.inf], d]))
                grades.append(np.concatenate([[0.0], g, [0.0]]))
                first[i] += 1
                length[i] = d[-1]
            else:
                raise ValueError(f"scenarios[{i}].course.kind = {course['kind']!r}: only "
                                 "'profile' and 'constant' courses are modelled")  # fmt: skip
        counts = np.array([len(g) for g in grades])
        owner = np.repeat(np.arange(n), counts)
        self.seg_from = np.concatenate(starts)
        self.seg_to = np.concatenate([np.append(s[1:], np.inf) for s in starts])
        self.seg_grade = np.concatenate(grades)
        cos_angle = 1.0 / np.sqrt(1.0 + self.seg_grade * self.seg_grade)
        self.seg_slope = self.weight[owner] * self.seg_grade * cos_angle
        self.seg_rolling = self.c_r[owner] * self.weight[owner] * cos_angle
        self.first_segment, self.length = first, length

        # Buffers. State rows: distance, speed, crank angle, cadence-filter
        # state, then the work of propulsion, drag, slope and rolling.
        self.y = np.zeros((8, n))
        self.stage, self.next, self.scaled = np.zeros((8, n)), np.zeros((8, n)), np.zeros((8, n))
        self.k = np.zeros((8, n))
        # The stage weights of k1 and k4 (end) and of k2 and k3 (mid), s: per
        # ride for the fitted step (set at each control period's start).
        self.w_end: float | np.ndarray = physics_step_s / 6.0
        self.w_mid: float | np.ndarray = physics_step_s / 3.0
        # Forces: propulsion, drag, slope (the span's), rolling.
        self.forces = np.zeros((4, n))
        self.span_from, self.span_to = np.full(n, np.inf), np.full(n, -np.inf)
        self.segment = first.copy()
        self.rolling_moving = np.zeros(n)
        self.t1, self.t2, self.m1, self.m2 = (
            np.zeros(n),
            np.zeros(n),
            np.zeros(n, bool),
            np.zeros(n, bool),
        )
        self.half_propulsion, self.crank_rate, self.cadence_rate = (
            np.zeros(n),
            np.zeros(n),
            np.zeros(n),
        )
        self.ratio = np.zeros(n)
        self.gear, self.force = np.zeros(n), np.zeros(n)
        self.gust, self.drift, self.wind = np.zeros(n), np.zeros(n), np.zeros(n)
        self.steps, self.stall_steps, self.physics_steps = (np.zeros(n, np.int64) for _ in range(3))
        self.to_wind = np.zeros(n, np.int64)
        self.return_sum = np.zeros(n)
        self.needs_reset = np.zeros(n, bool)
        # v2's shift history: the step of the last shift (-1: none), its
        # direction and its time, s (NaN: none; for chatter).
        self.last_shift_step = np.full(n, -1, np.int64)
        self.last_shift_dir = np.zeros(n, np.int64)
        self.last_shift_time = np.full(n, np.nan)
        self.obs_dim = 9 + 2 * v.shift_history + len(v.lookahead_m)
        lows, highs = [OBS_LOW], [OBS_HIGH]
        if v.shift_history:
            lows.append(SHIFT_LOW)
            highs.append(SHIFT_HIGH)
        lows.append(np.full(len(v.lookahead_m), AHEAD_LOW))
        highs.append(np.full(len(v.lookahead_m), AHEAD_HIGH))
        self.obs_low, self.obs_high = np.concatenate(lows), np.concatenate(highs)
        # Every gear's ratio and the speed at which it holds the target
        # cadence, per ride (the feasibility oracle's), and the full-force
        # propulsion per unit ratio, N.
        self.all_ratios = COGS[:, None] / self.front
        self.target_speeds = self.target_cadence / (60.0 / (2 * np.pi) * 1.0 * self.all_ratios
                                                    / WHEEL_M)  # fmt: skip
        self.full_per_ratio = self.gain * 0.5 * 1.0 * self.rider_weight
        self._restart(np.arange(n))

    # -- episodes ---------------------------------------------------------
    def _restart(self, rides: np.ndarray) -> None:
        """Starts rides ``rides`` at distance 0 on their scenarios."""
        self.gear[rides], self.force[rides] = self.gear0[rides], self.f0[rides]
        ratio = COGS[self.gear[rides].astype(np.int64) - 1] / self.front[rides]
        self.y[:, rides] = 0.0
        self.y[1, rides] = self.v0[rides]
        self.y[3, rides] = 60.0 / (2 * np.pi) * self.v0[rides] * ratio / WHEEL_M
        self.span_from[rides], self.span_to[rides] = np.inf, -np.inf
        self.segment[rides] = self.first_segment[rides]
        self.steps[rides] = self.stall_steps[rides] = self.physics_steps[rides] = 0
        self.to_wind[rides] = self.wind_substeps
        self.return_sum[rides] = 0.0
        self.last_shift_step[rides], self.last_shift_dir[rides] = -1, 0
        self.last_shift_time[rides] = np.nan
        k = len(rides)
        self.gust[rides] = self.gust_sigma[rides] * self.rng.standard_normal(k)
        self.drift[rides] = self.drift_sigma[rides] * self.rng.standard_normal(k)
        self._set_wind()

    def _set_wind(self) -> None:
        np.add(self.wind_mean, self.drift, out=self.wind)
        self.wind += self.gust
        np.clip(self.wind, -self.wind_max, self.wind_max, out=self.wind)

    def reset(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Every ride back at the start of its scenario: ``(obs, info)``."""
        self._restart(np.arange(self.n))
        self.needs_reset[:] = False
        self._set_controls()
        obs, *_, info = self._observe(np.zeros(self.n, np.int64), np.zeros(self.n), ended=False)
        return obs, info

    # -- dynamics ---------------------------------------------------------
    def _set_controls(self) -> None:
        """The per-ride constants of a control period (gear and force held)."""
        np.take(COGS, self.gear.astype(np.int64) - 1, out=self.ratio)
        self.ratio /= self.front
        np.divide(self.ratio, WHEEL_M, out=self.crank_rate)
        np.multiply(self.crank_rate, 60.0 / (2 * np.pi), out=self.cadence_rate)
        np.multiply(self.force, self.rider_weight, out=self.t1)  # pedal force
        np.multiply(self.ratio, 0.5 * self.gain, out=self.half_propulsion)
        self.half_propulsion *= self.t1

    def _update_spans(self, d: np.ndarray) -> None:
        """Slope and rolling forces of the grade at distances ``d``: only the
        rides whose distance left the span of their segment look theirs up."""
        np.greater_equal(d, self.span_from, out=self.m1)
        np.less(d, self.span_to, out=self.m2)
        self.m1 &= self.m2
        if self.m1.all():
            return
        self._look_up(np.flatnonzero(~self.m1), d)

    def _segments(self, dist: np.ndarray, seg: np.ndarray) -> np.ndarray:
        """The segments holding distances ``dist``, searched from ``seg``
        (changed in place: a few segments at most per stage)."""
        while True:
            ahead, behind = dist >= self.seg_to[seg], dist < self.seg_from[seg]
            if not (ahead.any() or behind.any()):
                return seg
            seg += ahead
            seg -= behind

    def _look_up(self, rides: np.ndarray, d: np.ndarray) -> None:
        """Sets the span, slope and rolling force of rides ``rides`` to their
        segment's at distances ``d[rides]``."""
        seg = self._segments(d[rides], self.segment[rides])
        self.segment[rides] = seg
        self.span_from[rides], self.span_to[rides] = self.seg_from[seg], self.seg_to[seg]
        self.forces[2, rides] = self.seg_slope[seg]
        self.rolling_moving[rides] = self.seg_rolling[seg]

    def _average_spans(self) -> np.ndarray | None:
        """Before a fitted step: the slope and rolling forces of the rides that
        will cross into another segment within the step (by the estimate
        ``d + v dt``) averaged over the road the step covers, each segment's
        weighted by its length there, and their spans made to hold for the
        step; returns those rides (None if none). The others look their
        segment up as at any stage."""
        d, t = self.y[0], self.t1
        np.maximum(self.y[1], 0.0, out=t)
        t *= self.dt
        t += d  # where the step ends, about
        np.greater_equal(d, self.span_from, out=self.m1)
        np.less(t, self.span_to, out=self.m2)
        self.m1 &= self.m2
        if self.m1.all():
            return None
        rides = np.flatnonzero(~self.m1)
        self._look_up(rides, d)
        crossing = t[rides] >= self.span_to[rides]
        if not crossing.any():
            return None
        rides = rides[crossing]
        start, end = d[rides], t[rides]
        seg = self.segment[rides].copy()
        at, slope, rolling = start.copy(), np.zeros(len(rides)), np.zeros(len(rides))
        live = np.arange(len(rides))
        while live.size:
            s = seg[live]
            upto = np.minimum(self.seg_to[s], end[live])
            length = upto - at[live]
            slope[live] += length * self.seg_slope[s]
            rolling[live] += length * self.seg_rolling[s]
            at[live] = upto
            live = live[upto < end[live]]
            seg[live] = self._segments(at[live], seg[live])
        covered = at - start
        self.forces[2, rides] = slope / covered
        self.rolling_moving[rides] = rolling / covered
        self.span_from[rides], self.span_to[rides] = -np.inf, np.inf
        return rides

    def _fit_weights(self) -> None:
        """The fitted step's stage weights of every ride at its crank rate now
        (the control period's start; :func:`fitted_weights`)."""
        advance = self.crank_rate * np.maximum(self.y[1], 0.0) * self.dt
        self.w_end, self.w_mid = fitted_weights(advance, self.dt, self.sin, self.cos)

    def _derivative(self, s: np.ndarray, out: np.ndarray) -> None:
        """Time derivative of the state ``s`` into ``out`` (grade already set).
        At rest the rolling resistance is 0 (v1), or (fitted, v2) the force
        that holds the bicycle up to its moving value, ``clamp(F_p - F_a -
        F_s, 0, F_r)``."""
        v, f, t1, t2 = out[0], self.forces, self.t1, self.t2
        np.maximum(s[1], 0.0, out=v)
        np.multiply(s[2], 2.0, out=t1)
        self.cos(t1, out=t1)
        np.add(1.0, t1, out=t1)
        np.multiply(self.half_propulsion, t1, out=f[0])
        np.add(v, self.wind, out=t1)  # air speed
        np.abs(t1, out=t2)
        np.multiply(self.drag, t1, out=f[1])
        f[1] *= t2
        np.copyto(f[3], self.rolling_moving)
        np.less_equal(v, 0.0, out=self.m1)
        np.subtract(f[0], f[1], out=t1)
        t1 -= f[2]
        if self.m1.any():
            if self.version.fitted:  # static friction at rest
                np.maximum(t1, 0.0, out=t2)
                np.minimum(t2, self.rolling_moving, out=t2)
                np.copyto(f[3], t2, where=self.m1)
            else:  # no rolling resistance at rest
                np.copyto(f[3], 0.0, where=self.m1)
        t1 -= f[3]
        np.multiply(t1, self.inv_mass, out=out[1])
        np.multiply(v, self.crank_rate, out=out[2])
        np.multiply(v, self.cadence_rate, out=out[3])
        out[3] -= s[3]
        out[3] *= 1.0 / self.tau
        np.multiply(f, v, out=out[4:])

    def _rk4_step(self) -> None:
        """One RK4 step of every ride, classical (v1) or fitted (v2), stages
        in the core's order of operations; the work rows are not needed at
        the stages."""
        y, stage, nxt, k, sc, dt = self.y, self.stage, self.next, self.k, self.scaled, self.dt
        averaged = self._average_spans() if self.version.fitted else None
        self._update_spans(y[0])
        self._derivative(y, k)
        end, mid = self.w_end, self.w_mid
        np.multiply(k, end, out=sc)
        np.add(y, sc, out=nxt)
        for h_stage, h_next in ((0.5 * dt, mid), (0.5 * dt, mid), (dt, end)):
            np.multiply(k[:4], h_stage, out=sc[:4])
            np.add(y[:4], sc[:4], out=stage[:4])
            self._update_spans(stage[0])
            self._derivative(stage, k)
            np.multiply(k, h_next, out=sc)
            nxt += sc
        if averaged is not None:  # looked up afresh at the next step
            self.span_from[averaged], self.span_to[averaged] = np.inf, -np.inf
        np.maximum(nxt[1], 0.0, out=nxt[1])
        np.abs(nxt[3], out=self.t1)
        np.less(self.t1, 1e-200, out=self.m1)
        np.copyto(nxt[3], 0.0, where=self.m1)  # the core's flush of a decayed filter state
        self.y, self.next = nxt, y

    def _advance_wind(self) -> None:
        self.to_wind -= 1
        due = self.to_wind <= 0
        if not due.any():
            return
        self.to_wind[due] = self.wind_substeps
        if due.all():
            noise = self.rng.standard_normal((2, self.n))
            self.gust *= self.gust_decay
            self.gust += self.gust_spread * noise[0]
            self.drift *= self.drift_decay
            self.drift += self.drift_spread * noise[1]
        else:
            noise = self.rng.standard_normal((2, int(due.sum())))
            self.gust[due] = (
                self.gust[due] * self.gust_decay[due] + self.gust_spread[due] * noise[0]
            )
            self.drift[due] = (self.drift[due] * self.drift_decay[due]
                               + self.drift_spread[due] * noise[1])  # fmt: skip
        self._set_wind()

    # -- the env step -----------------------------------------------------
    def step(self, actions: np.ndarray):
        """One control period of every ride with Box actions ``(n, 2)``."""
        a = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
        old_gear, old_f = self.gear.copy(), self.force.copy()
        np.clip(old_gear + round_half_away(2.0 * a[:, 1]), 1, len(COGS), out=self.gear)
        np.clip(old_f + self.max_force_change * a[:, 0], 0.0, 1.0, out=self.force)
        self._set_controls()
        if self.version.fitted:
            self._fit_weights()
        for _ in range(self.substeps):
            self._rk4_step()
            self._advance_wind()
        self.physics_steps += self.substeps
        self.steps += 1
        shifted = (self.gear - old_gear).astype(np.int64)
        out = self._observe(shifted, self.force - old_f, ended=True)
        if self.needs_reset.any():
            # Next-step autoreset: these rides start their scenario again and
            # report the reset (their action ignored, reward 0).
            rides = np.flatnonzero(self.needs_reset)
            self._restart(rides)
            self._set_controls()
            fresh = self._observe(np.zeros(self.n, np.int64), np.zeros(self.n), ended=False)
            for mine, theirs in zip(out[:4], fresh[:4], strict=True):
                mine[rides] = theirs[rides]
            for key, value in out[4].items():
                value[rides] = fresh[4][key][rides]
        obs, reward, terminated, truncated, info = out
        self.needs_reset = terminated | truncated
        return obs, reward, terminated, truncated, info

    def _observe(self, shifted: np.ndarray, df: np.ndarray, ended: bool):
        """Observation, reward, flags and info of the current state; with
        ``ended``, the step's episode bookkeeping (stall, course end, time
        limit, course-end credit, v2's shift history) too."""
        ver = self.version
        v, d, lag, f = self.y[1].copy(), self.y[0].copy(), self.y[3], self.force.copy()
        n = self.n
        self._update_spans(d)
        grade = self.seg_grade[self.segment]
        cadence = 60.0 / (2 * np.pi) * v * self.ratio / WHEEL_M
        rate = (cadence - lag) / self.tau
        error = self.target_cadence - cadence
        omega = v * self.ratio / WHEEL_M
        power = 0.5 * f * self.rider_weight * CRANK_M * omega
        q_c = 1.0 - np.minimum(np.abs(error) / self.cadence_scale, 1.0)
        rel = np.abs(power - self.target_power) / (self.power_scale * self.target_power)
        q_p = 1.0 - np.minimum(rel, 1.0)
        weights = 1.0 + self.w_power
        cadence_share, power_share = q_c / weights, self.w_power * q_p / weights
        quality = cadence_share + power_share
        shift_cost = self.shift_cost * np.abs(shifted)
        force_cost = self.force_cost * np.minimum(np.abs(df), 1.0)
        zeros = np.zeros(n)
        time_s = self.physics_steps * self.dt
        if ver.absolute_costs:
            # The shift against the previous one (the history before this step).
            previous = (shifted != 0) & (self.last_shift_step >= 0)
            since = np.where(previous, self.steps - self.last_shift_step, 0)
            recency = np.where(previous, ver.shift_recency_cost * self.recency_decay[since], 0.0)
            reversal = (previous & (self.last_shift_dir * shifted < 0)
                        & (since * self.control_period_s
                           <= ver.reversal_window_s + TIME_EPS_S))  # fmt: skip
            recency_cost = shift_cost * recency
            reversal_cost = np.where(reversal, ver.reversal_cost, 0.0)
            reward = quality - shift_cost - recency_cost - reversal_cost - force_cost
            terms = [cadence_share, power_share, 0.0 - shift_cost, 0.0 - force_cost,
                     0.0 - recency_cost, 0.0 - reversal_cost]  # fmt: skip
            chatter = (shifted != 0) & (time_s - self.last_shift_time < ver.chatter_window_s)
            cost = chatter.astype(float) + reversal
        else:
            reward = quality * (1.0 - shift_cost - force_cost)
            terms = [cadence_share, power_share, -quality * shift_cost, -quality * force_cost]
        finish = zeros.copy()
        if ended:
            slow = (v < self.stall_speed_mps) & (grade > 0.0)
            self.stall_steps = np.where(slow, self.stall_steps + 1, 0)
            stalled = self.stall_steps * self.control_period_s > self.stall_time_s
            course_end = d >= self.length
            truncated = ~course_end & ~stalled & (self.steps >= self.max_episode_steps)
            terminated = course_end | stalled
            self.return_sum += reward
            left = np.maximum(self.max_episode_steps - self.steps, 0)
            credit = np.maximum(self.return_sum / np.maximum(self.steps, 1), 0.0) * left
            finish = np.where(course_end, credit, 0.0)
            reward = reward + finish
            self.return_sum += finish
            if ver.shift_history:
                moved = shifted != 0
                self.last_shift_step[moved] = self.steps[moved]
                self.last_shift_dir[moved] = np.sign(shifted[moved])
                self.last_shift_time[moved] = time_s[moved]
        else:  # a reset: no reward
            reward, terms = zeros.copy(), [zeros.copy() for _ in terms]
            terminated, truncated = np.zeros(n, bool), np.zeros(n, bool)
            if ver.absolute_costs:
                cost = zeros.copy()
        obs = np.empty((n, self.obs_dim), np.float32)
        for j, x in enumerate((cadence, rate, v, grade, self.target_cadence, self.gear, f,
                               self.target_power, error)):  # fmt: skip
            obs[:, j] = x
        column = 9
        if ver.shift_history:
            has = self.last_shift_step >= 0
            since_s = (self.steps - np.where(has, self.last_shift_step, 0)) * self.control_period_s
            obs[:, 9] = np.where(has, np.minimum(since_s, SHIFT_CLOCK_MAX_S), SHIFT_CLOCK_MAX_S)
            obs[:, 10] = self.last_shift_dir
            column = 11
        seg = self.segment.copy()
        for ahead in ver.lookahead_m:  # nearest first: each search starts where the last ended
            at = d + ahead
            seg = self._segments(at, seg)
            obs[:, column] = self.seg_grade[seg]
            column += 1
        np.clip(obs, self.obs_low, self.obs_high, out=obs)
        info = {
            "reward_cadence": terms[0], "reward_power": terms[1],
            "reward_shift": terms[2], "reward_force": terms[3], "reward_stall": zeros,
            "reward_finish": finish, "cadence_rpm": cadence,
            "cadence_rate_rpm_s": rate, "cadence_error_rpm": error, "speed_mps": v,
            "grade": grade, "rider_power_w": power, "wind_mps": self.wind.copy(),
            "distance_m": d, "time_s": time_s, "force_fraction": f,
            "force_change": df, "steps": self.steps.copy(),
            "gear": self.gear.astype(np.int64), "shifted_gears": shifted,
        }  # fmt: skip
        if ver.absolute_costs:
            info["reward_shift_recency"], info["reward_reversal"] = terms[4], terms[5]
            info["cost"] = cost
            info["shift_blocked"] = np.zeros(n, np.int64)
            info["target_feasible"] = self._feasible(grade).astype(np.int64)
        return obs, reward, terminated, truncated, info

    def _feasible(self, grade: np.ndarray) -> np.ndarray:
        """Whether some gear holds each ride's target cadence in steady state
        on ``grade`` in its wind with a force fraction in [0, 1]: the
        resistance at the speed of the target in that gear lies between no
        propulsion and full force's."""
        secant = np.sqrt(1.0 + grade * grade)
        slope = self.weight * grade / secant
        rolling = self.c_r * self.weight / secant
        v = self.target_speeds
        air = v + self.wind
        needed = self.drag * air * np.abs(air) + slope + np.where(v > 0.0, rolling, 0.0)
        holds = (needed >= 0.0) & (needed <= self.full_per_ratio * self.all_ratios)
        return holds.any(axis=0)

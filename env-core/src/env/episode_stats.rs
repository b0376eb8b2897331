//! Episode statistics: what an evaluation reports of one episode, gathered
//! step by step in the core (for single envs and batches alike).
//!
//! | key | unit | meaning |
//! | --- | --- | --- |
//! | `return` | — | sum of the rewards, the course-end credit included |
//! | `length` | steps | control steps done |
//! | `duration_s` | s | simulated time |
//! | `distance_m` | m | distance ridden |
//! | `mean_abs_cadence_error_rpm` | rpm | mean of `|target − cadence|` over the steps |
//! | `rms_cadence_error_rpm` | rpm | its root mean square |
//! | `within_5rpm_fraction` | 1 | share of steps with `|error| ≤ 5 rpm` |
//! | `shifts` | — | steps with a gear change |
//! | `shifts_per_min` | 1/min | `shifts` per minute of ride |
//! | `chatter_shifts` | — | shifts less than `chatter_window_s` (1 s) after the previous one |
//! | `full_force_fraction` | 1 | share of steps at the force ceiling (1, or the rider model's cap in Shift) |
//! | `mean_rider_power_w` | W | mean cycle-averaged crank power |
//! | `energy_j` | J | rider work, `Σ P dt` |
//! | `completion_time_s` | s | time at the course's end; NaN if the ride did not reach it |
//! | `stalled` | 0/1 | the episode ended by stalling |
//! | `fail_cadence` | 0/1 | `|error| > fail_cadence_band_rpm` (15) for longer than `fail_cadence_time_s` (10 s) in a row |
//! | `fail_chatter` | 0/1 | `fail_chatter_shifts` (3) shifts within `fail_chatter_window_s` (2 s) |
//! | `fail_force_saturated` | 0/1 | at the force ceiling for longer than `fail_force_time_s` (30 s) in a row |
//! | `fail_any` | 0/1 | any of the four above |
//! | `force_variation_per_s` | 1/s | total variation of the force fraction, `Σ |f_k − f_{k−1}|` over the steps (whoever sets it), per second of ride |
//! | `reversals` | — | shifts in the direction opposite to the previous shift, at most `reversal_window_s` (2 s) after it |
//! | `shifts_per_km` | 1/km | `shifts` per km ridden (NaN before the first metre) |
//! | `shortest_shift_interval_s` | s | shortest time between two consecutive shifts (NaN with fewer than 2 shifts) |
//! | `median_shift_interval_s` | s | their median (the mean of the middle two for an even count) |
//! | `chatter_per_hour` | 1/h | `chatter_shifts` per hour of ride |
//! | `infeasible_fraction` | 1 | share of steps at which nobody could have held the target cadence ([`super::reachable::target_holdable`]) |
//! | `fail_cadence_feasible` | 0/1 | as `fail_cadence`, counting only steps where the target could be held: an infeasible step ends the run |
//! | `fail_force_saturated_feasible` | 0/1 | as `fail_force_saturated`, counting only feasible steps |
//! | `fail_any_feasible` | 0/1 | a stall on a feasible step, `fail_cadence_feasible`, `fail_chatter` or `fail_force_saturated_feasible` |
//! | `mean_abs_cadence_error_feasible_rpm` | rpm | mean of `|target − cadence|` over the steps where the target could be held (NaN if none): the error a controller is answerable for |
//!
//! The cadence error is sampled at the end of each control step, as the
//! reward's. A shift at step k happens at time `k · control_period_s`.
//! The keys after `fail_any` came with the v2 tasks; they are computed for
//! v1 episodes too (nothing about a v1 episode changes).

use crate::check::RangeError;
use serde::{Deserialize, Serialize};

use super::error::{check_range, EnvError};
use super::reward::DEFAULT_REVERSAL_WINDOW_S;
use super::shift_history::ShiftContext;

/// Thresholds of the statistics and failure kinds (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StatsConfig {
    /// A shift less than this after the previous one is chatter, s, in
    /// [0, 600]. Default 1.
    pub chatter_window_s: f64,
    /// Cadence band whose leaving counts toward `fail_cadence`, rpm, in
    /// [0, 300]. Default 15.
    pub fail_cadence_band_rpm: f64,
    /// Longest time out of that band before `fail_cadence`, s, in [0, 1e5].
    /// Default 10.
    pub fail_cadence_time_s: f64,
    /// Shifts within `fail_chatter_window_s` that make `fail_chatter`, in
    /// 2..=8. Default 3.
    pub fail_chatter_shifts: u32,
    /// Window for `fail_chatter`, s, in [0, 600]. Default 2.
    pub fail_chatter_window_s: f64,
    /// Longest time at the force ceiling before `fail_force_saturated`, s,
    /// in [0, 1e5]. Default 30.
    pub fail_force_time_s: f64,
    /// A shift opposite to the previous one at most this long after it is
    /// a reversal, s, in [0, 600]. Default 2.
    pub reversal_window_s: f64,
}

impl Default for StatsConfig {
    fn default() -> Self {
        StatsConfig {
            chatter_window_s: 1.0,
            fail_cadence_band_rpm: 15.0,
            fail_cadence_time_s: 10.0,
            fail_chatter_shifts: 3,
            fail_chatter_window_s: 2.0,
            fail_force_time_s: 30.0,
            reversal_window_s: DEFAULT_REVERSAL_WINDOW_S,
        }
    }
}

/// The band of `within_5rpm_fraction`, rpm.
pub const WITHIN_RPM: f64 = 5.0;

/// Most shifts `fail_chatter` looks back on.
const MAX_CHATTER_SHIFTS: usize = 8;

impl StatsConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), EnvError> {
        check_range(
            "stats.chatter_window_s",
            self.chatter_window_s,
            0.0,
            600.0,
            "[0, 600] s",
        )?;
        check_range(
            "stats.fail_cadence_band_rpm",
            self.fail_cadence_band_rpm,
            0.0,
            300.0,
            "[0, 300] rpm",
        )?;
        check_range(
            "stats.fail_cadence_time_s",
            self.fail_cadence_time_s,
            0.0,
            1e5,
            "[0, 1e5] s",
        )?;
        if !(2..=MAX_CHATTER_SHIFTS as u32).contains(&self.fail_chatter_shifts) {
            return Err(EnvError::from(RangeError::new(
                "stats.fail_chatter_shifts",
                f64::from(self.fail_chatter_shifts),
                format!("2..={MAX_CHATTER_SHIFTS}"),
            )));
        }
        check_range(
            "stats.fail_chatter_window_s",
            self.fail_chatter_window_s,
            0.0,
            600.0,
            "[0, 600] s",
        )?;
        check_range(
            "stats.fail_force_time_s",
            self.fail_force_time_s,
            0.0,
            1e5,
            "[0, 1e5] s",
        )?;
        check_range(
            "stats.reversal_window_s",
            self.reversal_window_s,
            0.0,
            600.0,
            "[0, 600] s",
        )?;
        Ok(())
    }
}

/// One step as the statistics see it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct StepSample {
    pub reward: f64,
    pub cadence_error_rpm: f64,
    /// The step's shift relative to the previous one; `None` for no shift.
    pub shift: Option<ShiftContext>,
    /// `|f_k − f_{k−1}|`, the force fraction's change over the step.
    pub force_change_abs: f64,
    /// Whether the target cadence could be held at the step's end.
    pub feasible: bool,
    pub at_force_ceiling: bool,
    pub rider_power_w: f64,
    pub time_s: f64,
    pub distance_m: f64,
}

/// What [`EpisodeStats::record`] counted of a step's shift.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct ShiftEvents {
    /// The shift was chatter (less than `chatter_window_s` after the previous).
    pub chatter: bool,
    /// The shift was a reversal.
    pub reversal: bool,
}

/// The running statistics of one episode (module docs).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EpisodeStats {
    steps: u64,
    return_sum: f64,
    duration_s: f64,
    distance_m: f64,
    abs_error_sum: f64,
    sq_error_sum: f64,
    within_steps: u64,
    shifts: u64,
    chatter_shifts: u64,
    /// Times of the last shifts.
    recent_shifts: RecentShifts,
    full_force_steps: u64,
    power_sum_w: f64,
    energy_j: f64,
    completion_time_s: Option<f64>,
    stalled: bool,
    out_of_band_s: f64,
    saturated_s: f64,
    fail_cadence: bool,
    fail_chatter: bool,
    fail_force_saturated: bool,
    force_variation: f64,
    reversals: u64,
    /// Times between consecutive shifts, s, in order.
    shift_intervals_s: Vec<f64>,
    infeasible_steps: u64,
    /// `Σ |e|` over the feasible steps, rpm.
    feasible_abs_error_sum: f64,
    feasible_out_of_band_s: f64,
    feasible_saturated_s: f64,
    fail_cadence_feasible: bool,
    fail_force_saturated_feasible: bool,
    /// Whether the last step was feasible (a stall there is a feasible failure).
    last_feasible: bool,
}

/// A ring of the times of the last [`MAX_CHATTER_SHIFTS`] shifts, s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
struct RecentShifts {
    times: [f64; MAX_CHATTER_SHIFTS],
    head: usize,
    len: usize,
}

impl Default for RecentShifts {
    fn default() -> Self {
        RecentShifts {
            times: [0.0; MAX_CHATTER_SHIFTS],
            head: 0,
            len: 0,
        }
    }
}

impl RecentShifts {
    fn push(&mut self, t: f64) {
        self.times[self.head] = t;
        self.head = (self.head + 1) % MAX_CHATTER_SHIFTS;
        self.len = (self.len + 1).min(MAX_CHATTER_SHIFTS);
    }

    /// The time of the `k`-th newest shift (0 = newest).
    fn back(&self, k: usize) -> Option<f64> {
        (k < self.len).then(|| self.times[(self.head + MAX_CHATTER_SHIFTS - 1 - k) % MAX_CHATTER_SHIFTS])
    }
}

impl EpisodeStats {
    /// Names of [`EpisodeStats::values`], in order.
    pub const KEYS: [&'static str; 30] = [
        "return",
        "length",
        "duration_s",
        "distance_m",
        "mean_abs_cadence_error_rpm",
        "rms_cadence_error_rpm",
        "within_5rpm_fraction",
        "shifts",
        "shifts_per_min",
        "chatter_shifts",
        "full_force_fraction",
        "mean_rider_power_w",
        "energy_j",
        "completion_time_s",
        "stalled",
        "fail_cadence",
        "fail_chatter",
        "fail_force_saturated",
        "fail_any",
        "force_variation_per_s",
        "reversals",
        "shifts_per_km",
        "shortest_shift_interval_s",
        "median_shift_interval_s",
        "chatter_per_hour",
        "infeasible_fraction",
        "fail_cadence_feasible",
        "fail_force_saturated_feasible",
        "fail_any_feasible",
        "mean_abs_cadence_error_feasible_rpm",
    ];

    /// Adds one control step of `dt_s` seconds; says what its shift was.
    pub(crate) fn record(&mut self, cfg: &StatsConfig, dt_s: f64, s: &StepSample) -> ShiftEvents {
        self.steps += 1;
        self.return_sum += s.reward;
        self.duration_s = s.time_s;
        self.distance_m = s.distance_m;
        let e = s.cadence_error_rpm.abs();
        self.abs_error_sum += e;
        self.sq_error_sum += e * e;
        if e <= WITHIN_RPM {
            self.within_steps += 1;
        }
        let out_of_band = e > cfg.fail_cadence_band_rpm;
        if out_of_band {
            self.out_of_band_s += dt_s;
            if self.out_of_band_s > cfg.fail_cadence_time_s {
                self.fail_cadence = true;
            }
        } else {
            self.out_of_band_s = 0.0;
        }
        self.feasible_out_of_band_s = if out_of_band && s.feasible {
            self.feasible_out_of_band_s + dt_s
        } else {
            0.0
        };
        if self.feasible_out_of_band_s > cfg.fail_cadence_time_s {
            self.fail_cadence_feasible = true;
        }
        let mut events = ShiftEvents::default();
        if let Some(shift) = s.shift {
            let t = s.time_s;
            if let Some(prev) = self.recent_shifts.back(0) {
                self.shift_intervals_s.push(t - prev);
                if t - prev < cfg.chatter_window_s {
                    self.chatter_shifts += 1;
                    events.chatter = true;
                }
            }
            if shift.is_reversal(cfg.reversal_window_s) {
                self.reversals += 1;
                events.reversal = true;
            }
            self.shifts += 1;
            self.recent_shifts.push(t);
            let k = cfg.fail_chatter_shifts as usize - 1;
            if self
                .recent_shifts
                .back(k)
                .is_some_and(|first| t - first <= cfg.fail_chatter_window_s)
            {
                self.fail_chatter = true;
            }
        }
        if s.at_force_ceiling {
            self.full_force_steps += 1;
            self.saturated_s += dt_s;
            if self.saturated_s > cfg.fail_force_time_s {
                self.fail_force_saturated = true;
            }
        } else {
            self.saturated_s = 0.0;
        }
        self.feasible_saturated_s = if s.at_force_ceiling && s.feasible {
            self.feasible_saturated_s + dt_s
        } else {
            0.0
        };
        if self.feasible_saturated_s > cfg.fail_force_time_s {
            self.fail_force_saturated_feasible = true;
        }
        if s.feasible {
            self.feasible_abs_error_sum += e;
        } else {
            self.infeasible_steps += 1;
        }
        self.last_feasible = s.feasible;
        self.force_variation += s.force_change_abs;
        self.power_sum_w += s.rider_power_w;
        self.energy_j += s.rider_power_w * dt_s;
        events
    }

    /// Adds a reward to the last step (the course-end credit).
    pub(crate) fn add_reward(&mut self, reward: f64) {
        self.return_sum += reward;
    }

    /// Marks the episode's end.
    pub(crate) fn end(&mut self, stalled: bool, completed_at_s: Option<f64>) {
        self.stalled = stalled;
        self.completion_time_s = completed_at_s;
    }

    /// The return so far.
    pub fn episode_return(&self) -> f64 {
        self.return_sum
    }

    /// Control steps so far.
    pub fn length(&self) -> u64 {
        self.steps
    }

    /// Whether any failure kind (stall, cadence, chatter, force saturation) happened.
    pub fn failed(&self) -> bool {
        self.stalled || self.fail_cadence || self.fail_chatter || self.fail_force_saturated
    }

    /// Whether a failure happened where the target could be held (module docs).
    pub fn failed_feasible(&self) -> bool {
        (self.stalled && self.last_feasible)
            || self.fail_cadence_feasible
            || self.fail_chatter
            || self.fail_force_saturated_feasible
    }

    /// The median time between consecutive shifts, s (NaN with fewer than 2).
    fn median_shift_interval_s(&self) -> f64 {
        let mut v = self.shift_intervals_s.clone();
        if v.is_empty() {
            return f64::NAN;
        }
        v.sort_unstable_by(f64::total_cmp);
        let m = v.len() / 2;
        if v.len() % 2 == 1 {
            v[m]
        } else {
            0.5 * (v[m - 1] + v[m])
        }
    }

    /// The statistics in the order of [`EpisodeStats::KEYS`] (means of an
    /// episode without steps are NaN; flags are 0 or 1).
    pub fn values(&self) -> [f64; 30] {
        let n = self.steps as f64;
        let per_step = |x: f64| if self.steps == 0 { f64::NAN } else { x / n };
        let minutes = self.duration_s / 60.0;
        let per = |x: f64, amount: f64| if amount > 0.0 { x / amount } else { f64::NAN };
        let flag = |b: bool| if b { 1.0 } else { 0.0 };
        [
            self.return_sum,
            n,
            self.duration_s,
            self.distance_m,
            per_step(self.abs_error_sum),
            per_step(self.sq_error_sum).sqrt(),
            per_step(self.within_steps as f64),
            self.shifts as f64,
            if minutes > 0.0 {
                self.shifts as f64 / minutes
            } else {
                f64::NAN
            },
            self.chatter_shifts as f64,
            per_step(self.full_force_steps as f64),
            per_step(self.power_sum_w),
            self.energy_j,
            self.completion_time_s.unwrap_or(f64::NAN),
            flag(self.stalled),
            flag(self.fail_cadence),
            flag(self.fail_chatter),
            flag(self.fail_force_saturated),
            flag(self.failed()),
            per(self.force_variation, self.duration_s),
            self.reversals as f64,
            per(self.shifts as f64, self.distance_m / 1000.0),
            self.shift_intervals_s
                .iter()
                .copied()
                .min_by(f64::total_cmp)
                .unwrap_or(f64::NAN),
            self.median_shift_interval_s(),
            per(self.chatter_shifts as f64, self.duration_s / 3600.0),
            per_step(self.infeasible_steps as f64),
            flag(self.fail_cadence_feasible),
            flag(self.fail_force_saturated_feasible),
            flag(self.failed_feasible()),
            per(
                self.feasible_abs_error_sum,
                (self.steps - self.infeasible_steps) as f64,
            ),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t: f64, err: f64, shifted: bool, full: bool) -> StepSample {
        StepSample {
            reward: 0.5,
            cadence_error_rpm: err,
            shift: shifted.then_some(ShiftContext::default()),
            force_change_abs: 0.0,
            feasible: true,
            at_force_ceiling: full,
            rider_power_w: 100.0,
            time_s: t,
            distance_m: 10.0 * t,
        }
    }

    fn value(s: &EpisodeStats, key: &str) -> f64 {
        let i = EpisodeStats::KEYS.iter().position(|k| *k == key).unwrap();
        s.values()[i]
    }

    #[test]
    fn means_and_bands() {
        let cfg = StatsConfig::default();
        let mut s = EpisodeStats::default();
        for (k, e) in [3.0, -4.0, 6.0, -8.0].iter().enumerate() {
            s.record(&cfg, 0.1, &sample(0.1 * (k + 1) as f64, *e, false, false));
        }
        assert_eq!(value(&s, "length"), 4.0);
        assert!((value(&s, "return") - 2.0).abs() < 1e-12);
        assert!((value(&s, "mean_abs_cadence_error_rpm") - 5.25).abs() < 1e-12);
        let rms = ((9.0 + 16.0 + 36.0 + 64.0) / 4.0f64).sqrt();
        assert!((value(&s, "rms_cadence_error_rpm") - rms).abs() < 1e-12);
        assert_eq!(value(&s, "within_5rpm_fraction"), 0.5);
        assert!((value(&s, "energy_j") - 40.0).abs() < 1e-9);
        assert!(value(&s, "completion_time_s").is_nan());
        assert_eq!(value(&s, "fail_any"), 0.0);
    }

    #[test]
    fn chatter_counts_shifts_within_the_window_and_three_in_two_seconds_fail() {
        let cfg = StatsConfig::default();
        let mut s = EpisodeStats::default();
        // Shifts at 1.0, 1.5 (chatter), 3.5, 5.0: no three within 2 s.
        for k in 1..=60 {
            let t = 0.1 * k as f64;
            let shifted = [10, 15, 35, 50].contains(&k);
            s.record(&cfg, 0.1, &sample(t, 0.0, shifted, false));
        }
        assert_eq!(value(&s, "shifts"), 4.0);
        assert_eq!(value(&s, "chatter_shifts"), 1.0);
        assert_eq!(value(&s, "fail_chatter"), 0.0);
        assert!((value(&s, "shifts_per_min") - 40.0).abs() < 1e-9);
        // Shifts at 5.0, 5.5 and 6.5: three within 2 s.
        for (k, shifted) in [(55, true), (65, true)] {
            s.record(&cfg, 0.1, &sample(0.1 * k as f64, 0.0, shifted, false));
        }
        assert_eq!(value(&s, "fail_chatter"), 1.0);
    }

    #[test]
    fn runs_must_be_consecutive_to_fail() {
        let cfg = StatsConfig::default();
        let mut s = EpisodeStats::default();
        // 9.5 s out of the band, one step back in, 9.5 s out again: no failure.
        let mut t = 0.0;
        for block in 0..2 {
            for _ in 0..95 {
                t += 0.1;
                s.record(&cfg, 0.1, &sample(t, 20.0, false, true));
            }
            if block == 0 {
                t += 0.1;
                s.record(&cfg, 0.1, &sample(t, 0.0, false, false));
            }
        }
        assert_eq!(value(&s, "fail_cadence"), 0.0);
        assert_eq!(value(&s, "fail_force_saturated"), 0.0);
        for _ in 0..6 {
            t += 0.1;
            s.record(&cfg, 0.1, &sample(t, -20.0, false, true));
        }
        assert_eq!(value(&s, "fail_cadence"), 1.0);
        assert_eq!(value(&s, "fail_any"), 1.0);
        assert!(value(&s, "full_force_fraction") > 0.99);
    }

    #[test]
    fn end_and_credit() {
        let cfg = StatsConfig::default();
        let mut s = EpisodeStats::default();
        s.record(&cfg, 0.1, &sample(0.1, 0.0, false, false));
        s.add_reward(10.0);
        s.end(false, Some(0.1));
        assert_eq!(value(&s, "return"), 10.5);
        assert_eq!(value(&s, "completion_time_s"), 0.1);
        s.end(true, None);
        assert_eq!(value(&s, "stalled"), 1.0);
        assert_eq!(value(&s, "fail_any"), 1.0);
        let empty = EpisodeStats::default();
        assert!(value(&empty, "mean_abs_cadence_error_rpm").is_nan());
    }

    #[test]
    fn the_feasible_error_averages_only_the_steps_the_target_could_be_held() {
        let cfg = StatsConfig::default();
        let mut s = EpisodeStats::default();
        for (k, (e, feasible)) in [(2.0, true), (-30.0, false), (-4.0, true), (25.0, false)]
            .into_iter()
            .enumerate()
        {
            let step = StepSample {
                feasible,
                ..sample(0.1 * (k + 1) as f64, e, false, false)
            };
            s.record(&cfg, 0.1, &step);
        }
        assert_eq!(value(&s, "mean_abs_cadence_error_feasible_rpm"), 3.0);
        assert_eq!(value(&s, "mean_abs_cadence_error_rpm"), 15.25);
        assert_eq!(value(&s, "infeasible_fraction"), 0.5);
        let mut none = EpisodeStats::default();
        let step = StepSample {
            feasible: false,
            ..sample(0.1, 5.0, false, false)
        };
        none.record(&cfg, 0.1, &step);
        assert!(value(&none, "mean_abs_cadence_error_feasible_rpm").is_nan());
    }

    #[test]
    fn config_validation_names_the_field() {
        let bad = StatsConfig {
            fail_chatter_shifts: 1,
            ..StatsConfig::default()
        };
        let msg = bad.validate().unwrap_err().to_string();
        assert!(msg.contains("stats.fail_chatter_shifts"), "{msg}");
        let bad = StatsConfig {
            chatter_window_s: f64::NAN,
            ..StatsConfig::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("stats.chatter_window_s"));
    }
}

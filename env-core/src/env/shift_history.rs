//! The last shift of an episode: when it happened and which way it went.
//!
//! Everything that depends on the shifting so far reads this one record:
//! the v2 observation (`time_since_shift_s`, `last_shift_direction`), the
//! v2 reward's recency and reversal costs, the minimum dwell
//! ([`super::EnvConfig::min_shift_interval_s`]) and its action masks, the
//! `cost` of constrained RL and the episode statistics' reversals. A
//! "shift" is a gear change actually made (after saturation to the
//! cassette): a request that the cassette's end or the dwell turned into no
//! change is none.
//!
//! Times are whole control steps: the shift of step `k` happens at
//! `k · control_period_s`, so "1 s after" never depends on rounding.

use serde::{Deserialize, Serialize};

/// Upper clip of the observed time since the last shift, s: a shift longer
/// ago than this, or none yet, reads as this. Ten seconds covers every
/// window the reward, the statistics and the dwell look at (≤ 2 s by
/// default) with room for a learned persistence.
pub const SHIFT_CLOCK_MAX_S: f64 = 10.0;

/// Tolerance of the step-time comparisons, s (a window of exactly `k`
/// control periods includes the `k`-th step after).
const TIME_EPS_S: f64 = 1e-9;

/// The episode's last shift.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShiftHistory {
    /// Control step (1-based, as `StepInfo::steps`) of the last shift;
    /// `None` before the first.
    last_step: Option<u64>,
    /// Its direction: +1 harder, −1 easier, 0 before the first shift.
    direction: i8,
}

/// What a shift at a given step is, relative to the previous one.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShiftContext {
    /// Time since the previous shift, s; `None` if this is the first.
    pub since_previous_s: Option<f64>,
    /// The previous shift went the other way.
    pub opposite: bool,
}

impl ShiftContext {
    /// Whether the previous shift was at most `window_s` ago and went the
    /// other way.
    pub fn is_reversal(&self, window_s: f64) -> bool {
        self.opposite && self.since_previous_s.is_some_and(|t| t <= window_s + TIME_EPS_S)
    }

    /// Whether the previous shift was less than `window_s` ago.
    pub fn within(&self, window_s: f64) -> bool {
        self.since_previous_s.is_some_and(|t| t < window_s - TIME_EPS_S)
    }
}

impl ShiftHistory {
    /// Time from the last shift to control step `step`, s (`None` before
    /// the first shift).
    pub fn since_s(&self, step: u64, control_period_s: f64) -> Option<f64> {
        self.last_step
            .map(|k| step.saturating_sub(k) as f64 * control_period_s)
    }

    /// The observed time since the last shift, s, clipped to
    /// [0, [`SHIFT_CLOCK_MAX_S`]] (the clip before any shift).
    pub fn clock_s(&self, step: u64, control_period_s: f64) -> f64 {
        self.since_s(step, control_period_s)
            .map_or(SHIFT_CLOCK_MAX_S, |t| t.min(SHIFT_CLOCK_MAX_S))
    }

    /// The last shift's direction: +1 harder, −1 easier, 0 before any.
    pub fn direction(&self) -> i8 {
        self.direction
    }

    /// Whether a shift at control step `step` falls inside a dwell of
    /// `min_interval_s` after the last one (never with no dwell or no shift
    /// yet).
    pub fn blocks(&self, step: u64, control_period_s: f64, min_interval_s: f64) -> bool {
        min_interval_s > 0.0
            && self
                .since_s(step, control_period_s)
                .is_some_and(|t| t < min_interval_s - TIME_EPS_S)
    }

    /// The context of a shift of `shifted` gears (≠ 0) at step `step`.
    pub fn context(&self, step: u64, control_period_s: f64, shifted: i64) -> ShiftContext {
        ShiftContext {
            since_previous_s: self.since_s(step, control_period_s),
            opposite: self.direction != 0 && i64::from(self.direction) * shifted < 0,
        }
    }

    /// Records the shift of `shifted` gears at step `step` (nothing for 0).
    pub fn record(&mut self, step: u64, shifted: i64) {
        if shifted != 0 {
            self.last_step = Some(step);
            self.direction = shifted.signum() as i8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clock_direction_dwell_and_reversal() {
        let mut h = ShiftHistory::default();
        assert_eq!(h.clock_s(5, 0.1), SHIFT_CLOCK_MAX_S);
        assert_eq!(h.direction(), 0);
        assert!(!h.blocks(5, 0.1, 1.0));
        assert_eq!(h.context(5, 0.1, 1), ShiftContext::default());
        h.record(10, 2);
        assert_eq!(h.direction(), 1);
        assert!((h.clock_s(13, 0.1) - 0.3).abs() < 1e-12);
        assert_eq!(h.clock_s(500, 0.1), SHIFT_CLOCK_MAX_S);
        // A dwell of 1 s: blocked at steps 11..=19, free from step 20 on.
        assert!(h.blocks(19, 0.1, 1.0));
        assert!(!h.blocks(20, 0.1, 1.0));
        assert!(!h.blocks(11, 0.1, 0.0));
        let back = h.context(30, 0.1, -1);
        assert!(back.opposite && back.is_reversal(2.0));
        assert!(!h.context(31, 0.1, -1).is_reversal(2.0));
        assert!(h.context(30, 0.1, -1).is_reversal(2.0));
        assert!(!h.context(15, 0.1, 1).opposite);
        assert!(h.context(15, 0.1, 1).within(1.0));
        assert!(!h.context(20, 0.1, 1).within(1.0));
        h.record(12, 0);
        assert!((h.since_s(12, 0.1).unwrap() - 0.2).abs() < 1e-12);
    }
}

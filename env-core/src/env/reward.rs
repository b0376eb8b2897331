//! The reward: a sum of separately reported, non-positive terms.
//!
//! | term | formula | default |
//! | --- | --- | --- |
//! | `cadence` | `−w_cadence · min(|target − cadence| / cadence_scale_rpm, cadence_clip)` | w 1, scale 20 rpm, clip 1 |
//! | `shift` | `−w_shift · |gears actually shifted|` (after saturation to the cassette) | 0.1 per gear |
//! | `force` | `−w_force · |Δf actually applied|` (after saturation to [0, 1]) | 0.2 |
//! | `power` | `−w_power · min(|P_rider − P_target| / P_target, power_clip)` | Ride 0.5, Cadence and Shift 0; clip 1 |
//! | `stall` | `−stall_penalty` on the step that terminates with reason `stalled` | 100 |
//!
//! `cadence` is the cadence at the end of the control step, `P_rider` the
//! cycle-averaged crank power `½ f W L_c ω_c` at the end of the step (f the
//! force fraction applied during it, W the rider's weight, ω_c the crank
//! speed). The power term is what makes "easiest gear, barely pedal" a bad
//! policy in Ride-v0: it costs `w_power` on every step. The stall penalty
//! keeps stalling from being a cheap way out of an episode of negative
//! rewards; raise it (to about the worst per-step cost times the steps left)
//! if early termination must never pay.

use serde::{Deserialize, Serialize};

use super::config::Task;
use super::error::{check_range, EnvError};

/// Reward weights and scales (module docs). Every field has a default.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// Weight of the cadence-tracking term, ≥ 0. Default 1.
    pub w_cadence: f64,
    /// Cadence error giving a full unit of cost, rpm, > 0. Default 20.
    pub cadence_scale_rpm: f64,
    /// Largest scaled cadence error, > 0. Default 1.
    pub cadence_clip: f64,
    /// Cost per gear actually shifted, ≥ 0. Default 0.1.
    pub w_shift: f64,
    /// Cost per unit of force fraction actually changed, ≥ 0. Default 0.2.
    pub w_force: f64,
    /// Weight of the power-tracking term, ≥ 0; `None` = the task's default:
    /// 0.5 for Ride, 0 for Cadence and Shift.
    pub w_power: Option<f64>,
    /// Largest relative power error, > 0. Default 1.
    pub power_clip: f64,
    /// Cost of stalling (terminating with reason `stalled`), ≥ 0. Default 100.
    pub stall_penalty: f64,
}

/// Default power weight of the Ride task.
pub const RIDE_POWER_WEIGHT: f64 = 0.5;

impl Default for RewardConfig {
    fn default() -> Self {
        RewardConfig {
            w_cadence: 1.0,
            cadence_scale_rpm: 20.0,
            cadence_clip: 1.0,
            w_shift: 0.1,
            w_force: 0.2,
            w_power: None,
            power_clip: 1.0,
            stall_penalty: 100.0,
        }
    }
}

impl RewardConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), EnvError> {
        let nonneg = "[0, 1e6]";
        let pos = "(0, 1e6]";
        check_range("reward.w_cadence", self.w_cadence, 0.0, 1e6, nonneg)?;
        check_range("reward.cadence_scale_rpm", self.cadence_scale_rpm, 1e-9, 1e6, pos)?;
        check_range("reward.cadence_clip", self.cadence_clip, 1e-9, 1e6, pos)?;
        check_range("reward.w_shift", self.w_shift, 0.0, 1e6, nonneg)?;
        check_range("reward.w_force", self.w_force, 0.0, 1e6, nonneg)?;
        if let Some(w) = self.w_power {
            check_range("reward.w_power", w, 0.0, 1e6, nonneg)?;
        }
        check_range("reward.power_clip", self.power_clip, 1e-9, 1e6, pos)?;
        check_range("reward.stall_penalty", self.stall_penalty, 0.0, 1e9, "[0, 1e9]")?;
        Ok(())
    }

    /// The power weight in force for `task`.
    pub fn power_weight(&self, task: Task) -> f64 {
        self.w_power.unwrap_or(match task {
            Task::Ride => RIDE_POWER_WEIGHT,
            Task::Cadence | Task::Shift => 0.0,
        })
    }
}

/// The reward of one step, term by term (each ≤ 0; `total` is their sum).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RewardTerms {
    /// Cadence tracking.
    pub cadence: f64,
    /// Shift cost.
    pub shift: f64,
    /// Force-change cost.
    pub force: f64,
    /// Power tracking.
    pub power: f64,
    /// Stall penalty.
    pub stall: f64,
    /// The reward: `cadence + shift + force + power + stall`.
    pub total: f64,
}

/// What the reward is computed from.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RewardInput {
    pub cadence_error_rpm: f64,
    pub shifted_gears: i64,
    pub force_change: f64,
    pub rider_power_w: f64,
    pub target_power_w: f64,
    pub stalled: bool,
}

impl RewardConfig {
    /// The terms for one step with power weight `w_power`.
    pub(crate) fn terms(&self, w_power: f64, x: &RewardInput) -> RewardTerms {
        let cadence =
            -self.w_cadence * (x.cadence_error_rpm.abs() / self.cadence_scale_rpm).min(self.cadence_clip);
        let shift = -self.w_shift * x.shifted_gears.unsigned_abs() as f64;
        let force = -self.w_force * x.force_change.abs();
        let power = if w_power > 0.0 {
            -w_power * ((x.rider_power_w - x.target_power_w).abs() / x.target_power_w).min(self.power_clip)
        } else {
            0.0
        };
        let stall = if x.stalled { -self.stall_penalty } else { 0.0 };
        // `+ 0.0` turns a −0 into +0 so a zero cost prints as 0.
        let fix = |v: f64| v + 0.0;
        let (cadence, shift, force, power, stall) =
            (fix(cadence), fix(shift), fix(force), fix(power), fix(stall));
        RewardTerms {
            cadence,
            shift,
            force,
            power,
            stall,
            total: cadence + shift + force + power + stall,
        }
    }
}

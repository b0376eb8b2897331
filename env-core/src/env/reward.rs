//! The reward (tasks v1): a per-step quality in [0, 1], reported term by term.
//!
//! | term | formula | default |
//! | --- | --- | --- |
//! | `cadence` | `(w_cadence / W) · q_c`, `q_c = 1 − min(|target − cadence| / cadence_scale_rpm, 1)` | w 1, scale 20 rpm |
//! | `power` | `(w_power / W) · q_p`, `q_p = 1 − min(|P_rider − P_target| / (power_scale · P_target), 1)` | Ride 0.5, Cadence and Shift 0; scale 1 |
//! | `shift` | `−q · shift_cost · |gears actually shifted|` | 0.05 per gear |
//! | `force` | `−q · force_cost · |Δf actually applied by the agent|` (Δf ≤ 1) | 0.2 per unit of force fraction |
//! | `stall` | `−stall_penalty` on the step that ends the episode by stalling | 0 |
//! | `finish` | on the step that ends at the course's end: the steps left to `max_episode_steps`, credited at the episode's mean reward so far | — |
//!
//! `W = w_cadence + w_power`, `q = (w_cadence q_c + w_power q_p) / W` the
//! step's quality and `c = shift_cost · |shift| + force_cost · |Δf|` its
//! control cost; the step's reward `q (1 − c)` is the sum of the first four
//! terms and lies in [0, 1], since validation requires `2 shift_cost +
//! force_cost ≤ 1` (at most 2 gears and a force change of at most 1 per
//! step). `cadence` is the cadence at the end of the control step,
//! `P_rider` the cycle-averaged crank power `½ f W_r L_c ω_c` (f the force
//! fraction during the step, `W_r` the rider's weight, `ω_c` the crank
//! speed). In the Shift task the force comes from the rider model, so the
//! force term is 0: the agent pays only for what it controls.
//!
//! # Why this shape (what an agent learns from it)
//! - Every step earns at least 0, so ending an episode early never gains
//!   anything: a stall forfeits the reward of every step left.
//! - A ride that reaches the course's end before the time limit is credited
//!   the steps left at its own mean reward, so for a finished ride the return
//!   is `max_episode_steps × mean reward per step`: neither riding slower
//!   (more steps on the course) nor faster pays in itself, only the quality
//!   of the riding does. Without a time limit (`max_episode_steps = None`)
//!   there is no such credit.
//! - The power term makes "easiest gear, barely pedal" a bad Ride policy: it
//!   holds the cadence but loses the power share of every step.
//! - The costs scale with the step's quality, so a shift or a force change
//!   never costs more than the step can earn, and they never push the reward
//!   below 0.

use serde::{Deserialize, Serialize};

use super::config::Task;
use super::error::{check_range, EnvError};

/// Reward weights, scales and costs (module docs). Every field has a default.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// Weight of the cadence quality, in [0, 1e6]. Default 1.
    pub w_cadence: f64,
    /// Cadence error at which the cadence quality reaches 0, rpm, in
    /// (0, 1000]. Default 20.
    pub cadence_scale_rpm: f64,
    /// Weight of the power quality, in [0, 1e6]; `None` = the task's
    /// default: 0.5 for Ride, 0 for Cadence and Shift (there the force is
    /// fixed by the task, or by the rider model holding the target power).
    /// `w_cadence + w_power` must be > 0.
    pub w_power: Option<f64>,
    /// Relative power error at which the power quality reaches 0, in
    /// (0, 100]. Default 1.
    pub power_scale: f64,
    /// Share of the step's quality lost per gear actually shifted, in
    /// [0, 0.5]. Default 0.05.
    pub shift_cost: f64,
    /// Share of the step's quality lost per unit of force fraction actually
    /// changed by the agent, in [0, 1]. Default 0.2. `2 shift_cost +
    /// force_cost ≤ 1` keeps every reward in [0, 1].
    pub force_cost: f64,
    /// Reward subtracted on the step that ends the episode by stalling, in
    /// [0, 1e6]. Default 0: the stall already forfeits every step left.
    pub stall_penalty: f64,
}

/// Default power weight of the Ride task.
pub const RIDE_POWER_WEIGHT: f64 = 0.5;

impl Default for RewardConfig {
    fn default() -> Self {
        RewardConfig {
            w_cadence: 1.0,
            cadence_scale_rpm: 20.0,
            w_power: None,
            power_scale: 1.0,
            shift_cost: 0.05,
            force_cost: 0.2,
            stall_penalty: 0.0,
        }
    }
}

impl RewardConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), EnvError> {
        check_range("reward.w_cadence", self.w_cadence, 0.0, 1e6, "[0, 1e6]")?;
        check_range(
            "reward.cadence_scale_rpm",
            self.cadence_scale_rpm,
            1e-6,
            1000.0,
            "(0, 1000] rpm",
        )?;
        if let Some(w) = self.w_power {
            check_range("reward.w_power", w, 0.0, 1e6, "[0, 1e6]")?;
        }
        check_range("reward.power_scale", self.power_scale, 1e-6, 100.0, "(0, 100]")?;
        check_range("reward.shift_cost", self.shift_cost, 0.0, 0.5, "[0, 0.5]")?;
        check_range("reward.force_cost", self.force_cost, 0.0, 1.0, "[0, 1]")?;
        let total_cost = 2.0 * self.shift_cost + self.force_cost;
        if total_cost > 1.0 {
            return Err(EnvError::Invalid {
                field: "reward.force_cost".into(),
                message: format!(
                    "2 × shift_cost + force_cost = {total_cost} exceeds 1 (the largest control cost of a step \
                     must not exceed its reward)"
                ),
            });
        }
        check_range("reward.stall_penalty", self.stall_penalty, 0.0, 1e6, "[0, 1e6]")?;
        for task in [Task::Cadence, Task::Shift, Task::Ride] {
            if self.w_cadence + self.power_weight(task) <= 0.0 {
                return Err(EnvError::Invalid {
                    field: "reward.w_cadence".into(),
                    message: format!(
                        "w_cadence + w_power = 0 in the {} task; give one of them a positive weight",
                        task.name()
                    ),
                });
            }
        }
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

/// The reward of one step, term by term; `total` is their sum.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RewardTerms {
    /// Cadence quality share (≥ 0).
    pub cadence: f64,
    /// Power quality share (≥ 0).
    pub power: f64,
    /// Shift cost (≤ 0).
    pub shift: f64,
    /// Force-change cost (≤ 0).
    pub force: f64,
    /// Stall penalty (≤ 0).
    pub stall: f64,
    /// Course-end credit for the steps left (≥ 0).
    pub finish: f64,
    /// The reward: `cadence + power + shift + force + stall + finish`.
    pub total: f64,
}

/// What the reward of one step is computed from.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RewardInput {
    pub cadence_error_rpm: f64,
    pub shifted_gears: i64,
    /// The force change charged to the agent (0 in the Shift task).
    pub agent_force_change: f64,
    pub rider_power_w: f64,
    pub target_power_w: f64,
    pub stalled: bool,
}

impl RewardConfig {
    /// The terms of one step with power weight `w_power`, before any
    /// course-end credit (`finish` = 0).
    pub(crate) fn terms(&self, w_power: f64, x: &RewardInput) -> RewardTerms {
        let q_cadence = 1.0 - (x.cadence_error_rpm.abs() / self.cadence_scale_rpm).min(1.0);
        let q_power = if w_power > 0.0 {
            let relative = (x.rider_power_w - x.target_power_w).abs() / (self.power_scale * x.target_power_w);
            1.0 - relative.min(1.0)
        } else {
            0.0
        };
        let weights = self.w_cadence + w_power;
        let cadence_share = self.w_cadence * q_cadence / weights;
        let power_share = w_power * q_power / weights;
        let quality = cadence_share + power_share;
        let shift_cost = self.shift_cost * x.shifted_gears.unsigned_abs() as f64;
        let force_cost = self.force_cost * x.agent_force_change.abs().min(1.0);
        let keep = 1.0 - shift_cost - force_cost;
        // `+ 0.0` turns a −0 into +0 so a zero cost prints as 0.
        let shift = -quality * shift_cost + 0.0;
        let force = -quality * force_cost + 0.0;
        let stall = if x.stalled { -self.stall_penalty + 0.0 } else { 0.0 };
        RewardTerms {
            cadence: cadence_share,
            power: power_share,
            shift,
            force,
            stall,
            finish: 0.0,
            total: quality * keep + stall,
        }
    }
}

/// The course-end credit: `steps_left` steps at the mean reward of the
/// episode's `steps` steps, whose rewards sum to `return_so_far`.
pub(crate) fn finish_credit(return_so_far: f64, steps: u64, steps_left: u64) -> f64 {
    if steps == 0 || steps_left == 0 {
        0.0
    } else {
        (return_so_far / steps as f64).max(0.0) * steps_left as f64
    }
}

//! The reward: a per-step quality in [0, 1] less the costs of the controls,
//! reported term by term.
//!
//! | term | formula | v1 default | v2 default | v3 default |
//! | --- | --- | --- | --- | --- |
//! | `cadence` | `(w_cadence / W) · q_c`; `linear`: `q_c = 1 − min(e / cadence_scale_rpm, 1)`, `exponential`: `q_c = exp(−e / cadence_scale_rpm)`, `e = |target − cadence|` | w 1, linear, scale 20 rpm | same | exponential, 10 rpm |
//! | `power` | `(w_power / W) · q_p · G`, `q_p = 1 − min(|P_rider − P_target| / (power_scale · P_target), 1)`; `G = q_c` if `gate_power_by_cadence`, else 1 | Ride 0.5, else 0; scale 1; not gated | same | gated |
//! | `shift` | `−k · shift_cost · g` | 0.05 | 5 | 5 |
//! | `shift_recency` | `−k · shift_cost · g · shift_recency_cost · exp(−Δt / shift_recency_time_s)` | 0 | 2, 2 s | 2, 2 s |
//! | `reversal` | `−k · reversal_cost` if the shift undoes one made at most `reversal_window_s` before | 0 | 10, 2 s | 10, 2 s |
//! | `force` | `−k · (force_cost · |Δf| + force_ceiling_cost · [f = f_max])` (Δf the force change the agent applied, ≤ 1; `[f = f_max]` 1 on a step the agent holds the force at its ceiling; 0 in Shift) | 0.2, ceiling 0 | 1, ceiling 0 | 1, ceiling 0 |
//! | `stall` | `−stall_penalty` on the step that ends the episode by stalling | 0 | 0 | 0 |
//! | `finish` | on the step that ends at the course's end: the steps left to `max_episode_steps`, credited at the episode's mean reward so far | — | — | — |
//!
//! `W = w_cadence + w_power` and `q = (w_cadence q_c + w_power q_p G) / W` is
//! the step's quality; `g` the gears actually shifted this step (after
//! saturation and the dwell), `Δt` the time since the previous shift (the
//! recency term is 0 for an episode's first shift). `k` is how the costs are
//! charged ([`CostMode`]):
//!
//! - `quality_share` (v1): `k = q`, each cost is a share of the step's
//!   quality, so the reward `q (1 − c)` lies in [0, 1]; validation requires
//!   the largest share, `2 shift_cost (1 + shift_recency_cost) +
//!   reversal_cost + force_cost`, to be at most 1. A shift costs at most one
//!   step's reward: 0.05 of a 0.1 s step, so v1 prices a shift, a burst of
//!   shifts and a reversal at almost nothing, and a force sawtooth at about
//!   1 % of the reward.
//! - `absolute` (v2): `k = 1`, each cost is charged in units of a step's
//!   best reward. A shift costs 5 (half a second of riding: the time a
//!   derailleur takes to move the chain and the rider to settle), twice
//!   that again right after another shift, decaying with 2 s (as production
//!   shifters widen their cadence band after a shift and let it narrow
//!   back), and a reversal within 2 s costs 10 more (both shifts were
//!   wasted). A force change costs its size: dithering `±x` every step costs
//!   `2x` a step, while its mean force, and so the cadence it holds, is the
//!   same as without it. Rewards lie in `[−C, 1]`, `C` the largest cost of
//!   a step.
//!
//! `cadence` is the cadence at the end of the control step, `P_rider` the
//! cycle-averaged crank power `½ f W_r L_c ω_c` (f the force fraction
//! during the step, `W_r` the rider's weight, `ω_c` the crank speed). In the
//! Shift task the force comes from the rider model, so the force term is 0:
//! the agent pays only for what it controls.
//!
//! # Why this shape (what an agent learns from it)
//! - No step's quality is negative and doing nothing costs nothing, so
//!   ending an episode early never gains anything: a stall forfeits the
//!   reward of every step left.
//! - A ride that reaches the course's end before the time limit is credited
//!   the steps left at its own mean reward, so for a finished ride the return
//!   is `max_episode_steps × mean reward per step`: neither riding slower
//!   (more steps on the course) nor faster pays in itself, only the quality
//!   of the riding does. Without a time limit (`max_episode_steps = None`)
//!   there is no such credit.
//! - The power term makes "easiest gear, barely pedal" a bad Ride policy: it
//!   holds the cadence but loses the power share of every step.
//! - v2: every cost depends only on the action and on what the v2
//!   observation shows (the time since the last shift and its direction),
//!   so the reward is a function of the observed state and the action.
//!   Shifting in bursts, hunting between two gears and dithering the force
//!   cost more than any cadence they buy.
//! - v3: the cadence quality never stops falling and the power share is
//!   paid only as far as the cadence is held. Under v2's linear quality an
//!   error beyond 20 rpm costs nothing more, and the power share is paid
//!   whatever the cadence: where the target cadence cannot be held (a fast
//!   descent in the smallest cog), v2 pays pedalling at the target power,
//!   which spins the cadence further off (PPO agents learned it: 25 rpm of
//!   error on `fast-descent` against PID's 17.5, for twice PID's return).
//!   With `exp(−e / 10 rpm)` the first rpm of error costs 10 % of a step,
//!   twice v2's 5 %, and the 25th still 0.8 %; gated by `q_c`, power earned
//!   with the cadence lost is worth almost nothing.

use serde::{Deserialize, Serialize};

use super::config::Task;
use super::error::{check_range, EnvError};
use super::shift_history::ShiftContext;

/// How the control costs are charged (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CostMode {
    /// Each cost a share of the step's quality (v1): rewards in [0, 1].
    #[default]
    QualityShare,
    /// Each cost in units of a step's best reward (v2).
    Absolute,
}

impl CostMode {
    /// The snake-case name.
    pub fn name(self) -> &'static str {
        match self {
            CostMode::QualityShare => "quality_share",
            CostMode::Absolute => "absolute",
        }
    }
}

/// How the cadence quality `q_c` falls with the cadence error (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CadenceQuality {
    /// `1 − min(e / scale, 1)`: 0 from the scale on (v1, v2).
    #[default]
    Linear,
    /// `exp(−e / scale)`: the scale is the error that keeps `1/e` of the
    /// quality; never flat (v3).
    Exponential,
}

impl CadenceQuality {
    /// The snake-case name.
    pub fn name(self) -> &'static str {
        match self {
            CadenceQuality::Linear => "linear",
            CadenceQuality::Exponential => "exponential",
        }
    }

    /// `q_c` of the cadence error `error_rpm` at `scale_rpm`, in [0, 1].
    pub fn quality(self, error_rpm: f64, scale_rpm: f64) -> f64 {
        let ratio = error_rpm.abs() / scale_rpm;
        match self {
            CadenceQuality::Linear => 1.0 - ratio.min(1.0),
            CadenceQuality::Exponential => (-ratio).exp(),
        }
    }
}

/// Default window of a reversal, s: a shift undoing one made at most this
/// long before. Shared by the v2 reward and the episode statistics.
pub const DEFAULT_REVERSAL_WINDOW_S: f64 = 2.0;

/// Reward weights, scales and costs (module docs). Every field has a default.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// Weight of the cadence quality, in [0, 1e6]. Default 1.
    pub w_cadence: f64,
    /// The cadence quality's shape. Default `linear`; v3 `exponential`.
    pub cadence_quality: CadenceQuality,
    /// Cadence error, rpm, in (0, 1000], at which the `linear` cadence
    /// quality reaches 0, or the `exponential` one `1/e`. Default 20; v3 10.
    pub cadence_scale_rpm: f64,
    /// Weight of the power quality, in [0, 1e6]; `None` = the task's
    /// default: 0.5 for Ride, 0 for Cadence and Shift (there the force is
    /// fixed by the task, or by the rider model holding the target power).
    /// `w_cadence + w_power` must be > 0.
    pub w_power: Option<f64>,
    /// Relative power error at which the power quality reaches 0, in
    /// (0, 100]. Default 1.
    pub power_scale: f64,
    /// Multiply the power share by the cadence quality, so that power
    /// bought with cadence error is not paid. Default false; v3 true.
    pub gate_power_by_cadence: bool,
    /// How the costs are charged. Default `quality_share` (v1); v2
    /// `absolute`.
    pub costs: CostMode,
    /// Cost per gear actually shifted: a share of the step's quality in
    /// [0, 0.5] (`quality_share`), or step-rewards in [0, 1000]
    /// (`absolute`). Default 0.05; v2 5.
    pub shift_cost: f64,
    /// Extra share of `shift_cost` for a shift right after another, decaying
    /// as `exp(−Δt / shift_recency_time_s)`, in [0, 100]. Default 0; v2 2.
    pub shift_recency_cost: f64,
    /// Decay time of the recency cost, s, in (0, 600]. Default 2.
    pub shift_recency_time_s: f64,
    /// Cost of a shift that reverses one made at most `reversal_window_s`
    /// before, in the units of `shift_cost` ([0, 1] or [0, 1000]). Default
    /// 0; v2 10.
    pub reversal_cost: f64,
    /// Window of a reversal, s, in [0, 600]. Default 2.
    pub reversal_window_s: f64,
    /// Cost per unit of force fraction actually changed by the agent, in
    /// [0, 1] (`quality_share`) or [0, 1000] (`absolute`). Default 0.2; v2
    /// 1. With `quality_share`, `2 shift_cost (1 + shift_recency_cost) +
    /// reversal_cost + force_cost ≤ 1` keeps every reward in [0, 1].
    pub force_cost: f64,
    /// Cost of a step whose force is at its ceiling (full force), charged
    /// to an agent that controls the force, in the units of `force_cost`
    /// ([0, 1] or [0, 1000]). Default 0 in every version: none of v1–v3
    /// prices riding at the force limit, so an agent may hold a hard gear at
    /// full force where an easier gear would hold the target with less.
    pub force_ceiling_cost: f64,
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
            cadence_quality: CadenceQuality::Linear,
            cadence_scale_rpm: 20.0,
            w_power: None,
            power_scale: 1.0,
            gate_power_by_cadence: false,
            costs: CostMode::QualityShare,
            shift_cost: 0.05,
            shift_recency_cost: 0.0,
            shift_recency_time_s: 2.0,
            reversal_cost: 0.0,
            reversal_window_s: DEFAULT_REVERSAL_WINDOW_S,
            force_cost: 0.2,
            force_ceiling_cost: 0.0,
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
        let (cost_max, cost_range) = match self.costs {
            CostMode::QualityShare => (1.0, "[0, 1] with reward.costs = quality_share"),
            CostMode::Absolute => (1000.0, "[0, 1000] with reward.costs = absolute"),
        };
        let shift_max = match self.costs {
            CostMode::QualityShare => 0.5,
            CostMode::Absolute => 1000.0,
        };
        let shift_range = match self.costs {
            CostMode::QualityShare => "[0, 0.5] with reward.costs = quality_share",
            CostMode::Absolute => cost_range,
        };
        check_range("reward.shift_cost", self.shift_cost, 0.0, shift_max, shift_range)?;
        check_range(
            "reward.shift_recency_cost",
            self.shift_recency_cost,
            0.0,
            100.0,
            "[0, 100]",
        )?;
        check_range(
            "reward.shift_recency_time_s",
            self.shift_recency_time_s,
            1e-6,
            600.0,
            "(0, 600] s",
        )?;
        check_range(
            "reward.reversal_cost",
            self.reversal_cost,
            0.0,
            cost_max,
            cost_range,
        )?;
        check_range(
            "reward.reversal_window_s",
            self.reversal_window_s,
            0.0,
            600.0,
            "[0, 600] s",
        )?;
        check_range("reward.force_cost", self.force_cost, 0.0, cost_max, cost_range)?;
        check_range(
            "reward.force_ceiling_cost",
            self.force_ceiling_cost,
            0.0,
            cost_max,
            cost_range,
        )?;
        if self.costs == CostMode::QualityShare {
            let total_cost = 2.0 * self.shift_cost * (1.0 + self.shift_recency_cost)
                + self.reversal_cost
                + self.force_cost
                + self.force_ceiling_cost;
            if total_cost > 1.0 {
                return Err(EnvError::Invalid {
                    field: "reward.force_cost".into(),
                    message: format!(
                        "2 × shift_cost × (1 + shift_recency_cost) + reversal_cost + force_cost + force_ceiling_cost \
                         = {total_cost} exceeds 1 (with reward.costs = quality_share the largest control cost of a step must not \
                         exceed its reward)"
                    ),
                });
            }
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
    /// Extra cost of a shift right after another (≤ 0; v2).
    pub shift_recency: f64,
    /// Cost of a reversal (≤ 0; v2).
    pub reversal: f64,
    /// Force-change cost (≤ 0).
    pub force: f64,
    /// Stall penalty (≤ 0).
    pub stall: f64,
    /// Course-end credit for the steps left (≥ 0).
    pub finish: f64,
    /// The reward: the sum of the terms above.
    pub total: f64,
}

/// What the reward of one step is computed from.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RewardInput {
    pub cadence_error_rpm: f64,
    pub shifted_gears: i64,
    /// The shift relative to the previous one (read only if `shifted_gears ≠ 0`).
    pub shift: ShiftContext,
    /// The force change charged to the agent (0 in the Shift task).
    pub agent_force_change: f64,
    /// Whether the agent holds the force at its ceiling (never in the Shift task).
    pub agent_at_force_ceiling: bool,
    pub rider_power_w: f64,
    pub target_power_w: f64,
    pub stalled: bool,
}

impl RewardConfig {
    /// The terms of one step with power weight `w_power`, before any
    /// course-end credit (`finish` = 0).
    pub(crate) fn terms(&self, w_power: f64, x: &RewardInput) -> RewardTerms {
        let q_cadence = self
            .cadence_quality
            .quality(x.cadence_error_rpm, self.cadence_scale_rpm);
        let q_power = if w_power > 0.0 {
            let relative = (x.rider_power_w - x.target_power_w).abs() / (self.power_scale * x.target_power_w);
            let gate = if self.gate_power_by_cadence {
                q_cadence
            } else {
                1.0
            };
            (1.0 - relative.min(1.0)) * gate
        } else {
            0.0
        };
        let weights = self.w_cadence + w_power;
        let cadence_share = self.w_cadence * q_cadence / weights;
        let power_share = w_power * q_power / weights;
        let quality = cadence_share + power_share;
        let gears = x.shifted_gears.unsigned_abs() as f64;
        let shift_cost = self.shift_cost * gears;
        let (recency_cost, reversal_cost) = if x.shifted_gears == 0 {
            (0.0, 0.0)
        } else {
            let recency = x.shift.since_previous_s.map_or(0.0, |t| {
                self.shift_recency_cost * (-t / self.shift_recency_time_s).exp()
            });
            let reversal = if x.shift.is_reversal(self.reversal_window_s) {
                self.reversal_cost
            } else {
                0.0
            };
            (shift_cost * recency, reversal)
        };
        let ceiling_cost = if x.agent_at_force_ceiling {
            self.force_ceiling_cost
        } else {
            0.0
        };
        let force_cost = self.force_cost * x.agent_force_change.abs().min(1.0) + ceiling_cost;
        let stall = if x.stalled { -self.stall_penalty + 0.0 } else { 0.0 };
        // `+ 0.0` turns a −0 into +0 so a zero cost prints as 0.
        let (k, total) = match self.costs {
            CostMode::QualityShare => {
                let keep = 1.0 - shift_cost - force_cost - recency_cost - reversal_cost;
                (quality, quality * keep + stall)
            }
            CostMode::Absolute => (
                1.0,
                quality - shift_cost - recency_cost - reversal_cost - force_cost + stall,
            ),
        };
        RewardTerms {
            cadence: cadence_share,
            power: power_share,
            shift: -k * shift_cost + 0.0,
            shift_recency: -k * recency_cost + 0.0,
            reversal: -k * reversal_cost + 0.0,
            force: -k * force_cost + 0.0,
            stall,
            finish: 0.0,
            total,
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

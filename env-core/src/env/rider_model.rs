//! The rider model of Shift-v0: who pushes the pedals while the agent shifts.
//!
//! | kind | force fraction each control step |
//! | --- | --- |
//! | `target_power` (default) | `f = 2 P_target / (W L_c ω_c)`, so the cycle-averaged crank power `½ f W L_c ω_c` equals the target power, clipped to `[0, max_force_fraction]`; at `ω_c → 0` it is the cap |
//! | `fuzzy_force` | the thesis's fuzzy force controller (3.2, [`crate::control::FuzzyForceController`]) holding the episode's target cadence: the previous fraction plus its output, saturated to [0, 1] |
//!
//! `W = m_rider g` is the rider's weight (N), `L_c` the crank length (m) and
//! `ω_c = v G / R_w` the crank speed (rad/s), taken after the step's shift.

use serde::{Deserialize, Serialize};

use super::error::{check_range, EnvError};
use crate::control::FuzzyForceController;

/// The rider model (module docs). Serialized with a `kind` tag.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum RiderModel {
    /// Hold the target power, with a force cap.
    TargetPower {
        /// Largest force fraction the rider applies, in (0, 1]. Default 1
        /// (the rider's whole weight on the pedal).
        #[serde(default = "default_cap")]
        max_force_fraction: f64,
    },
    /// The thesis's fuzzy force controller at the episode's target cadence.
    FuzzyForce,
}

fn default_cap() -> f64 {
    1.0
}

impl Default for RiderModel {
    fn default() -> Self {
        RiderModel::TargetPower {
            max_force_fraction: 1.0,
        }
    }
}

impl RiderModel {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), EnvError> {
        if let RiderModel::TargetPower { max_force_fraction } = self {
            check_range(
                "rider_model.max_force_fraction",
                *max_force_fraction,
                f64::MIN_POSITIVE,
                1.0,
                "(0, 1]",
            )?;
        }
        Ok(())
    }

    /// The force cap of the target-power rule (1 for the fuzzy rider).
    pub fn force_cap(&self) -> f64 {
        match self {
            RiderModel::TargetPower { max_force_fraction } => *max_force_fraction,
            RiderModel::FuzzyForce => 1.0,
        }
    }
}

/// The force fraction at which the cycle-averaged crank power
/// `½ f W L_c ω_c` equals `target_power_w`, clipped to `[0, cap]`
/// (`cap` when `ω_c` is 0).
#[inline]
pub fn target_power_fraction(
    target_power_w: f64,
    rider_weight_n: f64,
    crank_length_m: f64,
    crank_rad_s: f64,
    cap: f64,
) -> f64 {
    let per_unit_w = 0.5 * rider_weight_n * crank_length_m * crank_rad_s;
    if per_unit_w > 0.0 {
        // NaN-safe: max/min return the other operand for NaN.
        (target_power_w / per_unit_w).max(0.0).min(cap)
    } else {
        cap
    }
}

/// The running rider of one episode.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub(crate) enum RiderState {
    TargetPower { cap: f64 },
    FuzzyForce(Box<FuzzyForceController>),
}

/// What the rider sees when choosing the force.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RiderInputs {
    pub cadence_rpm: f64,
    pub cadence_rate_rpm_s: f64,
    pub force_fraction: f64,
    pub target_power_w: f64,
    pub rider_weight_n: f64,
    pub crank_length_m: f64,
    pub crank_rad_s: f64,
}

impl RiderState {
    pub(crate) fn new(model: &RiderModel, target_cadence_rpm: f64) -> Result<Self, EnvError> {
        Ok(match model {
            RiderModel::TargetPower { max_force_fraction } => RiderState::TargetPower {
                cap: *max_force_fraction,
            },
            RiderModel::FuzzyForce => {
                RiderState::FuzzyForce(Box::new(FuzzyForceController::new(target_cadence_rpm)?))
            }
        })
    }

    /// The next force fraction, in [0, 1].
    pub(crate) fn force_fraction(&mut self, x: &RiderInputs) -> f64 {
        let f = match self {
            RiderState::TargetPower { cap } => target_power_fraction(
                x.target_power_w,
                x.rider_weight_n,
                x.crank_length_m,
                x.crank_rad_s,
                *cap,
            ),
            RiderState::FuzzyForce(c) => {
                c.next_fraction(x.cadence_rpm, x.cadence_rate_rpm_s, x.force_fraction)
            }
        };
        if f.is_finite() {
            f.clamp(0.0, 1.0)
        } else {
            x.force_fraction
        }
    }
}

//! The rider: mass and the pedal force of thesis section 3.1.3.
//!
//! The thesis applies a pedal force that is a fraction of the rider's weight,
//! `F_pedal = f · m_rider · g` with `f ∈ [0, 1]` (3.1.3, 3.2.1).

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::GRAVITY_MPS2;

/// A rider as written in a scenario.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RiderSpec {
    /// Rider mass, kg, in (0, 500] (beyond any rider; keeps the weight and the
    /// pedal force finite); default: the bike preset's rider.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<f64>,
}

/// A resolved rider.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rider {
    /// Rider mass, kg.
    pub mass_kg: f64,
}

/// An invalid rider parameter.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RiderError {
    /// The mass is outside (0, 500] kg.
    #[error("rider.mass_kg = {} is outside the allowed range (0, 500] kg", crate::check::Num(*.0))]
    Mass(f64),
}

/// Pounds to kilograms (the thesis enters weights in pounds).
pub const KG_PER_LB: f64 = 0.453_592_37;

impl Rider {
    /// A validated rider of `mass_kg`.
    pub fn new(mass_kg: f64) -> Result<Self, RiderError> {
        if mass_kg.is_finite() && mass_kg > 0.0 && mass_kg <= 500.0 {
            Ok(Rider { mass_kg })
        } else {
            Err(RiderError::Mass(mass_kg))
        }
    }

    /// The rider's weight `m_rider g`, N: the pedal force at `f = 1`.
    pub fn weight_n(&self) -> f64 {
        self.mass_kg * GRAVITY_MPS2
    }

    /// Pedal force `F_pedal = f m_rider g`, N (3.1.3), for a force fraction `f`.
    pub fn pedal_force_n(&self, force_fraction: f64) -> f64 {
        force_fraction * self.weight_n()
    }
}

impl RiderSpec {
    /// Resolves the spec, taking `default_mass_kg` when no mass is given.
    pub fn build(&self, default_mass_kg: f64) -> Result<Rider, RiderError> {
        Rider::new(self.mass_kg.unwrap_or(default_mass_kg))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pedal_force_is_a_fraction_of_weight() {
        let rider = Rider::new(75.0).unwrap();
        assert!((rider.pedal_force_n(0.5) - 0.5 * 75.0 * 9.80665).abs() < 1e-12);
    }

    #[test]
    fn rejects_non_positive_and_nan_mass() {
        for m in [0.0, -3.0, f64::NAN, 501.0] {
            let err = Rider::new(m).unwrap_err().to_string();
            assert!(err.contains("rider.mass_kg"), "{err}");
        }
    }
}

//! The drivetrain: crank, chainrings, cassette, chain efficiency and wheel.
//!
//! Gear ratio `G = N_rear / N_front` (thesis section 2.2; 13/42 = 0.310,
//! 32/22 = 1.45). Gears are numbered from 1 = the largest cog (the easiest
//! gear) to the smallest; shifting "up" (+1) means a harder gear, as in the
//! thesis's gear selector (3.3.2), saturated to `1..=cassette.len()`.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::check::RangeError;

/// Crank speed `ω_c = v G / R_w`, rad/s, at speed `v` m/s and ratio `G`
/// (eq 2-20).
#[inline]
pub fn crank_rad_s(speed_mps: f64, ratio: f64, wheel_radius_m: f64) -> f64 {
    speed_mps * ratio / wheel_radius_m
}

/// Cadence `60 v G / (2π R_w)`, rpm, at speed `v` m/s and ratio `G` (eq 2-26).
#[inline]
pub fn cadence_rpm(speed_mps: f64, ratio: f64, wheel_radius_m: f64) -> f64 {
    60.0 / std::f64::consts::TAU * speed_mps * ratio / wheel_radius_m
}

/// A drivetrain as written in a scenario (every field has a default).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DrivetrainSpec {
    /// Crank length `L_c`, m (Table 4-1: 0.175), in (0.01, 1]
    /// ([`MIN_CRANK_LENGTH_M`]).
    pub crank_length_m: f64,
    /// Rear-wheel radius `R_w`, m (Table 4-1: 0.325), in (0.05, 2]
    /// ([`MIN_WHEEL_RADIUS_M`]: the cadence and the propulsion gain divide by it).
    pub wheel_radius_m: f64,
    /// Transmission efficiency `η` (Table 4-1: 0.95), in (0, 1].
    pub efficiency: f64,
    /// Chainring teeth, any order, each in 1..=200.
    pub chainrings: Vec<u32>,
    /// Cassette cog teeth, any order (gear 1 = the largest), each in 1..=200.
    pub cassette: Vec<u32>,
    /// Teeth of the chainring in use; must be one of `chainrings`.
    pub front_teeth: u32,
    /// The gear at the start, in `1..=cassette.len()`.
    pub gear: usize,
}

impl Default for DrivetrainSpec {
    /// Table 4-1's crank, wheel and efficiency; a 22-32-42 triple and a
    /// Shimano 11-32 8-speed cassette, in 42/13 (the thesis's G = 0.310).
    fn default() -> Self {
        DrivetrainSpec {
            crank_length_m: 0.175,
            wheel_radius_m: 0.325,
            efficiency: 0.95,
            chainrings: vec![22, 32, 42],
            cassette: vec![11, 13, 15, 18, 21, 24, 28, 32],
            front_teeth: 42,
            gear: 7,
        }
    }
}

/// A validated drivetrain with the chainring chosen.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Drivetrain {
    /// Crank length `L_c`, m.
    pub crank_length_m: f64,
    /// Rear-wheel radius `R_w`, m.
    pub wheel_radius_m: f64,
    /// Transmission efficiency `η`.
    pub efficiency: f64,
    /// Teeth of the chainring in use, `N_front`.
    pub front_teeth: u32,
    /// Cog teeth by gear: `cogs[0]` is gear 1, the largest.
    cogs: Vec<u32>,
}

/// An invalid drivetrain parameter or gear.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DrivetrainError {
    /// A length or efficiency outside its range.
    #[error(transparent)]
    OutOfRange(#[from] RangeError),
    /// An empty chainring or cassette list.
    #[error("drivetrain.{field} is empty: give at least one tooth count")]
    Empty {
        /// `chainrings` or `cassette`.
        field: &'static str,
    },
    /// A tooth count outside 1..=200.
    #[error("drivetrain.{field}[{index}] = {teeth} teeth is outside the allowed range 1..=200")]
    Teeth {
        /// `chainrings` or `cassette`.
        field: &'static str,
        /// Position in the list.
        index: usize,
        /// The count given.
        teeth: u32,
    },
    /// Two cogs with the same number of teeth.
    #[error("drivetrain.cassette has {teeth} teeth twice: cogs must differ")]
    DuplicateCog {
        /// The repeated count.
        teeth: u32,
    },
    /// The cogs of a saved drivetrain are not largest first.
    #[error("drivetrain.cassette = {cogs:?} of a saved ride is not ordered largest first")]
    CogOrder {
        /// The cogs given.
        cogs: Vec<u32>,
    },
    /// The chosen chainring is not in the list.
    #[error("drivetrain.front_teeth = {front} is not one of drivetrain.chainrings {chainrings:?}")]
    UnknownChainring {
        /// The chainring asked for.
        front: u32,
        /// The chainrings available.
        chainrings: Vec<u32>,
    },
    /// A gear outside the cassette.
    #[error("{field} = {gear} is outside the allowed range 1..={count}")]
    Gear {
        /// Where the gear came from.
        field: String,
        /// The gear given.
        gear: i64,
        /// The number of gears.
        count: usize,
    },
}

fn check_teeth(field: &'static str, teeth: &[u32]) -> Result<(), DrivetrainError> {
    if teeth.is_empty() {
        return Err(DrivetrainError::Empty { field });
    }
    match teeth.iter().enumerate().find(|(_, &t)| !(1..=200).contains(&t)) {
        Some((index, &t)) => Err(DrivetrainError::Teeth {
            field,
            index,
            teeth: t,
        }),
        None => Ok(()),
    }
}

fn check_range(
    field: &'static str,
    value: f64,
    min: f64,
    max: f64,
    allowed: &'static str,
) -> Result<(), DrivetrainError> {
    crate::check::check(field, value, value > min && value <= max, allowed)?;
    Ok(())
}

/// Shortest crank, m (exclusive): a child's crank is 0.1 m; the bound keeps
/// the crank force's lever finite and non-degenerate.
pub const MIN_CRANK_LENGTH_M: f64 = 0.01;
/// Smallest wheel radius, m (exclusive): a folding bike's is 0.2 m; the
/// cadence `v G / R_w` and the propulsion gain `η L_c / R_w` divide by it.
pub const MIN_WHEEL_RADIUS_M: f64 = 0.05;

impl DrivetrainSpec {
    /// Validates the spec; returns the drivetrain and the starting gear.
    pub fn build(&self) -> Result<(Drivetrain, usize), DrivetrainError> {
        check_range(
            "drivetrain.crank_length_m",
            self.crank_length_m,
            MIN_CRANK_LENGTH_M,
            1.0,
            "(0.01, 1] m",
        )?;
        check_range(
            "drivetrain.wheel_radius_m",
            self.wheel_radius_m,
            MIN_WHEEL_RADIUS_M,
            2.0,
            "(0.05, 2] m",
        )?;
        check_range("drivetrain.efficiency", self.efficiency, 0.0, 1.0, "(0, 1]")?;
        check_teeth("chainrings", &self.chainrings)?;
        check_teeth("cassette", &self.cassette)?;
        let mut cogs = self.cassette.clone();
        cogs.sort_unstable_by(|a, b| b.cmp(a));
        if let Some(w) = cogs.windows(2).find(|w| w[0] == w[1]) {
            return Err(DrivetrainError::DuplicateCog { teeth: w[0] });
        }
        if !self.chainrings.contains(&self.front_teeth) {
            return Err(DrivetrainError::UnknownChainring {
                front: self.front_teeth,
                chainrings: self.chainrings.clone(),
            });
        }
        let drivetrain = Drivetrain {
            crank_length_m: self.crank_length_m,
            wheel_radius_m: self.wheel_radius_m,
            efficiency: self.efficiency,
            front_teeth: self.front_teeth,
            cogs,
        };
        let gear = drivetrain.check_gear("drivetrain.gear", self.gear as i64)?;
        Ok((drivetrain, gear))
    }
}

impl Drivetrain {
    /// Checks a drivetrain read from a saved state as [`DrivetrainSpec::build`]
    /// checks a spec (lengths, efficiency, teeth, distinct cogs, largest first).
    pub fn validate(&self) -> Result<(), DrivetrainError> {
        let spec = DrivetrainSpec {
            crank_length_m: self.crank_length_m,
            wheel_radius_m: self.wheel_radius_m,
            efficiency: self.efficiency,
            chainrings: vec![self.front_teeth],
            cassette: self.cogs.clone(),
            front_teeth: self.front_teeth,
            gear: 1,
        };
        let (built, _) = spec.build()?;
        if built.cogs != self.cogs {
            return Err(DrivetrainError::CogOrder {
                cogs: self.cogs.clone(),
            });
        }
        Ok(())
    }

    /// Number of gears (cogs on the cassette).
    pub fn gear_count(&self) -> usize {
        self.cogs.len()
    }

    /// Validates a 1-based gear; `field` names its source in the error.
    pub fn check_gear(&self, field: &str, gear: i64) -> Result<usize, DrivetrainError> {
        if gear >= 1 && gear as usize <= self.cogs.len() {
            Ok(gear as usize)
        } else {
            Err(DrivetrainError::Gear {
                field: field.to_owned(),
                gear,
                count: self.cogs.len(),
            })
        }
    }

    /// Saturates a gear to `1..=gear_count()` (the thesis's saturation block).
    pub fn saturate_gear(&self, gear: i64) -> usize {
        gear.clamp(1, self.cogs.len() as i64) as usize
    }

    /// Cog teeth `N_rear` of a gear, which must be valid (see [`Self::check_gear`]).
    pub fn rear_teeth(&self, gear: usize) -> u32 {
        self.cogs[gear - 1]
    }

    /// Gear ratio `G = N_rear / N_front` of a valid gear (thesis section 2.2).
    pub fn ratio(&self, gear: usize) -> f64 {
        f64::from(self.rear_teeth(gear)) / f64::from(self.front_teeth)
    }

    /// Propulsion per unit crank force at ratio 1, `η L_c / R_w` (eq 2-7).
    pub fn propulsion_gain(&self) -> f64 {
        self.efficiency * self.crank_length_m / self.wheel_radius_m
    }

    /// Cadence, rpm, at speed `v` m/s and ratio `G` (eq 2-26, [`cadence_rpm`]).
    pub fn cadence_rpm(&self, speed_mps: f64, ratio: f64) -> f64 {
        cadence_rpm(speed_mps, ratio, self.wheel_radius_m)
    }

    /// The gear whose cog has `rear_teeth`, if any.
    pub fn gear_of_cog(&self, rear_teeth: u32) -> Option<usize> {
        self.cogs.iter().position(|&t| t == rear_teeth).map(|i| i + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_the_thesis_42_13() {
        let (dt, gear) = DrivetrainSpec::default().build().unwrap();
        assert_eq!(dt.rear_teeth(gear), 13);
        assert!((dt.ratio(gear) - 0.3095238095238095).abs() < 1e-15);
        assert_eq!(dt.rear_teeth(1), 32);
        assert_eq!(dt.gear_count(), 8);
    }

    #[test]
    fn cadence_matches_eq_2_26_by_hand() {
        let (dt, _) = DrivetrainSpec::default().build().unwrap();
        // 10 m/s at G = 1: 60·10/(2π·0.325) = 293.8245 rpm.
        assert!((dt.cadence_rpm(10.0, 1.0) - 293.824_510_323_5).abs() < 1e-6);
    }

    #[test]
    fn saturates_and_checks_gears() {
        let (dt, _) = DrivetrainSpec::default().build().unwrap();
        assert_eq!(dt.saturate_gear(0), 1);
        assert_eq!(dt.saturate_gear(12), 8);
        let err = dt.check_gear("gear", 9).unwrap_err().to_string();
        assert_eq!(err, "gear = 9 is outside the allowed range 1..=8");
    }

    #[test]
    fn rejects_invalid_specs() {
        let bad = |f: fn(&mut DrivetrainSpec)| {
            let mut s = DrivetrainSpec::default();
            f(&mut s);
            s.build().unwrap_err().to_string()
        };
        assert!(bad(|s| s.wheel_radius_m = 0.0).contains("wheel_radius_m = 0"));
        assert!(bad(|s| s.efficiency = 1.2).contains("(0, 1]"));
        assert!(bad(|s| s.efficiency = f64::NAN).contains("efficiency"));
        assert!(bad(|s| s.cassette.clear()).contains("cassette is empty"));
        assert!(bad(|s| s.cassette = vec![11, 11]).contains("twice"));
        assert!(bad(|s| s.front_teeth = 50).contains("front_teeth = 50"));
        assert!(bad(|s| s.gear = 0).contains("drivetrain.gear = 0"));
        assert!(bad(|s| s.chainrings = vec![0]).contains("chainrings[0]"));
    }

    #[test]
    fn lengths_are_bounded_away_from_zero() {
        let bad = |f: fn(&mut DrivetrainSpec)| {
            let mut s = DrivetrainSpec::default();
            f(&mut s);
            s.build().unwrap_err().to_string()
        };
        assert_eq!(
            bad(|s| s.wheel_radius_m = 1e-300),
            "drivetrain.wheel_radius_m = 1e-300 is outside the allowed range (0.05, 2] m"
        );
        assert_eq!(
            bad(|s| s.crank_length_m = 0.01),
            "drivetrain.crank_length_m = 0.01 is outside the allowed range (0.01, 1] m"
        );
        assert_eq!(
            bad(|s| s.efficiency = 1.2),
            "drivetrain.efficiency = 1.2 is outside the allowed range (0, 1]"
        );
    }
}

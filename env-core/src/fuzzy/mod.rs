//! Mamdani fuzzy inference with MATLAB Fuzzy Logic Toolbox semantics, and
//! MATLAB `.fis` file I/O.
//!
//! - [`membership`]: the MF types (`trimf`, `trapmf`, `gaussmf`, …).
//! - [`ops`]: AND / OR / implication / aggregation / defuzzifier choices.
//! - [`defuzzify`]: MATLAB `defuzz` on a sampled set.
//! - [`FisSpec`]: the plain-data system (MATLAB's `fis` structure).
//! - [`FuzzySystem`]: the compiled system; `evaluate*` is MATLAB `evalfis`
//!   on `n_points` output samples (default 101), allocation-free via
//!   [`Scratch`].
//! - [`parse_fis`] / [`write_fis`]: MATLAB `readfis` / `writefis`.
//! - [`thesis_force_controller`] / [`thesis_gear_shifter`]: the two systems
//!   of Parks (2010), chapter 3, shipped as `baselines/fuzzy/*.fis`.
//!
//! ```
//! use velogym_core::fuzzy::thesis_force_controller;
//! let fis = thesis_force_controller();
//! let mut scratch = fis.scratch();
//! let (df, flags) = fis.evaluate_scalar(&[50.0, 0.0], &mut scratch).unwrap();
//! assert!((df - 0.7).abs() < 1e-9 && !flags.any_no_rule_fired());
//! ```

#![warn(missing_docs)]

mod batch;
mod defuzz;
mod error;
mod fis;
pub mod membership;
pub mod ops;
mod spec;
mod system;

pub use defuzz::defuzzify;
pub use error::FuzzyError;
pub use fis::{format_number, parse_fis, write_fis};
pub use membership::{MembershipFunction, MfKind};
pub use ops::{AggMethod, AndMethod, DefuzzMethod, ImpMethod, OrMethod};
pub use spec::{Connection, FisSpec, NamedMf, Rule, Variable, MAX_VARIABLES};
pub use system::{EvalFlags, Evaluation, FuzzySystem, Scratch, DEFAULT_POINTS, MAX_POINTS};

/// The thesis's cadence controller (`forcecontrol.fis`, Tables 3-2..3-6):
/// inputs `RPMerr` (preferred − actual cadence, rpm) and `RPMrate` (rpm/s),
/// output `force` (change of the force fraction), centroid.
pub const FORCE_CONTROLLER_FIS: &str = include_str!("../../../baselines/fuzzy/forcecontrol.fis");

/// The thesis's gear shifter (`gearshift.fis`, Tables 3-7..3-10): input
/// `cadenceErr` (rpm), output `shift` (gears), bisector.
pub const GEAR_SHIFTER_FIS: &str = include_str!("../../../baselines/fuzzy/gearshift.fis");

impl FuzzySystem {
    /// Parses `.fis` text and compiles it with 101 output samples
    /// (MATLAB `readfis` followed by `evalfis`).
    pub fn from_fis_str(text: &str) -> Result<Self, FuzzyError> {
        FuzzySystem::new(parse_fis(text)?)
    }

    /// Writes the system as canonical `.fis` text (MATLAB `writefis`).
    pub fn to_fis_string(&self) -> String {
        write_fis(self.spec())
    }
}

impl FisSpec {
    /// Parses `.fis` text (MATLAB `readfis`).
    pub fn from_fis_str(text: &str) -> Result<Self, FuzzyError> {
        parse_fis(text)
    }

    /// Writes canonical `.fis` text (MATLAB `writefis`).
    pub fn to_fis_string(&self) -> String {
        write_fis(self)
    }
}

impl std::str::FromStr for FuzzySystem {
    type Err = FuzzyError;

    /// Same as [`FuzzySystem::from_fis_str`].
    fn from_str(text: &str) -> Result<Self, FuzzyError> {
        FuzzySystem::from_fis_str(text)
    }
}

impl std::fmt::Display for FuzzySystem {
    /// Writes the `.fis` text.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.to_fis_string())
    }
}

/// The thesis force (cadence) controller, parsed from [`FORCE_CONTROLLER_FIS`].
///
/// # Panics
/// Never in practice: the embedded constant is valid, which the test suite
/// checks; `expect` is used on that constant only.
pub fn thesis_force_controller() -> FuzzySystem {
    FuzzySystem::from_fis_str(FORCE_CONTROLLER_FIS).expect("embedded forcecontrol.fis is valid")
}

/// The thesis gear shifter, parsed from [`GEAR_SHIFTER_FIS`].
///
/// # Panics
/// Never in practice: the embedded constant is valid, which the test suite
/// checks; `expect` is used on that constant only.
pub fn thesis_gear_shifter() -> FuzzySystem {
    FuzzySystem::from_fis_str(GEAR_SHIFTER_FIS).expect("embedded gearshift.fis is valid")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_systems_parse_and_round_trip() {
        for text in [FORCE_CONTROLLER_FIS, GEAR_SHIFTER_FIS] {
            let spec = parse_fis(text).expect("embedded file parses");
            assert_eq!(write_fis(&spec), text);
        }
        assert_eq!(thesis_force_controller().num_inputs(), 2);
        assert_eq!(thesis_gear_shifter().num_inputs(), 1);
    }
}

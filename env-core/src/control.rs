//! The thesis's fuzzy controllers (chapter 3), working from measured
//! signals only: the cadence and its filtered rate.
//!
//! - [`FuzzyForceController`] (3.2): cadence error `preferred − cadence` and
//!   the filtered cadence rate (eq 3-1) → a change of the force fraction,
//!   added to the previous fraction and saturated to [0, 1].
//! - [`FuzzyShifter`] (3.3): cadence error → a shift, rounded, added to the
//!   gear and saturated to the cassette. velogym adds a minimum time between
//!   shifts (`min_shift_interval_s`), the "rate limiter" the thesis tried in
//!   4.3.1; 0 evaluates the shifter at every control step as the thesis did.
//!
//! Each input is saturated to its fuzzy variable's range before evaluation
//! (like a Simulink Saturation block in front of the fuzzy block): the engine
//! itself evaluates out-of-range inputs as MATLAB does, and the controllers
//! choose to clip. They clip to just inside the range ([`RANGE_INSET`] of its
//! width), because the thesis's shoulder MFs (`veryFast`, `verySlow`,
//! `tooFast`, `tooSlow`) have their feet exactly at the range ends: clipped
//! onto the end, a cadence far off target would fire no rule and get no
//! correction at all, while just inside it fires the shoulder rule alone and
//! gets that rule's full consequent, as the thesis intends.
//!
//! Both serialize as their `.fis` text plus settings, so a ride or an
//! environment holding one can be saved and restored.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::check::RangeError;
use crate::drivetrain::Drivetrain;
use crate::fuzzy::{
    thesis_force_controller, thesis_gear_shifter, FuzzyError, FuzzySystem, Scratch, FORCE_CONTROLLER_FIS,
    GEAR_SHIFTER_FIS,
};

/// Preferred cadence of the thesis's runs, rpm (section 4.2).
pub const THESIS_PREFERRED_CADENCE_RPM: f64 = 95.0;

/// Default minimum time between two shifts of the fuzzy shifter, s. With 0
/// (the thesis's continuous shifter) the shifter chatters on the thesis's
/// shift test: [`crate::reproduce::choices`] counts its shifts a minute with
/// 0 and with this default.
pub const DEFAULT_MIN_SHIFT_INTERVAL_S: f64 = 1.0;

/// An invalid controller setting or `.fis` system.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ControlError {
    /// A setting outside its range.
    #[error(transparent)]
    OutOfRange(#[from] RangeError),
    /// A `.fis` system with the wrong number of inputs or outputs.
    #[error("{controller} needs a fuzzy system with {inputs} input(s) and 1 output, got {got_inputs} and {got_outputs}")]
    Shape {
        /// Which controller.
        controller: &'static str,
        /// Inputs needed.
        inputs: usize,
        /// Inputs of the system given.
        got_inputs: usize,
        /// Outputs of the system given.
        got_outputs: usize,
    },
    /// The `.fis` text did not parse or validate.
    #[error(transparent)]
    Fuzzy(#[from] FuzzyError),
}

fn check_cadence(field: &'static str, rpm: f64) -> Result<f64, ControlError> {
    Ok(crate::check::check(
        field,
        rpm,
        rpm > 0.0 && rpm <= 300.0,
        "(0, 300] rpm",
    )?)
}

fn check_shape(controller: &'static str, system: &FuzzySystem, inputs: usize) -> Result<(), ControlError> {
    if system.num_inputs() == inputs && system.num_outputs() == 1 {
        Ok(())
    } else {
        Err(ControlError::Shape {
            controller,
            inputs,
            got_inputs: system.num_inputs(),
            got_outputs: system.num_outputs(),
        })
    }
}

/// How far inside a fuzzy input's range the controllers clip, as a fraction
/// of the range's width.
pub const RANGE_INSET: f64 = 1e-9;

/// Saturates `x` to just inside a fuzzy input's range.
fn clip_to(system: &FuzzySystem, input: usize, x: f64) -> f64 {
    let [lo, hi] = system.spec().inputs[input].range;
    let inset = RANGE_INSET * (hi - lo);
    x.clamp(lo + inset, hi - inset)
}

/// Evaluates a validated single-output system; the inputs are clipped
/// finite numbers, so evaluation cannot fail, and a failure would mean "no
/// change" (the midpoint convention of a system where nothing fires).
fn evaluate(system: &FuzzySystem, inputs: &[f64], scratch: &mut Scratch) -> f64 {
    system
        .evaluate_scalar(inputs, scratch)
        .map(|(y, _)| y)
        .unwrap_or(0.0)
}

/// Serialized form of a controller: its `.fis` text and settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerState {
    /// The `.fis` text of the fuzzy system.
    pub fis: String,
    /// Preferred cadence, rpm.
    pub preferred_cadence_rpm: f64,
    /// Shifter only: minimum time between shifts, s.
    #[serde(default)]
    pub min_shift_interval_s: f64,
    /// Shifter only: time since the last shift, s.
    #[serde(default)]
    pub since_shift_s: f64,
}

/// The thesis's cadence controller through pedal force (3.2, Tables 3-2..3-6).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(try_from = "ControllerState", into = "ControllerState")]
pub struct FuzzyForceController {
    system: FuzzySystem,
    scratch: Scratch,
    preferred_cadence_rpm: f64,
}

impl FuzzyForceController {
    /// The thesis's `forcecontrol.fis` holding `preferred_cadence_rpm` in (0, 300].
    pub fn new(preferred_cadence_rpm: f64) -> Result<Self, ControlError> {
        Self::with_system(thesis_force_controller(), preferred_cadence_rpm)
    }

    /// A controller from any 2-input (error rpm, rate rpm/s), 1-output system.
    pub fn with_system(system: FuzzySystem, preferred_cadence_rpm: f64) -> Result<Self, ControlError> {
        check_shape("the force controller", &system, 2)?;
        let preferred_cadence_rpm = check_cadence("preferred_cadence_rpm", preferred_cadence_rpm)?;
        Ok(FuzzyForceController {
            scratch: system.scratch(),
            system,
            preferred_cadence_rpm,
        })
    }

    /// Preferred cadence, rpm.
    pub fn preferred_cadence_rpm(&self) -> f64 {
        self.preferred_cadence_rpm
    }

    /// The fuzzy output: change of the force fraction for a cadence (rpm)
    /// and filtered cadence rate (rpm/s), inputs clipped to their ranges.
    pub fn force_change(&mut self, cadence_rpm: f64, cadence_rate_rpm_s: f64) -> f64 {
        let error = clip_to(&self.system, 0, self.preferred_cadence_rpm - cadence_rpm);
        let rate = clip_to(&self.system, 1, cadence_rate_rpm_s);
        evaluate(&self.system, &[error, rate], &mut self.scratch)
    }

    /// The next force fraction: the previous one plus the fuzzy output,
    /// saturated to [0, 1] (thesis Figure 3-14).
    pub fn next_fraction(&mut self, cadence_rpm: f64, cadence_rate_rpm_s: f64, fraction: f64) -> f64 {
        (fraction + self.force_change(cadence_rpm, cadence_rate_rpm_s)).clamp(0.0, 1.0)
    }
}

impl From<FuzzyForceController> for ControllerState {
    fn from(c: FuzzyForceController) -> Self {
        ControllerState {
            fis: c.system.to_fis_string(),
            preferred_cadence_rpm: c.preferred_cadence_rpm,
            min_shift_interval_s: 0.0,
            since_shift_s: 0.0,
        }
    }
}

impl TryFrom<ControllerState> for FuzzyForceController {
    type Error = ControlError;
    fn try_from(s: ControllerState) -> Result<Self, ControlError> {
        let system = if s.fis == FORCE_CONTROLLER_FIS {
            thesis_force_controller()
        } else {
            s.fis.parse()?
        };
        FuzzyForceController::with_system(system, s.preferred_cadence_rpm)
    }
}

/// The thesis's gear shifter (3.3, Tables 3-7..3-10) and gear selector.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(try_from = "ControllerState", into = "ControllerState")]
pub struct FuzzyShifter {
    system: FuzzySystem,
    scratch: Scratch,
    preferred_cadence_rpm: f64,
    min_shift_interval_s: f64,
    since_shift_s: f64,
}

impl FuzzyShifter {
    /// The thesis's `gearshift.fis` holding `preferred_cadence_rpm`, shifting at
    /// most once per `min_shift_interval_s` (≥ 0, s).
    pub fn new(preferred_cadence_rpm: f64, min_shift_interval_s: f64) -> Result<Self, ControlError> {
        Self::with_system(thesis_gear_shifter(), preferred_cadence_rpm, min_shift_interval_s)
    }

    /// A shifter from any 1-input (error rpm), 1-output (gears) system.
    pub fn with_system(
        system: FuzzySystem,
        preferred_cadence_rpm: f64,
        min_shift_interval_s: f64,
    ) -> Result<Self, ControlError> {
        check_shape("the gear shifter", &system, 1)?;
        let preferred_cadence_rpm = check_cadence("preferred_cadence_rpm", preferred_cadence_rpm)?;
        crate::check::in_range(
            "min_shift_interval_s",
            min_shift_interval_s,
            0.0,
            600.0,
            "[0, 600] s",
        )?;
        Ok(FuzzyShifter {
            scratch: system.scratch(),
            system,
            preferred_cadence_rpm,
            min_shift_interval_s,
            since_shift_s: f64::INFINITY,
        })
    }

    /// Preferred cadence, rpm.
    pub fn preferred_cadence_rpm(&self) -> f64 {
        self.preferred_cadence_rpm
    }

    /// The fuzzy output rounded to whole gears (MATLAB `round`: halves away
    /// from zero) for a cadence in rpm; positive = harder.
    pub fn shift(&mut self, cadence_rpm: f64) -> i64 {
        let error = clip_to(&self.system, 0, self.preferred_cadence_rpm - cadence_rpm);
        evaluate(&self.system, &[error], &mut self.scratch).round() as i64
    }

    /// The gear selector (thesis Figure 3-22): `dt_s` after the previous
    /// call, the new gear for the current `gear` and cadence, saturated to
    /// the cassette; holds the gear until `min_shift_interval_s` has passed
    /// since the last shift.
    pub fn next_gear(&mut self, cadence_rpm: f64, gear: usize, drivetrain: &Drivetrain, dt_s: f64) -> usize {
        self.since_shift_s += dt_s.max(0.0);
        if self.since_shift_s < self.min_shift_interval_s {
            return gear;
        }
        let next = drivetrain.saturate_gear(gear as i64 + self.shift(cadence_rpm));
        if next != gear {
            self.since_shift_s = 0.0;
        }
        next
    }
}

impl From<FuzzyShifter> for ControllerState {
    fn from(c: FuzzyShifter) -> Self {
        ControllerState {
            fis: c.system.to_fis_string(),
            preferred_cadence_rpm: c.preferred_cadence_rpm,
            min_shift_interval_s: c.min_shift_interval_s,
            since_shift_s: if c.since_shift_s.is_finite() {
                c.since_shift_s
            } else {
                f64::MAX
            },
        }
    }
}

impl TryFrom<ControllerState> for FuzzyShifter {
    type Error = ControlError;
    fn try_from(s: ControllerState) -> Result<Self, ControlError> {
        let system = if s.fis == GEAR_SHIFTER_FIS {
            thesis_gear_shifter()
        } else {
            s.fis.parse()?
        };
        let mut shifter = FuzzyShifter::with_system(system, s.preferred_cadence_rpm, s.min_shift_interval_s)?;
        if s.since_shift_s.is_nan() || s.since_shift_s < 0.0 {
            return Err(RangeError::new("since_shift_s", s.since_shift_s, "[0, inf) s").into());
        }
        shifter.since_shift_s = s.since_shift_s;
        Ok(shifter)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drivetrain::DrivetrainSpec;

    #[test]
    fn force_controller_pushes_toward_the_set_point() {
        let mut c = FuzzyForceController::new(95.0).unwrap();
        assert!(c.force_change(40.0, 0.0) > 0.5, "far too slow: lots more");
        assert!(c.force_change(150.0, 0.0) < -0.5, "far too fast: way less");
        assert!(c.force_change(95.0, 0.0).abs() < 1e-12, "on target: none");
        assert!(c.force_change(95.0, 5.0) < 0.0, "on target, accelerating: less");
        assert_eq!(c.next_fraction(40.0, 0.0, 0.9), 1.0, "saturated");
        // Far outside the RPMerr range is clipped, not "no rule fired".
        assert!(
            (c.force_change(1000.0, 0.0) + 0.7).abs() < 1e-6,
            "{}",
            c.force_change(1000.0, 0.0)
        );
        assert!((c.force_change(-500.0, 0.0) - 0.7).abs() < 1e-6);
    }

    #[test]
    fn shifter_shifts_up_when_spinning_and_down_when_grinding() {
        let (dt, _) = DrivetrainSpec::default().build().unwrap();
        let mut s = FuzzyShifter::new(95.0, 0.0).unwrap();
        assert_eq!(s.shift(95.0), 0);
        assert_eq!(s.shift(1000.0), 2, "far too fast is clipped, still fastUp");
        assert_eq!(s.shift(125.0), 2);
        assert_eq!(s.shift(105.0), 1);
        assert_eq!(s.shift(85.0), -1);
        assert_eq!(s.next_gear(60.0, 1, &dt, 0.1), 1, "saturated at the largest cog");
        assert_eq!(
            s.next_gear(200.0, 8, &dt, 0.1),
            8,
            "saturated at the smallest cog"
        );
    }

    #[test]
    fn shifter_respects_the_minimum_interval() {
        let (dt, _) = DrivetrainSpec::default().build().unwrap();
        let mut s = FuzzyShifter::new(95.0, 1.0).unwrap();
        assert_eq!(s.next_gear(125.0, 3, &dt, 0.1), 5);
        assert_eq!(s.next_gear(125.0, 5, &dt, 0.5), 5, "held");
        assert_eq!(s.next_gear(125.0, 5, &dt, 0.5), 7, "1 s later");
    }

    #[test]
    fn controllers_serialize_and_restore() {
        let mut s = FuzzyShifter::new(90.0, 2.0).unwrap();
        let (dt, _) = DrivetrainSpec::default().build().unwrap();
        s.next_gear(130.0, 3, &dt, 0.1);
        let json = serde_json::to_string(&s).unwrap();
        let mut back: FuzzyShifter = serde_json::from_str(&json).unwrap();
        assert_eq!(
            back.next_gear(130.0, 5, &dt, 1.0),
            s.next_gear(130.0, 5, &dt, 1.0)
        );
        let c = FuzzyForceController::new(80.0).unwrap();
        let back: FuzzyForceController = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back.preferred_cadence_rpm(), 80.0);
    }

    #[test]
    fn rejects_bad_settings_and_shapes() {
        assert!(FuzzyForceController::new(0.0)
            .unwrap_err()
            .to_string()
            .contains("preferred_cadence_rpm = 0"));
        assert!(FuzzyShifter::new(95.0, -1.0).is_err());
        let err = FuzzyForceController::with_system(thesis_gear_shifter(), 95.0).unwrap_err();
        assert!(matches!(err, ControlError::Shape { .. }));
    }
}

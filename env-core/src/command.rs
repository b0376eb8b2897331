//! Commands of a scenario: the force fraction and the gear over time, open
//! loop (constants, time tables) or closed loop (the thesis's fuzzy
//! controllers of [`crate::control`]).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::check::RangeError;

use crate::control::{
    ControlError, FuzzyForceController, FuzzyShifter, DEFAULT_MIN_SHIFT_INTERVAL_S,
    THESIS_PREFERRED_CADENCE_RPM,
};
use crate::fuzzy::FuzzySystem;

fn thesis_cadence() -> f64 {
    THESIS_PREFERRED_CADENCE_RPM
}

fn default_shift_interval() -> f64 {
    DEFAULT_MIN_SHIFT_INTERVAL_S
}

/// How a time table is read between its entries.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    /// Hold each entry's value until the next entry's time.
    #[default]
    Step,
    /// Interpolate linearly between entries; hold the ends.
    Linear,
}

/// The pedal-force command, as a fraction of the rider's weight.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ForceCommand {
    /// A constant fraction in [0, 1].
    Constant {
        /// Force fraction `f`.
        fraction: f64,
    },
    /// A time table `[[t_s, fraction], …]`, times strictly increasing from ≥ 0.
    Schedule {
        /// The entries.
        table: Vec<(f64, f64)>,
        /// Step (default) or linear.
        #[serde(default)]
        interpolation: Interpolation,
    },
    /// The thesis's fuzzy cadence controller (3.2): at each control step the
    /// fuzzy output is added to the previous fraction, saturated to [0, 1].
    Fuzzy {
        /// Preferred cadence, rpm, in (0, 300]; default 95 (thesis 4.2).
        #[serde(default = "thesis_cadence")]
        preferred_cadence_rpm: f64,
        /// The fraction before the first control step, in [0, 1]; default 0.
        #[serde(default)]
        initial_fraction: f64,
        /// A `.fis` file to use instead of `baselines/fuzzy/forcecontrol.fis`
        /// (relative to the scenario's folder).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        fis: Option<PathBuf>,
    },
}

impl Default for ForceCommand {
    /// The thesis's uncontrolled runs: force = the rider's weight.
    fn default() -> Self {
        ForceCommand::Constant { fraction: 1.0 }
    }
}

/// The gear command.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ShiftCommand {
    /// Stay in `drivetrain.gear`.
    #[default]
    Fixed,
    /// A time table `[[t_s, gear], …]`: each gear holds until the next entry;
    /// before the first entry, `drivetrain.gear`.
    Schedule {
        /// The entries.
        table: Vec<(f64, i64)>,
    },
    /// The thesis's fuzzy gear shifter and gear selector (3.3), changing gears.
    Fuzzy {
        /// Preferred cadence, rpm, in (0, 300]; default 95.
        #[serde(default = "thesis_cadence")]
        preferred_cadence_rpm: f64,
        /// Minimum time between shifts, s, in [0, 600]; default 1 (0 shifts
        /// at every control step as the thesis did, which chatters).
        #[serde(default = "default_shift_interval")]
        min_shift_interval_s: f64,
        /// A `.fis` file to use instead of `baselines/fuzzy/gearshift.fis`.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        fis: Option<PathBuf>,
    },
}

/// An invalid command.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CommandError {
    /// A value outside its range (the field is e.g. `force.table[2][1]`).
    #[error(transparent)]
    OutOfRange(#[from] RangeError),
    /// An empty table.
    #[error("{field} is empty: give at least one [t_s, value] entry")]
    EmptyTable {
        /// The table's field.
        field: &'static str,
    },
    /// A fuzzy controller's settings or `.fis` file.
    #[error("{field}: {source}")]
    Controller {
        /// `force` or `shift`.
        field: &'static str,
        /// What is wrong.
        source: ControlError,
    },
    /// A `.fis` file that cannot be read.
    #[error("{field}.fis: cannot read {path}: {message}")]
    FisFile {
        /// `force` or `shift`.
        field: &'static str,
        /// The path.
        path: PathBuf,
        /// The I/O error.
        message: String,
    },
    /// Times not strictly increasing.
    #[error("{field}[{index}][0] = {time} s must be greater than the previous entry's {previous} s")]
    Unordered {
        /// The table's field.
        field: &'static str,
        /// The entry.
        index: usize,
        /// Its time.
        time: f64,
        /// The previous entry's time.
        previous: f64,
    },
}

fn check_times<T>(field: &'static str, table: &[(f64, T)]) -> Result<(), CommandError> {
    if table.is_empty() {
        return Err(CommandError::EmptyTable { field });
    }
    for (i, (t, _)) in table.iter().enumerate() {
        if !t.is_finite() || *t < 0.0 {
            return Err(RangeError::new(format!("{field}[{i}][0]"), *t, "[0, inf) s").into());
        }
        if i > 0 && *t <= table[i - 1].0 {
            return Err(CommandError::Unordered {
                field,
                index: i,
                time: *t,
                previous: table[i - 1].0,
            });
        }
    }
    Ok(())
}

fn check_fraction(field: String, f: f64) -> Result<(), CommandError> {
    crate::check::in_range(field, f, 0.0, 1.0, "[0, 1]")?;
    Ok(())
}

/// Index of the last entry at or before `t`, if any.
fn entry_at<T>(table: &[(f64, T)], t: f64) -> Option<usize> {
    table.partition_point(|(ti, _)| *ti <= t).checked_sub(1)
}

/// Loads a custom `.fis` (relative paths against `base_dir`), if one is named.
fn load_system(
    field: &'static str,
    fis: &Option<PathBuf>,
    base_dir: Option<&Path>,
) -> Result<Option<FuzzySystem>, CommandError> {
    let Some(path) = fis else { return Ok(None) };
    let path = match base_dir {
        Some(dir) if path.is_relative() => dir.join(path),
        _ => path.clone(),
    };
    let text = std::fs::read_to_string(&path).map_err(|e| CommandError::FisFile {
        field,
        path: path.clone(),
        message: e.to_string(),
    })?;
    let system = text
        .parse::<FuzzySystem>()
        .map_err(|e| CommandError::Controller {
            field,
            source: e.into(),
        })?;
    Ok(Some(system))
}

impl ForceCommand {
    /// The closed-loop controller of a `Fuzzy` command (`None` for open loop).
    pub fn controller(&self, base_dir: Option<&Path>) -> Result<Option<FuzzyForceController>, CommandError> {
        let ForceCommand::Fuzzy {
            preferred_cadence_rpm,
            fis,
            ..
        } = self
        else {
            return Ok(None);
        };
        let wrap = |source| CommandError::Controller {
            field: "force",
            source,
        };
        let controller = match load_system("force", fis, base_dir)? {
            Some(system) => FuzzyForceController::with_system(system, *preferred_cadence_rpm),
            None => FuzzyForceController::new(*preferred_cadence_rpm),
        };
        controller.map(Some).map_err(wrap)
    }

    /// Checks every value.
    pub fn validate(&self) -> Result<(), CommandError> {
        match self {
            ForceCommand::Constant { fraction } => check_fraction("force.fraction".into(), *fraction),
            ForceCommand::Fuzzy { initial_fraction, .. } => {
                check_fraction("force.initial_fraction".into(), *initial_fraction)
            }
            ForceCommand::Schedule { table, .. } => {
                check_times("force.table", table)?;
                for (i, (_, f)) in table.iter().enumerate() {
                    check_fraction(format!("force.table[{i}][1]"), *f)?;
                }
                Ok(())
            }
        }
    }

    /// The fraction commanded at `t_s` by an open-loop command; a fuzzy
    /// command's initial fraction.
    pub fn fraction_at(&self, t_s: f64) -> f64 {
        match self {
            ForceCommand::Constant { fraction } => *fraction,
            ForceCommand::Fuzzy { initial_fraction, .. } => *initial_fraction,
            ForceCommand::Schedule { table, interpolation } => match entry_at(table, t_s) {
                None => table[0].1,
                Some(i) => match (interpolation, table.get(i + 1)) {
                    (Interpolation::Linear, Some(&(t1, f1))) => {
                        let (t0, f0) = table[i];
                        f0 + (f1 - f0) * (t_s - t0) / (t1 - t0)
                    }
                    _ => table[i].1,
                },
            },
        }
    }
}

impl ShiftCommand {
    /// The closed-loop shifter of a `Fuzzy` command (`None` for open loop).
    pub fn controller(&self, base_dir: Option<&Path>) -> Result<Option<FuzzyShifter>, CommandError> {
        let ShiftCommand::Fuzzy {
            preferred_cadence_rpm,
            min_shift_interval_s,
            fis,
        } = self
        else {
            return Ok(None);
        };
        let wrap = |source| CommandError::Controller {
            field: "shift",
            source,
        };
        let shifter = match load_system("shift", fis, base_dir)? {
            Some(system) => FuzzyShifter::with_system(system, *preferred_cadence_rpm, *min_shift_interval_s),
            None => FuzzyShifter::new(*preferred_cadence_rpm, *min_shift_interval_s),
        };
        shifter.map(Some).map_err(wrap)
    }

    /// Checks the times and that every gear is in `1..=gear_count`.
    pub fn validate(&self, gear_count: usize) -> Result<(), CommandError> {
        match self {
            ShiftCommand::Fixed | ShiftCommand::Fuzzy { .. } => Ok(()),
            ShiftCommand::Schedule { table } => {
                check_times("shift.table", table)?;
                for (i, (_, g)) in table.iter().enumerate() {
                    if *g < 1 || *g as usize > gear_count {
                        return Err(RangeError::new(
                            format!("shift.table[{i}][1]"),
                            *g as f64,
                            format!("1..={gear_count}"),
                        )
                        .into());
                    }
                }
                Ok(())
            }
        }
    }

    /// The gear commanded at `t_s` by a schedule, or `None` to keep the
    /// current one (fixed, or decided by a fuzzy shifter).
    pub fn gear_at(&self, t_s: f64) -> Option<usize> {
        match self {
            ShiftCommand::Fixed | ShiftCommand::Fuzzy { .. } => None,
            ShiftCommand::Schedule { table } => entry_at(table, t_s).map(|i| table[i].1 as usize),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedules_step_and_interpolate() {
        let table = vec![(1.0, 0.2), (3.0, 0.6)];
        let step = ForceCommand::Schedule {
            table: table.clone(),
            interpolation: Interpolation::Step,
        };
        let linear = ForceCommand::Schedule {
            table,
            interpolation: Interpolation::Linear,
        };
        assert_eq!(step.fraction_at(0.0), 0.2);
        assert_eq!(step.fraction_at(2.9), 0.2);
        assert_eq!(step.fraction_at(3.0), 0.6);
        assert!((linear.fraction_at(2.0) - 0.4).abs() < 1e-15);
        assert_eq!(linear.fraction_at(10.0), 0.6);
    }

    #[test]
    fn gear_schedule_holds_until_the_next_entry() {
        let cmd = ShiftCommand::Schedule {
            table: vec![(5.0, 3), (8.0, 1)],
        };
        assert_eq!(cmd.gear_at(4.9), None);
        assert_eq!(cmd.gear_at(5.0), Some(3));
        assert_eq!(cmd.gear_at(100.0), Some(1));
    }

    #[test]
    fn rejects_bad_tables() {
        let unordered = ForceCommand::Schedule {
            table: vec![(1.0, 0.2), (1.0, 0.3)],
            interpolation: Interpolation::Step,
        };
        assert!(unordered
            .validate()
            .unwrap_err()
            .to_string()
            .contains("force.table[1][0] = 1 s"));
        let high = ForceCommand::Constant { fraction: 1.5 };
        assert!(high
            .validate()
            .unwrap_err()
            .to_string()
            .contains("force.fraction = 1.5"));
        let gear = ShiftCommand::Schedule {
            table: vec![(0.0, 9)],
        };
        assert!(gear
            .validate(8)
            .unwrap_err()
            .to_string()
            .contains("shift.table[0][1] = 9"));
        let empty = ShiftCommand::Schedule { table: vec![] };
        assert!(empty.validate(8).is_err());
    }
}

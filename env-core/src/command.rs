//! Open-loop commands of a scenario: the force fraction and the gear over time.

use serde::{Deserialize, Serialize};
use thiserror::Error;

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
}

/// An invalid command.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CommandError {
    /// A value outside its range.
    #[error("{field} = {value} is outside the allowed range {allowed}")]
    OutOfRange {
        /// Where the value is, e.g. `force.table[2][1]`.
        field: String,
        /// The value given.
        value: f64,
        /// The allowed range, in words.
        allowed: String,
    },
    /// An empty table.
    #[error("{field} is empty: give at least one [t_s, value] entry")]
    EmptyTable {
        /// The table's field.
        field: &'static str,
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
            return Err(CommandError::OutOfRange {
                field: format!("{field}[{i}][0]"),
                value: *t,
                allowed: "[0, inf) s".into(),
            });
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
    if f.is_finite() && (0.0..=1.0).contains(&f) {
        Ok(())
    } else {
        Err(CommandError::OutOfRange {
            field,
            value: f,
            allowed: "[0, 1]".into(),
        })
    }
}

/// Index of the last entry at or before `t`, if any.
fn entry_at<T>(table: &[(f64, T)], t: f64) -> Option<usize> {
    table.partition_point(|(ti, _)| *ti <= t).checked_sub(1)
}

impl ForceCommand {
    /// Checks every value.
    pub fn validate(&self) -> Result<(), CommandError> {
        match self {
            ForceCommand::Constant { fraction } => check_fraction("force.fraction".into(), *fraction),
            ForceCommand::Schedule { table, .. } => {
                check_times("force.table", table)?;
                for (i, (_, f)) in table.iter().enumerate() {
                    check_fraction(format!("force.table[{i}][1]"), *f)?;
                }
                Ok(())
            }
        }
    }

    /// The fraction commanded at `t_s` (of a validated command).
    pub fn fraction_at(&self, t_s: f64) -> f64 {
        match self {
            ForceCommand::Constant { fraction } => *fraction,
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
    /// Checks the times and that every gear is in `1..=gear_count`.
    pub fn validate(&self, gear_count: usize) -> Result<(), CommandError> {
        match self {
            ShiftCommand::Fixed => Ok(()),
            ShiftCommand::Schedule { table } => {
                check_times("shift.table", table)?;
                for (i, (_, g)) in table.iter().enumerate() {
                    if *g < 1 || *g as usize > gear_count {
                        return Err(CommandError::OutOfRange {
                            field: format!("shift.table[{i}][1]"),
                            value: *g as f64,
                            allowed: format!("1..={gear_count}"),
                        });
                    }
                }
                Ok(())
            }
        }
    }

    /// The gear commanded at `t_s`, or `None` to keep the current one.
    pub fn gear_at(&self, t_s: f64) -> Option<usize> {
        match self {
            ShiftCommand::Fixed => None,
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

//! Scenario files: one ride described in TOML or JSON (one serde schema).
//!
//! Every section is optional and defaults to the thesis's setup (sports
//! preset, 42/13, flat, calm, force = rider weight, 60 s). Unknown keys are
//! errors, and every invalid value is reported with the file, the field, the
//! value and what is allowed.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::bike::{BikeError, BikeSpec};
use crate::command::{CommandError, ForceCommand, ShiftCommand};
use crate::course::{CourseError, CourseSpec};
use crate::drivetrain::{DrivetrainError, DrivetrainSpec};
use crate::dynamics::Model;
use crate::rider::{RiderError, RiderSpec};
use crate::sim::{Ride, SimConfig, SimError, Trace};
use crate::wind::{WindError, WindSpec};

/// Longest ride a scenario may ask for, s (one day).
pub const MAX_DURATION_S: f64 = 86_400.0;

/// Largest trace a scenario may ask for, bytes (4 GiB): about 14 million
/// rows (the samples and their columns), 16 days at the default 0.1 s control
/// period; checked before any allocation ([`Scenario::trace_bytes`]).
pub const MAX_TRACE_BYTES: u64 = 4 * crate::check::GIB;

/// Bytes of one trace row: the [`crate::sim::Sample`] and its copy as
/// [`crate::sim::TRACE_COLUMNS`] columns ([`Trace::columns`]).
pub const TRACE_ROW_BYTES: u64 =
    (std::mem::size_of::<crate::sim::Sample>() + 8 * crate::sim::TRACE_COLUMNS.len()) as u64;

/// A complete ride description.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Free-text name, used in plot titles.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The bicycle.
    #[serde(default)]
    pub bike: BikeSpec,
    /// The rider (mass defaults to the bike preset's rider).
    #[serde(default)]
    pub rider: RiderSpec,
    /// Crank, wheel, chainrings, cassette and the starting gear.
    #[serde(default)]
    pub drivetrain: DrivetrainSpec,
    /// The road's grade.
    #[serde(default)]
    pub course: CourseSpec,
    /// Head/tail wind.
    #[serde(default)]
    pub wind: WindSpec,
    /// The pedal-force command.
    #[serde(default)]
    pub force: ForceCommand,
    /// The gear command.
    #[serde(default)]
    pub shift: ShiftCommand,
    /// Speed at t = 0, m/s, in [0, 100].
    #[serde(default)]
    pub initial_speed_mps: f64,
    /// Length of the ride, s, in [control_period_s, 86400] (a day); rounded
    /// to whole control periods. Its trace (one row per control period)
    /// must also fit in [`MAX_TRACE_BYTES`].
    #[serde(default = "default_duration_s")]
    pub duration_s: f64,
    /// Step sizes.
    #[serde(default)]
    pub sim: SimConfig,
    /// Seed of the random wind.
    #[serde(default)]
    pub seed: u64,
}

fn default_duration_s() -> f64 {
    60.0
}

impl Default for Scenario {
    fn default() -> Self {
        Scenario {
            name: None,
            bike: BikeSpec::default(),
            rider: RiderSpec::default(),
            drivetrain: DrivetrainSpec::default(),
            course: CourseSpec::default(),
            wind: WindSpec::default(),
            force: ForceCommand::default(),
            shift: ShiftCommand::default(),
            initial_speed_mps: 0.0,
            duration_s: default_duration_s(),
            sim: SimConfig::default(),
            seed: 0,
        }
    }
}

/// What went wrong with a scenario.
#[derive(Debug, Error)]
pub enum ScenarioProblem {
    /// The file could not be read.
    #[error("cannot read the file: {0}")]
    Io(String),
    /// The file's extension is neither `.toml` nor `.json`.
    #[error("unknown scenario format {0:?}: use a .toml or .json file")]
    Format(String),
    /// The text is not valid TOML/JSON for the schema (includes unknown keys).
    #[error("{0}")]
    Parse(String),
    /// An invalid bicycle.
    #[error(transparent)]
    Bike(#[from] BikeError),
    /// An invalid rider.
    #[error(transparent)]
    Rider(#[from] RiderError),
    /// An invalid drivetrain.
    #[error(transparent)]
    Drivetrain(#[from] DrivetrainError),
    /// An invalid course.
    #[error(transparent)]
    Course(#[from] CourseError),
    /// An invalid wind.
    #[error(transparent)]
    Wind(#[from] WindError),
    /// An invalid command.
    #[error(transparent)]
    Command(#[from] CommandError),
    /// An invalid step size, speed or gear.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A trace above [`MAX_TRACE_BYTES`], or that could not be allocated.
    #[error(transparent)]
    Size(#[from] crate::check::SizeError),
    /// A ride quantity that became NaN or infinite (the integrator
    /// diverged); no trace is returned.
    #[error(
        "{quantity} = {value} is not finite at t = {time_s} s: the simulation diverged \
         (try a smaller sim.physics_step_s)"
    )]
    NonFinite {
        /// The trace column, e.g. `speed_mps`.
        quantity: &'static str,
        /// Its value (NaN or ±inf).
        value: f64,
        /// The time of the row, s.
        time_s: f64,
    },
    /// An invalid duration.
    #[error(
        "duration_s = {} is outside the allowed range [control_period_s, 86400] s",
        crate::check::Num(*.0)
    )]
    Duration(f64),
}

/// A scenario problem and where it comes from (a file, or `<scenario>`).
#[derive(Debug)]
pub struct ScenarioError {
    /// The file, or `<scenario>` for text.
    pub origin: String,
    /// The problem (boxed: errors stay small on the success path).
    pub problem: Box<ScenarioProblem>,
}

impl ScenarioError {
    /// A problem found in `origin`.
    pub fn new(origin: impl Into<String>, problem: ScenarioProblem) -> Self {
        ScenarioError {
            origin: origin.into(),
            problem: Box::new(problem),
        }
    }
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.origin, self.problem)
    }
}

impl std::error::Error for ScenarioError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        Some(self.problem.as_ref())
    }
}

/// The text format of a scenario.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// TOML.
    Toml,
    /// JSON.
    Json,
}

/// A scenario and the folder its relative paths (GPX files) are read from.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedScenario {
    /// The scenario.
    pub scenario: Scenario,
    /// Where relative paths are resolved, if anywhere.
    pub base_dir: Option<PathBuf>,
    /// The file, or `<scenario>`, for messages.
    pub origin: String,
}

impl Scenario {
    /// Parses scenario text.
    pub fn parse(text: &str, format: Format) -> Result<Scenario, ScenarioProblem> {
        match format {
            Format::Toml => toml::from_str(text).map_err(|e| {
                ScenarioProblem::Parse(tagged_section_error(text, format).unwrap_or_else(|| e.to_string()))
            }),
            Format::Json => serde_json::from_str(text).map_err(|e| {
                ScenarioProblem::Parse(tagged_section_error(text, format).unwrap_or_else(|| e.to_string()))
            }),
        }
    }

    /// Reads a `.toml` or `.json` file; relative paths in it are resolved
    /// against its folder.
    pub fn load(path: &Path) -> Result<LoadedScenario, ScenarioError> {
        let origin = path.display().to_string();
        let fail = |problem| ScenarioError::new(origin.clone(), problem);
        let format = match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("toml") => Format::Toml,
            Some("json") => Format::Json,
            other => return Err(fail(ScenarioProblem::Format(other.unwrap_or("").to_owned()))),
        };
        let text = std::fs::read_to_string(path).map_err(|e| fail(ScenarioProblem::Io(e.to_string())))?;
        let scenario = Scenario::parse(&text, format).map_err(fail)?;
        let base_dir = path.parent().map(Path::to_path_buf);
        Ok(LoadedScenario {
            scenario,
            base_dir,
            origin,
        })
    }

    /// Number of control steps in the ride; also checks that the trace
    /// fits in [`MAX_TRACE_BYTES`].
    pub fn steps(&self) -> Result<usize, ScenarioProblem> {
        let period = self.sim.control_period_s;
        let d = self.duration_s;
        if !(d.is_finite() && d >= period && d <= MAX_DURATION_S) {
            return Err(ScenarioProblem::Duration(d));
        }
        let steps = (d / period).round() as usize;
        crate::check::budget(
            "duration_s",
            d,
            Self::trace_bytes(steps),
            MAX_TRACE_BYTES,
            "; the trace has one row per sim.control_period_s",
        )?;
        Ok(steps)
    }

    /// Estimated bytes of the trace of a ride of `steps` control steps
    /// (`steps + 1` rows of [`TRACE_ROW_BYTES`]).
    pub fn trace_bytes(steps: usize) -> u64 {
        (steps as u64 + 1).saturating_mul(TRACE_ROW_BYTES)
    }

    /// Validates everything and builds the ride at t = 0 (no command applied yet).
    pub fn build_ride(&self, base_dir: Option<&Path>) -> Result<Ride, ScenarioProblem> {
        let bike = self.bike.build()?;
        let rider = self.rider.build(self.bike.preset.data().rider_mass_kg)?;
        let (drivetrain, gear) = self.drivetrain.build()?;
        let course = self.course.build(base_dir)?;
        let wind = self.wind.build(self.seed)?;
        self.force.validate()?;
        self.shift.validate(drivetrain.gear_count())?;
        self.force.controller(base_dir)?;
        self.shift.controller(base_dir)?;
        self.sim.substeps()?;
        self.steps()?;
        let model = Model::new(&bike, &rider, &drivetrain, self.sim.cadence_filter_tau_s);
        Ok(Ride::new(
            model,
            drivetrain,
            course,
            wind,
            &self.sim,
            self.initial_speed_mps,
            gear,
        )?)
    }

    /// Runs the ride, one trace row per control step from t = 0 to the end.
    ///
    /// At each control step the commands are decided from the current
    /// state (fuzzy controllers see the cadence and its filtered rate), then
    /// the row is recorded with the new commands in force, then the ride
    /// advances one control period.
    pub fn run(&self, base_dir: Option<&Path>) -> Result<Trace, ScenarioProblem> {
        let mut ride = self.build_ride(base_dir)?;
        let steps = self.steps()?;
        let mut force_controller = self.force.controller(base_dir)?;
        let mut shifter = self.shift.controller(base_dir)?;
        ride.set_force_fraction(self.force.fraction_at(0.0))?;
        let mut trace = Trace {
            samples: crate::check::try_with_capacity("the trace", steps + 1)?,
        };
        for k in 0..=steps {
            let t = ride.time_s();
            let now = ride.sample();
            let fraction = match force_controller.as_mut() {
                Some(c) => c.next_fraction(now.cadence_rpm, now.cadence_rate_rpm_s, ride.force_fraction()),
                None => self.force.fraction_at(t),
            };
            ride.set_force_fraction(fraction)?;
            let gear = match shifter.as_mut() {
                Some(s) => {
                    let dt = if k == 0 { 0.0 } else { self.sim.control_period_s };
                    Some(s.next_gear(now.cadence_rpm, ride.gear(), ride.drivetrain(), dt))
                }
                None => self.shift.gear_at(t),
            };
            if let Some(gear) = gear {
                ride.set_gear(gear)?;
            }
            let row = ride.sample();
            check_finite(&row)?;
            trace.samples.push(row);
            if k < steps {
                ride.advance();
            }
        }
        Ok(trace)
    }
}

/// Errors if any value of a trace row is NaN or ±inf (one sum on the
/// success path; the column is named only on failure).
fn check_finite(row: &crate::sim::Sample) -> Result<(), ScenarioProblem> {
    let values = row.values();
    if values.iter().sum::<f64>().is_finite() {
        return Ok(());
    }
    match crate::sim::TRACE_COLUMNS
        .iter()
        .zip(values)
        .find(|(_, v)| !v.is_finite())
    {
        Some((quantity, value)) => Err(ScenarioProblem::NonFinite {
            quantity,
            value,
            time_s: row.t_s,
        }),
        None => Ok(()),
    }
}

impl LoadedScenario {
    /// Runs the scenario, naming the file in any error.
    pub fn run(&self) -> Result<Trace, ScenarioError> {
        self.scenario
            .run(self.base_dir.as_deref())
            .map_err(|problem| ScenarioError::new(self.origin.clone(), problem))
    }
}

/// The internally tagged sections (`kind = …`), whose type errors serde
/// reports at the section, not at the field.
const TAGGED_SECTIONS: [&str; 3] = ["course", "force", "shift"];

/// Whether a serde message is a bad type or value of one field (rather than
/// an unknown or missing field or variant, whose message names it already).
fn is_type_error(message: &str) -> bool {
    ["invalid type", "invalid value", "invalid length"]
        .iter()
        .any(|p| message.starts_with(p))
}

/// Deserializes `section` of one of [`TAGGED_SECTIONS`] from `value`,
/// returning the error message.
fn section_error<'de, D: serde::Deserializer<'de>>(section: &str, value: D) -> Option<String>
where
    D::Error: fmt::Display,
{
    let result = match section {
        "course" => CourseSpec::deserialize(value).map(drop),
        "force" => ForceCommand::deserialize(value).map(drop),
        _ => ShiftCommand::deserialize(value).map(drop),
    };
    result.err().map(|e| e.to_string().trim().to_owned())
}

/// The field of `entries` (one tagged section's keys and values, in file
/// order) that has a bad type or value: each key is tried alone with the
/// `kind` tag (a type error is reported as the field is visited, before any
/// missing-field check). `check` deserializes a section built from entries.
fn locate_field<V: Clone>(
    section: &str,
    entries: &[(String, V)],
    check: impl Fn(&[(String, V)]) -> Option<String>,
) -> Option<String> {
    let message = check(entries).filter(|m| is_type_error(m))?;
    let kind: Vec<(String, V)> = entries.iter().filter(|(k, _)| k == "kind").cloned().collect();
    if let Some(m) = check(&kind).filter(|m| is_type_error(m)) {
        return Some(format!("{section}.kind: {m}"));
    }
    for entry in entries.iter().filter(|(k, _)| k != "kind") {
        let mut alone = kind.clone();
        alone.push(entry.clone());
        if let Some(m) = check(&alone).filter(|m| is_type_error(m)) {
            return Some(format!("{section}.{}: {m}", entry.0));
        }
    }
    Some(format!("{section}: {message}"))
}

/// A message naming `section.field` for a bad type or value inside one of
/// the [`TAGGED_SECTIONS`], or `None` (the parser's own message is kept).
fn tagged_section_error(text: &str, format: Format) -> Option<String> {
    match format {
        Format::Toml => {
            let doc: toml::Table = toml::from_str(text).ok()?;
            TAGGED_SECTIONS.iter().find_map(|&section| {
                let table = doc.get(section)?.as_table()?;
                let entries: Vec<(String, toml::Value)> =
                    table.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
                locate_field(section, &entries, |e| {
                    let table: toml::Table = e.iter().cloned().collect();
                    section_error(section, toml::Value::Table(table))
                })
            })
        }
        Format::Json => {
            let doc: serde_json::Value = serde_json::from_str(text).ok()?;
            TAGGED_SECTIONS.iter().find_map(|&section| {
                let map = doc.get(section)?.as_object()?;
                let entries: Vec<(String, serde_json::Value)> =
                    map.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
                locate_field(section, &entries, |e| {
                    let map: serde_json::Map<String, serde_json::Value> = e.iter().cloned().collect();
                    section_error(section, serde_json::Value::Object(map))
                })
            })
        }
    }
}

//! The environment's error type.

use thiserror::Error;

use crate::bike::BikeError;
use crate::check::RangeError;
use crate::control::ControlError;
use crate::course::CourseError;
use crate::drivetrain::DrivetrainError;
use crate::rider::RiderError;
use crate::sim::SimError;
use crate::wind::WindError;

/// Why an environment call was rejected. Every message names the field or
/// action component, the value given and what is allowed; the Python side
/// turns these into `ValueError` (and [`EnvError::NeedsReset`] into
/// Gymnasium's `ResetNeeded`).
#[derive(Debug, Error)]
pub enum EnvError {
    /// A configuration, option or randomization value outside its range
    /// (the field is a dotted path, e.g. `randomization.rider_mass_kg[1]`).
    #[error(transparent)]
    OutOfRange(#[from] RangeError),
    /// A configuration or option value that is not a number out of range
    /// (an empty list, a chainring that does not exist, …).
    #[error("{field}: {message}")]
    Invalid {
        /// Dotted path of the field.
        field: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// JSON options or configuration that do not parse (includes unknown keys).
    #[error("cannot parse {what}: {message}")]
    Parse {
        /// `reset options`, `env config`, `env state`, …
        what: &'static str,
        /// The serde message, which names the unknown or malformed key.
        message: String,
    },
    /// An action slice of the wrong length.
    #[error("action has {got} value(s); the {task} task in {mode} mode takes {expected}")]
    ActionLength {
        /// Values expected.
        expected: usize,
        /// Values given.
        got: usize,
        /// The task's name.
        task: &'static str,
        /// The action mode's name.
        mode: &'static str,
    },
    /// A NaN or infinite action value.
    #[error("action[{index}] ({name}) = {value} is not finite")]
    ActionNotFinite {
        /// Position in the action slice.
        index: usize,
        /// The component's name.
        name: &'static str,
        /// The value given.
        value: f64,
    },
    /// A discrete action value that is not a whole number.
    #[error("action[{index}] ({name}) = {value} is not a whole number; allowed: 0..={max}")]
    ActionNotInteger {
        /// Position in the action slice.
        index: usize,
        /// The component's name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The largest allowed value.
        max: u32,
    },
    /// A discrete action value outside its range.
    #[error("action[{index}] ({name}) = {value} is outside the allowed range 0..={max}")]
    ActionOutOfRange {
        /// Position in the action slice.
        index: usize,
        /// The component's name.
        name: &'static str,
        /// The value given.
        value: f64,
        /// The largest allowed value.
        max: u32,
    },
    /// A decoded [`crate::env::Action`] that does not fit the task.
    #[error("action.{field} = {value} is not allowed: {allowed}")]
    BadAction {
        /// `force_change` or `shift`.
        field: &'static str,
        /// The value given.
        value: f64,
        /// What is allowed.
        allowed: &'static str,
    },
    /// `step` (or an observation) before the first `reset`, or after the
    /// episode ended.
    #[error("the episode {0}; call reset() first")]
    NeedsReset(&'static str),
    /// An output buffer of the wrong length.
    #[error("{what} buffer has length {got}; expected {expected}")]
    BufferLength {
        /// Which buffer.
        what: &'static str,
        /// Length expected.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// An invalid course.
    #[error(transparent)]
    Course(#[from] CourseError),
    /// An invalid wind.
    #[error(transparent)]
    Wind(#[from] WindError),
    /// An invalid bicycle.
    #[error(transparent)]
    Bike(#[from] BikeError),
    /// An invalid rider.
    #[error(transparent)]
    Rider(#[from] RiderError),
    /// An invalid drivetrain or gear.
    #[error(transparent)]
    Drivetrain(#[from] DrivetrainError),
    /// An invalid simulation setting.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// An invalid controller setting.
    #[error(transparent)]
    Control(#[from] ControlError),
    /// An error of one env of a [`crate::batch::Batch`].
    #[error("env {index}: {source}")]
    InEnv {
        /// The env's index in the batch.
        index: usize,
        /// What went wrong.
        source: Box<EnvError>,
    },
    /// A batch above [`crate::batch::MAX_BATCH_BYTES`], or one the
    /// allocator refused.
    #[error(transparent)]
    Size(#[from] crate::check::SizeError),
    /// A ride quantity that became NaN or infinite in a step (the
    /// integrator diverged: e.g. a light rider with a huge drag at a long
    /// physics step). The episode has ended; call reset().
    #[error(
        "{quantity} = {value} is not finite after step {step} (t = {time_s} s): the simulation \
         diverged (try a smaller sim.physics_step_s); call reset()"
    )]
    NonFinite {
        /// The quantity, e.g. `speed_mps` or `reward`.
        quantity: &'static str,
        /// Its value (NaN or ±inf).
        value: f64,
        /// The step of the episode.
        step: u64,
        /// The ride's time, s.
        time_s: f64,
    },
    /// A thread pool that could not be built.
    #[error("cannot build the thread pool: {0}")]
    ThreadPool(String),
}

/// `Ok(value)` if `value` is finite and in `[lo, hi]`, else an
/// [`EnvError::OutOfRange`] naming `field`.
pub(crate) fn check_range(field: &str, value: f64, lo: f64, hi: f64, allowed: &str) -> Result<f64, EnvError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(value)
    } else {
        Err(RangeError::new(field.to_owned(), value, allowed.to_owned()).into())
    }
}

/// Checks a `[min, max]` pair: both finite, in `[lo, hi]`, `min <= max`.
pub(crate) fn check_interval(
    field: &str,
    pair: [f64; 2],
    lo: f64,
    hi: f64,
    unit: &str,
) -> Result<(), EnvError> {
    let allowed = format!("[{lo}, {hi}] {unit}");
    check_range(&format!("{field}[0]"), pair[0], lo, hi, &allowed)?;
    check_range(&format!("{field}[1]"), pair[1], lo, hi, &allowed)?;
    if pair[0] > pair[1] {
        return Err(EnvError::Invalid {
            field: field.to_owned(),
            message: format!(
                "[{}, {}] has min > max; give [min, max]",
                crate::check::Num(pair[0]),
                crate::check::Num(pair[1])
            ),
        });
    }
    Ok(())
}

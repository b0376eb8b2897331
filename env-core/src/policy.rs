//! Baseline policies for the RL environment ([`crate::env`]): the thesis's
//! fuzzy controllers, a PID cadence controller and a constant action, acting
//! from the observation vector only (never from the simulator's state).
//!
//! | kind | tasks | force change | shift |
//! | --- | --- | --- | --- |
//! | `fuzzy_force` | Cadence, Ride | the fuzzy force controller (thesis 3.2) | 0 |
//! | `fuzzy_shift` | Shift, Ride | 0 (hold the force) | the fuzzy shifter (thesis 3.3) |
//! | `fuzzy_both` | Ride | the fuzzy force controller | the fuzzy shifter |
//! | `pid` | Cadence, Ride | a PID controller of the cadence on the force | 0 |
//! | `pid_both` | Ride | the `pid` controller with its own gains | a threshold shifter: hysteresis, persistence, minimum interval ([`pid_both`]) |
//! | `threshold_shift` | Shift, Ride | 0 (hold the force) | `pid_both`'s threshold shifter |
//! | `constant` | all | `force_change` (default 0) | `shift` (default 0) |
//!
//! # Inputs
//! Each policy reads, from the observation (see [`crate::env`]'s table),
//! the cadence (rpm), the filtered cadence rate (rpm/s), the target cadence
//! (rpm), the gear and the force fraction. A normalized observation
//! ([`crate::env::EnvConfig::normalize`]) is mapped back to raw units through
//! the [`ObservationLayout`]'s centers and scales: `raw = center + x · scale`
//! (clipped into the raw bounds).
//! The cadence error is `target − cadence`, rpm (positive = pedalling too
//! slowly), as the thesis's `RPMerr`.
//!
//! - `fuzzy_force`: the thesis's `forcecontrol.fis` via
//!   [`FuzzyForceController::force_change`] with the observed target cadence
//!   as the preferred cadence and the observed cadence rate as `RPMrate`.
//! - `fuzzy_shift`: the thesis's `gearshift.fis` and gear selector via
//!   [`FuzzyShifter::next_gear`] on the observed cadence and gear, shifting at
//!   most once per `min_shift_interval_s` (default
//!   [`DEFAULT_MIN_SHIFT_INTERVAL_S`] = 1 s); the action is the gear
//!   difference, saturated to the cassette exactly as the env saturates it.
//! - `pid`: `u = kp e + I + kd (−rate)` with `e = target − cadence` (rpm) and
//!   `−rate` = de/dt (the target is constant within an episode), the force
//!   fraction commanded; the action is `u − f_observed`. Bumpless start: at
//!   the first step of an episode `I` is set so that `u` equals the observed
//!   force fraction, then `I += ki e dt` every control step (`dt` =
//!   `sim.control_period_s`). Anti-windup by back-calculation: when `u` lies
//!   outside what the env can apply (`[0, 1]` and `f ± max_force_change`),
//!   it is clipped and `I` is reset so that the unclipped `u` equals the
//!   clipped one.
//! - `pid_both`: the `pid` force law with [`PidBothParams`]' gains, and
//!   the threshold shifter of [`pid_both`]: one gear easier when the cadence
//!   has stayed more than `down_threshold_rpm` below the target for
//!   `persistence_s`, one harder when more than `up_threshold_rpm` above it,
//!   at least `min_interval_s` apart, saturated to the cassette as the env
//!   does. Its defaults are tuned on training episodes
//!   (`tools/tune_pid_both.py`).
//! - `threshold_shift`: `pid_both`'s shifter alone ([`ThresholdShiftParams`],
//!   `pid_both`'s defaults): the classical shifter the Shift task's agents
//!   are compared with beside the thesis's fuzzy one.
//! - `constant`: the same action every step; the floor to beat.
//!
//! # Actions
//! The policy produces the wanted [`Action`] (force change Δf, fraction of
//! the rider's weight per control step; shift, gears) and encodes it for the
//! env's action mode ([`encode_action_into`]): Δf as the Box value
//! `Δf / max_force_change` clipped to [−1, 1], or as the MultiDiscrete level
//! whose Δf is nearest (ties: the smaller |Δf|); the shift as the Discrete
//! index `shift + 2`, or the Box value `shift / 2` (whose `round(2 s)` is the
//! shift). Decoding the result with [`crate::env::Env::decode_action`] gives
//! the wanted action back (up to the Box scaling's rounding, and the
//! MultiDiscrete quantization).
//!
//! # State
//! A [`Policy`] holds one state slot per env (`num_envs`): the fuzzy
//! controllers built for the env's observed target cadence, the shifter's
//! time since its last shift (s), the threshold shifter's persistence
//! timer and time since its last shift (s), and the PID's integral term
//! (force fraction). [`Policy::reset`] / [`Policy::reset_env`] clear it;
//! call them at each episode start (the Python wrapper does so from SB3's
//! `episode_start`). A slot is also cleared automatically when the observed
//! target cadence changes (a new episode with another target). `fuzzy_force`
//! and `constant` keep no state between steps.
//!
//! # Determinism
//! Every slot is computed from its own observation and state only, so
//! [`Policy::predict_batch`] (rayon-parallel from [`PARALLEL_MIN_ENVS`] envs
//! on) is bit-identical to `num_envs` single policies, for any thread count.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::check::RangeError;
pub use crate::control::DEFAULT_MIN_SHIFT_INTERVAL_S;
use crate::control::{ControlError, FuzzyForceController, FuzzyShifter};
use crate::drivetrain::Drivetrain;
use crate::env::action::MAX_SHIFT;
use crate::env::observation::{CADENCE, CADENCE_RATE, FORCE_FRACTION, GEAR, TARGET_CADENCE};
use crate::env::{Action, ActionMode, EnvConfig, EnvError, ObservationLayout, Task};
use crate::fuzzy::{thesis_force_controller, thesis_gear_shifter, FuzzySystem};

pub mod pid_both;
use pid_both::ThresholdShifter;
pub use pid_both::{PidBothParams, ThresholdShiftParams, PID_BOTH_RIDE_V3};

/// Default proportional gain of the PID policy, force fraction per rpm of
/// cadence error.
pub const DEFAULT_PID_KP: f64 = 0.03;
/// Default integral gain of the PID policy, force fraction per rpm·s.
pub const DEFAULT_PID_KI: f64 = 0.04;
/// Default derivative gain of the PID policy, force fraction per rpm/s of
/// cadence-error rate.
pub const DEFAULT_PID_KD: f64 = 0.003;
/// Largest allowed PID gain (each of kp, ki, kd, in its own unit).
pub const MAX_PID_GAIN: f64 = 100.0;
/// Batches of at least this many envs are computed in parallel (rayon's
/// global pool); smaller ones on the calling thread. The result never
/// depends on it.
pub const PARALLEL_MIN_ENVS: usize = 256;
/// Largest number of env slots of one policy (as [`crate::batch::MAX_ENVS`]).
pub const MAX_POLICY_ENVS: usize = crate::batch::MAX_ENVS;

fn default_interval() -> f64 {
    DEFAULT_MIN_SHIFT_INTERVAL_S
}
fn default_kp() -> f64 {
    DEFAULT_PID_KP
}
fn default_ki() -> f64 {
    DEFAULT_PID_KI
}
fn default_kd() -> f64 {
    DEFAULT_PID_KD
}

/// Which baseline and its parameters (module docs). Serialized with a
/// `kind` tag in snake case; every parameter has a default; unknown keys are
/// rejected. In JSON: `{"kind": "pid", "kp": 0.05}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum PolicyConfig {
    /// The thesis's fuzzy force controller (3.2); Cadence and Ride.
    FuzzyForce {},
    /// The thesis's fuzzy shifter (3.3); Shift and Ride (force held).
    FuzzyShift {
        /// Minimum time between two shifts, s, in [0, 600]; 0 = the
        /// thesis's shifter evaluated every control step. Default 1.
        #[serde(default = "default_interval")]
        min_shift_interval_s: f64,
    },
    /// The fuzzy force controller and the fuzzy shifter together; Ride.
    FuzzyBoth {
        /// Minimum time between two shifts, s, in [0, 600]. Default 1.
        #[serde(default = "default_interval")]
        min_shift_interval_s: f64,
    },
    /// A PID controller of the cadence on the force fraction; Cadence and Ride.
    Pid {
        /// Proportional gain, force fraction per rpm of error, in [0, 100].
        /// Default [`DEFAULT_PID_KP`] (0.03).
        #[serde(default = "default_kp")]
        kp: f64,
        /// Integral gain, force fraction per rpm·s, in [0, 100]. Default
        /// [`DEFAULT_PID_KI`] (0.04).
        #[serde(default = "default_ki")]
        ki: f64,
        /// Derivative gain, force fraction per rpm/s, in [0, 100]; applied to
        /// the observed (filtered) cadence rate, so a set-point change never
        /// kicks. Default [`DEFAULT_PID_KD`] (0.003).
        #[serde(default = "default_kd")]
        kd: f64,
    },
    /// The PID on the force and a threshold shifter; Ride. Parameters are
    /// [`PidBothParams`]' fields at the top level:
    /// `{"kind": "pid_both", "up_threshold_rpm": 7}`.
    PidBoth(PidBothParams),
    /// `pid_both`'s threshold shifter alone, the force held; Shift and Ride.
    /// Parameters are [`ThresholdShiftParams`]' fields at the top level.
    ThresholdShift(ThresholdShiftParams),
    /// The same action every step.
    Constant {
        /// Force-fraction change per step, in [−1, 1]; must be 0 in the
        /// Shift task. Default 0 (hold the force).
        #[serde(default)]
        force_change: f64,
        /// Gears to shift per step, −2..=2; must be 0 in the Cadence task.
        /// Default 0 (no shift).
        #[serde(default)]
        shift: i64,
    },
}

impl PolicyConfig {
    /// The `fuzzy_shift` policy with the default interval.
    pub fn fuzzy_shift() -> Self {
        PolicyConfig::FuzzyShift {
            min_shift_interval_s: DEFAULT_MIN_SHIFT_INTERVAL_S,
        }
    }

    /// The `fuzzy_both` policy with the default interval.
    pub fn fuzzy_both() -> Self {
        PolicyConfig::FuzzyBoth {
            min_shift_interval_s: DEFAULT_MIN_SHIFT_INTERVAL_S,
        }
    }

    /// The `pid` policy with the default gains.
    pub fn pid() -> Self {
        PolicyConfig::Pid {
            kp: DEFAULT_PID_KP,
            ki: DEFAULT_PID_KI,
            kd: DEFAULT_PID_KD,
        }
    }

    /// The `pid_both` policy with the tuned defaults.
    pub fn pid_both() -> Self {
        PolicyConfig::PidBoth(PidBothParams::default())
    }

    /// The `threshold_shift` policy with `pid_both`'s shifter defaults.
    pub fn threshold_shift() -> Self {
        PolicyConfig::ThresholdShift(ThresholdShiftParams::default())
    }

    /// The `constant` policy holding the force and the gear.
    pub fn hold() -> Self {
        PolicyConfig::Constant {
            force_change: 0.0,
            shift: 0,
        }
    }

    /// The snake-case kind (`fuzzy_force`, `fuzzy_shift`, `fuzzy_both`, `pid`,
    /// `pid_both`, `threshold_shift`, `constant`).
    pub fn kind(&self) -> &'static str {
        match self {
            PolicyConfig::FuzzyForce {} => "fuzzy_force",
            PolicyConfig::FuzzyShift { .. } => "fuzzy_shift",
            PolicyConfig::FuzzyBoth { .. } => "fuzzy_both",
            PolicyConfig::Pid { .. } => "pid",
            PolicyConfig::PidBoth(_) => "pid_both",
            PolicyConfig::ThresholdShift(_) => "threshold_shift",
            PolicyConfig::Constant { .. } => "constant",
        }
    }

    /// The tasks this kind applies to.
    pub fn tasks(&self) -> &'static [Task] {
        match self {
            PolicyConfig::FuzzyForce {} | PolicyConfig::Pid { .. } => &[Task::Cadence, Task::Ride],
            PolicyConfig::FuzzyShift { .. } | PolicyConfig::ThresholdShift(_) => &[Task::Shift, Task::Ride],
            PolicyConfig::FuzzyBoth { .. } | PolicyConfig::PidBoth(_) => &[Task::Ride],
            PolicyConfig::Constant { .. } => &[Task::Cadence, Task::Shift, Task::Ride],
        }
    }

    /// Parses a JSON configuration; unknown kinds and keys are errors.
    pub fn from_json(text: &str) -> Result<Self, PolicyError> {
        crate::json::from_str(text).map_err(|e| PolicyError::Parse {
            what: "policy config",
            message: e,
        })
    }

    /// Checks the parameters and that the policy applies to `task`.
    pub fn validate(&self, task: Task) -> Result<(), PolicyError> {
        if !self.tasks().contains(&task) {
            return Err(PolicyError::NotApplicable {
                policy: self.kind(),
                task: task.name(),
                applies_to: self
                    .tasks()
                    .iter()
                    .map(|t| t.name())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
        let range = |field: &str, v: f64, lo: f64, hi: f64, allowed: &'static str| {
            crate::check::in_range(format!("{}.{field}", self.kind()), v, lo, hi, allowed).map(drop)
        };
        match *self {
            PolicyConfig::FuzzyForce {} => {}
            PolicyConfig::FuzzyShift { min_shift_interval_s }
            | PolicyConfig::FuzzyBoth { min_shift_interval_s } => range(
                "min_shift_interval_s",
                min_shift_interval_s,
                0.0,
                600.0,
                "[0, 600] s",
            )?,
            PolicyConfig::Pid { kp, ki, kd } => {
                range("kp", kp, 0.0, MAX_PID_GAIN, "[0, 100] per rpm")?;
                range("ki", ki, 0.0, MAX_PID_GAIN, "[0, 100] per rpm·s")?;
                range("kd", kd, 0.0, MAX_PID_GAIN, "[0, 100] per rpm/s")?;
            }
            PolicyConfig::PidBoth(ref p) => p.validate()?,
            PolicyConfig::ThresholdShift(ref p) => p.validate()?,
            PolicyConfig::Constant { force_change, shift } => {
                range("force_change", force_change, -1.0, 1.0, "[-1, 1]")?;
                if shift.abs() > MAX_SHIFT {
                    return Err(RangeError::new("constant.shift", shift as f64, "-2..=2 gears").into());
                }
                if !task.controls_force() && force_change != 0.0 {
                    return Err(PolicyError::Invalid {
                        field: "constant.force_change".into(),
                        message: format!(
                            "{force_change} is not allowed: the {} task's rider model sets the force; use 0",
                            task.name()
                        ),
                    });
                }
                if !task.controls_gear() && shift != 0 {
                    return Err(PolicyError::Invalid {
                        field: "constant.shift".into(),
                        message: format!(
                            "{shift} is not allowed: the {} task's gear is fixed; use 0",
                            task.name()
                        ),
                    });
                }
            }
        }
        Ok(())
    }
}

/// Why a policy could not be built or could not act. Messages name the
/// policy, task, field or observation entry, the value and what is allowed.
#[derive(Debug, Error)]
pub enum PolicyError {
    /// The policy does not act on the task's controls (e.g. `fuzzy_shift`
    /// on Cadence, whose gear is fixed).
    #[error("the {policy} policy does not apply to the {task} task; it applies to: {applies_to}")]
    NotApplicable {
        /// The policy's kind.
        policy: &'static str,
        /// The task's name.
        task: &'static str,
        /// The tasks it applies to, comma-separated.
        applies_to: String,
    },
    /// A parameter outside its range (the field is e.g. `pid.kp`).
    #[error(transparent)]
    OutOfRange(#[from] RangeError),
    /// A parameter that does not fit the task.
    #[error("{field}: {message}")]
    Invalid {
        /// The parameter.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// JSON that does not parse (includes unknown kinds and keys).
    #[error("cannot parse {what}: {message}")]
    Parse {
        /// `policy config` or `env config`.
        what: &'static str,
        /// The serde message.
        message: String,
    },
    /// A buffer of the wrong length (one observation, a batch of them, or
    /// the actions).
    #[error("{what} has length {got}; expected {expected}")]
    Length {
        /// Which buffer, with its shape in words.
        what: String,
        /// Length expected.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// A NaN or infinite observation entry.
    #[error("observation[{index}] ({name}) = {value} is not finite")]
    ObservationNotFinite {
        /// Entry index.
        index: usize,
        /// Entry name.
        name: String,
        /// The value.
        value: f32,
    },
    /// An observed target cadence no controller can hold.
    #[error("observation[{index}] (target_cadence_rpm) = {value} rpm (raw) is not a usable set point; allowed: (0, 300] rpm")]
    BadTarget {
        /// Entry index.
        index: usize,
        /// The raw value, rpm.
        value: f64,
    },
    /// An env index outside the policy's slots.
    #[error("env index {index} is outside 0..{num_envs}")]
    EnvIndex {
        /// The index given.
        index: usize,
        /// Number of env slots.
        num_envs: usize,
    },
    /// A bad number of env slots.
    #[error("num_envs = {0} is outside the allowed range 1..={max}", max = MAX_POLICY_ENVS)]
    NumEnvs(usize),
    /// An error of one env of a batch.
    #[error("env {index}: {source}")]
    InEnv {
        /// The env's row in the batch.
        index: usize,
        /// What went wrong.
        source: Box<PolicyError>,
    },
    /// An invalid env configuration.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// A controller that could not be built.
    #[error(transparent)]
    Control(#[from] ControlError),
}

/// The observation entries a baseline reads, in raw units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObservedState {
    /// Cadence, rpm.
    pub cadence_rpm: f64,
    /// Filtered cadence rate, rpm/s.
    pub cadence_rate_rpm_s: f64,
    /// Target cadence, rpm, in (0, 300].
    pub target_cadence_rpm: f64,
    /// Gear, 1..=number of cogs (rounded from the observation).
    pub gear: usize,
    /// Force fraction, in [0, 1].
    pub force_fraction: f64,
}

impl ObservedState {
    /// Target minus cadence, rpm (positive = too slow).
    pub fn cadence_error_rpm(&self) -> f64 {
        self.target_cadence_rpm - self.cadence_rpm
    }
}

/// Reads the baseline's inputs from one observation of `layout` (raw or
/// normalized), checking its length, that every entry is finite and that
/// the target cadence is in (0, 300] rpm.
pub fn read_observation(layout: &ObservationLayout, obs: &[f32]) -> Result<ObservedState, PolicyError> {
    if obs.len() != layout.len() {
        return Err(PolicyError::Length {
            what: "observation".into(),
            expected: layout.len(),
            got: obs.len(),
        });
    }
    if let Some((index, &value)) = obs.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(PolicyError::ObservationNotFinite {
            index,
            name: layout.names[index].clone(),
            value,
        });
    }
    let raw = |i: usize| -> f64 {
        let (lo, hi) = (f64::from(layout.low[i]), f64::from(layout.high[i]));
        layout.raw(i, obs[i]).clamp(lo, hi)
    };
    let target = raw(TARGET_CADENCE);
    if !(target > 0.0 && target <= 300.0) {
        return Err(PolicyError::BadTarget {
            index: TARGET_CADENCE,
            value: target,
        });
    }
    let gears = layout.high[GEAR].max(1.0) as i64;
    Ok(ObservedState {
        cadence_rpm: raw(CADENCE),
        cadence_rate_rpm_s: raw(CADENCE_RATE),
        target_cadence_rpm: target,
        gear: (raw(GEAR).round() as i64).clamp(1, gears) as usize,
        force_fraction: raw(FORCE_FRACTION).clamp(0.0, 1.0),
    })
}

/// The MultiDiscrete level of `config` whose force change is nearest
/// `force_change` (ties: the smaller |Δf|).
pub fn nearest_force_level(config: &EnvConfig, force_change: f64) -> u32 {
    let n = config.force_levels.max(2) - 1;
    let nf = f64::from(n);
    let m = config.max_force_change;
    // The env's decoding: linspace(−m, m, levels)[k] = m (2k − n) / n.
    let value = |k: u32| m * (2.0 * f64::from(k) - nf) / nf;
    let x = if force_change.is_finite() {
        force_change
    } else {
        0.0
    };
    let guess = ((x / m + 1.0) * 0.5 * nf).round().clamp(0.0, nf) as u32;
    let mut best = guess;
    for k in guess.saturating_sub(1)..=(guess + 1).min(n) {
        let (d, db) = ((value(k) - x).abs(), (value(best) - x).abs());
        if d < db || (d == db && value(k).abs() < value(best).abs()) {
            best = k;
        }
    }
    best
}

/// Writes `action` as the flat action slice of `config`'s task and mode
/// (module docs' "Actions"); `out.len()` must be `config.action_dim()`.
/// Components the task does not control are ignored.
pub fn encode_action_into(config: &EnvConfig, action: &Action, out: &mut [f64]) -> Result<(), PolicyError> {
    if out.len() != config.action_dim() {
        return Err(PolicyError::Length {
            what: "action".into(),
            expected: config.action_dim(),
            got: out.len(),
        });
    }
    let force = || match config.action_mode {
        ActionMode::MultiDiscrete => f64::from(nearest_force_level(config, action.force_change)),
        ActionMode::Native | ActionMode::Box => {
            let a = action.force_change / config.max_force_change;
            if a.is_finite() {
                a.clamp(-1.0, 1.0)
            } else {
                0.0
            }
        }
    };
    let s = action.shift.clamp(-MAX_SHIFT, MAX_SHIFT);
    let shift = || match config.action_mode {
        ActionMode::Box => s as f64 / 2.0,
        ActionMode::Native | ActionMode::MultiDiscrete => (s + MAX_SHIFT) as f64,
    };
    match config.task {
        Task::Cadence => out[0] = force(),
        Task::Shift => out[0] = shift(),
        Task::Ride => {
            out[0] = force();
            out[1] = shift();
        }
    }
    Ok(())
}

/// What every slot shares: the configuration and the prototype systems.
#[derive(Clone, Debug)]
struct Shared {
    config: PolicyConfig,
    env: EnvConfig,
    layout: ObservationLayout,
    drivetrain: Drivetrain,
    dt_s: f64,
    force_system: Option<FuzzySystem>,
    shift_system: Option<FuzzySystem>,
}

/// The per-env state (module docs' "State").
#[derive(Clone, Debug, Default)]
struct Slot {
    /// Bits of the target cadence the controllers were built for.
    target_bits: Option<u64>,
    force: Option<FuzzyForceController>,
    shifter: Option<FuzzyShifter>,
    /// PID integral term, force fraction; `None` until the episode's first step.
    integral: Option<f64>,
    /// The threshold shifter's timers (`pid_both`, `threshold_shift`).
    threshold: ThresholdShifter,
}

impl Slot {
    fn clear(&mut self) {
        *self = Slot::default();
    }

    /// (Re)builds the controllers for `target` rpm if it changed.
    fn prepare(&mut self, sh: &Shared, target: f64) -> Result<(), PolicyError> {
        if self.target_bits == Some(target.to_bits()) {
            return Ok(());
        }
        self.clear();
        if let Some(sys) = &sh.force_system {
            self.force = Some(FuzzyForceController::with_system(sys.clone(), target)?);
        }
        if let Some(sys) = &sh.shift_system {
            let interval = match sh.config {
                PolicyConfig::FuzzyShift { min_shift_interval_s }
                | PolicyConfig::FuzzyBoth { min_shift_interval_s } => min_shift_interval_s,
                _ => DEFAULT_MIN_SHIFT_INTERVAL_S,
            };
            self.shifter = Some(FuzzyShifter::with_system(sys.clone(), target, interval)?);
        }
        self.target_bits = Some(target.to_bits());
        Ok(())
    }

    fn fuzzy_force(&mut self, s: &ObservedState) -> f64 {
        self.force
            .as_mut()
            .map_or(0.0, |c| c.force_change(s.cadence_rpm, s.cadence_rate_rpm_s))
    }

    fn fuzzy_shift(&mut self, sh: &Shared, s: &ObservedState) -> i64 {
        self.shifter.as_mut().map_or(0, |c| {
            let next = c.next_gear(s.cadence_rpm, s.gear, &sh.drivetrain, sh.dt_s);
            (next as i64 - s.gear as i64).clamp(-MAX_SHIFT, MAX_SHIFT)
        })
    }

    fn pid(&mut self, sh: &Shared, s: &ObservedState, kp: f64, ki: f64, kd: f64) -> f64 {
        let e = s.cadence_error_rpm();
        let d = -s.cadence_rate_rpm_s;
        let f = s.force_fraction;
        let pd = kp * e + kd * d;
        // Bumpless start: the command equals the observed force.
        let mut i = self.integral.unwrap_or(f - pd);
        i += ki * e * sh.dt_s;
        let m = sh.env.max_force_change;
        let (lo, hi) = ((f - m).max(0.0), (f + m).min(1.0));
        let u = pd + i;
        let u_sat = u.clamp(lo, hi);
        if u != u_sat {
            // Back-calculation anti-windup.
            i = u_sat - pd;
        }
        self.integral = Some(i);
        u_sat - f
    }

    fn threshold_shift(&mut self, sh: &Shared, s: &ObservedState, p: &ThresholdShiftParams) -> i64 {
        self.threshold
            .shift(p, s.cadence_error_rpm(), s.gear, &sh.drivetrain, sh.dt_s)
    }

    /// The wanted action for one observation.
    fn act(&mut self, sh: &Shared, obs: &[f32]) -> Result<Action, PolicyError> {
        let s = read_observation(&sh.layout, obs)?;
        self.prepare(sh, s.target_cadence_rpm)?;
        let (force_change, shift) = match sh.config {
            PolicyConfig::FuzzyForce {} => (self.fuzzy_force(&s), 0),
            PolicyConfig::FuzzyShift { .. } => (0.0, self.fuzzy_shift(sh, &s)),
            PolicyConfig::FuzzyBoth { .. } => {
                let shift = self.fuzzy_shift(sh, &s);
                (self.fuzzy_force(&s), shift)
            }
            PolicyConfig::Pid { kp, ki, kd } => (self.pid(sh, &s, kp, ki, kd), 0),
            PolicyConfig::PidBoth(ref p) => {
                let shift = self.threshold_shift(sh, &s, &p.shifter());
                (self.pid(sh, &s, p.kp, p.ki, p.kd), shift)
            }
            PolicyConfig::ThresholdShift(ref p) => (0.0, self.threshold_shift(sh, &s, p)),
            PolicyConfig::Constant { force_change, shift } => (force_change, shift),
        };
        let task = sh.env.task;
        Ok(Action {
            force_change: if task.controls_force() { force_change } else { 0.0 },
            shift: if task.controls_gear() { shift } else { 0 },
        })
    }
}

/// One env's slot, observation row and action row.
type RowMut<'a> = ((&'a mut Slot, &'a [f32]), &'a mut [f64]);

/// Acts for env `i` of a batch; the error, if any, tagged with the index.
fn act_row(shared: &Shared, i: usize, slot: &mut Slot, row: &[f32], out: &mut [f64]) -> Option<PolicyError> {
    slot.act(shared, row)
        .and_then(|a| encode_action_into(&shared.env, &a, out))
        .err()
        .map(|e| PolicyError::InEnv {
            index: i,
            source: Box::new(e),
        })
}

/// A baseline policy for one env configuration, with a state slot for each
/// of `num_envs` envs (module docs).
#[derive(Clone, Debug)]
pub struct Policy {
    shared: Shared,
    slots: Vec<Slot>,
}

impl Policy {
    /// A policy of `config` for envs of `env` (validated), with `num_envs`
    /// (1..=2²⁴) state slots. Errors: the policy does not apply to the task,
    /// a parameter out of range, an invalid env configuration.
    pub fn new(config: PolicyConfig, env: &EnvConfig, num_envs: usize) -> Result<Self, PolicyError> {
        if num_envs == 0 || num_envs > MAX_POLICY_ENVS {
            return Err(PolicyError::NumEnvs(num_envs));
        }
        env.validate()?;
        config.validate(env.task)?;
        let (drivetrain, _) = env.drivetrain.build().map_err(EnvError::from)?;
        let layout = ObservationLayout::new(env, drivetrain.gear_count());
        let (force, shift) = match config {
            PolicyConfig::FuzzyForce {} => (true, false),
            PolicyConfig::FuzzyShift { .. } => (false, true),
            PolicyConfig::FuzzyBoth { .. } => (true, true),
            PolicyConfig::Pid { .. }
            | PolicyConfig::PidBoth(_)
            | PolicyConfig::ThresholdShift(_)
            | PolicyConfig::Constant { .. } => (false, false),
        };
        let shared = Shared {
            config,
            env: env.clone(),
            layout,
            drivetrain,
            dt_s: env.sim.control_period_s,
            force_system: force.then(thesis_force_controller),
            shift_system: shift.then(thesis_gear_shifter),
        };
        Ok(Policy {
            shared,
            slots: vec![Slot::default(); num_envs],
        })
    }

    /// A policy from JSON texts of a [`PolicyConfig`] and a (partial)
    /// [`EnvConfig`].
    pub fn from_json(policy_json: &str, env_json: &str, num_envs: usize) -> Result<Self, PolicyError> {
        let env = EnvConfig::from_json(env_json)?;
        Policy::new(PolicyConfig::from_json(policy_json)?, &env, num_envs)
    }

    /// The policy's configuration.
    pub fn config(&self) -> &PolicyConfig {
        &self.shared.config
    }

    /// The env configuration it acts for.
    pub fn env_config(&self) -> &EnvConfig {
        &self.shared.env
    }

    /// The observation layout it reads.
    pub fn observation_layout(&self) -> &ObservationLayout {
        &self.shared.layout
    }

    /// Number of env slots.
    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }

    /// Values in one observation.
    pub fn observation_dim(&self) -> usize {
        self.shared.layout.len()
    }

    /// Values in one action.
    pub fn action_dim(&self) -> usize {
        self.shared.env.action_dim()
    }

    /// Clears every slot's state (module docs' "State").
    pub fn reset(&mut self) {
        self.slots.iter_mut().for_each(Slot::clear);
    }

    /// Clears env `index`'s state.
    pub fn reset_env(&mut self, index: usize) -> Result<(), PolicyError> {
        self.slot(index)?.clear();
        Ok(())
    }

    fn slot(&mut self, index: usize) -> Result<&mut Slot, PolicyError> {
        let num_envs = self.slots.len();
        self.slots
            .get_mut(index)
            .ok_or(PolicyError::EnvIndex { index, num_envs })
    }

    /// The wanted (decoded) action of env `index` for its observation
    /// `obs`, advancing that env's state. On error the state is unchanged.
    pub fn desired_action(&mut self, index: usize, obs: &[f32]) -> Result<Action, PolicyError> {
        let shared = &self.shared;
        let num_envs = self.slots.len();
        let slot = self
            .slots
            .get_mut(index)
            .ok_or(PolicyError::EnvIndex { index, num_envs })?;
        slot.act(shared, obs)
    }

    /// Env `index`'s flat action (the env's task and mode) for `obs`,
    /// written into `out` (length [`Policy::action_dim`]).
    pub fn predict_into(&mut self, index: usize, obs: &[f32], out: &mut [f64]) -> Result<(), PolicyError> {
        if out.len() != self.action_dim() {
            return Err(PolicyError::Length {
                what: "action".into(),
                expected: self.action_dim(),
                got: out.len(),
            });
        }
        let a = self.desired_action(index, obs)?;
        encode_action_into(&self.shared.env, &a, out)
    }

    /// The flat action of env 0 for one observation.
    pub fn predict(&mut self, obs: &[f32]) -> Result<Vec<f64>, PolicyError> {
        let mut out = vec![0.0; self.action_dim()];
        self.predict_into(0, obs, &mut out)?;
        Ok(out)
    }

    /// The actions of all `num_envs` envs: `obs` is `num_envs × observation_dim`
    /// (row = env), `actions_out` is `num_envs × action_dim`. Parallel for
    /// large batches, bit-identical to per-env [`Policy::predict_into`]. On an
    /// error (the lowest env index's is reported) no state changes and
    /// `actions_out` is untouched.
    pub fn predict_batch(&mut self, obs: &[f32], actions_out: &mut [f64]) -> Result<(), PolicyError> {
        let (n, od, ad) = (self.slots.len(), self.observation_dim(), self.action_dim());
        if obs.len() != n * od {
            return Err(PolicyError::Length {
                what: format!("observations ({n} envs × {od})"),
                expected: n * od,
                got: obs.len(),
            });
        }
        if actions_out.len() != n * ad {
            return Err(PolicyError::Length {
                what: format!("actions ({n} envs × {ad})"),
                expected: n * ad,
                got: actions_out.len(),
            });
        }
        let shared = &self.shared;
        // Check every row first, so that an error changes nothing.
        let check = |(i, row): (usize, &[f32])| {
            read_observation(&shared.layout, row)
                .err()
                .map(|e| PolicyError::InEnv {
                    index: i,
                    source: Box::new(e),
                })
        };
        let first_error = if n >= PARALLEL_MIN_ENVS {
            obs.par_chunks(od).enumerate().find_map_first(check)
        } else {
            obs.chunks(od).enumerate().find_map(check)
        };
        if let Some(e) = first_error {
            return Err(e);
        }
        let run = |(i, ((slot, row), out)): (usize, RowMut<'_>)| act_row(shared, i, slot, row, out);
        // Rows were checked, so acting cannot fail; report it if it does.
        let error = if n >= PARALLEL_MIN_ENVS {
            self.slots
                .par_iter_mut()
                .zip(obs.par_chunks(od))
                .zip(actions_out.par_chunks_mut(ad))
                .enumerate()
                .filter_map(run)
                .min_by_key(|e| match e {
                    PolicyError::InEnv { index, .. } => *index,
                    _ => usize::MAX,
                })
        } else {
            self.slots
                .iter_mut()
                .zip(obs.chunks(od))
                .zip(actions_out.chunks_mut(ad))
                .enumerate()
                .find_map(run)
        };
        error.map_or(Ok(()), Err)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_level_rounds_to_the_closest_and_ties_toward_zero() {
        let cfg = EnvConfig {
            max_force_change: 1.0,
            ..EnvConfig::default()
        }; // 21 levels of 0.1
        assert_eq!(nearest_force_level(&cfg, 0.0), 10);
        assert_eq!(nearest_force_level(&cfg, 0.04), 10);
        assert_eq!(nearest_force_level(&cfg, 0.06), 11);
        assert_eq!(nearest_force_level(&cfg, -0.05), 10, "tie → smaller |Δf|");
        assert_eq!(nearest_force_level(&cfg, 0.05), 10, "tie → smaller |Δf|");
        assert_eq!(nearest_force_level(&cfg, 5.0), 20);
        assert_eq!(nearest_force_level(&cfg, -5.0), 0);
        assert_eq!(nearest_force_level(&cfg, f64::NAN), 10);
    }

    #[test]
    fn config_json_round_trips_and_rejects_unknown_keys() {
        for c in [
            PolicyConfig::FuzzyForce {},
            PolicyConfig::fuzzy_shift(),
            PolicyConfig::fuzzy_both(),
            PolicyConfig::pid(),
            PolicyConfig::pid_both(),
            PolicyConfig::hold(),
        ] {
            let json = serde_json::to_string(&c).unwrap();
            assert_eq!(PolicyConfig::from_json(&json).unwrap(), c, "{json}");
        }
        assert_eq!(
            PolicyConfig::from_json(r#"{"kind": "pid"}"#).unwrap(),
            PolicyConfig::pid()
        );
        let e = PolicyConfig::from_json(r#"{"kind": "fuzzy_force", "kp": 1}"#).unwrap_err();
        assert!(e.to_string().contains("kp"), "{e}");
        let c = PolicyConfig::from_json(r#"{"kind": "pid_both", "persistence_s": 1.5}"#).unwrap();
        assert_eq!(
            c,
            PolicyConfig::PidBoth(PidBothParams {
                persistence_s: 1.5,
                ..PidBothParams::default()
            })
        );
        let e = PolicyConfig::from_json(r#"{"kind": "pid_both", "min_shift_interval_s": 1}"#).unwrap_err();
        assert!(e.to_string().contains("min_shift_interval_s"), "{e}");
        let e = PolicyConfig::from_json(r#"{"kind": "bang_bang"}"#).unwrap_err();
        assert!(e.to_string().contains("bang_bang"), "{e}");
    }
}

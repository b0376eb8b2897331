//! Actions: decoding the flat `f64` slice the Python side passes.
//!
//! | task | mode | slice | meaning |
//! | --- | --- | --- | --- |
//! | Cadence | `native`, `box` | `[a]`, a ∈ [−1, 1] | Δf = `max_force_change · a` |
//! | Cadence | `multi_discrete` | `[level]`, level ∈ 0..n | Δf = `linspace(−max_force_change, max_force_change, n)[level]` |
//! | Shift | `native`, `multi_discrete` | `[index]`, index ∈ 0..=4 | shift = `index − 2` gears |
//! | Shift | `box` | `[s]`, s ∈ [−1, 1] | shift = `round(2 s)` (halves away from zero) |
//! | Ride | `native` | `[a, index]` | Δf as Cadence/native, shift as Shift/native (Python's Dict `{"force_change", "shift"}` flattened in key order) |
//! | Ride | `box` | `[a, s]` | as Cadence/box and Shift/box |
//! | Ride | `multi_discrete` | `[level, index]` | as Cadence/multi_discrete and Shift/native |
//!
//! `n` is `force_levels` (default 21). Box components outside [−1, 1] are
//! clipped to it. NaN or infinite values, a slice of the wrong length, and
//! discrete values that are not whole numbers or lie outside their range are
//! errors ([`super::EnvError`]). The force change is added to the previous
//! force fraction and saturated to [0, 1] (thesis 3.2); the shift is added to
//! the gear and saturated to 1..=number of cogs (the thesis's gear selector).

use serde::{Deserialize, Serialize};

use super::config::{ActionMode, EnvConfig, Task};
use super::error::EnvError;

/// Number of shift choices: −2..=+2 gears.
pub const SHIFT_CHOICES: u32 = 5;
/// Largest shift per step, gears.
pub const MAX_SHIFT: i64 = 2;

/// A decoded action.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Action {
    /// Change of the force fraction requested (before saturation to
    /// [0, 1]); any finite value; must be 0 for the Shift task.
    pub force_change: f64,
    /// Gears to shift, −2..=+2, positive = harder (before saturation to the
    /// cassette); must be 0 for the Cadence task.
    pub shift: i64,
}

/// One component of the action space.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ActionComponent {
    /// A continuous value in `[low, high]` (values outside are clipped).
    Continuous {
        /// Name.
        name: &'static str,
        /// Low bound.
        low: f64,
        /// High bound.
        high: f64,
    },
    /// A whole number in `0..n`.
    Discrete {
        /// Name.
        name: &'static str,
        /// Number of choices.
        n: u32,
    },
}

/// The action space of one configuration, component by component, in slice order.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ActionLayout {
    /// The task.
    pub task: Task,
    /// The mode.
    pub mode: ActionMode,
    /// The components.
    pub components: Vec<ActionComponent>,
}

const FORCE_NAME: &str = "force_change";
const SHIFT_NAME: &str = "shift";

fn force_component(config: &EnvConfig) -> ActionComponent {
    match config.action_mode {
        ActionMode::MultiDiscrete => ActionComponent::Discrete {
            name: FORCE_NAME,
            n: config.force_levels,
        },
        ActionMode::Native | ActionMode::Box => ActionComponent::Continuous {
            name: FORCE_NAME,
            low: -1.0,
            high: 1.0,
        },
    }
}

fn shift_component(config: &EnvConfig) -> ActionComponent {
    match config.action_mode {
        ActionMode::Box => ActionComponent::Continuous {
            name: SHIFT_NAME,
            low: -1.0,
            high: 1.0,
        },
        ActionMode::Native | ActionMode::MultiDiscrete => ActionComponent::Discrete {
            name: SHIFT_NAME,
            n: SHIFT_CHOICES,
        },
    }
}

impl ActionLayout {
    /// The layout of `config`.
    pub fn new(config: &EnvConfig) -> Self {
        let components = match config.task {
            Task::Cadence => vec![force_component(config)],
            Task::Shift => vec![shift_component(config)],
            Task::Ride => vec![force_component(config), shift_component(config)],
        };
        ActionLayout {
            task: config.task,
            mode: config.action_mode,
            components,
        }
    }
}

/// Reads component `index` of kind `c` from `x`: a clipped continuous value
/// or a checked whole number, as f64.
#[inline]
fn read(c: ActionComponent, index: usize, x: f64) -> Result<f64, EnvError> {
    match c {
        ActionComponent::Continuous { name, low, high } => {
            if !x.is_finite() {
                return Err(EnvError::ActionNotFinite {
                    index,
                    name,
                    value: x,
                });
            }
            Ok(x.clamp(low, high))
        }
        ActionComponent::Discrete { name, n } => {
            if !x.is_finite() {
                return Err(EnvError::ActionNotFinite {
                    index,
                    name,
                    value: x,
                });
            }
            let max = n - 1;
            if x.fract() != 0.0 {
                return Err(EnvError::ActionNotInteger {
                    index,
                    name,
                    value: x,
                    max,
                });
            }
            if x < 0.0 || x > f64::from(max) {
                return Err(EnvError::ActionOutOfRange {
                    index,
                    name,
                    value: x,
                    max,
                });
            }
            Ok(x)
        }
    }
}

/// Decodes an action slice for `config` (module docs' table).
#[inline]
pub(crate) fn decode(config: &EnvConfig, action: &[f64]) -> Result<Action, EnvError> {
    let expected = config.action_dim();
    if action.len() != expected {
        return Err(EnvError::ActionLength {
            expected,
            got: action.len(),
            task: config.task.name(),
            mode: config.action_mode.name(),
        });
    }
    let force = |index: usize| -> Result<f64, EnvError> {
        let x = read(force_component(config), index, action[index])?;
        Ok(match config.action_mode {
            ActionMode::MultiDiscrete => {
                let n = f64::from(config.force_levels - 1);
                // linspace(−m, m, levels)[x], exact at both ends.
                config.max_force_change * (2.0 * x - n) / n
            }
            ActionMode::Native | ActionMode::Box => config.max_force_change * x,
        })
    };
    let shift = |index: usize| -> Result<i64, EnvError> {
        let x = read(shift_component(config), index, action[index])?;
        Ok(match config.action_mode {
            ActionMode::Box => (2.0 * x).round() as i64,
            ActionMode::Native | ActionMode::MultiDiscrete => x as i64 - MAX_SHIFT,
        })
    };
    Ok(match config.task {
        Task::Cadence => Action {
            force_change: force(0)?,
            shift: 0,
        },
        Task::Shift => Action {
            force_change: 0.0,
            shift: shift(0)?,
        },
        Task::Ride => Action {
            force_change: force(0)?,
            shift: shift(1)?,
        },
    })
}

/// Checks a directly given [`Action`] against the task.
#[inline]
pub(crate) fn check(task: Task, action: &Action) -> Result<(), EnvError> {
    if !action.force_change.is_finite() {
        return Err(EnvError::BadAction {
            field: "force_change",
            value: action.force_change,
            allowed: "a finite number",
        });
    }
    if !task.controls_force() && action.force_change != 0.0 {
        return Err(EnvError::BadAction {
            field: "force_change",
            value: action.force_change,
            allowed: "0 in the shift task (the rider model sets the force)",
        });
    }
    if action.shift.abs() > MAX_SHIFT {
        return Err(EnvError::BadAction {
            field: "shift",
            value: action.shift as f64,
            allowed: "-2..=2 gears",
        });
    }
    if !task.controls_gear() && action.shift != 0 {
        return Err(EnvError::BadAction {
            field: "shift",
            value: action.shift as f64,
            allowed: "0 in the cadence task (the gear is fixed)",
        });
    }
    Ok(())
}

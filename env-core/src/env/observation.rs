//! The observation: one `f32` layout for all three tasks.
//!
//! | index | name | unit | low | high | center | scale |
//! | --- | --- | --- | --- | --- | --- | --- |
//! | 0 | `cadence_rpm` | rpm | 0 | 300 | 90 | 30 |
//! | 1 | `cadence_rate_rpm_s` | rpm/s | −300 | 300 | 0 | 30 |
//! | 2 | `speed_mps` | m/s | 0 | 40 | 8 | 4 |
//! | 3 | `grade` | rise/run | −0.5 | 0.5 | 0 | 0.05 |
//! | 4 | `target_cadence_rpm` | rpm | 0 | 200 | 90 | 20 |
//! | 5 | `gear` | gear number (1 = largest cog) | 1 | n | (n + 1)/2 | (n − 1)/2 |
//! | 6 | `force_fraction` | fraction of rider weight | 0 | 1 | 0.5 | 0.5 |
//! | 7 | `target_power_w` | W | 0 | 2000 | 200 | 100 |
//! | 8 | `cadence_error_rpm` | rpm (target − cadence) | −300 | 300 | 0 | 10 |
//! | 9 | `time_since_shift_s` (v2) | s | 0 | 10 | 5 | 5 |
//! | 10 | `last_shift_direction` (v2) | +1 harder, −1 easier, 0 none yet | −1 | 1 | 0 | 1 |
//! | 9 (+ 2) + k | `grade_ahead_{k+1}` | rise/run | −0.5 | 0.5 | 0 | 0.05 |
//! | next | `cadence_error_integral_rpm_s` (optional) | rpm·s | −300 | 300 | 0 | 30 |
//! | next | `cadence_error_fine` (optional) | 1 | −1 | 1 | 0 | 1 |
//! | last | `power_error` (optional) | (P − P_target) / P_target | −1 | 3 | 0 | 1 |
//!
//! The two shift-history entries are there with
//! [`super::EnvConfig::observe_shift_history`] (v2's default), and the
//! grade look-ahead for each of `lookahead_m` (v2's default 10, 30, 60 and
//! 120 m; none in v1). With [`super::EnvConfig::observe_error_integral`]
//! (off in every version) the next entry is the cadence error summed over
//! the episode's control steps times their length, `Σ e dt`, over the steps
//! whose error is within ±[`ERROR_INTEGRAL_BAND_RPM`] and clipped at
//! ±[`ERROR_INTEGRAL_MAX`] (two anti-windups: a descent on which no gear
//! holds the target does not fill it): the memory a PID's integral term
//! keeps, so that a memoryless policy can act on it and hold a steady state
//! with no offset. With [`super::EnvConfig::observe_fine_error`] (off in
//! every version) the next entry is `tanh(e / FINE_ERROR_SCALE_RPM)`, the
//! cadence error seen through a lens that keeps its first rpm apart: a
//! network whose inputs are scaled by their spread over the rides (for the
//! error most of it from descents no gear holds) sees 1 rpm as a small
//! fraction of a unit in `cadence_error_rpm`, and here 1 rpm reads 0.46.
//! With [`super::EnvConfig::observe_power_error`] (off in every version) the
//! last entry is the rider's power against the target,
//! `(P_rider − P_target) / P_target` clipped into [`POWER_ERROR_BOUNDS`]:
//! what a power meter shows, and the error the reward's power term prices
//! (`P_rider` is the step's `info.rider_power_w`). The base entries show the
//! force as a fraction of the rider's weight but not the weight, so without
//! it a policy cannot tell how far the power is from the target.
//! `time_since_shift_s` is the time since the last gear
//! change, clipped at [`super::shift_history::SHIFT_CLOCK_MAX_S`], which it
//! also reads before the first shift: with it, v2's recency and reversal
//! costs are functions of what the agent sees.
//!
//! `n` is the number of cogs. `cadence_rate_rpm_s` is the cadence through
//! the filter `s/(τ s + 1)` (thesis eq 3-1). `cadence_error_rpm` is the
//! thesis's `RPMerr`, the quantity every controller works on.
//! `grade_ahead_{k+1}` is the course grade at the rider's distance plus
//! `lookahead_m[k]` (for time-based ramp courses, the current grade). Every
//! value is clipped into its bounds, so observations are always inside the
//! declared Box.
//!
//! With `normalize`, each value `x` is mapped to `(x − center) / scale`: the
//! centers and scales are typical values of a ride, not the outer bounds, so
//! that a 5 rpm cadence error is 0.5 and a 5 % grade is 1 (the outer bounds
//! map to a Box such as [−3, 7] for the cadence). A one-cog cassette's gear
//! is 0.

use serde::{Deserialize, Serialize};

/// Number of observation entries before the grade look-ahead.
pub const BASE_DIM: usize = 9;

/// Entries a configuration may add last: the error integral, the fine
/// error and the power error.
pub const OPTIONAL_DIM: usize = 3;

/// Largest observation: the base values, the shift history, the most grade
/// look-aheads and every optional entry.
pub const MAX_DIM: usize = BASE_DIM + SHIFT_HISTORY_DIM + super::config::MAX_LOOKAHEAD + OPTIONAL_DIM;
/// Largest cassette the observation bounds allow.
pub const MAX_GEARS: usize = 64;

/// Index of `cadence_rpm`.
pub const CADENCE: usize = 0;
/// Index of `cadence_rate_rpm_s`.
pub const CADENCE_RATE: usize = 1;
/// Index of `speed_mps`.
pub const SPEED: usize = 2;
/// Index of `grade`.
pub const GRADE: usize = 3;
/// Index of `target_cadence_rpm`.
pub const TARGET_CADENCE: usize = 4;
/// Index of `gear`.
pub const GEAR: usize = 5;
/// Index of `force_fraction`.
pub const FORCE_FRACTION: usize = 6;
/// Index of `target_power_w`.
pub const TARGET_POWER: usize = 7;
/// Index of `cadence_error_rpm`.
pub const CADENCE_ERROR: usize = 8;
/// Index of the first `grade_ahead_k` without the shift history.
pub const GRADE_AHEAD: usize = 9;

/// Number of shift-history entries.
pub const SHIFT_HISTORY_DIM: usize = 2;
/// Names of the shift-history entries.
pub const SHIFT_HISTORY_NAMES: [&str; SHIFT_HISTORY_DIM] = ["time_since_shift_s", "last_shift_direction"];
/// Units of the shift-history entries.
pub const SHIFT_HISTORY_UNITS: [&str; SHIFT_HISTORY_DIM] = ["s", "1"];
/// Low bounds of the shift-history entries.
pub const SHIFT_HISTORY_LOW: [f32; SHIFT_HISTORY_DIM] = [0.0, -1.0];
/// High bounds of the shift-history entries.
pub const SHIFT_HISTORY_HIGH: [f32; SHIFT_HISTORY_DIM] =
    [super::shift_history::SHIFT_CLOCK_MAX_S as f32, 1.0];
/// Normalization centers of the shift-history entries.
pub const SHIFT_HISTORY_CENTER: [f32; SHIFT_HISTORY_DIM] = [5.0, 0.0];
/// Normalization scales of the shift-history entries.
pub const SHIFT_HISTORY_SCALE: [f32; SHIFT_HISTORY_DIM] = [5.0, 1.0];

/// Names of the base entries, in order.
pub const BASE_NAMES: [&str; BASE_DIM] = [
    "cadence_rpm",
    "cadence_rate_rpm_s",
    "speed_mps",
    "grade",
    "target_cadence_rpm",
    "gear",
    "force_fraction",
    "target_power_w",
    "cadence_error_rpm",
];

/// Units of the base entries, in order (`1` = dimensionless).
pub const BASE_UNITS: [&str; BASE_DIM] = ["rpm", "rpm/s", "m/s", "1", "rpm", "gear", "1", "W", "rpm"];

/// Low bounds of the base entries (the gear's is 1).
pub const BASE_LOW: [f32; BASE_DIM] = [0.0, -300.0, 0.0, -0.5, 0.0, 1.0, 0.0, 0.0, -300.0];

/// High bounds of the base entries; the gear's (here 0, a placeholder) is
/// the number of cogs, see [`ObservationLayout`].
pub const BASE_HIGH: [f32; BASE_DIM] = [300.0, 300.0, 40.0, 0.5, 200.0, 0.0, 1.0, 2000.0, 300.0];

/// Typical values of the base entries, the centers of the normalization
/// (the gear's, here 0, is `(n + 1) / 2`).
pub const BASE_CENTER: [f32; BASE_DIM] = [90.0, 0.0, 8.0, 0.0, 90.0, 0.0, 0.5, 200.0, 0.0];

/// Typical spreads of the base entries, the scales of the normalization
/// (the gear's, here 0, is `(n − 1) / 2`).
pub const BASE_SCALE: [f32; BASE_DIM] = [30.0, 30.0, 4.0, 0.05, 20.0, 0.0, 0.5, 100.0, 10.0];

/// Name of the optional error integral entry.
pub const ERROR_INTEGRAL_NAME: &str = "cadence_error_integral_rpm_s";
/// Bound of the error integral, rpm·s (±): 10 rpm held for 30 s.
pub const ERROR_INTEGRAL_MAX: f64 = 300.0;
/// The error integral sums only the steps whose cadence error is within ±
/// this, rpm (conditional integration): v3's cadence scale, beyond which its
/// quality has lost most of its value.
pub const ERROR_INTEGRAL_BAND_RPM: f64 = super::config::V3_CADENCE_SCALE_RPM;
/// Normalization scale of the error integral (its center is 0).
pub const ERROR_INTEGRAL_SCALE: f32 = 30.0;

/// Name of the optional fine cadence error entry.
pub const FINE_ERROR_NAME: &str = "cadence_error_fine";
/// The fine error is `tanh(e / FINE_ERROR_SCALE_RPM)`: 1 rpm reads 0.46,
/// 2 rpm 0.76, and 5 rpm and more are all near ±1.
pub const FINE_ERROR_SCALE_RPM: f64 = 2.0;

/// Name of the optional power error entry.
pub const POWER_ERROR_NAME: &str = "power_error";
/// Bounds of the power error `(P − P_target) / P_target`: −1 is no power,
/// 3 four times the target (the reward's power quality is 0 from ±1 on
/// with its default scale). Normalized with center 0 and scale 1.
pub const POWER_ERROR_BOUNDS: [f32; 2] = [-1.0, 3.0];

/// Bounds of every `grade_ahead_k`.
pub const GRADE_AHEAD_BOUNDS: [f32; 2] = [-0.5, 0.5];

/// Normalization scale of every `grade_ahead_k` (its center is 0).
pub const GRADE_AHEAD_SCALE: f32 = 0.05;

/// The observation layout of one configuration: what Python builds its Box
/// from (raw bounds; with `normalize` the Box is [−1, 1] instead).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObservationLayout {
    /// Entry names (table above).
    pub names: Vec<String>,
    /// Entry units.
    pub units: Vec<String>,
    /// Raw low bounds.
    pub low: Vec<f32>,
    /// Raw high bounds.
    pub high: Vec<f32>,
    /// Normalization centers (typical values).
    pub center: Vec<f32>,
    /// Normalization scales (typical spreads); 0 for an entry that is
    /// always 0 when normalized (the gear of a one-cog cassette).
    pub scale: Vec<f32>,
    /// Whether observations are normalized (`(x − center) / scale`).
    pub normalized: bool,
}

impl ObservationLayout {
    /// The layout of `config` with `gear_count` cogs: the base entries,
    /// then the shift history, the grade look-ahead, the error integral, the
    /// fine error and the power error, each if the configuration observes it.
    pub fn new(config: &super::EnvConfig, gear_count: usize) -> Self {
        let mut names: Vec<String> = BASE_NAMES.iter().map(|s| (*s).to_owned()).collect();
        let mut units: Vec<String> = BASE_UNITS.iter().map(|s| (*s).to_owned()).collect();
        let mut low = BASE_LOW.to_vec();
        let mut high = BASE_HIGH.to_vec();
        let mut center = BASE_CENTER.to_vec();
        let mut scale = BASE_SCALE.to_vec();
        let n = gear_count.max(1) as f32;
        high[GEAR] = n;
        center[GEAR] = (n + 1.0) / 2.0;
        scale[GEAR] = (n - 1.0) / 2.0;
        if config.observe_shift_history {
            names.extend(SHIFT_HISTORY_NAMES.iter().map(|s| (*s).to_owned()));
            units.extend(SHIFT_HISTORY_UNITS.iter().map(|s| (*s).to_owned()));
            low.extend(SHIFT_HISTORY_LOW);
            high.extend(SHIFT_HISTORY_HIGH);
            center.extend(SHIFT_HISTORY_CENTER);
            scale.extend(SHIFT_HISTORY_SCALE);
        }
        for k in 0..config.lookahead_m.len() {
            names.push(format!("grade_ahead_{}", k + 1));
            units.push("1".to_owned());
            low.push(GRADE_AHEAD_BOUNDS[0]);
            high.push(GRADE_AHEAD_BOUNDS[1]);
            center.push(0.0);
            scale.push(GRADE_AHEAD_SCALE);
        }
        if config.observe_error_integral {
            names.push(ERROR_INTEGRAL_NAME.to_owned());
            units.push("rpm·s".to_owned());
            low.push(-ERROR_INTEGRAL_MAX as f32);
            high.push(ERROR_INTEGRAL_MAX as f32);
            center.push(0.0);
            scale.push(ERROR_INTEGRAL_SCALE);
        }
        if config.observe_fine_error {
            names.push(FINE_ERROR_NAME.to_owned());
            units.push("1".to_owned());
            low.push(-1.0);
            high.push(1.0);
            center.push(0.0);
            scale.push(1.0);
        }
        if config.observe_power_error {
            names.push(POWER_ERROR_NAME.to_owned());
            units.push("1".to_owned());
            low.push(POWER_ERROR_BOUNDS[0]);
            high.push(POWER_ERROR_BOUNDS[1]);
            center.push(0.0);
            scale.push(1.0);
        }
        ObservationLayout {
            names,
            units,
            low,
            high,
            center,
            scale,
            normalized: config.normalize,
        }
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether there are no entries (never: there are at least 9).
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The bounds of the Box the Python side declares: the raw bounds, or
    /// their images `(bound − center) / scale` when normalized.
    pub fn space_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        if self.normalized {
            let map = |bounds: &[f32]| -> Vec<f32> {
                bounds
                    .iter()
                    .zip(self.center.iter().zip(&self.scale))
                    .map(|(&b, (&c, &s))| normalized(f64::from(b), c, s))
                    .collect()
            };
            (map(&self.low), map(&self.high))
        } else {
            (self.low.clone(), self.high.clone())
        }
    }

    /// The raw value of entry `i` of an observation (inverse of the
    /// normalization when the layout is normalized).
    pub fn raw(&self, i: usize, x: f32) -> f64 {
        if self.normalized {
            f64::from(self.center[i]) + f64::from(x) * f64::from(self.scale[i])
        } else {
            f64::from(x)
        }
    }
}

/// `(x − center) / scale` as f32 (0 for a zero scale).
#[inline]
fn normalized(x: f64, center: f32, scale: f32) -> f32 {
    if scale > 0.0 {
        ((x - f64::from(center)) / f64::from(scale)) as f32
    } else {
        0.0
    }
}

/// Clips `x` into `[lo, hi]` (NaN → `lo`) and, if `normalize`, maps it to
/// `(x − center) / scale`.
#[inline]
pub(crate) fn encode(x: f64, lo: f32, hi: f32, center: f32, scale: f32, normalize: bool) -> f32 {
    let v = (x as f32).max(lo).min(hi);
    if normalize {
        normalized(f64::from(v), center, scale)
    } else {
        v
    }
}

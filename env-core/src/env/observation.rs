//! The observation: one `f32` layout for all three tasks.
//!
//! | index | name | unit | low | high |
//! | --- | --- | --- | --- | --- |
//! | 0 | `cadence_rpm` | rpm | 0 | 300 |
//! | 1 | `cadence_rate_rpm_s` | rpm/s | −300 | 300 |
//! | 2 | `speed_mps` | m/s | 0 | 40 |
//! | 3 | `grade` | rise/run | −0.5 | 0.5 |
//! | 4 | `target_cadence_rpm` | rpm | 0 | 200 |
//! | 5 | `gear` | gear number (1 = largest cog) | 1 | number of cogs |
//! | 6 | `force_fraction` | fraction of rider weight | 0 | 1 |
//! | 7 | `target_power_w` | W | 0 | 2000 |
//! | 8 + k | `grade_ahead_{k+1}` | rise/run | −0.5 | 0.5 |
//!
//! `cadence_rate_rpm_s` is the cadence through the filter `s/(τ s + 1)`
//! (thesis eq 3-1). `grade_ahead_{k+1}` is the course grade at the rider's
//! distance plus `lookahead_m[k]` (for time-based ramp courses, the current
//! grade). Every value is clipped into its bounds (a NaN, which the model
//! never produces, would become the low bound), so observations are always
//! finite and inside the declared Box. With `normalize`, each value `x` is
//! then mapped to `2 (x − low) / (high − low) − 1` ∈ [−1, 1] (0 when
//! `low = high`, i.e. the gear of a one-cog cassette).

use serde::{Deserialize, Serialize};

/// Number of observation entries before the grade look-ahead.
pub const BASE_DIM: usize = 8;

/// Largest observation: the base values and the most grade look-aheads.
pub const MAX_DIM: usize = BASE_DIM + super::config::MAX_LOOKAHEAD;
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
/// Index of the first `grade_ahead_k`.
pub const GRADE_AHEAD: usize = 8;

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
];

/// Units of the base entries, in order (`1` = dimensionless).
pub const BASE_UNITS: [&str; BASE_DIM] = ["rpm", "rpm/s", "m/s", "1", "rpm", "gear", "1", "W"];

/// Low bounds of the base entries (the gear's is 1).
pub const BASE_LOW: [f32; BASE_DIM] = [0.0, -300.0, 0.0, -0.5, 0.0, 1.0, 0.0, 0.0];

/// High bounds of the base entries; the gear's (here 0, a placeholder) is
/// the number of cogs, see [`ObservationLayout`].
pub const BASE_HIGH: [f32; BASE_DIM] = [300.0, 300.0, 40.0, 0.5, 200.0, 0.0, 1.0, 2000.0];

/// Bounds of every `grade_ahead_k`.
pub const GRADE_AHEAD_BOUNDS: [f32; 2] = [-0.5, 0.5];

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
    /// Whether observations are normalized to [−1, 1].
    pub normalized: bool,
}

impl ObservationLayout {
    /// The layout for `gear_count` cogs and `lookahead` entries.
    pub fn new(gear_count: usize, lookahead: usize, normalized: bool) -> Self {
        let mut names: Vec<String> = BASE_NAMES.iter().map(|s| (*s).to_owned()).collect();
        let mut units: Vec<String> = BASE_UNITS.iter().map(|s| (*s).to_owned()).collect();
        let mut low = BASE_LOW.to_vec();
        let mut high = BASE_HIGH.to_vec();
        high[GEAR] = gear_count.max(1) as f32;
        for k in 0..lookahead {
            names.push(format!("grade_ahead_{}", k + 1));
            units.push("1".to_owned());
            low.push(GRADE_AHEAD_BOUNDS[0]);
            high.push(GRADE_AHEAD_BOUNDS[1]);
        }
        ObservationLayout {
            names,
            units,
            low,
            high,
            normalized,
        }
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether there are no entries (never: there are at least 8).
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The bounds of the Box the Python side declares: the raw bounds, or
    /// [−1, 1] everywhere when normalized.
    pub fn space_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        if self.normalized {
            (vec![-1.0; self.len()], vec![1.0; self.len()])
        } else {
            (self.low.clone(), self.high.clone())
        }
    }
}

/// Clips `x` into `[lo, hi]` (NaN → `lo`) and, if `normalize`, maps it to
/// [−1, 1].
#[inline]
pub(crate) fn encode(x: f64, lo: f32, hi: f32, normalize: bool) -> f32 {
    let v = (x as f32).max(lo).min(hi);
    if !normalize {
        return v;
    }
    let span = f64::from(hi) - f64::from(lo);
    if span > 0.0 {
        let n = 2.0 * ((f64::from(v) - f64::from(lo)) / span) - 1.0;
        (n as f32).clamp(-1.0, 1.0)
    } else {
        0.0
    }
}

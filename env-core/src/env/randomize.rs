//! Random episode draws and the reset options that fix any part of them.
//!
//! # Default ranges
//! | part | default | field |
//! | --- | --- | --- |
//! | course length | uniform 2000–5000 m | `course.length_m` |
//! | course segments | flats, climbs, descents, rollers, equally likely; each 200–1000 m | `course.weights`, `course.segment_length_m` |
//! | flat grade | uniform ±0.01 | `course.flat_max_grade` |
//! | climb / descent grade | uniform 0.02–0.12 (up / down) | `course.min_hill_grade`, `course.max_abs_grade` |
//! | rollers | alternating up/down pieces of 50–200 m at ±(0.02–0.06), first direction random | `course.roller_piece_m`, `course.roller_max_grade` |
//! | steady wind | uniform −4..+4 m/s (positive = headwind) | `wind.mean_mps` |
//! | gusts (OU) | σ uniform 0–1.5 m/s, τ = 3 s | `wind.gust_sigma_mps`, `wind.gust_tau_s` |
//! | drifting mean (OU) | σ uniform 0–1 m/s, τ = 600 s | `wind.drift_sigma_mps`, `wind.drift_tau_s` |
//! | wind bound | \|wind\| ≤ 20 m/s | `wind.max_abs_mps` |
//! | rider mass | uniform 55–100 kg | `rider_mass_kg` |
//! | target cadence | uniform 70–110 rpm | `target_cadence_rpm` |
//! | target power | uniform 100–300 W | `target_power_w` |
//! | bike preset | one of roadster, sports, racing | `presets` |
//! | chainring | one of 32, 42 teeth | `front_teeth` |
//! | start speed | uniform 2–8 m/s | `initial_speed_mps` |
//! | start gear | Shift and Ride: the gear whose cadence at the start speed is nearest the target cadence (ties: the easier gear); Cadence: the gear in which the target cadence is reachable over the widest range of grades ([`super::reachable`]), the random course's grades kept inside that range | `start_gear` |
//!
//! # Profiles
//! [`RandomizationConfig::profile`] names the distributions: `default` (the
//! table above, for training) and `harsh` (for stress tests: climbs and
//! descents to 20 %, rollers to 10 %, steady wind −6..6 m/s, gusts σ up to
//! 5 m/s, drift σ up to 2 m/s, riders of 45–130 kg, targets of 50–130 rpm
//! and 80–400 W, all five bike presets) and `harsh_riders` (the default
//! roads and winds with the harsh riders, targets and bikes: a training
//! distribution that reaches the stress tests' targets without their roads)
//! and `wide_cadence` (the default distributions but for the harsh target
//! cadences, 50–130 rpm: the stress tests' cadences and nothing else of
//! theirs) and `wide_mass` (the default distributions but for the harsh
//! riders' masses, 45–130 kg, which the suite's heavy and light riders,
//! 110 and 52 kg, lie in and the default's 55–100 kg do not).
//!
//! Every random profile starts at distance 0 and elevation 0 and is built
//! with [`crate::course::Course::from_profile`]: a piece of road length `Δd`
//! at grade `g` rises `Δd · g / sqrt(1 + g²)`.
//!
//! # Draw order (the determinism contract)
//! At each reset the environment's stream draws, always and in this order:
//! the course seed (u64), the wind seed (u64), the wind's mean, gust σ and
//! drift σ, the rider mass, target cadence, target power, preset, chainring,
//! start speed and a uniform for a random start gear: a fixed number of
//! draws, whatever the options fix. The course is generated from its own
//! stream seeded by the course seed (only when not fixed), and the wind runs
//! on its own stream seeded by the wind seed. Fixing one part by a reset
//! option therefore never changes the others.

use crate::check::RangeError;
use std::path::Path;

use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::error::{check_interval, check_range, EnvError};
use crate::bike::Preset;
use crate::course::{Course, CourseSpec};
use crate::wind::WindSpec;

/// Relative weights of the kinds of random course segment (≥ 0, not all 0).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SegmentWeights {
    /// Flat road. Default 1.
    pub flat: f64,
    /// A climb. Default 1.
    pub climb: f64,
    /// A descent. Default 1.
    pub descent: f64,
    /// Rollers: short alternating climbs and descents. Default 1.
    pub rollers: f64,
}

impl Default for SegmentWeights {
    fn default() -> Self {
        SegmentWeights {
            flat: 1.0,
            climb: 1.0,
            descent: 1.0,
            rollers: 1.0,
        }
    }
}

/// Random elevation profiles (module docs' table).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CourseRandomization {
    /// Course length range, m, within [100, 1e6]. Default [2000, 5000].
    pub length_m: [f64; 2],
    /// Segment length range, m, within [10, 1e5]. Default [200, 1000].
    pub segment_length_m: [f64; 2],
    /// Largest |grade| of climbs and descents, in [0, 1]. Default 0.12.
    pub max_abs_grade: f64,
    /// Smallest |grade| of climbs, descents and rollers, in [0, max_abs_grade].
    /// Default 0.02.
    pub min_hill_grade: f64,
    /// Largest |grade| of flats, in [0, max_abs_grade]. Default 0.01.
    pub flat_max_grade: f64,
    /// Length range of one roller piece, m, within [10, 1e5]. Default [50, 200].
    pub roller_piece_m: [f64; 2],
    /// Largest |grade| of rollers, in [min_hill_grade, max_abs_grade]. Default 0.06.
    pub roller_max_grade: f64,
    /// How likely each kind of segment is.
    pub weights: SegmentWeights,
}

impl Default for CourseRandomization {
    fn default() -> Self {
        CourseRandomization {
            length_m: [2000.0, 5000.0],
            segment_length_m: [200.0, 1000.0],
            max_abs_grade: 0.12,
            min_hill_grade: 0.02,
            flat_max_grade: 0.01,
            roller_piece_m: [50.0, 200.0],
            roller_max_grade: 0.06,
            weights: SegmentWeights::default(),
        }
    }
}

/// Random wind (module docs' table); see [`crate::wind`] for the processes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindRandomization {
    /// Range of the steady wind, m/s, positive = headwind, within [−30, 30].
    /// Default [−4, 4].
    pub mean_mps: [f64; 2],
    /// Range of the gusts' σ, m/s, within [0, 20]. Default [0, 1.5].
    pub gust_sigma_mps: [f64; 2],
    /// Gust time constant, s, in (0, 1e5]. Default 3.
    pub gust_tau_s: f64,
    /// Range of the drifting mean's σ, m/s, within [0, 20]. Default [0, 1].
    pub drift_sigma_mps: [f64; 2],
    /// Drift time constant, s, in (0, 1e6]. Default 600.
    pub drift_tau_s: f64,
    /// Bound on |wind|, m/s, in [max |mean|, 100] and > 0. Default 20.
    pub max_abs_mps: f64,
}

impl Default for WindRandomization {
    fn default() -> Self {
        WindRandomization {
            mean_mps: [-4.0, 4.0],
            gust_sigma_mps: [0.0, 1.5],
            gust_tau_s: 3.0,
            drift_sigma_mps: [0.0, 1.0],
            drift_tau_s: 600.0,
            max_abs_mps: 20.0,
        }
    }
}

/// How the starting gear is chosen when the reset options do not fix it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StartGear {
    /// `reachable` for the Cadence task (whose gear is fixed for the
    /// episode), `nearest_target` for Shift and Ride.
    #[default]
    Auto,
    /// The gear whose cadence at the start speed is nearest the target
    /// cadence (ties: the easier, lower-numbered gear).
    NearestTarget,
    /// The gear in which the target cadence can be held over the widest
    /// range of grades, for the episode's rider, bike and wind; a random
    /// course's grades are then kept inside that range, so that the target
    /// is reachable everywhere ([`super::reachable`]).
    Reachable,
    /// Uniformly random over the cassette.
    Random,
}

/// What is randomized per episode and over which ranges (module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomizationConfig {
    /// Random elevation profiles.
    pub course: CourseRandomization,
    /// Random wind.
    pub wind: WindRandomization,
    /// Rider mass range, kg, within [20, 300]. Default [55, 100].
    pub rider_mass_kg: [f64; 2],
    /// Target cadence range, rpm, within [20, 200]. Default [70, 110].
    pub target_cadence_rpm: [f64; 2],
    /// Target power range, W, within [1, 2000]. Default [100, 300].
    pub target_power_w: [f64; 2],
    /// Bike presets to choose from, uniformly; not empty. Default
    /// roadster, sports, racing.
    pub presets: Vec<Preset>,
    /// Chainrings to choose from, uniformly; each one of
    /// `drivetrain.chainrings`; not empty. Default 32, 42.
    pub front_teeth: Vec<u32>,
    /// Start speed range, m/s, within [0, 30]. Default [2, 8].
    pub initial_speed_mps: [f64; 2],
    /// How the start gear is chosen. Default `auto`.
    pub start_gear: StartGear,
}

impl Default for RandomizationConfig {
    fn default() -> Self {
        RandomizationConfig {
            course: CourseRandomization::default(),
            wind: WindRandomization::default(),
            rider_mass_kg: [55.0, 100.0],
            target_cadence_rpm: [70.0, 110.0],
            target_power_w: [100.0, 300.0],
            presets: vec![Preset::Roadster, Preset::Sports, Preset::Racing],
            front_teeth: vec![32, 42],
            initial_speed_mps: [2.0, 8.0],
            start_gear: StartGear::Auto,
        }
    }
}

/// Names of [`RandomizationConfig::profile`].
pub const PROFILES: [&str; 5] = ["default", "harsh", "harsh_riders", "wide_cadence", "wide_mass"];

impl RandomizationConfig {
    /// The `harsh` distributions of stress tests (module docs' "Profiles"):
    /// [`RandomizationConfig::harsh_riders`] on steeper roads in stronger winds.
    pub fn harsh() -> Self {
        RandomizationConfig {
            course: CourseRandomization {
                max_abs_grade: 0.20,
                roller_max_grade: 0.10,
                ..CourseRandomization::default()
            },
            wind: WindRandomization {
                mean_mps: [-6.0, 6.0],
                gust_sigma_mps: [0.0, 5.0],
                drift_sigma_mps: [0.0, 2.0],
                ..WindRandomization::default()
            },
            ..RandomizationConfig::harsh_riders()
        }
    }

    /// The `harsh_riders` distributions: the default roads and winds with the
    /// harsh profile's riders (45–130 kg), targets (50–130 rpm, 80–400 W) and
    /// all five bike presets.
    pub fn harsh_riders() -> Self {
        RandomizationConfig {
            rider_mass_kg: [45.0, 130.0],
            target_cadence_rpm: [50.0, 130.0],
            target_power_w: [80.0, 400.0],
            presets: Preset::ALL.to_vec(),
            ..RandomizationConfig::default()
        }
    }

    /// The `wide_cadence` distributions: the default ones with the harsh
    /// profile's target cadences (50–130 rpm) and nothing else of it.
    pub fn wide_cadence() -> Self {
        RandomizationConfig {
            target_cadence_rpm: RandomizationConfig::harsh_riders().target_cadence_rpm,
            ..RandomizationConfig::default()
        }
    }

    /// The `wide_mass` distributions: the default ones with the harsh
    /// profile's rider masses (45–130 kg) and nothing else of it.
    pub fn wide_mass() -> Self {
        RandomizationConfig {
            rider_mass_kg: RandomizationConfig::harsh_riders().rider_mass_kg,
            ..RandomizationConfig::default()
        }
    }

    /// The named distributions: `default`, `harsh`, `harsh_riders`,
    /// `wide_cadence` or `wide_mass` ([`PROFILES`]).
    pub fn profile(name: &str) -> Result<Self, EnvError> {
        match name {
            "default" => Ok(RandomizationConfig::default()),
            "harsh" => Ok(RandomizationConfig::harsh()),
            "harsh_riders" => Ok(RandomizationConfig::harsh_riders()),
            "wide_cadence" => Ok(RandomizationConfig::wide_cadence()),
            "wide_mass" => Ok(RandomizationConfig::wide_mass()),
            other => Err(EnvError::Invalid {
                field: "randomization profile".into(),
                message: format!("{other:?} is not one of {PROFILES:?}"),
            }),
        }
    }
}

impl RandomizationConfig {
    /// Checks every field; `chainrings` are the drivetrain's.
    pub fn validate(&self, chainrings: &[u32]) -> Result<(), EnvError> {
        let c = &self.course;
        check_interval("randomization.course.length_m", c.length_m, 100.0, 1e6, "m")?;
        check_interval(
            "randomization.course.segment_length_m",
            c.segment_length_m,
            10.0,
            1e5,
            "m",
        )?;
        check_range(
            "randomization.course.max_abs_grade",
            c.max_abs_grade,
            0.0,
            1.0,
            "[0, 1]",
        )?;
        let hill = format!("[0, {}] (max_abs_grade)", c.max_abs_grade);
        check_range(
            "randomization.course.min_hill_grade",
            c.min_hill_grade,
            0.0,
            c.max_abs_grade,
            &hill,
        )?;
        check_range(
            "randomization.course.flat_max_grade",
            c.flat_max_grade,
            0.0,
            c.max_abs_grade,
            &hill,
        )?;
        check_interval(
            "randomization.course.roller_piece_m",
            c.roller_piece_m,
            10.0,
            1e5,
            "m",
        )?;
        check_range(
            "randomization.course.roller_max_grade",
            c.roller_max_grade,
            c.min_hill_grade,
            c.max_abs_grade,
            &format!(
                "[{}, {}] (min_hill_grade, max_abs_grade)",
                c.min_hill_grade, c.max_abs_grade
            ),
        )?;
        let w = &c.weights;
        for (name, v) in [
            ("flat", w.flat),
            ("climb", w.climb),
            ("descent", w.descent),
            ("rollers", w.rollers),
        ] {
            check_range(
                &format!("randomization.course.weights.{name}"),
                v,
                0.0,
                1e6,
                "[0, 1e6]",
            )?;
        }
        if w.flat + w.climb + w.descent + w.rollers <= 0.0 {
            return Err(EnvError::Invalid {
                field: "randomization.course.weights".into(),
                message: "all weights are 0; give at least one positive weight".into(),
            });
        }
        let wr = &self.wind;
        check_interval("randomization.wind.mean_mps", wr.mean_mps, -30.0, 30.0, "m/s")?;
        check_interval(
            "randomization.wind.gust_sigma_mps",
            wr.gust_sigma_mps,
            0.0,
            20.0,
            "m/s",
        )?;
        check_range(
            "randomization.wind.gust_tau_s",
            wr.gust_tau_s,
            1e-6,
            1e5,
            "(0, 1e5] s",
        )?;
        check_interval(
            "randomization.wind.drift_sigma_mps",
            wr.drift_sigma_mps,
            0.0,
            20.0,
            "m/s",
        )?;
        check_range(
            "randomization.wind.drift_tau_s",
            wr.drift_tau_s,
            1e-6,
            1e6,
            "(0, 1e6] s",
        )?;
        let min_max = wr.mean_mps[0].abs().max(wr.mean_mps[1].abs()).max(1e-6);
        check_range(
            "randomization.wind.max_abs_mps",
            wr.max_abs_mps,
            min_max,
            100.0,
            &format!("[{min_max}, 100] m/s (at least the largest |mean_mps|)"),
        )?;
        check_interval(
            "randomization.rider_mass_kg",
            self.rider_mass_kg,
            20.0,
            300.0,
            "kg",
        )?;
        check_interval(
            "randomization.target_cadence_rpm",
            self.target_cadence_rpm,
            20.0,
            200.0,
            "rpm",
        )?;
        check_interval(
            "randomization.target_power_w",
            self.target_power_w,
            1.0,
            2000.0,
            "W",
        )?;
        check_interval(
            "randomization.initial_speed_mps",
            self.initial_speed_mps,
            0.0,
            30.0,
            "m/s",
        )?;
        if self.presets.is_empty() {
            return Err(EnvError::Invalid {
                field: "randomization.presets".into(),
                message: "is empty; give at least one preset".into(),
            });
        }
        if self.front_teeth.is_empty() {
            return Err(EnvError::Invalid {
                field: "randomization.front_teeth".into(),
                message: "is empty; give at least one chainring".into(),
            });
        }
        for (i, t) in self.front_teeth.iter().enumerate() {
            if !chainrings.contains(t) {
                return Err(EnvError::Invalid {
                    field: format!("randomization.front_teeth[{i}]"),
                    message: format!("{t} is not one of drivetrain.chainrings {chainrings:?}"),
                });
            }
        }
        Ok(())
    }
}

/// Fixes parts of the next episode for deterministic evaluation (Gymnasium's
/// `reset(options=...)`, passed as JSON). Every field is optional; unknown
/// keys are errors. Fixed parts replace the random draws without changing
/// the other draws (module docs' draw order).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ResetOptions {
    /// The course: any [`CourseSpec`] (`constant`, `ramp`, `profile`, `gpx`;
    /// a relative GPX path is read from the current directory). Constant and
    /// ramp courses have no end: only the time limit or a stall ends them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub course: Option<CourseSpec>,
    /// The wind (its random parts still run on the episode's wind seed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wind: Option<WindSpec>,
    /// Rider mass, kg, in [20, 300].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rider_mass_kg: Option<f64>,
    /// Target cadence, rpm, in [20, 200].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_cadence_rpm: Option<f64>,
    /// Target power, W, in [1, 2000].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_power_w: Option<f64>,
    /// Bike preset.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub preset: Option<Preset>,
    /// Start speed, m/s, in [0, 30].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_speed_mps: Option<f64>,
    /// Start gear, in 1..=number of cogs (1 = largest cog, easiest).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gear: Option<usize>,
    /// Start force fraction, in [0, 1]. Default: the target-power rider's
    /// fraction at the start state (see [`crate::env::rider_model`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub force_fraction: Option<f64>,
    /// Chainring teeth; one of `drivetrain.chainrings`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub front_teeth: Option<u32>,
}

impl ResetOptions {
    /// Parses options from JSON (`""`, `"null"` and `"{}"` are no options);
    /// unknown keys are errors that name the key.
    pub fn from_json(text: &str) -> Result<Self, EnvError> {
        let trimmed = text.trim();
        if trimmed.is_empty() || trimmed == "null" {
            return Ok(ResetOptions::default());
        }
        crate::json::from_str(trimmed).map_err(|e| EnvError::Parse {
            what: "reset options",
            message: e,
        })
    }
}

/// Validated reset options, with the course built (GPX read) once.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ResolvedOptions {
    pub(crate) course: Option<Course>,
    pub(crate) wind: Option<WindSpec>,
    pub(crate) rider_mass_kg: Option<f64>,
    pub(crate) target_cadence_rpm: Option<f64>,
    pub(crate) target_power_w: Option<f64>,
    pub(crate) preset: Option<Preset>,
    pub(crate) initial_speed_mps: Option<f64>,
    pub(crate) gear: Option<usize>,
    pub(crate) force_fraction: Option<f64>,
    pub(crate) front_teeth: Option<u32>,
}

fn opt(field: &str, v: Option<f64>, lo: f64, hi: f64, allowed: &str) -> Result<Option<f64>, EnvError> {
    v.map(|x| check_range(field, x, lo, hi, allowed)).transpose()
}

impl ResolvedOptions {
    /// Validates `options` against a drivetrain with `chainrings` and
    /// `gear_count` cogs, and builds the course.
    pub(crate) fn new(
        options: &ResetOptions,
        chainrings: &[u32],
        gear_count: usize,
    ) -> Result<Self, EnvError> {
        let course = match &options.course {
            Some(spec) => Some(spec.build(None::<&Path>)?),
            None => None,
        };
        if let Some(w) = &options.wind {
            w.validate()?;
        }
        if let Some(g) = options.gear {
            if g < 1 || g > gear_count {
                return Err(EnvError::from(RangeError::new(
                    "options.gear",
                    g as f64,
                    format!("1..={gear_count}"),
                )));
            }
        }
        if let Some(t) = options.front_teeth {
            if !chainrings.contains(&t) {
                return Err(EnvError::Invalid {
                    field: "options.front_teeth".into(),
                    message: format!("{t} is not one of drivetrain.chainrings {chainrings:?}"),
                });
            }
        }
        Ok(ResolvedOptions {
            course,
            wind: options.wind.clone(),
            rider_mass_kg: opt(
                "options.rider_mass_kg",
                options.rider_mass_kg,
                20.0,
                300.0,
                "[20, 300] kg",
            )?,
            target_cadence_rpm: opt(
                "options.target_cadence_rpm",
                options.target_cadence_rpm,
                20.0,
                200.0,
                "[20, 200] rpm",
            )?,
            target_power_w: opt(
                "options.target_power_w",
                options.target_power_w,
                1.0,
                2000.0,
                "[1, 2000] W",
            )?,
            preset: options.preset,
            initial_speed_mps: opt(
                "options.initial_speed_mps",
                options.initial_speed_mps,
                0.0,
                30.0,
                "[0, 30] m/s",
            )?,
            gear: options.gear,
            force_fraction: opt(
                "options.force_fraction",
                options.force_fraction,
                0.0,
                1.0,
                "[0, 1]",
            )?,
            front_teeth: options.front_teeth,
        })
    }
}

/// The random draws of one reset, before the options are applied.
#[derive(Clone, Debug)]
pub(crate) struct Draw {
    pub course_seed: u64,
    pub wind_seed: u64,
    pub wind: WindSpec,
    pub rider_mass_kg: f64,
    pub target_cadence_rpm: f64,
    pub target_power_w: f64,
    pub preset: Preset,
    pub front_teeth: u32,
    pub initial_speed_mps: f64,
    pub gear_uniform: f64,
}

#[inline]
fn uniform(rng: &mut ChaCha8Rng, range: [f64; 2]) -> f64 {
    let u: f64 = rng.random();
    range[0] + (range[1] - range[0]) * u
}

#[inline]
fn pick<T: Copy>(rng: &mut ChaCha8Rng, items: &[T]) -> T {
    let u: f64 = rng.random();
    let i = ((u * items.len() as f64) as usize).min(items.len() - 1);
    items[i]
}

impl RandomizationConfig {
    /// Draws one episode's values in the documented order (validated config).
    pub(crate) fn draw(&self, rng: &mut ChaCha8Rng) -> Draw {
        let course_seed = rng.next_u64();
        let wind_seed = rng.next_u64();
        let w = &self.wind;
        let wind = WindSpec {
            mean_mps: uniform(rng, w.mean_mps),
            gust_sigma_mps: uniform(rng, w.gust_sigma_mps),
            gust_tau_s: w.gust_tau_s,
            drift_sigma_mps: uniform(rng, w.drift_sigma_mps),
            drift_tau_s: w.drift_tau_s,
            max_abs_mps: Some(w.max_abs_mps),
        };
        Draw {
            course_seed,
            wind_seed,
            wind,
            rider_mass_kg: uniform(rng, self.rider_mass_kg),
            target_cadence_rpm: uniform(rng, self.target_cadence_rpm),
            target_power_w: uniform(rng, self.target_power_w),
            preset: pick(rng, &self.presets),
            front_teeth: pick(rng, &self.front_teeth),
            initial_speed_mps: uniform(rng, self.initial_speed_mps),
            gear_uniform: rng.random(),
        }
    }
}

/// Shortest piece of a random profile, m (shorter remainders are dropped).
const MIN_PIECE_M: f64 = 1.0;

/// The points `(distance m, elevation m)` of a random profile drawn from
/// `seed` (a validated config): segments of flats, climbs, descents and
/// rollers until the drawn length (module docs).
pub fn random_profile(config: &CourseRandomization, seed: u64) -> Vec<(f64, f64)> {
    random_profile_within(config, seed, [f64::NEG_INFINITY, f64::INFINITY])
}

/// [`random_profile`] with every drawn grade clamped into `bounds`
/// (`[low, high]`, low ≤ high): the same draws, so the same segment lengths.
pub fn random_profile_within(config: &CourseRandomization, seed: u64, bounds: [f64; 2]) -> Vec<(f64, f64)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let length = uniform(&mut rng, config.length_m);
    let w = &config.weights;
    let total = w.flat + w.climb + w.descent + w.rollers;
    let mut points = vec![(0.0, 0.0)];
    let (mut d, mut h) = (0.0f64, 0.0f64);
    let mut push = |d: &mut f64, h: &mut f64, len: f64, grade: f64| {
        let len = len.min(length - *d);
        if len < MIN_PIECE_M {
            return false;
        }
        let grade = grade.clamp(bounds[0], bounds[1]);
        *d += len;
        *h += len * grade / (1.0 + grade * grade).sqrt();
        points.push((*d, *h));
        true
    };
    while length - d >= MIN_PIECE_M {
        let pick_u: f64 = rng.random::<f64>() * total;
        let seg = uniform(&mut rng, config.segment_length_m);
        let hill = [config.min_hill_grade, config.max_abs_grade];
        if pick_u < w.flat {
            let g = uniform(&mut rng, [-config.flat_max_grade, config.flat_max_grade]);
            push(&mut d, &mut h, seg, g);
        } else if pick_u < w.flat + w.climb {
            let g = uniform(&mut rng, hill);
            push(&mut d, &mut h, seg, g);
        } else if pick_u < w.flat + w.climb + w.descent {
            let g = uniform(&mut rng, hill);
            push(&mut d, &mut h, seg, -g);
        } else {
            let amplitude = uniform(&mut rng, [config.min_hill_grade, config.roller_max_grade]);
            let mut sign = if rng.random::<bool>() { 1.0 } else { -1.0 };
            let end = (d + seg).min(length);
            while end - d >= MIN_PIECE_M {
                let piece = uniform(&mut rng, config.roller_piece_m).min(end - d);
                if !push(&mut d, &mut h, piece, sign * amplitude) {
                    break;
                }
                sign = -sign;
            }
        }
    }
    points
}

/// The random course of `seed` (a validated config), its grades within `bounds`.
pub fn random_course(config: &CourseRandomization, seed: u64, bounds: [f64; 2]) -> Result<Course, EnvError> {
    Ok(Course::from_profile(&random_profile_within(
        config, seed, bounds,
    ))?)
}

//! The reinforcement-learning environment: one ride as a Gymnasium-style
//! episode. All env logic (dynamics, rider model, reward, termination,
//! random draws) is here; the Python classes only convert.
//!
//! Three tasks share one observation layout ([`Task`]), in three versions
//! (Python ids `-v1`, `-v2` and `-v3`, [`EnvConfig::version`]):
//!
//! | task | Gymnasium ids | agent controls | force from | gear |
//! | --- | --- | --- | --- | --- |
//! | `cadence` | `velogym/Cadence-v1`, `-v2`, `-v3` | force change | agent | fixed for the episode, chosen so the target is reachable |
//! | `shift` | `velogym/Shift-v1`, `-v2`, `-v3` | shift −2..=+2 | [`RiderModel`] | agent |
//! | `ride` | `velogym/Ride-v1`, `-v2`, `-v3` | both | agent | agent |
//!
//! A version is a set of defaults for the fields a configuration leaves
//! out ([`EnvConfig::from_json`]); v1's are [`EnvConfig::default`], v2
//! changes these, and v3 keeps v2's and changes the reward's quality:
//!
//! | field | v1 | v2 | v3 |
//! | --- | --- | --- | --- |
//! | `observe_shift_history` | false | true (`time_since_shift_s`, `last_shift_direction`) | as v2 |
//! | `lookahead_m` | none | 10, 30, 60, 120 m ([`config::V2_LOOKAHEAD_M`]) | as v2 |
//! | `reward.costs` | `quality_share` | `absolute` ([`reward`]) | as v2 |
//! | `reward.shift_cost`, `shift_recency_cost`, `reversal_cost`, `force_cost` | 0.05, 0, 0, 0.2 | 5, 2, 10, 1 | as v2 |
//! | `sim.integrator`, `sim.physics_step_s` | `rk4`, 0.01 s | `fitted_rk4`, 0.02 s | as v2 |
//! | `reward.cadence_quality`, `cadence_scale_rpm` | `linear`, 20 rpm | as v1 | `exponential`, 10 rpm |
//! | `reward.gate_power_by_cadence` | false | false | true |
//!
//! Every version offers the minimum dwell ([`EnvConfig::min_shift_interval_s`],
//! with [`Env::write_action_mask`]), the observed error integral, fine
//! error and power error ([`EnvConfig::observe_error_integral`],
//! [`EnvConfig::observe_fine_error`], [`EnvConfig::observe_power_error`]),
//! the step's constrained-RL `cost`,
//! `shift_blocked` and `target_feasible` ([`StepInfo`]), and every episode
//! statistic. A v1 episode is what it was before v2 existed, bit for bit
//! (`tests/recorded_versions.rs`), and a v2 episode what it was before v3
//! (the same test's recorded v2 episodes).
//!
//! # Observation
//! `f32`, clipped into finite bounds (see [`observation`] for the table with
//! the normalization's centers and scales): cadence, filtered cadence rate,
//! speed, grade, target cadence, gear, force fraction, target power, cadence
//! error (target − cadence), then the grade `lookahead_m[k]` ahead for each
//! [`EnvConfig::lookahead_m`]. With [`EnvConfig::normalize`] every entry is
//! mapped to `(x − center) / scale` with typical values of a ride.
//!
//! # Actions
//! A flat `f64` slice, decoded per [`ActionMode`] (see [`action`]):
//!
//! | task | `native` | `box` | `multi_discrete` |
//! | --- | --- | --- | --- |
//! | Cadence | `[Δf ∈ [−1, 1]]` | `[Δf ∈ [−1, 1]]` | `[level ∈ 0..21]` |
//! | Shift | `[index ∈ 0..=4]` | `[s ∈ [−1, 1]]` | `[index ∈ 0..=4]` |
//! | Ride | `[Δf, index]` | `[Δf, s]` | `[level, index]` |
//!
//! Δf is scaled by `max_force_change` (default 0.1; the thesis's fuzzy
//! controller uses 1), added to the previous force fraction and saturated to
//! [0, 1]; a level maps to `linspace(−max_force_change, max_force_change,
//! force_levels)`; the shift is `index − 2`, or `round(2 s)` for a Box, added
//! to the gear and saturated to 1..=cogs. Box values outside [−1, 1] are
//! clipped; NaN/inf, a wrong length, non-integer or out-of-range discrete
//! values are errors. [`Env::step_action`] takes a decoded [`Action`].
//!
//! # Reward
//! Each step earns its quality in [0, 1] (cadence, and in Ride power,
//! tracking) reduced by its control costs (shifts, and the agent's force
//! changes); stalling forfeits the steps left and a ride that reaches the
//! course's end is credited the steps left at its mean reward (see
//! [`reward`] for the formulas and why). Every term is reported in
//! [`StepInfo::reward`], and [`Env::episode_stats`] gathers the episode's
//! statistics ([`episode_stats`]).
//!
//! # Starting state
//! At each reset ([`randomize`] has the ranges and the draw order): a random
//! elevation profile of 2–5 km (flats, climbs, descents, rollers, |grade| ≤
//! 0.12), a random wind (steady −4..4 m/s, OU gusts σ 0–1.5 m/s, drifting
//! mean σ 0–1 m/s), rider mass 55–100 kg, target cadence 70–110 rpm, target
//! power 100–300 W, a roadster, sports or racing bike, chainring 32 or 42,
//! start speed 2–8 m/s at distance 0, the gear (nearest the target cadence;
//! in Cadence the one holding the target over the widest grades, the course
//! kept within them: [`reachable`]), and the force fraction of the
//! target-power rider (`2 P_target / (W L_c ω_c)`, capped). [`ResetOptions`]
//! fix any part, and [`Env::replay_options`] gives the options that replay
//! the current episode.
//!
//! # Episode end
//! | reason | when | flag |
//! | --- | --- | --- |
//! | `course_end` | distance ≥ course length (profile and GPX courses) | terminated |
//! | `stalled` | speed < `stall_speed_mps` (0.5) on a grade > 0 for longer than `stall_time_s` (5 s) | terminated |
//! | `time_limit` | `max_episode_steps` (6000) control steps done | truncated |
//!
//! `course_end` takes precedence over `stalled`, and both over `time_limit`.
//!
//! # Determinism
//! Each env owns one `ChaCha8Rng` stream: `reset(Some(s))` reseeds it from
//! `s`, `reset(None)` continues it (an env that was never seeded starts from
//! seed 0). The same seed and actions give bit-identical episodes, also
//! after a serde round trip ([`Env`] is `Clone + Serialize + Deserialize`).

pub mod action;
pub mod config;
pub mod episode_stats;
mod error;
pub mod observation;
pub mod randomize;
pub mod reachable;
mod render;
pub mod reward;
pub mod rider_model;
pub mod shift_history;

use crate::check::{Num, RangeError};
use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

pub use action::{Action, ActionComponent, ActionLayout};
pub use config::{
    ActionMode, EnvConfig, EpisodeConfig, Task, DEFAULT_MAX_EPISODE_STEPS, DEFAULT_MAX_FORCE_CHANGE,
    TASK_VERSIONS,
};
pub use episode_stats::{EpisodeStats, StatsConfig};
pub use error::EnvError;
pub use observation::ObservationLayout;
pub use randomize::{
    random_course, random_profile, random_profile_within, CourseRandomization, RandomizationConfig,
    ResetOptions, ResolvedOptions, SegmentWeights, StartGear, WindRandomization, PROFILES,
};
pub use reward::{CadenceQuality, CostMode, RewardConfig, RewardTerms};
pub use rider_model::{target_power_fraction, RiderModel};
pub use shift_history::ShiftHistory;

use crate::bike::{BikeSpec, Preset};
use crate::drivetrain::Drivetrain;
use crate::dynamics::Model;
use crate::rider::Rider;
use crate::sim::Ride;
use crate::wind::WindSpec;
use episode_stats::StepSample;
use observation::encode;
use reward::{finish_credit, RewardInput};
use rider_model::{RiderInputs, RiderState};

/// Why an episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// The rider reached the course's end (terminated).
    CourseEnd,
    /// The rider stalled on a climb (terminated).
    Stalled,
    /// `max_episode_steps` reached (truncated).
    TimeLimit,
}

impl EndReason {
    /// Every reason, in the order of [`EndReason::code`] from 1 (0 = running).
    pub const ALL: [EndReason; 3] = [EndReason::CourseEnd, EndReason::Stalled, EndReason::TimeLimit];

    /// A small code for arrays over envs: 0 for a running episode, else 1 +
    /// the reason's index in [`EndReason::ALL`].
    pub fn code(reason: Option<EndReason>) -> u8 {
        match reason {
            None => 0,
            Some(EndReason::CourseEnd) => 1,
            Some(EndReason::Stalled) => 2,
            Some(EndReason::TimeLimit) => 3,
        }
    }

    /// The snake-case name (`course_end`, `stalled`, `time_limit`).
    pub fn name(self) -> &'static str {
        match self {
            EndReason::CourseEnd => "course_end",
            EndReason::Stalled => "stalled",
            EndReason::TimeLimit => "time_limit",
        }
    }

    /// Whether this is a termination (as opposed to a truncation).
    pub fn is_terminal(self) -> bool {
        !matches!(self, EndReason::TimeLimit)
    }
}

/// What one step (or a reset) reports besides the observation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepInfo {
    /// The reward, term by term (all 0 after a reset).
    pub reward: RewardTerms,
    /// Cadence at the end of the step, rpm (eq 2-26).
    pub cadence_rpm: f64,
    /// Filtered cadence rate, rpm/s (eq 3-1).
    pub cadence_rate_rpm_s: f64,
    /// Target minus actual cadence, rpm.
    pub cadence_error_rpm: f64,
    /// Speed, m/s (≥ 0).
    pub speed_mps: f64,
    /// Grade at the rider, rise over run.
    pub grade: f64,
    /// Cycle-averaged crank power `½ f W L_c ω_c`, W.
    pub rider_power_w: f64,
    /// Wind along the road, m/s, positive = headwind.
    pub wind_mps: f64,
    /// Distance along the course, m.
    pub distance_m: f64,
    /// Time since the episode's start, s.
    pub time_s: f64,
    /// Control steps done in the episode.
    pub steps: u64,
    /// Gear in use (1 = largest cog).
    pub gear: usize,
    /// Gears actually shifted this step (after saturation), positive = harder.
    pub shifted_gears: i64,
    /// Force fraction applied during the step.
    pub force_fraction: f64,
    /// Change of the force fraction actually applied this step.
    pub force_change: f64,
    /// A shift was asked for inside the minimum dwell and not made.
    pub shift_blocked: bool,
    /// Some gear the agent may use holds the target cadence at the step's
    /// grade and wind with a force in [0, force cap]
    /// ([`reachable::target_holdable`]).
    pub target_feasible: bool,
    /// The constrained-RL cost of the step (Safety-Gymnasium's convention):
    /// 1 for a chatter shift (less than `stats.chatter_window_s` after the
    /// previous) plus 1 for a reversal (within `stats.reversal_window_s`).
    pub cost: f64,
    /// Why the episode ended this step, if it did.
    pub end_reason: Option<EndReason>,
}

impl StepInfo {
    /// Names of [`StepInfo::float_values`]: the info's float entries by key,
    /// the same for one env (a dict of numbers) and a batch (arrays over
    /// envs). The reward terms are `reward_*`; the total is the reward itself.
    pub const FLOAT_KEYS: [&'static str; 20] = [
        "reward_cadence",
        "reward_power",
        "reward_shift",
        "reward_force",
        "reward_stall",
        "reward_finish",
        "cadence_rpm",
        "cadence_rate_rpm_s",
        "cadence_error_rpm",
        "speed_mps",
        "grade",
        "rider_power_w",
        "wind_mps",
        "distance_m",
        "time_s",
        "force_fraction",
        "force_change",
        "reward_shift_recency",
        "reward_reversal",
        "cost",
    ];

    /// Names of [`StepInfo::int_values`].
    pub const INT_KEYS: [&'static str; 5] = [
        "steps",
        "gear",
        "shifted_gears",
        "shift_blocked",
        "target_feasible",
    ];

    /// The float entries, in the order of [`StepInfo::FLOAT_KEYS`].
    #[inline]
    pub fn float_values(&self) -> [f64; 20] {
        let r = &self.reward;
        [
            r.cadence,
            r.power,
            r.shift,
            r.force,
            r.stall,
            r.finish,
            self.cadence_rpm,
            self.cadence_rate_rpm_s,
            self.cadence_error_rpm,
            self.speed_mps,
            self.grade,
            self.rider_power_w,
            self.wind_mps,
            self.distance_m,
            self.time_s,
            self.force_fraction,
            self.force_change,
            r.shift_recency,
            r.reversal,
            self.cost,
        ]
    }

    /// The integer entries, in the order of [`StepInfo::INT_KEYS`].
    #[inline]
    pub fn int_values(&self) -> [i64; 5] {
        [
            self.steps as i64,
            self.gear as i64,
            self.shifted_gears,
            i64::from(self.shift_blocked),
            i64::from(self.target_feasible),
        ]
    }
}

/// The fixed values of one episode (drawn or from the reset options).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeScenario {
    /// Seed of the random course (unused when the options fixed the course).
    pub course_seed: u64,
    /// Whether the course is a random profile (false = from the options).
    pub random_course: bool,
    /// Course length, m (`None` for constant and ramp courses).
    pub course_length_m: Option<f64>,
    /// Seed of the wind's stream.
    pub wind_seed: u64,
    /// The wind.
    pub wind: WindSpec,
    /// Rider mass, kg.
    pub rider_mass_kg: f64,
    /// Target cadence, rpm.
    pub target_cadence_rpm: f64,
    /// Target power, W.
    pub target_power_w: f64,
    /// Bike preset.
    pub preset: Preset,
    /// Chainring teeth.
    pub front_teeth: u32,
    /// Start speed, m/s.
    pub initial_speed_mps: f64,
    /// Start gear.
    pub initial_gear: usize,
    /// Start force fraction.
    pub initial_force_fraction: f64,
}

/// The result of one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepResult {
    /// The reward (`info.reward.total`).
    pub reward: f64,
    /// The episode terminated (course end or stall).
    pub terminated: bool,
    /// The episode was truncated (time limit).
    pub truncated: bool,
}

/// The controls [`Env::begin_step`] set, for [`Env::finish_step`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct PendingStep {
    old_gear: usize,
    new_gear: usize,
    old_f: f64,
    new_f: f64,
    shift_blocked: bool,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
struct Episode {
    ride: Ride,
    rider: RiderState,
    scenario: EpisodeScenario,
    stall_steps: u64,
    info: StepInfo,
    stats: EpisodeStats,
    /// The last shift (v2's observation, costs and dwell).
    #[serde(default)]
    shifts: ShiftHistory,
    /// A step met a non-finite ride state ([`EnvError::NonFinite`]): the
    /// episode is over and needs a reset.
    #[serde(default)]
    diverged: bool,
    /// `Σ e dt` of the cadence error over the episode's steps within
    /// ±[`observation::ERROR_INTEGRAL_BAND_RPM`], rpm·s, clipped at
    /// ±[`observation::ERROR_INTEGRAL_MAX`]: the optional observation, kept
    /// only when it is observed (0 otherwise).
    #[serde(default)]
    error_integral_rpm_s: f64,
    /// The gears' targets of the feasibility oracle, fixed for the episode
    /// ([`target_feasible`]): filled at its first use, rebuilt after a serde
    /// round trip.
    #[serde(skip)]
    gear_targets: Vec<reachable::GearTarget>,
}

/// One environment: a validated configuration, its random stream and the
/// current episode. `Clone`, and serde round trips (e.g. for pickling)
/// continue bit-identically; deserializing re-validates.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(try_from = "EnvState")]
pub struct Env {
    /// Shared by the clones of an env (a batch's envs): the configuration
    /// never changes, and one copy stays in cache for all of them.
    config: Arc<EnvConfig>,
    rng: ChaCha8Rng,
    episode: Option<Episode>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct EnvState {
    config: EnvConfig,
    rng: ChaCha8Rng,
    episode: Option<Episode>,
}

impl TryFrom<EnvState> for Env {
    type Error = EnvError;

    fn try_from(s: EnvState) -> Result<Self, EnvError> {
        s.config.validate()?;
        if let Some(ep) = &s.episode {
            // The ride validated itself when deserialized; here it must also
            // be a ride of this configuration.
            let ride = &ep.ride;
            let (substeps, wind_substeps) = s.config.sim.steps()?;
            let sim = &s.config.sim;
            let mismatch = |field: &'static str, value: f64, expected: f64| -> Result<(), EnvError> {
                if value == expected {
                    Ok(())
                } else {
                    Err(
                        RangeError::new(field, value, format!("{} (from the env config)", Num(expected)))
                            .into(),
                    )
                }
            };
            mismatch("env state ride.substeps", ride.substeps() as f64, substeps as f64)?;
            mismatch(
                "env state ride.wind_substeps",
                ride.wind_substeps() as f64,
                wind_substeps as f64,
            )?;
            mismatch(
                "env state ride.physics_step_s",
                ride.physics_step_s(),
                sim.physics_step_s,
            )?;
            mismatch(
                "env state ride.model.cadence_filter_tau_s",
                ride.model().cadence_filter_tau_s,
                sim.cadence_filter_tau_s,
            )?;
            let mut cassette = s.config.drivetrain.cassette.clone();
            cassette.sort_unstable_by(|a, b| b.cmp(a));
            let cogs: Vec<u32> = (1..=ride.drivetrain().gear_count())
                .map(|g| ride.drivetrain().rear_teeth(g))
                .collect();
            if cogs != cassette
                || !s
                    .config
                    .drivetrain
                    .chainrings
                    .contains(&ride.drivetrain().front_teeth)
            {
                return Err(EnvError::Invalid {
                    field: "env state ride.drivetrain".into(),
                    message: format!(
                        "cassette {cogs:?} with chainring {} is not one of the env config's drivetrain",
                        ride.drivetrain().front_teeth
                    ),
                });
            }
            for (field, value) in [
                ("env state ride.force_fraction", ride.force_fraction()),
                ("env state info.speed_mps", ep.info.speed_mps),
                ("env state info.distance_m", ep.info.distance_m),
                ("env state info.cadence_rpm", ep.info.cadence_rpm),
                ("env state info.cadence_rate_rpm_s", ep.info.cadence_rate_rpm_s),
                ("env state info.rider_power_w", ep.info.rider_power_w),
                ("env state info.reward.total", ep.info.reward.total),
            ] {
                crate::check::check(field, value, true, "finite")?;
            }
        }
        Ok(Env {
            config: Arc::new(s.config),
            rng: s.rng,
            episode: s.episode,
        })
    }
}

/// The gear whose cadence at `speed_mps` is nearest `target_rpm` (ties: lower).
fn nearest_gear(drivetrain: &Drivetrain, speed_mps: f64, target_rpm: f64) -> usize {
    let mut best = (1, f64::INFINITY);
    for g in 1..=drivetrain.gear_count() {
        let err = (drivetrain.cadence_rpm(speed_mps, drivetrain.ratio(g)) - target_rpm).abs();
        if err < best.1 {
            best = (g, err);
        }
    }
    best.0
}

impl Env {
    /// An environment of a validated `config`, its stream seeded from 0, not
    /// yet reset.
    pub fn new(config: EnvConfig) -> Result<Self, EnvError> {
        config.validate()?;
        Ok(Env {
            config: Arc::new(config),
            rng: ChaCha8Rng::seed_from_u64(0),
            episode: None,
        })
    }

    /// Reseeds the env's stream from `seed` without starting an episode (the
    /// next `reset(None)` continues from there).
    pub fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    /// An environment from a (partial) JSON configuration.
    pub fn from_config_json(text: &str) -> Result<Self, EnvError> {
        Env::new(EnvConfig::from_json(text)?)
    }

    /// The configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// This env on `config` from the next step on, the episode going on
    /// ([`crate::batch::Batch::set_reward`] and
    /// [`crate::batch::Batch::set_randomization`], which check it): `config`
    /// is this env's own but for its reward or its randomization (used from
    /// the next reset), and shared by every env of the batch.
    pub(crate) fn share_config(&mut self, config: Arc<EnvConfig>) {
        debug_assert!(
            EnvConfig {
                reward: self.config.reward,
                randomization: self.config.randomization.clone(),
                ..(*config).clone()
            } == *self.config
        );
        self.config = config;
    }

    /// Values in one observation.
    pub fn observation_dim(&self) -> usize {
        self.config.observation_dim()
    }

    /// Values in one action slice.
    pub fn action_dim(&self) -> usize {
        self.config.action_dim()
    }

    /// The observation layout (names, units, bounds).
    pub fn observation_layout(&self) -> ObservationLayout {
        ObservationLayout::new(&self.config, self.config.drivetrain.cassette.len())
    }

    /// The action layout (components in slice order).
    pub fn action_layout(&self) -> ActionLayout {
        ActionLayout::new(&self.config)
    }

    /// Validates reset options for this configuration (and reads a GPX
    /// course), for repeated resets with [`Env::reset_resolved`].
    pub fn resolve_options(&self, options: &ResetOptions) -> Result<ResolvedOptions, EnvError> {
        ResolvedOptions::new(
            options,
            &self.config.drivetrain.chainrings,
            self.config.drivetrain.cassette.len(),
        )
    }

    /// Starts an episode. `Some(seed)` reseeds the env's stream from `seed`;
    /// `None` continues it. `options` fix parts of the episode. On error the
    /// previous episode is kept (the stream may have advanced).
    pub fn reset(&mut self, seed: Option<u64>, options: &ResetOptions) -> Result<(), EnvError> {
        let resolved = self.resolve_options(options)?;
        self.reset_resolved(seed, &resolved)
    }

    /// [`Env::reset`] with already resolved options.
    pub fn reset_resolved(&mut self, seed: Option<u64>, options: &ResolvedOptions) -> Result<(), EnvError> {
        if let Some(s) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(s);
        }
        let cfg = &self.config;
        let draw = cfg.randomization.draw(&mut self.rng);
        let wind_spec = options.wind.clone().unwrap_or(draw.wind);
        let wind = wind_spec.build(draw.wind_seed)?;
        let preset = options.preset.unwrap_or(draw.preset);
        let rider_mass_kg = options.rider_mass_kg.unwrap_or(draw.rider_mass_kg);
        let target_cadence_rpm = options.target_cadence_rpm.unwrap_or(draw.target_cadence_rpm);
        let target_power_w = options.target_power_w.unwrap_or(draw.target_power_w);
        let front_teeth = options.front_teeth.unwrap_or(draw.front_teeth);
        let initial_speed_mps = options.initial_speed_mps.unwrap_or(draw.initial_speed_mps);

        let bike = BikeSpec::preset(preset).build()?;
        let rider = Rider::new(rider_mass_kg)?;
        let mut spec = cfg.drivetrain.clone();
        spec.front_teeth = front_teeth;
        spec.gear = 1;
        let (drivetrain, _) = spec.build()?;
        let n = drivetrain.gear_count();
        let model = Model::new(&bike, &rider, &drivetrain, cfg.sim.cadence_filter_tau_s);
        let fixed_gear = match options.gear {
            Some(g) => Some(drivetrain.check_gear("options.gear", g as i64)?),
            None => None,
        };
        let start_gear = match cfg.randomization.start_gear {
            StartGear::Auto if cfg.task == Task::Cadence => StartGear::Reachable,
            StartGear::Auto => StartGear::NearestTarget,
            other => other,
        };
        // The Cadence task's gear and the grades its target can be held on.
        let force_cap = if cfg.task.controls_force() {
            1.0
        } else {
            cfg.rider_model.force_cap()
        };
        let reach = |pieces: Option<&[(f64, f64)]>| match fixed_gear {
            Some(g) => reachable::grade_window(
                &model,
                drivetrain.ratio(g),
                target_cadence_rpm,
                force_cap,
                &wind_spec,
            )
            .map(|w| (g, w)),
            None => reachable::reachable_gear(
                &model,
                &drivetrain,
                target_cadence_rpm,
                force_cap,
                &wind_spec,
                pieces,
            ),
        };
        let mut reachable_choice = None;
        let (course, random_course_used) = match &options.course {
            Some(c) => {
                if start_gear == StartGear::Reachable && fixed_gear.is_none() {
                    reachable_choice = reach(Some(&reachable::course_pieces(c)));
                }
                (c.clone(), false)
            }
            None => {
                let mut bounds = [f64::NEG_INFINITY, f64::INFINITY];
                if start_gear == StartGear::Reachable {
                    reachable_choice = reach(None);
                    if let Some((_, w)) = reachable_choice {
                        bounds = [w.low, w.high];
                    }
                }
                (
                    random_course(&cfg.randomization.course, draw.course_seed, bounds)?,
                    true,
                )
            }
        };
        let nearest = || nearest_gear(&drivetrain, initial_speed_mps, target_cadence_rpm);
        let gear = match fixed_gear {
            Some(g) => g,
            None => match start_gear {
                StartGear::Auto | StartGear::NearestTarget => nearest(),
                StartGear::Reachable => reachable_choice.map_or_else(nearest, |(g, _)| g),
                StartGear::Random => (1 + (draw.gear_uniform * n as f64) as usize).min(n),
            },
        };
        let force_fraction = match options.force_fraction {
            Some(f) => f,
            None => target_power_fraction(
                target_power_w,
                model.rider_weight_n,
                model.crank_length_m,
                model.crank_rad_s(initial_speed_mps, drivetrain.ratio(gear)),
                cfg.rider_model.force_cap(),
            ),
        };
        let rider_state = RiderState::new(&cfg.rider_model, target_cadence_rpm)?;
        let course_length_m = course.length_m();
        let mut ride = Ride::new(model, drivetrain, course, wind, &cfg.sim, initial_speed_mps, gear)?;
        ride.set_force_fraction(force_fraction)?;
        let scenario = EpisodeScenario {
            course_seed: draw.course_seed,
            random_course: random_course_used,
            course_length_m,
            wind_seed: draw.wind_seed,
            wind: wind_spec,
            rider_mass_kg,
            target_cadence_rpm,
            target_power_w,
            preset,
            front_teeth,
            initial_speed_mps,
            initial_gear: gear,
            initial_force_fraction: force_fraction,
        };
        let mut episode = Episode {
            ride,
            rider: rider_state,
            scenario,
            stall_steps: 0,
            info: StepInfo::default(),
            stats: EpisodeStats::default(),
            shifts: ShiftHistory::default(),
            diverged: false,
            error_integral_rpm_s: 0.0,
            gear_targets: Vec::new(),
        };
        episode.info = read_info(&episode, RewardTerms::default(), 0, 0, 0.0, None);
        let (grade, wind_mps) = (episode.info.grade, episode.info.wind_mps);
        episode.info.target_feasible = target_feasible(cfg, &mut episode, grade, wind_mps);
        self.episode = Some(episode);
        Ok(())
    }

    /// Decodes an action slice (module docs' action table) without stepping.
    pub fn decode_action(&self, action: &[f64]) -> Result<Action, EnvError> {
        action::decode(&self.config, action)
    }

    /// Decodes `action` and advances one control period.
    #[inline]
    pub fn step(&mut self, action: &[f64]) -> Result<StepResult, EnvError> {
        let a = action::decode(&self.config, action)?;
        self.step_action(a)
    }

    /// Advances one control period with a decoded action. Errors (nothing
    /// changes): before the first reset or after the episode ended
    /// ([`EnvError::NeedsReset`]), a non-finite force change, a shift outside
    /// −2..=2, or a control the task does not give the agent.
    pub fn step_action(&mut self, action: Action) -> Result<StepResult, EnvError> {
        let pending = self.begin_step(action)?;
        if let Some(ep) = &mut self.episode {
            ep.ride.advance();
        }
        self.finish_step(pending)
    }

    /// The part of [`Env::step_action`] before the ride advances: checks the
    /// action and sets the controls. The batch advances the rides of several
    /// envs together between this and [`Env::finish_step`].
    pub(crate) fn begin_step(&mut self, action: Action) -> Result<PendingStep, EnvError> {
        let cfg = &self.config;
        let ep = match &mut self.episode {
            None => return Err(EnvError::NeedsReset("has not started")),
            Some(ep) if ep.info.end_reason.is_some() => return Err(EnvError::NeedsReset("has ended")),
            Some(ep) if ep.diverged => return Err(EnvError::NeedsReset("stopped on a non-finite state")),
            Some(ep) => ep,
        };
        action::check(cfg.task, &action)?;
        let ride = &mut ep.ride;
        let old_gear = ride.gear();
        let old_f = ride.force_fraction();
        let mut new_gear = if cfg.task.controls_gear() {
            ride.drivetrain().saturate_gear(old_gear as i64 + action.shift)
        } else {
            old_gear
        };
        let dt = cfg.sim.control_period_s;
        let shift_blocked =
            new_gear != old_gear && ep.shifts.blocks(ep.info.steps + 1, dt, cfg.min_shift_interval_s);
        if shift_blocked {
            new_gear = old_gear;
        }
        if new_gear != old_gear {
            ride.set_gear(new_gear)?;
        }
        let new_f = if cfg.task.controls_force() {
            (old_f + action.force_change).clamp(0.0, 1.0)
        } else {
            let model = ride.model();
            let ratio = ride.drivetrain().ratio(new_gear);
            let v = ride.state().speed_mps;
            let inputs = RiderInputs {
                cadence_rpm: model.cadence_rpm(v, ratio),
                cadence_rate_rpm_s: ride.state().cadence_rate_rpm_s(model, ratio),
                force_fraction: old_f,
                target_power_w: ep.scenario.target_power_w,
                rider_weight_n: model.rider_weight_n,
                crank_length_m: model.crank_length_m,
                crank_rad_s: model.crank_rad_s(v, ratio),
            };
            ep.rider.force_fraction(&inputs)
        };
        ride.set_force_fraction(new_f)?;
        Ok(PendingStep {
            old_gear,
            new_gear,
            old_f,
            new_f,
            shift_blocked,
        })
    }

    /// The ride to advance between [`Env::begin_step`] and [`Env::finish_step`].
    pub(crate) fn ride_mut(&mut self) -> Option<&mut Ride> {
        self.episode.as_mut().map(|ep| &mut ep.ride)
    }

    /// The part of [`Env::step_action`] after the ride advanced: episode end,
    /// info and reward.
    pub(crate) fn finish_step(&mut self, pending: PendingStep) -> Result<StepResult, EnvError> {
        let PendingStep {
            old_gear,
            new_gear,
            old_f,
            new_f,
            shift_blocked,
        } = pending;
        let cfg = &self.config;
        // Not `ok_or`: its error is built and dropped at every step.
        let Some(ep) = &mut self.episode else {
            return Err(EnvError::NeedsReset("has not started"));
        };
        let steps = ep.info.steps + 1;
        let shifted = new_gear as i64 - old_gear as i64;
        let df = new_f - old_f;
        let mut info = read_info(ep, RewardTerms::default(), steps, shifted, df, None);
        let (d, v, grade) = (info.distance_m, info.speed_mps, info.grade);
        let ep_cfg = &cfg.episode;
        if v < ep_cfg.stall_speed_mps && grade > 0.0 {
            ep.stall_steps += 1;
        } else {
            ep.stall_steps = 0;
        }
        let stalled = ep.stall_steps as f64 * cfg.sim.control_period_s > ep_cfg.stall_time_s;
        let course_end = ep.scenario.course_length_m.is_some_and(|l| d >= l);
        let end_reason = if course_end {
            Some(EndReason::CourseEnd)
        } else if stalled {
            Some(EndReason::Stalled)
        } else if ep_cfg.max_episode_steps.is_some_and(|m| steps >= m) {
            Some(EndReason::TimeLimit)
        } else {
            None
        };
        info.end_reason = end_reason;
        info.shift_blocked = shift_blocked;
        let ended_by_stall = end_reason == Some(EndReason::Stalled);
        let dt = cfg.sim.control_period_s;
        let shift = ep.shifts.context(steps, dt, shifted);
        let force_ceiling = if cfg.task.controls_force() {
            1.0
        } else {
            cfg.rider_model.force_cap()
        };
        let at_force_ceiling = info.force_fraction >= force_ceiling;
        let mut reward = cfg.reward.terms(
            cfg.reward.power_weight(cfg.task),
            &RewardInput {
                cadence_error_rpm: info.cadence_error_rpm,
                shifted_gears: shifted,
                shift,
                agent_force_change: if cfg.task.controls_force() { df } else { 0.0 },
                agent_at_force_ceiling: cfg.task.controls_force() && at_force_ceiling,
                rider_power_w: info.rider_power_w,
                target_power_w: ep.scenario.target_power_w,
                stalled: ended_by_stall,
            },
        );
        // A diverged integration must never become an observation, a reward
        // or a statistic: one sum tells whether any of them is NaN or ±inf
        // (the names are looked up only then).
        let watched = [
            ("speed_mps", info.speed_mps),
            ("distance_m", info.distance_m),
            ("cadence_rpm", info.cadence_rpm),
            ("cadence_rate_rpm_s", info.cadence_rate_rpm_s),
            ("rider_power_w", info.rider_power_w),
            ("wind_mps", info.wind_mps),
            ("grade", info.grade),
            ("reward", reward.total),
        ];
        if !watched.iter().map(|w| w.1).sum::<f64>().is_finite() {
            if let Some((quantity, value)) = watched.iter().copied().find(|w| !w.1.is_finite()) {
                ep.diverged = true;
                return Err(EnvError::NonFinite {
                    quantity,
                    value,
                    step: steps,
                    time_s: info.time_s,
                });
            }
        }
        info.target_feasible = target_feasible(cfg, ep, info.grade, info.wind_mps);
        let events = ep.stats.record(
            &cfg.stats,
            dt,
            &StepSample {
                reward: reward.total,
                cadence_error_rpm: info.cadence_error_rpm,
                shift: (shifted != 0).then_some(shift),
                force_change_abs: df.abs(),
                feasible: info.target_feasible,
                at_force_ceiling,
                rider_power_w: info.rider_power_w,
                time_s: info.time_s,
                distance_m: info.distance_m,
            },
        );
        info.cost = f64::from(u8::from(events.chatter) + u8::from(events.reversal));
        ep.shifts.record(steps, shifted);
        if cfg.observe_error_integral && info.cadence_error_rpm.abs() <= observation::ERROR_INTEGRAL_BAND_RPM
        {
            let max = observation::ERROR_INTEGRAL_MAX;
            ep.error_integral_rpm_s =
                (ep.error_integral_rpm_s + info.cadence_error_rpm * dt).clamp(-max, max);
        }
        if end_reason == Some(EndReason::CourseEnd) {
            let left = ep_cfg.max_episode_steps.map_or(0, |m| m.saturating_sub(steps));
            reward.finish = finish_credit(ep.stats.episode_return(), steps, left);
            reward.total += reward.finish;
            ep.stats.add_reward(reward.finish);
        }
        if end_reason.is_some() {
            let completed = (end_reason == Some(EndReason::CourseEnd)).then_some(info.time_s);
            ep.stats.end(ended_by_stall, completed);
        }
        info.reward = reward;
        ep.info = info;
        Ok(StepResult {
            reward: info.reward.total,
            terminated: end_reason.is_some_and(EndReason::is_terminal),
            truncated: end_reason == Some(EndReason::TimeLimit),
        })
    }

    /// Writes the current observation (module docs' table) into `out`, whose
    /// length must be [`Env::observation_dim`]. Errors before the first reset.
    #[inline]
    pub fn write_observation(&self, out: &mut [f32]) -> Result<(), EnvError> {
        let dim = self.observation_dim();
        if out.len() != dim {
            return Err(EnvError::BufferLength {
                what: "observation",
                expected: dim,
                got: out.len(),
            });
        }
        // Not `ok_or`: its error is built and dropped at every step.
        let Some(ep) = &self.episode else {
            return Err(EnvError::NeedsReset("has not started"));
        };
        let info = &ep.info;
        let norm = self.config.normalize;
        let gears = ep.ride.drivetrain().gear_count().max(1) as f32;
        let values = [
            info.cadence_rpm,
            info.cadence_rate_rpm_s,
            info.speed_mps,
            info.grade,
            ep.scenario.target_cadence_rpm,
            info.gear as f64,
            info.force_fraction,
            ep.scenario.target_power_w,
            info.cadence_error_rpm,
        ];
        for (i, (o, x)) in out.iter_mut().zip(values).enumerate() {
            let (hi, center, scale) = if i == observation::GEAR {
                (gears, (gears + 1.0) / 2.0, (gears - 1.0) / 2.0)
            } else {
                (
                    observation::BASE_HIGH[i],
                    observation::BASE_CENTER[i],
                    observation::BASE_SCALE[i],
                )
            };
            *o = encode(x, observation::BASE_LOW[i], hi, center, scale, norm);
        }
        let mut next = observation::BASE_DIM;
        if self.config.observe_shift_history {
            let dt = self.config.sim.control_period_s;
            let values = [
                ep.shifts.clock_s(info.steps, dt),
                f64::from(ep.shifts.direction()),
            ];
            for (k, x) in values.into_iter().enumerate() {
                out[next + k] = encode(
                    x,
                    observation::SHIFT_HISTORY_LOW[k],
                    observation::SHIFT_HISTORY_HIGH[k],
                    observation::SHIFT_HISTORY_CENTER[k],
                    observation::SHIFT_HISTORY_SCALE[k],
                    norm,
                );
            }
            next += observation::SHIFT_HISTORY_DIM;
        }
        let [lo, hi] = observation::GRADE_AHEAD_BOUNDS;
        let scale = observation::GRADE_AHEAD_SCALE;
        let ahead = self.config.lookahead_m.len();
        for (o, grade) in out[next..next + ahead]
            .iter_mut()
            .zip(ep.ride.grades_ahead(&self.config.lookahead_m))
        {
            *o = encode(grade, lo, hi, 0.0, scale, norm);
        }
        if self.config.observe_error_integral {
            let max = observation::ERROR_INTEGRAL_MAX as f32;
            out[next + ahead] = encode(
                ep.error_integral_rpm_s,
                -max,
                max,
                0.0,
                observation::ERROR_INTEGRAL_SCALE,
                norm,
            );
        }
        let mut at = next + ahead + usize::from(self.config.observe_error_integral);
        if self.config.observe_fine_error {
            let fine = (ep.info.cadence_error_rpm / observation::FINE_ERROR_SCALE_RPM).tanh();
            out[at] = encode(fine, -1.0, 1.0, 0.0, 1.0, norm);
            at += 1;
        }
        if self.config.observe_power_error {
            let target = ep.scenario.target_power_w;
            let [lo, hi] = observation::POWER_ERROR_BOUNDS;
            out[at] = encode((ep.info.rider_power_w - target) / target, lo, hi, 0.0, 1.0, norm);
        }
        Ok(())
    }

    /// Entries of one action mask: for each Discrete or MultiDiscrete
    /// component of the action its choices, in slice order (Ride's
    /// `multi_discrete`: `force_levels + 5`), the layout sb3-contrib's
    /// `MaskablePPO` reads. Errors for a task without shifts, and for an
    /// action mode whose shift is not discrete (`box`).
    pub fn action_mask_len(&self) -> Result<usize, EnvError> {
        action_mask_len(&self.config)
    }

    /// Writes the mask of the next step's actions into `out` (length
    /// [`Env::action_mask_len`]): 1 = allowed. Every force level is
    /// allowed; inside the minimum dwell only "no shift" (index 2) is, else
    /// every shift (one past the cassette's end saturates, as always).
    pub fn write_action_mask(&self, out: &mut [i8]) -> Result<(), EnvError> {
        let len = self.action_mask_len()?;
        if out.len() != len {
            return Err(EnvError::BufferLength {
                what: "action mask",
                expected: len,
                got: out.len(),
            });
        }
        // Not `ok_or`: its error is built and dropped at every step.
        let Some(ep) = &self.episode else {
            return Err(EnvError::NeedsReset("has not started"));
        };
        let cfg = &self.config;
        let blocked = ep.shifts.blocks(
            ep.info.steps + 1,
            cfg.sim.control_period_s,
            cfg.min_shift_interval_s,
        );
        out.fill(1);
        if blocked {
            let shifts = &mut out[len - action::SHIFT_CHOICES as usize..];
            shifts.fill(0);
            shifts[action::MAX_SHIFT as usize] = 1;
        }
        Ok(())
    }

    /// The current observation as a new vector.
    pub fn observation(&self) -> Result<Vec<f32>, EnvError> {
        let mut out = vec![0.0; self.observation_dim()];
        self.write_observation(&mut out)?;
        Ok(out)
    }

    /// The info of the last step (or of the reset), if an episode exists.
    pub fn info(&self) -> Option<&StepInfo> {
        self.episode.as_ref().map(|e| &e.info)
    }

    /// The fixed values of the current episode.
    pub fn scenario(&self) -> Option<&EpisodeScenario> {
        self.episode.as_ref().map(|e| &e.scenario)
    }

    /// The statistics of the current episode so far (or of the episode that
    /// just ended, until the next reset).
    pub fn episode_stats(&self) -> Option<&EpisodeStats> {
        self.episode.as_ref().map(|e| &e.stats)
    }

    /// Reset options that fix every part of the current episode: its course
    /// (a random one as its profile points), wind, rider, targets, bike,
    /// chainring, start speed, gear and force. Resetting an env of the same
    /// configuration with these options and the seed of the episode's reset
    /// replays it bit-identically (the env stream's draws do not depend on
    /// the options, and the wind runs on the same wind seed).
    pub fn replay_options(&self) -> Option<ResetOptions> {
        let ep = self.episode.as_ref()?;
        let sc = &ep.scenario;
        Some(ResetOptions {
            course: Some(ep.ride.course().to_spec()),
            wind: Some(sc.wind.clone()),
            rider_mass_kg: Some(sc.rider_mass_kg),
            target_cadence_rpm: Some(sc.target_cadence_rpm),
            target_power_w: Some(sc.target_power_w),
            preset: Some(sc.preset),
            initial_speed_mps: Some(sc.initial_speed_mps),
            gear: Some(sc.initial_gear),
            force_fraction: Some(sc.initial_force_fraction),
            front_teeth: Some(sc.front_teeth),
        })
    }

    /// The current ride (model, course, state), e.g. for rendering.
    pub fn ride(&self) -> Option<&Ride> {
        self.episode.as_ref().map(|e| &e.ride)
    }

    /// Whether `step` needs a `reset` first (never reset, or the episode ended).
    pub fn needs_reset(&self) -> bool {
        self.episode
            .as_ref()
            .is_none_or(|e| e.info.end_reason.is_some() || e.diverged)
    }

    /// The whole env (configuration, stream, episode) as JSON, for pickling.
    pub fn to_json(&self) -> Result<String, EnvError> {
        serde_json::to_string(self).map_err(|e| EnvError::Parse {
            what: "env state",
            message: e.to_string(),
        })
    }

    /// An env from [`Env::to_json`]'s output; continues bit-identically.
    pub fn from_json(text: &str) -> Result<Self, EnvError> {
        crate::json::from_str(text).map_err(|e| EnvError::Parse {
            what: "env state",
            message: e,
        })
    }
}

/// See [`Env::action_mask_len`].
pub(crate) fn action_mask_len(config: &EnvConfig) -> Result<usize, EnvError> {
    if !config.task.controls_gear() {
        return Err(EnvError::Invalid {
            field: "action_masks".into(),
            message: format!(
                "the {} task has no shift to mask; allowed: the shift and ride tasks",
                config.task.name()
            ),
        });
    }
    if config.action_mode == ActionMode::Box {
        return Err(EnvError::Invalid {
            field: "action_masks".into(),
            message: "action_mode = box has no discrete shift to mask; allowed: native or multi_discrete"
                .into(),
        });
    }
    Ok(ActionLayout::new(config)
        .components
        .iter()
        .map(|c| match c {
            ActionComponent::Discrete { n, .. } => *n as usize,
            ActionComponent::Continuous { .. } => 0,
        })
        .sum())
}

/// Whether the target cadence can be held on `grade` in wind `wind_mps`
/// (m/s along the road) in a gear the agent may use ([`reachable::target_holdable`]): any gear in
/// the tasks where it shifts, the current one in Cadence; up to full force
/// where it sets the force, the rider model's cap in Shift. The gears'
/// targets are the episode's, computed at the first call (in Cadence the
/// current gear's, each time).
fn target_feasible(cfg: &EnvConfig, ep: &mut Episode, grade: f64, wind_mps: f64) -> bool {
    let ride = &ep.ride;
    let drivetrain = ride.drivetrain();
    let cap = if cfg.task.controls_force() {
        1.0
    } else {
        cfg.rider_model.force_cap()
    };
    let target = ep.scenario.target_cadence_rpm;
    if !cfg.task.controls_gear() {
        let one = reachable::gear_target(ride.model(), drivetrain, ride.gear(), target, cap);
        return reachable::holdable_in(ride.model(), std::slice::from_ref(&one), grade, wind_mps);
    }
    if ep.gear_targets.is_empty() {
        let gears = 1..=drivetrain.gear_count();
        ep.gear_targets = reachable::gear_targets(ride.model(), drivetrain, gears, target, cap);
    }
    reachable::holdable_in(ep.ride.model(), &ep.gear_targets, grade, wind_mps)
}

/// The info of `ep`'s current state, with the given step bookkeeping.
fn read_info(
    ep: &Episode,
    reward: RewardTerms,
    steps: u64,
    shifted_gears: i64,
    force_change: f64,
    end_reason: Option<EndReason>,
) -> StepInfo {
    let s = ep.ride.sample();
    let model = ep.ride.model();
    let ratio = ep.ride.drivetrain().ratio(s.gear);
    let omega = model.crank_rad_s(s.speed_mps, ratio);
    StepInfo {
        reward,
        cadence_rpm: s.cadence_rpm,
        cadence_rate_rpm_s: s.cadence_rate_rpm_s,
        cadence_error_rpm: ep.scenario.target_cadence_rpm - s.cadence_rpm,
        speed_mps: s.speed_mps,
        grade: s.grade,
        rider_power_w: 0.5 * s.force_fraction * model.rider_weight_n * model.crank_length_m * omega,
        wind_mps: s.wind_mps,
        distance_m: s.distance_m,
        time_s: s.t_s,
        steps,
        gear: s.gear,
        shifted_gears,
        force_fraction: s.force_fraction,
        force_change,
        shift_blocked: false,
        target_feasible: false,
        cost: 0.0,
        end_reason,
    }
}

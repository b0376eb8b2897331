//! The environment's configuration: task, action mode, observation options,
//! reward, episode end, rider model, drivetrain, step sizes and randomization.
//!
//! Every struct is serde with `deny_unknown_fields` and defaults for every
//! field, so the Python side can pass a partial JSON object.

use crate::check::{Num, RangeError};
use serde::{Deserialize, Serialize};

use super::episode_stats::StatsConfig;
use super::error::{check_range, EnvError};
use super::randomize::RandomizationConfig;
use super::reward::{CadenceQuality, CostMode, RewardConfig};
use super::rider_model::RiderModel;
use crate::drivetrain::DrivetrainSpec;
use crate::sim::SimConfig;

/// Which controls the agent has.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Task {
    /// `velogym/Cadence-v1`: fixed gear; the action changes the force
    /// fraction (thesis 3.2).
    Cadence,
    /// `velogym/Shift-v1`: the [`RiderModel`] supplies the force; the action
    /// shifts −2..=+2 gears (thesis 3.3).
    Shift,
    /// `velogym/Ride-v1`: force change and shift together (thesis 5.3).
    #[default]
    Ride,
}

impl Task {
    /// The snake-case name.
    pub fn name(self) -> &'static str {
        match self {
            Task::Cadence => "cadence",
            Task::Shift => "shift",
            Task::Ride => "ride",
        }
    }

    /// Whether the agent controls the force.
    pub fn controls_force(self) -> bool {
        matches!(self, Task::Cadence | Task::Ride)
    }

    /// Whether the agent controls the gear.
    pub fn controls_gear(self) -> bool {
        matches!(self, Task::Shift | Task::Ride)
    }
}

/// How the flat `f64` action slice is read (see the module docs' action table).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionMode {
    /// Cadence: `[Δf]`, Box [−1, 1]; Shift: `[shift index]`, Discrete(5);
    /// Ride: `[Δf, shift index]` (Python's flattened Dict of a Box and a
    /// Discrete(5)).
    #[default]
    Native,
    /// Every component a Box [−1, 1]: Δf as in `Native`, shift
    /// `round(2 s)` (halves away from zero).
    Box,
    /// Every component discrete: force level `0..force_levels` → Δf =
    /// `linspace(−max_force_change, +max_force_change, force_levels)[level]`,
    /// shift index `0..=4` → shift `index − 2`.
    MultiDiscrete,
}

impl ActionMode {
    /// The snake-case name.
    pub fn name(self) -> &'static str {
        match self {
            ActionMode::Native => "native",
            ActionMode::Box => "box",
            ActionMode::MultiDiscrete => "multi_discrete",
        }
    }
}

/// When an episode ends (see the module docs' "Episode end").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeConfig {
    /// Speed below which the rider counts as stalling, m/s, in [0, 10].
    /// Default 0.5.
    pub stall_speed_mps: f64,
    /// The episode terminates (reason `stalled`) once the rider has been
    /// below `stall_speed_mps` on an uphill grade (> 0) for longer than
    /// this, s, in [0, 3600]. Default 5.
    pub stall_time_s: f64,
    /// Control steps after which the episode is truncated (reason
    /// `time_limit`), in 1..=10⁹; `None` = never. Python passes the
    /// registration's `max_episode_steps`. Default 6000 (600 s at the
    /// default 0.1 s control period), the horizon of the registered tasks
    /// and of the reward's course-end credit.
    pub max_episode_steps: Option<u64>,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        EpisodeConfig {
            stall_speed_mps: 0.5,
            stall_time_s: 5.0,
            max_episode_steps: Some(DEFAULT_MAX_EPISODE_STEPS),
        }
    }
}

/// Default horizon of an episode, control steps (600 s at 0.1 s).
pub const DEFAULT_MAX_EPISODE_STEPS: u64 = 6000;

/// Default largest force-fraction change per control step of the v1 tasks:
/// 1/s at the default 0.1 s period, so that a random initial policy rides
/// instead of slamming the force between 0 and 1 (the thesis's fuzzy
/// controller, whose output range is 1, is evaluated with
/// `max_force_change = 1`).
pub const DEFAULT_MAX_FORCE_CHANGE: f64 = 0.1;

/// Largest number of look-ahead distances.
pub const MAX_LOOKAHEAD: usize = 64;
/// Largest look-ahead distance, m.
pub const MAX_LOOKAHEAD_M: f64 = 10_000.0;

/// The task versions: 1 (`-v1`), 2 (`-v2`) and 3 (`-v3`).
pub const TASK_VERSIONS: [u32; 3] = [1, 2, 3];

/// [`TASK_VERSIONS`] as an error message's allowed range.
const TASK_VERSIONS_TEXT: &str = "1, 2 or 3";

/// The grade look-ahead of the v2 tasks, m. At a typical 8 m/s these are
/// 1.25, 4, 7.5 and 15 s ahead (0.5–6 s at 20 m/s on a descent): the
/// nearest tells a shifter that a climb starts within its persistence time,
/// the farthest spans the shortest roller piece of the random courses
/// (50–200 m), so at least one point always lies past the next grade
/// change.
pub const V2_LOOKAHEAD_M: [f64; 4] = [10.0, 30.0, 60.0, 120.0];
/// v2's cost per gear shifted, step-rewards ([`crate::env::reward`]).
pub const V2_SHIFT_COST: f64 = 5.0;
/// v2's extra share of the shift cost right after another shift.
pub const V2_SHIFT_RECENCY_COST: f64 = 2.0;
/// v2's cost of a reversal, step-rewards.
pub const V2_REVERSAL_COST: f64 = 10.0;
/// v2's cost per unit of force fraction changed, step-rewards.
pub const V2_FORCE_COST: f64 = 1.0;
/// v2's physics step, s, with the fitted integrator (`docs/integration.md`:
/// v1's accuracy at half its work).
pub const V2_PHYSICS_STEP_S: f64 = 0.02;

/// v3's cadence quality ([`crate::env::reward`]): `exp(−e / 10 rpm)`.
pub const V3_CADENCE_QUALITY: CadenceQuality = CadenceQuality::Exponential;
/// v3's cadence scale, rpm: the error that keeps `1/e` of the quality.
pub const V3_CADENCE_SCALE_RPM: f64 = 10.0;

/// Largest minimum dwell between shifts, s.
pub const MAX_SHIFT_INTERVAL_S: f64 = 60.0;

/// The whole environment configuration. Every field has a default; unknown
/// keys are rejected. [`EnvConfig::validate`] checks everything and is run
/// by [`crate::env::Env::new`].
///
/// `version` picks the defaults of the fields a JSON configuration leaves
/// out ([`EnvConfig::from_json`]): version 1 those of the `-v1` tasks,
/// version 2 those of the `-v2` tasks (table in [`crate::env`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvConfig {
    /// The task version, 1 or 2. Default 1.
    pub version: u32,
    /// The task. Default `ride`.
    pub task: Task,
    /// How actions are read. Default `native`.
    pub action_mode: ActionMode,
    /// Largest force-fraction change per control step, in (0, 1]; scales the
    /// Box component (action 1 → `+max_force_change`) and spans the
    /// MultiDiscrete levels. Default [`DEFAULT_MAX_FORCE_CHANGE`] (0.1); the
    /// thesis's fuzzy controller's output range is 1 (Table 3-6).
    pub max_force_change: f64,
    /// Number of MultiDiscrete force levels, in 2..=1001. Default 21 (steps
    /// of 0.01 at the default `max_force_change`, 10 = no change).
    pub force_levels: u32,
    /// Distances ahead of the rider, m, at which the grade is observed
    /// (`grade_ahead_1..K`), each in [0, 10000], at most 64. Default empty.
    pub lookahead_m: Vec<f64>,
    /// Observe the time since the last shift and its direction
    /// (`time_since_shift_s`, `last_shift_direction`). Default false; v2
    /// true.
    pub observe_shift_history: bool,
    /// Observe the integral of the cadence error over the episode
    /// (`cadence_error_integral_rpm_s`, the memory a PID's integral term
    /// keeps: the steps within ±[`super::observation::ERROR_INTEGRAL_BAND_RPM`]
    /// of the target, clipped at ±[`super::observation::ERROR_INTEGRAL_MAX`]
    /// rpm·s), after the grade look-ahead. Default false in every version.
    pub observe_error_integral: bool,
    /// Observe the cadence error through `tanh(e / 2 rpm)`
    /// (`cadence_error_fine`, [`super::observation::FINE_ERROR_SCALE_RPM`]),
    /// last: the first rpm of error as a network with inputs scaled by their
    /// spread can tell it apart. Default false in every version.
    pub observe_fine_error: bool,
    /// Observe the rider's power against the target, as a power meter shows
    /// it: `(P_rider − P_target) / P_target` (`power_error`,
    /// [`super::observation::POWER_ERROR_BOUNDS`]), last. The reward's power
    /// term is a function of it; without it the power is hidden behind the
    /// rider's weight, which no other entry shows. Default false in every
    /// version.
    pub observe_power_error: bool,
    /// Map each observation affinely from its bounds to [−1, 1] (the Python
    /// side then declares the Box as [−1, 1]). Default false (raw units).
    pub normalize: bool,
    /// Minimum dwell between shifts, s, in [0, 60]: a shift requested less
    /// than this after the last one becomes no shift (reported as
    /// `shift_blocked`), and the action masks forbid it. Default 0 (none);
    /// only for tasks where the agent shifts.
    pub min_shift_interval_s: f64,
    /// Reward weights and scales.
    pub reward: RewardConfig,
    /// Episode end.
    pub episode: EpisodeConfig,
    /// Thresholds of the episode statistics and failure kinds.
    pub stats: StatsConfig,
    /// Who supplies the force in the Shift task (ignored by Cadence and
    /// Ride, except that its force cap sets the starting force).
    pub rider_model: RiderModel,
    /// Crank, wheel, efficiency, chainrings and cassette; its `front_teeth`
    /// and `gear` are replaced per episode (randomization or reset options).
    pub drivetrain: DrivetrainSpec,
    /// Control period, physics step and cadence-rate filter.
    pub sim: SimConfig,
    /// Random episode draws.
    pub randomization: RandomizationConfig,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            version: 1,
            task: Task::default(),
            action_mode: ActionMode::default(),
            max_force_change: DEFAULT_MAX_FORCE_CHANGE,
            force_levels: 21,
            lookahead_m: Vec::new(),
            observe_shift_history: false,
            observe_error_integral: false,
            observe_fine_error: false,
            observe_power_error: false,
            normalize: false,
            min_shift_interval_s: 0.0,
            reward: RewardConfig::default(),
            episode: EpisodeConfig::default(),
            stats: StatsConfig::default(),
            rider_model: RiderModel::default(),
            drivetrain: DrivetrainSpec::default(),
            sim: SimConfig::default(),
            randomization: RandomizationConfig::default(),
        }
    }
}

impl EnvConfig {
    /// The default configuration of `task`.
    pub fn for_task(task: Task) -> Self {
        EnvConfig {
            task,
            ..EnvConfig::default()
        }
    }

    /// The default configuration of `task` in task version `version`.
    pub fn for_version(task: Task, version: u32) -> Self {
        let mut config = EnvConfig {
            version,
            ..EnvConfig::for_task(task)
        };
        config.apply_version_defaults(&serde_json::Value::Null);
        config
    }

    /// Parses a (partial) JSON configuration; unknown keys are errors. The
    /// fields it leaves out take the defaults of its `version` (1 if none).
    pub fn from_json(text: &str) -> Result<Self, EnvError> {
        let parse = |message| EnvError::Parse {
            what: "env config",
            message,
        };
        let mut config: EnvConfig = crate::json::from_str(text).map_err(parse)?;
        if !TASK_VERSIONS.contains(&config.version) {
            return Err(EnvError::from(RangeError::new(
                "version",
                f64::from(config.version),
                TASK_VERSIONS_TEXT,
            )));
        }
        if config.version >= 2 {
            let given: serde_json::Value = serde_json::from_str(text).map_err(|e| parse(e.to_string()))?;
            config.apply_version_defaults(&given);
        }
        Ok(config)
    }

    /// Sets each field whose default differs in `self.version` and that
    /// `given` (the parsed JSON, `Null` for none) does not set to that
    /// version's default: v2's changes, then v3's on top of them.
    fn apply_version_defaults(&mut self, given: &serde_json::Value) {
        let absent = |path: &[&str]| {
            let mut v = given;
            for key in path {
                match v.get(key) {
                    Some(inner) => v = inner,
                    None => return true,
                }
            }
            false
        };
        if self.version < 2 {
            return;
        }
        if absent(&["lookahead_m"]) {
            self.lookahead_m = V2_LOOKAHEAD_M.to_vec();
        }
        if absent(&["observe_shift_history"]) {
            self.observe_shift_history = true;
        }
        let r = &mut self.reward;
        if absent(&["reward", "costs"]) {
            r.costs = CostMode::Absolute;
        }
        if absent(&["reward", "shift_cost"]) {
            r.shift_cost = V2_SHIFT_COST;
        }
        if absent(&["reward", "shift_recency_cost"]) {
            r.shift_recency_cost = V2_SHIFT_RECENCY_COST;
        }
        if absent(&["reward", "reversal_cost"]) {
            r.reversal_cost = V2_REVERSAL_COST;
        }
        if absent(&["reward", "force_cost"]) {
            r.force_cost = V2_FORCE_COST;
        }
        if absent(&["sim", "physics_step_s"]) {
            self.sim.physics_step_s = V2_PHYSICS_STEP_S;
        }
        if absent(&["sim", "integrator"]) {
            self.sim.integrator = crate::dynamics::Integrator::FittedRk4;
        }
        if self.version < 3 {
            return;
        }
        let r = &mut self.reward;
        if absent(&["reward", "cadence_quality"]) {
            r.cadence_quality = V3_CADENCE_QUALITY;
        }
        if absent(&["reward", "cadence_scale_rpm"]) {
            r.cadence_scale_rpm = V3_CADENCE_SCALE_RPM;
        }
        if absent(&["reward", "gate_power_by_cadence"]) {
            r.gate_power_by_cadence = true;
        }
    }

    /// Checks every field; errors name the field, the value and the range.
    pub fn validate(&self) -> Result<(), EnvError> {
        if !TASK_VERSIONS.contains(&self.version) {
            return Err(EnvError::from(RangeError::new(
                "version",
                f64::from(self.version),
                TASK_VERSIONS_TEXT,
            )));
        }
        check_range(
            "min_shift_interval_s",
            self.min_shift_interval_s,
            0.0,
            MAX_SHIFT_INTERVAL_S,
            "[0, 60] s",
        )?;
        if self.min_shift_interval_s > 0.0 && !self.task.controls_gear() {
            return Err(EnvError::Invalid {
                field: "min_shift_interval_s".into(),
                message: format!(
                    "= {} s, but the agent does not shift in the {} task; allowed: 0",
                    Num(self.min_shift_interval_s),
                    self.task.name()
                ),
            });
        }
        check_range(
            "max_force_change",
            self.max_force_change,
            f64::MIN_POSITIVE,
            1.0,
            "(0, 1]",
        )?;
        if !(2..=1001).contains(&self.force_levels) {
            return Err(EnvError::from(RangeError::new(
                "force_levels",
                f64::from(self.force_levels),
                "2..=1001",
            )));
        }
        if self.lookahead_m.len() > MAX_LOOKAHEAD {
            return Err(EnvError::Invalid {
                field: "lookahead_m".into(),
                message: format!(
                    "{} distances; allowed: at most {MAX_LOOKAHEAD}",
                    self.lookahead_m.len()
                ),
            });
        }
        for (i, &d) in self.lookahead_m.iter().enumerate() {
            check_range(
                &format!("lookahead_m[{i}]"),
                d,
                0.0,
                MAX_LOOKAHEAD_M,
                "[0, 10000] m",
            )?;
        }
        self.reward.validate()?;
        let e = &self.episode;
        check_range(
            "episode.stall_speed_mps",
            e.stall_speed_mps,
            0.0,
            10.0,
            "[0, 10] m/s",
        )?;
        check_range("episode.stall_time_s", e.stall_time_s, 0.0, 3600.0, "[0, 3600] s")?;
        if let Some(n) = e.max_episode_steps {
            if !(1..=1_000_000_000).contains(&n) {
                return Err(EnvError::from(RangeError::new(
                    "episode.max_episode_steps",
                    n as f64,
                    "1..=1e9, or null for no limit",
                )));
            }
        }
        self.stats.validate()?;
        self.rider_model.validate()?;
        let (drivetrain, _) = self.drivetrain.build()?;
        if drivetrain.gear_count() > super::observation::MAX_GEARS {
            return Err(EnvError::Invalid {
                field: "drivetrain.cassette".into(),
                message: format!(
                    "{} cogs; allowed: at most {}",
                    drivetrain.gear_count(),
                    super::observation::MAX_GEARS
                ),
            });
        }
        self.sim.substeps()?;
        self.randomization.validate(&self.drivetrain.chainrings)?;
        Ok(())
    }

    /// Values in one action (1 for Cadence and Shift, 2 for Ride).
    pub fn action_dim(&self) -> usize {
        match self.task {
            Task::Ride => 2,
            Task::Cadence | Task::Shift => 1,
        }
    }

    /// Values in one observation: 9, + 2 with `observe_shift_history`, +
    /// `lookahead_m.len()`, + 1 each with `observe_error_integral`,
    /// `observe_fine_error` and `observe_power_error`.
    pub fn observation_dim(&self) -> usize {
        super::observation::BASE_DIM
            + self.shift_history_dim()
            + self.lookahead_m.len()
            + usize::from(self.observe_error_integral)
            + usize::from(self.observe_fine_error)
            + usize::from(self.observe_power_error)
    }

    /// Observation entries of the shift history: 2 or 0.
    pub fn shift_history_dim(&self) -> usize {
        if self.observe_shift_history {
            super::observation::SHIFT_HISTORY_DIM
        } else {
            0
        }
    }
}

//! The integration error of a physics-step choice ([`SimConfig`]), measured
//! open loop against a fine reference (see `docs/integration.md`, whose
//! table `examples/integration_table.rs` writes and
//! `tests/integration_accuracy.rs` checks).
//!
//! Open loop: every case is driven by recorded controls (force fraction and
//! gear per control period), so no decision can branch on the integration
//! error. The physics test scenarios run as scenarios whose fuzzy commands
//! are replaced by the schedule they produced at v1's step; random Ride-v1
//! and Ride-v2 episodes (Box actions, the env's own randomization) replay
//! the same seeded actions, which set the controls independently of the
//! state (a v2 episode's minimum dwell, off by default, would block shifts
//! by the clock alone, not by the state).
//!
//! The error of a quantity is the largest difference over the trace (one
//! sample per control period) relative to the largest magnitude of the
//! reference there, so a quantity passing through 0 does not divide by 0.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::command::{ForceCommand, Interpolation, ShiftCommand};
use crate::course::CourseSpec;
use crate::dynamics::Integrator;
use crate::env::{ActionMode, Env, EnvConfig, ResetOptions, Task};
use crate::scenario::{Format, Scenario};
use crate::sim::SimConfig;
use crate::wind::WindSpec;

/// The reference step, s: classical RK4 at 10⁻⁴ s, whose own error on
/// every case is at least 100 times below v1's.
pub const REFERENCE_STEP_S: f64 = 1e-4;

/// The v1 physics step (the thesis reproduction and the v1 tasks).
pub fn v1_sim() -> SimConfig {
    SimConfig::default()
}

/// The candidate for the v2 tasks: [`Integrator::FittedRk4`] at 0.02 s,
/// half of v1's RK4 stages per control period.
pub fn fitted_sim() -> SimConfig {
    SimConfig {
        physics_step_s: 0.02,
        integrator: Integrator::FittedRk4,
        ..SimConfig::default()
    }
}

/// The reference: classical RK4 at [`REFERENCE_STEP_S`].
pub fn reference_sim() -> SimConfig {
    SimConfig {
        physics_step_s: REFERENCE_STEP_S,
        ..SimConfig::default()
    }
}

/// Speed and cadence samples, one per control period.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Samples {
    /// Speed, m/s.
    pub speed_mps: Vec<f64>,
    /// Cadence, rpm.
    pub cadence_rpm: Vec<f64>,
    /// Grade under the bike, rise over run: on a profile course it changes
    /// only where the ride crosses a profile point.
    pub grade: Vec<f64>,
}

/// Relative errors of a run against the reference.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Errors {
    /// Speed error, relative to the reference's largest speed.
    pub speed: f64,
    /// Cadence error, relative to the reference's largest cadence.
    pub cadence: f64,
}

impl Errors {
    /// The larger of the two.
    pub fn worst(&self) -> f64 {
        self.speed.max(self.cadence)
    }

    /// The errors of `run` against `reference` over their common length.
    pub fn of(run: &Samples, reference: &Samples) -> Self {
        let relative = |a: &[f64], b: &[f64]| {
            let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let worst = a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            if scale > 0.0 {
                worst / scale
            } else {
                worst
            }
        };
        Errors {
            speed: relative(&run.speed_mps, &reference.speed_mps),
            cadence: relative(&run.cadence_rpm, &reference.cadence_rpm),
        }
    }
}

/// One open-loop case.
#[derive(Clone, Debug)]
pub enum Case {
    /// A scenario with scheduled (recorded) controls.
    Scenario(Box<Scenario>),
    /// A random Ride episode of a task version (its configuration with the
    /// physics step replaced): reset seed, number of steps, action seed.
    Episode {
        /// The task version, 1 or 2 ([`EnvConfig::for_version`]).
        version: u32,
        /// The reset seed.
        seed: u64,
        /// Control steps.
        steps: usize,
        /// Seed of the uniform Box actions.
        action_seed: u64,
    },
}

impl Case {
    /// The samples of the case run with `sim`.
    pub fn run(&self, sim: SimConfig) -> Samples {
        match self {
            Case::Scenario(s) => {
                let trace = Scenario { sim, ..(**s).clone() }
                    .run(None)
                    .expect("a valid scenario");
                Samples {
                    speed_mps: trace.samples.iter().map(|x| x.speed_mps).collect(),
                    cadence_rpm: trace.samples.iter().map(|x| x.cadence_rpm).collect(),
                    grade: trace.samples.iter().map(|x| x.grade).collect(),
                }
            }
            Case::Episode {
                version,
                seed,
                steps,
                action_seed,
            } => {
                let mut env = Env::new(EnvConfig {
                    action_mode: ActionMode::Box,
                    sim,
                    ..EnvConfig::for_version(Task::Ride, *version)
                })
                .expect("a valid config");
                env.reset(Some(*seed), &ResetOptions::default()).expect("resets");
                let mut rng = ChaCha8Rng::seed_from_u64(*action_seed);
                let mut samples = Samples::default();
                for _ in 0..*steps {
                    let action = [rng.random_range(-1.0..=1.0), rng.random_range(-1.0..=1.0)];
                    let r = env.step(&action).expect("steps");
                    let info = env.info().expect("an info");
                    samples.speed_mps.push(info.speed_mps);
                    samples.cadence_rpm.push(info.cadence_rpm);
                    samples.grade.push(info.grade);
                    if r.terminated || r.truncated {
                        break;
                    }
                }
                samples
            }
        }
    }
}

/// `scenario` with its commands replaced by the schedule of force fractions
/// and gears it produces at v1's step (entries midway between control
/// instants, so that each lookup is unambiguous).
pub fn recorded(scenario: &Scenario) -> Scenario {
    let trace = Scenario {
        sim: v1_sim(),
        ..scenario.clone()
    }
    .run(None)
    .expect("a valid scenario");
    let period = scenario.sim.control_period_s;
    let at = |k: usize| if k == 0 { 0.0 } else { (k as f64 - 0.5) * period };
    Scenario {
        force: ForceCommand::Schedule {
            table: trace
                .samples
                .iter()
                .enumerate()
                .map(|(k, s)| (at(k), s.force_fraction))
                .collect(),
            interpolation: Interpolation::Step,
        },
        shift: ShiftCommand::Schedule {
            table: trace
                .samples
                .iter()
                .enumerate()
                .map(|(k, s)| (at(k), s.gear as i64))
                .collect(),
        },
        ..scenario.clone()
    }
}

/// The thesis's uncontrolled run (sports bike, force = rider weight, from
/// rest) in `front`/`rear` for 60 s, as in `tests/sim.rs`.
fn thesis_uncontrolled(front: u32, rear: u32) -> Scenario {
    let mut s: Scenario = Scenario::parse(
        include_str!("../../examples/thesis_uncontrolled.json"),
        Format::Json,
    )
    .expect("the example parses");
    s.drivetrain.front_teeth = front;
    s.drivetrain.gear = s
        .drivetrain
        .build()
        .expect("valid")
        .0
        .gear_of_cog(rear)
        .expect("a cog");
    s.duration_s = 60.0;
    s
}

/// The physics test scenarios, open loop: the thesis's uncontrolled runs
/// in its two ratios (60 s), the hilly windy ride of the energy test (200 s)
/// and `examples/hilly_ride.toml` (fuzzy force and shift, 300 s) replayed
/// from its recorded controls.
pub fn physics_cases() -> Vec<(String, Case)> {
    let energy = Scenario {
        course: CourseSpec::Profile {
            points: vec![
                [0.0, 0.0],
                [300.0, 12.0],
                [600.0, 4.0],
                [900.0, 20.0],
                [1500.0, 0.0],
                [4000.0, 60.0],
            ],
        },
        wind: WindSpec {
            mean_mps: 2.0,
            gust_sigma_mps: 1.5,
            ..WindSpec::default()
        },
        force: ForceCommand::Constant { fraction: 0.6 },
        initial_speed_mps: 5.0,
        duration_s: 200.0,
        seed: 7,
        drivetrain: crate::drivetrain::DrivetrainSpec {
            gear: 4,
            ..Default::default()
        },
        ..Scenario::default()
    };
    let hilly: Scenario = Scenario::parse(include_str!("../../examples/hilly_ride.toml"), Format::Toml)
        .expect("the example parses");
    [
        ("thesis uncontrolled 42/13, 60 s", thesis_uncontrolled(42, 13)),
        ("thesis uncontrolled 22/32, 60 s", thesis_uncontrolled(22, 32)),
        ("hilly windy ride, f = 0.6, 200 s", energy),
        (
            "examples/hilly_ride.toml, fuzzy both recorded, 300 s",
            recorded(&hilly),
        ),
    ]
    .into_iter()
    .map(|(name, s)| (name.to_string(), Case::Scenario(Box::new(s))))
    .collect()
}

/// Random Ride episodes of task `version` (its default randomization,
/// uniform random Box actions), one per reset seed of `seeds`, of up to
/// 1200 control steps (120 s).
pub fn episode_cases(version: u32, seeds: std::ops::Range<u64>) -> Vec<(String, Case)> {
    seeds
        .map(|seed| {
            (
                format!("random Ride-v{version} episode, seed {seed}"),
                Case::Episode {
                    version,
                    seed,
                    steps: 1200,
                    action_seed: 1000 + seed,
                },
            )
        })
        .collect()
}

/// The groups of cases of `docs/integration.md`, each with its name: the
/// physics test scenarios, 8 random Ride-v1 episodes (seeds 0..8) and 8
/// other random Ride-v2 episodes (seeds 100..108: the two versions draw the
/// same ride from the same seed).
pub fn groups() -> Vec<(&'static str, Vec<(String, Case)>)> {
    vec![
        ("the physics scenarios", physics_cases()),
        ("8 random v1 episodes", episode_cases(1, 0..8)),
        ("8 random v2 episodes", episode_cases(2, 100..108)),
    ]
}

/// One row of the table: a case's errors at v1's step and with the candidate.
#[derive(Clone, Debug)]
pub struct Row {
    /// The case.
    pub name: String,
    /// Errors of [`v1_sim`].
    pub v1: Errors,
    /// Errors of the candidate.
    pub candidate: Errors,
}

impl Row {
    /// The candidate's worst error over v1's.
    pub fn ratio(&self) -> f64 {
        self.candidate.worst() / self.v1.worst()
    }
}

/// The rows of `cases`, `candidate` against v1, both against the reference.
pub fn rows(cases: &[(String, Case)], candidate: SimConfig) -> Vec<Row> {
    cases
        .iter()
        .map(|(name, case)| {
            let reference = case.run(reference_sim());
            Row {
                name: name.clone(),
                v1: Errors::of(&case.run(v1_sim()), &reference),
                candidate: Errors::of(&case.run(candidate), &reference),
            }
        })
        .collect()
}

/// A physics-step choice, named, for [`candidates_markdown`].
pub fn candidates() -> Vec<(&'static str, SimConfig)> {
    let with = |physics_step_s, integrator| SimConfig {
        physics_step_s,
        integrator,
        ..SimConfig::default()
    };
    vec![
        ("rk4 0.01 s (v1)", v1_sim()),
        ("rk4 0.02 s", with(0.02, Integrator::Rk4)),
        ("rk4 0.025 s", with(0.025, Integrator::Rk4)),
        ("fitted_rk4 0.01 s", with(0.01, Integrator::FittedRk4)),
        ("fitted_rk4 0.02 s", fitted_sim()),
        ("fitted_rk4 0.025 s", with(0.025, Integrator::FittedRk4)),
        ("fitted_rk4 0.05 s", with(0.05, Integrator::FittedRk4)),
    ]
}

/// For each of `candidates`, the RK4 stages per 0.1 s and the largest error
/// over each group of cases (`groups`: a name and its cases), as a Markdown
/// table, with each over v1's largest of the group.
pub fn candidates_markdown(
    groups: &[(&str, Vec<(String, Case)>)],
    candidates: &[(&str, SimConfig)],
) -> String {
    let mut out = String::from("| physics step | RK4 stages per 0.1 s |");
    for (group, _) in groups {
        out.push_str(&format!(" worst on {group} | / v1 |"));
    }
    out.push_str("\n| --- | --- |");
    out.push_str(&" --- | --- |".repeat(groups.len()));
    out.push('\n');
    // worst[group][candidate]
    let worst: Vec<Vec<f64>> = groups
        .iter()
        .map(|(_, cases)| {
            let mut worst = vec![0.0f64; candidates.len()];
            for (_, case) in cases {
                let reference = case.run(reference_sim());
                for (w, (_, sim)) in worst.iter_mut().zip(candidates) {
                    *w = w.max(Errors::of(&case.run(*sim), &reference).worst());
                }
            }
            worst
        })
        .collect();
    let v1 = candidates
        .iter()
        .position(|(_, sim)| *sim == v1_sim())
        .expect("v1 among the candidates");
    for (c, (name, sim)) in candidates.iter().enumerate() {
        let stages = 4.0 * sim.control_period_s / sim.physics_step_s;
        out.push_str(&format!("| {name} | {stages:.0} |"));
        for w in &worst {
            out.push_str(&format!(" {:.1e} | {:.2} |", w[c], w[c] / w[v1]));
        }
        out.push('\n');
    }
    out
}

/// The rows as a Markdown table.
pub fn markdown(rows: &[Row]) -> String {
    let mut out = String::from(
        "| case | v1 speed | v1 cadence | fitted speed | fitted cadence | fitted / v1 |\n\
         | --- | --- | --- | --- | --- | --- |\n",
    );
    for r in rows {
        out.push_str(&format!(
            "| {} | {:.1e} | {:.1e} | {:.1e} | {:.1e} | {:.2} |\n",
            r.name,
            r.v1.speed,
            r.v1.cadence,
            r.candidate.speed,
            r.candidate.cadence,
            r.ratio()
        ));
    }
    out
}

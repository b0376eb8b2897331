//! Integration tests of the RL environment (`velogym_core::env`).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use velogym_core::batch::{AutoresetMode, Batch};
use velogym_core::bike::BikeSpec;
use velogym_core::bike::Preset;
use velogym_core::control::{FuzzyForceController, FuzzyShifter};
use velogym_core::course::CourseSpec;
use velogym_core::drivetrain::{Drivetrain, DrivetrainSpec};
use velogym_core::dynamics::Model;
use velogym_core::env::observation::{self, BASE_DIM};
use velogym_core::env::reachable;
use velogym_core::env::*;
use velogym_core::policy::{encode_action_into, Policy, PolicyConfig};
use velogym_core::rider::Rider;
use velogym_core::wind::WindSpec;

const ALL_TASKS: [Task; 3] = [Task::Cadence, Task::Shift, Task::Ride];
const ALL_MODES: [ActionMode; 3] = [ActionMode::Native, ActionMode::Box, ActionMode::MultiDiscrete];

fn env(task: Task, mode: ActionMode) -> Env {
    Env::new(EnvConfig {
        task,
        action_mode: mode,
        ..EnvConfig::default()
    })
    .unwrap()
}

fn no_options() -> ResetOptions {
    ResetOptions::default()
}

/// The episode statistic `key` of `env`'s current episode.
fn stat(env: &Env, key: &str) -> f64 {
    let k = EpisodeStats::KEYS
        .iter()
        .position(|n| *n == key)
        .unwrap_or_else(|| panic!("no statistic {key}"));
    env.episode_stats().unwrap().values()[k]
}

/// A random valid action for `env`'s layout (Box values sometimes outside
/// the bounds, to exercise clipping).
fn random_action(env: &Env, rng: &mut ChaCha8Rng) -> Vec<f64> {
    env.action_layout()
        .components
        .iter()
        .map(|c| match *c {
            ActionComponent::Continuous { low, high, .. } => {
                if rng.random::<f64>() < 0.05 {
                    rng.random_range(-10.0..10.0)
                } else {
                    rng.random_range(low..=high) * 0.3
                }
            }
            ActionComponent::Discrete { n, .. } => {
                // Mostly "no shift" / middle level so rides stay sensible.
                if rng.random::<f64>() < 0.8 {
                    f64::from(n / 2)
                } else {
                    f64::from(rng.random_range(0..n))
                }
            }
        })
        .collect()
}

/// Runs `steps` random steps (resetting with `None` at episode ends) and
/// returns every observation, reward and info, bit for bit.
fn rollout(env: &mut Env, seed: u64, steps: usize, action_seed: u64) -> Vec<(Vec<u32>, u64, StepInfo)> {
    let mut rng = ChaCha8Rng::seed_from_u64(action_seed);
    env.reset(Some(seed), &no_options()).unwrap();
    let mut out = Vec::new();
    for _ in 0..steps {
        let a = random_action(env, &mut rng);
        let r = env.step(&a).unwrap();
        let obs = env.observation().unwrap().iter().map(|x| x.to_bits()).collect();
        out.push((obs, r.reward.to_bits(), *env.info().unwrap()));
        if r.terminated || r.truncated {
            env.reset(None, &no_options()).unwrap();
        }
    }
    out
}

#[test]
fn same_seed_gives_bit_identical_episodes() {
    for task in ALL_TASKS {
        for mode in ALL_MODES {
            let mut cfg = EnvConfig {
                task,
                action_mode: mode,
                lookahead_m: vec![10.0, 50.0],
                ..EnvConfig::default()
            };
            cfg.episode.max_episode_steps = Some(700);
            let mut a = Env::new(cfg.clone()).unwrap();
            let mut b = Env::new(cfg).unwrap();
            let ra = rollout(&mut a, 42, 2000, 9);
            let rb = rollout(&mut b, 42, 2000, 9);
            assert_eq!(ra, rb, "{task:?} {mode:?}");
            let rc = rollout(&mut b, 43, 2000, 9);
            assert_ne!(ra, rc, "another seed gives another ride");
        }
    }
}

#[test]
fn reset_none_continues_the_stream_independently_of_steps() {
    let mut a = env(Task::Ride, ActionMode::Native);
    let mut b = a.clone();
    a.reset(Some(5), &no_options()).unwrap();
    let first = a.scenario().unwrap().clone();
    a.reset(None, &no_options()).unwrap();
    let second_a = a.scenario().unwrap().clone();
    b.reset(Some(5), &no_options()).unwrap();
    assert_eq!(b.scenario().unwrap(), &first);
    for _ in 0..100 {
        b.step(&[0.01, 2.0]).unwrap();
    }
    b.reset(None, &no_options()).unwrap();
    assert_eq!(
        b.scenario().unwrap(),
        &second_a,
        "episode 2 depends only on the seed"
    );
    assert_ne!(first, second_a);
    // Reseeding restarts the sequence.
    a.reset(Some(5), &no_options()).unwrap();
    assert_eq!(a.scenario().unwrap(), &first);
}

#[test]
fn randomized_episodes_cover_the_documented_ranges() {
    let mut e = env(Task::Ride, ActionMode::Native);
    let r = RandomizationConfig::default();
    let mut presets = std::collections::HashSet::new();
    let mut fronts = std::collections::HashSet::new();
    for k in 0..200 {
        e.reset(Some(k), &no_options()).unwrap();
        let s = e.scenario().unwrap();
        assert!(s.random_course);
        let len = s.course_length_m.unwrap();
        assert!(
            (r.course.length_m[0] - 1.0..=r.course.length_m[1]).contains(&len),
            "{len}"
        );
        assert!((55.0..=100.0).contains(&s.rider_mass_kg));
        assert!((70.0..=110.0).contains(&s.target_cadence_rpm));
        assert!((100.0..=300.0).contains(&s.target_power_w));
        assert!((2.0..=8.0).contains(&s.initial_speed_mps));
        assert!((-4.0..=4.0).contains(&s.wind.mean_mps));
        assert!((0.0..=1.5).contains(&s.wind.gust_sigma_mps));
        presets.insert(s.preset);
        fronts.insert(s.front_teeth);
        // The course's grades stay within max_abs_grade.
        let ride = e.ride().unwrap();
        let mut d = 0.0;
        while d < len {
            assert!(ride.course().grade(d, 0.0).abs() <= 0.12 + 1e-12);
            d += 7.0;
        }
        // Start gear: nearest the target cadence.
        let dt = ride.drivetrain();
        let cad = |g| dt.cadence_rpm(s.initial_speed_mps, dt.ratio(g));
        let best = (1..=dt.gear_count())
            .map(|g| (cad(g) - s.target_cadence_rpm).abs())
            .fold(f64::INFINITY, f64::min);
        assert_eq!((cad(s.initial_gear) - s.target_cadence_rpm).abs(), best);
    }
    assert_eq!(presets.len(), 3);
    assert_eq!(fronts.len(), 2);
}

#[test]
fn the_harsh_riders_profile_is_the_default_roads_with_the_harsh_riders() {
    let default = RandomizationConfig::default();
    let harsh = RandomizationConfig::harsh();
    let riders = RandomizationConfig::profile("harsh_riders").unwrap();
    assert_eq!(riders, RandomizationConfig::harsh_riders());
    assert_eq!(riders.course, default.course);
    assert_eq!(riders.wind, default.wind);
    assert_eq!(
        (
            riders.rider_mass_kg,
            riders.target_cadence_rpm,
            riders.target_power_w
        ),
        (
            harsh.rider_mass_kg,
            harsh.target_cadence_rpm,
            harsh.target_power_w
        )
    );
    assert_eq!(riders.presets, Preset::ALL.to_vec());
    assert_eq!(harsh.course.max_abs_grade, 0.20);
    assert!(PROFILES.contains(&"harsh_riders"));
    let mut e = Env::new(EnvConfig {
        task: Task::Ride,
        randomization: riders,
        ..EnvConfig::default()
    })
    .unwrap();
    let (mut outside, mut presets) = (0, std::collections::HashSet::new());
    for k in 0..200 {
        e.reset(Some(k), &no_options()).unwrap();
        let s = e.scenario().unwrap();
        assert!((50.0..=130.0).contains(&s.target_cadence_rpm));
        assert!((-4.0..=4.0).contains(&s.wind.mean_mps));
        outside += usize::from(!(70.0..=110.0).contains(&s.target_cadence_rpm));
        presets.insert(s.preset);
        let ride = e.ride().unwrap();
        let mut d = 0.0;
        while d < s.course_length_m.unwrap() {
            assert!(ride.course().grade(d, 0.0).abs() <= 0.12 + 1e-12);
            d += 7.0;
        }
    }
    assert!(outside > 0, "targets beyond the default range are drawn");
    assert_eq!(presets.len(), Preset::ALL.len());
}

/// Profile `name` is `built`, the default distributions but for one range
/// (`range` of the config, set back to the default's by `restore`), which is
/// `wide`; its draws of the scenario's `drawn` value reach both sides of the
/// default range over 200 resets.
fn assert_widens_one_range(
    name: &str,
    built: RandomizationConfig,
    range: fn(&RandomizationConfig) -> [f64; 2],
    restore: fn(RandomizationConfig) -> RandomizationConfig,
    drawn: fn(&velogym_core::env::EpisodeScenario) -> f64,
    wide: [f64; 2],
) {
    let profile = RandomizationConfig::profile(name).unwrap();
    assert_eq!(profile, built);
    assert!(PROFILES.contains(&name));
    assert_eq!(range(&profile), wide);
    assert_eq!(restore(profile.clone()), RandomizationConfig::default());
    let [lo, hi] = range(&RandomizationConfig::default());
    let mut e = Env::new(EnvConfig {
        task: Task::Ride,
        randomization: profile,
        ..EnvConfig::default()
    })
    .unwrap();
    let (mut below, mut above) = (0, 0);
    for k in 0..200 {
        e.reset(Some(k), &no_options()).unwrap();
        let x = drawn(e.scenario().unwrap());
        assert!((wide[0]..=wide[1]).contains(&x), "{name}: {x}");
        below += usize::from(x < lo);
        above += usize::from(x > hi);
    }
    assert!(
        below > 0 && above > 0,
        "{name}: draws on both sides of [{lo}, {hi}]"
    );
}

#[test]
fn the_wide_profiles_change_only_their_one_range() {
    assert_widens_one_range(
        "wide_cadence",
        RandomizationConfig::wide_cadence(),
        |r| r.target_cadence_rpm,
        |r| RandomizationConfig {
            target_cadence_rpm: RandomizationConfig::default().target_cadence_rpm,
            ..r
        },
        |s| s.target_cadence_rpm,
        [50.0, 130.0],
    );
    assert_widens_one_range(
        "wide_mass",
        RandomizationConfig::wide_mass(),
        |r| r.rider_mass_kg,
        |r| RandomizationConfig {
            rider_mass_kg: RandomizationConfig::default().rider_mass_kg,
            ..r
        },
        |s| s.rider_mass_kg,
        [45.0, 130.0],
    );
}

#[test]
fn reset_options_fix_each_part_without_changing_the_others() {
    let mut e = env(Task::Ride, ActionMode::Native);
    e.reset(Some(11), &no_options()).unwrap();
    let base = e.scenario().unwrap().clone();
    let base_wind = e.info().unwrap().wind_mps;
    let opts = ResetOptions {
        course: Some(CourseSpec::Constant { grade: 0.05 }),
        wind: Some(WindSpec::steady(3.5)),
        rider_mass_kg: Some(66.0),
        target_cadence_rpm: Some(92.0),
        target_power_w: Some(222.0),
        preset: Some(Preset::UltimateHpv),
        initial_speed_mps: Some(6.5),
        gear: Some(4),
        force_fraction: Some(0.25),
        front_teeth: Some(22),
    };
    e.reset(Some(11), &opts).unwrap();
    let s = e.scenario().unwrap();
    assert!(!s.random_course);
    assert_eq!(s.course_length_m, None);
    assert_eq!(s.rider_mass_kg, 66.0);
    assert_eq!(s.target_power_w, 222.0);
    assert_eq!(s.preset, Preset::UltimateHpv);
    assert_eq!(s.front_teeth, 22);
    assert_eq!(
        s.wind_seed, base.wind_seed,
        "fixing parts does not move the draws"
    );
    assert_eq!(s.course_seed, base.course_seed);
    let obs = e.observation().unwrap();
    assert_eq!(obs[observation::CADENCE], {
        let dt = e.ride().unwrap().drivetrain();
        dt.cadence_rpm(6.5, dt.ratio(4)) as f32
    });
    assert_eq!(obs[observation::SPEED], 6.5);
    assert_eq!(obs[observation::GRADE], 0.05);
    assert_eq!(obs[observation::TARGET_CADENCE], 92.0);
    assert_eq!(obs[observation::GEAR], 4.0);
    assert_eq!(obs[observation::FORCE_FRACTION], 0.25);
    assert_eq!(obs[observation::TARGET_POWER], 222.0);
    assert_eq!(e.info().unwrap().wind_mps, 3.5);
    assert_eq!(
        e.ride().unwrap().model().total_mass_kg,
        66.0 + Preset::UltimateHpv.data().bike_mass_kg
    );

    // Fixing one part keeps every other draw.
    for one in [
        ResetOptions {
            target_cadence_rpm: Some(80.0),
            ..no_options()
        },
        ResetOptions {
            course: Some(CourseSpec::Constant { grade: 0.0 }),
            ..no_options()
        },
        ResetOptions {
            preset: Some(Preset::Roadster),
            ..no_options()
        },
    ] {
        e.reset(Some(11), &one).unwrap();
        let s = e.scenario().unwrap();
        assert_eq!(s.rider_mass_kg, base.rider_mass_kg);
        assert_eq!(s.target_power_w, base.target_power_w);
        assert_eq!(s.initial_speed_mps, base.initial_speed_mps);
        assert_eq!(s.wind, base.wind);
        assert_eq!(e.info().unwrap().wind_mps, base_wind);
    }
}

#[test]
fn gpx_and_profile_courses_come_in_through_the_options() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hill.gpx");
    let mut gpx = String::from(
        r#"<?xml version="1.0"?><gpx version="1.1" creator="t" xmlns="http://www.topografix.com/GPX/1/1"><trk><trkseg>"#,
    );
    for k in 0..20 {
        let lat = 45.0 + k as f64 * 0.0005; // ≈ 55.6 m apart
        gpx.push_str(&format!(
            r#"<trkpt lat="{lat}" lon="7.0"><ele>{}</ele></trkpt>"#,
            100.0 + 3.0 * k as f64
        ));
    }
    gpx.push_str("</trkseg></trk></gpx>");
    std::fs::write(&path, gpx).unwrap();
    let json = format!(
        r#"{{"course": {{"kind": "gpx", "path": {:?}, "smoothing_m": 0}}}}"#,
        path.to_str().unwrap()
    );
    let opts = ResetOptions::from_json(&json).unwrap();
    let mut e = env(Task::Cadence, ActionMode::Native);
    e.reset(Some(1), &opts).unwrap();
    let len = e.scenario().unwrap().course_length_m.unwrap();
    assert!((1000.0..1100.0).contains(&len), "{len}");
    assert!(
        (e.info().unwrap().grade - 0.054).abs() < 0.002,
        "{}",
        e.info().unwrap().grade
    );

    let opts =
        ResetOptions::from_json(r#"{"course": {"kind": "profile", "points": [[0, 0], [100, 5], [200, 5]]}}"#)
            .unwrap();
    e.reset(Some(1), &opts).unwrap();
    assert_eq!(e.scenario().unwrap().course_length_m, Some(200.0));
    let missing =
        ResetOptions::from_json(r#"{"course": {"kind": "gpx", "path": "/nonexistent/x.gpx"}}"#).unwrap();
    let err = e.reset(Some(1), &missing).unwrap_err().to_string();
    assert!(err.contains("cannot read GPX file"), "{err}");
}

#[test]
fn bad_options_and_configs_are_typed_errors_naming_the_field() {
    let err = ResetOptions::from_json(r#"{"target_cadence": 90}"#)
        .unwrap_err()
        .to_string();
    assert!(err.contains("unknown field `target_cadence`"), "{err}");
    assert!(ResetOptions::from_json("").unwrap() == no_options());
    assert!(ResetOptions::from_json("null").unwrap() == no_options());
    let mut e = env(Task::Ride, ActionMode::Native);
    let cases: Vec<(ResetOptions, &str)> = vec![
        (
            ResetOptions {
                gear: Some(9),
                ..no_options()
            },
            "options.gear = 9 is outside the allowed range 1..=8",
        ),
        (
            ResetOptions {
                gear: Some(0),
                ..no_options()
            },
            "options.gear = 0",
        ),
        (
            ResetOptions {
                front_teeth: Some(50),
                ..no_options()
            },
            "options.front_teeth: 50 is not one of",
        ),
        (
            ResetOptions {
                rider_mass_kg: Some(f64::NAN),
                ..no_options()
            },
            "options.rider_mass_kg = NaN",
        ),
        (
            ResetOptions {
                target_power_w: Some(0.0),
                ..no_options()
            },
            "options.target_power_w = 0",
        ),
        (
            ResetOptions {
                target_cadence_rpm: Some(500.0),
                ..no_options()
            },
            "options.target_cadence_rpm = 500",
        ),
        (
            ResetOptions {
                initial_speed_mps: Some(-1.0),
                ..no_options()
            },
            "options.initial_speed_mps = -1",
        ),
        (
            ResetOptions {
                force_fraction: Some(1.5),
                ..no_options()
            },
            "options.force_fraction = 1.5",
        ),
        (
            ResetOptions {
                wind: Some(WindSpec {
                    gust_tau_s: 0.0,
                    ..WindSpec::default()
                }),
                ..no_options()
            },
            "wind.gust_tau_s",
        ),
        (
            ResetOptions {
                course: Some(CourseSpec::Constant { grade: f64::INFINITY }),
                ..no_options()
            },
            "course.grade",
        ),
    ];
    for (opts, msg) in cases {
        let err = e.reset(Some(0), &opts).unwrap_err().to_string();
        assert!(err.contains(msg), "{err} should contain {msg}");
    }
    assert!(e.needs_reset(), "a failed reset starts no episode");

    let err = EnvConfig::from_json(r#"{"taks": "ride"}"#)
        .unwrap_err()
        .to_string();
    assert!(err.contains("unknown field `taks`"), "{err}");
    let bad = |f: fn(&mut EnvConfig)| {
        let mut c = EnvConfig::default();
        f(&mut c);
        Env::new(c).unwrap_err().to_string()
    };
    assert!(bad(|c| c.randomization.rider_mass_kg = [90.0, 60.0]).contains("randomization.rider_mass_kg"));
    assert!(bad(|c| c.randomization.target_cadence_rpm = [70.0, 500.0])
        .contains("randomization.target_cadence_rpm[1] = 500 is outside the allowed range [20, 200] rpm"));
    assert!(bad(|c| c.randomization.course.max_abs_grade = f64::NAN).contains("max_abs_grade = NaN"));
    assert!(bad(|c| c.randomization.presets.clear()).contains("randomization.presets"));
    assert!(bad(|c| c.randomization.front_teeth = vec![53]).contains("randomization.front_teeth[0]"));
    assert!(bad(|c| c.randomization.wind.max_abs_mps = 1.0).contains("randomization.wind.max_abs_mps = 1"));
    assert!(bad(|c| c.randomization.course.weights = SegmentWeights {
        flat: 0.0,
        climb: 0.0,
        descent: 0.0,
        rollers: 0.0
    })
    .contains("all weights are 0"));
    assert!(bad(|c| c.max_force_change = 0.0).contains("max_force_change = 0"));
    assert!(bad(|c| c.force_levels = 1).contains("force_levels = 1"));
    assert!(bad(|c| c.lookahead_m = vec![-5.0]).contains("lookahead_m[0] = -5"));
    assert!(bad(|c| c.episode.stall_time_s = -1.0).contains("episode.stall_time_s"));
    assert!(bad(|c| c.episode.max_episode_steps = Some(0)).contains("episode.max_episode_steps"));
    assert!(bad(|c| c.reward.cadence_scale_rpm = 0.0).contains("reward.cadence_scale_rpm"));
    assert!(bad(|c| c.rider_model = RiderModel::TargetPower {
        max_force_fraction: 2.0
    })
    .contains("rider_model.max_force_fraction = 2"));
    assert!(bad(|c| c.sim.physics_step_s = 0.03).contains("not a whole multiple"));
    let cfg = EnvConfig::from_json(
        r#"{"task": "shift", "action_mode": "multi_discrete", "rider_model": {"kind": "fuzzy_force"}}"#,
    )
    .unwrap();
    assert_eq!(cfg.task, Task::Shift);
}

#[test]
fn bad_actions_are_typed_errors_and_change_nothing() {
    let mut e = env(Task::Ride, ActionMode::Native);
    assert!(matches!(e.step(&[0.0, 2.0]), Err(EnvError::NeedsReset(_))));
    // The observation has 9 base entries (v1: index 8 is the cadence error).
    assert_eq!(e.observation_dim(), BASE_DIM);
    assert_eq!(BASE_DIM, 9);
    assert!(matches!(
        e.write_observation(&mut [0.0; 9]),
        Err(EnvError::NeedsReset(_))
    ));
    e.reset(Some(3), &no_options()).unwrap();
    let before = e.to_json().unwrap();
    let msg = |r: Result<StepResult, EnvError>| r.unwrap_err().to_string();
    assert_eq!(
        msg(e.step(&[0.0])),
        "action has 1 value(s); the ride task in native mode takes 2"
    );
    assert!(msg(e.step(&[f64::NAN, 2.0])).contains("action[0] (force_change) = NaN is not finite"));
    assert!(msg(e.step(&[0.0, f64::INFINITY])).contains("action[1] (shift) = inf is not finite"));
    assert!(msg(e.step(&[0.0, 2.5])).contains("action[1] (shift) = 2.5 is not a whole number"));
    assert!(msg(e.step(&[0.0, 5.0])).contains("action[1] (shift) = 5 is outside the allowed range 0..=4"));
    assert!(msg(e.step(&[0.0, -1.0])).contains("outside the allowed range 0..=4"));
    assert!(msg(e.step_action(Action {
        force_change: 0.0,
        shift: 3
    }))
    .contains("action.shift = 3"));
    assert!(msg(e.step_action(Action {
        force_change: f64::NAN,
        shift: 0
    }))
    .contains("action.force_change = NaN"));
    assert!(matches!(
        e.write_observation(&mut [0.0; 3]),
        Err(EnvError::BufferLength {
            expected: 9,
            got: 3,
            ..
        })
    ));
    assert!(matches!(
        e.write_observation(&mut [0.0; 8]),
        Err(EnvError::BufferLength {
            expected: 9,
            got: 8,
            ..
        })
    ));
    assert_eq!(e.to_json().unwrap(), before, "errors change nothing");

    let mut c = env(Task::Cadence, ActionMode::MultiDiscrete);
    c.reset(Some(3), &no_options()).unwrap();
    assert!(
        msg(c.step(&[21.0])).contains("action[0] (force_change) = 21 is outside the allowed range 0..=20")
    );
    assert!(msg(c.step_action(Action {
        force_change: 0.0,
        shift: 1
    }))
    .contains("0 in the cadence task"));
    let mut s = env(Task::Shift, ActionMode::Box);
    s.reset(Some(3), &no_options()).unwrap();
    assert!(msg(s.step_action(Action {
        force_change: 0.1,
        shift: 0
    }))
    .contains("0 in the shift task"));
}

#[test]
fn actions_decode_as_documented() {
    // v1: the force component is scaled by `max_force_change`, default 0.1
    // (a Box value a gives Δf = 0.1 a; the 21 MultiDiscrete levels span
    // linspace(−0.1, 0.1, 21), steps of 0.01).
    assert_eq!(EnvConfig::default().max_force_change, 0.1);
    assert_eq!(DEFAULT_MAX_FORCE_CHANGE, 0.1);
    let dec = |task, mode, a: &[f64]| env(task, mode).decode_action(a).unwrap();
    let act = |force_change, shift| Action { force_change, shift };
    // Shifts exactly, force changes to rounding.
    let same = |got: Action, want: Action, what: &str| {
        assert_eq!(got.shift, want.shift, "{what}: {got:?} vs {want:?}");
        assert!(
            (got.force_change - want.force_change).abs() < 1e-15,
            "{what}: {got:?} vs {want:?}"
        );
    };
    same(
        dec(Task::Ride, ActionMode::Native, &[0.3, 0.0]),
        act(0.03, -2),
        "scaled by 0.1",
    );
    same(
        dec(Task::Ride, ActionMode::Native, &[7.0, 4.0]),
        act(0.1, 2),
        "Box clipped",
    );
    same(
        dec(Task::Ride, ActionMode::Box, &[-3.0, 0.25]),
        act(-0.1, 1),
        "round half away from zero",
    );
    same(
        dec(Task::Ride, ActionMode::Box, &[0.0, -0.74]),
        act(0.0, -1),
        "box shift",
    );
    same(
        dec(Task::Ride, ActionMode::Box, &[0.0, 9.0]),
        act(0.0, 2),
        "box shift clipped",
    );
    same(
        dec(Task::Shift, ActionMode::Box, &[-0.2]),
        act(0.0, 0),
        "shift box",
    );
    same(
        dec(Task::Shift, ActionMode::Native, &[3.0]),
        act(0.0, 1),
        "shift native",
    );
    same(
        dec(Task::Ride, ActionMode::MultiDiscrete, &[0.0, 2.0]),
        act(-0.1, 0),
        "lowest level",
    );
    same(
        dec(Task::Ride, ActionMode::MultiDiscrete, &[10.0, 1.0]),
        act(0.0, -1),
        "middle level",
    );
    same(
        dec(Task::Cadence, ActionMode::MultiDiscrete, &[20.0]),
        act(0.1, 0),
        "highest level",
    );
    same(
        dec(Task::Cadence, ActionMode::MultiDiscrete, &[13.0]),
        act(0.03, 0),
        "level 13 of 21",
    );
    // The ends of the level range are exact.
    assert_eq!(
        dec(Task::Cadence, ActionMode::MultiDiscrete, &[20.0]).force_change,
        0.1
    );
    assert_eq!(
        dec(Task::Cadence, ActionMode::MultiDiscrete, &[0.0]).force_change,
        -0.1
    );
    // Another scale: Box and levels follow max_force_change.
    let mut cfg = EnvConfig::for_task(Task::Cadence);
    cfg.max_force_change = 0.2;
    same(
        Env::new(cfg.clone()).unwrap().decode_action(&[0.5]).unwrap(),
        act(0.1, 0),
        "scale 0.2",
    );
    cfg.max_force_change = 1.0;
    same(
        Env::new(cfg.clone()).unwrap().decode_action(&[0.3]).unwrap(),
        act(0.3, 0),
        "scale 1 (the thesis's)",
    );
    cfg.action_mode = ActionMode::MultiDiscrete;
    same(
        Env::new(cfg).unwrap().decode_action(&[13.0]).unwrap(),
        act(0.3, 0),
        "level 13 of 21 at scale 1",
    );
    // Layouts for the Python spaces.
    let l = env(Task::Ride, ActionMode::Native).action_layout();
    assert_eq!(
        l.components,
        vec![
            ActionComponent::Continuous {
                name: "force_change",
                low: -1.0,
                high: 1.0
            },
            ActionComponent::Discrete { name: "shift", n: 5 }
        ]
    );
    assert_eq!(env(Task::Shift, ActionMode::MultiDiscrete).action_dim(), 1);
}

/// The v1 reward of a Ride step recomputed from its info (env-core/src/env/reward.rs,
/// default weights and costs, cadence scale `scale_rpm`): `W = w_cadence + w_power = 1 + 0.5`,
/// `q_c = 1 − min(|error| / scale_rpm, 1)`, `q_p = 1 − min(|P − P_target| / P_target, 1)`,
/// cadence term `q_c / W`, power term `0.5 q_p / W`, `q` their sum; shift
/// term `−q · 0.05 · |shift|`, force term `−q · 0.2 · |Δf|`, total `q (1 − c)`.
fn ride_reward(info: &StepInfo, target_power_w: f64, scale_rpm: f64) -> RewardTerms {
    let w = 1.5;
    let q_c = 1.0 - (info.cadence_error_rpm.abs() / scale_rpm).min(1.0);
    let q_p = 1.0 - ((info.rider_power_w - target_power_w).abs() / target_power_w).min(1.0);
    let (cadence, power) = (q_c / w, 0.5 * q_p / w);
    let q = cadence + power;
    let (cs, cf) = (
        0.05 * info.shifted_gears.unsigned_abs() as f64,
        0.2 * info.force_change.abs(),
    );
    RewardTerms {
        cadence,
        power,
        shift: -q * cs,
        shift_recency: 0.0,
        reversal: 0.0,
        force: -q * cf,
        stall: 0.0,
        finish: 0.0,
        total: q * (1.0 - cs - cf),
    }
}

fn assert_terms_close(got: &RewardTerms, want: &RewardTerms, what: &str) {
    let pairs = [
        (got.cadence, want.cadence),
        (got.power, want.power),
        (got.shift, want.shift),
        (got.force, want.force),
        (got.stall, want.stall),
        (got.finish, want.finish),
        (got.total, want.total),
    ];
    for (g, w) in pairs {
        assert!((g - w).abs() < 1e-12, "{what}: {got:?} vs {want:?}");
    }
}

#[test]
fn force_and_gear_saturate_and_costs_count_what_was_applied() {
    // max_force_change 1 (v0's default, set explicitly): a full action asks
    // for more than the force range left, so the saturation shows in one step.
    // The costs scale with the step's quality q, so every step here must
    // have q > 0: a cadence scale of 60 rpm (instead of 20) keeps the
    // cadence share positive in gears 8, 6 and 4 (about 70, 95 and 130 rpm
    // at 9 m/s, target 90).
    let scale = 60.0;
    let mut cfg = EnvConfig {
        max_force_change: 1.0,
        ..EnvConfig::default()
    };
    cfg.reward.cadence_scale_rpm = scale;
    let mut e = Env::new(cfg.clone()).unwrap();
    let opts = ResetOptions {
        course: Some(CourseSpec::Constant { grade: 0.0 }),
        wind: Some(WindSpec::steady(0.0)),
        gear: Some(8),
        force_fraction: Some(0.9),
        initial_speed_mps: Some(9.0),
        target_cadence_rpm: Some(90.0),
        target_power_w: Some(400.0),
        ..no_options()
    };
    e.reset(Some(1), &opts).unwrap();
    let p_target = e.scenario().unwrap().target_power_w;
    // +1 asked, +0.1 applied (saturated at 1); a +2 shift from the top gear: none.
    e.step(&[1.0, 4.0]).unwrap();
    let i = *e.info().unwrap();
    assert_eq!((i.gear, i.shifted_gears), (8, 0), "saturated at the top gear");
    assert!((i.force_fraction - 1.0).abs() < 1e-15 && (i.force_change - 0.1).abs() < 1e-12);
    assert_eq!(i.reward.shift, 0.0);
    let q = i.reward.cadence + i.reward.power;
    assert!(q > 0.0, "{:?}", i.reward);
    // The force cost counts the 0.1 applied, not the 1 asked: −q · 0.2 · 0.1.
    assert!((i.reward.force + q * 0.2 * 0.1).abs() < 1e-12, "{:?}", i.reward);
    assert_terms_close(&i.reward, &ride_reward(&i, p_target, scale), "step 1");
    // −1 and −2 gears: both applied in full; costs −q · 0.05 · 2 and −q · 0.2 · 1.
    e.step(&[-1.0, 0.0]).unwrap();
    let i = *e.info().unwrap();
    assert_eq!((i.gear, i.shifted_gears), (6, -2));
    assert_eq!(i.force_fraction, 0.0);
    let t = i.reward;
    let q = t.cadence + t.power;
    assert!(q > 0.0, "{t:?}");
    assert!((t.shift + q * 0.1).abs() < 1e-12, "{t:?}");
    assert!((t.force + q * 0.2).abs() < 1e-12, "{t:?}");
    assert!((t.total - 0.7 * q).abs() < 1e-12, "{t:?}");
    assert!((t.total - (t.cadence + t.shift + t.force + t.power + t.stall + t.finish)).abs() < 1e-12);
    assert_eq!(t.power, 0.0, "no pedalling: no power share");
    assert_eq!(i.rider_power_w, 0.0);
    assert_terms_close(&t, &ride_reward(&i, p_target, scale), "step 2");
    // −1 at zero force and −2 gears from gear 6 (to 4): the force saturates at
    // 0 and costs nothing; only the shift is charged.
    e.step(&[-1.0, 0.0]).unwrap();
    let i = *e.info().unwrap();
    assert_eq!((i.gear, i.shifted_gears), (4, -2));
    assert_eq!((i.force_fraction, i.force_change), (0.0, 0.0));
    assert_eq!(i.reward.force, 0.0);
    let q = i.reward.cadence + i.reward.power;
    assert!((i.reward.total - 0.9 * q).abs() < 1e-12, "{:?}", i.reward);
    assert_terms_close(&i.reward, &ride_reward(&i, p_target, scale), "step 3");

    // At the v1 default (0.1): a full action from 0.95 applies only 0.05.
    cfg.max_force_change = DEFAULT_MAX_FORCE_CHANGE;
    let mut e = Env::new(cfg).unwrap();
    e.reset(
        Some(1),
        &ResetOptions {
            force_fraction: Some(0.95),
            ..opts.clone()
        },
    )
    .unwrap();
    e.step(&[1.0, 2.0]).unwrap();
    let i = *e.info().unwrap();
    assert_eq!(i.force_fraction, 1.0);
    assert!((i.force_change - 0.05).abs() < 1e-12, "{}", i.force_change);
    let q = i.reward.cadence + i.reward.power;
    assert!((i.reward.force + q * 0.2 * 0.05).abs() < 1e-12, "{:?}", i.reward);
    // And an unsaturated full action is the full 0.1.
    e.step(&[-1.0, 2.0]).unwrap();
    let i = *e.info().unwrap();
    assert!((i.force_change + 0.1).abs() < 1e-12 && (i.force_fraction - 0.9).abs() < 1e-12);
    assert_terms_close(&i.reward, &ride_reward(&i, p_target, scale), "default scale");
}

#[test]
fn every_termination_reason() {
    // Course end: a 30 m flat profile at 8 m/s.
    let mut e = env(Task::Cadence, ActionMode::Native);
    let short = ResetOptions::from_json(
        r#"{"course": {"kind": "profile", "points": [[0, 0], [30, 0]]}, "initial_speed_mps": 8}"#,
    )
    .unwrap();
    e.reset(Some(0), &short).unwrap();
    let mut n = 0;
    let r = loop {
        n += 1;
        let r = e.step(&[0.0]).unwrap();
        if r.terminated || r.truncated {
            break r;
        }
    };
    assert!(r.terminated && !r.truncated);
    assert_eq!(e.info().unwrap().end_reason, Some(EndReason::CourseEnd));
    assert!(
        e.info().unwrap().distance_m >= 30.0 && (30..50).contains(&n),
        "{n}"
    );
    assert!(matches!(e.step(&[0.0]), Err(EnvError::NeedsReset("has ended"))));
    assert!(e.needs_reset());

    // Stall: no force on a 20 % climb from rest; more than 5 s below 0.5 m/s.
    let steep = ResetOptions {
        course: Some(CourseSpec::Constant { grade: 0.2 }),
        initial_speed_mps: Some(0.0),
        force_fraction: Some(0.0),
        ..no_options()
    };
    e.reset(Some(0), &steep).unwrap();
    for k in 1..=51 {
        let r = e.step(&[0.0]).unwrap();
        assert_eq!(r.terminated, k == 51, "step {k}");
        assert!(e.info().unwrap().speed_mps >= 0.0);
    }
    let i = *e.info().unwrap();
    assert_eq!(i.end_reason, Some(EndReason::Stalled));
    // v1: no stall penalty by default (the stall forfeits the steps left).
    assert_eq!(i.reward.stall, 0.0);
    assert_eq!(i.reward.finish, 0.0);
    assert!((0.0..=1.0).contains(&i.reward.total), "{:?}", i.reward);
    assert_eq!(stat(&e, "stalled"), 1.0);
    // A configured penalty is charged on the stall step only.
    let mut cfg = EnvConfig::for_task(Task::Cadence);
    cfg.reward.stall_penalty = 3.0;
    let mut p = Env::new(cfg).unwrap();
    p.reset(Some(0), &steep).unwrap();
    for k in 1..=51 {
        let r = p.step(&[0.0]).unwrap();
        let t = p.info().unwrap().reward;
        assert_eq!(t.stall, if k == 51 { -3.0 } else { 0.0 }, "step {k}");
        assert!((t.total - (t.cadence + t.power + t.shift + t.force + t.stall)).abs() < 1e-12);
        assert_eq!(r.terminated, k == 51);
    }
    // No stall on the flat, however slow.
    let flat = ResetOptions {
        course: Some(CourseSpec::Constant { grade: 0.0 }),
        ..steep.clone()
    };
    e.reset(Some(0), &flat).unwrap();
    for _ in 0..200 {
        assert!(!e.step(&[0.0]).unwrap().terminated);
    }

    // Time limit.
    let mut cfg = EnvConfig::for_task(Task::Shift);
    cfg.episode.max_episode_steps = Some(10);
    let mut e = Env::new(cfg).unwrap();
    e.reset(Some(0), &no_options()).unwrap();
    for k in 1..=10 {
        let r = e.step(&[2.0]).unwrap();
        assert_eq!((r.terminated, r.truncated), (false, k == 10));
    }
    assert_eq!(e.info().unwrap().end_reason, Some(EndReason::TimeLimit));
    assert_eq!(e.info().unwrap().end_reason.unwrap().name(), "time_limit");
}

#[test]
fn target_power_rider_holds_the_target_power() {
    let mut e = env(Task::Shift, ActionMode::Native);
    let opts = ResetOptions {
        course: Some(CourseSpec::Constant { grade: 0.03 }),
        wind: Some(WindSpec::steady(0.0)),
        target_power_w: Some(200.0),
        ..no_options()
    };
    e.reset(Some(2), &opts).unwrap();
    let mut mean = 0.0;
    for k in 0..600 {
        e.step(&[2.0]).unwrap();
        if k >= 500 {
            mean += e.info().unwrap().rider_power_w / 100.0;
        }
    }
    let i = *e.info().unwrap();
    // Steady state: ½ f W L_c ω = 200 W on average (ω ripples with the
    // crank angle within a step).
    assert!((mean - 200.0).abs() < 1.0, "{mean}");
    // 200 W on 3 % with a sports/racing/roadster bike: a few m/s.
    assert!((3.0..8.0).contains(&i.speed_mps), "{}", i.speed_mps);
    // Force cap at standstill.
    assert_eq!(target_power_fraction(200.0, 700.0, 0.175, 0.0, 0.8), 0.8);
    assert!(
        (target_power_fraction(100.0, 700.0, 0.175, 2.0, 1.0) - 100.0 / (0.5 * 700.0 * 0.175 * 2.0)).abs()
            < 1e-15
    );
}

#[test]
fn fuzzy_rider_model_pedals_toward_the_target_cadence() {
    let cfg = EnvConfig::from_json(r#"{"task": "shift", "rider_model": {"kind": "fuzzy_force"}}"#).unwrap();
    let mut e = Env::new(cfg).unwrap();
    let opts = ResetOptions {
        course: Some(CourseSpec::Constant { grade: 0.0 }),
        target_cadence_rpm: Some(90.0),
        gear: Some(4),
        ..no_options()
    };
    e.reset(Some(2), &opts).unwrap();
    for _ in 0..600 {
        e.step(&[2.0]).unwrap();
    }
    let err = e.info().unwrap().cadence_error_rpm;
    assert!(err.abs() < 5.0, "{err}");
    // And it round-trips through serde.
    let back = Env::from_json(&e.to_json().unwrap()).unwrap();
    let mut a = e.clone();
    let mut b = back;
    for _ in 0..100 {
        assert_eq!(a.step(&[3.0]).unwrap(), b.step(&[3.0]).unwrap());
    }
}

/// Total reward of a policy over one episode on a fixed course.
fn episode_return(
    opts: &ResetOptions,
    mut policy: impl FnMut(&[f32]) -> [f64; 2],
) -> (f64, usize, Option<EndReason>) {
    let mut cfg = EnvConfig::for_task(Task::Ride);
    cfg.episode.max_episode_steps = Some(3000);
    let mut e = Env::new(cfg).unwrap();
    e.reset(Some(8), opts).unwrap();
    let (mut total, mut n) = (0.0, 0);
    loop {
        let obs = e.observation().unwrap();
        let r = e.step(&policy(&obs)).unwrap();
        total += r.reward;
        n += 1;
        if r.terminated || r.truncated {
            return (total, n, e.info().unwrap().end_reason);
        }
    }
}

#[test]
fn easiest_gear_barely_pedalling_is_worse_than_a_decent_policy() {
    for course in [
        r#"{"kind": "constant", "grade": 0.0}"#,
        r#"{"kind": "profile", "points": [[0, 0], [400, 0], [800, 16], [1200, 16], [1600, 4], [2400, 4]]}"#,
    ] {
        let opts = ResetOptions::from_json(&format!(
            r#"{{"course": {course}, "wind": {{"mean_mps": 1.0}}, "target_cadence_rpm": 90, "target_power_w": 180,
                "preset": "sports", "rider_mass_kg": 75, "initial_speed_mps": 5, "front_teeth": 32}}"#
        ))
        .unwrap();
        // Easiest gear, barely pedal: shift down always, drop the force to ~0.
        let lazy = episode_return(&opts, |obs| {
            [
                if obs[observation::FORCE_FRACTION] > 0.02 {
                    -1.0
                } else {
                    0.0
                },
                0.0,
            ]
        });
        // A decent policy: the thesis's fuzzy force controller and shifter.
        let mut force = FuzzyForceController::new(90.0).unwrap();
        let mut shifter = FuzzyShifter::new(90.0, 1.0).unwrap();
        let (dt, _) = velogym_core::drivetrain::DrivetrainSpec::default()
            .build()
            .unwrap();
        let decent = episode_return(&opts, |obs| {
            let (cad, rate) = (f64::from(obs[0]), f64::from(obs[1]));
            let gear = obs[observation::GEAR] as usize;
            let df = force.force_change(cad, rate);
            let next = shifter.next_gear(cad, gear, &dt, 0.1);
            [df, (next as f64 - gear as f64).clamp(-2.0, 2.0) + 2.0]
        });
        let (lazy_mean, decent_mean) = (lazy.0 / lazy.1 as f64, decent.0 / decent.1 as f64);
        eprintln!("{course}: lazy {lazy:?} mean {lazy_mean:.3}; decent {decent:?} mean {decent_mean:.3}");
        assert!(
            decent_mean > lazy_mean + 0.5,
            "per step: {decent_mean} vs {lazy_mean}"
        );
        assert!(decent.0 > lazy.0, "total: {} vs {}", decent.0, lazy.0);
    }
}

/// v1 (name kept from v0): normalization is `(x − center) / scale` with the
/// typical centers and scales of env-core/src/env/observation.rs, and the
/// declared Box is the image of the raw bounds (no longer [−1, 1]).
#[test]
fn observations_follow_the_layout_and_normalize_into_unit_bounds() {
    let mut cfg = EnvConfig {
        lookahead_m: vec![0.0, 100.0, 300.0],
        ..EnvConfig::default()
    };
    let raw_env = Env::new(cfg.clone()).unwrap();
    let layout = raw_env.observation_layout();
    assert_eq!(layout.len(), BASE_DIM + 3);
    assert_eq!(BASE_DIM, 9);
    assert_eq!(
        layout.names[..4],
        ["cadence_rpm", "cadence_rate_rpm_s", "speed_mps", "grade"]
    );
    assert_eq!(layout.names[observation::CADENCE_ERROR], "cadence_error_rpm");
    assert_eq!(observation::CADENCE_ERROR, 8);
    assert_eq!(layout.units[observation::CADENCE_ERROR], "rpm");
    assert_eq!(layout.names[9], "grade_ahead_1");
    assert_eq!(layout.names[11], "grade_ahead_3");
    assert_eq!(layout.units[1], "rpm/s");
    assert_eq!(layout.high[observation::GEAR], 8.0);
    assert_eq!(
        (
            layout.low[observation::CADENCE_ERROR],
            layout.high[observation::CADENCE_ERROR]
        ),
        (-300.0, 300.0)
    );
    assert!(layout
        .low
        .iter()
        .zip(&layout.high)
        .all(|(l, h)| l.is_finite() && h.is_finite() && l <= h));
    assert!(!layout.normalized);
    assert_eq!(layout.space_bounds(), (layout.low.clone(), layout.high.clone()));
    cfg.normalize = true;
    let mut norm = Env::new(cfg).unwrap();
    let nlayout = norm.observation_layout();
    assert!(nlayout.normalized);
    let (nlow, nhigh) = nlayout.space_bounds();
    // The documented table: (center, scale) and the images of the bounds.
    let table: [(usize, f32, f32, f32, f32); 10] = [
        (observation::CADENCE, 90.0, 30.0, -3.0, 7.0),
        (observation::CADENCE_RATE, 0.0, 30.0, -10.0, 10.0),
        (observation::SPEED, 8.0, 4.0, -2.0, 8.0),
        (observation::GRADE, 0.0, 0.05, -10.0, 10.0),
        (observation::TARGET_CADENCE, 90.0, 20.0, -4.5, 5.5),
        (observation::GEAR, 4.5, 3.5, -1.0, 1.0),
        (observation::FORCE_FRACTION, 0.5, 0.5, -1.0, 1.0),
        (observation::TARGET_POWER, 200.0, 100.0, -2.0, 18.0),
        (observation::CADENCE_ERROR, 0.0, 10.0, -30.0, 30.0),
        (observation::GRADE_AHEAD, 0.0, 0.05, -10.0, 10.0),
    ];
    for (k, c, sc, lo, hi) in table {
        assert_eq!((nlayout.center[k], nlayout.scale[k]), (c, sc), "{k}");
        assert!(
            (nlow[k] - lo).abs() < 1e-5 && (nhigh[k] - hi).abs() < 1e-5,
            "{k}: [{}, {}] vs [{lo}, {hi}]",
            nlow[k],
            nhigh[k]
        );
    }
    for k in 0..nlayout.len() {
        // The Box is the image of the raw bounds, which raw() maps back.
        assert!((nlayout.raw(k, nlow[k]) - f64::from(layout.low[k])).abs() < 1e-4);
        assert!((nlayout.raw(k, nhigh[k]) - f64::from(layout.high[k])).abs() < 1e-4);
        assert!(nlow[k] < nhigh[k]);
    }
    let mut raw = raw_env;
    let opts = ResetOptions::from_json(
        r#"{"course": {"kind": "profile", "points": [[0, 0], [50, 1], [250, -5], [2000, 20]]}}"#,
    )
    .unwrap();
    raw.reset(Some(4), &opts).unwrap();
    norm.reset(Some(4), &opts).unwrap();
    let mut seen_nonunit = false;
    for _ in 0..300 {
        raw.step(&[0.2, 2.0]).unwrap();
        norm.step(&[0.2, 2.0]).unwrap();
        let (r, n) = (raw.observation().unwrap(), norm.observation().unwrap());
        for k in 0..r.len() {
            let (c, sc) = (f64::from(nlayout.center[k]), f64::from(nlayout.scale[k]));
            let expect = (f64::from(r[k]) - c) / sc;
            assert!(
                (f64::from(n[k]) - expect).abs() < 1e-6 * (1.0 + expect.abs()),
                "{k}: {} vs {expect}",
                n[k]
            );
            assert!(n[k] >= nlow[k] && n[k] <= nhigh[k], "{k}: {}", n[k]);
            // raw() inverts the normalization (to f32 rounding).
            let back = nlayout.raw(k, n[k]);
            assert!(
                (back - f64::from(r[k])).abs() < 1e-5 * (f64::from(r[k]).abs() + sc),
                "{k}: raw({}) = {back} vs {}",
                n[k],
                r[k]
            );
            assert_eq!(layout.raw(k, r[k]), f64::from(r[k]), "raw layout: identity");
            seen_nonunit |= n[k].abs() > 1.0;
        }
        // The cadence error is target − cadence.
        let i = raw.info().unwrap();
        assert!(
            (f64::from(r[observation::CADENCE_ERROR]) - i.cadence_error_rpm).abs() < 1e-4,
            "{} vs {}",
            r[observation::CADENCE_ERROR],
            i.cadence_error_rpm
        );
        assert!(
            (f64::from(r[observation::TARGET_CADENCE])
                - f64::from(r[observation::CADENCE])
                - f64::from(r[observation::CADENCE_ERROR]))
            .abs()
                < 1e-3
        );
        // Look-ahead grades are the course's grade ahead of the rider.
        let ride = raw.ride().unwrap();
        let d = i.distance_m;
        assert_eq!(r[9], r[observation::GRADE]);
        assert_eq!(r[10], ride.course().grade(d + 100.0, 0.0) as f32);
        assert_eq!(r[11], ride.course().grade(d + 300.0, 0.0) as f32);
    }
    assert!(seen_nonunit, "typical scales: some entries leave [-1, 1]");
}

#[test]
fn observations_are_clipped_into_the_bounds() {
    // Uncontrolled spin-up in the hardest gear down a steep hill: the
    // cadence passes the 300 rpm bound and the grade the 0.5 bound.
    let mut e = env(Task::Cadence, ActionMode::Native);
    let opts = ResetOptions {
        course: Some(CourseSpec::Constant { grade: -0.9 }),
        gear: Some(1),
        force_fraction: Some(1.0),
        initial_speed_mps: Some(30.0),
        ..no_options()
    };
    e.reset(Some(0), &opts).unwrap();
    for _ in 0..300 {
        e.step(&[1.0]).unwrap();
    }
    let obs = e.observation().unwrap();
    assert!(e.info().unwrap().cadence_rpm > 300.0);
    assert_eq!(obs[observation::CADENCE], 300.0);
    assert_eq!(obs[observation::GRADE], -0.5);
    assert_eq!(obs[observation::SPEED], 40.0);
}

#[test]
fn serde_round_trip_mid_episode_continues_bit_identically() {
    for task in ALL_TASKS {
        let mut cfg = EnvConfig::for_task(task);
        cfg.lookahead_m = vec![25.0];
        let mut a = Env::new(cfg).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        a.reset(Some(77), &no_options()).unwrap();
        for _ in 0..250 {
            let act = random_action(&a, &mut rng);
            a.step(&act).unwrap();
        }
        let json = a.to_json().unwrap();
        let mut b = Env::from_json(&json).unwrap();
        assert_eq!(b.to_json().unwrap(), json);
        for _ in 0..3000 {
            let act = random_action(&a, &mut rng);
            let (ra, rb) = (a.step(&act).unwrap(), b.step(&act).unwrap());
            assert_eq!(ra.reward.to_bits(), rb.reward.to_bits());
            assert_eq!(a.observation().unwrap(), b.observation().unwrap());
            assert_eq!(a.info(), b.info());
            if ra.terminated || ra.truncated {
                a.reset(None, &no_options()).unwrap();
                b.reset(None, &no_options()).unwrap();
            }
        }
        // A tampered state is rejected, not a panic later.
        let bad = json.replacen("\"gear\":", "\"gear\":99,\"x\":", 1);
        assert!(Env::from_json(&bad).is_err());
        assert!(Env::from_json("{}").is_err());
    }
}

#[test]
fn soak_a_million_random_steps() {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let mut total = 0usize;
    let mut ends = std::collections::HashMap::new();
    let started = std::time::Instant::now();
    while total < 1_000_000 {
        let mut cfg = EnvConfig {
            task: ALL_TASKS[rng.random_range(0..3)],
            action_mode: ALL_MODES[rng.random_range(0..3)],
            normalize: rng.random(),
            lookahead_m: (0..rng.random_range(0..3))
                .map(|_| rng.random_range(0.0..500.0))
                .collect(),
            max_force_change: rng.random_range(0.05..=1.0),
            ..EnvConfig::default()
        };
        if rng.random::<f64>() < 0.3 {
            cfg.rider_model = RiderModel::FuzzyForce;
        }
        cfg.randomization.course.max_abs_grade = 0.3;
        cfg.randomization.course.roller_max_grade = 0.2;
        cfg.randomization.course.length_m = [200.0, 3000.0];
        cfg.randomization.wind.mean_mps = [-15.0, 15.0];
        cfg.randomization.wind.gust_sigma_mps = [0.0, 5.0];
        cfg.randomization.initial_speed_mps = [0.0, 20.0];
        cfg.randomization.start_gear = [
            StartGear::Random,
            StartGear::NearestTarget,
            StartGear::Auto,
            StartGear::Reachable,
        ][rng.random_range(0..4)];
        cfg.episode.max_episode_steps = Some(rng.random_range(50..3000));
        let mut e = Env::new(cfg).unwrap();
        let layout = e.observation_layout();
        let (low, high) = layout.space_bounds();
        let mut obs = vec![0.0f32; e.observation_dim()];
        for episode in 0..5 {
            let opts = if rng.random::<f64>() < 0.2 {
                ResetOptions {
                    course: Some(CourseSpec::Constant {
                        grade: rng.random_range(-1.0..1.0),
                    }),
                    force_fraction: Some(rng.random()),
                    ..no_options()
                }
            } else {
                no_options()
            };
            e.reset(if episode == 0 { Some(rng.random()) } else { None }, &opts)
                .unwrap();
            let mut episode_return = 0.0;
            loop {
                let act = random_action(&e, &mut rng);
                let r = e.step(&act).unwrap();
                total += 1;
                episode_return += r.reward;
                e.write_observation(&mut obs).unwrap();
                let info = e.info().unwrap();
                // v1: every step's reward is in [0, 1] apart from the
                // course-end credit (≥ 0), and the terms add up.
                let t = info.reward;
                assert!(r.reward.is_finite() && r.reward == t.total);
                assert!((0.0..=1.0).contains(&(t.total - t.finish)), "{t:?}");
                assert!(t.finish >= 0.0, "{t:?}");
                assert!(
                    (t.cadence + t.power + t.shift + t.force + t.stall + t.finish - t.total).abs() < 1e-12,
                    "{t:?}"
                );
                assert!(info.speed_mps >= 0.0 && info.speed_mps.is_finite());
                assert!((0.0..=1.0).contains(&info.force_fraction));
                for k in 0..obs.len() {
                    assert!(
                        obs[k] >= low[k] && obs[k] <= high[k],
                        "obs[{k}] = {} outside [{}, {}]",
                        obs[k],
                        low[k],
                        high[k]
                    );
                }
                if r.terminated || r.truncated {
                    *ends.entry(info.end_reason.unwrap()).or_insert(0usize) += 1;
                    let stats = e.episode_stats().unwrap();
                    assert_eq!(stats.length(), info.steps);
                    assert!(
                        (stats.episode_return() - episode_return).abs() < 1e-9 * (1.0 + episode_return),
                        "{} vs {episode_return}",
                        stats.episode_return()
                    );
                    break;
                }
            }
        }
    }
    eprintln!("soak: {total} steps in {:.2?}, ends {ends:?}", started.elapsed());
    assert_eq!(ends.len(), 3, "every end reason occurs: {ends:?}");
}

// ---------------------------------------------------------------------------
// Tasks v1
// ---------------------------------------------------------------------------

/// The thesis baseline of each task (fuzzy force and shift controllers).
fn baseline_for(task: Task) -> PolicyConfig {
    match task {
        Task::Ride => PolicyConfig::fuzzy_both(),
        Task::Shift => PolicyConfig::fuzzy_shift(),
        Task::Cadence => PolicyConfig::FuzzyForce {},
    }
}

/// Runs one episode of `env` from `reset(seed, opts)` for at most
/// `max_steps` steps, choosing each action from the env (its observation);
/// returns every step's info.
fn run_episode(
    env: &mut Env,
    seed: Option<u64>,
    opts: &ResetOptions,
    max_steps: usize,
    mut act: impl FnMut(&Env) -> Vec<f64>,
) -> Vec<StepInfo> {
    env.reset(seed, opts).unwrap();
    let mut infos = Vec::new();
    for _ in 0..max_steps {
        let a = act(env);
        let r = env.step(&a).unwrap();
        let info = *env.info().unwrap();
        assert_eq!(r.reward, info.reward.total);
        infos.push(info);
        if r.terminated || r.truncated {
            break;
        }
    }
    infos
}

/// One episode of `task`'s thesis baseline (env `max_force_change = 1`, the
/// scale the fuzzy controllers were tuned on) from `seed`; returns its infos.
fn baseline_episode(mut cfg: EnvConfig, seed: u64, opts: &ResetOptions) -> (Env, Vec<StepInfo>) {
    cfg.max_force_change = 1.0;
    let mut env = Env::new(cfg.clone()).unwrap();
    let mut pol = Policy::new(baseline_for(cfg.task), &cfg, 1).unwrap();
    let infos = run_episode(&mut env, Some(seed), opts, usize::MAX, |e| {
        pol.predict(&e.observation().unwrap()).unwrap()
    });
    (env, infos)
}

/// The slice that asks for `action` in `cfg`'s task and mode.
fn encoded(cfg: &EnvConfig, action: Action) -> Vec<f64> {
    let mut out = vec![0.0; cfg.action_dim()];
    encode_action_into(cfg, &action, &mut out).unwrap();
    out
}

#[test]
fn rewards_lie_in_the_unit_interval_and_stalling_never_pays() {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let mut stalls = std::collections::HashMap::new();
    let mut steps = 0usize;
    for task in ALL_TASKS {
        for seed in 0..10u64 {
            let mut cfg = EnvConfig {
                task,
                action_mode: ALL_MODES[rng.random_range(0..3)],
                normalize: rng.random(),
                lookahead_m: (0..rng.random_range(0..3))
                    .map(|_| rng.random_range(0.0..300.0))
                    .collect(),
                max_force_change: rng.random_range(0.05..=1.0),
                ..EnvConfig::for_task(task)
            };
            if task == Task::Shift && rng.random::<f64>() < 0.3 {
                cfg.rider_model = RiderModel::FuzzyForce;
            }
            let mut e = Env::new(cfg.clone()).unwrap();
            // How the episode is ridden: 0 random, 1 giving up at once (no
            // force; in Shift the hardest gear), 2 random then giving up
            // after 30 s, 3 random over the whole action space.
            let style = seed % 4;
            let give_up = encoded(
                &cfg,
                match task {
                    Task::Shift => Action {
                        force_change: 0.0,
                        shift: 2,
                    },
                    _ => Action {
                        force_change: -1.0,
                        shift: 0,
                    },
                },
            );
            let mut k = 0;
            let mut act_rng = ChaCha8Rng::seed_from_u64(seed);
            let infos = run_episode(&mut e, Some(seed), &no_options(), usize::MAX, |e| {
                k += 1;
                match style {
                    1 => give_up.clone(),
                    2 if k > 300 => give_up.clone(),
                    3 => e
                        .action_layout()
                        .components
                        .iter()
                        .map(|c| match *c {
                            ActionComponent::Continuous { low, high, .. } => act_rng.random_range(low..=high),
                            ActionComponent::Discrete { n, .. } => f64::from(act_rng.random_range(0..n)),
                        })
                        .collect(),
                    _ => random_action(e, &mut act_rng),
                }
            });
            steps += infos.len();
            let mut total = 0.0;
            for i in &infos {
                let t = i.reward;
                let step = t.total - t.finish;
                assert!((0.0..=1.0).contains(&step), "{task:?} seed {seed}: {t:?}");
                assert!(t.cadence >= 0.0 && t.power >= 0.0 && t.shift <= 0.0 && t.force <= 0.0);
                assert!(t.finish >= 0.0 && t.stall == 0.0, "{t:?}");
                let sum = t.cadence + t.power + t.shift + t.force + t.stall + t.finish;
                assert!((sum - t.total).abs() < 1e-12, "{t:?}");
                if task == Task::Shift {
                    assert_eq!(t.force, 0.0, "the Shift agent pays no force cost");
                }
                total += t.total;
            }
            let last = infos.last().unwrap();
            assert!((e.episode_stats().unwrap().episode_return() - total).abs() < 1e-9);
            if last.end_reason == Some(EndReason::Stalled) {
                *stalls.entry(task).or_insert(0) += 1;
                let (_, base) = baseline_episode(EnvConfig::for_task(task), seed, &no_options());
                let base_return: f64 = base.iter().map(|i| i.reward.total).sum();
                eprintln!(
                    "{task:?} seed {seed} style {style}: stalled after {} steps, return {total:.1}; \
                     baseline {:?} after {} steps, return {base_return:.1}",
                    infos.len(),
                    base.last().unwrap().end_reason,
                    base.len()
                );
                assert!(
                    total < base_return,
                    "{task:?} seed {seed}: the stalled episode's return {total} is not below the baseline's {base_return}"
                );
            }
        }
    }
    eprintln!("{steps} steps, stalls {stalls:?}");
    for task in ALL_TASKS {
        assert!(
            stalls.get(&task).copied().unwrap_or(0) >= 2,
            "{task:?}: too few stalls to check ({stalls:?})"
        );
    }
}

#[test]
fn course_end_credits_the_steps_left_at_the_mean_reward() {
    let short = ResetOptions::from_json(
        r#"{"course": {"kind": "profile", "points": [[0, 0], [200, 0]]}, "initial_speed_mps": 6}"#,
    )
    .unwrap();
    // Fixed actions, or the task's baseline (at max_force_change 1, its
    // tuning), whose rides earn a clearly positive reward.
    for (task, max_steps, action) in [
        (Task::Ride, Some(DEFAULT_MAX_EPISODE_STEPS), Some(vec![0.0, 2.0])),
        (Task::Ride, Some(1000), Some(vec![0.3, 2.0])),
        (Task::Ride, Some(DEFAULT_MAX_EPISODE_STEPS), None),
        (Task::Cadence, Some(DEFAULT_MAX_EPISODE_STEPS), None),
        (Task::Shift, Some(DEFAULT_MAX_EPISODE_STEPS), None),
        (Task::Cadence, Some(500), None),
        (Task::Ride, None, Some(vec![0.0, 2.0])),
    ] {
        let mut cfg = EnvConfig::for_task(task);
        cfg.episode.max_episode_steps = max_steps;
        if action.is_none() {
            cfg.max_force_change = 1.0;
        }
        let mut e = Env::new(cfg.clone()).unwrap();
        let mut pol = Policy::new(baseline_for(task), &cfg, 1).unwrap();
        let infos = run_episode(&mut e, Some(4), &short, 100_000, |e| match &action {
            Some(a) => a.clone(),
            None => pol.predict(&e.observation().unwrap()).unwrap(),
        });
        let n = infos.len();
        let last = infos.last().unwrap();
        assert_eq!(last.end_reason, Some(EndReason::CourseEnd), "{task:?}");
        assert!(
            last.distance_m >= 200.0 && (20..2000).contains(&n),
            "{task:?} {n}"
        );
        assert!(infos[..n - 1].iter().all(|i| i.reward.finish == 0.0));
        // The return before the credit: every step's reward, the last one's
        // without its credit.
        let before: f64 = infos.iter().map(|i| i.reward.total - i.reward.finish).sum();
        let finish = last.reward.finish;
        let sum: f64 = infos.iter().map(|i| i.reward.total).sum();
        let stats = e.episode_stats().unwrap();
        match max_steps {
            Some(m) => {
                let want = (m - n as u64) as f64 * (before / n as f64);
                eprintln!(
                    "{task:?} max {m} {}: {n} steps, return before {before:.3}, credit {finish:.3}",
                    if action.is_some() { "fixed" } else { "baseline" }
                );
                assert!(before > 1.0, "{task:?}: {before}");
                assert!((finish - want).abs() < 1e-9 * (1.0 + want), "{finish} vs {want}");
                // A finished ride's return is max_episode_steps × its mean reward.
                assert!((stats.episode_return() - m as f64 * before / n as f64).abs() < 1e-9 * m as f64);
            }
            None => assert_eq!(finish, 0.0, "no time limit: no credit"),
        }
        assert!((stats.episode_return() - sum).abs() < 1e-9 * (1.0 + sum));
        assert_eq!(stats.length(), n as u64);
        assert_eq!(stat(&e, "completion_time_s"), last.time_s);
        assert_eq!(stat(&e, "return"), stats.episode_return());
    }
    // A stall or the time limit earns no credit.
    let mut cfg = EnvConfig::for_task(Task::Ride);
    cfg.episode.max_episode_steps = Some(50);
    let mut e = Env::new(cfg).unwrap();
    let infos = run_episode(&mut e, Some(4), &short, 100_000, |_| vec![0.0, 2.0]);
    assert_eq!(infos.last().unwrap().end_reason, Some(EndReason::TimeLimit));
    assert!(infos.iter().all(|i| i.reward.finish == 0.0));
    assert!(stat(&e, "completion_time_s").is_nan());
}

/// Everything an episode gives, bit for bit: observations, rewards, infos,
/// and the final episode statistics.
type Trace = (Vec<Vec<u32>>, Vec<u64>, Vec<StepInfo>, Vec<u64>);

fn stats_bits(stats: &EpisodeStats) -> Vec<u64> {
    stats.values().iter().map(|x| x.to_bits()).collect()
}

/// Resets `env` with `seed` and `opts` and steps it with `actions` until the
/// episode ends.
fn trace(env: &mut Env, seed: u64, opts: &ResetOptions, actions: &[Vec<f64>]) -> Trace {
    env.reset(Some(seed), opts).unwrap();
    let mut t: Trace = (vec![bits32(&env.observation().unwrap())], vec![], vec![], vec![]);
    for a in actions {
        let r = env.step(a).unwrap();
        t.0.push(bits32(&env.observation().unwrap()));
        t.1.push(r.reward.to_bits());
        t.2.push(*env.info().unwrap());
        if r.terminated || r.truncated {
            break;
        }
    }
    t.3 = stats_bits(env.episode_stats().unwrap());
    t
}

fn bits32(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// A fixed action sequence of 2000 steps for `cfg`.
fn fixed_actions(cfg: &EnvConfig, seed: u64) -> Vec<Vec<f64>> {
    let e = Env::new(cfg.clone()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..2000).map(|_| random_action(&e, &mut rng)).collect()
}

#[test]
fn replay_options_replay_an_episode_bit_identically() {
    for task in [Task::Ride, Task::Cadence] {
        let mut cfg = EnvConfig::for_task(task);
        cfg.lookahead_m = vec![50.0];
        // Gusts and a drifting mean in every episode.
        cfg.randomization.wind.gust_sigma_mps = [0.5, 1.5];
        cfg.randomization.wind.drift_sigma_mps = [0.2, 1.0];
        let actions = fixed_actions(&cfg, 7);
        for seed in [3u64, 21] {
            let mut original = Env::new(cfg.clone()).unwrap();
            original.reset(Some(seed), &no_options()).unwrap();
            let options = original.replay_options().unwrap();
            let scenario = original.scenario().unwrap().clone();
            assert!(scenario.random_course && scenario.wind.gust_sigma_mps >= 0.5);
            assert!(matches!(options.course, Some(CourseSpec::Profile { .. })));
            let want = trace(&mut original, seed, &no_options(), &actions);
            assert!(want.2.len() > 100, "{task:?}: {} steps", want.2.len());
            // The options taken after the episode are the same as right after its reset.
            assert_eq!(original.replay_options().unwrap(), options);
            // Through JSON too (what Python passes).
            let json = serde_json::to_string(&options).unwrap();
            let options = ResetOptions::from_json(&json).unwrap();
            let mut fresh = Env::new(cfg.clone()).unwrap();
            let got = trace(&mut fresh, seed, &options, &actions);
            assert!(want == got, "{task:?} seed {seed}: the replay differs");
            let replayed = fresh.scenario().unwrap();
            assert!(!replayed.random_course);
            assert_eq!(
                (
                    &replayed.wind,
                    replayed.rider_mass_kg,
                    replayed.target_cadence_rpm,
                    replayed.initial_gear
                ),
                (
                    &scenario.wind,
                    scenario.rider_mass_kg,
                    scenario.target_cadence_rpm,
                    scenario.initial_gear
                )
            );
            // Another seed with the same options: the same scenario but
            // another gust stream, so another episode.
            let other = trace(&mut fresh, seed + 1000, &options, &actions);
            assert!(other.0 != want.0, "the wind's stream follows the seed");
        }
    }

    // Through Batch::reset_each: two scenarios (replay options of two
    // seeds) and a random episode in one batch, each bit-identical to its
    // single env.
    let mut cfg = EnvConfig::for_task(Task::Ride);
    cfg.randomization.wind.gust_sigma_mps = [0.5, 1.5];
    let replay = |seed: u64| {
        let mut e = Env::new(cfg.clone()).unwrap();
        e.reset(Some(seed), &no_options()).unwrap();
        e.replay_options().unwrap()
    };
    let (a, b) = (replay(5), replay(6));
    assert_ne!(a, b);
    let seeds = [5u64, 6, 6, 77];
    let options = [a.clone(), b.clone(), a.clone(), no_options()];
    let n = seeds.len();
    let actions = fixed_actions(&cfg, 8);
    let mut singles: Vec<Env> = Vec::new();
    let mut wants: Vec<Trace> = Vec::new();
    for i in 0..n {
        let mut e = Env::new(cfg.clone()).unwrap();
        // Env 0 and 1 replay their seeds' own episodes, env 2 scenario a with
        // seed 6's stream, env 3 a random episode.
        let want = trace(&mut e, seeds[i], &options[i], &actions);
        if i < 2 {
            let mut plain = Env::new(cfg.clone()).unwrap();
            assert!(
                trace(&mut plain, seeds[i], &no_options(), &actions) == want,
                "env {i}: the replay differs from the original"
            );
        }
        e.reset(Some(seeds[i]), &options[i]).unwrap();
        singles.push(e);
        wants.push(want);
    }
    let mut batch = Batch::new(cfg.clone(), n, 2, AutoresetMode::NextStep).unwrap();
    let seed_opts: Vec<Option<u64>> = seeds.iter().map(|&s| Some(s)).collect();
    batch.reset_each(&seed_opts, &options).unwrap();
    let (od, ad) = (batch.observation_dim(), batch.action_dim());
    let mut obs = vec![0.0f32; n * od];
    let (mut rew, mut term, mut trunc) = (vec![0.0; n], vec![false; n], vec![false; n]);
    batch.write_observations(&mut obs).unwrap();
    for i in 0..n {
        assert_eq!(
            bits32(&obs[i * od..(i + 1) * od]),
            wants[i].0[0],
            "env {i} after reset"
        );
        assert_eq!(
            batch.replay_options(i).unwrap(),
            singles[i].replay_options().unwrap()
        );
    }
    let mut done = vec![false; n];
    for (t, a) in actions.iter().enumerate() {
        let flat: Vec<f64> = (0..n).flat_map(|_| a.iter().copied()).collect();
        assert_eq!(flat.len(), n * ad);
        batch
            .step(&flat, &mut obs, &mut rew, &mut term, &mut trunc)
            .unwrap();
        let (stats, _) = batch.episode_stats();
        let k = EpisodeStats::KEYS.len();
        for i in 0..n {
            if done[i] {
                continue;
            }
            let w = &wants[i];
            assert_eq!(bits32(&obs[i * od..(i + 1) * od]), w.0[t + 1], "env {i} step {t}");
            assert_eq!(rew[i].to_bits(), w.1[t], "env {i} step {t}");
            assert_eq!(batch.info(i).unwrap(), &w.2[t], "env {i} step {t}");
            if term[i] || trunc[i] {
                assert_eq!(t + 1, w.2.len(), "env {i} ends when its single env does");
                let row: Vec<u64> = stats[i * k..(i + 1) * k].iter().map(|x| x.to_bits()).collect();
                assert_eq!(row, w.3, "env {i}: episode stats");
                done[i] = true;
            }
        }
        if done.iter().all(|d| *d) {
            break;
        }
    }
    // Envs that ran the whole 2000 steps: their stats so far.
    let (stats, _) = batch.episode_stats();
    let k = EpisodeStats::KEYS.len();
    for i in 0..n {
        if !done[i] {
            assert_eq!(wants[i].2.len(), actions.len());
            let row: Vec<u64> = stats[i * k..(i + 1) * k].iter().map(|x| x.to_bits()).collect();
            assert_eq!(row, wants[i].3, "env {i}: episode stats so far");
        }
    }
}

/// The model the env's reset builds for `scenario` (env-core/src/env/mod.rs).
fn scenario_model(cfg: &EnvConfig, s: &EpisodeScenario) -> (Model, Drivetrain) {
    let bike = BikeSpec::preset(s.preset).build().unwrap();
    let rider = Rider::new(s.rider_mass_kg).unwrap();
    let spec = DrivetrainSpec {
        front_teeth: s.front_teeth,
        gear: 1,
        ..cfg.drivetrain.clone()
    };
    let (drivetrain, _) = spec.build().unwrap();
    let model = Model::new(&bike, &rider, &drivetrain, cfg.sim.cadence_filter_tau_s);
    (model, drivetrain)
}

/// The PID baseline's mean |cadence error| over one episode of `env` (reset).
fn pid_mean_abs_error(env: &mut Env, pol: &mut Policy) -> (f64, Option<EndReason>) {
    pol.reset();
    let (mut errors, mut n) = (0.0, 0u32);
    loop {
        let a = pol.predict(&env.observation().unwrap()).unwrap();
        let r = env.step(&a).unwrap();
        errors += env.info().unwrap().cadence_error_rpm.abs();
        n += 1;
        if r.terminated || r.truncated {
            let mean = errors / f64::from(n);
            assert!((mean - stat(env, "mean_abs_cadence_error_rpm")).abs() < 1e-9);
            return (mean, env.info().unwrap().end_reason);
        }
    }
}

/// Whether every piece of `course` lies in `window` (to the rounding of
/// recovering the grades from the profile's points).
fn course_within(course: &velogym_core::course::Course, window: &reachable::GradeWindow) -> bool {
    reachable::course_pieces(course)
        .iter()
        .all(|&(_, g)| g >= window.low - 1e-9 && g <= window.high + 1e-9)
}

/// The Cadence task's gear and random course (v1): the gear whose grade
/// window (env-core/src/env/reachable.rs) is the widest that holds the
/// flat, and the course's grades clamped into it; then the PID baseline
/// (max_force_change 1, its tuning) holds the target closely.
///
/// Measured on seeds 0..50: the PID's mean |error| is 0.70 rpm on average
/// over the 49 seeds with a flat-holding gear (worst seed 1.72 rpm, seed
/// 28); 49 of the unclamped courses leave the window. Seed 6 has no gear
/// that holds the flat (a likely tailwind of 5 m/s): its gear is the one
/// whose window comes nearest it (see
/// `cadence_course_is_kept_reachable_when_no_gear_holds_the_flat`).
#[test]
fn cadence_courses_keep_the_target_reachable() {
    let cfg = EnvConfig {
        max_force_change: 1.0,
        ..EnvConfig::for_task(Task::Cadence)
    };
    let mut e = Env::new(cfg.clone()).unwrap();
    let mut pol = Policy::new(PolicyConfig::pid(), &cfg, 1).unwrap();
    let (mut clamped, mut no_flat, mut per_seed) = (0, Vec::new(), Vec::new());
    for seed in 0..50u64 {
        e.reset(Some(seed), &no_options()).unwrap();
        let s = e.scenario().unwrap().clone();
        assert!(s.random_course);
        let (model, drivetrain) = scenario_model(&cfg, &s);
        let target = s.target_cadence_rpm;
        let Some((gear, best)) = reachable::reachable_gear(&model, &drivetrain, target, 1.0, &s.wind, None)
        else {
            no_flat.push(seed);
            continue;
        };
        let window = reachable::grade_window(&model, drivetrain.ratio(s.initial_gear), target, 1.0, &s.wind)
            .unwrap_or_else(|| panic!("seed {seed}: no window in gear {}", s.initial_gear));
        assert_eq!((s.initial_gear, window), (gear, best), "seed {seed}");
        let course = e.ride().unwrap().course();
        assert!(!reachable::course_pieces(course).is_empty());
        assert!(
            course_within(course, &window),
            "seed {seed}: grades {:?} outside {window:?}",
            reachable::course_pieces(course)
        );
        // The same seed's unclamped course leaves the window on most seeds:
        // the clamp is what keeps it inside.
        let free = random_profile(&cfg.randomization.course, s.course_seed);
        if !course_within(
            &velogym_core::course::Course::from_profile(&free).unwrap(),
            &window,
        ) {
            clamped += 1;
        }
        let (mean, end) = pid_mean_abs_error(&mut e, &mut pol);
        assert_ne!(end, Some(EndReason::Stalled), "seed {seed}");
        assert!(mean < 4.0, "seed {seed}: PID mean |error| {mean} rpm");
        per_seed.push(mean);
    }
    let mean = per_seed.iter().sum::<f64>() / per_seed.len() as f64;
    eprintln!(
        "PID on {} Cadence courses: mean |error| {mean:.3} rpm, worst {:.3}; {clamped} needed the clamp; \
         no flat-holding gear on seeds {no_flat:?}",
        per_seed.len(),
        per_seed.iter().copied().fold(0.0, f64::max)
    );
    assert!(
        no_flat.len() <= 2,
        "seeds without a flat-holding gear: {no_flat:?}"
    );
    assert!(
        clamped >= 25,
        "the check is vacuous: only {clamped} courses were clamped"
    );
    // Measured 0.70 rpm; the bound leaves a factor 2.
    assert!(mean < 1.5, "mean |cadence error| {mean} rpm");
}

/// When no gear's window contains the flat grade 0 (seed 6 of the default
/// Cadence task: a tailwind of 1.5 m/s with gusts σ 1.15 and drift σ 0.59,
/// target 72 rpm, 32-tooth chainring, racing bike: every gear's window
/// starts above 0, gear 8's at [0.00004, 0.044]), the gear whose window
/// comes nearest the flat is chosen and the course is still kept inside it.
#[test]
fn cadence_course_is_kept_reachable_when_no_gear_holds_the_flat() {
    let cfg = EnvConfig {
        max_force_change: 1.0,
        ..EnvConfig::for_task(Task::Cadence)
    };
    let mut e = Env::new(cfg.clone()).unwrap();
    e.reset(Some(6), &no_options()).unwrap();
    let s = e.scenario().unwrap().clone();
    let (model, drivetrain) = scenario_model(&cfg, &s);
    let target = s.target_cadence_rpm;
    let windows: Vec<_> = (1..=drivetrain.gear_count())
        .map(|g| reachable::grade_window(&model, drivetrain.ratio(g), target, 1.0, &s.wind))
        .collect();
    assert!(windows.iter().all(Option::is_some), "{windows:?}");
    let window = windows[s.initial_gear - 1].unwrap();
    let within = course_within(e.ride().unwrap().course(), &window);
    let pieces = reachable::course_pieces(e.ride().unwrap().course());
    let mut pol = Policy::new(PolicyConfig::pid(), &cfg, 1).unwrap();
    let (mean, end) = pid_mean_abs_error(&mut e, &mut pol);
    eprintln!(
        "seed 6, gear {}: PID mean |error| {mean:.2} rpm, {end:?}",
        s.initial_gear
    );
    assert!(
        within,
        "gear {}: grades {:?} outside its window {window:?}",
        s.initial_gear, pieces
    );
}

#[test]
fn episode_stats_match_the_steps() {
    let seed = 12;
    // The fuzzy baseline (it shifts) and a random policy, in Ride and Shift.
    let mut runs: Vec<(EnvConfig, Env, Vec<StepInfo>)> = Vec::new();
    for task in [Task::Ride, Task::Shift] {
        let cfg = EnvConfig::for_task(task);
        let (e, infos) = baseline_episode(cfg.clone(), seed, &no_options());
        runs.push((e.config().clone(), e, infos));
        let mut e = Env::new(cfg.clone()).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let infos = run_episode(&mut e, Some(seed), &no_options(), usize::MAX, |e| {
            let mut a = random_action(e, &mut rng);
            // Shift often (chatter) and push the force up (saturation).
            if let Some(ActionComponent::Discrete { n, .. }) = e.action_layout().components.last() {
                if rng.random::<f64>() < 0.3 {
                    *a.last_mut().unwrap() = f64::from(rng.random_range(0..*n));
                }
            }
            if task == Task::Ride {
                a[0] = a[0].abs();
            }
            a
        });
        runs.push((cfg, e, infos));
    }
    // Giving up (no force, no shifts): a stall.
    let cfg = EnvConfig::for_task(Task::Ride);
    let mut e = Env::new(cfg.clone()).unwrap();
    let infos = run_episode(&mut e, Some(seed), &no_options(), usize::MAX, |_| vec![-1.0, 2.0]);
    assert_eq!(infos.last().unwrap().end_reason, Some(EndReason::Stalled));
    runs.push((cfg, e, infos));
    for (cfg, e, infos) in &runs {
        let task = cfg.task;
        let dt = cfg.sim.control_period_s;
        let n = infos.len() as f64;
        let last = infos.last().unwrap();
        let errors: Vec<f64> = infos.iter().map(|i| i.cadence_error_rpm.abs()).collect();
        let shift_times: Vec<f64> = infos
            .iter()
            .filter(|i| i.shifted_gears != 0)
            .map(|i| i.time_s)
            .collect();
        let chatter = shift_times.windows(2).filter(|w| w[1] - w[0] < 1.0).count();
        let ceiling = if task.controls_force() {
            1.0
        } else {
            cfg.rider_model.force_cap()
        };
        let full = infos.iter().filter(|i| i.force_fraction >= ceiling).count();
        let power: f64 = infos.iter().map(|i| i.rider_power_w).sum();
        let energy: f64 = infos.iter().map(|i| i.rider_power_w * dt).sum();
        let end = last.end_reason.unwrap();
        let want = [
            ("return", infos.iter().map(|i| i.reward.total).sum::<f64>()),
            ("length", n),
            ("duration_s", last.time_s),
            ("distance_m", last.distance_m),
            ("mean_abs_cadence_error_rpm", errors.iter().sum::<f64>() / n),
            (
                "rms_cadence_error_rpm",
                (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt(),
            ),
            (
                "within_5rpm_fraction",
                errors.iter().filter(|e| **e <= 5.0).count() as f64 / n,
            ),
            ("shifts", shift_times.len() as f64),
            ("shifts_per_min", shift_times.len() as f64 / (last.time_s / 60.0)),
            ("chatter_shifts", chatter as f64),
            ("full_force_fraction", full as f64 / n),
            ("mean_rider_power_w", power / n),
            ("energy_j", energy),
            (
                "completion_time_s",
                if end == EndReason::CourseEnd {
                    last.time_s
                } else {
                    f64::NAN
                },
            ),
            ("stalled", f64::from(u8::from(end == EndReason::Stalled))),
        ];
        let values = e.episode_stats().unwrap().values();
        assert_eq!(values.len(), EpisodeStats::KEYS.len());
        for (key, w) in want {
            let got = stat(e, key);
            assert_eq!(
                got.to_bits(),
                values[EpisodeStats::KEYS.iter().position(|k| *k == key).unwrap()].to_bits()
            );
            assert!(
                (got.is_nan() && w.is_nan()) || (got - w).abs() <= 1e-9 * (1.0 + w.abs()),
                "{task:?} {key}: {got} vs {w}"
            );
        }
        let flags = ["stalled", "fail_cadence", "fail_chatter", "fail_force_saturated"];
        let any = flags.iter().any(|f| stat(e, f) == 1.0);
        assert_eq!(stat(e, "fail_any"), f64::from(u8::from(any)));
        eprintln!(
            "{task:?} {} steps, {end:?}: shifts {}, chatter {chatter}, full force {full}, mean |error| {:.2}",
            infos.len(),
            shift_times.len(),
            stat(e, "mean_abs_cadence_error_rpm")
        );
    }
    // The checks see shifts, chatter and full force somewhere.
    let total = |key: &str| runs.iter().map(|(_, e, _)| stat(e, key)).sum::<f64>();
    assert!(total("shifts") > 0.0 && total("chatter_shifts") > 0.0);
    assert!(total("full_force_fraction") > 0.0);
    assert!(total("stalled") >= 1.0 && total("completion_time_s").is_nan());
    assert!(runs.iter().any(|(_, e, _)| stat(e, "completion_time_s") > 0.0));
}

#[test]
fn tampered_rides_in_a_saved_env_are_rejected_with_the_field() {
    let mut e = Env::new(EnvConfig::for_task(Task::Ride)).unwrap();
    e.reset(Some(3), &ResetOptions::default()).unwrap();
    let good: serde_json::Value = serde_json::from_str(&e.to_json().unwrap()).unwrap();
    let tamper = |path: &[&str], v: serde_json::Value| {
        let mut s = good.clone();
        let mut at = &mut s;
        for k in path {
            at = &mut at[*k];
        }
        *at = v;
        Env::from_json(&s.to_string()).unwrap_err().to_string()
    };
    let ride = ["episode", "ride"];
    let err = tamper(
        &[&ride[..], &["substeps"]].concat(),
        serde_json::json!(10u64.pow(19)),
    );
    assert!(err.contains("ride.substeps = 1e19 is outside"), "{err}");
    let err = tamper(&[&ride[..], &["substeps"]].concat(), serde_json::json!(20));
    assert!(err.contains("env state ride.substeps = 20"), "{err}");
    let err = tamper(&[&ride[..], &["gear"]].concat(), serde_json::json!(99));
    assert!(err.contains("ride.gear = 99"), "{err}");
    let err = tamper(
        &[&ride[..], &["model", "total_mass_kg"]].concat(),
        serde_json::json!(1e308),
    );
    assert!(err.contains("ride.model.total_mass_kg = 1e308"), "{err}");
    let err = tamper(
        &[&ride[..], &["state", "speed_mps"]].concat(),
        serde_json::json!(-1.0),
    );
    assert!(err.contains("ride.state.speed_mps = -1"), "{err}");
    let err = tamper(&[&ride[..], &["time_s"]].concat(), serde_json::json!(5.0));
    assert!(err.contains("ride.time_s = 5"), "{err}");
    let err = tamper(
        &[&ride[..], &["wind", "gust_mps"]].concat(),
        serde_json::json!(1e300),
    );
    assert!(err.contains("wind.gust_mps"), "{err}");
    // Untampered, it still loads and continues.
    assert!(Env::from_json(&good.to_string()).is_ok());
}

#[test]
fn a_diverged_ride_is_a_typed_error_never_an_observation() {
    // A light rider with a parachute's drag at a 0.1 s step: explicit RK4
    // is unstable; whatever happens, no step may return a non-finite value.
    let mut cfg = EnvConfig::for_task(Task::Cadence);
    cfg.sim.physics_step_s = 0.1;
    cfg.sim.control_period_s = 0.1;
    cfg.sim.wind_step_s = 0.1;
    let mut e = Env::new(cfg).unwrap();
    e.reset(Some(0), &ResetOptions::default()).unwrap();
    for _ in 0..200 {
        match e.step(&[1.0]) {
            Ok(r) => {
                assert!(r.reward.is_finite());
                assert!(e.observation().unwrap().iter().all(|x| x.is_finite()));
                if r.terminated || r.truncated {
                    break;
                }
            }
            Err(EnvError::NonFinite { .. }) => {
                assert!(e.needs_reset());
                assert!(matches!(e.step(&[0.0]), Err(EnvError::NeedsReset(_))));
                break;
            }
            Err(other) => panic!("{other}"),
        }
    }
}

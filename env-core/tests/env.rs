//! Integration tests of the RL environment (`velogym_core::env`).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use velogym_core::bike::Preset;
use velogym_core::control::{FuzzyForceController, FuzzyShifter};
use velogym_core::course::CourseSpec;
use velogym_core::env::observation::{self, BASE_DIM};
use velogym_core::env::*;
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
    assert!(matches!(
        e.write_observation(&mut [0.0; 8]),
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
            expected: 8,
            got: 3,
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
    let dec = |task, mode, a: &[f64]| env(task, mode).decode_action(a).unwrap();
    let act = |force_change, shift| Action { force_change, shift };
    assert_eq!(dec(Task::Ride, ActionMode::Native, &[0.3, 0.0]), act(0.3, -2));
    assert_eq!(
        dec(Task::Ride, ActionMode::Native, &[7.0, 4.0]),
        act(1.0, 2),
        "Box clipped"
    );
    assert_eq!(
        dec(Task::Ride, ActionMode::Box, &[-3.0, 0.25]),
        act(-1.0, 1),
        "round half away from zero"
    );
    assert_eq!(dec(Task::Ride, ActionMode::Box, &[0.0, -0.74]), act(0.0, -1));
    assert_eq!(dec(Task::Ride, ActionMode::Box, &[0.0, 9.0]), act(0.0, 2));
    assert_eq!(dec(Task::Shift, ActionMode::Box, &[-0.2]), act(0.0, 0));
    assert_eq!(dec(Task::Shift, ActionMode::Native, &[3.0]), act(0.0, 1));
    assert_eq!(
        dec(Task::Ride, ActionMode::MultiDiscrete, &[0.0, 2.0]),
        act(-1.0, 0)
    );
    assert_eq!(
        dec(Task::Ride, ActionMode::MultiDiscrete, &[10.0, 1.0]),
        act(0.0, -1)
    );
    assert_eq!(
        dec(Task::Cadence, ActionMode::MultiDiscrete, &[20.0]),
        act(1.0, 0)
    );
    assert!((dec(Task::Cadence, ActionMode::MultiDiscrete, &[13.0]).force_change - 0.3).abs() < 1e-15);
    let mut cfg = EnvConfig::for_task(Task::Cadence);
    cfg.max_force_change = 0.2;
    assert_eq!(Env::new(cfg).unwrap().decode_action(&[0.5]).unwrap(), act(0.1, 0));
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

#[test]
fn force_and_gear_saturate_and_costs_count_what_was_applied() {
    let mut e = env(Task::Ride, ActionMode::Native);
    let opts = ResetOptions {
        course: Some(CourseSpec::Constant { grade: 0.0 }),
        gear: Some(8),
        force_fraction: Some(0.9),
        ..no_options()
    };
    e.reset(Some(1), &opts).unwrap();
    e.step(&[1.0, 4.0]).unwrap();
    let i = *e.info().unwrap();
    assert_eq!((i.gear, i.shifted_gears), (8, 0), "saturated at the top gear");
    assert!((i.force_fraction - 1.0).abs() < 1e-15 && (i.force_change - 0.1).abs() < 1e-12);
    assert_eq!(i.reward.shift, 0.0);
    assert!((i.reward.force + 0.2 * 0.1).abs() < 1e-12);
    e.step(&[-1.0, 0.0]).unwrap();
    let i = *e.info().unwrap();
    assert_eq!((i.gear, i.shifted_gears), (6, -2));
    assert_eq!(i.force_fraction, 0.0);
    assert!((i.reward.shift + 0.2).abs() < 1e-12);
    assert!((i.reward.force + 0.2).abs() < 1e-12);
    let t = i.reward;
    assert_eq!(t.total, t.cadence + t.shift + t.force + t.power + t.stall);
    assert_eq!(t.power, -0.5, "no pedalling: full power cost");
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
    let i = e.info().unwrap();
    assert_eq!(i.end_reason, Some(EndReason::Stalled));
    assert_eq!(i.reward.stall, -100.0);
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

#[test]
fn observations_follow_the_layout_and_normalize_into_unit_bounds() {
    let mut cfg = EnvConfig {
        lookahead_m: vec![0.0, 100.0, 300.0],
        ..EnvConfig::default()
    };
    let raw_env = Env::new(cfg.clone()).unwrap();
    let layout = raw_env.observation_layout();
    assert_eq!(layout.len(), BASE_DIM + 3);
    assert_eq!(
        layout.names[..4],
        ["cadence_rpm", "cadence_rate_rpm_s", "speed_mps", "grade"]
    );
    assert_eq!(layout.names[8], "grade_ahead_1");
    assert_eq!(layout.units[1], "rpm/s");
    assert_eq!(layout.high[observation::GEAR], 8.0);
    assert!(layout
        .low
        .iter()
        .zip(&layout.high)
        .all(|(l, h)| l.is_finite() && h.is_finite() && l <= h));
    cfg.normalize = true;
    let mut norm = Env::new(cfg).unwrap();
    assert_eq!(norm.observation_layout().space_bounds().0, vec![-1.0; 11]);
    let mut raw = raw_env;
    let opts = ResetOptions::from_json(
        r#"{"course": {"kind": "profile", "points": [[0, 0], [50, 1], [250, -5], [2000, 20]]}}"#,
    )
    .unwrap();
    raw.reset(Some(4), &opts).unwrap();
    norm.reset(Some(4), &opts).unwrap();
    for _ in 0..300 {
        raw.step(&[0.02, 2.0]).unwrap();
        norm.step(&[0.02, 2.0]).unwrap();
        let (r, n) = (raw.observation().unwrap(), norm.observation().unwrap());
        for k in 0..r.len() {
            let (lo, hi) = (f64::from(layout.low[k]), f64::from(layout.high[k]));
            let expect = 2.0 * (f64::from(r[k]) - lo) / (hi - lo) - 1.0;
            assert!(
                (f64::from(n[k]) - expect).abs() < 1e-6,
                "{k}: {} vs {expect}",
                n[k]
            );
            assert!((-1.0..=1.0).contains(&n[k]));
        }
        // Look-ahead grades are the course's grade ahead of the rider.
        let ride = raw.ride().unwrap();
        let d = raw.info().unwrap().distance_m;
        assert_eq!(r[8], r[observation::GRADE]);
        assert_eq!(r[9], ride.course().grade(d + 100.0, 0.0) as f32);
        assert_eq!(r[10], ride.course().grade(d + 300.0, 0.0) as f32);
    }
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
        cfg.randomization.start_gear = if rng.random() {
            StartGear::Random
        } else {
            StartGear::NearestTarget
        };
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
            loop {
                let act = random_action(&e, &mut rng);
                let r = e.step(&act).unwrap();
                total += 1;
                e.write_observation(&mut obs).unwrap();
                let info = e.info().unwrap();
                assert!(r.reward.is_finite() && r.reward <= 0.0);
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
                    break;
                }
            }
        }
    }
    eprintln!("soak: {total} steps in {:.2?}, ends {ends:?}", started.elapsed());
    assert_eq!(ends.len(), 3, "every end reason occurs: {ends:?}");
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

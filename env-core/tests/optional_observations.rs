//! The optional observations, each off in every version and a policy's choice:
//! the error integral (`observe_error_integral`: `Σ e dt` of the episode's steps
//! within the band, clipped at its bound, reset with the episode) and the fine
//! error (`observe_fine_error`: `tanh(e / 2 rpm)`, after the integral when both
//! are on) and the power error (`observe_power_error`: `(P − P_target) /
//! P_target`, clipped, after both). Each is the last entry when on, and nothing
//! else of the ride changes.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use velogym_core::env::observation::{
    ERROR_INTEGRAL_BAND_RPM, ERROR_INTEGRAL_MAX, ERROR_INTEGRAL_NAME, FINE_ERROR_NAME, FINE_ERROR_SCALE_RPM,
    MAX_DIM, POWER_ERROR_BOUNDS, POWER_ERROR_NAME,
};
use velogym_core::env::{Action, Env, EnvConfig, ResetOptions, StepResult, Task};

fn env(json: &str) -> Env {
    Env::from_config_json(json).unwrap()
}

fn observation(env: &Env) -> Vec<f32> {
    let mut out = vec![0.0; env.observation_dim()];
    env.write_observation(&mut out).unwrap();
    out
}

/// Steps the env with the option (`on`) and the one without (`off`) alike; checks
/// that rewards, flags and every shared entry are equal; `on`'s result and observation.
fn step_both(on: &mut Env, off: &mut Env, action: Action) -> (StepResult, Vec<f32>) {
    let (a, b) = (on.step_action(action).unwrap(), off.step_action(action).unwrap());
    assert_eq!(
        (a.reward, a.terminated, a.truncated),
        (b.reward, b.terminated, b.truncated)
    );
    let (obs_on, obs_off) = (observation(on), observation(off));
    assert_eq!(
        obs_on[..obs_off.len()],
        obs_off[..],
        "the other entries are the same"
    );
    (a, obs_on)
}

/// A random shift of −1..1 with probability `p`, else none.
fn random_shift(rng: &mut ChaCha8Rng, p: f64) -> i64 {
    if rng.random_bool(p) {
        rng.random_range(-1..=1)
    } else {
        0
    }
}

#[test]
fn the_error_integral_is_off_in_every_version_and_the_last_entry_when_on() {
    for version in 1..=3 {
        for task in [Task::Cadence, Task::Shift, Task::Ride] {
            let config = EnvConfig::for_version(task, version);
            assert!(!config.observe_error_integral, "{task:?} v{version}");
        }
        let on = env(&format!(
            r#"{{"version": {version}, "observe_error_integral": true}}"#
        ));
        let off = env(&format!(r#"{{"version": {version}}}"#));
        assert_eq!(on.observation_dim(), off.observation_dim() + 1);
        let layout = on.observation_layout();
        assert_eq!(layout.names.last().unwrap(), ERROR_INTEGRAL_NAME);
        assert_eq!(
            layout.names[..layout.len() - 1],
            off.observation_layout().names[..]
        );
        assert_eq!(*layout.high.last().unwrap(), ERROR_INTEGRAL_MAX as f32);
        assert_eq!(*layout.low.last().unwrap(), -ERROR_INTEGRAL_MAX as f32);
    }
}

#[test]
fn it_sums_the_cadence_error_of_each_step_clipped_and_restarts_with_the_episode() {
    let mut on = env(r#"{"version": 3, "observe_error_integral": true}"#);
    let mut off = env(r#"{"version": 3}"#);
    let dt = on.config().sim.control_period_s;
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for episode in 0..4u64 {
        // Episode 3 rides a flat road in still air.
        let options = if episode == 3 {
            ResetOptions::from_json(
                r#"{"course": {"kind": "constant", "grade": 0.0}, "wind": {"mean_mps": 0.0},
                    "target_cadence_rpm": 90, "initial_speed_mps": 6, "gear": 4}"#,
            )
            .unwrap()
        } else {
            ResetOptions::default()
        };
        on.reset(Some(episode), &options).unwrap();
        off.reset(Some(episode), &options).unwrap();
        assert_eq!(
            *observation(&on).last().unwrap(),
            0.0,
            "a new episode starts at 0"
        );
        let (mut sum, mut clipped, mut outside) = (0.0f64, false, false);
        for _ in 0..3000 {
            // Episode 3 holds the cadence about 5 rpm below the target (within the
            // band, one sign) until the integral clips; the others ride at random.
            let e = on.info().unwrap().cadence_error_rpm;
            let push = if episode == 3 {
                (0.01 * (e - 5.0)).clamp(-0.1, 0.1)
            } else {
                rng.random_range(-0.1..=0.1)
            };
            let action = Action {
                force_change: push,
                shift: random_shift(&mut rng, 0.05),
            };
            let (a, obs_on) = step_both(&mut on, &mut off, action);
            let e = on.info().unwrap().cadence_error_rpm;
            if e.abs() <= ERROR_INTEGRAL_BAND_RPM {
                let raw = sum + e * dt;
                clipped |= raw.abs() > ERROR_INTEGRAL_MAX;
                sum = raw.clamp(-ERROR_INTEGRAL_MAX, ERROR_INTEGRAL_MAX);
            } else {
                outside = true;
            }
            assert_eq!(*obs_on.last().unwrap(), sum as f32);
            if a.terminated || a.truncated {
                break;
            }
        }
        match episode {
            0 => assert!(outside, "random force changes drive the error beyond the band"),
            3 => assert!(clipped, "a steady offset fills the integral up to its bound"),
            _ => {}
        }
    }
}

#[test]
fn the_fine_error_is_off_in_every_version_and_last_when_on() {
    for version in 1..=3 {
        for task in [Task::Cadence, Task::Shift, Task::Ride] {
            assert!(
                !EnvConfig::for_version(task, version).observe_fine_error,
                "{task:?} v{version}"
            );
        }
        let off = env(&format!(r#"{{"version": {version}}}"#));
        let both = env(&format!(
            r#"{{"version": {version}, "observe_error_integral": true, "observe_fine_error": true}}"#
        ));
        assert_eq!(both.observation_dim(), off.observation_dim() + 2);
        let names = both.observation_layout().names;
        assert_eq!(names[names.len() - 2..], [ERROR_INTEGRAL_NAME, FINE_ERROR_NAME]);
        assert_eq!(names[..names.len() - 2], off.observation_layout().names[..]);
        let layout = both.observation_layout();
        assert_eq!((layout.low.last(), layout.high.last()), (Some(&-1.0), Some(&1.0)));
    }
}

#[test]
fn it_is_the_cadence_error_through_tanh_and_changes_nothing_else() {
    for normalize in [false, true] {
        let json = |fine: bool| {
            format!(r#"{{"version": 3, "normalize": {normalize}, "observe_fine_error": {fine}}}"#)
        };
        let (mut on, mut off) = (env(&json(true)), env(&json(false)));
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut small, mut saturated) = (false, false);
        for episode in 0..3u64 {
            on.reset(Some(episode), &ResetOptions::default()).unwrap();
            off.reset(Some(episode), &ResetOptions::default()).unwrap();
            for _ in 0..2000 {
                let e = on.info().unwrap().cadence_error_rpm;
                let fine = *observation(&on).last().unwrap();
                assert_eq!(
                    fine,
                    (e / FINE_ERROR_SCALE_RPM).tanh() as f32,
                    "normalize {normalize}"
                );
                small |= e.abs() < 1.0 && e != 0.0;
                saturated |= fine.abs() > 0.999;
                // Hold the cadence near the target, with random pushes and shifts.
                let action = Action {
                    force_change: (0.01 * e + rng.random_range(-0.02..=0.02)).clamp(-0.1, 0.1),
                    shift: random_shift(&mut rng, 0.02),
                };
                let (a, _) = step_both(&mut on, &mut off, action);
                if a.terminated || a.truncated {
                    break;
                }
            }
        }
        assert!(
            small && saturated,
            "the rides cover errors under 1 rpm and beyond the lens"
        );
    }
}

#[test]
fn the_power_error_is_off_in_every_version_and_last_after_the_others() {
    for version in 1..=3 {
        for task in [Task::Cadence, Task::Shift, Task::Ride] {
            assert!(
                !EnvConfig::for_version(task, version).observe_power_error,
                "{task:?} v{version}"
            );
        }
        let off = env(&format!(r#"{{"version": {version}}}"#));
        let all = env(&format!(
            r#"{{"version": {version}, "observe_error_integral": true, "observe_fine_error": true,
                "observe_power_error": true}}"#
        ));
        assert_eq!(all.observation_dim(), off.observation_dim() + 3);
        let layout = all.observation_layout();
        let n = layout.len();
        assert_eq!(
            layout.names[n - 3..],
            [ERROR_INTEGRAL_NAME, FINE_ERROR_NAME, POWER_ERROR_NAME]
        );
        assert_eq!(layout.names[..n - 3], off.observation_layout().names[..]);
        assert_eq!([layout.low[n - 1], layout.high[n - 1]], POWER_ERROR_BOUNDS);
    }
}

#[test]
fn the_power_error_is_the_rider_power_against_the_target_and_changes_nothing_else() {
    let [lo, hi] = POWER_ERROR_BOUNDS;
    for normalize in [false, true] {
        let json =
            |on: bool| format!(r#"{{"version": 3, "normalize": {normalize}, "observe_power_error": {on}}}"#);
        let (mut on, mut off) = (env(&json(true)), env(&json(false)));
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        let (mut inside, mut above, mut none) = (false, false, false);
        for episode in 0..3u64 {
            on.reset(Some(episode), &ResetOptions::default()).unwrap();
            off.reset(Some(episode), &ResetOptions::default()).unwrap();
            let target = on.scenario().unwrap().target_power_w;
            for step in 0..2000 {
                let power = on.info().unwrap().rider_power_w;
                let seen = *observation(&on).last().unwrap();
                let expected = (((power - target) / target) as f32).clamp(lo, hi);
                assert_eq!(seen, expected, "normalize {normalize}");
                inside |= expected > lo && expected < hi && expected != 0.0;
                above |= expected == hi;
                none |= expected == lo;
                // Push the force up for a while, then let it fall to nothing.
                let push = if step % 600 < 300 { 0.1 } else { -0.1 };
                let action = Action {
                    force_change: push * rng.random_range(0.5..=1.0),
                    shift: random_shift(&mut rng, 0.02),
                };
                let (a, _) = step_both(&mut on, &mut off, action);
                if a.terminated || a.truncated {
                    break;
                }
            }
        }
        assert!(
            inside && above && none,
            "the rides cover no power, power near the target and beyond the bound"
        );
    }
}

#[test]
fn every_optional_entry_and_the_most_look_aheads_fit_the_largest_observation() {
    let ahead: Vec<String> = (0..64).map(|k| format!("{k}.0")).collect();
    let mut all = env(&format!(
        r#"{{"version": 3, "lookahead_m": [{}], "observe_error_integral": true,
            "observe_fine_error": true, "observe_power_error": true}}"#,
        ahead.join(", ")
    ));
    assert_eq!(all.observation_dim(), MAX_DIM);
    all.reset(Some(0), &ResetOptions::default()).unwrap();
    let obs = observation(&all);
    assert!(obs.iter().all(|x| x.is_finite()));
}

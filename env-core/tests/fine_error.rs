//! The optional fine cadence error (`observe_fine_error`): off in every
//! version, the last entry when on (after the error integral when both are
//! observed), `tanh(e / 2 rpm)` of the step's cadence error in raw and
//! normalized observations alike, and nothing else of the ride changed.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use velogym_core::env::observation::{ERROR_INTEGRAL_NAME, FINE_ERROR_NAME, FINE_ERROR_SCALE_RPM};
use velogym_core::env::{Action, Env, EnvConfig, ResetOptions, Task};

fn env(json: &str) -> Env {
    Env::from_config_json(json).unwrap()
}

fn observation(env: &Env) -> Vec<f32> {
    let mut out = vec![0.0; env.observation_dim()];
    env.write_observation(&mut out).unwrap();
    out
}

#[test]
fn it_is_off_in_every_version_and_the_last_entry_when_on() {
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
                    shift: if rng.random_bool(0.02) {
                        rng.random_range(-1..=1)
                    } else {
                        0
                    },
                };
                let (a, b) = (on.step_action(action).unwrap(), off.step_action(action).unwrap());
                assert_eq!(
                    (a.reward, a.terminated, a.truncated),
                    (b.reward, b.terminated, b.truncated)
                );
                let (obs_on, obs_off) = (observation(&on), observation(&off));
                assert_eq!(
                    obs_on[..obs_off.len()],
                    obs_off[..],
                    "the other entries are the same"
                );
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

//! The optional error-integral observation (`observe_error_integral`): off in
//! every version, the last entry when on, `Σ e dt` of the episode's steps within
//! the band, clipped at its bound, reset with the episode, and nothing else of
//! the ride changed.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use velogym_core::env::observation::{ERROR_INTEGRAL_BAND_RPM, ERROR_INTEGRAL_MAX, ERROR_INTEGRAL_NAME};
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
                shift: if rng.random_bool(0.05) {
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

//! The v3 tasks: v2 with a cadence quality that never goes flat and a power
//! share gated by the cadence quality. Their defaults, the reward terms of
//! real steps against the formula, and the ride a v2 reward paid for and v3
//! does not (pedalling at the target power where the cadence is lost).

use velogym_core::env::reward::{CadenceQuality, RewardConfig};
use velogym_core::env::{Action, Env, EnvConfig, ResetOptions, Task};

fn flat_options(target_cadence_rpm: f64) -> ResetOptions {
    ResetOptions::from_json(&format!(
        r#"{{"course": {{"kind": "constant", "grade": 0.0}}, "wind": {{"mean_mps": 0.0}},
            "target_cadence_rpm": {target_cadence_rpm}, "target_power_w": 150,
            "initial_speed_mps": 6, "gear": 4}}"#
    ))
    .unwrap()
}

#[test]
fn v3_is_v2_but_for_the_cadence_quality_and_the_power_gate() {
    for task in [Task::Cadence, Task::Shift, Task::Ride] {
        let v2 = EnvConfig::for_version(task, 2);
        let v3 = EnvConfig::for_version(task, 3);
        assert_eq!(v3.reward.cadence_quality, CadenceQuality::Exponential);
        assert_eq!(v3.reward.cadence_scale_rpm, 10.0);
        assert!(v3.reward.gate_power_by_cadence);
        let reverted = EnvConfig {
            version: 2,
            reward: RewardConfig {
                cadence_quality: v2.reward.cadence_quality,
                cadence_scale_rpm: v2.reward.cadence_scale_rpm,
                gate_power_by_cadence: v2.reward.gate_power_by_cadence,
                ..v3.reward
            },
            ..v3.clone()
        };
        assert_eq!(reverted, v2, "{task:?}");
        let text = format!(r#"{{"version": 3, "task": "{}"}}"#, task.name());
        assert_eq!(EnvConfig::from_json(&text).unwrap(), v3);
    }
    // A field given keeps its value; v1 and v2 keep theirs.
    let given = EnvConfig::from_json(
        r#"{"version": 3, "reward": {"cadence_quality": "linear", "gate_power_by_cadence": false}}"#,
    )
    .unwrap();
    assert_eq!(given.reward.cadence_quality, CadenceQuality::Linear);
    assert!(!given.reward.gate_power_by_cadence);
    assert_eq!(given.reward.cadence_scale_rpm, 10.0);
    for version in [1, 2] {
        let config = EnvConfig::for_version(Task::Ride, version);
        assert_eq!(config.reward.cadence_quality, CadenceQuality::Linear);
        assert_eq!(config.reward.cadence_scale_rpm, 20.0);
        assert!(!config.reward.gate_power_by_cadence);
    }
    let err = EnvConfig::from_json(r#"{"version": 3, "reward": {"cadence_quality": "cubic"}}"#)
        .unwrap_err()
        .to_string();
    assert!(err.contains("cadence_quality") && err.contains("linear"), "{err}");
    let err = EnvConfig::from_json(r#"{"version": 4}"#).unwrap_err().to_string();
    assert!(err.contains("version") && err.contains("1, 2 or 3"), "{err}");
}

#[test]
fn the_quality_terms_of_real_steps_follow_the_formula() {
    let mut env = Env::new(EnvConfig::for_version(Task::Ride, 3)).unwrap();
    // Off the target cadence (90 rpm at 6 m/s in gear 4 is not 110), with
    // the force changing, so both terms are away from their best.
    env.reset(Some(5), &flat_options(110.0)).unwrap();
    let mut checked = 0;
    for step in 0..300 {
        let force_change = if step % 50 < 25 { 0.3 } else { -0.3 };
        env.step_action(Action {
            force_change,
            shift: 0,
        })
        .unwrap();
        let info = *env.info().unwrap();
        let q_cadence = (-info.cadence_error_rpm.abs() / 10.0).exp();
        let q_power = 1.0 - ((info.rider_power_w - 150.0).abs() / 150.0).min(1.0);
        let cadence = q_cadence / 1.5;
        let power = 0.5 * q_power * q_cadence / 1.5;
        assert!((info.reward.cadence - cadence).abs() < 1e-12, "{step}: {info:?}");
        assert!((info.reward.power - power).abs() < 1e-12, "{step}: {info:?}");
        let sum = info.reward.cadence + info.reward.power + info.reward.force;
        assert!((info.reward.total - sum).abs() < 1e-12);
        checked += usize::from(info.cadence_error_rpm.abs() > 20.0);
    }
    // Some steps lie beyond v2's 20 rpm, where v2's quality is flat at 0.
    assert!(checked > 0);
}

#[test]
fn the_quality_falls_at_every_error_and_gates_the_power() {
    let exponential = CadenceQuality::Exponential;
    let mut previous = exponential.quality(0.0, 10.0);
    assert_eq!(previous, 1.0);
    for tenth in 1..=600 {
        let q = exponential.quality(f64::from(tenth) / 10.0, 10.0);
        assert!(q < previous && q > 0.0, "{tenth}");
        previous = q;
    }
    assert_eq!(exponential.quality(-10.0, 10.0), (-1.0f64).exp());
    // Linear (v1, v2) is flat beyond its scale: 25 and 40 rpm are both 0.
    assert_eq!(CadenceQuality::Linear.quality(25.0, 20.0), 0.0);
    assert_eq!(CadenceQuality::Linear.quality(40.0, 20.0), 0.0);
}

/// Mean reward per step of 200 steps (20 s) of a rider holding
/// `force_fraction` (about the target power's 150 W at 0.15) on a 7 % descent whose speed spins the cadence past
/// the target in the smallest cog.
fn descent_reward(version: u32, force_fraction: f64) -> (f64, f64) {
    let mut env = Env::new(EnvConfig::for_version(Task::Ride, version)).unwrap();
    let options = ResetOptions::from_json(
        r#"{"course": {"kind": "constant", "grade": -0.07}, "wind": {"mean_mps": 0.0},
            "target_cadence_rpm": 90, "target_power_w": 150,
            "initial_speed_mps": 14, "gear": 8}"#,
    )
    .unwrap();
    env.reset(Some(1), &options).unwrap();
    let (mut reward, mut error) = (0.0, 0.0);
    for step in 0..400 {
        let now = env.info().map_or(0.0, |i| i.force_fraction);
        let change = force_fraction - now;
        env.step_action(Action {
            force_change: change,
            shift: 0,
        })
        .unwrap();
        if step >= 200 {
            let info = env.info().unwrap();
            reward += info.reward.total;
            error += info.cadence_error_rpm.abs();
        }
    }
    (reward / 200.0, error / 200.0)
}

#[test]
fn pedalling_at_the_target_power_down_a_descent_no_longer_pays() {
    // Coasting (force 0) against pedalling at about the target power, which
    // spins the cadence further off the target.
    let (v2_coast, coast_error) = descent_reward(2, 0.0);
    let (v2_pedal, pedal_error) = descent_reward(2, 0.15);
    println!("v2: coast {v2_coast} ({coast_error} rpm), pedal {v2_pedal} ({pedal_error} rpm)");
    assert!(pedal_error > coast_error + 5.0, "{coast_error} {pedal_error}");
    assert!(coast_error > 20.0, "{coast_error}: v2's quality is flat here");
    assert!(
        v2_pedal > v2_coast,
        "v2 pays the pedalling: {v2_pedal} vs {v2_coast}"
    );
    let (v3_coast, _) = descent_reward(3, 0.0);
    let (v3_pedal, _) = descent_reward(3, 0.15);
    println!("v3: coast {v3_coast}, pedal {v3_pedal}");
    assert!(
        v3_coast > v3_pedal,
        "v3 pays the coasting: {v3_coast} vs {v3_pedal}"
    );
}

//! `reward.force_ceiling_cost`: 0 in every version, and when set, charged in the
//! `force` term on exactly the steps the agent holds the force at its ceiling,
//! nothing else of the ride changed; never in the Shift task; validated by name.

use velogym_core::env::{Action, Env, EnvConfig, ResetOptions, Task};

fn ride(cost: f64) -> Env {
    Env::from_config_json(&format!(
        r#"{{"version": 3, "reward": {{"force_ceiling_cost": {cost}}}}}"#
    ))
    .unwrap()
}

#[test]
fn it_is_zero_in_every_version() {
    for version in 1..=3 {
        for task in [Task::Cadence, Task::Shift, Task::Ride] {
            let reward = EnvConfig::for_version(task, version).reward;
            assert_eq!(reward.force_ceiling_cost, 0.0, "{task:?} v{version}");
        }
    }
}

#[test]
fn it_costs_each_step_at_full_force_and_changes_nothing_else() {
    let (mut on, mut off) = (ride(0.3), ride(0.0));
    let climb = ResetOptions::from_json(
        r#"{"course": {"kind": "constant", "grade": 0.04}, "wind": {"mean_mps": 0.0},
            "target_cadence_rpm": 90, "initial_speed_mps": 4, "gear": 3}"#,
    )
    .unwrap();
    on.reset(Some(1), &climb).unwrap();
    off.reset(Some(1), &climb).unwrap();
    let (mut full, mut below) = (0, 0);
    for k in 0..400 {
        // Up to full force and held there, then eased off and pushed again.
        let push = if (k / 100) % 2 == 0 { 0.1 } else { -0.05 };
        let action = Action {
            force_change: push,
            shift: 0,
        };
        let (a, b) = (on.step_action(action).unwrap(), off.step_action(action).unwrap());
        let (ia, ib) = (on.info().unwrap(), off.info().unwrap());
        assert_eq!(ia.force_fraction, ib.force_fraction);
        assert_eq!(ia.cadence_error_rpm, ib.cadence_error_rpm);
        assert_eq!((a.terminated, a.truncated), (b.terminated, b.truncated));
        if ia.force_fraction >= 1.0 {
            full += 1;
            assert!((a.reward - (b.reward - 0.3)).abs() < 1e-12, "step {k}");
            assert!((ia.reward.force - (ib.reward.force - 0.3)).abs() < 1e-12);
        } else {
            below += 1;
            assert_eq!(a.reward, b.reward, "step {k}");
        }
    }
    assert!(full > 50 && below > 50, "{full} {below}");
}

#[test]
fn the_shift_task_never_charges_it_and_a_bad_value_is_named() {
    let mut shift =
        Env::from_config_json(r#"{"version": 3, "task": "shift", "reward": {"force_ceiling_cost": 0.5}}"#)
            .unwrap();
    let mut plain = Env::from_config_json(r#"{"version": 3, "task": "shift"}"#).unwrap();
    shift.reset(Some(2), &ResetOptions::default()).unwrap();
    plain.reset(Some(2), &ResetOptions::default()).unwrap();
    for _ in 0..300 {
        let (a, b) = (shift.step(&[0.0]).unwrap(), plain.step(&[0.0]).unwrap());
        assert_eq!(a.reward, b.reward);
    }
    for bad in ["-1", "1e9", "NaN"] {
        let text = format!(r#"{{"version": 3, "reward": {{"force_ceiling_cost": {bad}}}}}"#);
        let err = Env::from_config_json(&text).map(|_| ()).unwrap_err().to_string();
        assert!(err.contains("reward.force_ceiling_cost"), "{bad}: {err}");
    }
}

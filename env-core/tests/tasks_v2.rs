//! The v2 tasks: their defaults, the shift history in the observation, the
//! costs of bursts, reversals and force changes, the minimum dwell and its
//! action masks, the constrained-RL cost, and their bad input.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use velogym_core::dynamics::Integrator;
use velogym_core::env::reward::CostMode;
use velogym_core::env::{Action, ActionMode, Env, EnvConfig, ResetOptions, Task};

fn env(json: &str) -> Env {
    Env::from_config_json(json).unwrap()
}

fn flat_ride(env: &mut Env) {
    let options = ResetOptions::from_json(
        r#"{"course": {"kind": "constant", "grade": 0.0}, "wind": {"mean_mps": 0.0},
            "target_cadence_rpm": 90, "initial_speed_mps": 6, "gear": 4}"#,
    )
    .unwrap();
    env.reset(Some(3), &options).unwrap();
}

fn index(env: &Env, name: &str) -> usize {
    env.observation_layout()
        .names
        .iter()
        .position(|n| n == name)
        .unwrap()
}

#[test]
fn v2_defaults_and_what_a_configuration_overrides() {
    let v2 = EnvConfig::from_json(r#"{"version": 2, "task": "ride"}"#).unwrap();
    assert_eq!(v2, EnvConfig::for_version(Task::Ride, 2));
    assert!(v2.observe_shift_history);
    assert_eq!(v2.lookahead_m, vec![10.0, 30.0, 60.0, 120.0]);
    assert_eq!(v2.reward.costs, CostMode::Absolute);
    assert_eq!((v2.reward.shift_cost, v2.reward.force_cost), (5.0, 1.0));
    assert_eq!(v2.sim.integrator, Integrator::FittedRk4);
    assert_eq!(v2.sim.physics_step_s, 0.02);
    assert_eq!(v2.observation_dim(), 9 + 2 + 4);
    // A field given keeps its value; the others take v2's defaults.
    let given = EnvConfig::from_json(
        r#"{"version": 2, "lookahead_m": [], "reward": {"shift_cost": 1}, "sim": {"physics_step_s": 0.01}}"#,
    )
    .unwrap();
    assert!(given.lookahead_m.is_empty());
    assert_eq!(given.reward.shift_cost, 1.0);
    assert_eq!(given.reward.reversal_cost, 10.0);
    assert_eq!(given.sim.physics_step_s, 0.01);
    assert_eq!(given.sim.integrator, Integrator::FittedRk4);
    // v1 is untouched.
    let v1 = EnvConfig::from_json("{}").unwrap();
    assert_eq!(v1, EnvConfig::default());
    assert_eq!(v1.observation_dim(), 9);
    // A config serialized and read back is the same.
    let text = serde_json::to_string(&v2).unwrap();
    assert_eq!(EnvConfig::from_json(&text).unwrap(), v2);
}

#[test]
fn bad_versions_dwells_and_masks_name_the_field() {
    let err = |json: &str| Env::from_config_json(json).unwrap_err().to_string();
    assert!(
        err(r#"{"version": 4}"#).contains("version = 4"),
        "{}",
        err(r#"{"version": 4}"#)
    );
    let e = err(r#"{"version": 2, "min_shift_interval_s": 61}"#);
    assert!(e.contains("min_shift_interval_s") && e.contains("[0, 60]"), "{e}");
    let e = err(r#"{"task": "cadence", "min_shift_interval_s": 1}"#);
    assert!(e.contains("min_shift_interval_s") && e.contains("cadence"), "{e}");
    let e = err(r#"{"version": 2, "reward": {"shift_costs": 1}}"#);
    assert!(e.contains("shift_costs"), "{e}");
    let e = err(r#"{"reward": {"shift_recency_cost": 10}}"#);
    assert!(e.contains("exceeds 1"), "{e}");
    let e = err(r#"{"version": 2, "reward": {"force_cost": 2000}}"#);
    assert!(e.contains("reward.force_cost") && e.contains("[0, 1000]"), "{e}");
    let cadence = env(r#"{"version": 2, "task": "cadence"}"#);
    assert!(cadence
        .action_mask_len()
        .unwrap_err()
        .to_string()
        .contains("action_masks"));
    let boxed = env(r#"{"version": 2, "action_mode": "box"}"#);
    assert!(boxed.action_mask_len().unwrap_err().to_string().contains("box"));
}

#[test]
fn the_observation_shows_the_time_since_the_last_shift_and_its_direction() {
    let mut e = env(r#"{"version": 2, "task": "ride"}"#);
    flat_ride(&mut e);
    let (clock, dir) = (index(&e, "time_since_shift_s"), index(&e, "last_shift_direction"));
    let obs = e.observation().unwrap();
    assert_eq!((obs[clock], obs[dir]), (10.0, 0.0));
    e.step_action(Action {
        force_change: 0.0,
        shift: 1,
    })
    .unwrap();
    let obs = e.observation().unwrap();
    assert_eq!((obs[clock], obs[dir]), (0.0, 1.0));
    for _ in 0..3 {
        e.step_action(Action::default()).unwrap();
    }
    let obs = e.observation().unwrap();
    assert!((obs[clock] - 0.3).abs() < 1e-6, "{}", obs[clock]);
    e.step_action(Action {
        force_change: 0.0,
        shift: -2,
    })
    .unwrap();
    assert_eq!(e.observation().unwrap()[dir], -1.0);
}

#[test]
fn bursts_and_reversals_cost_more_than_a_lone_shift() {
    let mut e = env(r#"{"version": 2, "task": "ride"}"#);
    flat_ride(&mut e);
    for _ in 0..150 {
        e.step_action(Action::default()).unwrap();
    }
    // The episode's first shift has no recency cost.
    e.step_action(Action {
        force_change: 0.0,
        shift: 1,
    })
    .unwrap();
    let first = e.info().unwrap().reward;
    assert_eq!(
        (first.shift, first.shift_recency, first.reversal),
        (-5.0, 0.0, 0.0)
    );
    for _ in 0..149 {
        e.step_action(Action::default()).unwrap();
    }
    e.step_action(Action {
        force_change: 0.0,
        shift: 1,
    })
    .unwrap();
    let lone = e.info().unwrap().reward;
    // 15 s after the previous one: the recency cost has decayed to 2 e^-7.5.
    assert_eq!(lone.shift, -5.0);
    assert!(
        (lone.shift_recency + 5.0 * 2.0 * (-7.5f64).exp()).abs() < 1e-9,
        "{lone:?}"
    );
    assert_eq!(lone.reversal, 0.0);
    assert_eq!(e.info().unwrap().cost, 0.0);
    e.step_action(Action::default()).unwrap();
    // Back down 0.2 s later: recency 2 e^-0.1 of the shift cost, a reversal, chatter.
    e.step_action(Action {
        force_change: 0.0,
        shift: -1,
    })
    .unwrap();
    let info = *e.info().unwrap();
    let recency = -5.0 * 2.0 * (-0.2f64 / 2.0).exp();
    assert!(
        (info.reward.shift_recency - recency).abs() < 1e-6,
        "{:?}",
        info.reward
    );
    assert_eq!(info.reward.reversal, -10.0);
    assert_eq!(info.cost, 2.0);
    let quality = info.reward.cadence + info.reward.power;
    let sum =
        quality + info.reward.shift + info.reward.shift_recency + info.reward.reversal + info.reward.force;
    assert!((info.reward.total - sum).abs() < 1e-12);
    // A force change costs its size.
    e.step_action(Action {
        force_change: 0.05,
        shift: 0,
    })
    .unwrap();
    assert!((e.info().unwrap().reward.force + 0.05).abs() < 1e-12);
}

#[test]
fn no_shift_lands_inside_the_dwell_and_the_masks_say_so() {
    let mut e = env(
        r#"{"version": 2, "task": "ride", "action_mode": "multi_discrete", "min_shift_interval_s": 1.5}"#,
    );
    assert_eq!(e.action_mask_len().unwrap(), 21 + 5);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut mask = vec![0i8; 26];
    e.reset(Some(11), &ResetOptions::default()).unwrap();
    let mut last_shift: Option<u64> = None;
    let (mut blocked, mut shifts) = (0, 0);
    for _ in 0..3000 {
        if e.needs_reset() {
            e.reset(None, &ResetOptions::default()).unwrap();
            last_shift = None;
        }
        e.write_action_mask(&mut mask).unwrap();
        let step = e.info().unwrap().steps + 1;
        let inside = last_shift.is_some_and(|k| ((step - k) as f64) * 0.1 < 1.5 - 1e-9);
        assert!(mask[..21].iter().all(|&m| m == 1));
        let allowed: Vec<i8> = mask[21..].to_vec();
        if inside {
            assert_eq!(allowed, [0, 0, 1, 0, 0]);
        } else {
            assert_eq!(allowed, [1; 5]);
        }
        let action = [rng.random_range(0..21) as f64, rng.random_range(0..5) as f64];
        e.step(&action).unwrap();
        let info = e.info().unwrap();
        if info.shifted_gears != 0 {
            assert!(!inside, "a shift inside the dwell at step {step}");
            last_shift = Some(info.steps);
            shifts += 1;
        }
        if info.shift_blocked {
            assert!(inside && action[1] != 2.0);
            blocked += 1;
        }
    }
    assert!(shifts > 50 && blocked > 100, "{shifts} shifts, {blocked} blocked");
}

#[test]
fn v2_episodes_replay_bit_for_bit_and_survive_a_serde_round_trip() {
    let run = |e: &mut Env, rng: &mut ChaCha8Rng| -> Vec<u64> {
        let mut out = Vec::new();
        for _ in 0..400 {
            if e.needs_reset() {
                e.reset(None, &ResetOptions::default()).unwrap();
            }
            let a = [rng.random_range(-1.0..=1.0), rng.random_range(-1.0..=1.0)];
            out.push(e.step(&a).unwrap().reward.to_bits());
            out.extend(e.observation().unwrap().iter().map(|x| u64::from(x.to_bits())));
        }
        out
    };
    let mut a = env(r#"{"version": 2, "task": "ride", "action_mode": "box", "min_shift_interval_s": 1}"#);
    a.reset(Some(5), &ResetOptions::default()).unwrap();
    let mut b: Env = Env::from_json(&a.to_json().unwrap()).unwrap();
    let (mut ra, mut rb) = (ChaCha8Rng::seed_from_u64(1), ChaCha8Rng::seed_from_u64(1));
    assert_eq!(run(&mut a, &mut ra), run(&mut b, &mut rb));
    let mut c: Env = Env::from_json(&a.to_json().unwrap()).unwrap();
    assert_eq!(run(&mut a, &mut ra), run(&mut c, &mut rb));
}

#[test]
fn the_box_mode_still_has_no_masks_but_its_shifts_obey_the_dwell() {
    let mut e = env(r#"{"version": 2, "task": "shift", "action_mode": "box", "min_shift_interval_s": 2}"#);
    e.reset(Some(2), &ResetOptions::default()).unwrap();
    let mut last: Option<u64> = None;
    for k in 0..600 {
        if e.needs_reset() {
            break;
        }
        let s = if k % 2 == 0 { 1.0 } else { -1.0 };
        e.step(&[s]).unwrap();
        let info = e.info().unwrap();
        if info.shifted_gears != 0 {
            if let Some(prev) = last {
                assert!(info.steps - prev >= 20, "{} after {}", info.steps, prev);
            }
            last = Some(info.steps);
        }
    }
    assert!(last.is_some());
    assert!(matches!(e.config().action_mode, ActionMode::Box));
}

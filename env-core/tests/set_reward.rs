//! Switching a batch's reward mid-episode (`Batch::set_reward`, a training
//! curriculum): the ride is the same, the steps before the switch are
//! rewarded as before and the steps after it as a batch on the new reward
//! throughout; a configuration that differs beyond its reward, or a reward out
//! of range, is refused and changes nothing.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use velogym_core::batch::{AutoresetMode, Batch};
use velogym_core::env::{EnvConfig, EnvError, Task};

const N: usize = 8;
const STEPS: usize = 400;
const SWITCH: usize = 150;

/// Shift-v3 with shifts at almost no cost, as a curriculum starts.
fn cheap(task_reward: &EnvConfig) -> EnvConfig {
    let mut c = task_reward.clone();
    c.reward.shift_cost = 0.05;
    c.reward.shift_recency_cost = 0.0;
    c.reward.reversal_cost = 0.0;
    c
}

/// Rewards and observations of `STEPS` steps of random shifts; `before` the
/// switch the batch rides on `first`, then on `then` if given.
fn ride(first: &EnvConfig, then: Option<&EnvConfig>) -> (Vec<Vec<f64>>, Vec<Vec<f32>>) {
    let mut batch = Batch::new(first.clone(), N, 2, AutoresetMode::NextStep).unwrap();
    batch.reset(Some(7), &Default::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (mut rewards, mut observations) = (Vec::new(), Vec::new());
    let dim = batch.observation_dim();
    let (mut obs, mut rew) = (vec![0.0f32; N * dim], vec![0.0; N]);
    let (mut term, mut trunc) = (vec![false; N], vec![false; N]);
    for step in 0..STEPS {
        if step == SWITCH {
            if let Some(config) = then {
                batch.set_reward(config).unwrap();
            }
        }
        let actions: Vec<f64> = (0..N)
            .map(|_| {
                if rng.random_bool(0.05) {
                    f64::from(rng.random_range(0..5))
                } else {
                    2.0
                }
            })
            .collect();
        batch
            .step(&actions, &mut obs, &mut rew, &mut term, &mut trunc)
            .unwrap();
        assert!(
            term.iter().chain(&trunc).all(|x| !x),
            "no episode ends in these steps"
        );
        rewards.push(rew.clone());
        observations.push(obs.clone());
    }
    (rewards, observations)
}

#[test]
fn a_switched_reward_rewards_the_steps_after_it_as_the_new_reward_would() {
    let task = EnvConfig::for_version(Task::Shift, 3);
    let start = cheap(&task);
    let (before, obs_before) = ride(&start, None);
    let (after, obs_after) = ride(&task, None);
    let (switched, obs_switched) = ride(&start, Some(&task));
    assert_eq!(obs_switched, obs_before, "the ride does not depend on the reward");
    assert_eq!(obs_switched, obs_after);
    assert_eq!(switched[..SWITCH], before[..SWITCH]);
    assert_eq!(switched[SWITCH..], after[SWITCH..]);
    assert_ne!(
        before[SWITCH..],
        after[SWITCH..],
        "the two rewards differ on these rides"
    );
}

#[test]
fn a_configuration_that_differs_beyond_its_reward_or_a_bad_reward_changes_nothing() {
    let task = EnvConfig::for_version(Task::Shift, 3);
    let mut batch = Batch::new(cheap(&task), N, 1, AutoresetMode::NextStep).unwrap();
    let mut other = task.clone();
    other.min_shift_interval_s = 1.0;
    let err = batch.set_reward(&other).unwrap_err();
    assert!(
        matches!(&err, EnvError::Invalid { field, .. } if field == "reward"),
        "{err}"
    );
    let mut bad = task.clone();
    bad.reward.shift_cost = -1.0;
    let err = batch.set_reward(&bad).unwrap_err().to_string();
    assert!(err.contains("reward.shift_cost") && err.contains("-1"), "{err}");
    assert_eq!(*batch.config(), cheap(&task));
    assert_eq!(batch.env(N - 1).unwrap().config(), &cheap(&task));
    batch.set_reward(&task).unwrap();
    assert_eq!(*batch.config(), task);
    assert_eq!(batch.env(N - 1).unwrap().config(), &task);
}

//! Switching a batch's randomization mid-training (`Batch::set_randomization`,
//! a curriculum from the default roads toward harsher ones): the episodes going
//! on at the switch ride on as before, every episode begun after it is drawn
//! from the new distributions, two switched runs are the same, and a
//! configuration that differs beyond its randomization, or a randomization out
//! of range, is refused and changes nothing.

use velogym_core::batch::{AutoresetMode, Batch};
use velogym_core::env::{EnvConfig, RandomizationConfig, Task};

const N: usize = 32;
/// Episodes of 60 steps: every env begins a few after the switch.
const EPISODE: u64 = 60;
const STEPS: usize = 400;
const SWITCH: usize = 90;

fn config() -> EnvConfig {
    let mut c = EnvConfig::for_version(Task::Ride, 3);
    c.episode.max_episode_steps = Some(EPISODE);
    c
}

fn harsh() -> EnvConfig {
    EnvConfig {
        randomization: RandomizationConfig::harsh(),
        ..config()
    }
}

/// One env's episode: its target cadence (rpm) and observations, by env.
#[derive(Debug, Clone, PartialEq)]
struct Episode {
    start: usize,
    target_rpm: f64,
    observations: Vec<Vec<f32>>,
}

/// `STEPS` steps of a steady force in every env; at `SWITCH` the batch
/// switches to `then` if given. Each env's episodes, in order.
fn ride(then: Option<&EnvConfig>) -> Vec<Vec<Episode>> {
    let mut batch = Batch::new(config(), N, 2, AutoresetMode::SameStep).unwrap();
    batch.reset(Some(11), &Default::default()).unwrap();
    let dim = batch.observation_dim();
    // a steady force and the shift held (2 of 0..=4)
    assert_eq!(batch.action_dim(), 2);
    let actions: Vec<f64> = (0..N).flat_map(|_| [0.4, 2.0]).collect();
    let (mut obs, mut rew) = (vec![0.0f32; N * dim], vec![0.0; N]);
    let (mut term, mut trunc) = (vec![false; N], vec![false; N]);
    let begin = |batch: &Batch, i: usize, start: usize| Episode {
        start,
        target_rpm: batch.replay_options(i).unwrap().target_cadence_rpm.unwrap(),
        observations: Vec::new(),
    };
    let mut episodes: Vec<Vec<Episode>> = (0..N).map(|i| vec![begin(&batch, i, 0)]).collect();
    for step in 0..STEPS {
        if step == SWITCH {
            if let Some(config) = then {
                batch.set_randomization(config).unwrap();
            }
        }
        batch
            .step(&actions, &mut obs, &mut rew, &mut term, &mut trunc)
            .unwrap();
        for (i, env) in episodes.iter_mut().enumerate() {
            let ended = term[i] || trunc[i];
            let current = env.last_mut().unwrap();
            let row = if ended {
                batch.final_observation(i).unwrap()
            } else {
                &obs[i * dim..(i + 1) * dim]
            };
            current.observations.push(row.to_vec());
            if ended {
                env.push(begin(&batch, i, step + 1));
            }
        }
    }
    episodes
}

#[test]
fn episodes_after_a_switch_are_drawn_from_the_new_randomization_and_the_others_ride_on() {
    let plain = ride(None);
    let switched = ride(Some(&harsh()));
    assert_eq!(switched, ride(Some(&harsh())), "deterministic");
    let default = RandomizationConfig::default().target_cadence_rpm;
    let wide = RandomizationConfig::harsh().target_cadence_rpm;
    let (mut after, mut outside) = (0, 0);
    for (mine, theirs) in switched.iter().zip(&plain) {
        for (k, episode) in mine.iter().enumerate() {
            let target = episode.target_rpm;
            if episode.start <= SWITCH {
                // begun before the switch: as if there were none
                assert_eq!(episode, &theirs[k]);
                assert!((default[0]..=default[1]).contains(&target));
            } else {
                after += 1;
                assert!((wide[0]..=wide[1]).contains(&target), "{target}");
                outside += usize::from(!(default[0]..=default[1]).contains(&target));
            }
        }
    }
    assert!(after >= 3 * N, "{after} episodes after the switch");
    // the harsh targets span 50-130 rpm, the default 70-110: half of them lie outside
    assert!(
        outside * 4 > after,
        "{outside} of {after} outside the default targets"
    );
}

#[test]
fn a_configuration_that_differs_beyond_its_randomization_or_a_bad_one_changes_nothing() {
    let mut batch = Batch::new(config(), N, 1, AutoresetMode::NextStep).unwrap();
    let mut other = harsh();
    other.min_shift_interval_s = 1.0;
    let err = batch.set_randomization(&other).unwrap_err().to_string();
    assert!(
        err.contains("randomization") && err.contains("differs beyond"),
        "{err}"
    );
    let mut bad = harsh();
    bad.randomization.rider_mass_kg = [90.0, 60.0];
    let err = batch.set_randomization(&bad).unwrap_err().to_string();
    assert!(err.contains("randomization.rider_mass_kg"), "{err}");
    assert_eq!(*batch.config(), config());
    assert_eq!(batch.env(N - 1).unwrap().config(), &config());
    batch.set_randomization(&harsh()).unwrap();
    assert_eq!(*batch.config(), harsh());
    assert_eq!(batch.env(N - 1).unwrap().config(), &harsh());
}

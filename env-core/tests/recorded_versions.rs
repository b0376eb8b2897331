//! The thesis reproduction, the v1 tasks and the v2 tasks, pinned bit for
//! bit: digests of every number they produce. The reproduction's and v1's
//! were recorded on main at 0fc558a (before the integrator became
//! selectable, #19), v2's at 1341362 (before v3 existed). A change to a
//! version's defaults or its physics step, however small, changes a digest.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use velogym_core::env::{ActionMode, Env, EnvConfig, ResetOptions, Task};

/// The digested slice of each list: v1's first entries, or all of them.
#[derive(Clone, Copy)]
struct Digested {
    info_floats: usize,
    info_ints: usize,
    stats: usize,
}

/// FNV-1a, 64 bits, over a stream of words.
struct Digest(u64);

impl Digest {
    fn new() -> Self {
        Digest(0xcbf2_9ce4_8422_2325)
    }

    fn word(&mut self, word: u64) {
        for byte in word.to_le_bytes() {
            self.0 ^= u64::from(byte);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

/// Info floats, info integers and episode statistics of v1, the first
/// entries of each list: the v2 tasks appended keys (shift history, costs,
/// feasibility, new metrics) that v1 episodes also report, and which these
/// digests, recorded before them, leave out.
const V1_INFO_FLOATS: usize = 17;
const V1_INFO_INTS: usize = 3;
const V1_STATS: usize = 19;

/// Every info value and episode statistic (v2, which added none since).
/// The episode statistics v2 had when it was recorded (later keys, such as
/// `mean_abs_cadence_error_feasible_rpm`, are new readings of the same
/// episodes, not changes to them).
const V2_STATS: usize = 29;

const ALL: Digested = Digested {
    info_floats: usize::MAX,
    info_ints: usize::MAX,
    stats: usize::MAX,
};

/// Digest of 3000 steps of seeded random Box actions (episodes reset with
/// the next seed at their ends) of `config`: observations, rewards, flags,
/// the `digested` info values and episode statistics at each end.
fn episodes_digest(config: EnvConfig, digested: Digested) -> u64 {
    let mut env = Env::new(EnvConfig {
        action_mode: ActionMode::Box,
        ..config
    })
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    let mut digest = Digest::new();
    let mut seed = 0;
    env.reset(Some(seed), &ResetOptions::default()).unwrap();
    for _ in 0..3000 {
        let action: Vec<f64> = (0..env.action_dim())
            .map(|_| rng.random_range(-1.0..=1.0))
            .collect();
        let r = env.step(&action).unwrap();
        digest.word(r.reward.to_bits());
        digest.word(u64::from(r.terminated) | u64::from(r.truncated) << 1);
        for x in env.observation().unwrap() {
            digest.word(u64::from(x.to_bits()));
        }
        let info = env.info().unwrap();
        let floats = info.float_values();
        for x in &floats[..digested.info_floats.min(floats.len())] {
            digest.word(x.to_bits());
        }
        let ints = info.int_values();
        for x in &ints[..digested.info_ints.min(ints.len())] {
            digest.word(*x as u64);
        }
        if r.terminated || r.truncated {
            let stats = env.episode_stats().unwrap().values();
            for x in &stats[..digested.stats.min(stats.len())] {
                digest.word(x.to_bits());
            }
            seed += 1;
            env.reset(Some(seed), &ResetOptions::default()).unwrap();
        }
    }
    digest.0
}

const V1: Digested = Digested {
    info_floats: V1_INFO_FLOATS,
    info_ints: V1_INFO_INTS,
    stats: V1_STATS,
};

#[test]
fn v1_episodes_are_the_recorded_ones() {
    let digests: Vec<(Task, u64)> = [Task::Cadence, Task::Shift, Task::Ride]
        .into_iter()
        .map(|task| (task, episodes_digest(EnvConfig::for_task(task), V1)))
        .collect();
    println!("{digests:#018x?}");
    assert_eq!(
        digests,
        [
            (Task::Cadence, 0xc8c8_f6bf_6764_a5d7),
            (Task::Shift, 0xbfb9_df4b_17e3_3624),
            (Task::Ride, 0x95fd_588e_8bf0_7b04),
        ]
    );
}

#[test]
fn v2_episodes_are_the_recorded_ones() {
    let digests: Vec<(Task, u64)> = [Task::Cadence, Task::Shift, Task::Ride]
        .into_iter()
        .map(|task| {
            let digested = Digested {
                stats: V2_STATS,
                ..ALL
            };
            (task, episodes_digest(EnvConfig::for_version(task, 2), digested))
        })
        .collect();
    println!("{digests:#018x?}");
    assert_eq!(
        digests,
        [
            (Task::Cadence, 0xd147_29a2_ca79_630f),
            (Task::Shift, 0x1628_4ce8_9716_e657),
            (Task::Ride, 0x09fc_4856_4e78_3495),
        ]
    );
}

#[test]
fn the_thesis_reproduction_is_the_recorded_one() {
    let reproduction = velogym_core::reproduce::reproduce().unwrap();
    let text = serde_json::to_string(&reproduction).unwrap();
    let mut digest = Digest::new();
    for byte in text.bytes() {
        digest.word(u64::from(byte));
    }
    println!("reproduction: {:#018x}", digest.0);
    assert_eq!(digest.0, 0xce37_037e_d020_2ac9);
}

//! Steps a batch of 1024 Ride envs of one task version on one thread, with
//! uniform random Box actions from a fixed stream, for instruction counts:
//! run it under callgrind for two step counts and divide the difference by
//! the env-steps between them, so that building and resetting cancel
//! (`docs/benchmarks.md`, "The core's cost per env-step"):
//!
//! ```sh
//! cargo build --release -p velogym-core --example step_instructions
//! for k in 10 40; do valgrind --tool=callgrind --callgrind-out-file=cg.2.$k \
//!     target/release/examples/step_instructions 2 $k; done
//! ```
//!
//! Arguments: the task version (1 or 2) and the number of steps. Prints the
//! sum of the last step's rewards (the same for any build).

use velogym_core::batch::{AutoresetMode, Batch};
use velogym_core::env::{ActionMode, EnvConfig, ResetOptions, Task};

/// Envs in the batch.
const ENVS: usize = 1024;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: step_instructions VERSION STEPS";
    let version: u32 = args.get(1).and_then(|a| a.parse().ok()).expect(usage);
    let steps: usize = args.get(2).and_then(|a| a.parse().ok()).expect(usage);
    let config = EnvConfig {
        action_mode: ActionMode::Box,
        ..EnvConfig::for_version(Task::Ride, version)
    };
    let mut batch = Batch::new(config, ENVS, 1, AutoresetMode::NextStep).expect("a valid batch");
    batch.reset(Some(0), &ResetOptions::default()).expect("resets");
    let dim = batch.observation_dim();
    let mut obs = vec![0f32; ENVS * dim];
    let (mut rewards, mut terminated, mut truncated) =
        (vec![0.0; ENVS], vec![false; ENVS], vec![false; ENVS]);
    let mut x = 12345u64;
    let mut actions = vec![0.0; 2 * ENVS];
    for _ in 0..steps {
        for a in actions.iter_mut() {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            *a = (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
        }
        batch
            .step(&actions, &mut obs, &mut rewards, &mut terminated, &mut truncated)
            .expect("steps");
    }
    println!("{}", rewards.iter().sum::<f64>());
}

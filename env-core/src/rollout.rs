//! Whole episodes ridden by a baseline policy inside the core: the stress
//! tests' many rides without a Python round trip per step.
//!
//! [`Rollout::ride`] resets one env per seed (`reset(Some(seed), options)`),
//! lets the [`Policy`] act from each observation until the episode ends, and
//! returns the episode's [`EpisodeStats`] and end reason, in the order of the
//! seeds. Rides run in parallel on the rollout's rayon pool; each is the
//! same arithmetic as a single [`Env`] stepped with the policy's actions
//! (and so as a sub-env of a [`crate::batch::Batch`] with the same seed), so
//! the results do not depend on the thread count or on how the seeds are
//! split into calls. Continuous action components are rounded to `f32`
//! first, as the Python side's float32 `Box` spaces carry them, so a ride
//! here equals the same policy stepping a Gymnasium env.

use rayon::prelude::*;
use thiserror::Error;

use crate::env::{ActionComponent, EndReason, Env, EnvConfig, EnvError, EpisodeStats, ResetOptions};
use crate::policy::{Policy, PolicyConfig, PolicyError};

/// Why a rollout could not be set up or a ride failed.
#[derive(Debug, Error)]
pub enum RolloutError {
    /// An invalid env configuration or reset options.
    #[error(transparent)]
    Env(#[from] EnvError),
    /// A policy that does not apply or has a bad parameter.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// The env configuration has no time limit, so a ride might never end.
    #[error("episode.max_episode_steps is null: a rollout needs a time limit (1..=1e9 steps)")]
    Unbounded,
    /// A bad thread count.
    #[error("threads = {0} is outside the allowed range 0..=1024 (0 = one per CPU)")]
    Threads(usize),
    /// One ride failed (a typed error of the env or the policy).
    #[error("ride with seed {seed}, step {step}: {message}")]
    Ride {
        /// The ride's reset seed.
        seed: u64,
        /// The control step that failed.
        step: u64,
        /// The env's or policy's message.
        message: String,
    },
}

/// The result of one ride.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// The ride's reset seed.
    pub seed: u64,
    /// Its statistics.
    pub stats: EpisodeStats,
    /// Why it ended.
    pub end_reason: EndReason,
}

/// A baseline policy and an env configuration, ready to ride episodes.
pub struct Rollout {
    env: Env,
    policy: Policy,
    pool: rayon::ThreadPool,
}

impl std::fmt::Debug for Rollout {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Rollout")
            .field("policy", self.policy.config())
            .field("threads", &self.pool.current_num_threads())
            .finish_non_exhaustive()
    }
}

impl Rollout {
    /// Validates both configurations (the env's must have a time limit) and
    /// builds a pool of `threads` threads (0 = one per CPU).
    pub fn new(config: EnvConfig, policy: PolicyConfig, threads: usize) -> Result<Self, RolloutError> {
        if config.episode.max_episode_steps.is_none() {
            return Err(RolloutError::Unbounded);
        }
        if threads > 1024 {
            return Err(RolloutError::Threads(threads));
        }
        let policy = Policy::new(policy, &config, 1)?;
        let env = Env::new(config)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| EnvError::ThreadPool(e.to_string()))?;
        Ok(Rollout { env, policy, pool })
    }

    /// Rides one episode per seed with `options`, in parallel; the outcomes
    /// in the order of `seeds`. The first failing ride (in seed order) is
    /// the error.
    pub fn ride(&self, seeds: &[u64], options: &ResetOptions) -> Result<Vec<Outcome>, RolloutError> {
        let resolved = self.env.resolve_options(options)?;
        self.pool.install(|| {
            seeds
                .par_iter()
                .map(|&seed| self.ride_one(seed, &resolved))
                .collect()
        })
    }

    fn ride_one(&self, seed: u64, options: &crate::env::ResolvedOptions) -> Result<Outcome, RolloutError> {
        let mut env = self.env.clone();
        let mut policy = self.policy.clone();
        let fail = |step: u64, message: String| RolloutError::Ride { seed, step, message };
        env.reset_resolved(Some(seed), options)
            .map_err(|e| fail(0, e.to_string()))?;
        let mut obs = vec![0.0f32; env.observation_dim()];
        let mut action = vec![0.0f64; env.action_dim()];
        let continuous: Vec<bool> = env
            .action_layout()
            .components
            .iter()
            .map(|c| matches!(c, ActionComponent::Continuous { .. }))
            .collect();
        let mut step = 0u64;
        loop {
            env.write_observation(&mut obs)
                .map_err(|e| fail(step, e.to_string()))?;
            policy
                .predict_into(0, &obs, &mut action)
                .map_err(|e| fail(step, e.to_string()))?;
            for (a, &c) in action.iter_mut().zip(&continuous) {
                if c {
                    *a = f64::from(*a as f32);
                }
            }
            step += 1;
            env.step(&action).map_err(|e| fail(step, e.to_string()))?;
            let ended = env.info().and_then(|i| i.end_reason);
            if let Some(end_reason) = ended {
                let stats = env.episode_stats().cloned().unwrap_or_default();
                return Ok(Outcome {
                    seed,
                    stats,
                    end_reason,
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::Task;

    fn config() -> EnvConfig {
        let mut c = EnvConfig::for_task(Task::Ride);
        c.max_force_change = 1.0;
        c.episode.max_episode_steps = Some(600);
        c
    }

    #[test]
    fn rides_equal_single_envs_stepped_with_the_policy() {
        let rollout = Rollout::new(config(), PolicyConfig::fuzzy_both(), 2).unwrap();
        let seeds = [3, 1, 4, 1, 5];
        let outcomes = rollout.ride(&seeds, &ResetOptions::default()).unwrap();
        for (o, &seed) in outcomes.iter().zip(&seeds) {
            let mut env = Env::new(config()).unwrap();
            let mut policy = Policy::new(PolicyConfig::fuzzy_both(), &config(), 1).unwrap();
            env.reset(Some(seed), &ResetOptions::default()).unwrap();
            loop {
                let a: Vec<f64> = policy
                    .predict(&env.observation().unwrap())
                    .unwrap()
                    .iter()
                    .map(|&x| f64::from(x as f32))
                    .collect();
                if env.step(&a).unwrap().terminated || env.needs_reset() {
                    break;
                }
            }
            assert_eq!(o.seed, seed);
            assert_eq!(&o.stats, env.episode_stats().unwrap());
            assert_eq!(Some(o.end_reason), env.info().unwrap().end_reason);
        }
        // Another thread count and another split of the seeds: the same outcomes.
        let one = Rollout::new(config(), PolicyConfig::fuzzy_both(), 1).unwrap();
        let mut split = one.ride(&seeds[..2], &ResetOptions::default()).unwrap();
        split.extend(one.ride(&seeds[2..], &ResetOptions::default()).unwrap());
        assert_eq!(split, outcomes);
    }

    #[test]
    fn setup_errors_are_typed() {
        let mut c = config();
        c.episode.max_episode_steps = None;
        assert!(matches!(
            Rollout::new(c, PolicyConfig::fuzzy_both(), 1),
            Err(RolloutError::Unbounded)
        ));
        let shift = EnvConfig::for_task(Task::Shift);
        let err = Rollout::new(shift, PolicyConfig::fuzzy_both(), 1).unwrap_err();
        assert!(
            err.to_string().contains("does not apply to the shift task"),
            "{err}"
        );
        assert!(matches!(
            Rollout::new(config(), PolicyConfig::fuzzy_both(), 5000),
            Err(RolloutError::Threads(5000))
        ));
    }
}

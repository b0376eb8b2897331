//! A batch of environments stepped in parallel: the native vector env.
//!
//! [`Batch`] holds `N` [`Env`]s of one configuration and steps them on its
//! own rayon thread pool, writing observations, rewards and flags straight
//! into caller-owned (numpy) buffers. Results are bit-identical to `N`
//! single envs reset with seeds `seed + i` (wrapping) and given the same
//! actions, for any thread count: each env owns its random stream and envs
//! never interact.
//!
//! # Autoreset (Gymnasium 1.x)
//! | mode | step after an env ended | the ending step |
//! | --- | --- | --- |
//! | [`AutoresetMode::NextStep`] (default) | resets it (`reset(None)` with its options of the last reset), ignores its action, returns its first observation, reward 0, terminated = truncated = false | returns the final observation, the reward and the flags |
//! | [`AutoresetMode::SameStep`] | steps normally | returns the reward and the flags, and the **new** episode's first observation; the final observation and info are kept ([`Batch::final_observation`], [`Batch::final_info`]) until the next step |
//!
//! Autoresets continue each env's stream (`reset(None)`), exactly as a
//! single env reset without a seed would.

use crate::check::RangeError;
use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use crate::env::Env;
use crate::env::{
    Action, EnvConfig, EnvError, EpisodeStats, PendingStep, ResetOptions, ResolvedOptions, StepInfo,
    StepResult,
};
use crate::sim::Ride;

mod infos;
pub use infos::InfoColumns;
use infos::{InfoRows, InfoTable};

/// When an ended env is reset (module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AutoresetMode {
    /// Reset in the step after the one that ended the episode.
    #[default]
    NextStep,
    /// Reset within the step that ended the episode.
    SameStep,
}

#[derive(Clone, Debug)]
struct Slot {
    env: Env,
    pending_reset: bool,
    has_final: bool,
    final_info: StepInfo,
    final_stats: EpisodeStats,
    /// The options of this env's resets and autoresets.
    options: Arc<ResolvedOptions>,
}

/// What the next step does with a slot's action, kept beside the slots so
/// that decoding every action first does not touch the (large) envs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// Steps with its action.
    Running,
    /// Is autoreset, its action ignored unread.
    PendingReset,
    /// Cannot step (never reset, or ended without an autoreset).
    NeedsReset,
}

impl Phase {
    fn of(slot: &Slot) -> Phase {
        if slot.pending_reset {
            Phase::PendingReset
        } else if slot.env.needs_reset() {
            Phase::NeedsReset
        } else {
            Phase::Running
        }
    }
}

/// `N` environments stepped in parallel (module docs).
pub struct Batch {
    /// The configuration every env shares.
    config: EnvConfig,
    slots: Vec<Slot>,
    phases: Vec<Phase>,
    /// The infos of the last [`Batch::step_with_infos`], column by column,
    /// written by the stepping threads ([`Batch::step`] leaves it be).
    infos: InfoTable,
    /// Whether a reset succeeded: then every env has an episode, for good.
    started: bool,
    pool: rayon::ThreadPool,
    autoreset: AutoresetMode,
    obs_dim: usize,
    act_dim: usize,
    decoded: Vec<Action>,
    final_obs: Vec<f32>,
    chunk: usize,
}

impl std::fmt::Debug for Batch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Batch")
            .field("num_envs", &self.slots.len())
            .field("threads", &self.pool.current_num_threads())
            .field("autoreset", &self.autoreset)
            .finish_non_exhaustive()
    }
}

fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), EnvError> {
    if got == expected {
        Ok(())
    } else {
        Err(EnvError::BufferLength { what, expected, got })
    }
}

fn in_env(index: usize) -> impl Fn(EnvError) -> EnvError {
    move |e| EnvError::InEnv {
        index,
        source: Box::new(e),
    }
}

/// Largest batch.
pub const MAX_ENVS: usize = 1 << 24;

/// Largest memory a batch may need, bytes (8 GiB), estimated by
/// [`Batch::estimated_bytes`] before anything is allocated: at the default
/// configuration about 2 million envs.
pub const MAX_BATCH_BYTES: u64 = 8 * crate::check::GIB;

impl Batch {
    /// Estimated bytes of `num_envs` envs of `config` once reset: the slots
    /// (each env with its episode), the step phases and decoded actions, the
    /// final observations, the info table, one observation per env for the
    /// caller, the feasibility oracle's gear targets, and the largest random
    /// course the configuration can draw (three `f64` per profile point).
    pub fn estimated_bytes(config: &EnvConfig, num_envs: usize) -> u64 {
        let obs = (4 * config.observation_dim()) as u64;
        let c = &config.randomization.course;
        let shortest = c.segment_length_m[0].min(c.roller_piece_m[0]).max(1.0);
        let points = (c.length_m[1] / shortest).min(1e12) as u64 + 2;
        let per_env = (std::mem::size_of::<Slot>()
            + std::mem::size_of::<Phase>()
            + std::mem::size_of::<Action>()
            + std::mem::size_of::<Option<crate::env::EndReason>>()
            + 8 * (StepInfo::FLOAT_KEYS.len() + StepInfo::INT_KEYS.len())) as u64
            + 2 * obs
            + (std::mem::size_of::<crate::env::reachable::GearTarget>() * config.drivetrain.cassette.len())
                as u64
            + 24 * points;
        per_env.saturating_mul(num_envs as u64)
    }
}

impl Batch {
    /// `num_envs` (1..=2²⁴) envs of `config`, env `i`'s stream seeded from
    /// `i` until the first seeded reset, on a pool of `threads` threads
    /// (0 = rayon's default, the number of CPUs). Call [`Batch::reset`]
    /// before stepping.
    pub fn new(
        config: EnvConfig,
        num_envs: usize,
        threads: usize,
        autoreset: AutoresetMode,
    ) -> Result<Self, EnvError> {
        if num_envs == 0 || num_envs > MAX_ENVS {
            return Err(EnvError::from(RangeError::new(
                "num_envs",
                num_envs as f64,
                format!("1..={MAX_ENVS}"),
            )));
        }
        if threads > 1024 {
            return Err(EnvError::from(RangeError::new(
                "threads",
                threads as f64,
                "0..=1024 (0 = one per CPU)",
            )));
        }
        crate::check::budget(
            "num_envs",
            num_envs as f64,
            Batch::estimated_bytes(&config, num_envs),
            MAX_BATCH_BYTES,
            "; see velogym_core::batch::MAX_BATCH_BYTES",
        )?;
        let proto = Env::new(config)?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| EnvError::ThreadPool(e.to_string()))?;
        let mut slots = crate::check::try_with_capacity("the batch's envs", num_envs)?;
        slots.extend((0..num_envs).map(|i| {
            let mut env = proto.clone();
            env.reseed(i as u64);
            Slot {
                env,
                pending_reset: false,
                has_final: false,
                final_info: StepInfo::default(),
                final_stats: EpisodeStats::default(),
                options: Arc::default(),
            }
        }));
        let obs_dim = proto.observation_dim();
        let act_dim = proto.action_dim();
        // Two chunks per thread balance the load (measured on 2 threads: 4
        // chunks as fast as 16 or 32, but 8 to 12 chunks 15-20 % slower, for
        // reasons in rayon's splitting); the result never depends on it.
        let per = (num_envs / (2 * pool.current_num_threads().max(1))).max(1);
        Ok(Batch {
            config: proto.config().clone(),
            slots,
            phases: crate::check::try_vec("the batch's step phases", num_envs, Phase::NeedsReset)?,
            infos: InfoTable::try_new(num_envs)?,
            started: false,
            pool,
            autoreset,
            obs_dim,
            act_dim,
            decoded: crate::check::try_vec("the batch's actions", num_envs, Action::default())?,
            final_obs: crate::check::try_vec("the batch's final observations", num_envs * obs_dim, 0.0)?,
            chunk: per,
        })
    }

    /// Rewards every env's steps from the next one on with the reward of
    /// `config`, episodes going on: a training curriculum's switch (cheap
    /// shifts first, then the task's own costs). `config` must be the
    /// batch's own but for its reward, and is checked whole; on an error
    /// nothing changes.
    pub fn set_reward(&mut self, config: &EnvConfig) -> Result<(), EnvError> {
        let own = EnvConfig {
            reward: self.config.reward,
            ..config.clone()
        };
        self.share_config(config, own, "reward")
    }

    /// Draws every env's episodes from the next reset on from the
    /// randomization of `config`, the episodes going on left as they are: a
    /// training curriculum's switch (the default roads first, then harsher
    /// ones). Each env's random stream goes on, so the draws stay
    /// deterministic. `config` must be the batch's own but for its
    /// randomization, and is checked whole; on an error nothing changes.
    pub fn set_randomization(&mut self, config: &EnvConfig) -> Result<(), EnvError> {
        let own = EnvConfig {
            randomization: self.config.randomization.clone(),
            ..config.clone()
        };
        self.share_config(config, own, "randomization")
    }

    /// Every env on `config`, which differs from the batch's own only in its
    /// `section` (`with_own_section`: `config` with the batch's `section`).
    fn share_config(
        &mut self,
        config: &EnvConfig,
        with_own_section: EnvConfig,
        section: &str,
    ) -> Result<(), EnvError> {
        if with_own_section != self.config {
            return Err(EnvError::Invalid {
                field: section.into(),
                message: format!(
                    "set_{section} takes the batch's own configuration with another {section}, \
                     and this one differs beyond its {section}"
                ),
            });
        }
        config.validate()?;
        crate::check::budget(
            "num_envs",
            self.slots.len() as f64,
            Batch::estimated_bytes(config, self.slots.len()),
            MAX_BATCH_BYTES,
            "; see velogym_core::batch::MAX_BATCH_BYTES",
        )?;
        let shared = Arc::new(config.clone());
        for slot in &mut self.slots {
            slot.env.share_config(Arc::clone(&shared));
        }
        self.config = config.clone();
        Ok(())
    }

    /// Number of envs.
    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }

    /// Threads of the batch's pool.
    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// The autoreset mode.
    pub fn autoreset_mode(&self) -> AutoresetMode {
        self.autoreset
    }

    /// Values in one env's observation.
    pub fn observation_dim(&self) -> usize {
        self.obs_dim
    }

    /// Values in one env's action.
    pub fn action_dim(&self) -> usize {
        self.act_dim
    }

    /// The shared configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// Env `i`.
    pub fn env(&self, i: usize) -> Option<&Env> {
        self.slots.get(i).map(|s| &s.env)
    }

    /// Whether a reset succeeded: then every env has an episode and an
    /// info, for good.
    pub fn started(&self) -> bool {
        self.started
    }

    /// Every env's last info (of its reset, after an autoreset) column by
    /// column (all zero before the first reset), gathered from the envs when
    /// asked for: a [`Batch::step`] writes no info columns.
    pub fn info_columns(&self) -> InfoColumns {
        self.columns_of(|slot| slot.env.info())
    }

    /// The final infos of the envs that ended in the last step (`SameStep`
    /// only), column by column (zero for the others).
    pub fn final_info_columns(&self) -> InfoColumns {
        self.columns_of(|slot| slot.has_final.then_some(&slot.final_info))
    }

    /// The columns of one info per slot (`None`: zeros, no end reason).
    fn columns_of<'a>(&'a self, info: impl Fn(&'a Slot) -> Option<&'a StepInfo>) -> InfoColumns {
        let mut table = InfoTable::new(self.slots.len());
        let mut rows = table.rows();
        for (i, slot) in self.slots.iter().enumerate() {
            rows.set(i, info(slot));
        }
        self.pool.install(|| table.columns())
    }

    /// The last info of env `i` (of its reset, after an autoreset).
    pub fn info(&self, i: usize) -> Option<&StepInfo> {
        self.slots.get(i).and_then(|s| s.env.info())
    }

    /// Whether env `i` ended in the last step and was reset within it
    /// (`SameStep` only).
    pub fn has_final(&self, i: usize) -> bool {
        self.slots.get(i).is_some_and(|s| s.has_final)
    }

    /// The final info of env `i` if it ended in the last step (`SameStep` only).
    pub fn final_info(&self, i: usize) -> Option<&StepInfo> {
        self.slots.get(i).filter(|s| s.has_final).map(|s| &s.final_info)
    }

    /// The final observation of env `i` if it ended in the last step
    /// (`SameStep` only).
    pub fn final_observation(&self, i: usize) -> Option<&[f32]> {
        if self.has_final(i) {
            Some(&self.final_obs[i * self.obs_dim..(i + 1) * self.obs_dim])
        } else {
            None
        }
    }

    /// Whether env `i` will be reset by the next step (`NextStep` only).
    pub fn pending_reset(&self, i: usize) -> bool {
        self.slots.get(i).is_some_and(|s| s.pending_reset)
    }

    /// Resets every env: env `i` with seed `seed + i` (wrapping), or
    /// continuing its stream for `None`; `options` apply to all, now and at
    /// every autoreset until the next `reset`. On error nothing is reset.
    pub fn reset(&mut self, seed: Option<u64>, options: &ResetOptions) -> Result<(), EnvError> {
        let resolved = Arc::new(self.slots[0].env.resolve_options(options)?);
        let n = self.slots.len() as u64;
        let seeds: Vec<Option<u64>> = (0..n).map(|i| seed.map(|s| s.wrapping_add(i))).collect();
        self.reset_resolved(&seeds, &vec![resolved; n as usize])
    }

    /// Resets env `i` with `seeds[i]` (`None` continues its stream) and
    /// `options[i]`, which then also apply to its autoresets until the next
    /// reset: one batch for episodes of different scenarios (an evaluation
    /// suite). Both slices have one entry per env. On error nothing is reset.
    pub fn reset_each(&mut self, seeds: &[Option<u64>], options: &[ResetOptions]) -> Result<(), EnvError> {
        let n = self.slots.len();
        check_len("seeds", seeds.len(), n)?;
        check_len("options", options.len(), n)?;
        let mut resolved: Vec<Arc<ResolvedOptions>> = Vec::with_capacity(n);
        for (i, o) in options.iter().enumerate() {
            // Consecutive envs often share their options: resolve (and read a
            // GPX file) once per run of equal options.
            if i > 0 && options[i - 1] == *o {
                let same = Arc::clone(&resolved[i - 1]);
                resolved.push(same);
            } else {
                resolved.push(Arc::new(self.slots[i].env.resolve_options(o).map_err(in_env(i))?));
            }
        }
        self.reset_resolved(seeds, &resolved)
    }

    fn reset_resolved(
        &mut self,
        seeds: &[Option<u64>],
        options: &[Arc<ResolvedOptions>],
    ) -> Result<(), EnvError> {
        // Reset copies so that an error leaves the batch as it was.
        let mut fresh: Vec<Env> = self.slots.iter().map(|s| s.env.clone()).collect();
        let chunk = self.chunk;
        self.pool.install(|| {
            fresh
                .par_chunks_mut(chunk)
                .enumerate()
                .try_for_each(|(c, envs)| -> Result<(), EnvError> {
                    for (j, env) in envs.iter_mut().enumerate() {
                        let i = c * chunk + j;
                        env.reset_resolved(seeds[i], &options[i]).map_err(in_env(i))?;
                    }
                    Ok(())
                })
        })?;
        let rows = self.slots.iter_mut().zip(&mut self.phases).zip(fresh);
        for (i, ((slot, phase), env)) in rows.enumerate() {
            slot.env = env;
            slot.pending_reset = false;
            slot.has_final = false;
            slot.options = Arc::clone(&options[i]);
            *phase = Phase::of(slot);
        }
        self.started = true;
        Ok(())
    }

    /// The episode statistics of every env, row-major `N ×
    /// EpisodeStats::KEYS.len()`, and each env's end reason: of the episode
    /// that ended in the last step where one did (also after a same-step
    /// autoreset), else of the running episode so far.
    pub fn episode_stats(&self) -> (Vec<f64>, Vec<Option<crate::env::EndReason>>) {
        self.episode_stats_where(|_| true)
    }

    /// [`Batch::episode_stats`] for the envs where `wanted(i)` holds; the
    /// other rows are NaN with no end reason (cheap when few envs are wanted,
    /// e.g. those whose episode just ended).
    pub fn episode_stats_where(
        &self,
        wanted: impl Fn(usize) -> bool,
    ) -> (Vec<f64>, Vec<Option<crate::env::EndReason>>) {
        let k = EpisodeStats::KEYS.len();
        let mut values = vec![f64::NAN; self.slots.len() * k];
        let mut reasons = vec![None; self.slots.len()];
        for (i, (slot, row)) in self.slots.iter().zip(values.chunks_exact_mut(k)).enumerate() {
            if !wanted(i) {
                continue;
            }
            let (values, reason) = if slot.has_final {
                (slot.final_stats.values(), slot.final_info.end_reason)
            } else {
                let values = slot
                    .env
                    .episode_stats()
                    .map_or_else(|| EpisodeStats::default().values(), EpisodeStats::values);
                (values, slot.env.info().and_then(|i| i.end_reason))
            };
            row.copy_from_slice(&values);
            reasons[i] = reason;
        }
        (values, reasons)
    }

    /// [`Env::replay_options`] of env `i`'s current episode (`NextStep`: the
    /// one that just ended, until its autoreset in the next step).
    pub fn replay_options(&self, i: usize) -> Result<ResetOptions, EnvError> {
        let slot = self.slots.get(i).ok_or_else(|| {
            EnvError::from(RangeError::new(
                "env index",
                i as f64,
                format!("0..{}", self.slots.len()),
            ))
        })?;
        slot.env
            .replay_options()
            .ok_or(EnvError::NeedsReset("has not started"))
    }

    /// Writes every env's observation, row-major `N × observation_dim`.
    pub fn write_observations(&self, out: &mut [f32]) -> Result<(), EnvError> {
        check_len("observations", out.len(), self.slots.len() * self.obs_dim)?;
        for (i, (slot, o)) in self.slots.iter().zip(out.chunks_mut(self.obs_dim)).enumerate() {
            slot.env.write_observation(o).map_err(in_env(i))?;
        }
        Ok(())
    }

    /// Entries of one env's action mask ([`Env::action_mask_len`]).
    pub fn action_mask_len(&self) -> Result<usize, EnvError> {
        crate::env::action_mask_len(&self.config)
    }

    /// Writes every env's action mask for the next step, row-major `N ×`
    /// [`Batch::action_mask_len`] ([`Env::write_action_mask`]); an env the
    /// next step resets takes any action, so its row is all ones.
    pub fn write_action_masks(&self, out: &mut [i8]) -> Result<(), EnvError> {
        let len = self.action_mask_len()?;
        check_len("action masks", out.len(), self.slots.len() * len)?;
        for (i, (slot, row)) in self.slots.iter().zip(out.chunks_mut(len.max(1))).enumerate() {
            if slot.pending_reset {
                row.fill(1);
            } else {
                slot.env.write_action_mask(row).map_err(in_env(i))?;
            }
        }
        Ok(())
    }

    /// Steps every env in parallel. `actions` is row-major
    /// `N × action_dim`; `obs_out` (`N × observation_dim`), `rewards`,
    /// `terminated` and `truncated` (`N` each) receive the results (module
    /// docs for autoresets). Every action is decoded before any env moves,
    /// so a bad action (named with its env) changes nothing; actions of envs
    /// being autoreset are ignored unread. The lean step: no info columns
    /// are written ([`Batch::info_columns`] gathers them when asked for).
    pub fn step(
        &mut self,
        actions: &[f64],
        obs_out: &mut [f32],
        rewards: &mut [f64],
        terminated: &mut [bool],
        truncated: &mut [bool],
    ) -> Result<(), EnvError> {
        self.step_then(
            actions,
            obs_out,
            rewards,
            terminated,
            truncated,
            None::<fn(&InfoTable)>,
        )?;
        Ok(())
    }

    /// [`Batch::step`], also returning the step's infos column by column
    /// (what [`Batch::info_columns`] would then give), written by the
    /// stepping threads while each env is in cache and copied out by them.
    pub fn step_with_infos(
        &mut self,
        actions: &[f64],
        obs_out: &mut [f32],
        rewards: &mut [f64],
        terminated: &mut [bool],
        truncated: &mut [bool],
    ) -> Result<InfoColumns, EnvError> {
        let columns = self.step_then(
            actions,
            obs_out,
            rewards,
            terminated,
            truncated,
            Some(InfoTable::columns),
        )?;
        // Some: an `after` was given.
        Ok(columns.unwrap_or_default())
    }

    /// The step, then (if given) `after` on the infos the step wrote, in one
    /// visit of the pool; without `after` no infos are written.
    fn step_then<T: Send>(
        &mut self,
        actions: &[f64],
        obs_out: &mut [f32],
        rewards: &mut [f64],
        terminated: &mut [bool],
        truncated: &mut [bool],
        after: Option<impl FnOnce(&InfoTable) -> T + Send>,
    ) -> Result<Option<T>, EnvError> {
        let n = self.slots.len();
        let (od, ad) = (self.obs_dim, self.act_dim);
        check_len("actions", actions.len(), n * ad)?;
        check_len("observations", obs_out.len(), n * od)?;
        check_len("rewards", rewards.len(), n)?;
        check_len("terminated", terminated.len(), n)?;
        check_len("truncated", truncated.len(), n)?;
        let chunk = self.chunk;
        let mode = self.autoreset;
        let Batch {
            config,
            slots,
            phases,
            pool,
            decoded,
            final_obs,
            infos,
            ..
        } = self;
        pool.install(|| {
            // Decode every action (in parallel) before any env moves; the
            // error of the lowest-numbered bad env is returned, whatever the
            // threads.
            let first_bad = decoded
                .par_chunks_mut(chunk)
                .zip(phases.par_chunks(chunk))
                .zip(actions.par_chunks(chunk * ad))
                .enumerate()
                .filter_map(|(c, ((dec, phases), acts))| {
                    for (j, ((d, &phase), a)) in
                        dec.iter_mut().zip(phases).zip(acts.chunks_exact(ad)).enumerate()
                    {
                        match decode_slot(config, phase, a) {
                            Ok(action) => *d = action,
                            Err(e) => return Some((c * chunk + j, e)),
                        }
                    }
                    None
                })
                .min_by_key(|(i, _)| *i);
            if let Some((i, e)) = first_bad {
                return Err(in_env(i)(e));
            }
            let info_rows: Vec<Option<InfoRows<'_>>> = match after {
                Some(_) => infos.rows().split(chunk).into_iter().map(Some).collect(),
                None => (0..n.div_ceil(chunk)).map(|_| None).collect(),
            };
            slots
                .par_chunks_mut(chunk)
                .zip(phases.par_chunks_mut(chunk))
                .zip(decoded.par_chunks(chunk))
                .zip(obs_out.par_chunks_mut(chunk * od))
                .zip(rewards.par_chunks_mut(chunk))
                .zip(terminated.par_chunks_mut(chunk))
                .zip(truncated.par_chunks_mut(chunk))
                .zip(final_obs.par_chunks_mut(chunk * od))
                .zip(info_rows)
                .enumerate()
                .try_for_each(
                    |(c, ((((((((slots, phases), acts), obs), rew), term), trunc), fin), infos))| {
                        let outs = Outputs {
                            phases,
                            infos,
                            obs,
                            final_obs: fin,
                            rewards: rew,
                            terminated: term,
                            truncated: trunc,
                            obs_dim: od,
                        };
                        step_chunk(slots, acts, mode, outs).map_err(|(j, e)| in_env(c * chunk + j)(e))
                    },
                )?;
            Ok(after.map(|after| after(infos)))
        })
    }
}

/// The decoded action of a slot in `phase` (the default for one being
/// autoreset, whose action is ignored unread).
#[inline]
fn decode_slot(config: &EnvConfig, phase: Phase, action: &[f64]) -> Result<Action, EnvError> {
    match phase {
        Phase::PendingReset => Ok(Action::default()),
        Phase::NeedsReset => Err(EnvError::NeedsReset("has not started")),
        Phase::Running => crate::env::action::decode(config, action),
    }
}

/// Envs stepped together by [`step_chunk`]: their rides advance in one
/// [`Ride::advance_many`] call (two SIMD groups of [`crate::sim::LANES`]);
/// a small group keeps their states in L1.
const GROUP: usize = 16;

/// The output rows of a chunk of envs.
struct Outputs<'a> {
    phases: &'a mut [Phase],
    /// The info rows to write, for [`Batch::step_with_infos`].
    infos: Option<InfoRows<'a>>,
    obs: &'a mut [f32],
    final_obs: &'a mut [f32],
    rewards: &'a mut [f64],
    terminated: &'a mut [bool],
    truncated: &'a mut [bool],
    obs_dim: usize,
}

/// Steps a chunk of slots, [`GROUP`] at a time: the bookkeeping of each env
/// (autoreset, action, episode end, observation) is exactly that of
/// [`Env::step_action`] on its own; only the ride integration in between runs
/// for the whole group at once. The first error is returned with the index of
/// its env in the chunk (the other envs of its group still complete their step).
fn step_chunk(
    slots: &mut [Slot],
    actions: &[Action],
    mode: AutoresetMode,
    mut out: Outputs<'_>,
) -> Result<(), (usize, EnvError)> {
    let od = out.obs_dim;
    let mut first_err: Option<(usize, EnvError)> = None;
    fn record(j: usize, e: EnvError, first_err: &mut Option<(usize, EnvError)>) {
        if first_err.is_none() {
            *first_err = Some((j, e));
        }
    }
    for (g, group) in slots.chunks_mut(GROUP).enumerate() {
        let base = g * GROUP;
        // Before the rides move: autoresets (NextStep), actions and controls.
        let mut pending: [Option<PendingStep>; GROUP] = [None; GROUP];
        for (k, slot) in group.iter_mut().enumerate() {
            let j = base + k;
            slot.has_final = false;
            if slot.pending_reset {
                let obs = &mut out.obs[j * od..(j + 1) * od];
                if let Err(e) = reset_slot(slot, obs) {
                    record(j, e, &mut first_err);
                }
                out.rewards[j] = 0.0;
                out.terminated[j] = false;
                out.truncated[j] = false;
                continue;
            }
            match slot.env.begin_step(actions[j]) {
                Ok(p) => pending[k] = Some(p),
                Err(e) => record(j, e, &mut first_err),
            }
        }
        // The rides of the envs that step, together.
        let mut rides: Vec<&mut Ride> = Vec::with_capacity(GROUP);
        rides.extend(
            group
                .iter_mut()
                .zip(&pending)
                .filter(|(_, p)| p.is_some())
                .filter_map(|(slot, _)| slot.env.ride_mut()),
        );
        Ride::advance_many(&mut rides);
        drop(rides);
        // After: episode end, reward, autoreset (SameStep), observation.
        for (k, (slot, p)) in group.iter_mut().zip(pending).enumerate() {
            let Some(p) = p else { continue };
            let j = base + k;
            let obs = &mut out.obs[j * od..(j + 1) * od];
            let fin = &mut out.final_obs[j * od..(j + 1) * od];
            match finish_slot(slot, p, mode, obs, fin) {
                Ok(r) => {
                    out.rewards[j] = r.reward;
                    out.terminated[j] = r.terminated;
                    out.truncated[j] = r.truncated;
                }
                Err(e) => record(j, e, &mut first_err),
            }
        }
        // While the group's envs are in cache: what the next step does with
        // them, and their infos.
        for (k, slot) in group.iter().enumerate() {
            out.phases[base + k] = Phase::of(slot);
            if let Some(infos) = &mut out.infos {
                infos.set(base + k, slot.env.info());
            }
        }
        if first_err.is_some() {
            break;
        }
    }
    first_err.map_or(Ok(()), Err)
}

/// The autoreset of a slot that ended in the previous step (`NextStep`).
#[inline]
fn reset_slot(slot: &mut Slot, obs: &mut [f32]) -> Result<(), EnvError> {
    slot.env.reset_resolved(None, &slot.options)?;
    slot.pending_reset = false;
    slot.env.write_observation(obs)
}

/// The rest of a step after the ride advanced: the env's own bookkeeping,
/// then the autoreset of `mode` and the observation.
#[inline]
fn finish_slot(
    slot: &mut Slot,
    pending: PendingStep,
    mode: AutoresetMode,
    obs: &mut [f32],
    final_obs: &mut [f32],
) -> Result<StepResult, EnvError> {
    let r = slot.env.finish_step(pending)?;
    if r.terminated || r.truncated {
        match mode {
            AutoresetMode::NextStep => slot.pending_reset = true,
            AutoresetMode::SameStep => {
                slot.env.write_observation(final_obs)?;
                if let Some(info) = slot.env.info() {
                    slot.final_info = *info;
                }
                if let Some(stats) = slot.env.episode_stats() {
                    slot.final_stats.clone_from(stats);
                }
                slot.has_final = true;
                slot.env.reset_resolved(None, &slot.options)?;
            }
        }
    }
    slot.env.write_observation(obs)?;
    Ok(r)
}

//! The batch against N single envs, bit for bit.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use velogym_core::batch::{AutoresetMode, Batch, InfoColumns};
use velogym_core::env::*;

const N: usize = 6;

/// Short episodes, so a few hundred steps contain many autoresets of every kind.
fn config(task: Task, mode: ActionMode) -> EnvConfig {
    let mut c = EnvConfig {
        task,
        action_mode: mode,
        lookahead_m: vec![20.0],
        ..EnvConfig::default()
    };
    c.randomization.course.length_m = [100.0, 300.0];
    c.randomization.course.segment_length_m = [20.0, 100.0];
    c.randomization.course.max_abs_grade = 0.3;
    c.randomization.course.roller_max_grade = 0.3;
    c.randomization.initial_speed_mps = [0.0, 6.0];
    c.episode.max_episode_steps = Some(120);
    c
}

fn actions(rng: &mut ChaCha8Rng, layout: &ActionLayout, n: usize) -> Vec<f64> {
    let mut out = Vec::new();
    for _ in 0..n {
        for c in &layout.components {
            out.push(match *c {
                ActionComponent::Continuous { .. } => rng.random_range(-1.2..1.2) * 0.3,
                ActionComponent::Discrete { n, .. } => f64::from(rng.random_range(0..n)),
            });
        }
    }
    out
}

struct Single {
    env: Env,
    pending: bool,
}

/// What one step of the batch gives for one env.
#[derive(Debug, PartialEq)]
struct Out {
    obs: Vec<u32>,
    reward: u64,
    terminated: bool,
    truncated: bool,
    info: StepInfo,
    final_obs: Option<Vec<u32>>,
    final_info: Option<StepInfo>,
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Gymnasium's autoreset semantics on one single env.
/// The columns of `infos` (`None`: no info), built directly from the keys'
/// values.
fn columns_of(infos: &[Option<StepInfo>]) -> InfoColumns {
    let value = |info: &Option<StepInfo>| info.unwrap_or_default();
    InfoColumns {
        floats: (0..StepInfo::FLOAT_KEYS.len())
            .map(|k| infos.iter().map(|i| value(i).float_values()[k]).collect())
            .collect(),
        ints: (0..StepInfo::INT_KEYS.len())
            .map(|k| infos.iter().map(|i| value(i).int_values()[k]).collect())
            .collect(),
        end_reasons: infos
            .iter()
            .enumerate()
            .filter_map(|(e, i)| i.and_then(|i| i.end_reason).map(|r| (e, r)))
            .collect(),
    }
}

fn single_step(s: &mut Single, action: &[f64], mode: AutoresetMode, opts: &ResetOptions) -> Out {
    if s.pending {
        s.env.reset(None, opts).unwrap();
        s.pending = false;
        return Out {
            obs: bits(&s.env.observation().unwrap()),
            reward: 0f64.to_bits(),
            terminated: false,
            truncated: false,
            info: *s.env.info().unwrap(),
            final_obs: None,
            final_info: None,
        };
    }
    let r = s.env.step(action).unwrap();
    let (mut final_obs, mut final_info) = (None, None);
    if r.terminated || r.truncated {
        match mode {
            AutoresetMode::NextStep => s.pending = true,
            AutoresetMode::SameStep => {
                final_obs = Some(bits(&s.env.observation().unwrap()));
                final_info = Some(*s.env.info().unwrap());
                s.env.reset(None, opts).unwrap();
            }
        }
    }
    Out {
        obs: bits(&s.env.observation().unwrap()),
        reward: r.reward.to_bits(),
        terminated: r.terminated,
        truncated: r.truncated,
        info: *s.env.info().unwrap(),
        final_obs,
        final_info,
    }
}

fn compare(
    task: Task,
    mode: ActionMode,
    autoreset: AutoresetMode,
    threads: usize,
    opts: &ResetOptions,
) -> usize {
    let cfg = config(task, mode);
    let mut batch = Batch::new(cfg.clone(), N, threads, autoreset).unwrap();
    assert_eq!(batch.threads(), threads);
    let seed = 1000;
    batch.reset(Some(seed), opts).unwrap();
    let mut singles: Vec<Single> = (0..N)
        .map(|i| {
            let mut env = Env::new(cfg.clone()).unwrap();
            env.reset(Some(seed + i as u64), opts).unwrap();
            Single { env, pending: false }
        })
        .collect();
    let (od, ad) = (batch.observation_dim(), batch.action_dim());
    let mut obs = vec![0.0f32; N * od];
    batch.write_observations(&mut obs).unwrap();
    for (i, s) in singles.iter().enumerate() {
        assert_eq!(
            bits(&obs[i * od..(i + 1) * od]),
            bits(&s.env.observation().unwrap())
        );
    }
    let infos: Vec<Option<StepInfo>> = singles.iter().map(|s| s.env.info().copied()).collect();
    assert!(batch.started());
    assert_eq!(
        batch.info_columns(),
        columns_of(&infos),
        "info columns after reset"
    );
    let layout = singles[0].env.action_layout();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (mut rew, mut term, mut trunc) = (vec![0.0; N], vec![false; N], vec![false; N]);
    let mut ends = 0;
    for t in 0..600 {
        let acts = actions(&mut rng, &layout, N);
        let columns = if t % 2 == 0 {
            let c = batch.step_with_infos(&acts, &mut obs, &mut rew, &mut term, &mut trunc);
            Some(c.unwrap())
        } else {
            batch
                .step(&acts, &mut obs, &mut rew, &mut term, &mut trunc)
                .unwrap();
            None
        };
        let mut infos = Vec::new();
        let mut final_infos = Vec::new();
        for (i, s) in singles.iter_mut().enumerate() {
            let want = single_step(s, &acts[i * ad..(i + 1) * ad], autoreset, opts);
            infos.push(Some(want.info));
            final_infos.push(want.final_info);
            let got = Out {
                obs: bits(&obs[i * od..(i + 1) * od]),
                reward: rew[i].to_bits(),
                terminated: term[i],
                truncated: trunc[i],
                info: *batch.info(i).unwrap(),
                final_obs: batch.final_observation(i).map(bits),
                final_info: batch.final_info(i).copied(),
            };
            assert_eq!(
                got, want,
                "env {i}, {task:?} {mode:?} {autoreset:?} {threads} threads"
            );
            ends += usize::from(term[i] || trunc[i]);
        }
        let want = columns_of(&infos);
        assert_eq!(batch.info_columns(), want, "info columns, step {t}");
        if let Some(c) = columns {
            assert_eq!(c, want, "columns of step_with_infos, step {t}");
        }
        assert_eq!(
            batch.final_info_columns(),
            columns_of(&final_infos),
            "final infos, step {t}"
        );
    }
    ends
}

#[test]
fn batch_is_bit_identical_to_single_envs_for_1_and_2_threads_and_both_autoreset_modes() {
    for threads in [1, 2] {
        for autoreset in [AutoresetMode::NextStep, AutoresetMode::SameStep] {
            for (task, mode) in [
                (Task::Ride, ActionMode::Native),
                (Task::Cadence, ActionMode::MultiDiscrete),
                (Task::Shift, ActionMode::Box),
            ] {
                let ends = compare(task, mode, autoreset, threads, &ResetOptions::default());
                assert!(ends >= 20, "only {ends} episode ends: autoresets not exercised");
            }
        }
    }
}

#[test]
fn autoresets_keep_the_batch_options() {
    let opts = ResetOptions {
        target_cadence_rpm: Some(84.0),
        preset: Some(velogym_core::bike::Preset::Racing),
        ..ResetOptions::default()
    };
    for autoreset in [AutoresetMode::NextStep, AutoresetMode::SameStep] {
        assert!(compare(Task::Ride, ActionMode::Box, autoreset, 2, &opts) > 10);
    }
    let mut batch = Batch::new(
        config(Task::Ride, ActionMode::Native),
        3,
        1,
        AutoresetMode::SameStep,
    )
    .unwrap();
    batch.reset(Some(0), &opts).unwrap();
    // 3 envs × (9 base entries + 1 look-ahead).
    assert_eq!(batch.observation_dim(), 10);
    let (mut obs, mut rew, mut term, mut trunc) =
        (vec![0.0; 30], vec![0.0; 3], vec![false; 3], vec![false; 3]);
    for _ in 0..300 {
        batch
            .step(
                &[0.0, 2.0, 0.0, 2.0, 0.0, 2.0],
                &mut obs,
                &mut rew,
                &mut term,
                &mut trunc,
            )
            .unwrap();
        for i in 0..3 {
            assert_eq!(batch.env(i).unwrap().scenario().unwrap().target_cadence_rpm, 84.0);
        }
    }
}

#[test]
fn seeds_are_seed_plus_index_and_none_continues() {
    let cfg = EnvConfig::default();
    let mut batch = Batch::new(cfg.clone(), 4, 2, AutoresetMode::NextStep).unwrap();
    batch.reset(Some(u64::MAX - 1), &ResetOptions::default()).unwrap();
    for i in 0..4u64 {
        let mut e = Env::new(cfg.clone()).unwrap();
        e.reset(Some((u64::MAX - 1).wrapping_add(i)), &ResetOptions::default())
            .unwrap();
        assert_eq!(batch.env(i as usize).unwrap().scenario(), e.scenario());
        e.reset(None, &ResetOptions::default()).unwrap();
        let want = e.scenario().cloned();
        let mut b2 = Batch::new(cfg.clone(), 4, 1, AutoresetMode::NextStep).unwrap();
        b2.reset(Some(u64::MAX - 1), &ResetOptions::default()).unwrap();
        b2.reset(None, &ResetOptions::default()).unwrap();
        assert_eq!(b2.env(i as usize).unwrap().scenario().cloned(), want);
    }
    // Unseeded batches still differ between envs (stream i seeded from i).
    let mut b = Batch::new(cfg, 2, 1, AutoresetMode::NextStep).unwrap();
    b.reset(None, &ResetOptions::default()).unwrap();
    assert_ne!(b.env(0).unwrap().scenario(), b.env(1).unwrap().scenario());
}

#[test]
fn bad_input_is_an_error_that_changes_nothing() {
    let cfg = config(Task::Ride, ActionMode::Native);
    assert!(Batch::new(cfg.clone(), 0, 1, AutoresetMode::NextStep)
        .unwrap_err()
        .to_string()
        .contains("num_envs = 0"));
    let mut batch = Batch::new(cfg.clone(), 3, 2, AutoresetMode::NextStep).unwrap();
    // 3 envs × (9 base entries + 1 look-ahead).
    assert_eq!(batch.observation_dim(), 10);
    let (mut obs, mut rew, mut term, mut trunc) =
        (vec![0.0; 30], vec![0.0; 3], vec![false; 3], vec![false; 3]);
    let good = [0.0, 2.0, 0.0, 2.0, 0.0, 2.0];
    let err = batch
        .step(&good, &mut obs, &mut rew, &mut term, &mut trunc)
        .unwrap_err()
        .to_string();
    assert!(err.contains("env 0: the episode has not started"), "{err}");
    batch.reset(Some(9), &ResetOptions::default()).unwrap();
    let err = batch
        .step(&good[..5], &mut obs, &mut rew, &mut term, &mut trunc)
        .unwrap_err()
        .to_string();
    assert_eq!(err, "actions buffer has length 5; expected 6");
    let err = batch
        .step(&good, &mut obs[..29], &mut rew, &mut term, &mut trunc)
        .unwrap_err()
        .to_string();
    assert_eq!(err, "observations buffer has length 29; expected 30");
    assert!(batch
        .step(&good, &mut obs, &mut rew[..2], &mut term, &mut trunc)
        .is_err());
    let bad = [0.0, 2.0, 0.0, 2.0, f64::NAN, 2.0];
    let err = batch
        .step(&bad, &mut obs, &mut rew, &mut term, &mut trunc)
        .unwrap_err()
        .to_string();
    assert_eq!(err, "env 2: action[0] (force_change) = NaN is not finite");
    let err = batch
        .reset(
            None,
            &ResetOptions {
                gear: Some(11),
                ..ResetOptions::default()
            },
        )
        .unwrap_err()
        .to_string();
    assert!(err.contains("options.gear = 11"), "{err}");
    // Nothing moved: the batch still matches fresh singles.
    for _ in 0..50 {
        batch
            .step(&good, &mut obs, &mut rew, &mut term, &mut trunc)
            .unwrap();
    }
    let mut e = Env::new(cfg).unwrap();
    e.reset(Some(11), &ResetOptions::default()).unwrap();
    for _ in 0..50 {
        e.step(&[0.0, 2.0]).unwrap();
    }
    assert_eq!(batch.env(2).unwrap().info(), e.info());
}

#[test]
fn a_batch_above_the_memory_budget_is_refused_before_allocating() {
    let cfg = EnvConfig::for_task(Task::Ride);
    let n = velogym_core::batch::MAX_ENVS;
    let bytes = Batch::estimated_bytes(&cfg, n);
    assert!(bytes > velogym_core::batch::MAX_BATCH_BYTES, "{bytes}");
    let err = Batch::new(cfg.clone(), n, 1, AutoresetMode::NextStep)
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("num_envs = 16777216 needs an estimated ")
            && err.contains("above the limit of 8589934592 bytes (8.0 GiB)"),
        "{err}"
    );
    assert!(Batch::estimated_bytes(&cfg, 1024) < velogym_core::batch::MAX_BATCH_BYTES);
}

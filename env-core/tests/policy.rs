//! Integration tests of the baseline policies (`velogym_core::policy`).

use velogym_core::env::observation::{FORCE_FRACTION, GEAR, TARGET_CADENCE};
use velogym_core::env::*;
use velogym_core::policy::*;

const ALL_TASKS: [Task; 3] = [Task::Cadence, Task::Shift, Task::Ride];
const ALL_MODES: [ActionMode; 3] = [ActionMode::Native, ActionMode::Box, ActionMode::MultiDiscrete];

fn all_policies() -> Vec<PolicyConfig> {
    vec![
        PolicyConfig::FuzzyForce {},
        PolicyConfig::fuzzy_shift(),
        PolicyConfig::fuzzy_both(),
        PolicyConfig::pid(),
        PolicyConfig::pid_both(),
        PolicyConfig::threshold_shift(),
        PolicyConfig::hold(),
        PolicyConfig::Constant {
            force_change: 0.03,
            shift: 0,
        },
    ]
}

fn env_config(task: Task, mode: ActionMode) -> EnvConfig {
    EnvConfig {
        task,
        action_mode: mode,
        ..EnvConfig::default()
    }
}

fn applies(p: &PolicyConfig, task: Task) -> bool {
    match p {
        PolicyConfig::FuzzyForce {} | PolicyConfig::Pid { .. } => task.controls_force(),
        PolicyConfig::FuzzyShift { .. } | PolicyConfig::ThresholdShift(_) => task.controls_gear(),
        PolicyConfig::FuzzyBoth { .. } | PolicyConfig::PidBoth(_) => task == Task::Ride,
        PolicyConfig::Constant { force_change, shift } => {
            (task.controls_force() || *force_change == 0.0) && (task.controls_gear() || *shift == 0)
        }
    }
}

/// Steps `env` with `a`, resetting (without a seed) and clearing env `i`'s
/// policy state when the episode ends.
fn step_or_reset(env: &mut Env, a: &[f64], policies: &mut [&mut Policy], i: usize) {
    let r = env.step(a).unwrap();
    if r.terminated || r.truncated {
        env.reset(None, &ResetOptions::default()).unwrap();
        for p in policies.iter_mut() {
            p.reset_env(i).unwrap();
        }
    }
}

#[test]
fn every_policy_gives_valid_actions_for_every_applicable_task_and_mode() {
    // At the v1 default max_force_change (0.1) and at the thesis's scale (1),
    // with which the fuzzy and PID baselines are evaluated.
    for (p, max_force_change) in all_policies()
        .into_iter()
        .flat_map(|p| [(p.clone(), DEFAULT_MAX_FORCE_CHANGE), (p, 1.0)])
    {
        for task in ALL_TASKS {
            for mode in ALL_MODES {
                for normalize in [false, true] {
                    let mut cfg = env_config(task, mode);
                    cfg.max_force_change = max_force_change;
                    cfg.normalize = normalize;
                    cfg.lookahead_m = vec![20.0];
                    cfg.episode.max_episode_steps = Some(400);
                    if !applies(&p, task) {
                        let e = Policy::new(p.clone(), &cfg, 1).unwrap_err();
                        assert!(matches!(
                            e,
                            PolicyError::NotApplicable { .. } | PolicyError::Invalid { .. }
                        ));
                        continue;
                    }
                    let mut env = Env::new(cfg.clone()).unwrap();
                    let mut pol = Policy::new(p.clone(), &cfg, 1).unwrap();
                    assert_eq!(pol.action_dim(), env.action_dim());
                    assert_eq!(pol.observation_dim(), env.observation_dim());
                    env.reset(Some(11), &ResetOptions::default()).unwrap();
                    let mut shifts = 0;
                    for _ in 0..1000 {
                        let obs = env.observation().unwrap();
                        let wanted = pol.clone().desired_action(0, &obs).unwrap();
                        let a = pol.predict(&obs).unwrap();
                        let got = env
                            .decode_action(&a)
                            .unwrap_or_else(|e| panic!("{} {task:?} {mode:?}: {a:?} invalid: {e}", p.kind()));
                        // The decoded action is the wanted one, clipped to
                        // ±max_force_change (MultiDiscrete: the nearest of
                        // the 21 levels, at most half a level step off).
                        assert_eq!(got.shift, wanted.shift, "{} {task:?} {mode:?}", p.kind());
                        let m = max_force_change;
                        let tol = match mode {
                            ActionMode::MultiDiscrete => m / f64::from(cfg.force_levels - 1) + 1e-12,
                            _ => 1e-12,
                        };
                        assert!(
                            (got.force_change - wanted.force_change.clamp(-m, m)).abs() <= tol,
                            "{} {task:?} {mode:?} m={m}: {got:?} vs {wanted:?}",
                            p.kind()
                        );
                        assert!(got.force_change.abs() <= m);
                        if !task.controls_force() {
                            assert_eq!(got.force_change, 0.0);
                        }
                        if !task.controls_gear() {
                            assert_eq!(got.shift, 0);
                        }
                        shifts += got.shift.abs();
                        step_or_reset(&mut env, &a, &mut [&mut pol], 0);
                    }
                    if matches!(
                        p,
                        PolicyConfig::FuzzyShift { .. } | PolicyConfig::FuzzyBoth { .. }
                    ) {
                        assert!(shifts > 0, "{} {task:?} {mode:?} never shifted", p.kind());
                    }
                }
            }
        }
    }
}

#[test]
fn inapplicable_combinations_and_bad_parameters_are_errors_that_name_them() {
    let msg = |p: PolicyConfig, task: Task| {
        Policy::new(p, &EnvConfig::for_task(task), 1)
            .unwrap_err()
            .to_string()
    };
    let m = msg(PolicyConfig::fuzzy_shift(), Task::Cadence);
    assert!(m.contains("fuzzy_shift") && m.contains("cadence"), "{m}");
    let m = msg(PolicyConfig::FuzzyForce {}, Task::Shift);
    assert!(m.contains("fuzzy_force") && m.contains("shift"), "{m}");
    let m = msg(PolicyConfig::pid(), Task::Shift);
    assert!(m.contains("pid") && m.contains("shift"), "{m}");
    for t in [Task::Cadence, Task::Shift] {
        let m = msg(PolicyConfig::pid_both(), t);
        assert!(
            m.contains("pid_both") && m.contains(t.name()) && m.contains("ride"),
            "{m}"
        );
        let m = msg(PolicyConfig::fuzzy_both(), t);
        assert!(
            m.contains("fuzzy_both") && m.contains(t.name()) && m.contains("ride"),
            "{m}"
        );
    }
    let m = msg(
        PolicyConfig::Constant {
            force_change: 0.0,
            shift: 1,
        },
        Task::Cadence,
    );
    assert!(m.contains("constant.shift"), "{m}");
    let m = msg(
        PolicyConfig::Constant {
            force_change: 0.1,
            shift: 0,
        },
        Task::Shift,
    );
    assert!(m.contains("constant.force_change"), "{m}");
    let m = msg(
        PolicyConfig::Constant {
            force_change: 0.0,
            shift: 3,
        },
        Task::Ride,
    );
    assert!(m.contains("constant.shift = 3") && m.contains("-2..=2"), "{m}");
    let m = msg(
        PolicyConfig::Pid {
            kp: -1.0,
            ki: 0.0,
            kd: 0.0,
        },
        Task::Ride,
    );
    assert!(m.contains("pid.kp = -1"), "{m}");
    let m = msg(
        PolicyConfig::FuzzyShift {
            min_shift_interval_s: f64::NAN,
        },
        Task::Shift,
    );
    assert!(m.contains("fuzzy_shift.min_shift_interval_s"), "{m}");
    for (json, field, range) in [
        (
            r#"{"kind": "pid_both", "up_threshold_rpm": -1}"#,
            "pid_both.up_threshold_rpm = -1",
            "[0, 100] rpm",
        ),
        (
            r#"{"kind": "pid_both", "persistence_s": 90}"#,
            "pid_both.persistence_s = 90",
            "[0, 60] s",
        ),
        (
            r#"{"kind": "pid_both", "min_interval_s": 1e20}"#,
            "pid_both.min_interval_s = 1e20",
            "[0, 600] s",
        ),
    ] {
        let m = Policy::from_json(json, r#"{"task": "ride"}"#, 1)
            .unwrap_err()
            .to_string();
        assert!(m.contains(field) && m.contains(range), "{m}");
    }
    let m = Policy::new(PolicyConfig::hold(), &EnvConfig::default(), 0)
        .unwrap_err()
        .to_string();
    assert!(m.contains("num_envs = 0"), "{m}");
    let m = Policy::from_json(r#"{"kind": "pid", "kq": 1}"#, "{}", 1)
        .unwrap_err()
        .to_string();
    assert!(m.contains("kq"), "{m}");
    let m = Policy::from_json(r#"{"kind": "pid"}"#, r#"{"taks": "ride"}"#, 1)
        .unwrap_err()
        .to_string();
    assert!(m.contains("taks"), "{m}");
    // Env configuration errors pass through.
    let cfg = EnvConfig {
        max_force_change: 2.0,
        ..EnvConfig::default()
    };
    let m = Policy::new(PolicyConfig::pid(), &cfg, 1).unwrap_err().to_string();
    assert!(m.contains("max_force_change"), "{m}");
}

#[test]
fn bad_observations_and_buffers_are_errors_that_change_nothing() {
    let cfg = EnvConfig::default();
    let mut env = Env::new(cfg.clone()).unwrap();
    env.reset(Some(1), &ResetOptions::default()).unwrap();
    let obs = env.observation().unwrap();
    let mut pol = Policy::new(PolicyConfig::fuzzy_both(), &cfg, 3).unwrap();
    // v1: 9 base entries (index 8 is the cadence error).
    assert_eq!(obs.len(), 9);
    let m = pol.predict(&obs[..5]).unwrap_err().to_string();
    assert!(m.contains("observation has length 5; expected 9"), "{m}");
    let m = pol.predict(&obs[..8]).unwrap_err().to_string();
    assert!(m.contains("observation has length 8; expected 9"), "{m}");
    let mut bad = obs.clone();
    bad[1] = f32::NAN;
    let m = pol.predict(&bad).unwrap_err().to_string();
    assert!(m.contains("observation[1] (cadence_rate_rpm_s) = NaN"), "{m}");
    let mut bad = obs.clone();
    bad[TARGET_CADENCE] = 0.0;
    let m = pol.predict(&bad).unwrap_err().to_string();
    assert!(m.contains("target_cadence_rpm") && m.contains("(0, 300]"), "{m}");
    let m = pol.predict_into(3, &obs, &mut [0.0; 2]).unwrap_err().to_string();
    assert!(m.contains("env index 3 is outside 0..3"), "{m}");
    let m = pol.predict_into(0, &obs, &mut [0.0; 3]).unwrap_err().to_string();
    assert!(m.contains("action has length 3; expected 2"), "{m}");
    let batch: Vec<f32> = obs.iter().chain(&obs).chain(&obs).copied().collect();
    let mut out = [7.0; 6];
    let m = pol.predict_batch(&batch[..16], &mut out).unwrap_err().to_string();
    assert!(
        m.contains("observations (3 envs × 9) has length 16; expected 27"),
        "{m}"
    );
    let m = pol.predict_batch(&batch, &mut out[..4]).unwrap_err().to_string();
    assert!(m.contains("actions (3 envs × 2) has length 4; expected 6"), "{m}");
    // A bad row: reported with the lowest bad index; nothing written, no state changed.
    let mut rows = batch.clone();
    rows[2 * 9] = f32::INFINITY; // env 2, cadence
    rows[9 + 2] = f32::NAN; // env 1, speed
    let before = pol.clone();
    let m = pol.predict_batch(&rows, &mut out).unwrap_err().to_string();
    assert!(m.starts_with("env 1: observation[2] (speed_mps)"), "{m}");
    assert_eq!(out, [7.0; 6]);
    let (mut a, mut b) = ([0.0; 6], [0.0; 6]);
    pol.predict_batch(&batch, &mut a).unwrap();
    before.clone().predict_batch(&batch, &mut b).unwrap();
    assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits));
}

/// Runs `n` envs of `cfg` (seeds 100 + i) for `steps` steps with the
/// batched policy, checking each step against `n` single policies, bit for
/// bit; returns the batched actions of every step.
fn batched_vs_single(cfg: &EnvConfig, p: &PolicyConfig, n: usize, steps: usize) -> Vec<u64> {
    let mut envs: Vec<Env> = (0..n)
        .map(|i| {
            let mut e = Env::new(cfg.clone()).unwrap();
            e.reset(Some(100 + i as u64), &ResetOptions::default()).unwrap();
            e
        })
        .collect();
    let mut batch = Policy::new(p.clone(), cfg, n).unwrap();
    let mut singles: Vec<Policy> = (0..n).map(|_| Policy::new(p.clone(), cfg, 1).unwrap()).collect();
    let (od, ad) = (batch.observation_dim(), batch.action_dim());
    let mut obs = vec![0.0f32; n * od];
    let mut actions = vec![0.0; n * ad];
    let mut record = Vec::new();
    for _ in 0..steps {
        for (e, row) in envs.iter().zip(obs.chunks_mut(od)) {
            e.write_observation(row).unwrap();
        }
        batch.predict_batch(&obs, &mut actions).unwrap();
        for (i, (e, single)) in envs.iter_mut().zip(singles.iter_mut()).enumerate() {
            let a = single.predict(&obs[i * od..(i + 1) * od]).unwrap();
            let b = &actions[i * ad..(i + 1) * ad];
            assert_eq!(
                a.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                b.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
                "{} env {i}",
                p.kind()
            );
            let r = e.step(b).unwrap();
            if r.terminated || r.truncated {
                e.reset(None, &ResetOptions::default()).unwrap();
                batch.reset_env(i).unwrap();
                single.reset();
            }
        }
        record.extend(actions.iter().map(|x| x.to_bits()));
    }
    record
}

#[test]
fn batched_equals_single_bit_for_bit_for_any_thread_count() {
    let n = PARALLEL_MIN_ENVS + 44; // parallel path
    for (task, mode, p) in [
        (Task::Ride, ActionMode::Box, PolicyConfig::fuzzy_both()),
        (Task::Ride, ActionMode::MultiDiscrete, PolicyConfig::pid()),
        (Task::Ride, ActionMode::Native, PolicyConfig::pid_both()),
        (Task::Shift, ActionMode::Native, PolicyConfig::fuzzy_shift()),
        (Task::Cadence, ActionMode::Native, PolicyConfig::FuzzyForce {}),
    ] {
        let mut cfg = env_config(task, mode);
        cfg.episode.max_episode_steps = Some(60); // episode ends and resets within the run
        let runs: Vec<Vec<u64>> = [1, 3]
            .iter()
            .map(|&threads| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap()
                    .install(|| batched_vs_single(&cfg, &p, n, 90))
            })
            .collect();
        assert_eq!(runs[0], runs[1], "{}", p.kind());
    }
    // And the sequential path (small batches).
    let cfg = env_config(Task::Ride, ActionMode::Native);
    batched_vs_single(&cfg, &PolicyConfig::fuzzy_both(), 5, 300);
    batched_vs_single(&cfg, &PolicyConfig::pid_both(), 5, 300);
}

#[test]
fn normalized_observations_give_the_same_decisions_as_raw_ones() {
    for p in [
        PolicyConfig::fuzzy_both(),
        PolicyConfig::pid(),
        PolicyConfig::pid_both(),
        PolicyConfig::FuzzyForce {},
    ] {
        // max_force_change 1: the scale the fuzzy and PID baselines were
        // tuned on (v0's default; v1's is 0.1).
        let raw_cfg = EnvConfig {
            max_force_change: 1.0,
            ..env_config(Task::Ride, ActionMode::Native)
        };
        let norm_cfg = EnvConfig {
            normalize: true,
            ..raw_cfg.clone()
        };
        let mut raw_env = Env::new(raw_cfg.clone()).unwrap();
        let mut norm_env = Env::new(norm_cfg.clone()).unwrap();
        let mut raw_pol = Policy::new(p.clone(), &raw_cfg, 1).unwrap();
        let mut norm_pol = Policy::new(p.clone(), &norm_cfg, 1).unwrap();
        raw_env.reset(Some(5), &ResetOptions::default()).unwrap();
        norm_env.reset(Some(5), &ResetOptions::default()).unwrap();
        let (mut shifts, mut max_df) = (0, 0.0f64);
        // v1: the normalized Box is the image of the raw bounds under
        // (x − center) / scale, not [−1, 1].
        let (low, high) = norm_env.observation_layout().space_bounds();
        assert_eq!(norm_pol.observation_layout(), &norm_env.observation_layout());
        for _ in 0..2000 {
            let ro = raw_env.observation().unwrap();
            let no = norm_env.observation().unwrap();
            assert!(
                no.iter()
                    .zip(low.iter().zip(&high))
                    .all(|(x, (l, h))| l <= x && x <= h),
                "{no:?}"
            );
            let layout = norm_pol.observation_layout().clone();
            let s = read_observation(&layout, &no).unwrap();
            assert_eq!(s.gear, ro[GEAR] as usize);
            assert!((s.force_fraction - f64::from(ro[FORCE_FRACTION])).abs() < 1e-6);
            assert!((s.target_cadence_rpm - f64::from(ro[TARGET_CADENCE])).abs() < 1e-4);
            let a = raw_pol.desired_action(0, &ro).unwrap();
            let b = norm_pol.desired_action(0, &no).unwrap();
            assert_eq!(a.shift, b.shift, "{}", p.kind());
            max_df = max_df.max((a.force_change - b.force_change).abs());
            shifts += a.shift.abs();
            // Both envs take the raw policy's action, so they stay in lockstep.
            let mut act = [0.0; 2];
            encode_action_into(&raw_cfg, &a, &mut act).unwrap();
            let r = raw_env.step(&act).unwrap();
            norm_env.step(&act).unwrap();
            if r.terminated || r.truncated {
                break;
            }
        }
        assert!(max_df < 1e-3, "{}: {max_df}", p.kind());
        if matches!(p, PolicyConfig::FuzzyBoth { .. }) {
            assert!(shifts > 0);
        }
    }
}

#[test]
fn the_shifter_keeps_its_minimum_interval_and_reset_clears_the_state() {
    let cfg = env_config(Task::Shift, ActionMode::Native);
    let mut env = Env::new(cfg.clone()).unwrap();
    let p = PolicyConfig::FuzzyShift {
        min_shift_interval_s: 2.0,
    };
    let mut pol = Policy::new(p.clone(), &cfg, 1).unwrap();
    // Start in the hardest gear at a crawl: the shifter must shift down, 2 s apart.
    let opts = ResetOptions {
        gear: Some(8),
        initial_speed_mps: Some(3.0),
        ..ResetOptions::default()
    };
    env.reset(Some(2), &opts).unwrap();
    let mut shift_steps = Vec::new();
    for k in 0..300 {
        let obs = env.observation().unwrap();
        let a = pol.predict(&obs).unwrap();
        if a[0] != 2.0 {
            shift_steps.push(k);
        }
        env.step(&a).unwrap();
    }
    assert!(shift_steps.len() >= 2, "{shift_steps:?}");
    assert_eq!(shift_steps[0], 0, "the first shift is immediate");
    assert!(
        shift_steps.windows(2).all(|w| w[1] - w[0] >= 20),
        "{shift_steps:?}"
    );
    // Right after a shift the policy holds; reset clears that, and a reset
    // policy acts like a fresh one.
    env.reset(Some(2), &opts).unwrap();
    let obs = env.observation().unwrap();
    let mut fresh = Policy::new(p, &cfg, 1).unwrap();
    // Forget the ride above, whose last shift may be recent.
    pol.reset();
    let first = pol.predict(&obs).unwrap();
    assert_ne!(first, [2.0], "shifts at once");
    assert_eq!(pol.predict(&obs).unwrap(), [2.0], "held: 0.1 s since the shift");
    pol.reset();
    assert_eq!(pol.predict(&obs).unwrap(), first);
    assert_eq!(fresh.predict(&obs).unwrap(), first);
    pol.reset_env(0).unwrap();
    assert_eq!(pol.predict(&obs).unwrap(), first);
    assert!(pol.reset_env(1).is_err());
}

#[test]
fn pid_both_shifts_one_gear_at_a_time_apart_and_reset_clears_its_timers() {
    let cfg = EnvConfig {
        max_force_change: 1.0,
        ..env_config(Task::Ride, ActionMode::MultiDiscrete)
    };
    let params = PidBothParams {
        persistence_s: 0.3,
        min_interval_s: 1.5,
        ..PidBothParams::default()
    };
    let p = PolicyConfig::PidBoth(params);
    let mut env = Env::new(cfg.clone()).unwrap();
    let mut pol = Policy::new(p.clone(), &cfg, 1).unwrap();
    // The hardest gear at a crawl: it must shift down, one gear at a time,
    // after 0.3 s beyond the threshold and then at least 1.5 s apart.
    let opts = ResetOptions {
        gear: Some(8),
        initial_speed_mps: Some(3.0),
        ..ResetOptions::default()
    };
    env.reset(Some(2), &opts).unwrap();
    let mut shift_steps = Vec::new();
    let first_obs = env.observation().unwrap();
    for k in 0..300 {
        let obs = env.observation().unwrap();
        let a = pol.predict(&obs).unwrap();
        let shift = env.decode_action(&a).unwrap().shift;
        assert!(shift.abs() <= 1, "{shift}");
        if shift != 0 {
            shift_steps.push(k);
        }
        if env.step(&a).unwrap().terminated {
            break;
        }
    }
    assert!(shift_steps.len() >= 2, "{shift_steps:?}");
    assert_eq!(shift_steps[0], 3, "0.3 s beyond the threshold: the 4th step");
    assert!(
        shift_steps.windows(2).all(|w| w[1] - w[0] >= 15),
        "{shift_steps:?}"
    );
    // A reset policy acts as a fresh one on the episode's first observation.
    let mut fresh = Policy::new(p, &cfg, 1).unwrap();
    pol.reset();
    for _ in 0..5 {
        assert_eq!(
            pol.predict(&first_obs).unwrap(),
            fresh.predict(&first_obs).unwrap()
        );
    }
}

#[test]
fn pid_starts_bumplessly_and_does_not_wind_up() {
    // max_force_change 1 (set explicitly): the scale the PID was tuned on
    // (v0's default; v1's default 0.1 is checked below).
    let cfg = EnvConfig {
        max_force_change: 1.0,
        ..env_config(Task::Cadence, ActionMode::Native)
    };
    let mut pol = Policy::new(PolicyConfig::pid(), &cfg, 1).unwrap();
    // obs: cadence, rate 0, speed 5, grade 0, target 90, gear 4, force,
    // 200 W, cadence error 90 − cadence (v1's index 8).
    let obs = |cadence: f32, force: f32| [cadence, 0.0, 5.0, 0.0, 90.0, 4.0, force, 200.0, 90.0 - cadence];
    assert_eq!(obs(60.0, 0.4).len(), pol.observation_dim());
    let a = pol.predict(&obs(60.0, 0.4)).unwrap();
    // First step: only the integral's increment ki e dt.
    let expected = DEFAULT_PID_KI * 30.0 * 0.1;
    assert!((a[0] - expected).abs() < 1e-9, "{a:?}");
    // Stuck below the target at full force for a long time (a steep climb):
    // the force saturates at 1 and stays there, and the integral does not
    // wind up, so the force drops as soon as the cadence overshoots.
    let mut f = 0.4 + a[0];
    for k in 0..1000 {
        let a = pol.predict(&obs(60.0, f as f32)).unwrap();
        f = (f + a[0]).clamp(0.0, 1.0);
        if k > 100 {
            assert_eq!(f, 1.0);
            assert!(a[0].abs() < 1e-6, "{a:?}");
        }
    }
    let a = pol.predict(&obs(95.0, 1.0)).unwrap();
    assert!(a[0] < -0.1, "{a:?}");

    // At v1's default max_force_change 0.1 the command is also clipped to
    // f ± 0.1 (what the env can apply), with the same back-calculation.
    let cfg = env_config(Task::Cadence, ActionMode::Native);
    assert_eq!(cfg.max_force_change, 0.1);
    let mut pol = Policy::new(PolicyConfig::pid(), &cfg, 1).unwrap();
    let a = pol.predict(&obs(60.0, 0.4)).unwrap();
    // ki e dt = 0.04 · 30 · 0.1 = 0.12 > 0.1: clipped to +0.1 (Box value 1).
    assert!(expected > 0.1);
    assert!((a[0] - 1.0).abs() < 1e-9, "{a:?}");
    let mut f = 0.5;
    for k in 0..1000 {
        let a = pol.predict(&obs(60.0, f as f32)).unwrap();
        f = (f + 0.1 * a[0]).clamp(0.0, 1.0);
        if k > 100 {
            assert!(f > 1.0 - 1e-12, "{f}");
        }
    }
    // Without windup: at 95 rpm, u = kp (−5) + I with I = 1 − kp · 30 (from
    // the back-calculation at u = 1) − ki · 5 · 0.1 = 0.08, so u = −0.07 and
    // the command is clipped to 1 − 0.1: the largest drop, Box value −1. A
    // wound-up integral would keep u above 1 (action 0).
    let a = pol.predict(&obs(95.0, 1.0)).unwrap();
    assert!((a[0] + 1.0).abs() < 1e-9, "{a:?}");
}

/// The fixed hilly course of the closed-loop checks: 6 km with climbs of
/// 5 % and 6 % and descents of 3 % and 5 % in the first 2.8 km, a 2 m/s
/// steady headwind, a 75 kg rider on the sports bike, 42-tooth chainring,
/// target 90 rpm and 200 W, starting at 6 m/s in gear 4 (42/21). Gear 4 is
/// the gear nearest the target at the start (what Shift and Ride choose
/// anyway); v1's Cadence task would otherwise start in the gear of its
/// reachable window, see [`hilly_auto_gear`]. The Python test
/// (tests/test_baselines.py) uses the same options.
fn hilly() -> ResetOptions {
    ResetOptions {
        gear: Some(4),
        ..hilly_auto_gear()
    }
}

/// [`hilly`] without the start gear: each task's own choice (v1's Cadence:
/// the reachable gear).
fn hilly_auto_gear() -> ResetOptions {
    ResetOptions::from_json(
        r#"{
        "course": {"kind": "profile", "points": [
            [0, 0], [200, 0], [500, 15], [700, 15], [900, 5], [1100, 5], [1300, 17],
            [1500, 11], [1800, 11], [2100, -4], [2500, -4], [2800, 8], [6000, 8]]},
        "wind": {"mean_mps": 2.0},
        "rider_mass_kg": 75, "preset": "sports", "front_teeth": 42,
        "target_cadence_rpm": 90, "target_power_w": 200, "initial_speed_mps": 6
    }"#,
    )
    .unwrap()
}

/// Result of one closed-loop episode.
#[derive(Debug)]
struct Run {
    /// Mean |target − cadence| over the steps done, rpm.
    mean_abs_error_rpm: f64,
    steps: usize,
    end: Option<EndReason>,
    /// Gears shifted in total.
    shifts: i64,
    /// The episode's start gear.
    start_gear: usize,
}

/// Runs `policy` on `task` (native mode) over `course` for up to `steps`
/// control steps (0.1 s each).
fn closed_loop(task: Task, policy: PolicyConfig, steps: u64, course: &ResetOptions) -> Run {
    // max_force_change 1 (set explicitly; v1's default is 0.1): the scale the
    // thesis's fuzzy controllers and the PID were tuned on.
    let mut cfg = EnvConfig {
        max_force_change: 1.0,
        ..env_config(task, ActionMode::Native)
    };
    cfg.episode.max_episode_steps = Some(steps);
    let mut env = Env::new(cfg.clone()).unwrap();
    let mut pol = Policy::new(policy, &cfg, 1).unwrap();
    env.reset(Some(3), course).unwrap();
    let start_gear = env.scenario().unwrap().initial_gear;
    let (mut err, mut n, mut shifts) = (0.0, 0, 0);
    loop {
        let obs = env.observation().unwrap();
        let a = pol.predict(&obs).unwrap();
        let r = env.step(&a).unwrap();
        let info = env.info().unwrap();
        err += info.cadence_error_rpm.abs();
        shifts += info.shifted_gears.abs();
        n += 1;
        if r.terminated || r.truncated {
            return Run {
                mean_abs_error_rpm: err / n as f64,
                steps: n,
                end: info.end_reason,
                shifts,
                start_gear,
            };
        }
    }
}

/// Mean |cadence error| over 3000 steps (300 s) on the hilly course (gear 4
/// at the start, env `max_force_change = 1`), as measured (release and debug
/// builds give the same numbers; unchanged from v0):
///
/// | task | policy | mean \|error\| rpm | end |
/// | --- | --- | --- | --- |
/// | Cadence | constant | 33.1 | stalls on the 6 % climb after 596 steps |
/// | Cadence | fuzzy_force | 8.1 | time limit |
/// | Cadence | pid | 7.5 | time limit |
/// | Shift | constant | 32.3 | time limit |
/// | Shift | fuzzy_shift | 7.3 (77 gears shifted) | time limit |
/// | Ride | constant | 33.1 | stalls after 596 steps |
/// | Ride | fuzzy_force | 8.1 | time limit |
/// | Ride | pid | 7.5 | time limit |
/// | Ride | fuzzy_both | 1.7 (28 gears shifted) | time limit |
///
/// In a fixed gear most of the remaining error is on the descents, where
/// even zero force leaves the cadence above the target; shifting removes it.
///
/// With v1's own Cadence gear ([`hilly_auto_gear`]) the episode starts in
/// gear 1 (42/32): gears 1–4 all hold the target on the flats and climbs
/// (5300 of the 6000 m) and none on the 3 % and 5 % descents, and the tie
/// goes to the widest grade window, gear 1's (−0.7 % to +12.2 %). In the
/// easiest gear the descents' overspeed is a larger cadence error (22 rpm
/// per m/s against 15 in gear 4), so the errors grow:
///
/// | task | policy | mean \|error\| rpm | end |
/// | --- | --- | --- | --- |
/// | Cadence (gear 1) | constant | 59.6 | stalls after 599 steps |
/// | Cadence (gear 1) | fuzzy_force | 13.4 | time limit |
/// | Cadence (gear 1) | pid | 12.5 | time limit |
#[test]
fn baselines_hold_the_cadence_on_a_hilly_course_better_than_constant() {
    let run_on = |task, p: PolicyConfig, course: &ResetOptions| {
        let r = closed_loop(task, p.clone(), 3000, course);
        eprintln!("{:8} {:12} {r:?}", task.name(), p.kind());
        r
    };
    let run = |task, p| run_on(task, p, &hilly());
    let constant_cadence = run(Task::Cadence, PolicyConfig::hold());
    let constant_shift = run(Task::Shift, PolicyConfig::hold());
    let constant_ride = run(Task::Ride, PolicyConfig::hold());
    let fuzzy_force = run(Task::Cadence, PolicyConfig::FuzzyForce {});
    let pid = run(Task::Cadence, PolicyConfig::pid());
    let fuzzy_shift = run(Task::Shift, PolicyConfig::fuzzy_shift());
    let fuzzy_both = run(Task::Ride, PolicyConfig::fuzzy_both());
    let ride_pid = run(Task::Ride, PolicyConfig::pid());

    // Gear 4 is what Shift and Ride choose by themselves (nearest the target).
    for task in [Task::Shift, Task::Ride] {
        let auto = closed_loop(task, PolicyConfig::hold(), 1, &hilly_auto_gear());
        assert_eq!(auto.start_gear, 4, "{task:?}");
    }
    // The floor: holding the force stalls on the climb; holding the gear
    // (Shift) leaves the cadence ~32 rpm off.
    assert!(constant_cadence.mean_abs_error_rpm > 30.0, "{constant_cadence:?}");
    assert_eq!(constant_cadence.end, Some(EndReason::Stalled));
    assert!(constant_shift.mean_abs_error_rpm > 30.0, "{constant_shift:?}");
    assert!(constant_ride.mean_abs_error_rpm > 30.0, "{constant_ride:?}");
    for r in [&fuzzy_force, &pid, &fuzzy_shift, &fuzzy_both, &ride_pid] {
        assert_eq!(r.steps, 3000, "{r:?}");
        assert_eq!(r.end, Some(EndReason::TimeLimit), "{r:?}");
    }
    // Each baseline at most a third of Constant's error (measured: a quarter
    // or less).
    assert!(fuzzy_force.mean_abs_error_rpm < 9.0, "{fuzzy_force:?}");
    assert!(fuzzy_force.mean_abs_error_rpm < constant_cadence.mean_abs_error_rpm / 3.0);
    assert!(pid.mean_abs_error_rpm < 8.5, "{pid:?}");
    assert!(pid.mean_abs_error_rpm < constant_cadence.mean_abs_error_rpm / 3.0);
    assert!(ride_pid.mean_abs_error_rpm < constant_ride.mean_abs_error_rpm / 3.0);
    assert!(fuzzy_shift.mean_abs_error_rpm < 8.5, "{fuzzy_shift:?}");
    assert!(fuzzy_shift.mean_abs_error_rpm < constant_shift.mean_abs_error_rpm / 3.0);
    assert!(fuzzy_shift.shifts > 0 && constant_shift.shifts == 0);
    assert!(fuzzy_both.mean_abs_error_rpm < 2.5, "{fuzzy_both:?}");
    assert!(fuzzy_both.mean_abs_error_rpm < constant_ride.mean_abs_error_rpm / 10.0);
    assert!(fuzzy_both.mean_abs_error_rpm < fuzzy_force.mean_abs_error_rpm / 2.0);

    // v1's Cadence gear (second table): the baselines still hold the cadence
    // for the whole run, at most a third of Constant's error.
    let auto = hilly_auto_gear();
    let constant_auto = run_on(Task::Cadence, PolicyConfig::hold(), &auto);
    let fuzzy_auto = run_on(Task::Cadence, PolicyConfig::FuzzyForce {}, &auto);
    let pid_auto = run_on(Task::Cadence, PolicyConfig::pid(), &auto);
    for r in [&constant_auto, &fuzzy_auto, &pid_auto] {
        assert_eq!(r.start_gear, 1, "{r:?}");
    }
    assert_eq!(constant_auto.end, Some(EndReason::Stalled), "{constant_auto:?}");
    assert!(constant_auto.mean_abs_error_rpm > 30.0, "{constant_auto:?}");
    for r in [&fuzzy_auto, &pid_auto] {
        assert_eq!((r.steps, r.end), (3000, Some(EndReason::TimeLimit)), "{r:?}");
        assert!(r.mean_abs_error_rpm < 15.0, "{r:?}");
        assert!(
            r.mean_abs_error_rpm < constant_auto.mean_abs_error_rpm / 3.0,
            "{r:?}"
        );
    }
}

//! Integration tests of the baseline policies (`velogym_core::policy`).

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
        PolicyConfig::hold(),
    ]
}

fn env_config(task: Task, mode: ActionMode) -> EnvConfig {
    EnvConfig {
        task,
        action_mode: mode,
        ..EnvConfig::default()
    }
}

/// The fixed hilly course of the closed-loop checks: 6 km with climbs of
/// 4–6 % and descents of 3–5 % in the first 2.8 km, a 2 m/s steady headwind,
/// a 75 kg rider on the sports bike, 42-tooth chainring, target 90 rpm and
/// 200 W, starting at 6 m/s.
fn hilly() -> ResetOptions {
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
    mean_abs_error_rpm: f64,
    steps: usize,
    end: Option<EndReason>,
    shifts: i64,
    total_reward: f64,
}

/// Runs `policy` on `task` (native mode) over the hilly course for up to
/// `steps` control steps.
fn closed_loop(task: Task, policy: PolicyConfig, steps: u64) -> Run {
    let mut cfg = env_config(task, ActionMode::Native);
    cfg.episode.max_episode_steps = Some(steps);
    let mut env = Env::new(cfg.clone()).unwrap();
    let mut pol = Policy::new(policy, &cfg, 1).unwrap();
    env.reset(Some(3), &hilly()).unwrap();
    let (mut err, mut n, mut shifts, mut total) = (0.0, 0, 0, 0.0);
    loop {
        let obs = env.observation().unwrap();
        let a = pol.predict(&obs).unwrap();
        let r = env.step(&a).unwrap();
        let info = env.info().unwrap();
        err += info.cadence_error_rpm.abs();
        shifts += info.shifted_gears.abs();
        total += r.reward;
        n += 1;
        if r.terminated || r.truncated {
            return Run {
                mean_abs_error_rpm: err / n as f64,
                steps: n,
                end: info.end_reason,
                shifts,
                total_reward: total,
            };
        }
    }
}

#[test]
fn closed_loop_numbers() {
    for (task, p) in [
        (Task::Cadence, PolicyConfig::hold()),
        (Task::Cadence, PolicyConfig::FuzzyForce {}),
        (Task::Cadence, PolicyConfig::pid()),
        (Task::Shift, PolicyConfig::hold()),
        (Task::Shift, PolicyConfig::fuzzy_shift()),
        (Task::Ride, PolicyConfig::hold()),
        (Task::Ride, PolicyConfig::FuzzyForce {}),
        (Task::Ride, PolicyConfig::fuzzy_shift()),
        (Task::Ride, PolicyConfig::fuzzy_both()),
        (Task::Ride, PolicyConfig::pid()),
    ] {
        let r = closed_loop(task, p.clone(), 3000);
        eprintln!("{:8} {:12} {r:?}", task.name(), p.kind());
    }
}

#[test]
fn trace_dbg() {
    for p in [PolicyConfig::FuzzyForce {}, PolicyConfig::pid()] {
        let mut cfg = env_config(Task::Cadence, ActionMode::Native);
        cfg.episode.max_episode_steps = Some(3000);
        let mut env = Env::new(cfg.clone()).unwrap();
        let mut pol = Policy::new(p, &cfg, 1).unwrap();
        env.reset(Some(3), &hilly()).unwrap();
        for k in 0..3000 {
            let obs = env.observation().unwrap();
            let a = pol.predict(&obs).unwrap();
            env.step(&a).unwrap();
            let i = env.info().unwrap();
            if k % 50 == 0 {
                eprintln!("{k} d {:.0} g {:.3} cad {:.1} f {:.3} v {:.2}", i.distance_m, i.grade, i.cadence_rpm, i.force_fraction, i.speed_mps);
            }
        }
    }
}

#[test]
#[ignore]
fn tune_pid() {
    let eval = |p: PolicyConfig| -> (f64, f64, f64) {
        let mut cfg = env_config(Task::Cadence, ActionMode::Native);
        cfg.episode.max_episode_steps = Some(1500);
        let (mut tot, mut n, mut df, mut worst) = (0.0, 0usize, 0.0, 0.0f64);
        for seed in 0..40u64 {
            let mut env = Env::new(cfg.clone()).unwrap();
            let mut pol = Policy::new(p.clone(), &cfg, 1).unwrap();
            let opts = if seed == 0 { hilly() } else { ResetOptions::default() };
            env.reset(Some(seed), &opts).unwrap();
            let (mut e, mut k) = (0.0, 0);
            loop {
                let obs = env.observation().unwrap();
                let a = pol.predict(&obs).unwrap();
                let r = env.step(&a).unwrap();
                let i = env.info().unwrap();
                e += i.cadence_error_rpm.abs();
                df += i.force_change.abs();
                k += 1;
                if r.terminated || r.truncated { break; }
            }
            tot += e; n += k; worst = worst.max(e / k as f64);
        }
        (tot / n as f64, df / n as f64, worst)
    };
    eprintln!("fuzzy {:?}", eval(PolicyConfig::FuzzyForce {}));
    eprintln!("hold {:?}", eval(PolicyConfig::hold()));
    for kp in [0.01, 0.02, 0.04, 0.08] {
        for ki in [0.005, 0.01, 0.02, 0.05] {
            for kd in [0.0, 0.004, 0.01, 0.02] {
                let r = eval(PolicyConfig::Pid { kp, ki, kd });
                eprintln!("kp {kp} ki {ki} kd {kd}: {r:?}");
            }
        }
    }
}

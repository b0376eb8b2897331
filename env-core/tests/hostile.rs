//! Property tests on hostile input: scenario text built from valid and
//! invalid pieces, and env steps under random actions (NaN, ±inf, huge
//! included). Every case gives a result or a typed error, never a panic,
//! and every accepted step gives finite observations and rewards.

use proptest::prelude::*;

use velogym_core::env::{Env, EnvConfig, ResetOptions, Task};
use velogym_core::scenario::{Format, Scenario};

/// A number as scenario text: moderate, huge, tiny, negative, NaN, inf, or not a number.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        (-1000.0..1000.0f64).prop_map(|v| format!("{v:?}")),
        prop::sample::select(vec![
            "0",
            "1",
            "-1",
            "1e308",
            "-1e308",
            "1e-300",
            "nan",
            "inf",
            "-inf",
            "\"steep\"",
            "[1, 2]",
            "true",
            "{}",
            "1e5",
            "86400",
        ])
        .prop_map(str::to_owned),
    ]
}

/// A `key = value` line of a scenario section.
fn toml_line() -> impl Strategy<Value = String> {
    let section = prop::sample::select(vec![
        "",
        "[bike]",
        "[rider]",
        "[drivetrain]",
        "[course]",
        "[wind]",
        "[force]",
        "[shift]",
        "[sim]",
    ]);
    let key = prop::sample::select(vec![
        "mass_kg",
        "drag_factor_kg_per_m",
        "air_density_kg_m3",
        "wheel_radius_m",
        "crank_length_m",
        "efficiency",
        "gear",
        "kind = \"ramp\"\ngrade",
        "kind = \"constant\"\ngrade",
        "start_s",
        "rate_per_s",
        "mean_mps",
        "gust_sigma_mps",
        "gust_tau_s",
        "max_abs_mps",
        "fraction",
        "duration_s",
        "initial_speed_mps",
        "control_period_s",
        "physics_step_s",
        "wind_step_s",
        "cadence_filter_tau_s",
        "kind = \"schedule\"\ntable",
        "preset",
    ]);
    (section, key, number()).prop_map(|(s, k, v)| format!("{s}\n{k} = {v}\n"))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Random TOML and JSON scenarios: parsed and (with a short duration) run,
    /// a trace of finite values or a typed error.
    #[test]
    fn scenario_text_gives_a_finite_trace_or_an_error(lines in prop::collection::vec(toml_line(), 0..6)) {
        let text = format!("duration_s = 2\n{}", lines.concat());
        if let Ok(s) = Scenario::parse(&text, Format::Toml) {
            if s.duration_s <= 5.0 && s.sim.control_period_s >= 0.01 && s.sim.physics_step_s >= 1e-3 {
                if let Ok(trace) = s.run(None) {
                    for row in &trace.samples {
                        prop_assert!(row.values().iter().all(|v| v.is_finite()));
                    }
                    // A scenario that ran is valid, so finite: it survives
                    // JSON (which has no NaN; a parsed but invalid one, such
                    // as `grade = nan`, need not).
                    let json = serde_json::to_string(&s).unwrap();
                    prop_assert!(Scenario::parse(&json, Format::Json).is_ok());
                }
            }
        }
        let _ = Scenario::parse(&text.replace(" = ", ": "), Format::Json);
    }

    /// Random actions, NaN, ±inf and huge values included, on each task:
    /// finite observations and rewards, or a typed error.
    #[test]
    fn env_steps_are_finite_or_typed_errors(
        task in prop::sample::select(vec![Task::Cadence, Task::Shift, Task::Ride]),
        seed in any::<u64>(),
        actions in prop::collection::vec(
            prop_oneof![
                -2.0..6.0f64,
                prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e308, -1e308, 0.5]),
            ],
            2..80,
        ),
    ) {
        let mut env = Env::new(EnvConfig::for_task(task)).unwrap();
        env.reset(Some(seed), &ResetOptions::default()).unwrap();
        let dim = env.action_dim();
        for a in actions.chunks_exact(dim) {
            match env.step(a) {
                Ok(r) => {
                    prop_assert!(r.reward.is_finite());
                    prop_assert!(env.observation().unwrap().iter().all(|x| x.is_finite()));
                    if r.terminated || r.truncated {
                        break;
                    }
                }
                Err(e) => prop_assert!(!e.to_string().is_empty()),
            }
        }
    }
}

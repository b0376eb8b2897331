//! The accuracy bound of the fitted physics step (#19), open loop against
//! the fine reference: on the physics test scenarios and on random Ride-v1
//! and Ride-v2 episodes, the largest error of `FittedRk4` at 0.02 s (the v2
//! tasks' physics step) is at most 1.5 times v1's (classical RK4 at 0.01 s,
//! twice the stages). And `docs/integration.md` holds the table these
//! numbers make.

use velogym_core::env::{EnvConfig, Task};
use velogym_core::integration_error::{
    candidates, candidates_markdown, episode_cases, fitted_sim, groups, markdown, physics_cases, rows,
    v1_sim, Row,
};
use velogym_core::sim::SimConfig;

/// Largest v1 and candidate errors over `rows`.
fn worst(rows: &[Row]) -> (f64, f64) {
    rows.iter().fold((0.0f64, 0.0f64), |(v1, c), r| {
        (v1.max(r.v1.worst()), c.max(r.candidate.worst()))
    })
}

fn assert_bound(what: &str, rows: &[Row]) {
    let (v1, candidate) = worst(rows);
    eprintln!("{what}: worst v1 {v1:.2e}, fitted {candidate:.2e}");
    assert!(
        candidate <= 1.5 * v1,
        "{what}: fitted {candidate:e} > 1.5 x v1's {v1:e}"
    );
}

#[test]
fn fitted_step_is_within_the_bound_on_the_physics_scenarios() {
    assert_bound("physics scenarios", &rows(&physics_cases(), fitted_sim()));
}

#[test]
fn fitted_step_is_within_the_bound_on_random_v1_episodes() {
    assert_bound("random v1 episodes", &rows(&episode_cases(1, 0..8), fitted_sim()));
}

#[test]
fn fitted_step_is_within_the_bound_on_random_v2_episodes() {
    // v2's own episodes (its observation, reward and costs do not move the
    // ride, but its configuration is what the v2 tasks run).
    assert_bound(
        "random v2 episodes",
        &rows(&episode_cases(2, 100..108), fitted_sim()),
    );
}

#[test]
fn the_cases_above_the_bound_are_the_spin_up_and_rides_without_a_grade_jump() {
    // docs/integration.md: the cases whose fitted error is above 1.5 x v1's are
    // the 22/32 spin-up and random episodes that cross at most one profile
    // point, with a grade step under a percent, and never start from rest,
    // where v1's error is small.
    let all: Vec<_> = groups().into_iter().flat_map(|(_, cases)| cases).collect();
    let above: Vec<_> = rows(&all, fitted_sim())
        .into_iter()
        .filter(|row| row.ratio() > 1.5)
        .collect();
    assert!(
        above.iter().any(|row| row.name.contains("22/32")),
        "the spin-up is above"
    );
    for row in above.iter().filter(|row| !row.name.contains("22/32")) {
        assert!(row.name.starts_with("random Ride-v"), "{}", row.name);
        let (_, case) = all.iter().find(|(name, _)| *name == row.name).unwrap();
        let ride = case.run(v1_sim());
        let steps: Vec<f64> = ride
            .grade
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|d| *d != 0.0)
            .collect();
        assert!(
            steps.len() <= 1 && steps.iter().all(|d| d.abs() < 0.01),
            "{} crosses more than one profile point or a grade step of a percent: {steps:?}",
            row.name
        );
        // No start from rest: it starts moving, and once at rest (a stall) it stays there.
        let stopped = ride.speed_mps.iter().position(|v| *v <= 0.0);
        assert!(stopped != Some(0), "{} starts at rest", row.name);
        if let Some(k) = stopped {
            assert!(
                ride.speed_mps[k..].iter().all(|v| *v <= 0.0),
                "{} starts again from rest",
                row.name
            );
        }
    }
}

#[test]
fn the_bound_is_on_the_steps_the_tasks_take() {
    for task in [Task::Cadence, Task::Shift, Task::Ride] {
        assert_eq!(EnvConfig::for_version(task, 1).sim, v1_sim());
        assert_eq!(EnvConfig::for_version(task, 2).sim, fitted_sim());
    }
}

#[test]
fn classical_rk4_at_the_fitted_step_breaks_the_bound() {
    // The bound can fail: the same stages with classical weights and stage
    // grades at 0.02 s (the ripple and the profile points unfitted).
    let plain = SimConfig {
        physics_step_s: 0.02,
        ..SimConfig::default()
    };
    let (v1, candidate) = worst(&rows(&physics_cases(), plain));
    assert!(
        candidate > 1.5 * v1,
        "classical RK4 at 0.02 s: {candidate:e} vs v1 {v1:e}"
    );
}

#[test]
fn the_docs_hold_the_tables() {
    let groups = groups();
    let summary = candidates_markdown(&groups, &candidates());
    let all: Vec<_> = groups.into_iter().flat_map(|(_, cases)| cases).collect();
    let table = markdown(&rows(&all, fitted_sim()));
    let doc =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/integration.md")).unwrap();
    for (name, text) in [("integration-candidates", summary), ("integration-table", table)] {
        assert!(
            doc.contains(&format!("<!-- {name} begin -->\n{text}<!-- {name} end -->")),
            "docs/integration.md is stale: run `cargo run --release -p velogym-core --example integration_table`"
        );
    }
}

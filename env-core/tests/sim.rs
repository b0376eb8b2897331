//! Integration tests of the model against the thesis and against itself.

use velogym_core::bike::Preset;
use velogym_core::command::ForceCommand;
use velogym_core::course::CourseSpec;
use velogym_core::drivetrain::DrivetrainSpec;
use velogym_core::scenario::Scenario;
use velogym_core::sim::{SimConfig, Trace};
use velogym_core::wind::WindSpec;
use velogym_core::GRAVITY_MPS2;

/// The thesis's uncontrolled run: sports preset, force = rider weight.
fn thesis_uncontrolled(front: u32, rear: u32, physics_step_s: f64) -> Scenario {
    let mut s = Scenario::default();
    s.bike.preset = Preset::Sports;
    s.drivetrain = DrivetrainSpec {
        front_teeth: front,
        ..DrivetrainSpec::default()
    };
    s.drivetrain.gear = s.drivetrain.build().unwrap().0.gear_of_cog(rear).unwrap();
    s.force = ForceCommand::Constant { fraction: 1.0 };
    s.duration_s = 60.0;
    s.sim = SimConfig {
        physics_step_s,
        ..SimConfig::default()
    };
    s
}

fn last(trace: &Trace, column: &str) -> f64 {
    let i = velogym_core::sim::TRACE_COLUMNS
        .iter()
        .position(|c| *c == column)
        .unwrap();
    trace.samples.last().unwrap().values()[i]
}

#[test]
fn default_step_meets_the_accuracy_bar_on_both_thesis_ratios() {
    for (front, rear) in [(42, 13), (22, 32)] {
        let coarse = thesis_uncontrolled(front, rear, 0.01).run(None).unwrap();
        let fine = thesis_uncontrolled(front, rear, 1e-4).run(None).unwrap();
        let (vc, vf) = (last(&coarse, "speed_mps"), last(&fine, "speed_mps"));
        let rel = ((vc - vf) / vf).abs();
        eprintln!("{front}/{rear}: v(60 s) = {vf:.6} m/s, relative error at 0.01 s = {rel:.2e}");
        assert!(rel < 1e-4, "{front}/{rear}: relative speed error {rel:e}");
    }
}

#[test]
fn thesis_22_32_uncontrolled_cadence_passes_1000_rpm_within_15_s() {
    let trace = thesis_uncontrolled(22, 32, 0.01).run(None).unwrap();
    let first = trace
        .samples
        .iter()
        .find(|s| s.cadence_rpm > 1000.0)
        .expect("never reached 1000 rpm");
    eprintln!("22/32 uncontrolled: 1000 rpm at t = {:.1} s", first.t_s);
    assert!(first.t_s <= 15.0, "1000 rpm only at {} s", first.t_s);
}

#[test]
fn energy_balances_over_a_hilly_windy_ride() {
    let mut s = Scenario {
        course: CourseSpec::Profile {
            points: vec![
                [0.0, 0.0],
                [300.0, 12.0],
                [600.0, 4.0],
                [900.0, 20.0],
                [1500.0, 0.0],
                [4000.0, 60.0],
            ],
        },
        wind: WindSpec {
            mean_mps: 2.0,
            gust_sigma_mps: 1.5,
            ..WindSpec::default()
        },
        force: ForceCommand::Constant { fraction: 0.6 },
        initial_speed_mps: 5.0,
        duration_s: 200.0,
        seed: 7,
        ..Scenario::default()
    };
    s.drivetrain.gear = 4;
    let mut ride = s.build_ride(None).unwrap();
    ride.set_force_fraction(0.6).unwrap();
    let m = ride.model().total_mass_kg;
    let course = ride.course().clone();
    let (v0, h0) = (ride.state().speed_mps, course.elevation_m(0.0).unwrap());
    for _ in 0..2000 {
        ride.advance();
        assert!(ride.state().speed_mps > 0.0, "the test ride must not stall");
    }
    let st = ride.state();
    let h1 = course.elevation_m(st.distance_m).unwrap();
    let kinetic = 0.5 * m * (st.speed_mps.powi(2) - v0 * v0);
    let potential = m * GRAVITY_MPS2 * (h1 - h0);
    let w = st.work;
    let balance = kinetic + potential + w.aero_j + w.rolling_j;
    let rel = ((w.propulsion_j - balance) / w.propulsion_j).abs();
    eprintln!(
        "energy: wheel {:.1} J, kinetic {kinetic:.1}, potential {potential:.1}, drag {:.1}, rolling {:.1}; error {rel:.2e}",
        w.propulsion_j, w.aero_j, w.rolling_j
    );
    assert!(
        st.distance_m > 1600.0 && potential > 1000.0,
        "the ride should end on the last climb: {} m",
        st.distance_m
    );
    assert!(rel < 1e-3, "energy error {rel:e}");
}

#[test]
fn a_shift_changes_cadence_by_exactly_the_ratio_and_keeps_the_crank_angle() {
    let s = Scenario {
        force: ForceCommand::Constant { fraction: 0.3 },
        initial_speed_mps: 6.0,
        ..Scenario::default()
    };
    let mut ride = s.build_ride(None).unwrap();
    ride.set_force_fraction(0.3).unwrap();
    for _ in 0..20 {
        ride.advance();
    }
    let before = ride.sample();
    let angle = ride.state().crank_angle_rad;
    let r_before = ride.drivetrain().ratio(ride.gear());
    ride.set_gear(3).unwrap();
    let after = ride.sample();
    let r_after = ride.drivetrain().ratio(3);
    assert_eq!(ride.state().crank_angle_rad, angle);
    assert!((after.cadence_rpm / before.cadence_rpm - r_after / r_before).abs() < 1e-12);
    ride.advance();
    assert!(ride.state().crank_angle_rad > angle);
}

#[test]
fn same_seed_gives_bit_identical_traces() {
    let mut s = Scenario {
        wind: WindSpec {
            gust_sigma_mps: 2.0,
            drift_sigma_mps: 1.0,
            ..WindSpec::default()
        },
        seed: 42,
        ..Scenario::default()
    };
    let a = s.run(None).unwrap();
    let b = s.run(None).unwrap();
    assert_eq!(a, b);
    s.seed = 43;
    assert_ne!(a, s.run(None).unwrap());
}

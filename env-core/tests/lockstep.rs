//! Advancing many rides at once (`Ride::advance_many`, `Ride::advance_lockstep`)
//! against advancing each alone, bit for bit.

use velogym_core::bike::Preset;
use velogym_core::course::CourseSpec;
use velogym_core::scenario::Scenario;
use velogym_core::sim::{Ride, SimConfig};
use velogym_core::wind::WindSpec;

/// Twelve different rides: every course kind, calm to gusty clamped winds,
/// presets, start speeds (some at rest), and two physics steps (so a lockstep
/// group can hold rides with different step counts).
fn rides() -> Vec<Ride> {
    let courses = [
        CourseSpec::Constant { grade: 0.0 },
        CourseSpec::Constant { grade: 0.06 },
        CourseSpec::Ramp {
            grade: -0.04,
            start_s: 2.0,
            rate_per_s: 0.5,
        },
        CourseSpec::Profile {
            points: vec![[0.0, 0.0], [30.0, 2.0], [31.0, 2.5], [90.0, -1.0], [200.0, 6.0]],
        },
    ];
    (0..12u64)
        .map(|i| {
            let mut s = Scenario::default();
            s.bike.preset = [Preset::Roadster, Preset::Sports, Preset::Racing][i as usize % 3];
            s.course = courses[i as usize % 4].clone();
            s.wind = WindSpec {
                mean_mps: i as f64 * 0.5 - 2.0,
                gust_sigma_mps: if i % 3 == 0 { 0.0 } else { 1.5 },
                drift_sigma_mps: if i % 2 == 0 { 0.5 } else { 0.0 },
                max_abs_mps: (i % 4 == 1).then_some(3.0),
                ..WindSpec::default()
            };
            s.seed = 100 + i;
            s.initial_speed_mps = [0.0, 3.0, 7.5][i as usize % 3];
            if i == 7 {
                s.sim = SimConfig {
                    physics_step_s: 0.005,
                    ..SimConfig::default()
                };
            }
            s.build_ride(None).unwrap()
        })
        .collect()
}

/// Changes the controls of ride `i` before period `k`, as an agent would.
fn control(ride: &mut Ride, i: usize, k: usize) {
    let f = ((i * 7 + k * 3) % 11) as f64 / 10.0;
    ride.set_force_fraction(if k > 150 && i % 2 == 0 { 0.0 } else { f })
        .unwrap();
    if k % 17 == i % 17 {
        let gears = ride.drivetrain().gear_count();
        ride.set_gear(1 + (i + k) % gears).unwrap();
    }
}

fn fingerprint(ride: &Ride) -> String {
    let s = ride.sample();
    format!(
        "{} {:?} {:?}",
        serde_json::to_string(ride).unwrap(),
        s.values().map(f64::to_bits),
        ride.state()
    )
}

fn run(advance: impl Fn(&mut [Ride])) -> Vec<Vec<String>> {
    let mut rides = rides();
    let mut seen = Vec::new();
    for k in 0..300 {
        for (i, r) in rides.iter_mut().enumerate() {
            control(r, i, k);
        }
        advance(&mut rides);
        seen.push(rides.iter().map(fingerprint).collect());
    }
    seen
}

#[test]
fn many_rides_at_once_are_bit_identical_to_each_alone() {
    let alone = run(|rides| rides.iter_mut().for_each(Ride::advance));
    assert_eq!(alone, run(Ride::advance_many), "advance_many");
    assert_eq!(alone, run(Ride::advance_lockstep::<2, _>), "K = 2");
    assert_eq!(alone, run(Ride::advance_lockstep::<4, _>), "K = 4");
    assert_eq!(
        alone,
        run(Ride::advance_lockstep::<8, _>),
        "K = 8 (with a remainder)"
    );
    // Slices of references (as the batch passes them), in another order.
    let by_ref = run(|rides| {
        let mut refs: Vec<&mut Ride> = rides.iter_mut().rev().collect();
        Ride::advance_lockstep::<4, _>(&mut refs);
    });
    assert_eq!(alone, by_ref, "references");
}

#[test]
fn a_serde_round_trip_between_periods_changes_nothing() {
    // The segment hint and the wind coefficients are not serialized; a
    // restored ride rebuilds them and continues bit-identically.
    let alone = run(|rides| rides.iter_mut().for_each(Ride::advance));
    let restored = run(|rides| {
        for r in rides.iter_mut() {
            *r = serde_json::from_str(&serde_json::to_string(r).unwrap()).unwrap();
        }
        Ride::advance_lockstep::<4, _>(rides);
    });
    assert_eq!(alone, restored);
}

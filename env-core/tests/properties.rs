//! Property tests: over random valid parameters and commands the ride stays
//! finite, the speed non-negative and the crank angle monotone.

use proptest::prelude::*;

use velogym_core::bike::{BikeSpec, Preset};
use velogym_core::course::CourseSpec;
use velogym_core::drivetrain::DrivetrainSpec;
use velogym_core::rider::RiderSpec;
use velogym_core::scenario::Scenario;
use velogym_core::wind::WindSpec;

fn preset() -> impl Strategy<Value = Preset> {
    prop::sample::select(Preset::ALL.to_vec())
}

fn course() -> impl Strategy<Value = CourseSpec> {
    prop_oneof![
        (-0.25..0.25f64).prop_map(|grade| CourseSpec::Constant { grade }),
        (-0.2..0.2f64, 0.0..20.0f64, 0.01..2.0f64).prop_map(|(grade, start_s, rate_per_s)| {
            CourseSpec::Ramp {
                grade,
                start_s,
                rate_per_s,
            }
        }),
        prop::collection::vec((5.0..200.0f64, -0.2..0.2f64), 1..12).prop_map(|segments| {
            let mut points = vec![[0.0, 0.0]];
            for (length, slope) in segments {
                let [d, h] = *points.last().unwrap();
                points.push([d + length, h + slope * length]);
            }
            CourseSpec::Profile { points }
        }),
    ]
}

prop_compose! {
    fn scenario()(
        preset in preset(),
        bike_mass in 5.0..40.0f64,
        rider_mass in 30.0..150.0f64,
        course in course(),
        wind_mean in -15.0..15.0f64,
        gust in 0.0..5.0f64,
        drift in 0.0..3.0f64,
        v0 in 0.0..20.0f64,
        gear in 1usize..=8,
        front in prop::sample::select(vec![22u32, 32, 42]),
        seed in any::<u64>(),
        commands in prop::collection::vec((0.0..=1.0f64, -2i64..=2), 40..120),
    ) -> (Scenario, Vec<(f64, i64)>) {
        let s = Scenario {
            bike: BikeSpec { mass_kg: Some(bike_mass), ..BikeSpec::preset(preset) },
            rider: RiderSpec { mass_kg: Some(rider_mass) },
            course,
            wind: WindSpec { mean_mps: wind_mean, gust_sigma_mps: gust, drift_sigma_mps: drift, ..WindSpec::default() },
            initial_speed_mps: v0,
            drivetrain: DrivetrainSpec { gear, front_teeth: front, ..DrivetrainSpec::default() },
            seed,
            ..Scenario::default()
        };
        (s, commands)
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn rides_stay_finite_non_negative_and_monotone((s, commands) in scenario()) {
        let mut ride = s.build_ride(None).unwrap();
        let mut angle = ride.state().crank_angle_rad;
        let mut distance = ride.state().distance_m;
        for (fraction, shift) in commands {
            ride.set_force_fraction(fraction).unwrap();
            let gear = ride.drivetrain().saturate_gear(ride.gear() as i64 + shift);
            ride.set_gear(gear).unwrap();
            ride.advance();
            let sample = ride.sample();
            prop_assert!(sample.values().iter().all(|v| v.is_finite()), "{sample:?}");
            prop_assert!(sample.speed_mps >= 0.0);
            prop_assert!(ride.state().crank_angle_rad >= angle);
            prop_assert!(ride.state().distance_m >= distance);
            angle = ride.state().crank_angle_rad;
            distance = ride.state().distance_m;
        }
    }
}

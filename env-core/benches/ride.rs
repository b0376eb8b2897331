//! Criterion benchmarks of the simulation loop: one control period (10 RK4
//! steps of 0.01 s) of a ride, and a whole 60 s scenario with its trace.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

use velogym_core::course::CourseSpec;
use velogym_core::scenario::Scenario;
use velogym_core::wind::WindSpec;

fn hilly_gusty() -> Scenario {
    Scenario {
        course: CourseSpec::Profile { points: vec![[0.0, 0.0], [500.0, 20.0], [900.0, 10.0], [3000.0, 40.0]] },
        wind: WindSpec { mean_mps: 2.0, gust_sigma_mps: 1.0, ..WindSpec::default() },
        initial_speed_mps: 6.0,
        ..Scenario::default()
    }
}

fn control_period(c: &mut Criterion) {
    let mut ride = hilly_gusty().build_ride(None).expect("valid scenario");
    ride.set_force_fraction(0.4).expect("valid fraction");
    c.bench_function("ride advance one 0.1 s control period", |b| {
        b.iter(|| {
            ride.advance();
            black_box(ride.state().speed_mps)
        })
    });
}

fn whole_scenario(c: &mut Criterion) {
    let scenario = hilly_gusty();
    c.bench_function("scenario 60 s with trace", |b| b.iter(|| black_box(scenario.run(None).expect("runs"))));
}

criterion_group!(benches, control_period, whole_scenario);
criterion_main!(benches);

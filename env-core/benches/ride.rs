//! Criterion benchmarks of the simulation loop: one control period (10 RK4
//! steps of 0.01 s) of a ride, the same for 64 rides advanced one by one
//! ([`Ride::advance`]) and in SIMD groups ([`Ride::advance_many`]), the
//! latter also with the fitted physics step of the v2 tasks (5 steps of
//! 0.02 s, [`Integrator::FittedRk4`]), and a whole 60 s scenario with its
//! trace.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;

use velogym_core::course::CourseSpec;
use velogym_core::dynamics::Integrator;
use velogym_core::scenario::Scenario;
use velogym_core::sim::{Ride, SimConfig};
use velogym_core::wind::WindSpec;

fn hilly_gusty() -> Scenario {
    Scenario {
        course: CourseSpec::Profile {
            points: vec![[0.0, 0.0], [500.0, 20.0], [900.0, 10.0], [3000.0, 40.0]],
        },
        wind: WindSpec {
            mean_mps: 2.0,
            gust_sigma_mps: 1.0,
            ..WindSpec::default()
        },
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

/// 64 moving rides on a long rolling course, each with its own seed and
/// force; reset to the start every 2000 control periods so they stay moving
/// (and the crank angles stay in cos's medium range).
fn many_rides(sim: SimConfig) -> Vec<Ride> {
    let points: Vec<[f64; 2]> = (0..200)
        .map(|i| [i as f64 * 250.0, if i % 2 == 0 { 0.0 } else { 8.0 }])
        .collect();
    (0..64)
        .map(|i| {
            let mut s = hilly_gusty();
            s.course = CourseSpec::Profile {
                points: points.clone(),
            };
            s.seed = i;
            s.sim = sim;
            let mut ride = s.build_ride(None).expect("valid scenario");
            ride.set_force_fraction(0.3 + 0.005 * i as f64)
                .expect("valid fraction");
            ride
        })
        .collect()
}

fn many(c: &mut Criterion) {
    let mut group = c.benchmark_group("rides64");
    group.throughput(Throughput::Elements(64));
    let fitted = SimConfig {
        physics_step_s: 0.02,
        integrator: Integrator::FittedRk4,
        ..SimConfig::default()
    };
    for (name, simd, sim) in [
        ("advance_each", false, SimConfig::default()),
        ("advance_many", true, SimConfig::default()),
        ("advance_many fitted_rk4 0.02 s", true, fitted),
    ] {
        let fresh = many_rides(sim);
        let mut rides = fresh.clone();
        let mut k = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                k += 1;
                if k % 2000 == 0 {
                    rides.clone_from(&fresh);
                }
                if simd {
                    Ride::advance_many(&mut rides);
                } else {
                    rides.iter_mut().for_each(Ride::advance);
                }
                black_box(rides[63].state().speed_mps)
            })
        });
    }
    group.finish();
}

fn whole_scenario(c: &mut Criterion) {
    let scenario = hilly_gusty();
    c.bench_function("scenario 60 s with trace", |b| {
        b.iter(|| black_box(scenario.run(None).expect("runs")))
    });
}

criterion_group!(benches, control_period, many, whole_scenario);
criterion_main!(benches);

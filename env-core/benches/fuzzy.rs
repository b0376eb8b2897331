//! Criterion benchmarks: one evaluation of each thesis fuzzy system
//! (MATLAB `evalfis` semantics, 101 output samples).

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use velogym_core::fuzzy::{thesis_force_controller, thesis_gear_shifter};

fn bench_thesis_systems(c: &mut Criterion) {
    let force = thesis_force_controller();
    let mut scratch = force.scratch();
    let mut k = 0u32;
    c.bench_function("fuzzy/force_controller_evaluate", |b| {
        b.iter(|| {
            // Sweep a few operating points so branch prediction sees variety.
            k = k.wrapping_add(1);
            let err = f64::from(k % 40) - 20.0;
            let rate = f64::from(k % 7) * 0.3 - 0.9;
            force
                .evaluate_scalar(black_box(&[err, rate]), &mut scratch)
                .map(|(y, _)| black_box(y))
        })
    });

    let shift = thesis_gear_shifter();
    let mut scratch = shift.scratch();
    let mut k = 0u32;
    c.bench_function("fuzzy/gear_shifter_evaluate", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let err = f64::from(k % 60) - 30.0;
            shift
                .evaluate_scalar(black_box(&[err]), &mut scratch)
                .map(|(y, _)| black_box(y))
        })
    });

    c.bench_function("fuzzy/force_controller_evaluate_allocating", |b| {
        b.iter(|| {
            force
                .evaluate(black_box(&[3.0, -0.4]))
                .map(|e| black_box(e.outputs[0]))
        })
    });
}

criterion_group!(benches, bench_thesis_systems);
criterion_main!(benches);

//! Property tests of `velogym_core::stats`: over arbitrary inputs (NaN,
//! infinities, huge magnitudes, empty strata, bad arguments) every function
//! returns a finite result or a typed error, never panics; intervals are
//! ordered and lie within the data's range; for the mean of non-degenerate
//! data the interval holds the point estimate.

use proptest::prelude::*;

use velogym_core::stats::{
    iqm, normalized_score, probability_of_improvement, stratified_bootstrap, Statistic, StatsError,
};

/// Any f64, weighted towards ordinary values, with special values mixed in.
fn any_value() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -1e3..1e3f64,
        1 => prop::num::f64::ANY,
        1 => prop::sample::select(vec![0.0, -0.0, 1.0, f64::MAX, -f64::MAX, f64::MIN_POSITIVE, f64::NAN, f64::INFINITY]),
    ]
}

fn any_strata() -> impl Strategy<Value = Vec<Vec<f64>>> {
    prop::collection::vec(prop::collection::vec(any_value(), 0..12), 0..5)
}

fn finite_strata() -> impl Strategy<Value = Vec<Vec<f64>>> {
    prop::collection::vec(prop::collection::vec(-1e6..1e6f64, 1..15), 1..5)
}

fn statistic() -> impl Strategy<Value = Statistic> {
    prop::sample::select(Statistic::ALL.to_vec())
}

fn refs(v: &[Vec<f64>]) -> Vec<&[f64]> {
    v.iter().map(|s| s.as_slice()).collect()
}

fn bounds(v: &[Vec<f64>]) -> (f64, f64) {
    let all = v.iter().flatten().copied();
    (
        all.clone().fold(f64::INFINITY, f64::min),
        all.fold(f64::NEG_INFINITY, f64::max),
    )
}

/// A relative tolerance for the rounding of sums.
fn slack(lo: f64, hi: f64) -> f64 {
    1e-9 * (1.0 + lo.abs().max(hi.abs()))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn never_panics_finite_or_typed_error(
        strata in any_strata(),
        other in any_strata(),
        stat in statistic(),
        reps in prop_oneof![Just(0usize), 1..40usize, Just(1_000_001usize)],
        confidence in prop_oneof![0.0..1.0f64, Just(1.0), Just(-0.1), Just(f64::NAN)],
        seed in any::<u64>(),
    ) {
        let check = |r: Result<velogym_core::stats::Interval, StatsError>| {
            if let Ok(ci) = r {
                prop_assert!(ci.point.is_finite() && ci.lo.is_finite() && ci.hi.is_finite(), "{ci:?}");
                prop_assert!(ci.lo <= ci.hi, "{ci:?}");
            }
            Ok(())
        };
        check(stratified_bootstrap(&refs(&strata), stat, reps, confidence, seed))?;
        check(probability_of_improvement(&refs(&strata), &refs(&other), reps, confidence, seed))?;
        for x in &strata {
            if let Ok(v) = iqm(x) {
                prop_assert!(v.is_finite());
            }
            if let Ok(v) = stat.of(x) {
                prop_assert!(v.is_finite());
            }
        }
    }

    #[test]
    fn normalized_score_finite_or_error(x in any_value(), low in any_value(), high in any_value()) {
        if let Ok(v) = normalized_score(x, low, high) {
            prop_assert!(v.is_finite());
        }
    }

    #[test]
    fn finite_data_gives_ordered_interval_within_the_data(
        strata in finite_strata(),
        stat in statistic(),
        confidence in 0.5..0.99f64,
        seed in any::<u64>(),
    ) {
        let ci = stratified_bootstrap(&refs(&strata), stat, 200, confidence, seed).unwrap();
        let (min, max) = bounds(&strata);
        let eps = slack(min, max);
        prop_assert!(ci.lo <= ci.hi, "{ci:?}");
        prop_assert!(min - eps <= ci.lo && ci.hi <= max + eps, "{ci:?} outside [{min}, {max}]");
        prop_assert!(min - eps <= ci.point && ci.point <= max + eps, "{ci:?} outside [{min}, {max}]");
        // Same seed, same result.
        prop_assert_eq!(ci, stratified_bootstrap(&refs(&strata), stat, 200, confidence, seed).unwrap());
    }

    #[test]
    fn mean_interval_holds_the_point_for_non_degenerate_data(
        strata in prop::collection::vec(prop::collection::vec(-1e6..1e6f64, 5..15), 1..5),
        seed in any::<u64>(),
    ) {
        // The bootstrap mean's distribution is centred on the sample mean, so
        // a 95 % interval of 1000 resamples holds it, unless every stratum is
        // constant (then lo = point = hi up to rounding).
        let ci = stratified_bootstrap(&refs(&strata), Statistic::Mean, 1000, 0.95, seed).unwrap();
        let eps = slack(ci.lo, ci.hi);
        prop_assert!(ci.lo - eps <= ci.point && ci.point <= ci.hi + eps, "{ci:?}");
    }

    #[test]
    fn probability_of_improvement_within_unit_interval_and_antisymmetric(
        x in finite_strata(),
        y_sizes in prop::collection::vec(1..15usize, 4),
        seed in any::<u64>(),
    ) {
        let y: Vec<Vec<f64>> = x
            .iter()
            .zip(y_sizes.iter().cycle())
            .map(|(s, &n)| (0..n).map(|i| s[i % s.len()] + (i as f64) - 3.0).collect())
            .collect();
        let ci = probability_of_improvement(&refs(&x), &refs(&y), 100, 0.95, seed).unwrap();
        prop_assert!(0.0 <= ci.lo && ci.lo <= ci.hi && ci.hi <= 1.0, "{ci:?}");
        prop_assert!((0.0..=1.0).contains(&ci.point), "{ci:?}");
        let back = probability_of_improvement(&refs(&y), &refs(&x), 1, 0.95, seed).unwrap();
        prop_assert!((back.point - (1.0 - ci.point)).abs() < 1e-12, "{ci:?} {back:?}");
    }
}

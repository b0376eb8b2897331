//! Property tests of `velogym_core::proportions`: over arbitrary counts (huge
//! ones among them) every interval is finite and ordered, holds its point and
//! lies within the rates' range; the paired difference of two controllers is
//! mirrored when they swap, and lies inside the range the two Wilson
//! intervals allow; counts that cannot be are typed errors, never a panic.

use proptest::prelude::*;

use velogym_core::proportions::{paired_difference, wilson_interval, PairedCounts, Z_95};

/// Four cells of a 2 × 2 table of rides, small or near `u32::MAX`.
fn cells() -> impl Strategy<Value = [u64; 4]> {
    let cell = prop_oneof![4 => 0..50u64, 2 => 0..5_000u64, 1 => 0..u32::MAX as u64];
    [cell.clone(), cell.clone(), cell.clone(), cell]
}

proptest! {
    #[test]
    fn a_wilson_interval_holds_its_rate(k in 0..10_000u64, extra in 0..10_000u64,
                                        z in 0.1..4.0f64) {
        let n = k + extra;
        match wilson_interval(k, n, z) {
            Ok(ci) => {
                prop_assert!(0.0 <= ci.lo && ci.lo <= ci.point && ci.point <= ci.hi && ci.hi <= 1.0,
                             "{k}/{n}: {ci:?}");
                prop_assert!(ci.hi - ci.lo > 0.0);
            }
            Err(e) => prop_assert!(n == 0 && e.to_string().starts_with("n = 0")),
        }
    }

    #[test]
    fn a_paired_difference_is_ordered_and_mirrored([both, only_a, only_b, neither] in cells()) {
        let n = both + only_a + only_b + neither;
        let counts = PairedCounts { both, only_a, only_b, n };
        let swapped = PairedCounts { only_a: only_b, only_b: only_a, ..counts };
        match (paired_difference(counts, Z_95), paired_difference(swapped, Z_95)) {
            (Ok(ab), Ok(ba)) => {
                prop_assert!(ab.lo.is_finite() && ab.hi.is_finite());
                prop_assert!(-1.0 <= ab.lo && ab.lo <= ab.point && ab.point <= ab.hi && ab.hi <= 1.0,
                             "{counts:?}: {ab:?}");
                prop_assert!((ab.point + ba.point).abs() <= 1e-12);
                prop_assert!((ab.lo + ba.hi).abs() <= 1e-9 && (ab.hi + ba.lo).abs() <= 1e-9);
                // The difference's interval lies within the two rates' Wilson ranges.
                let a = wilson_interval(both + only_a, n, Z_95).unwrap();
                let b = wilson_interval(both + only_b, n, Z_95).unwrap();
                prop_assert!(ab.lo >= a.lo - b.hi - 1e-12 && ab.hi <= a.hi - b.lo + 1e-12);
            }
            (Err(e), Err(_)) => prop_assert!(n == 0 && e.to_string().starts_with("n = 0")),
            (x, y) => prop_assert!(false, "{x:?} against {y:?}"),
        }
    }

    #[test]
    fn too_many_failed_rides_are_refused(both in 0..100u64, only_a in 0..100u64,
                                         only_b in 0..100u64, short in 1..50u64) {
        let failed = both + only_a + only_b;
        prop_assume!(failed >= short);
        let counts = PairedCounts { both, only_a, only_b, n: failed - short };
        let text = paired_difference(counts, Z_95).unwrap_err().to_string();
        prop_assert!(text.starts_with(&format!("both + only_a + only_b = {failed}"))
                     || text.starts_with("n = 0"), "{text}");
    }
}

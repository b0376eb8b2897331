//! Intervals of rates counted over rides: the Wilson score interval of one
//! rate, and Newcombe's hybrid score interval of the difference of two rates
//! counted on the same rides (`velogym stress`'s failure rates, and the
//! comparison of two controllers under `velogym stress --compare`).
//!
//! # Wilson score interval ([`wilson_interval`])
//! For `k` successes in `n` trials, `p = k/n` and the normal quantile `z`
//! ([`Z_95`] for 95 %; E. B. Wilson, *Probable inference, the law of
//! succession, and statistical inference*, JASA 22, 1927):
//!
//! `centre = (p + z²/(2n)) / (1 + z²/n)`,
//! `half = z √(p(1 − p)/n + z²/(4n²)) / (1 + z²/n)`,
//! `[lo, hi] = [centre − half, centre + half]`,
//!
//! with `lo = 0` exactly when `k = 0` and `hi = 1` exactly when `k = n` (no
//! rounding residue), clipped to `[0, 1]`. Unlike the Wald interval it keeps
//! its coverage for rates near 0 (a failure no ride shows: `[0, 0.0019]` for
//! 0 of 2000 rides).
//!
//! # Paired difference ([`paired_difference`])
//! Two controllers ride the same `n` rides. For one failure kind the rides
//! fall in a 2 × 2 table: failed under both (`both`), under the first only
//! (`only_a`), under the second only (`only_b`), under neither. The
//! difference of the two rates is `d = p_1 − p_2 = (only_a − only_b)/n`; its
//! interval is Newcombe's hybrid score interval for paired proportions
//! (R. G. Newcombe, *Improved confidence intervals for the difference between
//! binomial proportions based on paired data*, Statistics in Medicine 17,
//! 1998, method 10, with his continuity-corrected φ; one of the intervals that
//! M. W. Fagerland, S. Lydersen and P. Laake recommend, *Recommended tests
//! and confidence intervals for paired binomial proportions*, Statistics in
//! Medicine 33, 2014). With the Wilson intervals
//! `[l_1, u_1]`, `[l_2, u_2]` of `p_1 = (both + only_a)/n` and
//! `p_2 = (both + only_b)/n`, `A = both · neither − only_a · only_b`,
//! `C = A − n/2` if `A > n/2`, `0` if `0 ≤ A ≤ n/2`, `A` if `A < 0`, and
//! `φ = C / √(product of the four margins)` (0 where that product is 0):
//!
//! `lo = d − √((p_1 − l_1)² − 2φ (p_1 − l_1)(u_2 − p_2) + (u_2 − p_2)²)`,
//! `hi = d + √((u_1 − p_1)² − 2φ (u_1 − p_1)(p_2 − l_2) + (p_2 − l_2)²)`,
//!
//! clipped to `[−1, 1]` (a negative radicand, possible only through
//! rounding, counts as 0). Pairing removes the rides' own spread: the
//! interval of the difference is much narrower than the two rates' Wilson
//! intervals say, so a difference their overlap hides shows. The worked
//! example of the same authors' *Statistical Analysis of Contingency Tables*
//! (2017, chapter 8: complete response before and after consolidation
//! therapy, Cavo et al. 2012, the table `[[59, 6], [16, 80]]`) and of its R
//! package `contingencytables`: `both = 59, only_a = 6, only_b = 16,
//! n = 161` gives `−0.0621 [−0.1186, −0.0046]`.
//!
//! # Exactness
//! Counts are integers to the end: the margins' product is formed exactly
//! (in `u128`) and rounded to `f64` once, as Python's `math.sqrt` of an
//! integer does; the floating-point operations are those of the formulas
//! above, in their order.

use crate::stats::{Interval, StatsError};

/// The standard normal's 97.5 % quantile: the `z` of a two-sided 95 % interval.
pub const Z_95: f64 = 1.959963984540054;

fn out_of_range(field: &'static str, value: f64, allowed: String) -> StatsError {
    StatsError::OutOfRange {
        field,
        value,
        allowed,
    }
}

fn check_z(z: f64) -> Result<(), StatsError> {
    if z.is_finite() && z > 0.0 {
        Ok(())
    } else {
        Err(out_of_range("z", z, "(0, inf), finite".into()))
    }
}

/// The rate `k / n` with its Wilson score interval at normal quantile `z`
/// (module docs). Errors: `n = 0`, `k > n`, `z` not finite and positive.
pub fn wilson_interval(k: u64, n: u64, z: f64) -> Result<Interval, StatsError> {
    if n == 0 {
        return Err(out_of_range("n", 0.0, "1 or more trials".into()));
    }
    if k > n {
        return Err(out_of_range("k", k as f64, format!("0..={n} (at most n)")));
    }
    check_z(z)?;
    let nf = n as f64;
    let p = k as f64 / nf;
    let z2 = z * z;
    let denom = 1.0 + z2 / nf;
    let centre = (p + z2 / (2 * n) as f64) / denom;
    let half = z * (p * (1.0 - p) / nf + z2 / (4 * n * n) as f64).sqrt() / denom;
    let lo = if k == 0 { 0.0 } else { (centre - half).max(0.0) };
    let hi = if k == n { 1.0 } else { (centre + half).min(1.0) };
    Ok(Interval { point: p, lo, hi })
}

/// The counts of one failure kind over `n` rides two controllers both rode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PairedCounts {
    /// Rides failed under both controllers.
    pub both: u64,
    /// Rides failed under the first controller only.
    pub only_a: u64,
    /// Rides failed under the second controller only.
    pub only_b: u64,
    /// Rides in all (the four cells of the table add up to it).
    pub n: u64,
}

impl PairedCounts {
    /// Rides failed under neither controller.
    fn neither(&self) -> Result<u64, StatsError> {
        let failed = self.both as u128 + self.only_a as u128 + self.only_b as u128;
        if self.n == 0 {
            return Err(out_of_range("n", 0.0, "1 or more rides".into()));
        }
        if failed > self.n as u128 {
            return Err(out_of_range(
                "both + only_a + only_b",
                failed as f64,
                format!("0..={} (at most n)", self.n),
            ));
        }
        Ok(self.n - failed as u64)
    }
}

/// `p_1 − p_2` with Newcombe's hybrid score interval at normal quantile `z`
/// (module docs). Errors: `n = 0`, the cells adding up to more than `n`,
/// `z` not finite and positive.
pub fn paired_difference(counts: PairedCounts, z: f64) -> Result<Interval, StatsError> {
    let PairedCounts {
        both,
        only_a,
        only_b,
        n,
    } = counts;
    let neither = counts.neither()?;
    // `wilson_interval` checks `z`.
    let first = wilson_interval(both + only_a, n, z)?;
    let second = wilson_interval(both + only_b, n, z)?;
    let (p1, l1, u1) = (first.point, first.lo, first.hi);
    let (p2, l2, u2) = (second.point, second.lo, second.hi);
    let margins = [both + only_a, only_b + neither, both + only_b, only_a + neither]
        .iter()
        .map(|&m| m as u128)
        .product::<u128>();
    let a = both as i128 * neither as i128 - only_a as i128 * only_b as i128;
    // Newcombe's continuity correction of A (`A > n/2` compared exactly: `2A > n`).
    let corrected = if 2 * a > n as i128 {
        a as f64 - n as f64 / 2.0
    } else if a >= 0 {
        0.0
    } else {
        a as f64
    };
    let phi = if margins == 0 {
        0.0
    } else {
        corrected / (margins as f64).sqrt()
    };
    let d = p1 - p2;
    let radicand = |x: f64, y: f64| (x * x - 2.0 * phi * x * y + y * y).max(0.0);
    let lo = d - radicand(p1 - l1, u2 - p2).sqrt();
    let hi = d + radicand(u1 - p1, p2 - l2).sqrt();
    Ok(Interval {
        point: d,
        lo: lo.max(-1.0),
        hi: hi.min(1.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(x: f64, y: f64, tol: f64) -> bool {
        (x - y).abs() <= tol
    }

    #[test]
    fn wilson_gives_newcombes_single_proportion_examples() {
        // Newcombe, Statistics in Medicine 17 (1998) 857-872, Table II, method 3.
        for (k, n, lo, hi) in [
            (81, 263, 0.2553, 0.3662),
            (15, 148, 0.0624, 0.1605),
            (0, 20, 0.0, 0.1611),
            (1, 29, 0.0061, 0.1718),
        ] {
            let ci = wilson_interval(k, n, Z_95).unwrap();
            assert!(
                close(ci.lo, lo, 5e-5) && close(ci.hi, hi, 5e-5),
                "{k}/{n}: {ci:?}"
            );
            assert_eq!(ci.point, k as f64 / n as f64);
        }
        let all = wilson_interval(20, 20, Z_95).unwrap();
        assert_eq!((all.point, all.hi), (1.0, 1.0));
    }

    #[test]
    fn the_paired_difference_is_the_books_example() {
        let ci = paired_difference(
            PairedCounts {
                both: 59,
                only_a: 6,
                only_b: 16,
                n: 161,
            },
            Z_95,
        )
        .unwrap();
        assert!(close(ci.point, -0.0621, 5e-5), "{ci:?}");
        assert!(
            close(ci.lo, -0.1186, 5e-5) && close(ci.hi, -0.0046, 5e-5),
            "{ci:?}"
        );
    }

    #[test]
    fn swapping_the_controllers_mirrors_the_interval() {
        for (both, only_a, only_b, n) in [(59, 6, 16, 161), (3, 40, 12, 2000), (0, 0, 5, 10)] {
            let ab = paired_difference(
                PairedCounts {
                    both,
                    only_a,
                    only_b,
                    n,
                },
                Z_95,
            )
            .unwrap();
            let ba = paired_difference(
                PairedCounts {
                    both,
                    only_a: only_b,
                    only_b: only_a,
                    n,
                },
                Z_95,
            )
            .unwrap();
            assert!(close(ab.point, -ba.point, 1e-15));
            assert!(close(ab.lo, -ba.hi, 1e-12) && close(ab.hi, -ba.lo, 1e-12));
            assert!(ab.lo <= ab.point && ab.point <= ab.hi);
        }
    }

    #[test]
    fn discordant_rides_move_the_interval_off_zero() {
        let lo = |only_a| {
            paired_difference(
                PairedCounts {
                    both: 0,
                    only_a,
                    only_b: 0,
                    n: 2000,
                },
                Z_95,
            )
            .unwrap()
            .lo
        };
        // Four rides failed by one controller alone are noise, twelve are not.
        assert!(lo(4) < 0.0 && 0.0 < lo(12));
    }

    #[test]
    fn bad_counts_and_quantiles_are_refused_by_name() {
        let message = |r: Result<Interval, StatsError>| r.unwrap_err().to_string();
        assert!(message(wilson_interval(1, 0, Z_95)).starts_with("n = 0"));
        assert!(message(wilson_interval(3, 2, Z_95)).contains("k = 3"));
        assert!(message(wilson_interval(1, 2, f64::NAN)).starts_with("z = NaN"));
        let counts = PairedCounts {
            both: 2,
            only_a: 2,
            only_b: 2,
            n: 5,
        };
        let text = message(paired_difference(counts, Z_95));
        assert!(
            text.contains("both + only_a + only_b = 6") && text.contains("0..=5"),
            "{text}"
        );
        assert!(message(paired_difference(PairedCounts { n: 0, ..counts }, Z_95)).starts_with("n = 0"));
        assert!(message(paired_difference(PairedCounts { n: 9, ..counts }, -1.0)).starts_with("z = -1"));
    }
}

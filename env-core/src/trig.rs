//! A cosine without branches, so that a loop over rides vectorizes.
//!
//! The crank force `F_c = ½ (1 + cos 2θ) F_pedal` (eq 2-8) needs a cosine at
//! every RK4 stage, and libm's `cos` (a call with range and quadrant
//! branches) was 40 % of an env-step. [`cos`] is the same algorithm as
//! FreeBSD's `cos` (Cody–Waite reduction by π/2, then the minimax
//! polynomials of `__kernel_cos` and `__kernel_sin` on [−π/4, π/4]) written
//! with selects instead of branches: the compiler turns a loop of it over
//! lanes into SIMD code, and because it uses only IEEE-exact operations
//! (`+ − ×`, no fused multiply-add), a lane computes the same bits as a lone
//! call on any CPU. It differs from libm's `cos` by at most 2^-53 (measured
//! in the tests over the range a ride uses and next to the quadrant ends).
//!
//! The reduction is exact for `|x| < REDUCTION_LIMIT` (about 1.6·10^6 rad:
//! a crank turning 2θ at 20 rad/s for 11 hours); beyond, [`cos`] falls back
//! to libm, value by value, so a result still depends only on its argument.

// The constants are FreeBSD's (msun), digit for digit as published.
#![allow(clippy::excessive_precision)]

/// Arguments up to this magnitude are reduced without error, rad: the
/// quadrant count `n` stays below 2^20, so `n · PIO2_HI` (33 significant bits)
/// is exact.
pub const REDUCTION_LIMIT: f64 = 1.6e6;

/// 2/π.
const INV_PIO2: f64 = std::f64::consts::FRAC_2_PI;
/// The first 33 bits of π/2.
const PIO2_HI: f64 = 1.570_796_326_734_125_614_17;
/// π/2 − `PIO2_HI`.
const PIO2_LO: f64 = 6.077_100_506_506_192_249_32e-11;
/// 1.5 · 2^52: adding it rounds to an integer held in the low mantissa bits.
const ROUNDING: f64 = 6_755_399_441_055_744.0;

/// `cos x` (within 2^-53 of libm's), the same bits in every lane and every build.
#[inline(always)]
pub fn cos(x: f64) -> f64 {
    if in_range(x) {
        cos_in_range(x)
    } else {
        // Not reached on a ride (see module docs); keeps the result exact.
        x.cos()
    }
}

/// Whether [`cos_in_range`] of `x` is [`cos`] of it: `|x|` below
/// [`REDUCTION_LIMIT`] (false for NaN).
#[inline(always)]
pub fn in_range(x: f64) -> bool {
    x.abs() < REDUCTION_LIMIT
}

/// [`cos`] for arguments [`in_range`], branch-free, so that a loop of it
/// over lanes vectorizes; meaningless for others.
#[inline(always)]
pub fn cos_in_range(x: f64) -> f64 {
    let (quadrant, sin_r, cos_r) = reduced(x);
    // cos(r + n π/2) = cos r, −sin r, −cos r, sin r for n mod 4 = 0..3,
    // chosen with bit masks: a `match` or `if` here becomes a branch per
    // lane, which blocks vectorization (and mispredicts).
    let take_sin = (quadrant & 1).wrapping_neg();
    let value = (sin_r.to_bits() & take_sin) | (cos_r.to_bits() & !take_sin);
    let negate = ((quadrant + 1) & 2) << 62;
    f64::from_bits(value ^ negate)
}

/// `(sin x, cos x)` for arguments [`in_range`], from one reduction; the
/// cosine is [`cos_in_range`]'s, bit for bit, and the sine is within 2^-53
/// of libm's likewise. Branch-free.
#[inline(always)]
pub fn sin_cos_in_range(x: f64) -> (f64, f64) {
    let (quadrant, sin_r, cos_r) = reduced(x);
    // sin(r + n π/2) = sin r, cos r, −sin r, −cos r for n mod 4 = 0..3.
    let take_cos = (quadrant & 1).wrapping_neg();
    let sin_value = (cos_r.to_bits() & take_cos) | (sin_r.to_bits() & !take_cos);
    let sin_negate = (quadrant & 2) << 62;
    let cos_value = (sin_r.to_bits() & take_cos) | (cos_r.to_bits() & !take_cos);
    let cos_negate = ((quadrant + 1) & 2) << 62;
    (
        f64::from_bits(sin_value ^ sin_negate),
        f64::from_bits(cos_value ^ cos_negate),
    )
}

/// `x = n π/2 + r` with `|r| ≤ π/4` (plus rounding): `(n mod 4, sin r, cos r)`.
#[inline(always)]
fn reduced(x: f64) -> (u64, f64, f64) {
    let shifted = x * INV_PIO2 + ROUNDING;
    let n = shifted - ROUNDING;
    let quadrant = shifted.to_bits() & 3;
    let r = (x - n * PIO2_HI) - n * PIO2_LO;
    let z = r * r;
    (quadrant, kernel_sin(r, z), kernel_cos(r, z))
}

/// `cos r` on [−π/4, π/4], with `z = r²` (FreeBSD `__kernel_cos`, tail 0).
#[inline(always)]
fn kernel_cos(_r: f64, z: f64) -> f64 {
    const C1: f64 = 4.166_666_666_666_660_190_37e-2;
    const C2: f64 = -1.388_888_888_887_410_957_49e-3;
    const C3: f64 = 2.480_158_728_947_672_941_78e-5;
    const C4: f64 = -2.755_731_435_139_066_330_35e-7;
    const C5: f64 = 2.087_572_321_298_174_827_90e-9;
    const C6: f64 = -1.135_964_755_778_819_482_65e-11;
    let w = z * z;
    let poly = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let half_z = 0.5 * z;
    let one_minus = 1.0 - half_z;
    // 1 − z/2 + z·poly, with the rounding error of 1 − z/2 added back.
    one_minus + (((1.0 - one_minus) - half_z) + z * poly)
}

/// `sin r` on [−π/4, π/4], with `z = r²` (FreeBSD `__kernel_sin`, tail 0).
#[inline(always)]
fn kernel_sin(r: f64, z: f64) -> f64 {
    const S1: f64 = -1.666_666_666_666_663_243_48e-1;
    const S2: f64 = 8.333_333_333_322_489_461_24e-3;
    const S3: f64 = -1.984_126_982_985_794_931_34e-4;
    const S4: f64 = 2.755_731_370_707_006_767_89e-6;
    const S5: f64 = -2.505_076_025_340_686_341_95e-8;
    const S6: f64 = 1.589_690_995_211_550_102_21e-10;
    let w = z * z;
    let poly = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    r + z * r * (S1 + z * poly)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn sin_cos_matches_libm_and_cos_in_range_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..100_000 {
            let x: f64 = rng.random_range(-20.0..20.0);
            let (sin, cos) = sin_cos_in_range(x);
            assert_eq!(cos.to_bits(), cos_in_range(x).to_bits(), "{x}");
            assert!(
                (sin - x.sin()).abs() <= f64::EPSILON,
                "sin {x}: {sin} vs {}",
                x.sin()
            );
        }
        assert_eq!(sin_cos_in_range(0.0), (0.0, 1.0));
    }

    /// Largest |cos(x) − x.cos()| over `xs` in units of 2^-53, and where.
    fn worst_ulp(xs: impl Iterator<Item = f64>) -> (f64, f64) {
        let mut worst = (0.0, 0.0);
        for x in xs {
            let err = (cos(x) - x.cos()).abs() / f64::EPSILON * 2.0;
            if err > worst.0 {
                worst = (err, x);
            }
        }
        worst
    }

    #[test]
    fn agrees_with_libm_on_a_ride_s_range() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (err, x) = worst_ulp((0..400_000).map(|_| rng.random_range(-10.0..200.0)));
        assert!(err <= 1.0, "{err} ulp at {x}");
        let (err, x) = worst_ulp((0..400_000).map(|_| rng.random_range(-REDUCTION_LIMIT..REDUCTION_LIMIT)));
        assert!(err <= 1.0, "{err} ulp at {x}");
    }

    #[test]
    fn is_accurate_next_to_the_quadrant_boundaries() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let near = (0..200_000).map(|_| {
            let n = rng.random_range(-1_000_000i64..1_000_000) as f64;
            n * std::f64::consts::FRAC_PI_2 + rng.random_range(-1e-6..1e-6)
        });
        let (err, x) = worst_ulp(near);
        assert!(err <= 1.0, "{err} ulp at {x}");
    }

    #[test]
    fn exact_values_and_special_arguments() {
        assert_eq!(cos(0.0), 1.0);
        assert_eq!(cos(-0.0), 1.0);
        assert_eq!(cos(1e-300), 1.0);
        assert!((cos(std::f64::consts::PI) + 1.0).abs() <= f64::EPSILON);
        assert!(cos(f64::NAN).is_nan());
        assert!(cos(f64::INFINITY).is_nan());
        assert_eq!(cos(1e7), 1e7f64.cos(), "beyond the limit it is libm's");
        assert_eq!(cos(-2.5), cos(2.5), "even");
    }

    #[test]
    fn the_branch_free_form_is_cos_in_range() {
        for x in [0.0, 1.0, -3.0, 1e5, -1.5e6, 0.785, 1e-9, 12_345.678] {
            assert!(in_range(x));
            assert_eq!(cos_in_range(x).to_bits(), cos(x).to_bits(), "x = {x}");
        }
        for x in [REDUCTION_LIMIT, -2e6, f64::NAN, f64::INFINITY] {
            assert!(!in_range(x), "{x}");
        }
    }
}

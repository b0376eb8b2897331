//! The one range check of the crate, and how numbers are printed in messages.
//!
//! Every module's error enum wraps a [`RangeError`] (`#[from]`), so every
//! out-of-range message has one format:
//! `{field} = {value} is outside the allowed range {allowed}`, with the value
//! printed by [`Num`]: plainly when moderate, in exponent form beyond a
//! sensible size (never 300 digits).

use std::borrow::Cow;
use std::fmt;

/// A number for a message: `{}` when `1e-4 <= |v| < 1e6`, for whole numbers
/// below 1e15 (counts such as `num_envs = 16777216`) and for 0, NaN and ±inf;
/// `{:e}` otherwise (`1e308`, `2.5e-7`, `1.2345675e6`), so huge and tiny values
/// stay short.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        let a = v.abs();
        let whole = a < 1e15 && v.fract() == 0.0;
        if v.is_finite() && v != 0.0 && !whole && !(1e-4..1e6).contains(&a) {
            write!(f, "{v:e}")
        } else {
            write!(f, "{v}")
        }
    }
}

/// A value outside its allowed range (NaN and ±inf are always outside).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field} = {} is outside the allowed range {allowed}", Num(*.value))]
pub struct RangeError {
    /// Dotted path of the field, e.g. `bike.mass_kg` or `course.points[2].elevation`.
    pub field: Cow<'static, str>,
    /// The value given.
    pub value: f64,
    /// The allowed range, in words, e.g. `(0, 1000] kg`.
    pub allowed: Cow<'static, str>,
}

impl RangeError {
    /// A range error naming `field`, `value` and `allowed`.
    pub fn new(
        field: impl Into<Cow<'static, str>>,
        value: f64,
        allowed: impl Into<Cow<'static, str>>,
    ) -> Self {
        RangeError {
            field: field.into(),
            value,
            allowed: allowed.into(),
        }
    }
}

/// `Ok(value)` if `value` is finite and `ok` holds, else a [`RangeError`].
/// The field and the allowed range are only turned into strings on failure.
#[inline]
pub fn check<F, A>(field: F, value: f64, ok: bool, allowed: A) -> Result<f64, RangeError>
where
    F: Into<Cow<'static, str>>,
    A: Into<Cow<'static, str>>,
{
    if value.is_finite() && ok {
        Ok(value)
    } else {
        Err(RangeError::new(field, value, allowed))
    }
}

/// `Ok(value)` if `value` is finite and in `[lo, hi]`, else a [`RangeError`].
#[inline]
pub fn in_range<F, A>(field: F, value: f64, lo: f64, hi: f64, allowed: A) -> Result<f64, RangeError>
where
    F: Into<Cow<'static, str>>,
    A: Into<Cow<'static, str>>,
{
    check(field, value, value >= lo && value <= hi, allowed)
}

/// A byte count for a message, in GiB with one decimal.
struct Gib(u64);

impl fmt::Display for Gib {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:.1} GiB", self.0 as f64 / GIB as f64)
    }
}

/// One gibibyte, bytes.
pub const GIB: u64 = 1 << 30;

/// A request whose memory is estimated before allocating: refused above a
/// documented limit, or failed to allocate below it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SizeError {
    /// The estimate is above the limit.
    #[error(
        "{field} = {} needs an estimated {bytes} bytes ({}), above the limit of {limit} bytes ({}){hint}",
        Num(*.value),
        Gib(*.bytes),
        Gib(*.limit)
    )]
    OverBudget {
        /// The field that sets the size, e.g. `duration_s` or `num_envs`.
        field: Cow<'static, str>,
        /// Its value.
        value: f64,
        /// The estimated bytes.
        bytes: u64,
        /// The limit, bytes.
        limit: u64,
        /// What else sets the size, e.g. `; rows = duration_s / sim.control_period_s`.
        hint: &'static str,
    },
    /// The allocator refused a buffer below the limit.
    #[error("cannot allocate {bytes} bytes ({}) for {what}: out of memory", Gib(*.bytes))]
    Alloc {
        /// The buffer.
        what: &'static str,
        /// Its size, bytes.
        bytes: u64,
    },
}

/// `Ok(())` if `bytes <= limit`, else [`SizeError::OverBudget`].
pub fn budget(
    field: impl Into<Cow<'static, str>>,
    value: f64,
    bytes: u64,
    limit: u64,
    hint: &'static str,
) -> Result<(), SizeError> {
    if bytes <= limit {
        Ok(())
    } else {
        Err(SizeError::OverBudget {
            field: field.into(),
            value,
            bytes,
            limit,
            hint,
        })
    }
}

/// An empty vector with room for exactly `n` items, or
/// [`SizeError::Alloc`] (never an abort) if the allocator refuses.
pub fn try_with_capacity<T>(what: &'static str, n: usize) -> Result<Vec<T>, SizeError> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| SizeError::Alloc {
        what,
        bytes: (n as u64).saturating_mul(std::mem::size_of::<T>() as u64),
    })?;
    Ok(v)
}

/// `n` clones of `value`, allocated fallibly (see [`try_with_capacity`]).
pub fn try_vec<T: Clone>(what: &'static str, n: usize, value: T) -> Result<Vec<T>, SizeError> {
    let mut v = try_with_capacity(what, n)?;
    v.resize(n, value);
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moderate_values_print_plainly_and_others_with_an_exponent() {
        for (v, s) in [
            (1.2, "1.2"),
            (0.0, "0"),
            (-3.0, "-3"),
            (0.0001, "0.0001"),
            (999_999.0, "999999"),
            (1e6, "1000000"),
            (1234567.5, "1.2345675e6"),
            (1e15, "1e15"),
            (1e308, "1e308"),
            (-2.5e-7, "-2.5e-7"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
        ] {
            assert_eq!(Num(v).to_string(), s);
        }
    }

    #[test]
    fn the_message_names_field_value_and_range() {
        let e = in_range("drivetrain.efficiency", 1.2, 1e-300, 1.0, "(0, 1]").unwrap_err();
        assert_eq!(
            e.to_string(),
            "drivetrain.efficiency = 1.2 is outside the allowed range (0, 1]"
        );
        let e = check(String::from("bike.mass_kg"), 1e308, false, "(0, 1000] kg").unwrap_err();
        assert_eq!(
            e.to_string(),
            "bike.mass_kg = 1e308 is outside the allowed range (0, 1000] kg"
        );
        assert!(in_range("x", f64::NAN, 0.0, 1.0, "[0, 1]").is_err());
        assert_eq!(in_range("x", 1.0, 0.0, 1.0, "[0, 1]"), Ok(1.0));
    }

    #[test]
    fn budgets_and_fallible_allocations_are_typed_errors() {
        let e = budget("num_envs", 16777216.0, 9 * GIB, 8 * GIB, "").unwrap_err();
        assert_eq!(
            e.to_string(),
            "num_envs = 16777216 needs an estimated 9663676416 bytes (9.0 GiB), \
             above the limit of 8589934592 bytes (8.0 GiB)"
        );
        let e = try_with_capacity::<u64>("the test", usize::MAX / 2).unwrap_err();
        assert!(e.to_string().starts_with("cannot allocate"), "{e}");
        assert_eq!(try_vec("x", 3, 1u8).unwrap(), vec![1, 1, 1]);
    }
}

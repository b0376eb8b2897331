//! Wind along the road: steady, gusty and drifting (thesis eqs 2-10..2-12, 5.4).
//!
//! The aerodynamic force uses the air speed `v + v_w` (eq 2-11), where `v_w`
//! is the wind component along the road in m/s, **positive for a headwind**
//! and negative for a tailwind, as in the thesis's aerodynamic subsystem
//! (3.1.5). The thesis only has a constant headwind; its future work (5.4)
//! asks for "random wind gusts, a steady head or tail wind, or varying head
//! and tail wind". Here
//!
//! `v_w(t) = clamp(mean + drift(t) + gust(t), −max_abs, max_abs)`
//!
//! where `gust` and `drift` are independent zero-mean Ornstein–Uhlenbeck
//! processes: fast gusts (σ = `gust_sigma_mps`, time constant `gust_tau_s`)
//! and a slow drift of the mean (`drift_sigma_mps`, `drift_tau_s`), so the
//! wind can turn from head to tail over a ride. Each process `x` with
//! stationary standard deviation σ and time constant τ advances by the exact
//! discretization
//!
//! `x ← x e^{−dt/τ} + σ sqrt(1 − e^{−2dt/τ}) N(0, 1)`,
//!
//! which is the OU update `x ← μ + (x − μ)e^{−dt/τ} + …` with the mean μ
//! carried by `mean_mps`. Any step size gives the exact law of the continuous
//! process at the step ends. A ride ([`crate::sim::Ride`]) holds the wind
//! for `wind_step_s` ([`crate::sim::SimConfig`], default 0.1 s, a whole
//! number of physics steps) and then advances both processes by that step.
//! The held wind has the exact law at the update times; what it leaves out
//! is the variation within a step, whose mean square is about `T/τ` of `σ²`
//! for a hold of `T`: 3 % for the default gusts (τ = 3 s), 0.02 % for the
//! drift. Updating every 0.01 s physics step instead drew ten normals per
//! control period and took a quarter of a batch step.
//!
//! Randomness comes from a xoshiro256++ generator (`rand_xoshiro`) seeded
//! with `seed_from_u64(seed)` (SplitMix64): portable and versioned, with 32
//! bytes of state (a tenth of ChaCha8's) and 30 % less time per normal draw
//! than ChaCha8; a ride draws two normals per wind step.
//! A process with σ = 0 is switched off and draws nothing, so a steady wind
//! consumes no random numbers and its speed is exactly `mean_mps` (clamped).
//! At [`WindSpec::build`] the initial gust, then the initial drift, are drawn
//! from their stationary distributions `N(0, σ²)`; each [`Wind::advance`]
//! draws one normal for the gust, then one for the drift (active ones only).
//! [`Wind`] serializes with its RNG state, so a saved wind continues
//! bit-identically.

use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// Largest `|wind.mean_mps|` and `wind.max_abs_mps`, m/s: the strongest
/// tornado winds; keeps the air speed and the drag `K_A (v + v_w)²` finite.
pub const MAX_WIND_MPS: f64 = 100.0;
/// Largest gust or drift sigma, m/s: storm gusts vary by ~10 m/s; 50 keeps
/// the unclamped wind (mean + a few sigma) within a few hundred m/s.
pub const MAX_WIND_SIGMA_MPS: f64 = 50.0;
/// Smallest gust or drift time constant, s: below the shortest physics
/// step (1e-5 s), so any shorter one would only give the same white noise.
pub const MIN_WIND_TAU_S: f64 = 1e-6;
/// Largest gust or drift time constant, s (about 4 months): keeps `dt/τ`
/// far from the subnormal range in the OU coefficients.
pub const MAX_WIND_TAU_S: f64 = 1e7;

/// What a scenario file says about the wind; every field has a default, so an
/// empty table is a calm day. Unknown keys are rejected. In TOML:
///
/// ```toml
/// [wind]
/// mean_mps = 2.0         # steady 2 m/s headwind
/// gust_sigma_mps = 1.5   # gusts: stationary std 1.5 m/s ...
/// gust_tau_s = 3.0       # ... decorrelating over about 3 s
/// drift_sigma_mps = 3.0  # the mean wanders by about ±3 m/s ...
/// drift_tau_s = 600.0    # ... over about 10 minutes
/// max_abs_mps = 25.0     # optional clamp
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindSpec {
    /// Steady wind along the road, m/s, positive = headwind (thesis eq 2-11);
    /// in [−100, 100] ([`MAX_WIND_MPS`]). Default 0.
    pub mean_mps: f64,
    /// Stationary standard deviation of the gusts, m/s; in [0, 50]
    /// ([`MAX_WIND_SIGMA_MPS`]; 0 = no gusts). Default 0.
    pub gust_sigma_mps: f64,
    /// Time constant of the gusts, s; in [1e-6, 1e7] ([`MIN_WIND_TAU_S`],
    /// [`MAX_WIND_TAU_S`]). Default 3.
    pub gust_tau_s: f64,
    /// Stationary standard deviation of the slow drift of the mean, m/s;
    /// in [0, 50] ([`MAX_WIND_SIGMA_MPS`]; 0 = no drift). Default 0.
    pub drift_sigma_mps: f64,
    /// Time constant of the drift, s; in [1e-6, 1e7]. Default 600.
    pub drift_tau_s: f64,
    /// Optional bound on `|wind|`, m/s; in (0, 100] ([`MAX_WIND_MPS`]) and
    /// ≥ `|mean_mps|`.
    /// Default: none (unbounded). Omitted from the serialized form when none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_abs_mps: Option<f64>,
}

impl Default for WindSpec {
    /// Calm: no wind at all.
    fn default() -> Self {
        WindSpec {
            mean_mps: 0.0,
            gust_sigma_mps: 0.0,
            gust_tau_s: 3.0,
            drift_sigma_mps: 0.0,
            drift_tau_s: 600.0,
            max_abs_mps: None,
        }
    }
}

impl WindSpec {
    /// A steady wind of `mean_mps` m/s (positive = headwind), no gusts or drift.
    pub fn steady(mean_mps: f64) -> WindSpec {
        WindSpec {
            mean_mps,
            ..WindSpec::default()
        }
    }

    /// Checks every field against its documented range.
    pub fn validate(&self) -> Result<(), WindError> {
        use crate::check::{check, in_range};
        in_range(
            "wind.mean_mps",
            self.mean_mps,
            -MAX_WIND_MPS,
            MAX_WIND_MPS,
            "[-100, 100] m/s",
        )?;
        for (field, sigma) in [
            ("wind.gust_sigma_mps", self.gust_sigma_mps),
            ("wind.drift_sigma_mps", self.drift_sigma_mps),
        ] {
            in_range(field, sigma, 0.0, MAX_WIND_SIGMA_MPS, "[0, 50] m/s")?;
        }
        for (field, tau) in [
            ("wind.gust_tau_s", self.gust_tau_s),
            ("wind.drift_tau_s", self.drift_tau_s),
        ] {
            check(
                field,
                tau,
                (MIN_WIND_TAU_S..=MAX_WIND_TAU_S).contains(&tau),
                "[1e-6, 1e7] s",
            )?;
        }
        if let Some(max) = self.max_abs_mps {
            check(
                "wind.max_abs_mps",
                max,
                max > 0.0 && max >= self.mean_mps.abs() && max <= MAX_WIND_MPS,
                "(0, 100] m/s and >= |wind.mean_mps|",
            )?;
        }
        Ok(())
    }

    /// Validates the spec and starts the wind from `seed`, drawing the
    /// initial gust and drift from their stationary distributions.
    pub fn build(&self, seed: u64) -> Result<Wind, WindError> {
        self.validate()?;
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let gust_mps = stationary_draw(&mut rng, self.gust_sigma_mps);
        let drift_mps = stationary_draw(&mut rng, self.drift_sigma_mps);
        Ok(Wind {
            spec: self.clone(),
            gust_mps,
            drift_mps,
            rng,
        })
    }
}

fn stationary_draw(rng: &mut Xoshiro256PlusPlus, sigma: f64) -> f64 {
    if sigma > 0.0 {
        sigma * rng.sample::<f64, _>(StandardNormal)
    } else {
        0.0
    }
}

/// Why a wind spec (or a deserialized wind state) was rejected; the message
/// names the field, its value and the allowed range.
#[derive(Debug, thiserror::Error)]
pub enum WindError {
    /// A number outside its allowed range (NaN and ±inf are always
    /// rejected); the field is e.g. `wind.gust_tau_s`.
    #[error(transparent)]
    OutOfRange(#[from] crate::check::RangeError),
}

/// The running wind (thesis eq 2-11 input): a validated [`WindSpec`], the
/// current gust and drift, and the RNG. `Clone` and serde round trips
/// (including the RNG state) continue bit-identically; deserializing
/// re-validates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "WindState")]
pub struct Wind {
    spec: WindSpec,
    gust_mps: f64,
    drift_mps: f64,
    rng: Xoshiro256PlusPlus,
}

/// The unvalidated serialized form of [`Wind`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WindState {
    spec: WindSpec,
    gust_mps: f64,
    drift_mps: f64,
    rng: Xoshiro256PlusPlus,
}

impl TryFrom<WindState> for Wind {
    type Error = WindError;

    fn try_from(state: WindState) -> Result<Self, Self::Error> {
        state.spec.validate()?;
        for (field, value, sigma) in [
            ("wind.gust_mps", state.gust_mps, state.spec.gust_sigma_mps),
            ("wind.drift_mps", state.drift_mps, state.spec.drift_sigma_mps),
        ] {
            // A stationary OU value beyond 40 sigma has probability below
            // 1e-300: only a tampered state holds one.
            let ok = value.abs() <= 40.0 * sigma;
            crate::check::check(
                field,
                value,
                ok,
                "[-40 sigma, 40 sigma] m/s (0 when its sigma is 0)",
            )?;
        }
        Ok(Wind {
            spec: state.spec,
            gust_mps: state.gust_mps,
            drift_mps: state.drift_mps,
            rng: state.rng,
        })
    }
}

impl Wind {
    /// Current wind along the road, m/s, positive = headwind (eq 2-11):
    /// `clamp(mean + drift + gust, −max_abs, max_abs)`. Hold it constant
    /// within a physics step.
    #[inline]
    pub fn speed_mps(&self) -> f64 {
        let v = self.spec.mean_mps + self.drift_mps + self.gust_mps;
        match self.spec.max_abs_mps {
            Some(max) => v.clamp(-max, max),
            None => v,
        }
    }

    /// Current gust component, m/s (0 without gusts).
    pub fn gust_mps(&self) -> f64 {
        self.gust_mps
    }

    /// Current drift of the mean, m/s (0 without drift).
    pub fn drift_mps(&self) -> f64 {
        self.drift_mps
    }

    /// The validated spec this wind was built from.
    pub fn spec(&self) -> &WindSpec {
        &self.spec
    }

    /// Advances the gust and drift processes by `dt_s` seconds with the exact
    /// Ornstein–Uhlenbeck discretization (module docs): one normal draw for
    /// the gust, then one for the drift, each only if its σ > 0. An infinite
    /// `dt_s` draws fresh stationary values. A `dt_s` that is not > 0 (zero,
    /// negative or NaN) changes nothing and draws nothing.
    #[inline]
    pub fn advance(&mut self, dt_s: f64) {
        if let Some(step) = self.step_coefficients(dt_s) {
            self.advance_by(&step);
        }
    }

    /// The coefficients of [`Wind::advance`] by `dt_s` (`None` when `dt_s`
    /// is not > 0), for repeated steps of one size with [`Wind::advance_by`]:
    /// the exponentials are then computed once instead of at every step, with
    /// bit-identical results.
    pub(crate) fn step_coefficients(&self, dt_s: f64) -> Option<WindStep> {
        if dt_s.is_nan() || dt_s <= 0.0 {
            return None;
        }
        Some(WindStep {
            gust: OuCoefficients::new(self.spec.gust_sigma_mps, self.spec.gust_tau_s, dt_s),
            drift: OuCoefficients::new(self.spec.drift_sigma_mps, self.spec.drift_tau_s, dt_s),
        })
    }

    /// [`Wind::advance`] with coefficients from this wind's
    /// [`Wind::step_coefficients`].
    #[inline]
    pub(crate) fn advance_by(&mut self, step: &WindStep) {
        self.gust_mps = step.gust.step(&mut self.rng, self.gust_mps);
        self.drift_mps = step.drift.step(&mut self.rng, self.drift_mps);
    }
}

/// The coefficients of one [`Wind::advance`] step of a fixed size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct WindStep {
    gust: OuCoefficients,
    drift: OuCoefficients,
}

/// `x ← decay · x + spread · N(0, 1)` of one OU process and step size;
/// `None` for a switched-off process (σ = 0), which draws nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
struct OuCoefficients(Option<(f64, f64)>);

impl OuCoefficients {
    /// `e^{−dt/τ}` and `σ sqrt(1 − e^{−2dt/τ})`, with `1 − e^{−dt/τ}` from
    /// `expm1` for accuracy at small `dt/τ`.
    #[inline]
    fn new(sigma: f64, tau_s: f64, dt_s: f64) -> Self {
        if sigma == 0.0 {
            return OuCoefficients(None);
        }
        let em = (-dt_s / tau_s).exp_m1(); // e^{−dt/τ} − 1, in [−1, 0)
        let decay = 1.0 + em;
        // 1 − e^{−2dt/τ} = (1 − e^{−dt/τ})(1 + e^{−dt/τ}) = −em (2 + em)
        let spread = sigma * (-em * (2.0 + em)).sqrt();
        OuCoefficients(Some((decay, spread)))
    }

    #[inline]
    fn step(&self, rng: &mut Xoshiro256PlusPlus, x: f64) -> f64 {
        match self.0 {
            None => x,
            Some((decay, spread)) => x * decay + spread * rng.sample::<f64, _>(StandardNormal),
        }
    }
}

/// One exact OU step of a zero-mean process: `x e^{−dt/τ} + σ sqrt(1 − e^{−2dt/τ}) N`.
#[cfg(test)]
fn ou_step(rng: &mut Xoshiro256PlusPlus, x: f64, sigma: f64, tau_s: f64, dt_s: f64) -> f64 {
    OuCoefficients::new(sigma, tau_s, dt_s).step(rng, x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calm_by_default_and_steady_draws_nothing() {
        let mut wind = WindSpec::default().build(1).unwrap();
        assert_eq!(wind.speed_mps(), 0.0);
        let mut steady = WindSpec::steady(-3.25).build(7).unwrap();
        let untouched = Xoshiro256PlusPlus::seed_from_u64(7);
        for _ in 0..1000 {
            steady.advance(0.01);
            wind.advance(0.01);
            assert_eq!(steady.speed_mps(), -3.25);
        }
        assert_eq!(steady.rng, untouched);
    }

    #[test]
    fn ou_step_with_infinite_dt_is_a_fresh_draw() {
        let mut a = Xoshiro256PlusPlus::seed_from_u64(3);
        let mut b = a.clone();
        let x = ou_step(&mut a, 100.0, 2.0, 5.0, f64::INFINITY);
        assert_eq!(x, 2.0 * b.sample::<f64, _>(StandardNormal));
    }

    #[test]
    fn bad_dt_is_a_no_op() {
        let spec = WindSpec {
            gust_sigma_mps: 1.0,
            ..WindSpec::default()
        };
        let mut wind = spec.build(5).unwrap();
        let before = wind.clone();
        wind.advance(0.0);
        wind.advance(-1.0);
        wind.advance(f64::NAN);
        assert_eq!(wind, before);
    }

    #[test]
    fn clamp_bounds_the_speed() {
        let spec = WindSpec {
            mean_mps: 1.0,
            gust_sigma_mps: 50.0,
            max_abs_mps: Some(2.0),
            ..WindSpec::default()
        };
        let mut wind = spec.build(9).unwrap();
        for _ in 0..1000 {
            wind.advance(0.1);
            assert!(wind.speed_mps().abs() <= 2.0);
        }
    }
}

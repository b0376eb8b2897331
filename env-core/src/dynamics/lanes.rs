//! The RK4 step of `L` independent rides at once, structure-of-arrays.
//!
//! Each RK4 stage is one loop over the lanes (rides) whose body is plain
//! scalar arithmetic (`+ − × ÷`, comparisons, selects and the branch-free
//! [`trig::cos_in_range`]) on arrays indexed by the lane: the compiler's
//! loop vectorizer turns it into SIMD code, and each lane computes exactly
//! the bits of a lone ride, which gives the same result stepped alone
//! (`L = 1`) or in any lane of any group. Only the grade lookups (a
//! different course per lane) are a scalar loop between the stages.

// Loops index many arrays by the same lane, which is the point of the layout.
#![allow(clippy::needless_range_loop)]

use super::{Inputs, Integrator, Model, State, Work, FLUSH_BELOW};
use crate::course::GradeSpan;
use crate::trig;
use crate::GRAVITY_MPS2;

/// The state of `L` rides, one array per [`State`] field.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LaneStates<const L: usize> {
    distance_m: [f64; L],
    speed_mps: [f64; L],
    crank_angle_rad: [f64; L],
    cadence_lag_rpm: [f64; L],
    propulsion_j: [f64; L],
    aero_j: [f64; L],
    slope_j: [f64; L],
    rolling_j: [f64; L],
}

impl<const L: usize> Default for LaneStates<L> {
    fn default() -> Self {
        LaneStates {
            distance_m: [0.0; L],
            speed_mps: [0.0; L],
            crank_angle_rad: [0.0; L],
            cadence_lag_rpm: [0.0; L],
            propulsion_j: [0.0; L],
            aero_j: [0.0; L],
            slope_j: [0.0; L],
            rolling_j: [0.0; L],
        }
    }
}

impl<const L: usize> LaneStates<L> {
    /// The lanes holding `states`.
    pub(crate) fn gather(states: [State; L]) -> Self {
        let mut lanes = LaneStates::default();
        for (l, s) in states.iter().enumerate() {
            lanes.set_lane(l, s);
        }
        lanes
    }

    /// The state of lane `l`.
    pub(crate) fn lane(&self, l: usize) -> State {
        State {
            distance_m: self.distance_m[l],
            speed_mps: self.speed_mps[l],
            crank_angle_rad: self.crank_angle_rad[l],
            cadence_lag_rpm: self.cadence_lag_rpm[l],
            work: Work {
                propulsion_j: self.propulsion_j[l],
                aero_j: self.aero_j[l],
                slope_j: self.slope_j[l],
                rolling_j: self.rolling_j[l],
            },
        }
    }

    /// Sets lane `l` to `state`.
    #[inline(always)]
    pub(crate) fn set_lane(&mut self, l: usize, state: &State) {
        self.distance_m[l] = state.distance_m;
        self.speed_mps[l] = state.speed_mps;
        self.crank_angle_rad[l] = state.crank_angle_rad;
        self.cadence_lag_rpm[l] = state.cadence_lag_rpm;
        self.propulsion_j[l] = state.work.propulsion_j;
        self.aero_j[l] = state.work.aero_j;
        self.slope_j[l] = state.work.slope_j;
        self.rolling_j[l] = state.work.rolling_j;
    }
}

impl State {
    /// `self + h · rate`.
    #[inline(always)]
    fn add_scaled(&self, rate: &State, h: f64) -> State {
        let mut s = *self;
        s.accumulate(rate, h);
        s
    }

    /// `self += h · rate`.
    #[inline(always)]
    fn accumulate(&mut self, rate: &State, h: f64) {
        self.distance_m += h * rate.distance_m;
        self.speed_mps += h * rate.speed_mps;
        self.crank_angle_rad += h * rate.crank_angle_rad;
        self.cadence_lag_rpm += h * rate.cadence_lag_rpm;
        self.work.propulsion_j += h * rate.work.propulsion_j;
        self.work.aero_j += h * rate.work.aero_j;
        self.work.slope_j += h * rate.work.slope_j;
        self.work.rolling_j += h * rate.work.rolling_j;
    }

    /// The end of a step: speed clamped at 0, and the cadence-filter state
    /// flushed to 0 below [`FLUSH_BELOW`] (see there).
    #[inline(always)]
    fn finish_step(&mut self) {
        self.speed_mps = self.speed_mps.max(0.0);
        if self.cadence_lag_rpm.abs() < FLUSH_BELOW {
            self.cadence_lag_rpm = 0.0;
        }
    }
}

/// The products of constants and held inputs that every RK4 stage of a
/// physics step shares, per lane, so a stage costs one cosine and
/// multiplications. Everything but the wind is fixed while the controls are
/// held, so a group of rides keeps one for a whole control period
/// ([`LaneRates::set_winds`] per step). The slope and rolling forces of a
/// lane are recomputed only when its distance leaves the span of road over
/// which its grade holds ([`GradeSpan`]); checking that is one vector
/// comparison for all lanes, and the forces are a pure function of the
/// grade, hence bit-exact to keep.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LaneRates<const L: usize> {
    /// `½ η (L_c/R_w) G F_pedal`: propulsion is this times `1 + cos 2θ`, N.
    half_propulsion_n: [f64; L],
    /// `G / R_w`: crank angular speed per unit speed, rad/m.
    crank_rate_per_speed: [f64; L],
    /// `60 G / (2π R_w)`: cadence per unit speed, rpm·s/m.
    cadence_per_speed: [f64; L],
    /// `K_A`, kg/m.
    drag_factor: [f64; L],
    /// Wind held over the step, m/s.
    wind_mps: [f64; L],
    /// `m g`, N.
    weight_n: [f64; L],
    /// `C_r`.
    rolling_coefficient: [f64; L],
    /// `1/m`, 1/kg.
    inv_mass: [f64; L],
    /// `1/τ` of the cadence filter, 1/s.
    inv_tau: [f64; L],
    /// Start of the span of road where the forces below hold, m.
    span_from_m: [f64; L],
    /// End (excluded) of that span, m; a fresh group's spans are empty.
    span_to_m: [f64; L],
    /// `m g sin(atan grade)`, N.
    slope_n: [f64; L],
    /// `C_r m g cos(atan grade)`: rolling resistance when moving, N.
    rolling_moving_n: [f64; L],
    /// The stage weights of [`Integrator::FittedRk4`], fitted at the crank
    /// rates of the first step taken with these rates (the start of the
    /// control period) and kept for its other steps: the crank rate changes
    /// by about a percent over a period, and the fit costs two cosines.
    fitted_weights: Option<StageWeights<L>>,
}

impl<const L: usize> LaneRates<L> {
    /// The rates of each lane's model with the controls of its inputs (their
    /// grade and wind are ignored: see [`LaneRates::set_winds`]).
    #[inline]
    pub(crate) fn new(models: [&Model; L], inputs: [Inputs; L]) -> Self {
        let mut r = LaneRates {
            half_propulsion_n: [0.0; L],
            crank_rate_per_speed: [0.0; L],
            cadence_per_speed: [0.0; L],
            drag_factor: [0.0; L],
            wind_mps: [0.0; L],
            weight_n: [0.0; L],
            rolling_coefficient: [0.0; L],
            inv_mass: [0.0; L],
            inv_tau: [0.0; L],
            span_from_m: [f64::INFINITY; L],
            span_to_m: [f64::NEG_INFINITY; L],
            slope_n: [0.0; L],
            rolling_moving_n: [0.0; L],
            fitted_weights: None,
        };
        for (l, (model, inputs)) in models.iter().zip(inputs).enumerate() {
            let crank_rate_per_speed = inputs.ratio / model.wheel_radius_m;
            let pedal_n = inputs.force_fraction * model.rider_weight_n;
            r.half_propulsion_n[l] = 0.5 * model.propulsion_gain * inputs.ratio * pedal_n;
            r.crank_rate_per_speed[l] = crank_rate_per_speed;
            r.cadence_per_speed[l] = 60.0 / std::f64::consts::TAU * crank_rate_per_speed;
            r.drag_factor[l] = model.drag_factor_kg_per_m;
            r.weight_n[l] = model.total_mass_kg * GRAVITY_MPS2;
            r.rolling_coefficient[l] = model.rolling_coefficient;
            r.inv_mass[l] = 1.0 / model.total_mass_kg;
            r.inv_tau[l] = 1.0 / model.cadence_filter_tau_s;
        }
        r
    }

    /// Sets each lane's wind held over the next step, m/s.
    #[inline(always)]
    pub(crate) fn set_winds(&mut self, wind_mps: &[f64; L]) {
        self.wind_mps = *wind_mps;
    }

    /// Makes the slope and rolling forces those of each lane's grade at
    /// `distance_m[l]`, looking up `span_at(l, distance_m[l])` for the lanes
    /// that left their span.
    #[inline(always)]
    fn update_grades(&mut self, distance_m: &[f64; L], mut span_at: impl FnMut(usize, f64) -> GradeSpan) {
        let mut all_hold = true;
        for l in 0..L {
            all_hold &= (self.span_from_m[l] <= distance_m[l]) & (distance_m[l] < self.span_to_m[l]);
        }
        if all_hold {
            return;
        }
        for l in 0..L {
            let d = distance_m[l];
            if (self.span_from_m[l] <= d) & (d < self.span_to_m[l]) {
                continue;
            }
            self.set_grade(l, span_at(l, d));
        }
    }

    /// Sets the slope and rolling forces of each lane to their grade at its
    /// distance, and for a lane that will cross into another span of road
    /// within the step (by the estimate `d + v dt`) to their mean over the
    /// road it will cover, each span's forces weighted by its length there:
    /// the step's integral of a force that jumps at a profile point is then
    /// exact to first order, where the grade taken at each stage errs by up
    /// to `dt` times the jump. Such a lane's span is made to hold everywhere
    /// for this step; [`LaneRates::forget_averaged`] then clears it. A lane
    /// whose grade holds at one point only (a grade changing with time) keeps
    /// the lookups at each stage. Returns which lanes were averaged.
    #[inline(always)]
    fn average_grades_over_step(
        &mut self,
        states: &LaneStates<L>,
        times: &[f64; L],
        dts: &[f64; L],
        span_at: &mut impl FnMut(usize, f64, f64) -> GradeSpan,
    ) -> [bool; L] {
        let mut averaged = [false; L];
        let mut all_hold = true;
        let mut ends = [0.0; L];
        for l in 0..L {
            let d = states.distance_m[l];
            ends[l] = d + states.speed_mps[l].max(0.0) * dts[l];
            all_hold &= (self.span_from_m[l] <= d) & (ends[l] < self.span_to_m[l]);
        }
        if all_hold {
            return averaged;
        }
        for l in 0..L {
            let (from, to) = (states.distance_m[l], ends[l]);
            if (self.span_from_m[l] <= from) & (to < self.span_to_m[l]) {
                continue;
            }
            let mut span = span_at(l, from, times[l]);
            if !span.holds_at(from) || to < span.to_m {
                self.set_grade(l, span);
                continue;
            }
            let (mut slope_m, mut rolling_m) = (0.0, 0.0);
            let mut at = from;
            loop {
                let upto = span.to_m.min(to);
                let (slope_n, rolling_n) = self.grade_forces(l, span.grade);
                slope_m += (upto - at) * slope_n;
                rolling_m += (upto - at) * rolling_n;
                at = upto;
                if at >= to {
                    break;
                }
                span = span_at(l, at, times[l]);
                if !span.holds_at(at) {
                    break;
                }
            }
            let covered_m = at - from;
            self.slope_n[l] = slope_m / covered_m;
            self.rolling_moving_n[l] = rolling_m / covered_m;
            self.span_from_m[l] = f64::NEG_INFINITY;
            self.span_to_m[l] = f64::INFINITY;
            averaged[l] = true;
        }
        averaged
    }

    /// Makes the spans of the `averaged` lanes empty, so that their forces
    /// are looked up afresh at the next step.
    #[inline(always)]
    fn forget_averaged(&mut self, averaged: &[bool; L]) {
        for l in 0..L {
            if averaged[l] {
                self.span_from_m[l] = f64::INFINITY;
                self.span_to_m[l] = f64::NEG_INFINITY;
            }
        }
    }

    /// `(m g sin(atan grade), C_r m g cos(atan grade))` of lane `l`, N (eqs
    /// 2-13, 2-14), without trigonometry.
    #[inline(always)]
    fn grade_forces(&self, l: usize, grade: f64) -> (f64, f64) {
        let cos_angle = 1.0 / (1.0 + grade * grade).sqrt();
        (
            self.weight_n[l] * grade * cos_angle,
            self.rolling_coefficient[l] * self.weight_n[l] * cos_angle,
        )
    }

    /// Makes lane `l`'s slope and rolling forces those of `span`'s grade, held over it.
    #[inline(always)]
    fn set_grade(&mut self, l: usize, span: GradeSpan) {
        (self.slope_n[l], self.rolling_moving_n[l]) = self.grade_forces(l, span.grade);
        self.span_from_m[l] = span.from_m;
        self.span_to_m[l] = span.to_m;
    }

    /// Time derivative of lane `l` at `state` (eqs 2-7..2-15, 2-20, 2-26,
    /// 3-1), at the grade last set and with `cos_two_theta = cos 2θ`. At rest
    /// the rolling resistance is 0 (eq 2-14), or with `static_friction` the
    /// force that holds the bicycle up to its moving value, `clamp(F_p − F_a −
    /// F_s, 0, F_r)`: a start from rest then has no jump in its acceleration
    /// for RK4's stages to straddle.
    #[inline(always)]
    fn derivative(&self, l: usize, state: &State, cos_two_theta: f64, static_friction: bool) -> State {
        let v = state.speed_mps.max(0.0);
        let propulsion_n = self.half_propulsion_n[l] * (1.0 + cos_two_theta);
        let air_mps = v + self.wind_mps[l];
        let aero_n = self.drag_factor[l] * air_mps * air_mps.abs();
        let slope_n = self.slope_n[l];
        let rolling_n = if v > 0.0 {
            self.rolling_moving_n[l]
        } else if static_friction {
            // `max` then `min`, not `clamp`, whose check of its bounds is a
            // branch that keeps the loop from vectorizing.
            (propulsion_n - aero_n - slope_n)
                .max(0.0)
                .min(self.rolling_moving_n[l])
        } else {
            0.0
        };
        let net_n = propulsion_n - aero_n - slope_n - rolling_n;
        State {
            distance_m: v,
            speed_mps: net_n * self.inv_mass[l],
            crank_angle_rad: v * self.crank_rate_per_speed[l],
            cadence_lag_rpm: (v * self.cadence_per_speed[l] - state.cadence_lag_rpm) * self.inv_tau[l],
            work: Work {
                propulsion_j: propulsion_n * v,
                aero_j: aero_n * v,
                slope_j: slope_n * v,
                rolling_j: rolling_n * v,
            },
        }
    }
}

/// One Runge–Kutta step of every lane by `integrator` ([`Integrator`]):
/// lane `l` advances by `dts[l]` from time `times[l]`, its controls and
/// wind held (`rates`), its grade taken from `span_at(l, distance_m,
/// time_s)` (asked only when the lane leaves the span of the last one);
/// `scratch` holds the stages and the step's result before it is copied
/// into `states` (any content: a caller keeps one across steps). The speed is clamped at zero after the step and a cadence-filter
/// state below [`FLUSH_BELOW`] set to 0.
#[inline(always)]
pub(crate) fn rk4<const L: usize>(
    integrator: Integrator,
    rates: &mut LaneRates<L>,
    states: &mut LaneStates<L>,
    scratch: &mut [LaneStates<L>; 2],
    times: &[f64; L],
    dts: &[f64; L],
    mut span_at: impl FnMut(usize, f64, f64) -> GradeSpan,
) {
    match integrator {
        Integrator::Rk4 => weighted_rk4(
            rates,
            states,
            scratch,
            times,
            dts,
            &mut span_at,
            false,
            &StageWeights::classical(dts),
        ),
        Integrator::FittedRk4 => {
            let averaged = rates.average_grades_over_step(states, times, dts, &mut span_at);
            let weights = match rates.fitted_weights {
                Some(weights) => weights,
                None => {
                    let weights = StageWeights::ripple_fitted(rates, states, dts);
                    rates.fitted_weights = Some(weights);
                    weights
                }
            };
            weighted_rk4(rates, states, scratch, times, dts, &mut span_at, true, &weights);
            rates.forget_averaged(&averaged);
        }
    }
}

/// Largest half phase advance `x` of the ripple over a step for which
/// [`ripple_fitted_weights`] fits the weights, rad: at `x = π` the ripple
/// turns a whole period per step and the weights are `¼, ¼, ¼, ¼`, all
/// still positive; faster lanes keep those weights.
const FITTED_PHASE_LIMIT: f64 = std::f64::consts::PI;

/// Below this half phase advance `x`, rad, the fitted end weight is taken
/// from its series `(1 + x²/30) / 6` (relative truncation error below
/// 10⁻⁹), which avoids the cancellation in `x − sin x` and is `1/6` at rest.
const FITTED_SERIES_BELOW: f64 = 1e-2;

/// The step-length weights `(end, mid)` of the RK4 stages, s (`end` for `k1`
/// and `k4`, `mid` for each of `k2` and `k3`), with which the nodes `0, dt/2,
/// dt` integrate `1`, `cos 2θ(t)` and `sin 2θ(t)` exactly over the step when
/// `2θ` advances by `2x` at a steady rate (an exponentially fitted Simpson
/// rule): `end = dt (x − sin x) / (2x (1 − cos x))`, which tends to the
/// classical `dt/6` as `x → 0`, and `2 end + 2 mid = dt`. `x` is capped at
/// [`FITTED_PHASE_LIMIT`].
#[inline(always)]
fn ripple_fitted_weights(half_phase_advance: f64, dt: f64) -> (f64, f64) {
    let x = half_phase_advance.min(FITTED_PHASE_LIMIT);
    let (sin_x, cos_x) = trig::sin_cos_in_range(x);
    let exact = (x - sin_x) / (2.0 * x * (1.0 - cos_x));
    let series = (1.0 + x * x / 30.0) / 6.0;
    let end = dt * if x < FITTED_SERIES_BELOW { series } else { exact };
    (end, 0.5 * (dt - 2.0 * end))
}

/// Each lane's step-length weights of the RK4 stages, s: `end` for `k1` and
/// `k4`, `mid` for each of `k2` and `k3` (`2 end + 2 mid = dt`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct StageWeights<const L: usize> {
    end: [f64; L],
    mid: [f64; L],
}

impl<const L: usize> StageWeights<L> {
    /// Classical RK4: `dt/6` and `dt/3`.
    #[inline(always)]
    fn classical(dts: &[f64; L]) -> Self {
        let mut w = StageWeights {
            end: [0.0; L],
            mid: [0.0; L],
        };
        for l in 0..L {
            w.end[l] = dts[l] / 6.0;
            w.mid[l] = dts[l] / 3.0;
        }
        w
    }

    /// [`ripple_fitted_weights`] at each lane's crank rate at `states`.
    #[inline(always)]
    fn ripple_fitted(rates: &LaneRates<L>, states: &LaneStates<L>, dts: &[f64; L]) -> Self {
        let mut w = StageWeights {
            end: [0.0; L],
            mid: [0.0; L],
        };
        for l in 0..L {
            let x = rates.crank_rate_per_speed[l] * states.speed_mps[l].max(0.0) * dts[l];
            (w.end[l], w.mid[l]) = ripple_fitted_weights(x, dts[l]);
        }
        w
    }
}

/// [`weighted_rk4_with`] with the branch-free cosine; if any lane's `2θ`
/// turns out beyond its range (a crank turned for many hours, or NaN), the
/// step is redone with [`trig::cos`] itself, which gives the same bits for
/// the other lanes and libm's for that one. The step is written into
/// `scratch[1]` and copied into `states` once (a state of 8 lanes is 512
/// bytes: returning it by value cost four copies a step).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn weighted_rk4<const L: usize>(
    rates: &mut LaneRates<L>,
    states: &mut LaneStates<L>,
    scratch: &mut [LaneStates<L>; 2],
    times: &[f64; L],
    dts: &[f64; L],
    span_at: &mut impl FnMut(usize, f64, f64) -> GradeSpan,
    static_friction: bool,
    weights: &StageWeights<L>,
) {
    let [stage, next] = scratch;
    let in_range = weighted_rk4_with(
        rates,
        states,
        next,
        stage,
        times,
        dts,
        span_at,
        static_friction,
        weights,
        trig::cos_in_range,
    );
    if !in_range {
        weighted_rk4_with(
            rates,
            states,
            next,
            stage,
            times,
            dts,
            span_at,
            static_friction,
            weights,
            trig::cos,
        );
    }
    *states = *next;
}

/// One step of the four classical RK4 stages combined with `weights`, the
/// rolling resistance at rest by `static_friction` ([`LaneRates::derivative`])
/// and the cosine `cos`, from `states` into `next`; tells whether every
/// cosine argument was [`trig::in_range`].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn weighted_rk4_with<const L: usize>(
    rates: &mut LaneRates<L>,
    states: &LaneStates<L>,
    next: &mut LaneStates<L>,
    stage: &mut LaneStates<L>,
    times: &[f64; L],
    dts: &[f64; L],
    span_at: &mut impl FnMut(usize, f64, f64) -> GradeSpan,
    static_friction: bool,
    weights: &StageWeights<L>,
    cos: impl Fn(f64) -> f64,
) -> bool {
    // Lanes with an argument out of range (an integer, so the loops vectorize).
    let mut out_of_range = 0u64;
    let mut stage_derivative = |rates: &LaneRates<L>, l: usize, s: &State| {
        let two_theta = 2.0 * s.crank_angle_rad;
        out_of_range |= u64::from(!trig::in_range(two_theta));
        rates.derivative(l, s, cos(two_theta), static_friction)
    };
    // k1 at the start; stage 2 at start + dt/2 k1; the step's sum starts
    // at start + end k1.
    rates.update_grades(&states.distance_m, |l, d| span_at(l, d, times[l]));
    for l in 0..L {
        let s = states.lane(l);
        let k = stage_derivative(rates, l, &s);
        let dt = dts[l];
        stage.set_lane(l, &s.add_scaled(&k, 0.5 * dt));
        next.set_lane(l, &s.add_scaled(&k, weights.end[l]));
    }
    // k2 at stage 2, then stage 3 at start + dt/2 k2; k3 at stage 3, then
    // stage 4 at start + dt k3 (`1.0 * dt` is exactly `dt`).
    for to_next_stage in [0.5, 1.0] {
        rates.update_grades(&stage.distance_m, |l, d| span_at(l, d, times[l] + 0.5 * dts[l]));
        for l in 0..L {
            let k = stage_derivative(rates, l, &stage.lane(l));
            let dt = dts[l];
            stage.set_lane(l, &states.lane(l).add_scaled(&k, to_next_stage * dt));
            let mut n = next.lane(l);
            n.accumulate(&k, weights.mid[l]);
            next.set_lane(l, &n);
        }
    }
    // k4 at stage 4, and the end of the step.
    rates.update_grades(&stage.distance_m, |l, d| span_at(l, d, times[l] + dts[l]));
    for l in 0..L {
        let k = stage_derivative(rates, l, &stage.lane(l));
        let mut n = next.lane(l);
        n.accumulate(&k, weights.end[l]);
        n.finish_step();
        next.set_lane(l, &n);
    }
    out_of_range == 0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bike::{BikeSpec, Preset};
    use crate::drivetrain::DrivetrainSpec;
    use crate::rider::Rider;

    #[test]
    fn fitted_weights_integrate_the_ripple_exactly_and_are_classical_at_rest() {
        let dt = 0.02;
        let (end, mid) = ripple_fitted_weights(0.0, dt);
        assert!((end - dt / 6.0).abs() < 1e-18 && (mid - dt / 3.0).abs() < 1e-18);
        for x in [1e-3, 0.009, 0.011, 0.1, 0.5, 1.0, 2.0, 3.0, std::f64::consts::PI] {
            let (end, mid) = ripple_fitted_weights(x, dt);
            assert!((2.0 * end + 2.0 * mid - dt).abs() < 1e-17);
            for phase in [0.0, 0.4, 1.3, 2.9, 5.0] {
                // ∫ cos(phase + 2x t/dt) dt over the step, and the rule.
                let exact = dt / (2.0 * x) * ((phase + 2.0 * x).sin() - phase.sin());
                let rule = end * (phase.cos() + (phase + 2.0 * x).cos()) + 2.0 * mid * (phase + x).cos();
                assert!(
                    (rule - exact).abs() < 1e-9 * dt,
                    "x {x}, phase {phase}: {rule} vs {exact}"
                );
            }
        }
        // Capped beyond half a turn of 2θ per half step.
        assert_eq!(
            ripple_fitted_weights(10.0, dt),
            ripple_fitted_weights(std::f64::consts::PI, dt)
        );
        let (end, mid) = ripple_fitted_weights(std::f64::consts::PI, dt);
        assert!((end - dt / 4.0).abs() < 1e-15 && (mid - dt / 4.0).abs() < 1e-15);
    }

    #[test]
    fn static_friction_holds_a_bicycle_at_rest_until_the_push_exceeds_it() {
        let bike = BikeSpec::preset(Preset::Sports).build().unwrap();
        let rider = Rider::new(75.0).unwrap();
        let (drivetrain, _) = DrivetrainSpec::default().build().unwrap();
        let model = Model::new(&bike, &rider, &drivetrain, 1.0);
        let at_rest = State::default();
        for (force_fraction, moves) in [(0.001, false), (0.5, true)] {
            let inputs = Inputs {
                force_fraction,
                ratio: drivetrain.ratio(3),
                ..Inputs::default()
            };
            let mut rates = LaneRates::new([&model], [inputs]);
            rates.set_grade(0, GradeSpan::at_one_point(0.0));
            let held = rates.derivative(0, &at_rest, 1.0, true).speed_mps;
            let classical = rates.derivative(0, &at_rest, 1.0, false).speed_mps;
            let rolling = rates.rolling_moving_n[0] * rates.inv_mass[0];
            assert!(classical > 0.0);
            if moves {
                assert!((held - (classical - rolling)).abs() < 1e-12 && held > 0.0);
            } else {
                assert_eq!(held, 0.0);
            }
        }
    }
}

//! Forces on the bicycle and the fixed-step integrator (thesis chapter 2).
//!
//! State: distance `d` (m), speed `v` (m/s, never below 0), crank angle `θ`
//! (rad, accumulated so a shift never makes it jump), the cadence-rate filter
//! state, and the work done by each force (for energy bookkeeping). Controls
//! (force fraction and gear ratio) and the wind are held constant over a
//! physics step; the grade is evaluated at each RK4 stage's distance and time.

use serde::{Deserialize, Serialize};

use crate::bike::Bike;
use crate::course::GradeSpan;
use crate::drivetrain::Drivetrain;
use crate::rider::Rider;
use crate::trig;
use crate::GRAVITY_MPS2;

pub(crate) mod lanes;
pub(crate) use lanes::{LaneRates, LaneStates};

/// The constants of the force equations, resolved once per ride.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Model {
    /// Rider plus bike, `m`, kg.
    pub total_mass_kg: f64,
    /// Rider weight `m_rider g`, N: pedal force at force fraction 1 (3.1.3).
    pub rider_weight_n: f64,
    /// Drag factor `K_A`, kg/m (eq 2-11).
    pub drag_factor_kg_per_m: f64,
    /// Rolling coefficient `C_r` (eq 2-14).
    pub rolling_coefficient: f64,
    /// `η L_c / R_w`, the propulsion per unit crank force at ratio 1 (eq 2-7).
    pub propulsion_gain: f64,
    /// Crank length `L_c`, m.
    pub crank_length_m: f64,
    /// Rear-wheel radius `R_w`, m.
    pub wheel_radius_m: f64,
    /// Time constant `τ` of the cadence-rate filter `s/(τ s + 1)`, s (eq 3-1).
    pub cadence_filter_tau_s: f64,
}

impl Model {
    /// The model of a rider on a bike with a drivetrain.
    pub fn new(bike: &Bike, rider: &Rider, drivetrain: &Drivetrain, cadence_filter_tau_s: f64) -> Self {
        Model {
            total_mass_kg: bike.mass_kg + rider.mass_kg,
            rider_weight_n: rider.weight_n(),
            drag_factor_kg_per_m: bike.drag_factor_kg_per_m,
            rolling_coefficient: bike.rolling_coefficient,
            propulsion_gain: drivetrain.propulsion_gain(),
            crank_length_m: drivetrain.crank_length_m,
            wheel_radius_m: drivetrain.wheel_radius_m,
            cadence_filter_tau_s,
        }
    }

    /// Cadence, rpm: `60 v G / (2π R_w)` (eq 2-26).
    #[inline]
    pub fn cadence_rpm(&self, speed_mps: f64, ratio: f64) -> f64 {
        crate::drivetrain::cadence_rpm(speed_mps, ratio, self.wheel_radius_m)
    }

    /// Crank speed `ω_c = v G / R_w`, rad/s (eq 2-20).
    #[inline]
    pub fn crank_rad_s(&self, speed_mps: f64, ratio: f64) -> f64 {
        crate::drivetrain::crank_rad_s(speed_mps, ratio, self.wheel_radius_m)
    }

    /// Every force at one instant.
    #[inline]
    pub fn forces(&self, speed_mps: f64, crank_angle_rad: f64, inputs: &Inputs) -> Forces {
        let pedal_n = inputs.force_fraction * self.rider_weight_n;
        let crank_n = 0.5 * (1.0 + trig::cos(2.0 * crank_angle_rad)) * pedal_n;
        let propulsion_n = self.propulsion_gain * inputs.ratio * crank_n;
        let air_mps = speed_mps + inputs.wind_mps;
        let aero_n = self.drag_factor_kg_per_m * air_mps * air_mps.abs();
        // sin(atan g) and cos(atan g) without trigonometry.
        let secant = (1.0 + inputs.grade * inputs.grade).sqrt();
        let weight_n = self.total_mass_kg * GRAVITY_MPS2;
        let slope_n = weight_n * inputs.grade / secant;
        let rolling_n = if speed_mps > 0.0 {
            self.rolling_coefficient * weight_n / secant
        } else {
            0.0
        };
        Forces {
            pedal_n,
            crank_n,
            propulsion_n,
            aero_n,
            slope_n,
            rolling_n,
        }
    }

    /// One classical Runge–Kutta step of `dt_s` from time `time_s`, with the
    /// controls and wind of `inputs` held and the grade taken from
    /// `grade_at(distance_m, time_s)` at each stage. The speed is clamped at
    /// zero after the step (the bicycle does not roll backwards), and a
    /// cadence-filter state below [`FLUSH_BELOW`] in magnitude is set to
    /// exactly 0 (see there).
    #[inline]
    pub fn rk4_step(
        &self,
        state: &State,
        inputs: &Inputs,
        time_s: f64,
        dt_s: f64,
        grade_at: impl Fn(f64, f64) -> f64,
    ) -> State {
        let mut rates = LaneRates::new([self], [*inputs]);
        rates.set_winds(&[inputs.wind_mps]);
        let mut lanes = LaneStates::gather([*state]);
        lanes::rk4(
            Integrator::Rk4,
            &mut rates,
            &mut lanes,
            &mut [LaneStates::default(); 2],
            &[time_s],
            &[dt_s],
            |_, d, t| GradeSpan::at_one_point(grade_at(d, t)),
        );
        lanes.lane(0)
    }
}

/// How a physics step integrates the equations of motion (see
/// `docs/integration.md` for the error analysis behind the choice).
///
/// Both take the four stages of classical RK4 (`k1` at the start, `k2`
/// and `k3` at the middle, `k4` at the end of the step).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Classical Runge–Kutta, weights `1/6, 1/3, 1/3, 1/6`, the grade looked
    /// up at each stage: the thesis reproduction and the v1 tasks, bit for bit.
    #[default]
    Rk4,
    /// RK4 fitted to what limits its step on a ride. The weights integrate
    /// the crank ripple `½ (1 + cos 2θ)` (eq 2-8) exactly while `2θ` turns at
    /// the control period's starting rate (classical RK4's error there grows like
    /// `(2 ω_c dt)⁴`), and a step that crosses a profile point takes the slope
    /// and rolling forces (eqs 2-13, 2-14) averaged over the road it covers
    /// (a stage lookup errs by up to `dt` times the jump). At rest, and away
    /// from profile points, it is classical RK4 up to rounding.
    FittedRk4,
}

/// Magnitude below which the cadence-filter state is flushed to exactly 0
/// after each RK4 step, rpm.
///
/// At rest the cadence is 0 and the filter state `cadence_lag_rpm` decays
/// geometrically toward 0 (by `e^{-dt/τ}` per step); after about 700 s it
/// becomes subnormal, and every floating-point operation on a subnormal costs
/// a microcode assist (~100 cycles), which made a stopped ride several times
/// slower to simulate than a moving one. 1e-200 rpm is zero for any purpose
/// and still 10^108 above the subnormal range, so no operation of a step ever
/// meets a subnormal. It is the only exponentially decaying state of a ride:
/// the speed is clamped at 0 (it reaches 0 in finite time under rolling
/// resistance), and the wind's OU processes are driven by noise.
pub const FLUSH_BELOW: f64 = 1e-200;

/// Inputs held over a physics step (the grade is refreshed at each stage).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Inputs {
    /// Pedal force as a fraction `f ∈ [0, 1]` of the rider's weight.
    pub force_fraction: f64,
    /// Gear ratio `G = N_rear / N_front`.
    pub ratio: f64,
    /// Road grade, rise over run.
    pub grade: f64,
    /// Wind along the road, m/s, positive = headwind.
    pub wind_mps: f64,
}

/// The forces at one instant, N.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Forces {
    /// Pedal force `F_pedal = f m_rider g` (3.1.3).
    pub pedal_n: f64,
    /// Crank force `F_c = ½ (1 + cos 2θ) F_pedal` (eq 2-8).
    pub crank_n: f64,
    /// Propulsion at the wheel `F_p = η (L_c/R_w) G F_c` (eq 2-7).
    pub propulsion_n: f64,
    /// Aerodynamic drag `F_a = K_A (v + v_w)|v + v_w|` (eq 2-10).
    pub aero_n: f64,
    /// Slope force `F_s = m g sin(atan grade)` (eq 2-13).
    pub slope_n: f64,
    /// Rolling resistance `F_r = C_r m g cos(atan grade)`, zero at rest (eq 2-14).
    pub rolling_n: f64,
}

impl Forces {
    /// Resistive power `(F_a + F_s + F_r) v`, W (eq 2-22).
    pub fn resistive_power_w(&self, speed_mps: f64) -> f64 {
        (self.aero_n + self.slope_n + self.rolling_n) * speed_mps
    }
}

/// Work done by each force since the start of the ride, J.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Work {
    /// `∫ F_p v dt`: work at the wheel.
    pub propulsion_j: f64,
    /// `∫ F_a v dt`: work against drag.
    pub aero_j: f64,
    /// `∫ F_s v dt`: work against the slope (the potential-energy change).
    pub slope_j: f64,
    /// `∫ F_r v dt`: work against rolling resistance.
    pub rolling_j: f64,
}

/// The integrated state of a ride.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Distance along the road `d`, m.
    pub distance_m: f64,
    /// Speed `v`, m/s, never below 0.
    pub speed_mps: f64,
    /// Accumulated crank angle `θ`, rad (eq 2-20).
    pub crank_angle_rad: f64,
    /// State of the cadence-rate filter: cadence through `1/(τ s + 1)`, rpm.
    pub cadence_lag_rpm: f64,
    /// Work done by each force, J.
    pub work: Work,
}

impl State {
    /// A ride at rest at `distance_m` moving at `speed_mps`, filter settled at
    /// the cadence of `ratio` (so the cadence rate starts at 0).
    pub fn start(model: &Model, speed_mps: f64, ratio: f64) -> Self {
        State {
            speed_mps,
            cadence_lag_rpm: model.cadence_rpm(speed_mps, ratio),
            ..State::default()
        }
    }

    /// Filtered cadence rate `s/(τ s + 1)` of the cadence, rpm/s (eq 3-1).
    pub fn cadence_rate_rpm_s(&self, model: &Model, ratio: f64) -> f64 {
        (model.cadence_rpm(self.speed_mps, ratio) - self.cadence_lag_rpm) / model.cadence_filter_tau_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bike::{BikeSpec, Preset};
    use crate::drivetrain::DrivetrainSpec;

    fn sports() -> (Model, Drivetrain) {
        let bike = BikeSpec::preset(Preset::Sports).build().unwrap();
        let rider = Rider::new(75.0).unwrap();
        let (dt, _) = DrivetrainSpec::default().build().unwrap();
        (Model::new(&bike, &rider, &dt, 1.0), dt)
    }

    #[test]
    fn each_force_matches_a_hand_computation() {
        let (model, _) = sports();
        let inputs = Inputs {
            force_fraction: 0.5,
            ratio: 0.5,
            grade: 0.05,
            wind_mps: 2.0,
        };
        let f = model.forces(8.0, 0.3, &inputs);
        let g = 9.80665;
        let pedal = 0.5 * 75.0 * g;
        assert!((f.pedal_n - pedal).abs() < 1e-12);
        let crank = 0.5 * (1.0 + trig::cos(0.6)) * pedal;
        assert!((f.crank_n - crank).abs() < 1e-12);
        assert!((f.propulsion_n - 0.95 * 0.175 / 0.325 * 0.5 * crank).abs() < 1e-12);
        assert!((f.aero_n - 0.2451 * 100.0).abs() < 1e-12);
        let angle = (0.05f64).atan();
        assert!((f.slope_n - 86.0 * g * angle.sin()).abs() < 1e-9);
        assert!((f.rolling_n - 0.0045 * 86.0 * g * angle.cos()).abs() < 1e-9);
        // Tailwind faster than the bike pushes it forward.
        let tail = Inputs {
            wind_mps: -10.0,
            ..inputs
        };
        assert!((model.forces(8.0, 0.3, &tail).aero_n + 0.2451 * 4.0).abs() < 1e-12);
        // No rolling resistance at rest.
        assert_eq!(model.forces(0.0, 0.3, &inputs).rolling_n, 0.0);
    }

    #[test]
    fn crank_force_peaks_at_zero_and_vanishes_at_right_angles() {
        let (model, _) = sports();
        let inputs = Inputs {
            force_fraction: 1.0,
            ratio: 1.0,
            ..Inputs::default()
        };
        let top = model.forces(1.0, 0.0, &inputs).crank_n;
        let side = model.forces(1.0, std::f64::consts::FRAC_PI_2, &inputs).crank_n;
        assert!((top - model.rider_weight_n).abs() < 1e-12);
        assert!(side.abs() < 1e-9);
    }

    #[test]
    fn speed_never_goes_negative_on_a_steep_climb() {
        let (model, dt) = sports();
        let inputs = Inputs {
            force_fraction: 0.0,
            ratio: dt.ratio(1),
            grade: 0.3,
            wind_mps: 5.0,
        };
        let mut s = State::start(&model, 1.0, inputs.ratio);
        for k in 0..1000 {
            s = model.rk4_step(&s, &inputs, k as f64 * 0.01, 0.01, |_, _| 0.3);
            assert!(s.speed_mps >= 0.0);
        }
        assert_eq!(s.speed_mps, 0.0);
    }

    #[test]
    fn cadence_filter_state_at_rest_flushes_to_exactly_zero() {
        let (model, dt) = sports();
        let inputs = Inputs {
            force_fraction: 0.0,
            ratio: dt.ratio(4),
            grade: 0.0,
            wind_mps: 0.0,
        };
        // At rest with the filter still holding 80 rpm: it decays by e^{-0.01}
        // per step and would pass 1e-200 after about 460 s, subnormals after 708 s.
        let mut s = State {
            speed_mps: 0.0,
            cadence_lag_rpm: 80.0,
            ..State::default()
        };
        let mut flushed_at = None;
        for k in 0..80_000 {
            s = model.rk4_step(&s, &inputs, k as f64 * 0.01, 0.01, |_, _| 0.0);
            assert_eq!(s.speed_mps, 0.0);
            let lag = s.cadence_lag_rpm;
            assert!(lag == 0.0 || lag >= FLUSH_BELOW, "step {k}: {lag:e}");
            if lag == 0.0 && flushed_at.is_none() {
                flushed_at = Some(k);
            }
        }
        let k = flushed_at.expect("flushed");
        assert!((45_000..48_000).contains(&k), "flushed at step {k}");
        assert_eq!(s.cadence_lag_rpm.to_bits(), 0, "exactly +0");
        assert_eq!(s.cadence_rate_rpm_s(&model, inputs.ratio), 0.0);
        // A moving ride's filter state is untouched by the flush.
        let moving = State::start(&model, 5.0, inputs.ratio);
        let next = model.rk4_step(&moving, &inputs, 0.0, 0.01, |_, _| 0.0);
        assert!(next.cadence_lag_rpm > 1.0);
    }

    #[test]
    fn cadence_rate_starts_at_zero() {
        let (model, dt) = sports();
        let s = State::start(&model, 5.0, dt.ratio(3));
        assert_eq!(s.cadence_rate_rpm_s(&model, dt.ratio(3)), 0.0);
    }
}

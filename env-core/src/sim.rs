//! The simulation loop: a ride advanced one control period at a time.
//!
//! Controls (force fraction and gear) change only between control periods;
//! within one, the RK4 integrator of [`crate::dynamics`] takes fixed physics
//! steps, with the wind held for [`SimConfig::wind_step_s`] (see
//! [`crate::wind`]). This is why shifting works here
//! and failed in Simulink (thesis 4.3.1): a shift changes `G` between steps,
//! the crank angle is accumulated (never recomputed from distance), and the
//! cadence jumps by exactly the ratio change.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::check::RangeError;
use crate::course::Course;
use crate::drivetrain::{Drivetrain, DrivetrainError};
use multiversion::multiversion;
use std::borrow::BorrowMut;

use crate::dynamics::{lanes, Forces, Inputs, Integrator, LaneRates, LaneStates, Model, State};
use crate::wind::{Wind, WindStep};

/// Step sizes of the simulation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Time between control decisions, s, in [physics_step_s, 60].
    pub control_period_s: f64,
    /// Fixed RK4 step, s, in [1e-5, 0.1]; the control period must be a whole
    /// number of physics steps.
    pub physics_step_s: f64,
    /// Time constant of the cadence-rate filter `s/(τ s + 1)`, s (eq 3-1), in (0, 100].
    pub cadence_filter_tau_s: f64,
    /// Time the wind is held between updates of its gusts and drift, s, in
    /// [physics_step_s, 60]; a whole number of physics steps (see
    /// [`crate::wind`]).
    pub wind_step_s: f64,
    /// How each physics step integrates ([`Integrator`]). Default `rk4`,
    /// the thesis's and the v1 tasks'; `fitted_rk4` meets v1's
    /// accuracy at twice the step (`docs/integration.md`).
    pub integrator: Integrator,
}

impl Default for SimConfig {
    /// 0.1 s control period, 0.01 s RK4 step (meets the README's accuracy
    /// bar: 1e-4 relative speed error after 60 s), τ = 1 s, wind held 0.1 s.
    fn default() -> Self {
        SimConfig {
            control_period_s: 0.1,
            physics_step_s: 0.01,
            cadence_filter_tau_s: 1.0,
            wind_step_s: 0.1,
            integrator: Integrator::Rk4,
        }
    }
}

/// An invalid simulation setting or command.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SimError {
    /// A setting or command outside its range.
    #[error(transparent)]
    OutOfRange(#[from] RangeError),
    /// The control period or the wind step is not a whole number of physics steps.
    #[error("{field} = {value} is not a whole multiple of physics_step_s = {physics_step_s}")]
    StepMismatch {
        /// `control_period_s` or `wind_step_s`.
        field: &'static str,
        /// The value given.
        value: f64,
        /// The physics step given.
        physics_step_s: f64,
    },
    /// An invalid gear.
    #[error(transparent)]
    Gear(#[from] DrivetrainError),
}

fn in_range(
    field: &'static str,
    value: f64,
    lo: f64,
    hi: f64,
    allowed: &'static str,
) -> Result<f64, SimError> {
    Ok(crate::check::in_range(field, value, lo, hi, allowed)?)
}

impl SimConfig {
    /// Validates the config and returns the physics steps per control period.
    pub fn substeps(&self) -> Result<usize, SimError> {
        Ok(self.steps()?.0)
    }

    /// Validates the config and returns the physics steps per control period
    /// and per wind step.
    pub fn steps(&self) -> Result<(usize, usize), SimError> {
        let dt = in_range("physics_step_s", self.physics_step_s, 1e-5, 0.1, "[1e-5, 0.1] s")?;
        in_range(
            "cadence_filter_tau_s",
            self.cadence_filter_tau_s,
            1e-9,
            100.0,
            "(0, 100] s",
        )?;
        let whole_steps = |field, value| -> Result<usize, SimError> {
            let value = in_range(field, value, dt, 60.0, "[physics_step_s, 60] s")?;
            let n = (value / dt).round();
            if (n * dt - value).abs() > 1e-9 * value {
                return Err(SimError::StepMismatch {
                    field,
                    value,
                    physics_step_s: dt,
                });
            }
            Ok(n as usize)
        };
        Ok((
            whole_steps("control_period_s", self.control_period_s)?,
            whole_steps("wind_step_s", self.wind_step_s)?,
        ))
    }
}

/// Names of the trace columns, in order (one row per control step).
pub const TRACE_COLUMNS: [&str; 19] = [
    "t_s",
    "distance_m",
    "speed_mps",
    "cadence_rpm",
    "cadence_rate_rpm_s",
    "grade",
    "wind_mps",
    "gear",
    "front_teeth",
    "rear_teeth",
    "force_fraction",
    "pedal_force_n",
    "crank_force_n",
    "propulsion_n",
    "aero_n",
    "rolling_n",
    "slope_n",
    "resistive_power_w",
    "rider_power_w",
];

/// Everything observable about a ride at one instant, with the controls in force.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Time, s.
    pub t_s: f64,
    /// Distance along the road, m.
    pub distance_m: f64,
    /// Speed, m/s.
    pub speed_mps: f64,
    /// Cadence, rpm (eq 2-26).
    pub cadence_rpm: f64,
    /// Filtered cadence rate, rpm/s (eq 3-1).
    pub cadence_rate_rpm_s: f64,
    /// Road grade, rise over run.
    pub grade: f64,
    /// Wind along the road, m/s, positive = headwind.
    pub wind_mps: f64,
    /// Gear, 1 = largest cog.
    pub gear: usize,
    /// Chainring teeth.
    pub front_teeth: u32,
    /// Cog teeth.
    pub rear_teeth: u32,
    /// Pedal force as a fraction of the rider's weight.
    pub force_fraction: f64,
    /// The forces, N.
    pub forces: Forces,
    /// Resistive power `(F_a + F_s + F_r) v`, W (eq 2-22).
    pub resistive_power_w: f64,
    /// Crank power `F_c L_c ω_c`, W.
    pub rider_power_w: f64,
}

impl Sample {
    /// The values in the order of [`TRACE_COLUMNS`].
    pub fn values(&self) -> [f64; 19] {
        let f = &self.forces;
        [
            self.t_s,
            self.distance_m,
            self.speed_mps,
            self.cadence_rpm,
            self.cadence_rate_rpm_s,
            self.grade,
            self.wind_mps,
            self.gear as f64,
            f64::from(self.front_teeth),
            f64::from(self.rear_teeth),
            self.force_fraction,
            f.pedal_n,
            f.crank_n,
            f.propulsion_n,
            f.aero_n,
            f.rolling_n,
            f.slope_n,
            self.resistive_power_w,
            self.rider_power_w,
        ]
    }
}

/// One ride: model, drivetrain, course, wind and the integrated state.
/// Deserializing validates every field like any other input
/// ([`Ride::validate`]): a tampered saved ride is an error, never a hang or
/// a NaN.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(try_from = "RideState")]
pub struct Ride {
    model: Model,
    drivetrain: Drivetrain,
    course: Course,
    wind: Wind,
    physics_step_s: f64,
    /// How each physics step integrates ([`SimConfig::integrator`]).
    #[serde(default)]
    integrator: Integrator,
    substeps: usize,
    /// Physics steps the wind is held ([`SimConfig::wind_step_s`]).
    wind_substeps: usize,
    /// Physics steps until the wind's next update (at most `wind_substeps`).
    steps_to_wind: usize,
    state: State,
    time_s: f64,
    steps_done: u64,
    gear: usize,
    force_fraction: f64,
    /// Profile segment of the last grade lookup (a pure speed-up: any value
    /// gives the same grades), not serialized.
    #[serde(skip)]
    segment_hint: usize,
    /// The wind's coefficients for one wind step, computed on first use
    /// (bit-identical to computing them at every update), not serialized.
    #[serde(skip)]
    wind_step: Option<Option<WindStep>>,
}

/// The unvalidated serialized form of [`Ride`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RideState {
    model: Model,
    drivetrain: Drivetrain,
    course: Course,
    wind: Wind,
    physics_step_s: f64,
    #[serde(default)]
    integrator: Integrator,
    substeps: usize,
    wind_substeps: usize,
    steps_to_wind: usize,
    state: State,
    time_s: f64,
    steps_done: u64,
    gear: usize,
    force_fraction: f64,
}

impl TryFrom<RideState> for Ride {
    type Error = SimError;

    fn try_from(s: RideState) -> Result<Self, SimError> {
        let ride = Ride {
            model: s.model,
            drivetrain: s.drivetrain,
            course: s.course,
            wind: s.wind,
            physics_step_s: s.physics_step_s,
            integrator: s.integrator,
            substeps: s.substeps,
            wind_substeps: s.wind_substeps,
            steps_to_wind: s.steps_to_wind,
            state: s.state,
            time_s: s.time_s,
            steps_done: s.steps_done,
            gear: s.gear,
            force_fraction: s.force_fraction,
            segment_hint: 0,
            wind_step: None,
        };
        ride.validate()?;
        Ok(ride)
    }
}

/// Rides advanced together by [`Ride::advance_many`]: eight `f64` lanes, one
/// AVX-512 register or two AVX2 ones.
pub const LANES: usize = 8;

/// [`Ride::advance_lanes`] for a full group, compiled for each of the listed
/// CPU feature sets and dispatched at run time to the best the CPU has. The
/// lane code uses no fused multiply-add (Rust never contracts `a * b + c`),
/// so every version computes the same bits.
#[multiversion(targets("x86_64+avx512f+avx512dq+avx512vl", "x86_64+avx2"))]
fn advance_group(rides: [&mut Ride; LANES]) {
    Ride::advance_lanes(rides);
}

impl Ride {
    /// A ride starting at distance 0, time 0 and `initial_speed_mps`, in `gear`,
    /// with force fraction 0 until [`Ride::set_force_fraction`].
    pub fn new(
        model: Model,
        drivetrain: Drivetrain,
        course: Course,
        wind: Wind,
        config: &SimConfig,
        initial_speed_mps: f64,
        gear: usize,
    ) -> Result<Self, SimError> {
        let (substeps, wind_substeps) = config.steps()?;
        let speed = in_range("initial_speed_mps", initial_speed_mps, 0.0, 100.0, "[0, 100] m/s")?;
        let gear = drivetrain.check_gear("gear", gear as i64)?;
        let model = Model {
            cadence_filter_tau_s: config.cadence_filter_tau_s,
            ..model
        };
        let state = State::start(&model, speed, drivetrain.ratio(gear));
        Ok(Ride {
            model,
            drivetrain,
            course,
            wind,
            physics_step_s: config.physics_step_s,
            integrator: config.integrator,
            substeps,
            wind_substeps,
            steps_to_wind: wind_substeps,
            state,
            time_s: 0.0,
            steps_done: 0,
            gear,
            force_fraction: 0.0,
            segment_hint: 0,
            wind_step: None,
        })
    }

    /// Checks a ride read from a saved state: the drivetrain, the model
    /// (every constant in the range its inputs allow and consistent with the
    /// drivetrain), the step counts (a control period and a wind step of at
    /// most 60 s of physics steps in [1e-5, 0.1] s), the gear within the
    /// cassette, the force fraction in [0, 1], a finite state with a speed
    /// ≥ 0 and a time that is the step count times the physics step. The
    /// course and the wind validate themselves when deserialized. Errors name
    /// the field as `ride.<field>`.
    pub fn validate(&self) -> Result<(), SimError> {
        use crate::check::{check, in_range};
        self.drivetrain.validate()?;
        let dt = in_range(
            "ride.physics_step_s",
            self.physics_step_s,
            1e-5,
            0.1,
            "[1e-5, 0.1] s",
        )?;
        let max_steps = (60.0 / dt).round() + 1.0;
        for (field, n) in [
            ("ride.substeps", self.substeps),
            ("ride.wind_substeps", self.wind_substeps),
        ] {
            let n = n as f64;
            check(
                field,
                n,
                n >= 1.0 && n <= max_steps,
                "1..=60 s / ride.physics_step_s",
            )?;
        }
        let left = self.steps_to_wind as f64;
        check(
            "ride.steps_to_wind",
            left,
            self.steps_to_wind <= self.wind_substeps,
            "0..=ride.wind_substeps",
        )?;
        let m = &self.model;
        let d = &self.drivetrain;
        let g = crate::GRAVITY_MPS2;
        check(
            "ride.model.total_mass_kg",
            m.total_mass_kg,
            m.total_mass_kg > 0.0 && m.total_mass_kg <= 1500.0,
            "(0, 1500] kg",
        )?;
        check(
            "ride.model.rider_weight_n",
            m.rider_weight_n,
            m.rider_weight_n > 0.0
                && m.rider_weight_n <= 500.0 * g
                && m.rider_weight_n <= m.total_mass_kg * g,
            "(0, 500 kg * g], at most the total weight",
        )?;
        in_range(
            "ride.model.drag_factor_kg_per_m",
            m.drag_factor_kg_per_m,
            0.0,
            crate::bike::MAX_DRAG_FACTOR_KG_PER_M,
            "[0, 2500] kg/m",
        )?;
        check(
            "ride.model.rolling_coefficient",
            m.rolling_coefficient,
            (0.0..1.0).contains(&m.rolling_coefficient),
            "[0, 1)",
        )?;
        check(
            "ride.model.cadence_filter_tau_s",
            m.cadence_filter_tau_s,
            m.cadence_filter_tau_s >= 1e-9 && m.cadence_filter_tau_s <= 100.0,
            "(0, 100] s",
        )?;
        for (field, value, expected) in [
            ("ride.model.crank_length_m", m.crank_length_m, d.crank_length_m),
            ("ride.model.wheel_radius_m", m.wheel_radius_m, d.wheel_radius_m),
            (
                "ride.model.propulsion_gain",
                m.propulsion_gain,
                d.propulsion_gain(),
            ),
        ] {
            check(field, value, value == expected, "the drivetrain's value")?;
        }
        d.check_gear("ride.gear", self.gear as i64)?;
        in_range("ride.force_fraction", self.force_fraction, 0.0, 1.0, "[0, 1]")?;
        let st = &self.state;
        check(
            "ride.state.speed_mps",
            st.speed_mps,
            st.speed_mps >= 0.0,
            "[0, inf) m/s",
        )?;
        for (field, value) in [
            ("ride.state.distance_m", st.distance_m),
            ("ride.state.crank_angle_rad", st.crank_angle_rad),
            ("ride.state.cadence_lag_rpm", st.cadence_lag_rpm),
            ("ride.state.work.propulsion_j", st.work.propulsion_j),
            ("ride.state.work.aero_j", st.work.aero_j),
            ("ride.state.work.slope_j", st.work.slope_j),
            ("ride.state.work.rolling_j", st.work.rolling_j),
        ] {
            check(field, value, true, "finite")?;
        }
        let t = self.steps_done as f64 * dt;
        check(
            "ride.time_s",
            self.time_s,
            self.time_s == t,
            "ride.steps_done * ride.physics_step_s",
        )?;
        Ok(())
    }

    /// Physics steps per control period.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// Physics steps the wind is held.
    pub fn wind_substeps(&self) -> usize {
        self.wind_substeps
    }

    /// The RK4 step, s.
    pub fn physics_step_s(&self) -> f64 {
        self.physics_step_s
    }

    /// How each physics step integrates.
    pub fn integrator(&self) -> Integrator {
        self.integrator
    }

    /// Sets the pedal force fraction for the coming control periods; must be
    /// finite and in [0, 1].
    pub fn set_force_fraction(&mut self, force_fraction: f64) -> Result<(), SimError> {
        self.force_fraction = in_range("force_fraction", force_fraction, 0.0, 1.0, "[0, 1]")?;
        Ok(())
    }

    /// Shifts to `gear` (1-based) for the coming control periods.
    pub fn set_gear(&mut self, gear: usize) -> Result<(), SimError> {
        self.gear = self.drivetrain.check_gear("gear", gear as i64)?;
        Ok(())
    }

    /// Integrates one control period with the controls in force.
    pub fn advance(&mut self) {
        Ride::advance_lanes([self]);
    }

    /// Integrates one control period of every ride, each with its own
    /// controls in force: exactly what calling [`Ride::advance`] on each
    /// would do, bit for bit. Accepts `&mut [Ride]` as well as
    /// `&mut [&mut Ride]`; the batch env calls it for its envs' rides.
    ///
    /// Rides go [`LANES`] at a time through SIMD code (AVX-512 or AVX2 when
    /// the CPU has them, chosen at run time; SSE2 otherwise), the rest one by
    /// one; a group whose rides take different numbers of physics steps per
    /// period or integrate differently is also advanced ride by ride.
    pub fn advance_many<R: BorrowMut<Ride>>(rides: &mut [R]) {
        let mut groups = rides.chunks_exact_mut(LANES);
        for group in &mut groups {
            let mut it = group.iter_mut().map(|r| r.borrow_mut());
            let lanes: [&mut Ride; LANES] =
                std::array::from_fn(|_| it.next().expect("a group holds LANES rides"));
            let (substeps, integrator) = (lanes[0].substeps, lanes[0].integrator);
            if lanes
                .iter()
                .all(|r| r.substeps == substeps && r.integrator == integrator)
            {
                advance_group(lanes);
            } else {
                for r in lanes {
                    r.advance();
                }
            }
        }
        for r in groups.into_remainder() {
            r.borrow_mut().advance();
        }
    }

    /// One control period of `L` rides with equal `substeps` and
    /// integrator, one ride per lane of [`lanes::rk4`]; each ride's
    /// arithmetic is that of a lone ride.
    #[inline(always)]
    fn advance_lanes<const L: usize>(mut rides: [&mut Ride; L]) {
        let (substeps, integrator) = (rides[0].substeps, rides[0].integrator);
        debug_assert!(rides
            .iter()
            .all(|r| r.substeps == substeps && r.integrator == integrator));
        for r in rides.iter_mut() {
            if r.wind_step.is_none() {
                let held_s = r.wind_substeps as f64 * r.physics_step_s;
                r.wind_step = Some(r.wind.step_coefficients(held_s));
            }
        }
        // Gathered lane by lane in plain loops, which inline (array
        // `from_fn` closures did not, at a call per array per step).
        let mut inputs = [Inputs::default(); L];
        let mut dts = [0.0; L];
        let mut wind_steps: [Option<WindStep>; L] = [None; L];
        let mut states = LaneStates::default();
        let mut times = [0.0; L];
        let mut steps_done = [0u64; L];
        let mut hints = [0usize; L];
        let mut steps_to_wind = [0usize; L];
        let mut winds = [0.0; L];
        for l in 0..L {
            let r = &rides[l];
            inputs[l].force_fraction = r.force_fraction;
            inputs[l].ratio = r.drivetrain.ratio(r.gear);
            dts[l] = r.physics_step_s;
            wind_steps[l] = r.wind_step.flatten();
            states.set_lane(l, &r.state);
            times[l] = r.time_s;
            steps_done[l] = r.steps_done;
            hints[l] = r.segment_hint;
            steps_to_wind[l] = r.steps_to_wind;
            winds[l] = r.wind.speed_mps();
        }
        let mut rates = LaneRates::new(std::array::from_fn(|l| &rides[l].model), inputs);
        let mut scratch = [LaneStates::default(); 2];
        for _ in 0..substeps {
            rates.set_winds(&winds);
            lanes::rk4(
                integrator,
                &mut rates,
                &mut states,
                &mut scratch,
                &times,
                &dts,
                |l, d, t| rides[l].course.grade_span(d, t, &mut hints[l]),
            );
            for l in 0..L {
                // The wind held for `wind_substeps` steps, then advanced (a
                // count at or below 1 also covers a corrupt saved 0).
                if steps_to_wind[l] <= 1 {
                    steps_to_wind[l] = rides[l].wind_substeps;
                    if let Some(step) = &wind_steps[l] {
                        rides[l].wind.advance_by(step);
                        winds[l] = rides[l].wind.speed_mps();
                    }
                } else {
                    steps_to_wind[l] -= 1;
                }
                steps_done[l] += 1;
                // Time as a count of steps, so it never drifts by rounding.
                times[l] = steps_done[l] as f64 * dts[l];
            }
        }
        for l in 0..L {
            let r = &mut *rides[l];
            r.state = states.lane(l);
            r.steps_to_wind = steps_to_wind[l];
            r.time_s = times[l];
            r.steps_done = steps_done[l];
            r.segment_hint = hints[l];
        }
    }

    /// The observable quantities now, with the controls in force. Always
    /// inlined, so that a caller using only some of them (the env's step
    /// info) does not pay for the others (the forces' cosine).
    #[inline(always)]
    pub fn sample(&self) -> Sample {
        let ratio = self.drivetrain.ratio(self.gear);
        let v = self.state.speed_mps;
        let grade = self.grade();
        let wind_mps = self.wind.speed_mps();
        let inputs = Inputs {
            force_fraction: self.force_fraction,
            ratio,
            grade,
            wind_mps,
        };
        let forces = self.model.forces(v, self.state.crank_angle_rad, &inputs);
        let crank_rad_s = self.model.crank_rad_s(v, ratio);
        Sample {
            t_s: self.time_s,
            distance_m: self.state.distance_m,
            speed_mps: v,
            cadence_rpm: self.model.cadence_rpm(v, ratio),
            cadence_rate_rpm_s: self.state.cadence_rate_rpm_s(&self.model, ratio),
            grade,
            wind_mps,
            gear: self.gear,
            front_teeth: self.drivetrain.front_teeth,
            rear_teeth: self.drivetrain.rear_teeth(self.gear),
            force_fraction: self.force_fraction,
            forces,
            resistive_power_w: forces.resistive_power_w(v),
            rider_power_w: forces.crank_n * self.model.crank_length_m * crank_rad_s,
        }
    }

    /// The grade where the ride is now: [`Course::grade`] at its distance and
    /// time, found in O(1) from the segment of the last step.
    #[inline]
    pub fn grade(&self) -> f64 {
        let mut hint = self.segment_hint;
        self.course
            .grade_span(self.state.distance_m, self.time_s, &mut hint)
            .grade
    }

    /// The grades `ahead_m[k]` metres beyond the ride's distance now, each
    /// [`Course::grade`] at that distance and the ride's time: each lookup
    /// walks on from the segment of the one before (the first from the
    /// ride's, [`Course::grade_from`]), so a few look-aheads cost O(1) where
    /// each was a binary search.
    #[inline]
    pub fn grades_ahead<'a>(&'a self, ahead_m: &'a [f64]) -> impl Iterator<Item = f64> + 'a {
        let mut hint = self.segment_hint;
        let (d, t) = (self.state.distance_m, self.time_s);
        ahead_m
            .iter()
            .map(move |ahead| self.course.grade_from(d + ahead, t, &mut hint))
    }

    /// The integrated state (distance, speed, crank angle, work done).
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Time since the start, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The gear in use.
    pub fn gear(&self) -> usize {
        self.gear
    }

    /// The force fraction in use.
    pub fn force_fraction(&self) -> f64 {
        self.force_fraction
    }

    /// The model constants.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The drivetrain.
    pub fn drivetrain(&self) -> &Drivetrain {
        &self.drivetrain
    }

    /// The course.
    pub fn course(&self) -> &Course {
        &self.course
    }
}

/// The samples of a ride, one per control step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// The samples in time order.
    pub samples: Vec<Sample>,
}

impl Trace {
    /// Every column, named.
    pub fn columns(&self) -> Vec<(&'static str, Vec<f64>)> {
        let mut cols: Vec<Vec<f64>> = vec![Vec::with_capacity(self.samples.len()); TRACE_COLUMNS.len()];
        for s in &self.samples {
            for (col, v) in cols.iter_mut().zip(s.values()) {
                col.push(v);
            }
        }
        TRACE_COLUMNS.iter().copied().zip(cols).collect()
    }

    /// Writes the trace as CSV (a header of [`TRACE_COLUMNS`], then one row
    /// per sample, floats in their shortest exact form).
    pub fn write_csv(&self, mut out: impl std::io::Write) -> std::io::Result<()> {
        writeln!(out, "{}", TRACE_COLUMNS.join(","))?;
        for s in &self.samples {
            let row: Vec<String> = s.values().iter().map(|v| v.to_string()).collect();
            writeln!(out, "{}", row.join(","))?;
        }
        out.flush()
    }
}

impl Trace {
    /// Writes the CSV to `path` atomically: into a temporary file in the same
    /// folder, renamed over `path` only once complete, so an interrupted run
    /// never leaves half a file.
    pub fn write_csv_atomic(&self, path: &std::path::Path) -> std::io::Result<()> {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => std::path::Path::new("."),
        };
        let mut tmp = tempfile::NamedTempFile::new_in(dir)?;
        self.write_csv(std::io::BufWriter::new(tmp.as_file_mut()))?;
        tmp.persist(path).map_err(|e| e.error)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::course::CourseSpec;
    use crate::scenario::Scenario;
    use crate::wind::WindSpec;

    /// Eight rides on hills with gusts, some starting at rest.
    fn group() -> Vec<Ride> {
        group_with(SimConfig::default())
    }

    /// [`group`] integrated with `sim`.
    fn group_with(sim: SimConfig) -> Vec<Ride> {
        (0..LANES)
            .map(|i| {
                let s = Scenario {
                    course: CourseSpec::Profile {
                        points: vec![[0.0, 0.0], [40.0, 3.0], [41.0, 3.2], [120.0, -2.0], [400.0, 9.0]],
                    },
                    wind: WindSpec {
                        mean_mps: i as f64 - 3.0,
                        gust_sigma_mps: 1.5,
                        drift_sigma_mps: 0.5,
                        ..WindSpec::default()
                    },
                    seed: 7 + i as u64,
                    initial_speed_mps: (i % 3) as f64 * 3.0,
                    sim,
                    ..Scenario::default()
                };
                let mut ride = s.build_ride(None).unwrap();
                ride.set_force_fraction(0.1 * i as f64).unwrap();
                ride
            })
            .collect()
    }

    #[test]
    fn the_wind_is_held_for_its_step_then_advanced_once() {
        // Default: held for the whole 0.1 s period, advanced at its end.
        let mut ride = group().swap_remove(1);
        let mut wind = ride.wind.clone();
        let (gust, drift) = (wind.gust_mps(), wind.drift_mps());
        let step = wind.step_coefficients(0.1).unwrap();
        assert_eq!((ride.substeps, ride.wind_substeps), (10, 10));
        ride.advance();
        wind.advance_by(&step);
        assert_eq!(ride.wind, wind);
        assert!(wind.gust_mps() != gust && wind.drift_mps() != drift);
        // Held 0.03 s: updates after physics steps 3, 6, 9, then 12, 15, 18.
        let config = SimConfig {
            wind_step_s: 0.03,
            ..SimConfig::default()
        };
        let mut ride = group().swap_remove(2);
        ride.wind_substeps = config.steps().unwrap().1;
        ride.steps_to_wind = ride.wind_substeps;
        let mut wind = ride.wind.clone();
        let step = wind.step_coefficients(3.0 * ride.physics_step_s).unwrap();
        for _ in 0..2 {
            ride.advance();
            for _ in 0..3 {
                wind.advance_by(&step);
            }
            assert_eq!(ride.wind, wind);
        }
        assert_eq!(ride.steps_to_wind, 1);
    }

    #[test]
    fn the_wind_step_is_a_whole_number_of_physics_steps() {
        let with = |wind_step_s| {
            SimConfig {
                wind_step_s,
                ..SimConfig::default()
            }
            .steps()
        };
        assert_eq!(with(0.01), Ok((10, 1)));
        assert_eq!(with(2.5), Ok((10, 250)));
        assert_eq!(
            with(0.015).unwrap_err().to_string(),
            "wind_step_s = 0.015 is not a whole multiple of physics_step_s = 0.01"
        );
        assert_eq!(
            with(0.001).unwrap_err().to_string(),
            "wind_step_s = 0.001 is outside the allowed range [physics_step_s, 60] s"
        );
        assert!(with(f64::NAN).is_err());
    }

    fn run(sim: SimConfig, advance: impl Fn(&mut [Ride])) -> Vec<String> {
        let mut rides = group_with(sim);
        (0..200)
            .map(|_| {
                advance(&mut rides);
                serde_json::to_string(&rides).unwrap()
            })
            .collect()
    }

    fn lanes_of(rides: &mut [Ride]) -> [&mut Ride; LANES] {
        let mut it = rides.iter_mut();
        std::array::from_fn(|_| it.next().unwrap())
    }

    /// The lane code compiled for AVX2 only.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn advance_avx2(rides: [&mut Ride; LANES]) {
        Ride::advance_lanes(rides);
    }

    #[test]
    fn every_instruction_set_gives_the_bits_of_a_lone_ride() {
        let fitted = SimConfig {
            physics_step_s: 0.02,
            integrator: Integrator::FittedRk4,
            ..SimConfig::default()
        };
        for sim in [SimConfig::default(), fitted] {
            let what = sim.integrator;
            let alone = run(sim, |rides| rides.iter_mut().for_each(Ride::advance));
            // Dispatched (AVX-512 or AVX2 where the CPU has them).
            assert_eq!(
                run(sim, |rides| advance_group(lanes_of(rides))),
                alone,
                "{what:?} dispatched"
            );
            // Baseline x86-64 (SSE2) or whatever the build targets.
            assert_eq!(
                run(sim, |rides| Ride::advance_lanes(lanes_of(rides))),
                alone,
                "{what:?} baseline"
            );
            #[cfg(target_arch = "x86_64")]
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2 (checked just above).
                let avx2 = run(sim, |rides| unsafe { advance_avx2(lanes_of(rides)) });
                assert_eq!(avx2, alone, "{what:?} AVX2");
            }
        }
    }

    #[test]
    fn a_ride_saved_before_the_integrator_was_a_setting_loads_as_rk4() {
        let ride = group().swap_remove(3);
        let mut saved: serde_json::Value = serde_json::to_value(&ride).unwrap();
        assert_eq!(saved["integrator"], "rk4");
        saved.as_object_mut().unwrap().remove("integrator");
        let loaded: Ride = serde_json::from_value(saved).unwrap();
        assert_eq!(loaded.integrator(), Integrator::Rk4);
        assert_eq!(
            serde_json::to_string(&loaded).unwrap(),
            serde_json::to_string(&ride).unwrap()
        );
        // A ride mixing integrators in one group is advanced ride by ride,
        // each as alone.
        let mut mixed = group();
        mixed[5].integrator = Integrator::FittedRk4;
        let mut alone = mixed.clone();
        Ride::advance_many(&mut mixed);
        alone.iter_mut().for_each(Ride::advance);
        assert_eq!(
            serde_json::to_string(&mixed).unwrap(),
            serde_json::to_string(&alone).unwrap()
        );
    }
}

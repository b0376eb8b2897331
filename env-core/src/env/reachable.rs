//! Where a target cadence can be held in a fixed gear: the Cadence task's
//! choice of gear and of the grades of its random courses.
//!
//! In gear ratio `G` the target cadence `c*` fixes the speed
//! `v* = c* 2π R_w / (60 G)` (eq 2-26). Holding it on a grade `γ` needs the
//! cycle-averaged propulsion to equal the resistance
//! `R(γ, w) = K_A (v* + w)|v* + w| + C_r m g cos(atan γ) + m g sin(atan γ)`
//! (eqs 2-10, 2-13, 2-14), and the propulsion at force fraction `f` averages
//! `P(f) = η (L_c / R_w) G · ½ f m_r g` over a crank turn (eqs 2-7, 2-8).
//! The target is *reachable* on `γ` when
//! - `R(γ, w_head) ≤ CLIMB_FORCE_SHARE · P(f_max)`: on the climb, with the
//!   strongest likely headwind, the rider still has a fifth of the force in
//!   reserve to recover from a gust or a drop in cadence, and
//! - `R(γ, w_tail) ≥ DESCENT_FORCE_SHARE · P(f_max)`: on the descent, with
//!   the strongest likely tailwind, the rider must still push, so the bike
//!   does not run away from the target with the force at zero.
//!
//! `w_head` and `w_tail` are the steady wind plus and minus two standard
//! deviations of the gusts and the drift, within `max_abs_mps`. `R` grows
//! with `γ` on [−1, 1] (its derivative `m g (1 − C_r γ) / (1 + γ²)^{3/2}`
//! is positive there), so each condition bounds `γ` on one side and the
//! reachable grades form one interval, found by bisection.
//!
//! # Whether the target can be held at all
//! [`target_holdable`] answers, for one moment of a ride, the question
//! `velogym stress`'s feasible-time failures need: with the grade and the
//! wind of that moment, can some gear hold the target cadence in steady
//! state with a force between none and the force cap? In gear `G` holding
//! `c*` means riding at `v* = c* 2π R_w / (60 G)`, which needs the
//! propulsion `R(γ, w)` at `v*`; the rider can supply `[0, P(f_max)]`. So
//! the target is holdable iff some allowed gear has `0 ≤ R ≤ P(f_max)`: on
//! a climb too steep for the easiest gear at full force, or on a descent
//! where even the hardest gear runs away from the target with no force,
//! nobody can hold it (no reserve shares here: this is the physical limit,
//! not a choice of courses).

use std::f64::consts::FRAC_PI_4;

use crate::course::{Course, CourseSpec};
use crate::drivetrain::Drivetrain;
use crate::dynamics::{Inputs, Model};
use crate::wind::WindSpec;

/// Share of the full-force propulsion that holding the target on the
/// steepest climb may need.
pub const CLIMB_FORCE_SHARE: f64 = 0.8;
/// Share of the full-force propulsion that holding the target on the
/// steepest descent must still need.
pub const DESCENT_FORCE_SHARE: f64 = 0.05;
/// Standard deviations of gusts plus drift added to the steady wind.
pub const WIND_SIGMAS: f64 = 2.0;
/// The grades searched, rise over run.
const GRADE_LIMIT: f64 = 1.0;

/// The grades on which the target cadence is reachable in one gear.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GradeWindow {
    /// Steepest reachable descent (≤ `high`), rise over run.
    pub low: f64,
    /// Steepest reachable climb, rise over run.
    pub high: f64,
}

impl GradeWindow {
    /// Whether `grade` is inside.
    pub fn contains(&self, grade: f64) -> bool {
        (self.low..=self.high).contains(&grade)
    }
}

/// The resistance at speed `v` on `grade` in wind `w`, N.
fn resistance(model: &Model, ratio: f64, v: f64, grade: f64, wind_mps: f64) -> f64 {
    let inputs = Inputs {
        force_fraction: 0.0,
        ratio,
        grade,
        wind_mps,
    };
    // At a crank angle of π/4 the crank force is its cycle average; the
    // resistances do not depend on the angle.
    let f = model.forces(v, FRAC_PI_4, &inputs);
    f.aero_n + f.slope_n + f.rolling_n
}

/// What [`target_holdable`] needs of one gear, fixed for an episode: the
/// speed at which the gear holds the target cadence, m/s, and the largest
/// cycle-averaged propulsion there with the force cap, N.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GearTarget {
    /// `v* = c* 2π R_w / (60 G)`, m/s.
    pub speed_mps: f64,
    /// `P(f_max)` at the gear's ratio, N.
    pub max_propulsion_n: f64,
}

/// The [`GearTarget`] of `gear` for `target_cadence_rpm` with a force
/// fraction of at most `force_cap`.
pub fn gear_target(
    model: &Model,
    drivetrain: &Drivetrain,
    gear: usize,
    target_cadence_rpm: f64,
    force_cap: f64,
) -> GearTarget {
    let full_per_ratio = model.propulsion_gain * 0.5 * force_cap * model.rider_weight_n;
    let ratio = drivetrain.ratio(gear);
    GearTarget {
        speed_mps: target_cadence_rpm / model.cadence_rpm(1.0, ratio),
        max_propulsion_n: full_per_ratio * ratio,
    }
}

/// The [`gear_target`] of each of `gears`.
pub fn gear_targets(
    model: &Model,
    drivetrain: &Drivetrain,
    gears: std::ops::RangeInclusive<usize>,
    target_cadence_rpm: f64,
    force_cap: f64,
) -> Vec<GearTarget> {
    gears
        .map(|g| gear_target(model, drivetrain, g, target_cadence_rpm, force_cap))
        .collect()
}

/// [`target_holdable`] with the gears' [`GearTarget`]s computed beforehand
/// (an env keeps them for its episode): whether one of them holds its
/// speed on `grade` in wind `wind_mps` with a propulsion in `[0, max]`. The
/// grade's share of the resistance is the same for every gear and is
/// computed once.
pub fn holdable_in(model: &Model, targets: &[GearTarget], grade: f64, wind_mps: f64) -> bool {
    let secant = (1.0 + grade * grade).sqrt();
    let weight_n = model.total_mass_kg * crate::GRAVITY_MPS2;
    let slope_n = weight_n * grade / secant;
    let rolling_n = model.rolling_coefficient * weight_n / secant;
    targets.iter().any(|t| {
        let v = t.speed_mps;
        let air = v + wind_mps;
        let rolling = if v > 0.0 { rolling_n } else { 0.0 };
        let needed = model.drag_factor_kg_per_m * air * air.abs() + slope_n + rolling;
        (0.0..=t.max_propulsion_n).contains(&needed)
    })
}

/// Whether the target cadence can be held in steady state in one of `gears`
/// with a force fraction in `[0, force_cap]` on `grade` in wind `wind_mps`
/// along the road (module docs; [`holdable_in`] of [`gear_targets`]).
pub fn target_holdable(
    model: &Model,
    drivetrain: &Drivetrain,
    gears: std::ops::RangeInclusive<usize>,
    target_cadence_rpm: f64,
    force_cap: f64,
    grade: f64,
    wind_mps: f64,
) -> bool {
    let targets = gear_targets(model, drivetrain, gears, target_cadence_rpm, force_cap);
    holdable_in(model, &targets, grade, wind_mps)
}

/// The largest grade in [−1, 1] with `resistance ≤ limit` (`None` if even
/// −1 exceeds it), by bisection.
fn steepest_below(r: impl Fn(f64) -> f64, limit: f64) -> Option<f64> {
    if r(-GRADE_LIMIT) > limit {
        return None;
    }
    if r(GRADE_LIMIT) <= limit {
        return Some(GRADE_LIMIT);
    }
    let (mut lo, mut hi) = (-GRADE_LIMIT, GRADE_LIMIT);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if r(mid) <= limit {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(lo)
}

/// The reachable grades of gear ratio `ratio` (module docs), or `None` if
/// no grade in [−1, 1] is.
pub fn grade_window(
    model: &Model,
    ratio: f64,
    target_cadence_rpm: f64,
    force_cap: f64,
    wind: &WindSpec,
) -> Option<GradeWindow> {
    let v = target_cadence_rpm / model.cadence_rpm(1.0, ratio);
    let full = model.propulsion_gain * ratio * 0.5 * force_cap * model.rider_weight_n;
    let spread = WIND_SIGMAS * (wind.gust_sigma_mps + wind.drift_sigma_mps);
    let bound = wind.max_abs_mps.unwrap_or(f64::INFINITY);
    let head = (wind.mean_mps + spread).clamp(-bound, bound);
    let tail = (wind.mean_mps - spread).clamp(-bound, bound);
    let high = steepest_below(|g| resistance(model, ratio, v, g, head), CLIMB_FORCE_SHARE * full)?;
    // The steepest descent: the smallest grade whose resistance is still at
    // least the descent share, i.e. just above the largest one below it.
    let min_push = DESCENT_FORCE_SHARE * full;
    let tail_r = |g: f64| resistance(model, ratio, v, g, tail);
    if tail_r(GRADE_LIMIT) < min_push {
        return None;
    }
    let low = match steepest_below(tail_r, min_push) {
        None => -GRADE_LIMIT,
        Some(g) => g,
    };
    (low <= high).then_some(GradeWindow { low, high })
}

/// `(length m, grade)` of the pieces of a course: one piece for a constant
/// course, the ramp's final grade for a ramp, the segments of a profile.
pub fn course_pieces(course: &Course) -> Vec<(f64, f64)> {
    match course.to_spec() {
        CourseSpec::Constant { grade } | CourseSpec::Ramp { grade, .. } => vec![(1.0, grade)],
        CourseSpec::Profile { points } => points
            .windows(2)
            .filter_map(|w| {
                let (d, h) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
                let run = (d * d - h * h).max(0.0).sqrt();
                (d > 0.0 && run > 0.0).then(|| (d, h / run))
            })
            .collect(),
        CourseSpec::Gpx { .. } => Vec::new(),
    }
}

/// The gear for the Cadence task: on a known course (`pieces`), the gear
/// whose window covers the most distance (ties: the wider window, then the
/// easier gear); without one, the gear with the widest window that holds
/// the flat. Also returns that gear's window. `None` when no gear has a
/// window (for instance in a headwind the rider cannot hold the target in).
pub fn reachable_gear(
    model: &Model,
    drivetrain: &Drivetrain,
    target_cadence_rpm: f64,
    force_cap: f64,
    wind: &WindSpec,
    pieces: Option<&[(f64, f64)]>,
) -> Option<(usize, GradeWindow)> {
    let mut best: Option<(usize, GradeWindow, f64)> = None;
    for g in 1..=drivetrain.gear_count() {
        let Some(w) = grade_window(model, drivetrain.ratio(g), target_cadence_rpm, force_cap, wind) else {
            continue;
        };
        // The larger the better: the distance covered on a known course, or
        // minus the window's distance from the flat.
        let covered = match pieces {
            Some(p) => p
                .iter()
                .filter(|(_, grade)| w.contains(*grade))
                .map(|(l, _)| l)
                .sum(),
            None => -(w.low.max(0.0) + (-w.high).max(0.0)),
        };
        let width = w.high - w.low;
        let better =
            best.is_none_or(|(_, bw, bc)| covered > bc || (covered == bc && width > bw.high - bw.low));
        if better {
            best = Some((g, w, covered));
        }
    }
    best.map(|(g, w, _)| (g, w))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bike::{BikeSpec, Preset};
    use crate::drivetrain::DrivetrainSpec;
    use crate::rider::Rider;

    fn setup(front_teeth: u32) -> (Model, Drivetrain) {
        let bike = BikeSpec::preset(Preset::Sports).build().unwrap();
        let rider = Rider::new(75.0).unwrap();
        let spec = DrivetrainSpec {
            front_teeth,
            gear: 1,
            ..DrivetrainSpec::default()
        };
        let (drivetrain, _) = spec.build().unwrap();
        (Model::new(&bike, &rider, &drivetrain, 1.0), drivetrain)
    }

    #[test]
    fn the_window_meets_both_conditions_at_its_ends() {
        let (model, dt) = setup(42);
        let wind = WindSpec::steady(0.0);
        let ratio = dt.ratio(4);
        let w = grade_window(&model, ratio, 90.0, 1.0, &wind).unwrap();
        assert!(w.low < 0.0 && w.high > 0.0, "{w:?}");
        let v = 90.0 / model.cadence_rpm(1.0, ratio);
        let full = model.propulsion_gain * ratio * 0.5 * model.rider_weight_n;
        let r = |g| resistance(&model, ratio, v, g, 0.0);
        assert!((r(w.high) - CLIMB_FORCE_SHARE * full).abs() < 1e-6 * full);
        assert!((r(w.low) - DESCENT_FORCE_SHARE * full).abs() < 1e-6 * full);
    }

    #[test]
    fn easier_gears_climb_steeper_and_headwinds_shrink_the_climbs() {
        let (model, dt) = setup(32);
        let calm = WindSpec::steady(0.0);
        let hard = grade_window(&model, dt.ratio(8), 90.0, 1.0, &calm).unwrap();
        let easy = grade_window(&model, dt.ratio(1), 90.0, 1.0, &calm).unwrap();
        assert!(easy.high > hard.high);
        let head = WindSpec::steady(6.0);
        let windy = grade_window(&model, dt.ratio(1), 90.0, 1.0, &head).unwrap();
        assert!(windy.high < easy.high);
    }

    #[test]
    fn the_chosen_gear_covers_a_known_course() {
        let (model, dt) = setup(32);
        let wind = WindSpec::steady(0.0);
        let pieces = [(1000.0, 0.06), (1000.0, 0.0)];
        let (gear, w) = reachable_gear(&model, &dt, 90.0, 1.0, &wind, Some(&pieces)).unwrap();
        assert!(w.contains(0.06) && w.contains(0.0), "gear {gear}: {w:?}");
        let (_, free) = reachable_gear(&model, &dt, 90.0, 1.0, &wind, None).unwrap();
        assert!(free.contains(0.0));
    }

    #[test]
    fn holdable_agrees_with_the_forces_of_each_gear() {
        let (model, dt) = setup(42);
        let n = dt.gear_count();
        for (grade, wind) in [(0.0, 0.0), (0.2, 3.0), (-0.15, -4.0), (0.06, 1.0), (-0.03, 0.0)] {
            let any = (1..=n).any(|g| {
                let ratio = dt.ratio(g);
                let v = 90.0 / model.cadence_rpm(1.0, ratio);
                let r = resistance(&model, ratio, v, grade, wind);
                let full = model.propulsion_gain * ratio * 0.5 * model.rider_weight_n;
                (0.0..=full).contains(&r)
            });
            assert_eq!(
                target_holdable(&model, &dt, 1..=n, 90.0, 1.0, grade, wind),
                any,
                "{grade} {wind}"
            );
        }
        // The flat is holdable; a 20 % climb into a headwind and a steep
        // descent with a tailwind are not.
        assert!(target_holdable(&model, &dt, 1..=n, 90.0, 1.0, 0.0, 0.0));
        assert!(!target_holdable(&model, &dt, 1..=n, 90.0, 1.0, 0.25, 3.0));
        assert!(!target_holdable(&model, &dt, 1..=n, 90.0, 1.0, -0.15, -4.0));
        // One gear holds less than all of them.
        assert!(!target_holdable(&model, &dt, n..=n, 90.0, 1.0, 0.08, 0.0));
    }

    #[test]
    fn course_pieces_recover_profile_grades() {
        let g: f64 = 0.05;
        let rise = 100.0 * g / (1.0 + g * g).sqrt();
        let course = Course::from_profile(&[(0.0, 0.0), (100.0, rise), (200.0, rise)]).unwrap();
        let pieces = course_pieces(&course);
        assert_eq!(pieces.len(), 2);
        assert!((pieces[0].1 - g).abs() < 1e-12 && pieces[1].1 == 0.0);
    }
}

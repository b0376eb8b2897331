//! The thesis's results chapter (section 4), recomputed: the data of every
//! figure and the checks of its stated numbers against bands.
//!
//! | figure | run | checks |
//! | --- | --- | --- |
//! | 4-3 | resistive power against speed, five presets | the points read in 4.1 |
//! | 4-5, 4-6 | no control, force = rider weight, sports, 42/13 and 22/32 | 22/32 passes 1000 rpm within 15 s |
//! | 4-7, 4-8 | fuzzy force control to 95 rpm at 42/13 (G = 0.310) | overshoot ≤ 2 %, steady state 0.5–3 rpm below |
//! | 4-9, 4-10 | the same at 22/32 (G = 1.45) | overshoot 5–15 %, ±5 % within 6 s, steady state 0.5–3 rpm above |
//! | 4-12..4-14 | shift test 4.3.2, shifter watching a fixed gear | selector goes to the highest gear and back to the lowest |
//! | shift | the same ride, shifter changing gears | no NaN, mean error ≤ 10 rpm |
//! | shift + force | shifter and force controller together (thesis 5.3) | mean error ≤ 3 rpm |
//!
//! The force controller is evaluated every 0.01 s (the Simulink model ran
//! the fuzzy block at every solver step; [`choices`] reruns the closed loops
//! at the scenarios' default period, where the 22/32 overshoot is larger).
//! Steady state is the mean cadence over the last 10 s of a 60 s ride;
//! settling is the time after which the cadence stays within ±5 % of the set
//! point.
//!
//! The shift test's gear and ramp are not printed in the thesis; velogym uses
//! 42/24 (gear 3) and a ramp of 0.1 /s (the 5 % grade is fully applied at
//! 20 s), which produce the cadence the thesis describes, too fast and then
//! too slow: it passes 95 rpm as the ramp begins and falls below it for good
//! on the climb (`docs/thesis.md` gives the times).

use serde::Serialize;

use crate::bike::Preset;
use crate::command::{ForceCommand, ShiftCommand};
use crate::control::{FuzzyShifter, DEFAULT_MIN_SHIFT_INTERVAL_S, THESIS_PREFERRED_CADENCE_RPM};
use crate::course::CourseSpec;
use crate::drivetrain::DrivetrainSpec;
use crate::power_curve::power_curve;
use crate::rider::{RiderSpec, KG_PER_LB};
use crate::scenario::{Scenario, ScenarioProblem};
use crate::sim::{SimConfig, Trace};

/// One curve of a figure.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Abscissae (time s, or speed m/s for Figure 4-3).
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
    /// Draw as a staircase (gears).
    pub step: bool,
}

/// One set of axes of a figure.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Panel {
    /// Y axis label with unit.
    pub y_label: String,
    /// The curves.
    pub series: Vec<Series>,
    /// A horizontal set-point line, if any.
    pub set_point: Option<f64>,
    /// Y limits, if fixed (enlargements).
    pub y_limits: Option<[f64; 2]>,
}

/// The data of one figure: panels stacked over a shared x axis.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Figure {
    /// File stem, e.g. `fig4-07`.
    pub id: String,
    /// Title, naming the thesis figure.
    pub title: String,
    /// X axis label with unit.
    pub x_label: String,
    /// The panels, top to bottom.
    pub panels: Vec<Panel>,
}

impl Figure {
    fn single(id: &str, title: &str, x_label: &str, panel: Panel) -> Figure {
        Figure {
            id: id.into(),
            title: title.into(),
            x_label: x_label.into(),
            panels: vec![panel],
        }
    }
}

fn panel(y_label: &str, series: Vec<Series>, set_point: Option<f64>, y_limits: Option<[f64; 2]>) -> Panel {
    Panel {
        y_label: y_label.into(),
        series,
        set_point,
        y_limits,
    }
}

/// One stated number of the thesis, ours, and the band it must fall in.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Check {
    /// The thesis figure(s).
    pub figure: String,
    /// What is measured.
    pub quantity: String,
    /// The thesis's words or number.
    pub thesis: String,
    /// Our value.
    pub ours: f64,
    /// Its unit.
    pub unit: String,
    /// The allowed band, inclusive.
    pub band: [f64; 2],
    /// Whether `ours` is inside the band.
    pub pass: bool,
}

/// Everything `velogym reproduce` writes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Reproduction {
    /// The figures' data.
    pub figures: Vec<Figure>,
    /// The checks.
    pub checks: Vec<Check>,
}

const SET_POINT: f64 = THESIS_PREFERRED_CADENCE_RPM;
/// Control period of the reproduced fuzzy runs, s.
const CONTROL_PERIOD_S: f64 = 0.01;

fn check(figure: &str, quantity: &str, thesis: &str, ours: f64, unit: &str, band: [f64; 2]) -> Check {
    Check {
        figure: figure.into(),
        quantity: quantity.into(),
        thesis: thesis.into(),
        ours,
        unit: unit.into(),
        band,
        pass: ours >= band[0] && ours <= band[1],
    }
}

fn column(trace: &Trace, f: impl Fn(&crate::sim::Sample) -> f64) -> Vec<f64> {
    trace.samples.iter().map(f).collect()
}

fn series(label: &str, trace: &Trace, f: impl Fn(&crate::sim::Sample) -> f64, step: bool) -> Series {
    Series {
        label: label.into(),
        x: column(trace, |s| s.t_s),
        y: column(trace, f),
        step,
    }
}

fn cadence_panel(trace: &Trace, set_point: Option<f64>, y_limits: Option<[f64; 2]>) -> Panel {
    panel(
        "cadence (rpm)",
        vec![series("cadence", trace, |s| s.cadence_rpm, false)],
        set_point,
        y_limits,
    )
}

fn cadence_figure(
    id: &str,
    title: &str,
    trace: &Trace,
    set_point: Option<f64>,
    y_limits: Option<[f64; 2]>,
) -> Figure {
    Figure::single(id, title, "time (s)", cadence_panel(trace, set_point, y_limits))
}

/// Sports preset, 75 kg rider, thesis gear `front/rear`.
fn thesis_ride(
    front: u32,
    rear: u32,
    force: ForceCommand,
    duration_s: f64,
) -> Result<Scenario, ScenarioProblem> {
    let mut s = Scenario {
        duration_s,
        force,
        ..Scenario::default()
    };
    s.bike.preset = Preset::Sports;
    s.drivetrain = DrivetrainSpec {
        front_teeth: front,
        ..DrivetrainSpec::default()
    };
    let (drivetrain, _) = s.drivetrain.build()?;
    s.drivetrain.gear = drivetrain.gear_of_cog(rear).unwrap_or(1);
    Ok(s)
}

fn fuzzy_force() -> ForceCommand {
    ForceCommand::Fuzzy {
        preferred_cadence_rpm: SET_POINT,
        initial_fraction: 0.0,
        fis: None,
    }
}

/// Overshoot above the set point, % (0 if never above).
fn overshoot_pct(cadence: &[f64]) -> f64 {
    let peak = cadence.iter().copied().fold(f64::MIN, f64::max);
    ((peak - SET_POINT) / SET_POINT * 100.0).max(0.0)
}

/// Time after which the cadence stays within ±5 % of the set point, s.
fn settling_s(t: &[f64], cadence: &[f64]) -> f64 {
    match cadence
        .iter()
        .rposition(|c| (c - SET_POINT).abs() > 0.05 * SET_POINT)
    {
        Some(i) if i + 1 < t.len() => t[i + 1],
        Some(_) => f64::INFINITY,
        None => 0.0,
    }
}

/// Mean cadence minus the set point over the last 10 s, rpm.
fn steady_error_rpm(t: &[f64], cadence: &[f64]) -> f64 {
    let end = t.last().copied().unwrap_or(0.0);
    let tail: Vec<f64> = t
        .iter()
        .zip(cadence)
        .filter(|(ti, _)| **ti > end - 10.0)
        .map(|(_, c)| *c)
        .collect();
    tail.iter().sum::<f64>() / tail.len().max(1) as f64 - SET_POINT
}

/// Mean |cadence − set point| after the first 5 s, rpm.
fn mean_abs_error_rpm(trace: &Trace) -> f64 {
    let errs: Vec<f64> = trace
        .samples
        .iter()
        .filter(|s| s.t_s > 5.0)
        .map(|s| (s.cadence_rpm - SET_POINT).abs())
        .collect();
    errs.iter().sum::<f64>() / errs.len().max(1) as f64
}

fn power_curves(figures: &mut Vec<Figure>, checks: &mut Vec<Check>) {
    let speeds: Vec<f64> = (0..=40).map(|i| f64::from(i) * 0.5).collect();
    let series = Preset::ALL
        .iter()
        .map(|&p| Series {
            label: p.name().replace('_', " "),
            x: speeds.clone(),
            y: power_curve(p, &speeds),
            step: false,
        })
        .collect();
    figures.push(Figure::single(
        "fig4-03",
        "Fig. 4-3: resistive power against speed, flat road, calm air",
        "speed (m/s)",
        panel("resistive power (W)", series, None, Some([0.0, 1200.0])),
    ));
    let at = |p, v| power_curve(p, &[v])[0];
    let f = "4-3";
    checks.push(check(
        f,
        "roadster at 5 m/s",
        "just under 100 W",
        at(Preset::Roadster, 5.0),
        "W",
        [90.0, 100.0],
    ));
    checks.push(check(
        f,
        "roadster at 10 m/s",
        "450 W",
        at(Preset::Roadster, 10.0),
        "W",
        [420.0, 480.0],
    ));
    checks.push(check(
        f,
        "sports at 10 m/s",
        "about 275 W",
        at(Preset::Sports, 10.0),
        "W",
        [255.0, 295.0],
    ));
    checks.push(check(
        f,
        "sports at 15 m/s",
        "just below 900 W",
        at(Preset::Sports, 15.0),
        "W",
        [850.0, 900.0],
    ));
    checks.push(check(
        f,
        "racing at 10 m/s",
        "just above 200 W",
        at(Preset::Racing, 10.0),
        "W",
        [200.0, 215.0],
    ));
    checks.push(check(
        f,
        "racing at 15 m/s",
        "about 650 W",
        at(Preset::Racing, 15.0),
        "W",
        [630.0, 670.0],
    ));
}

fn uncontrolled(figures: &mut Vec<Figure>, checks: &mut Vec<Check>) -> Result<(), ScenarioProblem> {
    let full = ForceCommand::Constant { fraction: 1.0 };
    let low = thesis_ride(42, 13, full.clone(), 60.0)?.run(None)?;
    figures.push(cadence_figure(
        "fig4-05",
        "Fig. 4-5: cadence without control, G = 0.310 (42/13)",
        &low,
        None,
        None,
    ));
    let high = thesis_ride(22, 32, full, 15.0)?.run(None)?;
    figures.push(cadence_figure(
        "fig4-06",
        "Fig. 4-6: cadence without control, G = 1.45 (22/32)",
        &high,
        None,
        None,
    ));
    let t_1000 = high
        .samples
        .iter()
        .find(|s| s.cadence_rpm > 1000.0)
        .map_or(f64::INFINITY, |s| s.t_s);
    checks.push(check(
        "4-6",
        "time to pass 1000 rpm at G = 1.45",
        "over 1000 rpm after a few seconds",
        t_1000,
        "s",
        [0.0, 15.0],
    ));
    Ok(())
}

fn force_control(figures: &mut Vec<Figure>, checks: &mut Vec<Check>) -> Result<(), ScenarioProblem> {
    let runs = [
        (42, 13, "0.310 (42/13)", ["fig4-07", "fig4-08"], "4-7, 4-8"),
        (22, 32, "1.45 (22/32)", ["fig4-09", "fig4-10"], "4-9, 4-10"),
    ];
    for (front, rear, ratio, ids, fig) in runs {
        let mut s = thesis_ride(front, rear, fuzzy_force(), 60.0)?;
        s.sim = SimConfig {
            control_period_s: CONTROL_PERIOD_S,
            ..SimConfig::default()
        };
        let trace = s.run(None)?;
        let t = column(&trace, |s| s.t_s);
        let c = column(&trace, |s| s.cadence_rpm);
        let n = ids[0].trim_start_matches("fig4-0").trim_start_matches("fig4-");
        let m = ids[1].trim_start_matches("fig4-0").trim_start_matches("fig4-");
        figures.push(cadence_figure(
            ids[0],
            &format!("Fig. 4-{n}: cadence controlled to 95 rpm, G = {ratio}"),
            &trace,
            Some(SET_POINT),
            None,
        ));
        figures.push(cadence_figure(
            ids[1],
            &format!("Fig. 4-{m}: enlargement, G = {ratio}"),
            &trace,
            Some(SET_POINT),
            Some([SET_POINT - 15.0, SET_POINT + 15.0]),
        ));
        let (over, settle, steady) = (overshoot_pct(&c), settling_s(&t, &c), steady_error_rpm(&t, &c));
        if front == 42 {
            checks.push(check(fig, "overshoot", "none", over, "%", [0.0, 2.0]));
            checks.push(check(
                fig,
                "steady-state error below the set point",
                "about 1.6 rpm",
                -steady,
                "rpm",
                [0.5, 3.0],
            ));
        } else {
            checks.push(check(fig, "overshoot", "about 9 %", over, "%", [5.0, 15.0]));
            checks.push(check(
                fig,
                "settling time to ±5 %",
                "about 3.5 s",
                settle,
                "s",
                [0.0, 6.0],
            ));
            checks.push(check(
                fig,
                "steady-state error above the set point",
                "about 1.5 rpm",
                steady,
                "rpm",
                [0.5, 3.0],
            ));
        }
    }
    Ok(())
}

/// The ride of thesis 4.3.2: 123 lb rider, force = half the rider's weight,
/// sports preset, 5 % grade ramped in from 10 s, 42/24.
fn shift_test(force: ForceCommand, shift: ShiftCommand) -> Scenario {
    let mut s = Scenario {
        duration_s: 60.0,
        force,
        shift,
        ..Scenario::default()
    };
    s.bike.preset = Preset::Sports;
    s.rider = RiderSpec {
        mass_kg: Some(123.0 * KG_PER_LB),
    };
    s.drivetrain.gear = 3;
    s.course = CourseSpec::Ramp {
        grade: 0.05,
        start_s: 10.0,
        rate_per_s: 0.1,
    };
    s.sim = SimConfig {
        control_period_s: CONTROL_PERIOD_S,
        ..SimConfig::default()
    };
    s
}

fn shifting(figures: &mut Vec<Figure>, checks: &mut Vec<Check>) -> Result<(), ScenarioProblem> {
    let half = ForceCommand::Constant { fraction: 0.5 };
    // The thesis's test: the shifter watches a fixed gear; its selection goes to a scope.
    let scenario = shift_test(half.clone(), ShiftCommand::Fixed);
    let watched = scenario.run(None)?;
    let (drivetrain, gear) = scenario.drivetrain.build()?;
    let mut shifter = FuzzyShifter::new(SET_POINT, 0.0).map_err(|e| {
        ScenarioProblem::Command(crate::command::CommandError::Controller {
            field: "shift",
            source: e,
        })
    })?;
    let mut selected = gear;
    let selection: Vec<f64> = watched
        .samples
        .iter()
        .map(|s| {
            selected = shifter.next_gear(s.cadence_rpm, selected, &drivetrain, CONTROL_PERIOD_S);
            selected as f64
        })
        .collect();
    let t = column(&watched, |s| s.t_s);
    figures.push(cadence_figure(
        "fig4-12",
        "Fig. 4-12: cadence in the shift test (fixed gear 42/24)",
        &watched,
        Some(SET_POINT),
        None,
    ));
    let error = series("cadence error", &watched, |s| SET_POINT - s.cadence_rpm, false);
    figures.push(Figure::single(
        "fig4-13",
        "Fig. 4-13: cadence error in the shift test",
        "time (s)",
        panel(
            "cadence error, preferred − actual (rpm)",
            vec![error],
            Some(0.0),
            None,
        ),
    ));
    let selected_series = Series {
        label: "selected gear".into(),
        x: t,
        y: selection.clone(),
        step: true,
    };
    figures.push(Figure::single(
        "fig4-14",
        "Fig. 4-14: output of the gear selector (not applied)",
        "time (s)",
        panel(
            "selected gear (1 = largest cog)",
            vec![selected_series],
            None,
            Some([0.5, drivetrain.gear_count() as f64 + 0.5]),
        ),
    ));
    let top = drivetrain.gear_count() as f64;
    let first_top = selection.iter().position(|&g| g == top);
    let back_to_lowest = first_top.is_some_and(|i| selection[i..].contains(&1.0));
    let f = "4-12..4-14";
    checks.push(check(
        f,
        "highest gear selected while too fast",
        "lowest to highest gear",
        selection.iter().copied().fold(0.0, f64::max),
        "gear",
        [top, top],
    ));
    checks.push(check(
        f,
        "back to the lowest gear on the climb",
        "then back to the lowest",
        if back_to_lowest { 1.0 } else { 0.0 },
        "yes = 1",
        [1.0, 1.0],
    ));

    // What crashed Simulink: the shifter changing gears.
    let shifting = ShiftCommand::Fuzzy {
        preferred_cadence_rpm: SET_POINT,
        min_shift_interval_s: DEFAULT_MIN_SHIFT_INTERVAL_S,
        fis: None,
    };
    let shifted = shift_test(half, shifting.clone()).run(None)?;
    let finite = shifted
        .samples
        .iter()
        .all(|s| s.values().iter().all(|v| v.is_finite()));
    figures.push(gear_figure(
        "shift-applied",
        "Shift test with the shifter changing gears (crashed Simulink, 4.3.1)",
        &shifted,
    ));
    let g = "shift applied";
    checks.push(check(
        g,
        "every value finite through the shifts",
        "algebraic-loop error in Simulink",
        if finite { 1.0 } else { 0.0 },
        "yes = 1",
        [1.0, 1.0],
    ));
    checks.push(check(
        g,
        "mean |cadence error| after 5 s",
        "not run (Simulink crashed)",
        mean_abs_error_rpm(&shifted),
        "rpm",
        [0.0, 10.0],
    ));

    // Future work 5.3: shifting together with force control.
    let both = shift_test(fuzzy_force(), shifting).run(None)?;
    figures.push(gear_figure(
        "shift-and-force",
        "Shifting together with force control (thesis future work 5.3)",
        &both,
    ));
    let h = "shift + force";
    checks.push(check(
        h,
        "mean |cadence error| after 5 s",
        "future work",
        mean_abs_error_rpm(&both),
        "rpm",
        [0.0, 3.0],
    ));
    Ok(())
}

fn gear_figure(id: &str, title: &str, trace: &Trace) -> Figure {
    Figure {
        id: id.into(),
        title: title.into(),
        x_label: "time (s)".into(),
        panels: vec![
            cadence_panel(trace, Some(SET_POINT), None),
            panel(
                "gear (1 = largest cog)",
                vec![series("gear", trace, |s| s.gear as f64, true)],
                None,
                None,
            ),
            panel(
                "force fraction",
                vec![series("force fraction", trace, |s| s.force_fraction, false)],
                None,
                Some([0.0, 1.05]),
            ),
            panel(
                "grade (%)",
                vec![series("grade", trace, |s| s.grade * 100.0, false)],
                None,
                None,
            ),
        ],
    }
}

/// The figures `docs/thesis.md` gives for choices the thesis leaves open:
/// the force-control runs of 4-7..4-10 at the scenarios' default control
/// period instead of the reproduction's 0.01 s, and the shift test's ride
/// (the half-weight force, the ramp) with the fuzzy shifter changing gears
/// at that period, evaluated at every step as in the thesis and rate-limited
/// as velogym's shifter is by default.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Choices {
    /// The scenarios' and environments' default control period
    /// (`SimConfig::default()`), s.
    pub control_period_s: f64,
    /// Overshoot of the 22/32 run at that period, % (as the 4-9 check).
    pub overshoot_22_32_pct: f64,
    /// Steady-state error of the 42/13 run at that period, below the set
    /// point (set point minus the mean cadence of the last 10 s), rpm.
    pub steady_error_below_42_13_rpm: f64,
    /// Shifts a minute of the shift test with `min_shift_interval_s = 0`
    /// (the shifter at every step), at that period.
    pub every_step_shifts_per_min: f64,
    /// The fuzzy shifter's default `min_shift_interval_s`
    /// ([`DEFAULT_MIN_SHIFT_INTERVAL_S`]), s.
    pub min_shift_interval_s: f64,
    /// Shifts a minute of the shift test with that interval, at that period.
    pub rate_limited_shifts_per_min: f64,
}

fn shifts_per_min(interval_s: f64, control_period_s: f64) -> Result<f64, ScenarioProblem> {
    let shift = ShiftCommand::Fuzzy {
        preferred_cadence_rpm: SET_POINT,
        min_shift_interval_s: interval_s,
        fis: None,
    };
    let mut s = shift_test(ForceCommand::Constant { fraction: 0.5 }, shift);
    s.sim.control_period_s = control_period_s;
    let trace = s.run(None)?;
    let shifts = trace
        .samples
        .windows(2)
        .filter(|w| w[0].gear != w[1].gear)
        .count();
    Ok(shifts as f64 * 60.0 / s.duration_s)
}

/// Computes [`Choices`].
pub fn choices() -> Result<Choices, ScenarioProblem> {
    let period = SimConfig::default().control_period_s;
    let closed_loop = |front, rear| -> Result<(Vec<f64>, Vec<f64>), ScenarioProblem> {
        let trace = thesis_ride(front, rear, fuzzy_force(), 60.0)?.run(None)?;
        Ok((column(&trace, |s| s.t_s), column(&trace, |s| s.cadence_rpm)))
    };
    let (_, high) = closed_loop(22, 32)?;
    let (t, low) = closed_loop(42, 13)?;
    Ok(Choices {
        control_period_s: period,
        overshoot_22_32_pct: overshoot_pct(&high),
        steady_error_below_42_13_rpm: -steady_error_rpm(&t, &low),
        every_step_shifts_per_min: shifts_per_min(0.0, period)?,
        min_shift_interval_s: DEFAULT_MIN_SHIFT_INTERVAL_S,
        rate_limited_shifts_per_min: shifts_per_min(DEFAULT_MIN_SHIFT_INTERVAL_S, period)?,
    })
}

/// Recomputes every figure and check of the thesis's chapter 4.
pub fn reproduce() -> Result<Reproduction, ScenarioProblem> {
    let (mut figures, mut checks) = (Vec::new(), Vec::new());
    power_curves(&mut figures, &mut checks);
    uncontrolled(&mut figures, &mut checks)?;
    force_control(&mut figures, &mut checks)?;
    shifting(&mut figures, &mut checks)?;
    Ok(Reproduction { figures, checks })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metrics_of_a_known_step_response() {
        let t: Vec<f64> = (0..200).map(|i| f64::from(i) * 0.1).collect();
        let c: Vec<f64> = t.iter().map(|&ti| if ti < 2.0 { 110.0 } else { 96.0 }).collect();
        assert!((overshoot_pct(&c) - 15.0 / 95.0 * 100.0).abs() < 1e-9);
        assert_eq!(settling_s(&t, &c), 2.0);
        assert!((steady_error_rpm(&t, &c) - 1.0).abs() < 1e-9);
    }
}

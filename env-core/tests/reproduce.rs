//! The thesis's chapter 4 recomputed: every check inside its band, but the
//! roadster power point the README explains.

use velogym_core::reproduce::{choices, reproduce};

#[test]
fn every_check_is_in_its_band_but_the_documented_roadster_point() {
    let result = reproduce().expect("the thesis runs are valid scenarios");
    let outside: Vec<_> = result
        .checks
        .iter()
        .filter(|c| !c.pass)
        .map(|c| (c.figure.as_str(), c.quantity.as_str()))
        .collect();
    assert_eq!(outside, vec![("4-3", "roadster at 5 m/s")]);
    for c in &result.checks {
        assert!(c.ours.is_finite(), "{c:?}");
        assert_eq!(c.pass, c.ours >= c.band[0] && c.ours <= c.band[1]);
    }
    assert_eq!(result.figures.len(), 12);
    for f in &result.figures {
        for p in &f.panels {
            for s in &p.series {
                assert_eq!(s.x.len(), s.y.len());
                assert!(s.y.iter().all(|v| v.is_finite()), "{} {}", f.id, s.label);
            }
        }
    }
}

#[test]
fn at_the_default_period_the_loops_overshoot_more_and_the_every_step_shifter_chatters() {
    let c = choices().expect("the thesis runs are valid scenarios");
    let r = reproduce().unwrap();
    let fine = r
        .checks
        .iter()
        .find(|k| k.figure == "4-9, 4-10" && k.quantity == "overshoot")
        .unwrap();
    assert!(c.control_period_s > 0.01);
    assert!(c.overshoot_22_32_pct > fine.ours, "{c:?}");
    assert!(c.steady_error_below_42_13_rpm.is_finite(), "{c:?}");
    assert!(c.min_shift_interval_s > 0.0);
    // the interval caps the rate at one shift per interval
    assert!(
        c.rate_limited_shifts_per_min <= 60.0 / c.min_shift_interval_s,
        "{c:?}"
    );
    assert!(
        c.every_step_shifts_per_min > 4.0 * c.rate_limited_shifts_per_min,
        "{c:?}"
    );
}

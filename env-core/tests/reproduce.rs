//! The thesis's chapter 4 recomputed: every check inside its band, but the
//! roadster power point the README explains.

use velogym_core::reproduce::reproduce;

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

//! Resistive power against speed on a flat road in calm air (thesis 4.1,
//! Figure 4-3): `P = (K_A v² + C_r m g) v` (eq 2-22).

use crate::bike::Preset;
use crate::GRAVITY_MPS2;

/// Resistive power, W, of `preset` with its table rider at each speed (m/s).
pub fn power_curve(preset: Preset, speeds_mps: &[f64]) -> Vec<f64> {
    let data = preset.data();
    let weight_n = (data.bike_mass_kg + data.rider_mass_kg) * GRAVITY_MPS2;
    speeds_mps
        .iter()
        .map(|&v| (data.drag_factor_kg_per_m * v * v + data.rolling_coefficient * weight_n) * v)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The thesis's checks of section 4.1 (`docs/model.md`, "Power curves"). The
    /// roadster is the exception: with C_r = 0.0060 it needs 73 W at 5 m/s,
    /// not the thesis's "just under 100 W" (see the README), and 422 W at
    /// 10 m/s, 6 % under the thesis's 450 W.
    #[test]
    fn curves_pass_through_the_thesis_points() {
        let at = |p, v| power_curve(p, &[v])[0];
        let roadster10 = at(Preset::Roadster, 10.0);
        assert!((420.0..480.0).contains(&roadster10), "{roadster10}");
        let sports10 = at(Preset::Sports, 10.0);
        assert!((255.0..295.0).contains(&sports10), "{sports10}");
        let sports15 = at(Preset::Sports, 15.0);
        assert!((850.0..900.0).contains(&sports15), "{sports15}");
        let racing10 = at(Preset::Racing, 10.0);
        assert!((200.0..215.0).contains(&racing10), "{racing10}");
        let racing15 = at(Preset::Racing, 15.0);
        assert!((630.0..670.0).contains(&racing15), "{racing15}");
    }
}

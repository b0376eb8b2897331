//! Bicycle parameters: mass, aerodynamic drag factor and rolling resistance,
//! with the five presets of the thesis's Table 2-2 (Wilson 2004).
//!
//! The drag factor is `K_A = ½ ρ C_D A` (thesis eq 2-11), in kg/m. A
//! [`BikeSpec`] either gives `K_A` directly or any of `ρ`, `C_D` and `A`; the
//! missing ones come from the preset, whose drag coefficient is derived from
//! its tabulated `K_A` at [`PRESET_AIR_DENSITY_KG_M3`].

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::check::RangeError;

/// Air density at which the presets' drag coefficients are derived from their
/// tabulated `K_A`, kg/m³ (sea level, 15 °C, as in Wilson 2004).
pub const PRESET_AIR_DENSITY_KG_M3: f64 = 1.226;

/// A bicycle of thesis Table 2-2.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// Upright roadster.
    Roadster,
    /// Sports bike (the thesis's shift test).
    #[default]
    Sports,
    /// Racing bike, dropped bars.
    Racing,
    /// Commuting human-powered vehicle (faired recumbent).
    CommutingHpv,
    /// Ultimate human-powered vehicle.
    UltimateHpv,
}

/// The tabulated values of one preset (thesis Table 2-2, converted to SI).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PresetData {
    /// Frontal area `A`, m².
    pub frontal_area_m2: f64,
    /// Mass of the bicycle, kg.
    pub bike_mass_kg: f64,
    /// Mass of the table's rider, kg.
    pub rider_mass_kg: f64,
    /// Drag factor `K_A = ½ ρ C_D A`, kg/m (eq 2-11).
    pub drag_factor_kg_per_m: f64,
    /// Rolling-resistance coefficient `C_r` (not printed in the thesis; chosen
    /// so the power curves pass its section 4.1 checks).
    pub rolling_coefficient: f64,
}

impl Preset {
    /// Every preset, in the order of Table 2-2.
    pub const ALL: [Preset; 5] = [
        Preset::Roadster,
        Preset::Sports,
        Preset::Racing,
        Preset::CommutingHpv,
        Preset::UltimateHpv,
    ];

    /// The snake-case name used in scenario files.
    pub fn name(self) -> &'static str {
        match self {
            Preset::Roadster => "roadster",
            Preset::Sports => "sports",
            Preset::Racing => "racing",
            Preset::CommutingHpv => "commuting_hpv",
            Preset::UltimateHpv => "ultimate_hpv",
        }
    }

    /// The preset's tabulated values.
    pub fn data(self) -> PresetData {
        let (frontal_area_m2, bike_mass_kg, rider_mass_kg, drag_factor_kg_per_m, rolling_coefficient) =
            match self {
                Preset::Roadster => (0.500, 15.0, 77.0, 0.3677, 0.0060),
                Preset::Sports => (0.400, 11.0, 75.0, 0.2451, 0.0045),
                Preset::Racing => (0.330, 9.0, 75.0, 0.1819, 0.0030),
                Preset::CommutingHpv => (0.500, 20.0, 77.0, 0.0608, 0.0045),
                Preset::UltimateHpv => (0.400, 15.0, 75.0, 0.0290, 0.0030),
            };
        PresetData {
            frontal_area_m2,
            bike_mass_kg,
            rider_mass_kg,
            drag_factor_kg_per_m,
            rolling_coefficient,
        }
    }
}

/// A bicycle as written in a scenario: a preset and optional overrides.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BikeSpec {
    /// The preset supplying every value not overridden.
    #[serde(default)]
    pub preset: Preset,
    /// Mass of the bicycle, kg, in (0, 1000] ([`MAX_BIKE_MASS_KG`]: keeps
    /// the weight and every force finite).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_kg: Option<f64>,
    /// Drag factor `K_A`, kg/m, in [0, 2500] ([`MAX_DRAG_FACTOR_KG_PER_M`]:
    /// keeps the drag finite); excludes the three fields below.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drag_factor_kg_per_m: Option<f64>,
    /// Air density `ρ`, kg/m³, in (0, 100] ([`MAX_AIR_DENSITY_KG_M3`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub air_density_kg_m3: Option<f64>,
    /// Drag coefficient `C_D`, in [0, 5] ([`MAX_DRAG_COEFFICIENT`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drag_coefficient: Option<f64>,
    /// Frontal area `A`, m², in [0, 10] ([`MAX_FRONTAL_AREA_M2`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frontal_area_m2: Option<f64>,
    /// Rolling-resistance coefficient `C_r`, in [0, 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rolling_coefficient: Option<f64>,
}

/// A resolved bicycle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bike {
    /// Mass of the bicycle, kg.
    pub mass_kg: f64,
    /// Drag factor `K_A = ½ ρ C_D A`, kg/m (eq 2-11).
    pub drag_factor_kg_per_m: f64,
    /// Rolling-resistance coefficient `C_r` (eq 2-14).
    pub rolling_coefficient: f64,
}

/// An invalid bicycle parameter.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BikeError {
    /// A value outside its allowed range.
    #[error(transparent)]
    OutOfRange(#[from] RangeError),
    /// `drag_factor_kg_per_m` given together with `ρ`, `C_D` or `A`.
    #[error(
        "bike.drag_factor_kg_per_m is given together with bike.{other}: give K_A directly \
         or any of air_density_kg_m3, drag_coefficient, frontal_area_m2, not both"
    )]
    ConflictingDrag {
        /// The conflicting field.
        other: &'static str,
    },
}

/// Largest bicycle mass, kg: a loaded cargo tandem is ~100 kg; 1000 kg keeps
/// the weight `m g` (and every force and work derived from it) far from
/// overflow.
pub const MAX_BIKE_MASS_KG: f64 = 1000.0;
/// Largest drag factor `K_A`, kg/m: a roadster is 0.37; 2500 kg/m is what
/// the largest components give (`½ · 100 · 5 · 10`), and keeps `K_A v²`
/// finite at any reachable speed.
pub const MAX_DRAG_FACTOR_KG_PER_M: f64 = 2500.0;
/// Largest air density, kg/m³: sea level is 1.2; 100 covers any gas (Venus's
/// surface is 65) and keeps `½ ρ C_D A` ≤ 100 · 5 · 10 / 2 finite.
pub const MAX_AIR_DENSITY_KG_M3: f64 = 100.0;
/// Largest drag coefficient `C_D`: a bluff body is about 1.2; 5 is generous.
pub const MAX_DRAG_COEFFICIENT: f64 = 5.0;
/// Largest frontal area, m²: a rider is about 0.4; 10 m² is a sail.
pub const MAX_FRONTAL_AREA_M2: f64 = 10.0;

fn check(field: &'static str, value: f64, ok: bool, allowed: &'static str) -> Result<f64, BikeError> {
    Ok(crate::check::check(field, value, ok, allowed)?)
}

impl BikeSpec {
    /// A spec of just the preset.
    pub fn preset(preset: Preset) -> Self {
        BikeSpec {
            preset,
            ..BikeSpec::default()
        }
    }

    /// Resolves the overrides against the preset, validating every field.
    pub fn build(&self) -> Result<Bike, BikeError> {
        let data = self.preset.data();
        let mass_kg = match self.mass_kg {
            Some(m) => check(
                "bike.mass_kg",
                m,
                m > 0.0 && m <= MAX_BIKE_MASS_KG,
                "(0, 1000] kg",
            )?,
            None => data.bike_mass_kg,
        };
        let rolling_coefficient = match self.rolling_coefficient {
            Some(c) => check("bike.rolling_coefficient", c, (0.0..1.0).contains(&c), "[0, 1)")?,
            None => data.rolling_coefficient,
        };
        let components = [
            ("air_density_kg_m3", self.air_density_kg_m3),
            ("drag_coefficient", self.drag_coefficient),
            ("frontal_area_m2", self.frontal_area_m2),
        ];
        let drag_factor_kg_per_m = match self.drag_factor_kg_per_m {
            Some(k) => {
                if let Some((other, _)) = components.iter().find(|(_, v)| v.is_some()) {
                    return Err(BikeError::ConflictingDrag { other });
                }
                check(
                    "bike.drag_factor_kg_per_m",
                    k,
                    (0.0..=MAX_DRAG_FACTOR_KG_PER_M).contains(&k),
                    "[0, 2500] kg/m",
                )?
            }
            None => {
                let rho = match self.air_density_kg_m3 {
                    Some(r) => check(
                        "bike.air_density_kg_m3",
                        r,
                        r > 0.0 && r <= MAX_AIR_DENSITY_KG_M3,
                        "(0, 100] kg/m^3",
                    )?,
                    None => PRESET_AIR_DENSITY_KG_M3,
                };
                let area = match self.frontal_area_m2 {
                    Some(a) => check(
                        "bike.frontal_area_m2",
                        a,
                        (0.0..=MAX_FRONTAL_AREA_M2).contains(&a),
                        "[0, 10] m^2",
                    )?,
                    None => data.frontal_area_m2,
                };
                let preset_cd =
                    2.0 * data.drag_factor_kg_per_m / (PRESET_AIR_DENSITY_KG_M3 * data.frontal_area_m2);
                let cd = match self.drag_coefficient {
                    Some(c) => check(
                        "bike.drag_coefficient",
                        c,
                        (0.0..=MAX_DRAG_COEFFICIENT).contains(&c),
                        "[0, 5]",
                    )?,
                    None => preset_cd,
                };
                if components.iter().all(|(_, v)| v.is_none()) {
                    data.drag_factor_kg_per_m
                } else {
                    0.5 * rho * cd * area
                }
            }
        };
        Ok(Bike {
            mass_kg,
            drag_factor_kg_per_m,
            rolling_coefficient,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_reproduce_table_2_2() {
        let bike = BikeSpec::preset(Preset::Roadster).build().unwrap();
        assert_eq!(bike.drag_factor_kg_per_m, 0.3677);
        assert_eq!(bike.mass_kg, 15.0);
        assert_eq!(Preset::Racing.data().rider_mass_kg, 75.0);
    }

    #[test]
    fn drag_from_components_matches_eq_2_11() {
        let spec = BikeSpec {
            air_density_kg_m3: Some(1.2),
            drag_coefficient: Some(1.0),
            frontal_area_m2: Some(0.5),
            ..BikeSpec::default()
        };
        let bike = spec.build().unwrap();
        assert!((bike.drag_factor_kg_per_m - 0.3).abs() < 1e-15);
    }

    #[test]
    fn preset_drag_coefficient_recovers_preset_k_a() {
        // Overriding only the density with the preset density keeps K_A.
        let spec = BikeSpec {
            air_density_kg_m3: Some(PRESET_AIR_DENSITY_KG_M3),
            ..BikeSpec::preset(Preset::Sports)
        };
        let k = spec.build().unwrap().drag_factor_kg_per_m;
        assert!((k - 0.2451).abs() < 1e-12);
    }

    #[test]
    fn every_bound_is_enforced_with_field_value_and_range() {
        let cases: [(BikeSpec, &str); 6] = [
            (
                BikeSpec {
                    mass_kg: Some(1e308),
                    ..BikeSpec::default()
                },
                "bike.mass_kg = 1e308 is outside the allowed range (0, 1000] kg",
            ),
            (
                BikeSpec {
                    drag_factor_kg_per_m: Some(2501.0),
                    ..BikeSpec::default()
                },
                "bike.drag_factor_kg_per_m = 2501 is outside the allowed range [0, 2500] kg/m",
            ),
            (
                BikeSpec {
                    air_density_kg_m3: Some(1e20),
                    ..BikeSpec::default()
                },
                "bike.air_density_kg_m3 = 1e20 is outside the allowed range (0, 100] kg/m^3",
            ),
            (
                BikeSpec {
                    drag_coefficient: Some(6.0),
                    ..BikeSpec::default()
                },
                "bike.drag_coefficient = 6 is outside the allowed range [0, 5]",
            ),
            (
                BikeSpec {
                    frontal_area_m2: Some(11.0),
                    ..BikeSpec::default()
                },
                "bike.frontal_area_m2 = 11 is outside the allowed range [0, 10] m^2",
            ),
            (
                BikeSpec {
                    rolling_coefficient: Some(1.0),
                    ..BikeSpec::default()
                },
                "bike.rolling_coefficient = 1 is outside the allowed range [0, 1)",
            ),
        ];
        for (spec, msg) in cases {
            assert_eq!(spec.build().unwrap_err().to_string(), msg);
        }
        let at_the_bounds = BikeSpec {
            mass_kg: Some(MAX_BIKE_MASS_KG),
            air_density_kg_m3: Some(MAX_AIR_DENSITY_KG_M3),
            drag_coefficient: Some(MAX_DRAG_COEFFICIENT),
            frontal_area_m2: Some(MAX_FRONTAL_AREA_M2),
            ..BikeSpec::default()
        };
        assert!(at_the_bounds.build().is_ok());
    }

    #[test]
    fn rejects_bad_values() {
        let spec = BikeSpec {
            mass_kg: Some(-1.0),
            ..BikeSpec::default()
        };
        let err = spec.build().unwrap_err().to_string();
        assert!(err.contains("bike.mass_kg") && err.contains("-1"), "{err}");
        let spec = BikeSpec {
            rolling_coefficient: Some(f64::NAN),
            ..BikeSpec::default()
        };
        assert!(spec.build().is_err());
        let spec = BikeSpec {
            drag_factor_kg_per_m: Some(0.2),
            frontal_area_m2: Some(0.4),
            ..BikeSpec::default()
        };
        assert!(matches!(spec.build(), Err(BikeError::ConflictingDrag { .. })));
    }
}

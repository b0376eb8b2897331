//! Integration tests of `velogym_core::wind`: serde format, validation,
//! determinism, Ornstein–Uhlenbeck statistics and state round trips.

use velogym_core::wind::{Wind, WindError, WindSpec};

#[derive(Debug, serde::Deserialize)]
struct Scenario {
    #[serde(default)]
    wind: WindSpec,
}

fn gusty(sigma: f64, tau: f64) -> WindSpec {
    WindSpec {
        mean_mps: 1.5,
        gust_sigma_mps: sigma,
        gust_tau_s: tau,
        ..WindSpec::default()
    }
}

fn series(wind: &mut Wind, dt: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|_| {
            let v = wind.speed_mps();
            wind.advance(dt);
            v
        })
        .collect()
}

/// Sample mean, standard deviation and lag-1 autocorrelation.
fn stats(xs: &[f64]) -> (f64, f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
    let cov = xs.windows(2).map(|w| (w[0] - mean) * (w[1] - mean)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt(), cov / var)
}

#[test]
fn toml_format() {
    let calm: Scenario = toml::from_str("").unwrap();
    assert_eq!(calm.wind, WindSpec::default());
    let calm: Scenario = toml::from_str("[wind]\n").unwrap();
    assert_eq!(calm.wind, WindSpec::default());
    assert_eq!(
        serde_json::from_str::<WindSpec>("{}").unwrap(),
        WindSpec::default()
    );

    let text = "[wind]\nmean_mps = 2.0\ngust_sigma_mps = 1.5\ngust_tau_s = 3\n\
                drift_sigma_mps = 3.0\ndrift_tau_s = 600\nmax_abs_mps = 25\n";
    let full: Scenario = toml::from_str(text).unwrap();
    assert_eq!(
        full.wind,
        WindSpec {
            mean_mps: 2.0,
            gust_sigma_mps: 1.5,
            gust_tau_s: 3.0,
            drift_sigma_mps: 3.0,
            drift_tau_s: 600.0,
            max_abs_mps: Some(25.0),
        }
    );
    let again: WindSpec = toml::from_str(&toml::to_string(&full.wind).unwrap()).unwrap();
    assert_eq!(again, full.wind);
    let json = serde_json::to_string(&WindSpec::steady(-2.0)).unwrap();
    assert!(!json.contains("max_abs_mps"), "{json}");
    assert_eq!(
        serde_json::from_str::<WindSpec>(&json).unwrap(),
        WindSpec::steady(-2.0)
    );
}

#[test]
fn unknown_keys_are_rejected() {
    let err = toml::from_str::<Scenario>("[wind]\nmean = 2.0\n").unwrap_err();
    assert!(err.to_string().contains("mean"), "{err}");
    let err = serde_json::from_str::<WindSpec>(r#"{"gust_sigma": 1}"#).unwrap_err();
    assert!(err.to_string().contains("gust_sigma"), "{err}");
}

#[test]
fn validation_messages_name_field_value_and_range() {
    let d = WindSpec::default;
    let cases = [
        (
            WindSpec {
                mean_mps: f64::NAN,
                ..d()
            },
            "wind.mean_mps = NaN is outside the allowed range [-100, 100] m/s",
        ),
        (
            WindSpec {
                gust_sigma_mps: -1.0,
                ..d()
            },
            "wind.gust_sigma_mps = -1 is outside the allowed range [0, 50] m/s",
        ),
        (
            WindSpec {
                drift_sigma_mps: f64::INFINITY,
                ..d()
            },
            "wind.drift_sigma_mps = inf is outside the allowed range [0, 50] m/s",
        ),
        (
            WindSpec {
                gust_tau_s: 0.0,
                ..d()
            },
            "wind.gust_tau_s = 0 is outside the allowed range [1e-6, 1e7] s",
        ),
        (
            WindSpec {
                drift_tau_s: f64::NAN,
                ..d()
            },
            "wind.drift_tau_s = NaN is outside the allowed range [1e-6, 1e7] s",
        ),
        (
            WindSpec {
                mean_mps: 5.0,
                max_abs_mps: Some(4.0),
                ..d()
            },
            "wind.max_abs_mps = 4 is outside the allowed range (0, 100] m/s and >= |wind.mean_mps|",
        ),
    ];
    let huge = [
        (
            WindSpec {
                gust_sigma_mps: 1e308,
                ..d()
            },
            "wind.gust_sigma_mps = 1e308 is outside the allowed range [0, 50] m/s",
        ),
        (
            WindSpec {
                mean_mps: 101.0,
                ..d()
            },
            "wind.mean_mps = 101 is outside the allowed range [-100, 100] m/s",
        ),
        (
            WindSpec {
                gust_tau_s: 1e20,
                ..d()
            },
            "wind.gust_tau_s = 1e20 is outside the allowed range [1e-6, 1e7] s",
        ),
        (
            WindSpec {
                max_abs_mps: Some(1000.0),
                ..d()
            },
            "wind.max_abs_mps = 1000 is outside the allowed range (0, 100] m/s and >= |wind.mean_mps|",
        ),
    ];
    for (spec, message) in cases.into_iter().chain(huge) {
        assert_eq!(spec.validate().unwrap_err().to_string(), message);
        let err: WindError = spec.build(0).unwrap_err();
        assert_eq!(err.to_string(), message);
    }
}

#[test]
fn steady_wind_is_exactly_its_mean() {
    for mean in [0.0, 4.0, -2.5] {
        let mut wind = WindSpec::steady(mean).build(42).unwrap();
        let fresh = wind.clone();
        for v in series(&mut wind, 0.01, 10_000) {
            assert_eq!(v, mean);
        }
        assert_eq!(wind, fresh, "a steady wind draws no random numbers");
    }
}

#[test]
fn same_seed_same_sequence_different_seed_different() {
    let spec = WindSpec {
        drift_sigma_mps: 2.0,
        drift_tau_s: 120.0,
        ..gusty(1.0, 2.0)
    };
    let a = series(&mut spec.build(7).unwrap(), 0.01, 5_000);
    let b = series(&mut spec.build(7).unwrap(), 0.01, 5_000);
    let c = series(&mut spec.build(8).unwrap(), 0.01, 5_000);
    assert_eq!(
        a.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        b.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
    );
    assert!(a.iter().zip(&c).all(|(x, y)| x != y));
}

#[test]
fn gusts_have_the_ou_statistics() {
    // σ = 2 m/s, τ = 5 s, dt = 0.1 s: 2·10⁶ samples span 4·10⁴ τ, so the
    // sample mean's standard error is about σ·sqrt(2τ/(N dt)) ≈ 0.014 m/s.
    let (sigma, tau, dt) = (2.0, 5.0, 0.1);
    let xs = series(&mut gusty(sigma, tau).build(2024).unwrap(), dt, 2_000_000);
    let (mean, std, rho) = stats(&xs);
    assert!((mean - 1.5).abs() < 0.07, "mean {mean}");
    assert!((std / sigma - 1.0).abs() < 0.03, "std {std}");
    assert!((rho - (-dt / tau).exp()).abs() < 0.003, "rho {rho}");
}

#[test]
fn large_steps_are_exact_too() {
    // dt = τ: the exact discretization keeps σ and gives ρ = e^{-1}; an Euler
    // step would not.
    let (sigma, tau) = (1.0, 4.0);
    let xs = series(&mut gusty(sigma, tau).build(11).unwrap(), tau, 400_000);
    let (mean, std, rho) = stats(&xs);
    assert!((mean - 1.5).abs() < 0.01, "mean {mean}");
    assert!((std / sigma - 1.0).abs() < 0.01, "std {std}");
    assert!((rho - (-1.0f64).exp()).abs() < 0.01, "rho {rho}");
}

#[test]
fn drift_starts_stationary_and_varies_head_to_tail() {
    // The initial drift is a stationary draw: across seeds its std is σ.
    let spec = WindSpec {
        drift_sigma_mps: 3.0,
        drift_tau_s: 600.0,
        ..WindSpec::default()
    };
    let starts: Vec<f64> = (0..20_000)
        .map(|seed| spec.build(seed).unwrap().drift_mps())
        .collect();
    let (mean, std, _) = stats(&starts);
    assert!(mean.abs() < 0.1, "mean {mean}");
    assert!((std / 3.0 - 1.0).abs() < 0.03, "std {std}");
    // Over a long ride the wind changes sign.
    let xs = series(&mut spec.build(3).unwrap(), 1.0, 100_000);
    assert!(xs.iter().any(|&v| v > 1.0) && xs.iter().any(|&v| v < -1.0));
}

#[test]
fn state_round_trips_continue_bit_identically() {
    let spec = WindSpec {
        drift_sigma_mps: 1.0,
        max_abs_mps: Some(30.0),
        ..gusty(1.0, 3.0)
    };
    let mut wind = spec.build(99).unwrap();
    series(&mut wind, 0.01, 1234);
    let json = serde_json::to_string(&wind).unwrap();
    let mut restored: Wind = serde_json::from_str(&json).unwrap();
    let mut cloned = wind.clone();
    assert_eq!(restored, wind);
    let original = series(&mut wind, 0.01, 1000);
    assert_eq!(series(&mut restored, 0.01, 1000), original);
    assert_eq!(series(&mut cloned, 0.01, 1000), original);
    assert_eq!(restored.spec(), &spec);
}

#[test]
fn tampered_state_is_rejected() {
    let wind = WindSpec::steady(1.0).build(1).unwrap();
    let mut value = serde_json::to_value(&wind).unwrap();
    value["gust_mps"] = serde_json::json!(0.5);
    let err = serde_json::from_value::<Wind>(value).unwrap_err();
    assert!(
        err.to_string().contains("wind.gust_mps = 0.5 is outside"),
        "{err}"
    );
    let mut value = serde_json::to_value(&wind).unwrap();
    value["spec"]["gust_tau_s"] = serde_json::json!(-1.0);
    let err = serde_json::from_value::<Wind>(value).unwrap_err();
    assert!(
        err.to_string().contains("wind.gust_tau_s = -1 is outside"),
        "{err}"
    );
}

//! Scenario files: parsing, defaults, and an error for every kind of bad field.

use std::io::Write;

use velogym_core::scenario::{Format, Scenario};

/// Writes `text` to a `.toml` file and returns the error message of loading and running it.
fn toml_error(text: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::File::create(&path)
        .unwrap()
        .write_all(text.as_bytes())
        .unwrap();
    let result = Scenario::load(&path).and_then(|loaded| loaded.run());
    let message = result.expect_err(&format!("accepted:\n{text}")).to_string();
    assert!(message.contains("bad.toml"), "no file name in {message:?}");
    message
}

fn assert_names(text: &str, needles: &[&str]) {
    let message = toml_error(text);
    for needle in needles {
        assert!(message.contains(needle), "{needle:?} not in {message:?}");
    }
}

#[test]
fn defaults_are_the_thesis_setup() {
    let s = Scenario::parse("", Format::Toml).unwrap();
    assert_eq!(s, Scenario::default());
    let trace = s.run(None).unwrap();
    assert_eq!(trace.samples.len(), 601);
    assert_eq!(trace.samples[0].rear_teeth, 13);
    assert_eq!(trace.samples[0].front_teeth, 42);
}

#[test]
fn toml_and_json_share_one_schema() {
    let toml_text = r#"
        duration_s = 5
        initial_speed_mps = 3
        [bike]
        preset = "racing"
        drag_coefficient = 0.8
        [drivetrain]
        front_teeth = 22
        gear = 1
        [course]
        kind = "ramp"
        grade = 0.05
        start_s = 1
        rate_per_s = 0.5
        [force]
        kind = "schedule"
        table = [[0, 0.2], [2, 0.8]]
        [shift]
        kind = "schedule"
        table = [[3, 4]]
    "#;
    let json_text = r#"{
        "duration_s": 5, "initial_speed_mps": 3,
        "bike": {"preset": "racing", "drag_coefficient": 0.8},
        "drivetrain": {"front_teeth": 22, "gear": 1},
        "course": {"kind": "ramp", "grade": 0.05, "start_s": 1, "rate_per_s": 0.5},
        "force": {"kind": "schedule", "table": [[0, 0.2], [2, 0.8]]},
        "shift": {"kind": "schedule", "table": [[3, 4]]}
    }"#;
    let a = Scenario::parse(toml_text, Format::Toml).unwrap();
    let b = Scenario::parse(json_text, Format::Json).unwrap();
    assert_eq!(a, b);
    let trace = a.run(None).unwrap();
    assert_eq!(trace.samples[29].gear, 1);
    assert_eq!(trace.samples[30].gear, 4);
    assert_eq!(trace.samples[19].force_fraction, 0.2);
    assert_eq!(trace.samples[20].force_fraction, 0.8);
}

#[test]
fn unknown_keys_are_errors_at_every_level() {
    assert_names("speed = 3", &["unknown field", "speed"]);
    assert_names(
        "[bike]\npreset = \"sports\"\nweight = 3",
        &["unknown field", "weight"],
    );
    assert_names("[drivetrain]\nteeth = 3", &["unknown field", "teeth"]);
    assert_names(
        "[course]\nkind = \"constant\"\ngrade = 0.1\nlength = 3",
        &["unknown field", "length"],
    );
    assert_names("[wind]\nspeed = 3", &["unknown field", "speed"]);
    assert_names(
        "[force]\nkind = \"constant\"\nfraction = 0.5\nextra = 1",
        &["unknown field", "extra"],
    );
    assert_names("[bike]\npreset = \"tandem\"", &["tandem"]);
}

#[test]
fn every_invalid_value_names_field_value_and_range() {
    assert_names("[rider]\nmass_kg = -70", &["rider.mass_kg", "-70", "(0, 500]"]);
    assert_names("[bike]\nmass_kg = 0", &["bike.mass_kg", "= 0"]);
    assert_names(
        "[bike]\nrolling_coefficient = nan",
        &["bike.rolling_coefficient", "NaN"],
    );
    assert_names(
        "[drivetrain]\nwheel_radius_m = 0",
        &["drivetrain.wheel_radius_m", "= 0", "(0.05, 2] m"],
    );
    assert_names(
        "[drivetrain]\nefficiency = 1.2",
        &["drivetrain.efficiency", "1.2", "(0, 1]"],
    );
    assert_names("[drivetrain]\ncassette = []", &["drivetrain.cassette", "empty"]);
    assert_names("[drivetrain]\ngear = 9", &["drivetrain.gear", "9", "1..=8"]);
    assert_names("[drivetrain]\nfront_teeth = 53", &["front_teeth", "53"]);
    assert_names(
        "[force]\nkind = \"constant\"\nfraction = 1.5",
        &["force.fraction", "1.5", "[0, 1]"],
    );
    assert_names(
        "[shift]\nkind = \"schedule\"\ntable = [[0, 0]]",
        &["shift.table[0][1]", "1..=8"],
    );
    assert_names("duration_s = -1", &["duration_s", "-1"]);
    assert_names("duration_s = inf", &["duration_s", "inf"]);
    assert_names("initial_speed_mps = -2", &["initial_speed_mps", "-2"]);
    assert_names(
        "[sim]\nphysics_step_s = 0.03",
        &["control_period_s", "physics_step_s"],
    );
    assert_names("[sim]\nphysics_step_s = 0", &["physics_step_s", "= 0"]);
    assert_names(
        "[course]\nkind = \"constant\"\ngrade = nan",
        &["course", "grade", "NaN"],
    );
    assert_names(
        "[course]\nkind = \"gpx\"\npath = \"missing.gpx\"",
        &["missing.gpx"],
    );
    assert_names("[wind]\ngust_sigma_mps = -1", &["wind.gust_sigma_mps", "-1"]);
}

#[test]
fn unreadable_and_misnamed_files_are_errors() {
    let missing = Scenario::load(std::path::Path::new("/nonexistent/ride.toml")).unwrap_err();
    assert!(missing.to_string().contains("/nonexistent/ride.toml"));
    let dir = tempfile::tempdir().unwrap();
    let yaml = dir.path().join("ride.yaml");
    std::fs::write(&yaml, "a: 1").unwrap();
    assert!(Scenario::load(&yaml)
        .unwrap_err()
        .to_string()
        .contains(".toml or .json"));
}

#[test]
fn gpx_paths_resolve_against_the_scenario_folder() {
    let dir = tempfile::tempdir().unwrap();
    let gpx = r#"<?xml version="1.0"?>
<gpx version="1.1" creator="test" xmlns="http://www.topografix.com/GPX/1/1">
  <trk><trkseg>
    <trkpt lat="45.0000" lon="7.0000"><ele>100</ele></trkpt>
    <trkpt lat="45.0010" lon="7.0000"><ele>105</ele></trkpt>
    <trkpt lat="45.0020" lon="7.0000"><ele>112</ele></trkpt>
    <trkpt lat="45.0030" lon="7.0000"><ele>110</ele></trkpt>
  </trkseg></trk>
</gpx>"#;
    std::fs::write(dir.path().join("climb.gpx"), gpx).unwrap();
    let path = dir.path().join("ride.toml");
    std::fs::write(
        &path,
        "duration_s = 10\n[course]\nkind = \"gpx\"\npath = \"climb.gpx\"\nsmoothing_m = 0\n",
    )
    .unwrap();
    let trace = Scenario::load(&path).unwrap().run().unwrap();
    assert!(trace.samples.iter().any(|s| s.grade > 0.0));
}

#[test]
fn values_that_would_overflow_the_ride_are_refused_with_short_numbers() {
    assert_names(
        "[bike]\nmass_kg = 1e308",
        &["bike.mass_kg = 1e308 is outside the allowed range (0, 1000] kg"],
    );
    assert_names(
        "[wind]\ngust_sigma_mps = 1e308",
        &["wind.gust_sigma_mps = 1e308 is outside the allowed range [0, 50] m/s"],
    );
    assert_names(
        "[drivetrain]\nwheel_radius_m = 1e-300",
        &["drivetrain.wheel_radius_m = 1e-300"],
    );
    assert_names("duration_s = 1e300", &["duration_s = 1e300 is outside"]);
}

#[test]
fn a_trace_above_the_budget_is_refused_before_allocating() {
    let message = toml_error(
        "duration_s = 86400\n[sim]\ncontrol_period_s = 1e-5\nphysics_step_s = 1e-5\nwind_step_s = 1e-5",
    );
    assert!(
        message.contains("duration_s = 86400 needs an estimated")
            && message.contains("above the limit of 4294967296 bytes (4.0 GiB)"),
        "{message}"
    );
    let steps = (86400.0f64 / 1e-5).round() as usize;
    assert!(Scenario::trace_bytes(steps) > velogym_core::scenario::MAX_TRACE_BYTES);
    // Just below the budget is accepted (not run here): the budget is the only limit.
    let ok = Scenario::parse("duration_s = 86400", Format::Toml).unwrap();
    assert!(ok.steps().is_ok());
}

/// A bad type inside each variant of the internally tagged sections is
/// reported at the field (`course.grade: invalid type …`), in TOML and JSON.
#[test]
fn type_errors_in_tagged_sections_name_the_field() {
    let cases: [(&str, &str, &str, &str); 12] = [
        (
            "course",
            "constant",
            "grade = \"steep\"",
            "course.grade: invalid type: string \"steep\", expected f64",
        ),
        (
            "course",
            "ramp",
            "grade = 0.05\nstart_s = \"soon\"\nrate_per_s = 1",
            "course.start_s: invalid type: string",
        ),
        (
            "course",
            "ramp",
            "grade = 0.05\nstart_s = 1\nrate_per_s = true",
            "course.rate_per_s: invalid type: boolean",
        ),
        (
            "course",
            "profile",
            "points = [[0, 0], [10, \"x\"]]",
            "course.points: invalid type: string \"x\"",
        ),
        (
            "course",
            "gpx",
            "path = \"a.gpx\"\nsmoothing_m = \"wide\"",
            "course.smoothing_m: invalid type: string",
        ),
        (
            "force",
            "constant",
            "fraction = \"half\"",
            "force.fraction: invalid type: string \"half\", expected f64",
        ),
        (
            "force",
            "schedule",
            "table = [[0, 0.5]]\ninterpolation = 3",
            "force.interpolation: invalid type: integer",
        ),
        (
            "force",
            "fuzzy",
            "initial_fraction = [1]",
            "force.initial_fraction: invalid type: sequence",
        ),
        (
            "shift",
            "schedule",
            "table = [[0, 1.5]]",
            "shift.table: invalid type: floating point",
        ),
        (
            "shift",
            "fuzzy",
            "min_shift_interval_s = \"1s\"",
            "shift.min_shift_interval_s: invalid type: string",
        ),
        (
            "shift",
            "fuzzy",
            "preferred_cadence_rpm = 90\nfis = 5",
            "shift.fis: invalid type: integer",
        ),
        (
            "force",
            "fuzzy",
            "preferred_cadence_rpm = {}",
            "force.preferred_cadence_rpm: invalid type: map",
        ),
    ];
    for (section, kind, body, expected) in cases {
        let text = format!("[{section}]\nkind = \"{kind}\"\n{body}\n");
        let message = toml_error(&text);
        assert!(message.contains(expected), "{expected:?} not in {message:?}");
        // The same section as JSON.
        let table: toml::Table = toml::from_str(&text).unwrap();
        let json = serde_json::to_string(&table).unwrap();
        let message = Scenario::parse(&json, Format::Json).unwrap_err().to_string();
        assert!(
            message.contains(expected),
            "JSON: {expected:?} not in {message:?}"
        );
    }
    // A bad type of the tag itself names the tag.
    let message = toml_error("[course]\nkind = 5\ngrade = 0.1");
    assert!(message.contains("course.kind: invalid type"), "{message:?}");
    // Unknown and missing fields and variants keep serde's message.
    assert_names(
        "[course]\nkind = \"ramp\"\ngrade = 0.1",
        &["missing field", "start_s"],
    );
    assert_names("[shift]\nkind = \"sometimes\"", &["unknown variant", "sometimes"]);
}

//! Integration tests of `velogym_core::course`: serde formats, validation
//! messages, GPX loading and profile invariants.

use std::io::Write;
use std::path::{Path, PathBuf};

use proptest::prelude::*;
use velogym_core::course::{Course, CourseError, CourseSpec, DEFAULT_GPX_SMOOTHING_M};

/// `[course]` tables as a scenario file has them.
#[derive(Debug, serde::Deserialize)]
struct Scenario {
    course: CourseSpec,
}

fn from_toml(text: &str) -> Result<CourseSpec, toml::de::Error> {
    toml::from_str::<Scenario>(text).map(|s| s.course)
}

#[test]
fn toml_examples_of_every_kind() {
    let constant = from_toml("[course]\nkind = \"constant\"\ngrade = 0.05\n").unwrap();
    assert_eq!(constant, CourseSpec::Constant { grade: 0.05 });

    let ramp =
        from_toml("[course]\nkind = \"ramp\"\ngrade = 0.05\nstart_s = 10\nrate_per_s = 0.5\n").unwrap();
    assert_eq!(
        ramp,
        CourseSpec::Ramp {
            grade: 0.05,
            start_s: 10.0,
            rate_per_s: 0.5
        }
    );

    let profile =
        from_toml("[course]\nkind = \"profile\"\npoints = [[0, 100], [500, 112.5], [900, 104]]\n").unwrap();
    assert_eq!(
        profile,
        CourseSpec::Profile {
            points: vec![[0.0, 100.0], [500.0, 112.5], [900.0, 104.0]]
        }
    );

    let gpx = from_toml("[course]\nkind = \"gpx\"\npath = \"rides/alpe.gpx\"\n").unwrap();
    assert_eq!(
        gpx,
        CourseSpec::Gpx {
            path: PathBuf::from("rides/alpe.gpx"),
            smoothing_m: DEFAULT_GPX_SMOOTHING_M
        }
    );
    let gpx = from_toml("[course]\nkind = \"gpx\"\npath = \"a.gpx\"\nsmoothing_m = 0\n").unwrap();
    assert_eq!(
        gpx,
        CourseSpec::Gpx {
            path: PathBuf::from("a.gpx"),
            smoothing_m: 0.0
        }
    );
}

#[test]
fn json_round_trip_of_every_kind() {
    let specs = [
        CourseSpec::default(),
        CourseSpec::Constant { grade: -0.03 },
        CourseSpec::Ramp {
            grade: 0.05,
            start_s: 10.0,
            rate_per_s: 0.25,
        },
        CourseSpec::Profile {
            points: vec![[0.0, 1.0], [10.0, 1.5]],
        },
        CourseSpec::Gpx {
            path: PathBuf::from("x.gpx"),
            smoothing_m: 20.0,
        },
    ];
    for spec in specs {
        let json = serde_json::to_string(&spec).unwrap();
        assert_eq!(serde_json::from_str::<CourseSpec>(&json).unwrap(), spec, "{json}");
        let toml_text = toml::to_string(&spec).unwrap();
        assert_eq!(
            toml::from_str::<CourseSpec>(&toml_text).unwrap(),
            spec,
            "{toml_text}"
        );
    }
    assert_eq!(
        serde_json::to_string(&CourseSpec::Constant { grade: 0.05 }).unwrap(),
        r#"{"kind":"constant","grade":0.05}"#
    );
}

#[test]
fn unknown_keys_are_rejected_in_every_variant() {
    let tables = [
        "kind = \"constant\"\ngrade = 0.05",
        "kind = \"ramp\"\ngrade = 0.05\nstart_s = 10\nrate_per_s = 0.5",
        "kind = \"profile\"\npoints = [[0, 0], [10, 1]]",
        "kind = \"gpx\"\npath = \"a.gpx\"",
    ];
    for table in tables {
        // Accepted as is...
        let text = format!("[course]\n{table}\n");
        from_toml(&text).unwrap_or_else(|e| panic!("{text}: {e}"));
        // ...rejected with a typo'd extra key, naming it.
        let text = format!("[course]\n{table}\ngrde = 0.1\n");
        let err = from_toml(&text).expect_err(&text).to_string();
        assert!(err.contains("grde"), "{err}");

        let value: toml::Table = toml::from_str(table).unwrap();
        let mut json = serde_json::to_value(&value).unwrap();
        serde_json::from_value::<CourseSpec>(json.clone()).unwrap();
        json["grde"] = serde_json::json!(0.1);
        let err = serde_json::from_value::<CourseSpec>(json)
            .expect_err(table)
            .to_string();
        assert!(err.contains("grde"), "{err}");
    }
    let err = serde_json::from_str::<CourseSpec>(r#"{"kind":"spiral","grade":1}"#).unwrap_err();
    assert!(err.to_string().contains("spiral"), "{err}");
    let err = serde_json::from_str::<CourseSpec>(r#"{"kind":"ramp","grade":1}"#).unwrap_err();
    assert!(err.to_string().contains("start_s"), "{err}");
}

#[test]
fn validation_messages_name_field_value_and_range() {
    let cases: Vec<(CourseSpec, &str)> = vec![
        (
            CourseSpec::Constant { grade: f64::NAN },
            "course.grade = NaN is outside the allowed range [-100, 100]",
        ),
        (
            CourseSpec::Constant { grade: 101.0 },
            "course.grade = 101 is outside the allowed range [-100, 100]",
        ),
        (
            CourseSpec::Ramp {
                grade: 0.05,
                start_s: f64::INFINITY,
                rate_per_s: 1.0,
            },
            "course.start_s = inf is outside the allowed range [-1e9, 1e9] s",
        ),
        (
            CourseSpec::Ramp {
                grade: 0.05,
                start_s: 1.0,
                rate_per_s: -1.0,
            },
            "course.rate_per_s = -1 is outside the allowed range (0, 1e9] 1/s",
        ),
        (
            CourseSpec::Profile {
                points: vec![[0.0, 0.0], [5.0, 0.0], [12.0, 0.0], [10.0, 0.0]],
            },
            "course.points[3]: distance 10 must be greater than the previous 12",
        ),
        (
            CourseSpec::Profile {
                points: vec![[0.0, 0.0], [5.0, 0.0], [10.0, 5.0]],
            },
            "course.points[2]: elevation change 5 m over 5 m of road is too steep; \
             allowed: |elevation change| < distance change",
        ),
        (
            CourseSpec::Profile {
                points: vec![[0.0, 0.0], [5.0, f64::NAN]],
            },
            "course.points[1].elevation = NaN is outside the allowed range [-1e9, 1e9] m",
        ),
        (
            CourseSpec::Profile {
                points: vec![[0.0, 0.0], [2e9, 0.0]],
            },
            "course.points[1].distance = 2000000000 is outside the allowed range (0, 1e9] m",
        ),
        (
            CourseSpec::Profile {
                points: vec![[-1.0, 0.0], [5.0, 0.0]],
            },
            "course.points[0].distance = -1 is outside the allowed range \
             0 m (a profile starts at distance 0)",
        ),
        (
            CourseSpec::Profile { points: vec![] },
            "course.points: 0 point(s); allowed: at least 2",
        ),
        (
            CourseSpec::Gpx {
                path: "a.gpx".into(),
                smoothing_m: f64::NAN,
            },
            "course.smoothing_m = NaN is outside the allowed range [0, 1e9] m",
        ),
    ];
    for (spec, message) in cases {
        assert_eq!(spec.validate().unwrap_err().to_string(), message);
        assert_eq!(spec.build(None).unwrap_err().to_string(), message);
    }
}

#[test]
fn built_courses_serialize_as_specs_and_round_trip() {
    let courses = [
        Course::default(),
        Course::constant(0.07).unwrap(),
        Course::ramp(0.05, 10.0, 0.5).unwrap(),
        Course::from_profile(&[(0.0, 3.0), (100.0, 7.1), (250.0, 1.0 / 3.0)]).unwrap(),
    ];
    for course in courses {
        let json = serde_json::to_string(&course).unwrap();
        let back: Course = serde_json::from_str(&json).unwrap();
        assert_eq!(back, course);
        let spec: CourseSpec = serde_json::from_str(&json).unwrap();
        assert_eq!(spec, course.to_spec());
        assert_eq!(spec.build(None).unwrap(), course);
    }
    let err = serde_json::from_str::<Course>(r#"{"kind":"gpx","path":"a.gpx"}"#).unwrap_err();
    assert!(
        err.to_string().contains("\"gpx\" cannot be deserialized"),
        "{err}"
    );
    let err = serde_json::from_str::<Course>(r#"{"kind":"profile","points":[[0,0],[0,1]]}"#).unwrap_err();
    assert!(err.to_string().contains("course.points[1]: distance 0"), "{err}");
}

#[test]
fn slope_work_equals_elevation_gain_on_a_profile() {
    let points = [(0.0, 100.0), (400.0, 130.0), (700.0, 129.0), (1000.0, 80.0)];
    let course = Course::from_profile(&points).unwrap();
    assert_eq!(course.length_m(), Some(1000.0));
    let mut climbed = 0.0;
    for pair in points.windows(2) {
        let ((d0, h0), (d1, h1)) = (pair[0], pair[1]);
        let g = course.grade(0.5 * (d0 + d1), 0.0);
        let sine = g / (1.0 + g * g).sqrt(); // as the dynamics compute sin(atan g)
        assert!((sine - (h1 - h0) / (d1 - d0)).abs() < 1e-15);
        climbed += sine * (d1 - d0);
    }
    assert!((climbed - (80.0 - 100.0)).abs() < 1e-12);
    assert_eq!(course.grade(-1.0, 0.0), 0.0);
    assert_eq!(course.grade(1000.0, 0.0), 0.0);
    assert_eq!(course.elevation_m(2000.0), Some(80.0));
    assert_eq!(course.elevation_m(550.0), Some(129.5));
}

// ---------------------------------------------------------------- GPX ----

/// One metre of latitude in degrees on the haversine sphere.
const DEG_PER_M: f64 = 180.0 / (std::f64::consts::PI * 6_371_008.8);

fn trkpt(north_m: f64, ele: Option<f64>) -> String {
    let lat = 45.0 + north_m * DEG_PER_M;
    match ele {
        Some(e) => format!("<trkpt lat=\"{lat}\" lon=\"7.0\"><ele>{e}</ele></trkpt>"),
        None => format!("<trkpt lat=\"{lat}\" lon=\"7.0\"></trkpt>"),
    }
}

fn gpx_document(body: &str) -> String {
    format!(
        "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n\
         <gpx version=\"1.1\" creator=\"velogym tests\" xmlns=\"http://www.topografix.com/GPX/1/1\">\n\
         {body}\n</gpx>\n"
    )
}

fn write_file(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    let mut file = std::fs::File::create(&path).unwrap();
    file.write_all(text.as_bytes()).unwrap();
    path
}

fn gpx_spec(path: impl Into<PathBuf>, smoothing_m: f64) -> CourseSpec {
    CourseSpec::Gpx {
        path: path.into(),
        smoothing_m,
    }
}

#[test]
fn gpx_with_elevations_loads_as_a_road_distance_profile() {
    let dir = tempfile::tempdir().unwrap();
    // Two tracks, the first with two segments, and a duplicate point.
    let body = format!(
        "<trk><trkseg>{}{}</trkseg><trkseg>{}{}</trkseg></trk><trk><trkseg>{}</trkseg></trk>",
        trkpt(0.0, Some(100.0)),
        trkpt(300.0, Some(115.0)),
        trkpt(300.0, Some(115.0)),
        trkpt(600.0, Some(115.0)),
        trkpt(1000.0, Some(95.0)),
    );
    write_file(dir.path(), "ride.gpx", &gpx_document(&body));

    // Relative path resolved against base_dir, no smoothing.
    let course = gpx_spec("ride.gpx", 0.0).build(Some(dir.path())).unwrap();
    let road = [
        0.0,
        300.0f64.hypot(15.0),
        300.0f64.hypot(15.0) + 300.0,
        300.0f64.hypot(15.0) + 300.0 + 400.0f64.hypot(20.0),
    ];
    let CourseSpec::Profile { points } = course.to_spec() else {
        panic!("a GPX course is a profile");
    };
    assert_eq!(points.len(), 4, "the duplicate point is dropped");
    for (point, (d, h)) in points.iter().zip(road.iter().zip([100.0, 115.0, 115.0, 95.0])) {
        assert!((point[0] - d).abs() < 1e-6, "{point:?} vs {d}");
        assert!((point[1] - h).abs() < 1e-9, "{point:?} vs {h}");
    }
    let length = course.length_m().unwrap();
    assert!((length - road[3]).abs() < 1e-6);
    let g = course.grade(100.0, 0.0);
    assert!((g - 15.0 / 300.0).abs() < 1e-6, "{g}");
    assert_eq!(course.grade(road[1] + 1.0, 0.0), 0.0);
    assert_eq!(course.elevation_m(length + 1.0), Some(95.0));

    // Smoothing keeps the ends and flattens the summit.
    let smooth = gpx_spec(dir.path().join("ride.gpx"), 200.0).build(None).unwrap();
    assert_eq!(smooth.elevation_m(0.0), Some(100.0));
    assert_eq!(smooth.elevation_m(1e9), Some(95.0));
    let summit = smooth.elevation_m(300.0f64.hypot(15.0)).unwrap();
    assert!(summit < 115.0 && summit > 100.0, "{summit}");
}

#[test]
fn gpx_routes_are_used_when_there_are_no_tracks() {
    let dir = tempfile::tempdir().unwrap();
    let rtept = |north_m: f64, ele: f64| {
        format!(
            "<rtept lat=\"{}\" lon=\"7.0\"><ele>{ele}</ele></rtept>",
            45.0 + north_m * DEG_PER_M
        )
    };
    let body = format!("<rte>{}{}</rte>", rtept(0.0, 10.0), rtept(100.0, 12.0));
    let path = write_file(dir.path(), "route.gpx", &gpx_document(&body));
    let course = gpx_spec(&path, 0.0).build(None).unwrap();
    assert!((course.length_m().unwrap() - 100.0f64.hypot(2.0)).abs() < 1e-6);
}

#[test]
fn gpx_without_elevation_names_the_file_and_point() {
    let dir = tempfile::tempdir().unwrap();
    let body = format!(
        "<trk><trkseg>{}{}{}</trkseg></trk>",
        trkpt(0.0, Some(1.0)),
        trkpt(10.0, Some(1.0)),
        trkpt(20.0, None)
    );
    let path = write_file(dir.path(), "flat.gpx", &gpx_document(&body));
    let err = gpx_spec(&path, 50.0).build(None).unwrap_err();
    assert!(
        matches!(err, CourseError::GpxNoElevation { index: 2, .. }),
        "{err:?}"
    );
    let message = err.to_string();
    assert!(message.contains("flat.gpx") && message.contains("no elevation at point 2"));
}

#[test]
fn gpx_file_errors() {
    let dir = tempfile::tempdir().unwrap();

    let missing = dir.path().join("missing.gpx");
    let err = gpx_spec(&missing, 50.0).build(None).unwrap_err();
    assert!(matches!(err, CourseError::GpxRead { .. }));
    assert!(err.to_string().contains("missing.gpx"), "{err}");

    let garbage = write_file(dir.path(), "garbage.gpx", "<gpx version=\"1.1\"><trk><trkseg>");
    let err = gpx_spec(&garbage, 50.0).build(None).unwrap_err();
    assert!(matches!(err, CourseError::GpxParse { .. }), "{err:?}");
    assert!(err.to_string().contains("garbage.gpx"), "{err}");

    let single = format!(
        "<trk><trkseg>{}{}</trkseg></trk>",
        trkpt(5.0, Some(1.0)),
        trkpt(5.0, Some(2.0))
    );
    let single = write_file(dir.path(), "single.gpx", &gpx_document(&single));
    let err = gpx_spec(&single, 50.0).build(None).unwrap_err();
    assert!(
        matches!(err, CourseError::TooFewPoints { count: 1, .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains("single.gpx"), "{err}");

    let empty = write_file(dir.path(), "empty.gpx", &gpx_document(""));
    let err = gpx_spec(&empty, 50.0).build(None).unwrap_err();
    assert!(
        matches!(err, CourseError::TooFewPoints { count: 0, .. }),
        "{err:?}"
    );

    let err = gpx_spec(&empty, -1.0).build(None).unwrap_err();
    assert!(
        err.to_string().starts_with("course.smoothing_m = -1 is outside"),
        "{err}"
    );
}

// ---------------------------------------------------------- proptest ----

/// Random valid profiles: 2..40 points, steps of 0.5..500 m, slopes below
/// 0.9 in sine.
fn profiles() -> impl Strategy<Value = Vec<(f64, f64)>> {
    (
        -500.0..3000.0f64,
        prop::collection::vec((0.5..500.0f64, -0.9..0.9f64), 1..40),
    )
        .prop_map(|(h0, steps)| {
            let mut points = vec![(0.0, h0)];
            for (dd, sine) in steps {
                let &(d, h) = points.last().unwrap();
                points.push((d + dd, h + sine * dd));
            }
            points
        })
}

proptest! {
    #[test]
    fn profile_grade_is_finite_and_elevation_integrates_the_sine(
        points in profiles(),
        fractions in prop::collection::vec(-0.1..1.1f64, 1..20),
    ) {
        let course = Course::from_profile(&points).unwrap();
        let length = course.length_m().unwrap();
        prop_assert_eq!(length, points.last().unwrap().0);
        for f in fractions {
            let d = f * length;
            let g = course.grade(d, 0.0);
            prop_assert!(g.is_finite());
            // ∫_0^d sin(atan(grade)) ds, exact for a piecewise-constant grade:
            // one midpoint sample per piece between consecutive breakpoints.
            let mut breaks: Vec<f64> = points.iter().map(|p| p.0).filter(|&x| x < d).collect();
            breaks.push(d.max(0.0));
            let mut integral = 0.0;
            for pair in breaks.windows(2) {
                let g = course.grade(0.5 * (pair[0] + pair[1]), 0.0);
                integral += g / (1.0 + g * g).sqrt() * (pair[1] - pair[0]);
            }
            let expected = course.elevation_m(d).unwrap() - points[0].1;
            prop_assert!((integral - expected).abs() < 1e-9 * (1.0 + length), "{integral} vs {expected}");
        }
    }

    #[test]
    fn profile_round_trips_through_its_spec(points in profiles()) {
        let course = Course::from_profile(&points).unwrap();
        let spec = course.to_spec();
        prop_assert_eq!(spec.build(None).unwrap(), course.clone());
        // TOML parses floats with the standard library, which rounds correctly.
        let text = toml::to_string(&course).unwrap();
        prop_assert_eq!(toml::from_str::<Course>(&text).unwrap(), course);
    }
}

/// serde_json's default float parser may be one ulp off; its `float_roundtrip`
/// feature makes JSON round trips of courses (and winds) bit-exact.
#[test]
fn json_round_trip_is_bit_exact() {
    let course = Course::from_profile(&[
        (0.0, 0.0),
        (229.77877702780535, -19.011447908357223),
        (230.27877702780535, -18.796640879885945),
    ])
    .unwrap();
    let json = serde_json::to_string(&course).unwrap();
    assert_eq!(serde_json::from_str::<Course>(&json).unwrap(), course);
}

proptest! {
    /// The walking look-up of the observation's look-ahead gives the grade
    /// of the binary search, from any hint, before, on and beyond the points.
    #[test]
    fn grade_from_any_hint_is_the_grade(
        steps in prop::collection::vec((0.5f64..80.0, -0.2f64..0.2), 1..40),
        probes in prop::collection::vec(-50.0f64..2000.0, 1..30),
        hint in 0usize..50,
    ) {
        let mut points = vec![[0.0, 0.0]];
        for (run, rise) in steps {
            let [d, h] = points[points.len() - 1];
            points.push([d + run, h + rise * run]);
        }
        let on_points: Vec<f64> = points.iter().map(|p| p[0]).collect();
        let course = CourseSpec::Profile { points }.build(None).unwrap();
        let mut walking = hint;
        for d in probes.into_iter().chain(on_points).chain([f64::NAN, f64::INFINITY]) {
            let (want, got) = (course.grade(d, 0.0), course.grade_from(d, 0.0, &mut walking));
            prop_assert!(want.to_bits() == got.to_bits(), "at {d}: {got} vs {want}");
        }
    }
}

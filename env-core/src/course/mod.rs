//! Courses: the road grade a rider meets, by time or by distance.
//!
//! The thesis (section 3.1.3, Figures 3-3..3-5) feeds the slope subsystem
//! either a constant hill angle, entered as a grade, or that grade times a
//! ramp multiplier `clamp(rate · (t − start), 0, 1)`, so the bike can come up
//! to speed on the flat before the hill is applied. Its future work
//! (section 5.4) asks for course elevation data; this module adds elevation
//! profiles and GPX tracks.
//!
//! Two layers:
//! - [`CourseSpec`] is what scenario files contain (serde, internally tagged by
//!   `kind`, unknown keys rejected);
//! - [`Course`] is the validated runtime object built from it, queried on the
//!   hot path by [`Course::grade`].
//!
//! # Units and conventions
//! A *grade* is rise over run, `tan θ`, dimensionless (0.05 = 5 %); positive is
//! uphill. The slope force of eq 2-13 is `F_s = m g sin(atan(grade))`.
//! Distances are metres along the road, times are seconds of simulation time,
//! elevations are metres.
//!
//! # Profile semantics
//! A profile is a list of points `(d, h)`: distance **along the road** `d` and
//! elevation `h`, starting at `d = 0`, with strictly increasing distances and
//! `|Δh| < Δd` on every segment (a road cannot climb more than its own length).
//! On the segment from `(d0, h0)` to `(d1, h1)` the road is straight, so
//! `sin θ = (h1 − h0)/(d1 − d0)` and the reported grade is
//! `tan θ = Δh / sqrt(Δd² − Δh²)`. Hence the slope force
//! `m g sin(atan(grade)) = m g Δh/Δd` exactly, and [`Course::elevation_m`] is
//! the piecewise-linear interpolation of the points, whose derivative with
//! respect to road distance is `sin(atan(grade))`: the work done against the
//! slope force over a ride equals `m g` times the elevation gained.
//!
//! Outside the profile the road is flat: the grade is 0 before the first point
//! and from the last point on, and the elevation stays at the first or last
//! point's value. [`Course::length_m`] gives the last distance, so a caller can
//! end the ride there.
//!
//! # GPX
//! See [`CourseSpec::Gpx`]: track points are turned into a profile of the same
//! kind (haversine horizontal distances, smoothed elevations, road distance =
//! `sqrt(horizontal² + Δh²)`).

mod gpx_file;
mod profile;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use profile::Profile;

use crate::check::RangeError;

/// Largest `|grade|` accepted for [`CourseSpec::Constant`] and
/// [`CourseSpec::Ramp`]: 100, i.e. θ ≈ 89.4°. Anything steeper is a wall, and
/// the bound keeps `1 + grade²` far from overflow in the force equations.
pub const MAX_ABS_GRADE: f64 = 100.0;

/// Largest profile distance accepted, m (10⁹ m, 25 times around the Earth);
/// keeps `Δd²` and `Δd + Δh` far from overflow.
pub const MAX_DISTANCE_M: f64 = 1e9;

/// Largest `|start_s|` of a ramp, s (about 30 years): far beyond any ride,
/// and keeps `rate · (t − start)` finite.
pub const MAX_RAMP_START_S: f64 = 1e9;

/// Largest ramp rate, 1/s (the ramp done in a nanosecond: a step), so
/// that `rate · (t − start)` stays finite.
pub const MAX_RAMP_RATE_PER_S: f64 = 1e9;

/// Largest `|elevation|` of a profile or GPX point, m: the distances are
/// bounded by [`MAX_DISTANCE_M`] and no segment climbs its own length, so
/// a road cannot rise further than this anyway; it keeps elevation
/// differences finite.
pub const MAX_ABS_ELEVATION_M: f64 = 1e9;

/// A grade and the road distances `[from_m, to_m)` over which it holds at
/// any time ([`Course::grade_span`]), so that a ride can reuse it until it
/// leaves them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GradeSpan {
    /// The grade, rise over run.
    pub grade: f64,
    /// First distance of the span, m.
    pub from_m: f64,
    /// Distance just past the span, m.
    pub to_m: f64,
}

impl GradeSpan {
    fn new(grade: f64, from_m: f64, to_m: f64) -> Self {
        GradeSpan { grade, from_m, to_m }
    }

    /// A grade known only at the point asked for: a span holding nowhere.
    pub(crate) fn at_one_point(grade: f64) -> Self {
        GradeSpan::new(grade, f64::INFINITY, f64::NEG_INFINITY)
    }

    /// Whether the grade holds at `distance_m` (false for NaN).
    #[inline]
    pub fn holds_at(&self, distance_m: f64) -> bool {
        (self.from_m <= distance_m) & (distance_m < self.to_m)
    }
}

/// Default window of the GPX elevation moving average, m.
pub const DEFAULT_GPX_SMOOTHING_M: f64 = 50.0;

fn default_gpx_smoothing_m() -> f64 {
    DEFAULT_GPX_SMOOTHING_M
}

/// What a scenario file says about the course (thesis 3.1.3 and 5.4).
///
/// Serialized with an internal `kind` tag in snake case; unknown keys are
/// rejected. In TOML:
///
/// ```toml
/// [course]
/// kind = "ramp"
/// grade = 0.05
/// start_s = 10.0
/// rate_per_s = 0.5
/// ```
///
/// The default is a flat road, `Constant { grade: 0.0 }`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum CourseSpec {
    /// The thesis's constant hill: the same grade everywhere, at all times.
    Constant {
        /// Grade, rise over run (0.05 = 5 %), in [−100, 100]
        /// ([`MAX_ABS_GRADE`]).
        grade: f64,
    },
    /// The thesis's ramped hill (section 3.1.3, Figure 3-5): flat until
    /// `start_s`, then the grade ramped in at `rate_per_s` and saturated:
    /// `grade(t) = grade · clamp(rate_per_s · (t − start_s), 0, 1)`.
    /// The thesis's shift test (4.3.2) uses a 5 % grade ramped in from 10 s.
    Ramp {
        /// Final grade, rise over run, in [−100, 100] ([`MAX_ABS_GRADE`]).
        grade: f64,
        /// Time the ramp starts, s of simulation time, in [−1e9, 1e9]
        /// ([`MAX_RAMP_START_S`]).
        start_s: f64,
        /// Rate at which the multiplier rises from 0 to 1, 1/s, in (0, 1e9]
        /// ([`MAX_RAMP_RATE_PER_S`]).
        rate_per_s: f64,
    },
    /// An elevation profile (thesis 5.4): points `[distance along the road m,
    /// elevation m]`, the first at distance 0, distances strictly increasing
    /// up to 10⁹ m, elevations in [−1e9, 1e9] m ([`MAX_ABS_ELEVATION_M`]),
    /// `|Δelevation| < Δdistance` on each segment.
    /// See the module docs for the exact grade.
    Profile {
        /// `[distance m, elevation m]` pairs; at least 2.
        points: Vec<[f64; 2]>,
    },
    /// A GPX file's track (thesis 5.4). The points of all tracks and all their
    /// segments are concatenated in file order; if the file has no track
    /// points, the points of all its routes are used instead (waypoints are
    /// never used). Every point needs an elevation. Horizontal distances come
    /// from the haversine formula on a sphere of radius 6 371 008.8 m
    /// (the mean Earth radius); points at zero horizontal distance from the
    /// previous kept point are dropped. Elevations are smoothed by a centred
    /// moving average over `smoothing_m` of horizontal distance (the exact
    /// mean of the piecewise-linear elevation over the window; near either
    /// end the window shrinks symmetrically, so the end elevations are kept).
    /// The road distance between points is `sqrt(horizontal² + Δh²)` with the
    /// smoothed elevations, and the result is a profile as above.
    Gpx {
        /// Path to the `.gpx` file; a relative path is resolved against the
        /// `base_dir` given to [`CourseSpec::build`] (the scenario file's folder).
        path: PathBuf,
        /// Width of the elevation moving-average window, m, in [0, 1e9]
        /// ([`MAX_DISTANCE_M`]; 0 = no smoothing). Default 50.
        #[serde(default = "default_gpx_smoothing_m")]
        smoothing_m: f64,
    },
}

impl Default for CourseSpec {
    /// A flat road: `Constant { grade: 0.0 }`.
    fn default() -> Self {
        CourseSpec::Constant { grade: 0.0 }
    }
}

impl CourseSpec {
    /// Checks every field without reading files: a `Gpx` spec only has its
    /// `smoothing_m` checked here; the file itself is read (and checked) by
    /// [`CourseSpec::build`].
    pub fn validate(&self) -> Result<(), CourseError> {
        match self {
            CourseSpec::Constant { grade } => check_grade("course.grade", *grade),
            CourseSpec::Ramp {
                grade,
                start_s,
                rate_per_s,
            } => check_ramp(*grade, *start_s, *rate_per_s),
            CourseSpec::Profile { points } => {
                Profile::new(points.iter().map(|p| (p[0], p[1])), spec_point_field).map(drop)
            }
            CourseSpec::Gpx { smoothing_m, .. } => check_smoothing(*smoothing_m),
        }
    }

    /// Builds the runtime [`Course`]. A relative GPX path is resolved against
    /// `base_dir` (the scenario file's folder) when given, else against the
    /// current directory.
    pub fn build(&self, base_dir: Option<&Path>) -> Result<Course, CourseError> {
        match self {
            CourseSpec::Constant { grade } => Course::constant(*grade),
            CourseSpec::Ramp {
                grade,
                start_s,
                rate_per_s,
            } => Course::ramp(*grade, *start_s, *rate_per_s),
            CourseSpec::Profile { points } => Ok(Course {
                kind: Kind::Profile(Profile::new(
                    points.iter().map(|p| (p[0], p[1])),
                    spec_point_field,
                )?),
            }),
            CourseSpec::Gpx { path, smoothing_m } => {
                check_smoothing(*smoothing_m)?;
                let resolved = match base_dir {
                    Some(dir) if path.is_relative() => dir.join(path),
                    _ => path.clone(),
                };
                Ok(Course {
                    kind: Kind::Profile(gpx_file::load(&resolved, *smoothing_m)?),
                })
            }
        }
    }
}

fn spec_point_field(index: usize) -> String {
    format!("course.points[{index}]")
}

fn check_grade(field: &'static str, grade: f64) -> Result<(), CourseError> {
    crate::check::check(field, grade, grade.abs() <= MAX_ABS_GRADE, "[-100, 100]")?;
    Ok(())
}

fn check_ramp(grade: f64, start_s: f64, rate_per_s: f64) -> Result<(), CourseError> {
    check_grade("course.grade", grade)?;
    crate::check::check(
        "course.start_s",
        start_s,
        start_s.abs() <= MAX_RAMP_START_S,
        "[-1e9, 1e9] s",
    )?;
    crate::check::check(
        "course.rate_per_s",
        rate_per_s,
        rate_per_s > 0.0 && rate_per_s <= MAX_RAMP_RATE_PER_S,
        "(0, 1e9] 1/s",
    )?;
    Ok(())
}

fn check_smoothing(smoothing_m: f64) -> Result<(), CourseError> {
    crate::check::in_range(
        "course.smoothing_m",
        smoothing_m,
        0.0,
        MAX_DISTANCE_M,
        "[0, 1e9] m",
    )?;
    Ok(())
}

/// A validated course, queried by the dynamics at every RK4 stage.
///
/// Built by [`CourseSpec::build`], [`Course::constant`], [`Course::ramp`] or
/// [`Course::from_profile`]. Serializes as the equivalent [`CourseSpec`]
/// (a GPX course as its `profile` points), and deserializing re-validates,
/// rejecting `kind = "gpx"`; a round trip is bit-identical.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "CourseSpec", into = "CourseSpec")]
pub struct Course {
    kind: Kind,
}

#[derive(Clone, Debug, PartialEq)]
enum Kind {
    Constant {
        grade: f64,
    },
    Ramp {
        grade: f64,
        start_s: f64,
        rate_per_s: f64,
    },
    Profile(Profile),
}

impl Course {
    /// The thesis's constant hill (3.1.3): `grade` everywhere, at all times.
    /// `grade` must be finite with `|grade| ≤ 100`.
    pub fn constant(grade: f64) -> Result<Course, CourseError> {
        check_grade("course.grade", grade)?;
        Ok(Course {
            kind: Kind::Constant { grade },
        })
    }

    /// The thesis's ramped hill (3.1.3, Figure 3-5):
    /// `grade · clamp(rate_per_s · (t − start_s), 0, 1)`. `grade` finite with
    /// `|grade| ≤ 100`, `start_s` (s) finite, `rate_per_s` (1/s) finite and > 0.
    pub fn ramp(grade: f64, start_s: f64, rate_per_s: f64) -> Result<Course, CourseError> {
        check_ramp(grade, start_s, rate_per_s)?;
        Ok(Course {
            kind: Kind::Ramp {
                grade,
                start_s,
                rate_per_s,
            },
        })
    }

    /// An elevation profile (thesis 5.4) from `(distance along the road m,
    /// elevation m)` points; see the module docs for the rules and the exact
    /// grade. Errors name the offending `course.points[i]`.
    pub fn from_profile(points: &[(f64, f64)]) -> Result<Course, CourseError> {
        Ok(Course {
            kind: Kind::Profile(Profile::new(points.iter().copied(), spec_point_field)?),
        })
    }

    /// Grade (rise over run, dimensionless) at road distance `distance_m` (m)
    /// and simulation time `time_s` (s), for the slope and rolling forces
    /// (eqs 2-13, 2-14). Constant courses ignore both arguments, ramps use only
    /// the time, profiles only the distance (O(log n) binary search, no
    /// allocation); a profile is flat (grade 0) before 0 and from its last
    /// point on. A NaN argument that is used gives NaN.
    #[inline]
    pub fn grade(&self, distance_m: f64, time_s: f64) -> f64 {
        match &self.kind {
            Kind::Constant { grade } => *grade,
            Kind::Ramp {
                grade,
                start_s,
                rate_per_s,
            } => grade * (rate_per_s * (time_s - start_s)).clamp(0.0, 1.0),
            Kind::Profile(profile) => profile.grade(distance_m),
        }
    }

    /// [`Course::grade`] at `distance_m` and `time_s`; for profiles the
    /// segment is found walking forward from segment `*hint` (any value),
    /// which becomes the segment found: O(1) for distances a few segments
    /// beyond the hint's, as the observation's look-ahead grades are.
    #[inline]
    pub fn grade_from(&self, distance_m: f64, time_s: f64, hint: &mut usize) -> f64 {
        match &self.kind {
            Kind::Profile(profile) => profile.grade_walking(distance_m, hint),
            _ => self.grade(distance_m, time_s),
        }
    }

    /// [`Course::grade`] at `distance_m` and `time_s`, with the distances
    /// over which that grade holds at any time: the whole road for a
    /// constant course, the profile segment (or the flat road before or
    /// after it) for a profile, none for a ramp (its grade changes with
    /// time). For profiles, `*hint` (any value; start with 0) names the
    /// segment tried first, then the next one, before the binary search, and
    /// is updated to the segment found; the result is the same whatever the
    /// hint, and along a ride (distance never decreasing) the lookup is O(1).
    #[inline]
    pub fn grade_span(&self, distance_m: f64, time_s: f64, hint: &mut usize) -> GradeSpan {
        match &self.kind {
            Kind::Constant { grade } => GradeSpan::new(*grade, f64::NEG_INFINITY, f64::INFINITY),
            Kind::Ramp { .. } => GradeSpan::at_one_point(self.grade(distance_m, time_s)),
            Kind::Profile(profile) => profile.span_hinted(distance_m, hint),
        }
    }

    /// Elevation (m) at road distance `distance_m` (m) for distance-based
    /// courses: the integral of `sin(atan(grade))` along the road, so that
    /// `m g` times its change is the work against the slope force (eq 2-13).
    /// Constant: `distance_m · sin(atan(grade))` (0 at distance 0). Profile:
    /// piecewise-linear interpolation of the points, the first or last
    /// elevation outside them. Ramp: `None`, since its grade depends on time.
    pub fn elevation_m(&self, distance_m: f64) -> Option<f64> {
        match &self.kind {
            Kind::Constant { grade } => Some(distance_m * grade / grade.hypot(1.0)),
            Kind::Ramp { .. } => None,
            Kind::Profile(profile) => Some(profile.elevation_m(distance_m)),
        }
    }

    /// Length of the course, m: the last profile distance for profile and GPX
    /// courses; `None` for the unbounded constant and ramp courses.
    pub fn length_m(&self) -> Option<f64> {
        match &self.kind {
            Kind::Profile(profile) => Some(profile.length_m()),
            Kind::Constant { .. } | Kind::Ramp { .. } => None,
        }
    }

    /// The equivalent spec (a GPX course becomes its `Profile` points), e.g.
    /// to write a randomized or GPX course into a replayable scenario file.
    pub fn to_spec(&self) -> CourseSpec {
        match &self.kind {
            Kind::Constant { grade } => CourseSpec::Constant { grade: *grade },
            Kind::Ramp {
                grade,
                start_s,
                rate_per_s,
            } => CourseSpec::Ramp {
                grade: *grade,
                start_s: *start_s,
                rate_per_s: *rate_per_s,
            },
            Kind::Profile(profile) => CourseSpec::Profile {
                points: profile.points().collect(),
            },
        }
    }
}

impl Default for Course {
    /// A flat road (grade 0).
    fn default() -> Self {
        Course {
            kind: Kind::Constant { grade: 0.0 },
        }
    }
}

impl From<Course> for CourseSpec {
    fn from(course: Course) -> Self {
        course.to_spec()
    }
}

impl TryFrom<CourseSpec> for Course {
    type Error = CourseError;

    /// Builds a `constant`, `ramp` or `profile` spec; a `gpx` spec is rejected
    /// (use [`CourseSpec::build`], which reads the file).
    fn try_from(spec: CourseSpec) -> Result<Self, Self::Error> {
        match spec {
            CourseSpec::Gpx { .. } => Err(CourseError::GpxNotBuilt),
            other => other.build(None),
        }
    }
}

/// Why a course spec or file was rejected. Every message names the field (or
/// the file and point), the offending value and what is allowed.
#[derive(Debug, thiserror::Error)]
pub enum CourseError {
    /// A number outside its allowed range (NaN and ±inf are always
    /// rejected); the field is e.g. `course.rate_per_s` or
    /// `course.points[2].elevation`.
    #[error(transparent)]
    OutOfRange(#[from] RangeError),
    /// A profile distance not greater than the previous one.
    #[error("{field}: distance {distance} must be greater than the previous {previous}")]
    NotIncreasing {
        /// The point, e.g. `course.points[3]`.
        field: String,
        /// Its distance, m.
        distance: f64,
        /// The previous point's distance, m.
        previous: f64,
    },
    /// A profile segment that climbs or drops at least its own road length.
    #[error(
        "{field}: elevation change {rise} m over {run} m of road is too steep; \
         allowed: |elevation change| < distance change"
    )]
    TooSteep {
        /// The segment's end point, e.g. `course.points[3]`.
        field: String,
        /// Elevation change over the segment, m.
        rise: f64,
        /// Road distance of the segment, m.
        run: f64,
    },
    /// A profile or GPX track with fewer than 2 (distinct) points.
    #[error("{field}: {count} point(s); allowed: at least 2")]
    TooFewPoints {
        /// `course.points`, or the GPX file.
        field: String,
        /// How many (distinct) points there were.
        count: usize,
    },
    /// The GPX file could not be opened or read.
    #[error("course.path: cannot read GPX file '{}': {source}", .path.display())]
    GpxRead {
        /// The resolved path.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The GPX file is not valid GPX.
    #[error("course.path: '{}' is not valid GPX: {message}", .path.display())]
    GpxParse {
        /// The resolved path.
        path: PathBuf,
        /// The `gpx` crate's message, with its causes.
        message: String,
    },
    /// A GPX point without `<ele>`.
    #[error(
        "course.path: GPX file '{}' has no elevation at point {index} (lat {lat}, lon {lon}); \
         allowed: every track point has an <ele> element",
        .path.display()
    )]
    GpxNoElevation {
        /// The resolved path.
        path: PathBuf,
        /// Index of the point among the file's concatenated track (or route) points.
        index: usize,
        /// Its latitude, degrees.
        lat: f64,
        /// Its longitude, degrees.
        lon: f64,
    },
    /// A serialized [`Course`] with `kind = "gpx"`.
    #[error(
        "course.kind: \"gpx\" cannot be deserialized as a built Course; \
         allowed: \"constant\", \"ramp\", \"profile\" (build a CourseSpec to read a GPX file)"
    )]
    GpxNotBuilt,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_flat() {
        let course = CourseSpec::default().build(None).unwrap();
        assert_eq!(course, Course::default());
        assert_eq!(course.grade(123.0, 45.0), 0.0);
        assert_eq!(course.elevation_m(1000.0), Some(0.0));
        assert_eq!(course.length_m(), None);
    }

    #[test]
    fn ramp_follows_the_thesis_multiplier() {
        let course = Course::ramp(0.05, 10.0, 0.5).unwrap();
        assert_eq!(course.grade(0.0, 0.0), 0.0);
        assert_eq!(course.grade(0.0, 10.0), 0.0);
        assert_eq!(course.grade(0.0, 11.0), 0.05 * 0.5);
        assert_eq!(course.grade(0.0, 12.0), 0.05);
        assert_eq!(course.grade(0.0, 1e6), 0.05);
        assert_eq!(course.elevation_m(10.0), None);
    }

    #[test]
    fn constant_elevation_is_distance_times_sine() {
        let course = Course::constant(0.05).unwrap();
        let sine = 0.05f64.atan().sin();
        assert!((course.elevation_m(200.0).unwrap() - 200.0 * sine).abs() < 1e-12);
    }

    #[test]
    fn bad_scalars_are_rejected_with_field_value_and_range() {
        let err = Course::ramp(0.05, 0.0, 0.0).unwrap_err().to_string();
        assert_eq!(
            err,
            "course.rate_per_s = 0 is outside the allowed range (0, 1e9] 1/s"
        );
        let err = Course::constant(f64::NAN).unwrap_err().to_string();
        assert!(err.starts_with("course.grade = NaN"), "{err}");
        let err = Course::ramp(0.05, 1e300, 1.0).unwrap_err().to_string();
        assert_eq!(
            err,
            "course.start_s = 1e300 is outside the allowed range [-1e9, 1e9] s"
        );
        let err = Course::ramp(0.05, 0.0, 2.5e15).unwrap_err().to_string();
        assert_eq!(
            err,
            "course.rate_per_s = 2.5e15 is outside the allowed range (0, 1e9] 1/s"
        );
        let err = Course::constant(101.0).unwrap_err().to_string();
        assert_eq!(err, "course.grade = 101 is outside the allowed range [-100, 100]");
        let err = Course::from_profile(&[(0.0, 1e300), (10.0, 1e300)])
            .unwrap_err()
            .to_string();
        assert_eq!(
            err,
            "course.points[0].elevation = 1e300 is outside the allowed range [-1e9, 1e9] m"
        );
        let spec = CourseSpec::Gpx {
            path: "x.gpx".into(),
            smoothing_m: -1.0,
        };
        assert!(spec
            .validate()
            .unwrap_err()
            .to_string()
            .contains("course.smoothing_m = -1 is outside"));
    }

    #[test]
    fn a_deserialized_course_cannot_be_gpx() {
        let spec = CourseSpec::Gpx {
            path: "x.gpx".into(),
            smoothing_m: 0.0,
        };
        assert!(matches!(Course::try_from(spec), Err(CourseError::GpxNotBuilt)));
    }
}

//! A validated elevation profile over road distance (see the parent module's
//! "Profile semantics").

use super::{CourseError, GradeSpan, MAX_ABS_ELEVATION_M, MAX_DISTANCE_M};
use crate::check::RangeError;

/// Points `(d_i, h_i)` with `d_0 = 0`, strictly increasing `d`, and the grade
/// `tan θ_i = Δh / sqrt(Δd² − Δh²)` of each segment `i` (from point `i` to
/// point `i + 1`), precomputed.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Profile {
    distance_m: Vec<f64>,
    elevation_m: Vec<f64>,
    grade: Vec<f64>,
}

/// Segments [`Profile::grade_walking`] walks before it searches.
const WALK_SEGMENTS: usize = 8;

impl Profile {
    /// Validates and builds a profile; `field(i)` names point `i` in errors
    /// (e.g. `course.points[3]`).
    pub(super) fn new(
        points: impl ExactSizeIterator<Item = (f64, f64)>,
        field: impl Fn(usize) -> String,
    ) -> Result<Profile, CourseError> {
        let count = points.len();
        if count < 2 {
            return Err(CourseError::TooFewPoints {
                field: "course.points".to_owned(),
                count,
            });
        }
        let mut distance_m: Vec<f64> = Vec::with_capacity(count);
        let mut elevation_m: Vec<f64> = Vec::with_capacity(count);
        let mut grade = Vec::with_capacity(count - 1);
        for (index, (d, h)) in points.enumerate() {
            if index == 0 {
                if d != 0.0 {
                    return Err(RangeError::new(
                        format!("{}.distance", field(0)),
                        d,
                        "0 m (a profile starts at distance 0)",
                    )
                    .into());
                }
            } else if !(d.is_finite() && d <= MAX_DISTANCE_M) {
                return Err(RangeError::new(format!("{}.distance", field(index)), d, "(0, 1e9] m").into());
            }
            if !(h.is_finite() && h.abs() <= MAX_ABS_ELEVATION_M) {
                return Err(
                    RangeError::new(format!("{}.elevation", field(index)), h, "[-1e9, 1e9] m").into(),
                );
            }
            if let (Some(&d0), Some(&h0)) = (distance_m.last(), elevation_m.last()) {
                if d <= d0 {
                    return Err(CourseError::NotIncreasing {
                        field: field(index),
                        distance: d,
                        previous: d0,
                    });
                }
                let run = d - d0;
                let rise = h - h0;
                let g = rise / ((run - rise) * (run + rise)).sqrt();
                if !(rise.abs() < run && g.is_finite()) {
                    return Err(CourseError::TooSteep {
                        field: field(index),
                        rise,
                        run,
                    });
                }
                grade.push(g);
            }
            distance_m.push(d);
            elevation_m.push(h);
        }
        Ok(Profile {
            distance_m,
            elevation_m,
            grade,
        })
    }

    /// Index of the segment containing `d`, for `d_0 <= d < d_last`.
    #[inline]
    fn segment(&self, d: f64) -> usize {
        // The first distance is 0 <= d, so the partition point is at least 1.
        self.distance_m.partition_point(|&x| x <= d) - 1
    }

    /// Grade at road distance `d` (m); 0 outside `[0, length)`, NaN for NaN.
    #[inline]
    pub(super) fn grade(&self, d: f64) -> f64 {
        if d.is_nan() {
            return f64::NAN;
        }
        if d < 0.0 || d >= self.length_m() {
            return 0.0;
        }
        self.grade[self.segment(d)]
    }

    /// [`Profile::grade`] at `d`, the segment found by walking forward from
    /// segment `*hint` (at most [`WALK_SEGMENTS`] segments; a binary search
    /// beyond, or when `d` lies before the hint's segment); `*hint` becomes
    /// the segment found. The grade is the same for any `hint`; look-aheads
    /// a few segments beyond the rider cost a few comparisons.
    #[inline]
    pub(super) fn grade_walking(&self, d: f64, hint: &mut usize) -> f64 {
        if d.is_nan() {
            return f64::NAN;
        }
        if d < 0.0 || d >= self.length_m() {
            return 0.0;
        }
        let dist = &self.distance_m;
        // d < the last distance, so a walk from a segment i with dist[i] <= d
        // stops at the last segment at the latest.
        let mut i = *hint;
        if i + 1 < dist.len() && dist[i] <= d {
            let mut walked = 0;
            while d >= dist[i + 1] && walked < WALK_SEGMENTS {
                i += 1;
                walked += 1;
            }
            if d >= dist[i + 1] {
                i = self.segment(d);
            }
        } else {
            i = self.segment(d);
        }
        *hint = i;
        self.grade[i]
    }

    /// The grade at road distance `d` (m) as [`Profile::grade`] gives it, with
    /// the distances over which it holds: the segment containing `d`, or the
    /// flat road before 0 or from the end on. Tries segment `*hint` and the
    /// next one before a binary search; `*hint` becomes the segment found.
    /// The span is the same for any `hint`; along a ride (distance never
    /// decreasing) the first check almost always hits.
    #[inline]
    pub(super) fn span_hinted(&self, d: f64, hint: &mut usize) -> GradeSpan {
        if d.is_nan() {
            return GradeSpan::at_one_point(f64::NAN);
        }
        let length = self.length_m();
        if d < 0.0 {
            return GradeSpan::new(0.0, f64::NEG_INFINITY, 0.0);
        }
        if d >= length {
            return GradeSpan::new(0.0, length, f64::INFINITY);
        }
        let dist = &self.distance_m;
        let i = *hint;
        // Segment i holds d iff dist[i] <= d < dist[i + 1]: it is then the
        // largest index with dist[i] <= d, which is what `segment` returns.
        let i = if i < dist.len() - 1 && dist[i] <= d && d < dist[i + 1] {
            i
        } else if i + 2 < dist.len() && dist[i + 1] <= d && d < dist[i + 2] {
            i + 1
        } else {
            self.segment(d)
        };
        *hint = i;
        GradeSpan::new(self.grade[i], dist[i], dist[i + 1])
    }

    /// Piecewise-linear elevation at road distance `d` (m), held constant
    /// outside the points; NaN for NaN.
    pub(super) fn elevation_m(&self, d: f64) -> f64 {
        let last = self.elevation_m.len() - 1;
        if d.is_nan() {
            return f64::NAN;
        }
        if d <= 0.0 {
            return self.elevation_m[0];
        }
        if d >= self.length_m() {
            return self.elevation_m[last];
        }
        let i = self.segment(d);
        let (d0, d1) = (self.distance_m[i], self.distance_m[i + 1]);
        let (h0, h1) = (self.elevation_m[i], self.elevation_m[i + 1]);
        h0 + (d - d0) * ((h1 - h0) / (d1 - d0))
    }

    /// The last distance, m.
    #[inline]
    pub(super) fn length_m(&self) -> f64 {
        self.distance_m[self.distance_m.len() - 1]
    }

    /// The points as `[distance m, elevation m]`.
    pub(super) fn points(&self) -> impl Iterator<Item = [f64; 2]> + '_ {
        self.distance_m
            .iter()
            .zip(&self.elevation_m)
            .map(|(&d, &h)| [d, h])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(i: usize) -> String {
        format!("course.points[{i}]")
    }

    fn profile(points: &[(f64, f64)]) -> Result<Profile, CourseError> {
        Profile::new(points.iter().copied(), field)
    }

    #[test]
    fn grade_is_tangent_of_the_segment_angle() {
        let p = profile(&[(0.0, 0.0), (100.0, 6.0), (200.0, 0.0)]).unwrap();
        let g = 6.0 / (100.0f64 * 100.0 - 36.0).sqrt();
        assert_eq!(p.grade(0.0), g);
        assert_eq!(p.grade(99.999), g);
        assert_eq!(p.grade(100.0), -g);
        assert_eq!(p.grade(-1.0), 0.0);
        assert_eq!(p.grade(200.0), 0.0);
        assert!(p.grade(f64::NAN).is_nan());
        let sine = g / (1.0 + g * g).sqrt();
        assert!((sine - 0.06).abs() < 1e-15);
    }

    #[test]
    fn hinted_span_holds_the_binary_search_grade_for_any_hint() {
        let pts: Vec<(f64, f64)> = (0..40)
            .map(|i| {
                (
                    i as f64 * 7.5 + if i > 0 { 0.25 } else { 0.0 },
                    ((i * 37) % 11) as f64 * 0.5,
                )
            })
            .collect();
        let p = profile(&pts).unwrap();
        let mut queries: Vec<f64> = vec![-1.0, 0.0, f64::NAN, 1e9, p.length_m(), -0.0];
        queries.extend(pts.iter().map(|q| q.0));
        queries.extend(pts.iter().map(|q| q.0 + 1e-9));
        queries.extend((0..700).map(|k| k as f64 * 0.437));
        for hint0 in [0usize, 1, 5, 38, 39, 40, 1000, usize::MAX] {
            let mut hint = hint0;
            for &d in &queries {
                let want = p.grade(d);
                let span = p.span_hinted(d, &mut hint);
                assert_eq!(span.grade.to_bits(), want.to_bits(), "d = {d}, hint from {hint0}");
                assert!(hint < pts.len() - 1 || hint == hint0, "hint {hint}");
                if d.is_nan() {
                    assert!(!span.holds_at(d));
                    continue;
                }
                assert!(span.holds_at(d), "d = {d}: {span:?}");
                // Every distance of the span has the span's grade.
                for x in [span.from_m, span.from_m + 1e-7, span.to_m - 1e-7] {
                    if span.holds_at(x) && x.is_finite() {
                        assert_eq!(p.grade(x).to_bits(), want.to_bits(), "x = {x} of {span:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn elevation_interpolates_and_holds_outside() {
        let p = profile(&[(0.0, 10.0), (100.0, 16.0), (200.0, 10.0)]).unwrap();
        assert_eq!(p.elevation_m(-5.0), 10.0);
        assert_eq!(p.elevation_m(50.0), 13.0);
        assert_eq!(p.elevation_m(100.0), 16.0);
        assert_eq!(p.elevation_m(150.0), 13.0);
        assert_eq!(p.elevation_m(1e6), 10.0);
        assert_eq!(p.length_m(), 200.0);
    }

    #[test]
    fn invalid_points_are_named() {
        let err = profile(&[(0.0, 0.0), (12.0, 0.0), (11.0, 0.0), (10.0, 0.0)]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "course.points[2]: distance 11 must be greater than the previous 12"
        );
        let err = profile(&[(0.0, 0.0), (10.0, 10.0)]).unwrap_err();
        assert!(matches!(err, CourseError::TooSteep { .. }), "{err}");
        let err = profile(&[(1.0, 0.0), (10.0, 0.0)]).unwrap_err();
        assert!(
            err.to_string().starts_with("course.points[0].distance = 1 "),
            "{err}"
        );
        let err = profile(&[(0.0, 0.0), (10.0, f64::INFINITY)]).unwrap_err();
        assert!(
            err.to_string().starts_with("course.points[1].elevation = inf "),
            "{err}"
        );
        let err = profile(&[(0.0, 0.0)]).unwrap_err();
        assert_eq!(err.to_string(), "course.points: 1 point(s); allowed: at least 2");
    }
}

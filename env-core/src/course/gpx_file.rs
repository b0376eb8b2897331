//! Reading a GPX track into a road-distance elevation profile (thesis 5.4);
//! the rules are documented on [`super::CourseSpec::Gpx`].

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use super::profile::Profile;
use super::CourseError;

/// Mean Earth radius (IUGG), m, for the haversine distance.
const EARTH_RADIUS_M: f64 = 6_371_008.8;

/// Loads `path` and builds its profile, smoothing elevations over
/// `smoothing_m` (m, finite, ≥ 0: checked by the caller).
pub(super) fn load(path: &Path, smoothing_m: f64) -> Result<Profile, CourseError> {
    let file = File::open(path).map_err(|source| CourseError::GpxRead {
        path: path.to_owned(),
        source,
    })?;
    let gpx = gpx::read(BufReader::new(file)).map_err(|err| CourseError::GpxParse {
        path: path.to_owned(),
        message: error_chain(&err),
    })?;
    let track_points: Vec<&gpx::Waypoint> = gpx
        .tracks
        .iter()
        .flat_map(|track| &track.segments)
        .flat_map(|segment| &segment.points)
        .collect();
    let points = if track_points.is_empty() {
        gpx.routes.iter().flat_map(|route| &route.points).collect()
    } else {
        track_points
    };

    // Distinct points: (original index, cumulative horizontal distance m, elevation m).
    let mut kept: Vec<(usize, f64, f64)> = Vec::with_capacity(points.len());
    let mut previous: Option<(f64, f64)> = None;
    for (index, waypoint) in points.iter().enumerate() {
        let point = waypoint.point();
        let (lat, lon) = (point.y(), point.x());
        let elevation = waypoint.elevation.ok_or_else(|| CourseError::GpxNoElevation {
            path: path.to_owned(),
            index,
            lat,
            lon,
        })?;
        if !(elevation.is_finite() && elevation.abs() <= super::MAX_ABS_ELEVATION_M) {
            return Err(crate::check::RangeError::new(
                point_field(path, index, "elevation"),
                elevation,
                "[-1e9, 1e9] m",
            )
            .into());
        }
        let distance = match (previous, kept.last()) {
            (Some((lat0, lon0)), Some(&(_, s0, _))) => {
                let step = haversine_m(lat0, lon0, lat, lon);
                if step == 0.0 {
                    continue;
                }
                s0 + step
            }
            _ => 0.0,
        };
        previous = Some((lat, lon));
        kept.push((index, distance, elevation));
    }
    if kept.len() < 2 {
        return Err(CourseError::TooFewPoints {
            field: format!(
                "course.path: GPX file '{}' (distinct track or route points)",
                path.display()
            ),
            count: kept.len(),
        });
    }

    let horizontal: Vec<f64> = kept.iter().map(|k| k.1).collect();
    let raw: Vec<f64> = kept.iter().map(|k| k.2).collect();
    let smoothed = smooth(&horizontal, &raw, smoothing_m);

    let mut road = 0.0;
    let profile_points = (0..kept.len()).map(|i| {
        if i > 0 {
            road += (horizontal[i] - horizontal[i - 1]).hypot(smoothed[i] - smoothed[i - 1]);
        }
        (road, smoothed[i])
    });
    Profile::new(profile_points, |i| {
        format!("course.path: GPX file '{}' point {}", path.display(), kept[i].0)
    })
}

fn point_field(path: &Path, index: usize, what: &str) -> String {
    format!("course.path: GPX file '{}' point {index} {what}", path.display())
}

/// The error's message followed by its causes, `": "`-separated.
fn error_chain(err: &dyn std::error::Error) -> String {
    let mut message = err.to_string();
    let mut cause = err.source();
    while let Some(inner) = cause {
        message.push_str(": ");
        message.push_str(&inner.to_string());
        cause = inner.source();
    }
    message
}

/// Great-circle distance (m) between two points given in degrees, by the
/// haversine formula on a sphere of radius [`EARTH_RADIUS_M`].
fn haversine_m(lat0: f64, lon0: f64, lat1: f64, lon1: f64) -> f64 {
    let (phi0, phi1) = (lat0.to_radians(), lat1.to_radians());
    let half_dphi = 0.5 * (phi1 - phi0);
    let half_dlambda = 0.5 * (lon1 - lon0).to_radians();
    let a = half_dphi.sin().powi(2) + phi0.cos() * phi1.cos() * half_dlambda.sin().powi(2);
    2.0 * EARTH_RADIUS_M * a.sqrt().min(1.0).asin()
}

/// Centred moving average of the piecewise-linear elevation `h(s)` over a
/// window of `width_m` of horizontal distance: point `i` gets the exact mean
/// of `h` over `[s_i − w, s_i + w]` with `w = min(width/2, s_i − s_0,
/// s_last − s_i)`, so the window shrinks symmetrically near the ends and the
/// end points keep their elevations. `s` is strictly increasing.
fn smooth(s: &[f64], h: &[f64], width_m: f64) -> Vec<f64> {
    if width_m == 0.0 {
        return h.to_vec();
    }
    // cumulative[k] = ∫_{s_0}^{s_k} h ds (trapezoids are exact for linear pieces).
    let mut cumulative = Vec::with_capacity(s.len());
    let mut total = 0.0;
    cumulative.push(total);
    for k in 1..s.len() {
        total += 0.5 * (s[k] - s[k - 1]) * (h[k] + h[k - 1]);
        cumulative.push(total);
    }
    let integral = |x: f64| -> f64 {
        // x lies in [s_0, s_last]; k is the segment holding it.
        let k = s.partition_point(|&sk| sk <= x).clamp(1, s.len() - 1) - 1;
        let t = x - s[k];
        let hx = h[k] + t * (h[k + 1] - h[k]) / (s[k + 1] - s[k]);
        cumulative[k] + 0.5 * t * (h[k] + hx)
    };
    let (first, last) = (s[0], s[s.len() - 1]);
    s.iter()
        .zip(h)
        .map(|(&si, &hi)| {
            let w = (0.5 * width_m).min(si - first).min(last - si);
            if w > 0.0 {
                (integral(si + w) - integral(si - w)) / (2.0 * w)
            } else {
                hi
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn haversine_matches_a_known_distance() {
        // One degree of latitude on the mean sphere.
        let d = haversine_m(0.0, 0.0, 1.0, 0.0);
        assert!((d - EARTH_RADIUS_M * std::f64::consts::PI / 180.0).abs() < 1e-6);
        assert_eq!(haversine_m(45.0, 7.0, 45.0, 7.0), 0.0);
    }

    #[test]
    fn smoothing_keeps_lines_and_ends() {
        let s = [0.0, 10.0, 25.0, 40.0, 100.0];
        let line: Vec<f64> = s.iter().map(|x| 3.0 + 0.05 * x).collect();
        let smoothed = smooth(&s, &line, 50.0);
        for (a, b) in smoothed.iter().zip(&line) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
        // A spike is spread out; the ends are kept.
        let s = [0.0, 10.0, 20.0, 30.0, 40.0];
        let spike = [0.0, 0.0, 10.0, 0.0, 0.0];
        let smoothed = smooth(&s, &spike, 20.0);
        assert_eq!(smoothed[0], 0.0);
        assert_eq!(smoothed[4], 0.0);
        assert!((smoothed[2] - 5.0).abs() < 1e-12);
        assert!((smoothed[1] - 2.5).abs() < 1e-12);
        assert_eq!(smooth(&s, &spike, 0.0), spike.to_vec());
    }
}

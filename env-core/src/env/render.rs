//! What a side-view rendering of an episode needs: the road around the rider.

use super::{Env, EnvError};

impl Env {
    /// `points` samples `[distance m, elevation m]` of the road from
    /// `behind_m` before the rider to `ahead_m` past them, evenly spaced.
    /// Time-based courses (the thesis ramp) have no elevation: their samples
    /// integrate the grade the rider meets now. Errors before the first reset.
    pub fn road_around(&self, behind_m: f64, ahead_m: f64, points: usize) -> Result<Vec<[f64; 2]>, EnvError> {
        let ride = self.ride().ok_or(EnvError::NeedsReset("has not started"))?;
        let here = ride.state().distance_m;
        let course = ride.course();
        let grade_now = course.grade(here, ride.time_s());
        let n = points.max(2);
        let span = (behind_m.max(0.0) + ahead_m.max(0.0)).max(1e-9);
        Ok((0..n)
            .map(|i| {
                let d = here - behind_m.max(0.0) + span * i as f64 / (n - 1) as f64;
                let h = course
                    .elevation_m(d)
                    .unwrap_or((d - here) * grade_now / grade_now.hypot(1.0));
                [d, h]
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use crate::course::CourseSpec;
    use crate::env::{Env, EnvConfig, ResetOptions};

    #[test]
    fn samples_the_profile_around_the_rider() {
        let mut env = Env::new(EnvConfig::default()).unwrap();
        assert!(env.road_around(10.0, 50.0, 5).is_err());
        let options = ResetOptions {
            course: Some(CourseSpec::Profile {
                points: vec![[0.0, 100.0], [1000.0, 150.0]],
            }),
            ..ResetOptions::default()
        };
        env.reset(Some(1), &options).unwrap();
        let road = env.road_around(0.0, 100.0, 3).unwrap();
        assert_eq!(road.len(), 3);
        assert!((road[2][1] - road[0][1] - 5.0).abs() < 1e-9, "{road:?}");
    }
}

//! The `pid_both` baseline's parameters and its threshold shifter: the `pid`
//! force controller plus a shifter built as production electronic shifters
//! are (module docs of [`crate::policy`]).
//!
//! # The shifter
//! Every control step (`dt` s), with the cadence error `e = target − cadence`
//! (rpm, positive = pedalling too slowly):
//!
//! 1. The wanted direction is −1 (an easier gear) when `e >
//!    down_threshold_rpm`, +1 (a harder gear) when `−e > up_threshold_rpm`,
//!    else 0. Between the two thresholds (the hysteresis band) it never
//!    shifts; the band is `[−up_threshold_rpm, down_threshold_rpm]` around
//!    the target, so after a shift (which moves the cadence by roughly the
//!    ratio step, ~8–15 % on a road cassette) the cadence lands inside it
//!    rather than beyond the opposite threshold.
//! 2. Persistence: the error must have stayed beyond the same threshold for
//!    `persistence_s` (the first step beyond it counts as 0 s, each further
//!    step adds `dt`); 0 shifts at the first step beyond it. A step inside
//!    the band, or beyond the other threshold, restarts the count.
//! 3. Minimum interval: no shift until `min_interval_s` has passed since the
//!    previous one (the time since a shift grows by `dt` every step; an
//!    episode starts as if the last shift were long ago).
//! 4. One gear per shift, saturated exactly as the env saturates it
//!    ([`Drivetrain::saturate_gear`]): at the cassette's end the shift is 0,
//!    and then neither timer is restarted (nothing was shifted).
//!
//! After a shift both the persistence count and the time since the shift
//! restart. Times are compared with a tolerance of [`TIME_TOLERANCE_S`], so
//! that `n · dt` summed in floating point reaches a multiple of `dt`.

use serde::{Deserialize, Serialize};

use crate::check::{in_range, RangeError};
use crate::drivetrain::Drivetrain;

use super::MAX_PID_GAIN;

/// Tuned proportional gain of `pid_both`, force fraction per rpm of cadence
/// error. All the defaults below were tuned on random `velogym/Ride-v2`
/// training episodes at `max_force_change = 1` (`tools/tune_pid_both.py`,
/// recorded in `docs/baselines/pid-both-tuning.json`; its `--check` fails
/// while they differ).
pub const DEFAULT_PID_BOTH_KP: f64 = 0.015;
/// Tuned integral gain of `pid_both`, force fraction per rpm·s.
pub const DEFAULT_PID_BOTH_KI: f64 = 0.005;
/// Tuned derivative gain of `pid_both`, force fraction per rpm/s.
pub const DEFAULT_PID_BOTH_KD: f64 = 0.00113;
/// Tuned down-shift threshold of `pid_both`, rpm below the target.
pub const DEFAULT_DOWN_THRESHOLD_RPM: f64 = 6.0;
/// Tuned up-shift threshold of `pid_both`, rpm above the target.
pub const DEFAULT_UP_THRESHOLD_RPM: f64 = 8.0;
/// Tuned persistence time of `pid_both`, s.
pub const DEFAULT_PERSISTENCE_S: f64 = 0.5;
/// Tuned minimum interval between two shifts of `pid_both`, s, searched
/// above 1 s as a production shifter's: at 1 s the return-tuned shifter
/// made three shifts within 2 s (the stress tests' chatter failure) in 82 %
/// of harsh rides.
pub const DEFAULT_MIN_INTERVAL_S: f64 = 1.1;

/// `pid_both` tuned on random `velogym/Ride-v3` training episodes for v3's
/// return, as the defaults were on Ride-v2's (`tools/tune_pid_both.py --env-id
/// velogym/Ride-v3`, recorded in `docs/baselines/pid-both-v3-tuning.json`; its
/// `--check` fails while they differ): the `pid-both-v3` baseline, the
/// strongest classical controller of Ride-v3. v3's exponential cadence quality
/// pays for every rpm near the target, so the search took a much larger
/// integral gain; the minimum interval stays above 1 s as the defaults' does.
pub const PID_BOTH_RIDE_V3: PidBothParams = PidBothParams {
    kp: 0.012,
    ki: 0.16,
    kd: 0.000281,
    down_threshold_rpm: 2.5,
    up_threshold_rpm: 10.0,
    persistence_s: 0.5,
    min_interval_s: 1.75,
};

/// Largest allowed shift threshold, rpm (each of up and down).
pub const MAX_THRESHOLD_RPM: f64 = 100.0;
/// Largest allowed persistence time, s.
pub const MAX_PERSISTENCE_S: f64 = 60.0;
/// Largest allowed minimum interval between shifts, s (as the fuzzy
/// shifter's `min_shift_interval_s`).
pub const MAX_MIN_INTERVAL_S: f64 = 600.0;
/// Tolerance of the shifter's time comparisons, s.
pub const TIME_TOLERANCE_S: f64 = 1e-9;

/// The parameters of the `pid_both` policy (module docs). Every field has
/// the tuned default ([`PidBothParams::default`]); unknown keys are rejected.
/// In JSON, inside a policy configuration:
/// `{"kind": "pid_both", "down_threshold_rpm": 8}`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PidBothParams {
    /// Proportional gain of the force PID, force fraction per rpm of cadence
    /// error, in [0, 100]. Default [`DEFAULT_PID_BOTH_KP`].
    pub kp: f64,
    /// Integral gain, force fraction per rpm·s, in [0, 100]. Default
    /// [`DEFAULT_PID_BOTH_KI`].
    pub ki: f64,
    /// Derivative gain on the observed (filtered) cadence rate, force
    /// fraction per rpm/s, in [0, 100]. Default [`DEFAULT_PID_BOTH_KD`].
    pub kd: f64,
    /// Shift to an easier gear when the cadence is below the target by more
    /// than this, rpm, in [0, 100]. Default [`DEFAULT_DOWN_THRESHOLD_RPM`].
    pub down_threshold_rpm: f64,
    /// Shift to a harder gear when the cadence is above the target by more
    /// than this, rpm, in [0, 100]. Default [`DEFAULT_UP_THRESHOLD_RPM`].
    pub up_threshold_rpm: f64,
    /// Time the error must stay beyond a threshold before a shift, s, in
    /// [0, 60]; 0 = at the first step beyond it. Default
    /// [`DEFAULT_PERSISTENCE_S`].
    pub persistence_s: f64,
    /// Minimum time from one shift to the next, s, in [0, 600]; the rate
    /// limiter the thesis tried in 4.3.1 (the fuzzy shifter's
    /// `min_shift_interval_s`). Default [`DEFAULT_MIN_INTERVAL_S`].
    pub min_interval_s: f64,
}

impl Default for PidBothParams {
    fn default() -> Self {
        PidBothParams {
            kp: DEFAULT_PID_BOTH_KP,
            ki: DEFAULT_PID_BOTH_KI,
            kd: DEFAULT_PID_BOTH_KD,
            down_threshold_rpm: DEFAULT_DOWN_THRESHOLD_RPM,
            up_threshold_rpm: DEFAULT_UP_THRESHOLD_RPM,
            persistence_s: DEFAULT_PERSISTENCE_S,
            min_interval_s: DEFAULT_MIN_INTERVAL_S,
        }
    }
}

impl PidBothParams {
    /// Checks every field's range; the error names `pid_both.<field>`, the
    /// value and the allowed range (NaN and ±inf are always outside).
    pub fn validate(&self) -> Result<(), RangeError> {
        let fields: [(&'static str, f64, f64, &'static str); 7] = [
            ("pid_both.kp", self.kp, MAX_PID_GAIN, "[0, 100] per rpm"),
            ("pid_both.ki", self.ki, MAX_PID_GAIN, "[0, 100] per rpm·s"),
            ("pid_both.kd", self.kd, MAX_PID_GAIN, "[0, 100] per rpm/s"),
            (
                "pid_both.down_threshold_rpm",
                self.down_threshold_rpm,
                MAX_THRESHOLD_RPM,
                "[0, 100] rpm",
            ),
            (
                "pid_both.up_threshold_rpm",
                self.up_threshold_rpm,
                MAX_THRESHOLD_RPM,
                "[0, 100] rpm",
            ),
            (
                "pid_both.persistence_s",
                self.persistence_s,
                MAX_PERSISTENCE_S,
                "[0, 60] s",
            ),
            (
                "pid_both.min_interval_s",
                self.min_interval_s,
                MAX_MIN_INTERVAL_S,
                "[0, 600] s",
            ),
        ];
        for (field, value, hi, allowed) in fields {
            in_range(field, value, 0.0, hi, allowed)?;
        }
        Ok(())
    }
}

impl PidBothParams {
    /// The shifter's part of the parameters.
    pub fn shifter(&self) -> ThresholdShiftParams {
        ThresholdShiftParams {
            down_threshold_rpm: self.down_threshold_rpm,
            up_threshold_rpm: self.up_threshold_rpm,
            persistence_s: self.persistence_s,
            min_interval_s: self.min_interval_s,
        }
    }
}

/// The parameters of the `threshold_shift` policy: `pid_both`'s shifter
/// alone, the force held (Shift: the rider model sets it). Every field has
/// `pid_both`'s default ([`ThresholdShiftParams::default`]), with the same
/// meaning and range; unknown keys are rejected. In JSON:
/// `{"kind": "threshold_shift", "up_threshold_rpm": 7}`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ThresholdShiftParams {
    /// Shift to an easier gear when the cadence is below the target by more
    /// than this, rpm, in [0, 100]. Default [`DEFAULT_DOWN_THRESHOLD_RPM`].
    pub down_threshold_rpm: f64,
    /// Shift to a harder gear when the cadence is above the target by more
    /// than this, rpm, in [0, 100]. Default [`DEFAULT_UP_THRESHOLD_RPM`].
    pub up_threshold_rpm: f64,
    /// Time the error must stay beyond a threshold before a shift, s, in
    /// [0, 60]. Default [`DEFAULT_PERSISTENCE_S`].
    pub persistence_s: f64,
    /// Minimum time from one shift to the next, s, in [0, 600]. Default
    /// [`DEFAULT_MIN_INTERVAL_S`].
    pub min_interval_s: f64,
}

impl Default for ThresholdShiftParams {
    fn default() -> Self {
        PidBothParams::default().shifter()
    }
}

impl ThresholdShiftParams {
    /// As `pid_both`'s own fields, the PID gains aside: `pid_both` with
    /// these thresholds checks the same ranges, and the error names
    /// `threshold_shift.<field>`.
    pub fn validate(&self) -> Result<(), RangeError> {
        let as_pid_both = PidBothParams {
            down_threshold_rpm: self.down_threshold_rpm,
            up_threshold_rpm: self.up_threshold_rpm,
            persistence_s: self.persistence_s,
            min_interval_s: self.min_interval_s,
            ..PidBothParams::default()
        };
        as_pid_both.validate().map_err(|mut e| {
            e.field = e.field.replace("pid_both.", "threshold_shift.").into();
            e
        })
    }
}

/// The threshold shifter's state for one env (module docs' "The shifter").
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ThresholdShifter {
    /// Time since the last shift, s; infinite before the episode's first.
    since_shift_s: f64,
    /// Direction the error has been beyond (−1 down, +1 up, 0 inside the band).
    beyond: i64,
    /// How long it has been beyond that threshold, s.
    beyond_s: f64,
}

impl Default for ThresholdShifter {
    fn default() -> Self {
        ThresholdShifter {
            since_shift_s: f64::INFINITY,
            beyond: 0,
            beyond_s: 0.0,
        }
    }
}

impl ThresholdShifter {
    /// The shift (−1, 0 or +1 gears) for cadence error `error_rpm` in `gear`,
    /// one control step of `dt_s` after the previous call; advances the state.
    pub(crate) fn shift(
        &mut self,
        p: &ThresholdShiftParams,
        error_rpm: f64,
        gear: usize,
        drivetrain: &Drivetrain,
        dt_s: f64,
    ) -> i64 {
        self.since_shift_s += dt_s;
        let wanted = if error_rpm > p.down_threshold_rpm {
            -1
        } else if -error_rpm > p.up_threshold_rpm {
            1
        } else {
            0
        };
        if wanted == 0 || wanted != self.beyond {
            self.beyond = wanted;
            self.beyond_s = 0.0;
        } else {
            self.beyond_s += dt_s;
        }
        let persisted = self.beyond_s + TIME_TOLERANCE_S >= p.persistence_s;
        let free = self.since_shift_s + TIME_TOLERANCE_S >= p.min_interval_s;
        if wanted == 0 || !persisted || !free {
            return 0;
        }
        let shift = drivetrain.saturate_gear(gear as i64 + wanted) as i64 - gear as i64;
        if shift != 0 {
            self.since_shift_s = 0.0;
            self.beyond = 0;
            self.beyond_s = 0.0;
        }
        shift
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::EnvConfig;

    const DT: f64 = 0.1;

    fn drivetrain() -> Drivetrain {
        EnvConfig::default().drivetrain.build().unwrap().0
    }

    fn params() -> PidBothParams {
        PidBothParams {
            down_threshold_rpm: 5.0,
            up_threshold_rpm: 8.0,
            persistence_s: 0.5,
            min_interval_s: 2.0,
            ..PidBothParams::default()
        }
    }

    /// The shifts of a fresh shifter fed `errors` (rpm) from `gear`, the gear
    /// following the shifts as the env moves it.
    fn run(p: &PidBothParams, mut gear: usize, errors: &[f64]) -> Vec<i64> {
        let d = drivetrain();
        let mut s = ThresholdShifter::default();
        errors
            .iter()
            .map(|&e| {
                let k = s.shift(&p.shifter(), e, gear, &d, DT);
                gear = d.saturate_gear(gear as i64 + k);
                k
            })
            .collect()
    }

    #[test]
    fn the_ride_v3_tuning_is_valid_and_differs_from_the_defaults_only_where_tuned() {
        PID_BOTH_RIDE_V3.validate().unwrap();
        let d = PidBothParams::default();
        assert!(PID_BOTH_RIDE_V3 != d);
        // A production shifter's dwell, as the defaults': above 1 s.
        assert!(PID_BOTH_RIDE_V3.min_interval_s > 1.0 && d.min_interval_s > 1.0);
        // Through JSON, the constant is a `pid_both` configuration like any other.
        let text = serde_json::to_string(&PID_BOTH_RIDE_V3).unwrap();
        let back: PidBothParams = crate::json::from_str(&text).unwrap();
        assert_eq!(back, PID_BOTH_RIDE_V3);
    }

    #[test]
    fn never_shifts_inside_the_hysteresis_band() {
        let p = params();
        // Up to 5 rpm too slow and up to 8 rpm too fast, for a minute.
        let errors: Vec<f64> = (0..600).map(|i| if i % 2 == 0 { 5.0 } else { -8.0 }).collect();
        assert!(run(&p, 5, &errors).iter().all(|&k| k == 0));
        // Asymmetric: −6 rpm is inside the band (up threshold 8), +6 is beyond.
        assert!(run(&p, 5, &[-6.0; 100]).iter().all(|&k| k == 0));
        assert_eq!(run(&p, 8, &[6.0; 100]).iter().filter(|&&k| k != 0).count(), 5);
    }

    #[test]
    fn shifts_only_after_the_persistence_time() {
        let p = params();
        // 0.5 s beyond = the 6th step beyond (the first counts as 0 s).
        let k = run(&p, 5, &[10.0; 6]);
        assert_eq!(k, vec![0, 0, 0, 0, 0, -1]);
        let k = run(&p, 5, &[-10.0; 6]);
        assert_eq!(k, vec![0, 0, 0, 0, 0, 1]);
        // An interruption (a step inside the band) restarts the count.
        let mut errors = vec![10.0; 5];
        errors.push(0.0);
        errors.extend([10.0; 6]);
        let k = run(&p, 5, &errors);
        assert_eq!(k.iter().position(|&k| k != 0), Some(11), "{k:?}");
        // Beyond the other threshold restarts it too.
        let mut errors = vec![10.0; 5];
        errors.extend([-10.0; 6]);
        let k = run(&p, 5, &errors);
        assert_eq!(k.iter().position(|&k| k != 0), Some(10), "{k:?}");
        assert_eq!(k[10], 1);
        // Persistence 0: at the first step beyond.
        let p0 = PidBothParams {
            persistence_s: 0.0,
            ..params()
        };
        assert_eq!(run(&p0, 5, &[10.0; 1]), vec![-1]);
    }

    #[test]
    fn keeps_the_minimum_interval_one_gear_per_shift() {
        let p = PidBothParams {
            persistence_s: 0.0,
            ..params()
        };
        let k = run(&p, 8, &[10.0; 100]);
        let at: Vec<usize> = k
            .iter()
            .enumerate()
            .filter(|(_, &k)| k != 0)
            .map(|(i, _)| i)
            .collect();
        // At once, then every 2 s (20 steps), down from gear 8 to gear 1.
        assert_eq!(at, vec![0, 20, 40, 60, 80]);
        assert!(k.iter().all(|&k| k == 0 || k == -1));
        // Persistence accumulated while the interval blocks shifting.
        let p = params();
        let mut errors = vec![10.0; 6];
        errors.extend([-10.0; 30]);
        let k = run(&p, 5, &errors);
        let at: Vec<usize> = k
            .iter()
            .enumerate()
            .filter(|(_, &k)| k != 0)
            .map(|(i, _)| i)
            .collect();
        assert_eq!(at, vec![5, 25], "{k:?}");
    }

    #[test]
    fn saturates_at_the_cassettes_ends_without_restarting_the_timers() {
        let d = drivetrain();
        let top = d.gear_count();
        let p = PidBothParams {
            persistence_s: 0.0,
            ..params()
        };
        assert!(run(&p, 1, &[10.0; 50]).iter().all(|&k| k == 0));
        assert!(run(&p, top, &[-10.0; 50]).iter().all(|&k| k == 0));
        // Held in gear 1 for 1 s beyond the down threshold, then too fast:
        // the interval has long passed, so it shifts up at once.
        let mut errors = vec![10.0; 10];
        errors.push(-10.0);
        assert_eq!(run(&p, 1, &errors)[10], 1);
    }

    #[test]
    fn bad_parameters_name_the_field_value_and_range() {
        assert!(PidBothParams::default().validate().is_ok());
        let cases = [
            (
                PidBothParams { kp: -1.0, ..params() },
                "pid_both.kp = -1",
                "[0, 100]",
            ),
            (
                PidBothParams {
                    ki: f64::NAN,
                    ..params()
                },
                "pid_both.ki = NaN",
                "[0, 100]",
            ),
            (
                PidBothParams {
                    kd: 101.0,
                    ..params()
                },
                "pid_both.kd = 101",
                "[0, 100]",
            ),
            (
                PidBothParams {
                    down_threshold_rpm: -0.5,
                    ..params()
                },
                "pid_both.down_threshold_rpm = -0.5",
                "[0, 100] rpm",
            ),
            (
                PidBothParams {
                    up_threshold_rpm: f64::INFINITY,
                    ..params()
                },
                "pid_both.up_threshold_rpm = inf",
                "[0, 100] rpm",
            ),
            (
                PidBothParams {
                    persistence_s: 61.0,
                    ..params()
                },
                "pid_both.persistence_s = 61",
                "[0, 60] s",
            ),
            (
                PidBothParams {
                    min_interval_s: 700.0,
                    ..params()
                },
                "pid_both.min_interval_s = 700",
                "[0, 600] s",
            ),
        ];
        for (p, field, range) in cases {
            let m = p.validate().unwrap_err().to_string();
            assert!(m.contains(field) && m.contains(range), "{m}");
        }
    }
}

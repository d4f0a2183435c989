//! Trapezoidal velocity profiles (the time law of UR `movej`/`movel`).
//!
//! A rest-to-rest move of length `D` with speed limit `v` and acceleration limit `a` accelerates
//! at `a`, cruises at `v` and brakes at `a`:
//!
//! * `D ≥ v²/a` (long move, trapezoid): `T = D/v + v/a`, peak speed `v`;
//! * `D < v²/a` (short move, triangle): `T = 2·√(D/a)`, peak speed `√(a·D) < v`.
//!
//! The profile is symmetric in time: `v(t) = v(T − t)`.

use serde::{Deserialize, Serialize};

use crate::error::{Result, RobotError};

/// Duration of the fastest rest-to-rest move of `distance` (absolute value used) under the speed
/// limit `v_max` and acceleration limit `a_max`. Inputs must be finite, limits positive.
pub fn trapezoid_time(distance: f64, v_max: f64, a_max: f64) -> Result<f64> {
    Ok(Trapezoid::fastest(distance, v_max, a_max)?.duration())
}

/// A rest-to-rest trapezoidal (or triangular) velocity profile over `[0, duration]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trapezoid {
    distance: f64,
    accel: f64,
    v_peak: f64,
    t_accel: f64,
    duration: f64,
}

fn check_positive(name: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(
            dispick_core::ParamError::new(name, format!("must be finite and positive, got {v}"))
                .into(),
        )
    }
}

impl Trapezoid {
    /// The fastest profile covering `|distance|` with `|v| ≤ v_max`, `|a| ≤ a_max`.
    pub fn fastest(distance: f64, v_max: f64, a_max: f64) -> Result<Self> {
        check_positive("speed limit", v_max)?;
        check_positive("acceleration limit", a_max)?;
        if !distance.is_finite() {
            return Err(RobotError::InvalidInput(format!(
                "distance must be finite, got {distance}"
            )));
        }
        let d = distance.abs();
        let (v_peak, t_accel, duration) = if d >= v_max * v_max / a_max {
            let ta = v_max / a_max;
            (v_max, ta, d / v_max + ta)
        } else {
            let ta = (d / a_max).sqrt();
            (a_max * ta, ta, 2.0 * ta)
        };
        Ok(Self {
            distance: d,
            accel: a_max,
            v_peak,
            t_accel,
            duration,
        })
    }

    /// The profile covering `|distance|` in exactly `duration` with acceleration `a_max`, cruising
    /// at the (lower) speed that makes the move last `duration`. Fails when `duration` is shorter
    /// than the fastest triangular move `2·√(D/a)`.
    pub fn with_duration(distance: f64, duration: f64, a_max: f64) -> Result<Self> {
        check_positive("acceleration limit", a_max)?;
        if !distance.is_finite() || !duration.is_finite() || duration < 0.0 {
            return Err(RobotError::InvalidInput(format!(
                "distance and duration must be finite (duration >= 0), got {distance}, {duration}"
            )));
        }
        let d = distance.abs();
        if d == 0.0 {
            return Ok(Self {
                distance: 0.0,
                accel: a_max,
                v_peak: 0.0,
                t_accel: 0.0,
                duration,
            });
        }
        let disc = a_max * a_max * duration * duration - 4.0 * a_max * d;
        let t_min = 2.0 * (d / a_max).sqrt();
        if disc < 0.0 && duration < t_min * (1.0 - 1e-12) {
            return Err(RobotError::InvalidInput(format!(
                "duration {duration} s is shorter than the fastest move {t_min} s"
            )));
        }
        // v = (aT − √(a²T² − 4aD)) / 2, written without cancellation.
        let root = disc.max(0.0).sqrt();
        let v = 2.0 * d / (duration + root / a_max);
        let ta = v / a_max;
        Ok(Self {
            distance: d,
            accel: a_max,
            v_peak: v,
            t_accel: ta.min(duration / 2.0),
            duration,
        })
    }

    /// Total duration (s).
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// Distance covered (absolute value of the requested one).
    pub fn distance(&self) -> f64 {
        self.distance
    }

    /// Peak speed reached.
    pub fn peak_velocity(&self) -> f64 {
        self.v_peak
    }

    /// Duration of the acceleration (and of the braking) phase (s).
    pub fn accel_time(&self) -> f64 {
        self.t_accel
    }

    /// `true` when the profile has no cruise phase.
    pub fn is_triangular(&self) -> bool {
        self.duration - 2.0 * self.t_accel <= 1e-12 * self.duration.max(1.0)
    }

    fn cruise_time(&self) -> f64 {
        (self.duration - 2.0 * self.t_accel).max(0.0)
    }

    /// Distance covered at time `t` (clamped to `[0, duration]`).
    pub fn position(&self, t: f64) -> f64 {
        let t = t.clamp(0.0, self.duration);
        let ta = self.t_accel;
        if self.distance == 0.0 {
            return 0.0;
        }
        let a = if ta > 0.0 { self.v_peak / ta } else { 0.0 };
        if t <= ta {
            0.5 * a * t * t
        } else if t <= ta + self.cruise_time() {
            0.5 * a * ta * ta + self.v_peak * (t - ta)
        } else {
            let r = self.duration - t;
            self.distance - 0.5 * a * r * r
        }
    }

    /// Speed at time `t` (0 outside `[0, duration]`).
    pub fn velocity(&self, t: f64) -> f64 {
        if !(0.0..=self.duration).contains(&t) || self.distance == 0.0 {
            return 0.0;
        }
        let ta = self.t_accel;
        if t <= ta {
            self.v_peak * t / ta
        } else if t <= self.duration - ta {
            self.v_peak
        } else {
            self.v_peak * (self.duration - t) / ta
        }
    }

    /// Acceleration at time `t` (0 outside `[0, duration]` and while cruising).
    pub fn acceleration(&self, t: f64) -> f64 {
        if !(0.0..=self.duration).contains(&t) || self.distance == 0.0 || self.t_accel == 0.0 {
            return 0.0;
        }
        let a = self.v_peak / self.t_accel;
        if t < self.t_accel {
            a
        } else if t > self.duration - self.t_accel {
            -a
        } else {
            0.0
        }
    }

    /// The time at which the covered distance reaches `s` (clamped to `[0, distance]`).
    pub fn time_at(&self, s: f64) -> f64 {
        if self.distance == 0.0 {
            return 0.0;
        }
        let s = s.clamp(0.0, self.distance);
        let ta = self.t_accel;
        let a = self.v_peak / ta;
        let sa = 0.5 * a * ta * ta;
        if s <= sa {
            (2.0 * s / a).sqrt()
        } else if s <= self.distance - sa {
            ta + (s - sa) / self.v_peak
        } else {
            self.duration - (2.0 * (self.distance - s) / a).max(0.0).sqrt()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_distance_takes_no_time() {
        let p = Trapezoid::fastest(0.0, 1.0, 1.0).unwrap();
        assert_eq!(p.duration(), 0.0);
        assert_eq!(p.position(1.0), 0.0);
        assert_eq!(p.time_at(0.0), 0.0);
    }

    #[test]
    fn bad_limits_are_errors() {
        assert!(Trapezoid::fastest(1.0, 0.0, 1.0).is_err());
        assert!(Trapezoid::fastest(1.0, 1.0, f64::NAN).is_err());
        assert!(Trapezoid::fastest(f64::INFINITY, 1.0, 1.0).is_err());
        assert!(Trapezoid::with_duration(1.0, 0.5, 1.0).is_err());
    }

    #[test]
    fn time_at_inverts_position() {
        for p in [
            Trapezoid::fastest(0.3, 1.0, 2.0).unwrap(),
            Trapezoid::fastest(3.0, 1.0, 2.0).unwrap(),
            Trapezoid::with_duration(1.0, 5.0, 2.0).unwrap(),
        ] {
            for i in 0..=20 {
                let t = p.duration() * i as f64 / 20.0;
                let s = p.position(t);
                assert!((p.time_at(s) - t).abs() < 1e-9, "{p:?} t={t}");
            }
        }
    }
}

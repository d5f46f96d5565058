//! Plausibility of the vehicle's own sensor values: a reading outside what a road car can do,
//! or one that jumps further from the last accepted reading than the car can change it in the
//! time between (an innovation gate on the signal's rate), is rejected, counted and reported,
//! never dead-reckoned through. The part, [`RateGate`], vets one signal.
//!
//! A gate that rejected a run of readings that agree with one another re-synchronises on them
//! ([`RESYNC_READINGS`]): it is the last accepted reading that was wrong (a bad first frame),
//! not the signal, and a gate that never let the signal back in would silence it for good.
//!
//! The limits are configuration (`[plausibility]`, documented with their reasons in
//! `examples/config/passive.toml`).

use serde::{Deserialize, Serialize};

use crate::config::Check;
use crate::error::Error;
use crate::time::Timestamp;

/// Consecutive rejected readings, each within the rate limit of the one before, after which the
/// gate accepts them as the signal.
pub const RESYNC_READINGS: u32 = 5;

/// The plausibility limits (`[plausibility]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlausibilityConfig {
    /// Largest plausible |wheel speed|, m/s.
    pub max_speed_mps: f64,
    /// Largest plausible rate of change of the wheel speed, m/s^2 (braking / acceleration).
    pub max_speed_rate_mps2: f64,
    /// Largest plausible |steering-wheel angle|, degrees.
    pub max_steering_wheel_deg: f64,
    /// Largest plausible steering-wheel rate, degrees per second.
    pub max_steering_rate_dps: f64,
    /// Largest plausible |acceleration| on any IMU axis, m/s^2.
    pub max_accel_mps2: f64,
    /// Largest plausible |angular rate| on any IMU axis, rad/s.
    pub max_gyro_radps: f64,
    /// Largest plausible rate of change of the yaw rate, rad/s^2.
    pub max_yaw_accel_radps2: f64,
    /// A frame stamped more than this ahead of the newest frame so far is rejected (until
    /// [`RESYNC_READINGS`] consecutive frames confirm the jump), s.
    pub max_time_jump_s: f64,
    /// Besides the rate limit, a reading may differ from the last accepted one by this many
    /// sigmas of the two readings' noise (`can.speed_sigma_mps`; 0.5 degrees for the steering
    /// wheel, 0.01 rad/s for the gyro).
    pub noise_tolerance_sigma: f64,
}

impl Default for PlausibilityConfig {
    fn default() -> Self {
        Self {
            max_speed_mps: 100.0,
            max_speed_rate_mps2: 15.0,
            max_steering_wheel_deg: 900.0,
            max_steering_rate_dps: 1500.0,
            max_accel_mps2: 50.0,
            max_gyro_radps: 5.0,
            max_yaw_accel_radps2: 20.0,
            max_time_jump_s: 60.0,
            noise_tolerance_sigma: 5.0,
        }
    }
}

impl PlausibilityConfig {
    /// Checks every value, naming the key.
    pub fn validate(&self) -> Result<(), Error> {
        let c = Check::at("plausibility");
        c.positive("max_speed_mps", self.max_speed_mps)?;
        c.positive("max_speed_rate_mps2", self.max_speed_rate_mps2)?;
        c.positive("max_steering_wheel_deg", self.max_steering_wheel_deg)?;
        c.positive("max_steering_rate_dps", self.max_steering_rate_dps)?;
        c.positive("max_accel_mps2", self.max_accel_mps2)?;
        c.positive("max_gyro_radps", self.max_gyro_radps)?;
        c.positive("max_yaw_accel_radps2", self.max_yaw_accel_radps2)?;
        c.positive("max_time_jump_s", self.max_time_jump_s)?;
        c.non_negative("noise_tolerance_sigma", self.noise_tolerance_sigma)
    }
}

/// The limits of one signal.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SignalLimits {
    /// Largest plausible |value|.
    pub max_abs: f64,
    /// Largest plausible |rate of change|, per second.
    pub max_rate: f64,
    /// Allowed change on top of the rate limit (the readings' noise).
    pub tolerance: f64,
}

/// Why a reading was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Implausible {
    /// Beyond the signal's largest plausible magnitude.
    OutOfRange,
    /// Further from the last accepted reading than the signal can change in the time between.
    Jump,
}

impl core::fmt::Display for Implausible {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Implausible::OutOfRange => "beyond its plausible range",
            Implausible::Jump => "a jump faster than the car can change it",
        })
    }
}

/// The gate of one signal: vets each reading against its limits and the last accepted reading.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RateGate {
    last: Option<(Timestamp, f64)>,
    /// The run of rejected readings that agree with one another: (last stamp, value, count).
    run: Option<(Timestamp, f64, u32)>,
}

impl RateGate {
    /// Vets a finite `value` at `ts`: `Ok(())` to use it, or why it is implausible.
    ///
    /// ```
    /// use infraloc_core::passive::plausibility::{Implausible, RateGate, SignalLimits};
    /// use infraloc_core::time::Timestamp;
    /// let lim = SignalLimits { max_abs: 100.0, max_rate: 15.0, tolerance: 0.25 };
    /// let mut g = RateGate::default();
    /// let at = |k: i64| Timestamp::from_nanos(k * 10_000_000); // 100 Hz
    /// assert_eq!(g.vet(at(0), 10.0, &lim), Ok(()));
    /// assert_eq!(g.vet(at(1), 200.0, &lim), Err(Implausible::OutOfRange));
    /// assert_eq!(g.vet(at(2), 30.0, &lim), Err(Implausible::Jump));
    /// assert_eq!(g.vet(at(3), 10.1, &lim), Ok(()));
    /// ```
    pub fn vet(
        &mut self,
        ts: Timestamp,
        value: f64,
        lim: &SignalLimits,
    ) -> Result<(), Implausible> {
        if value.abs() > lim.max_abs {
            return Err(Implausible::OutOfRange);
        }
        let within = |t0: Timestamp, v0: f64| {
            let dt = ts.secs_since(t0).abs();
            (value - v0).abs() <= lim.max_rate * dt + lim.tolerance
        };
        match self.last {
            Some((t0, v0)) if !within(t0, v0) => {
                let n = match self.run {
                    Some((tr, vr, n)) if within(tr, vr) => n + 1,
                    _ => 1,
                };
                if n >= RESYNC_READINGS {
                    self.accept(ts, value);
                    return Ok(());
                }
                self.run = Some((ts, value, n));
                Err(Implausible::Jump)
            }
            _ => {
                self.accept(ts, value);
                Ok(())
            }
        }
    }

    fn accept(&mut self, ts: Timestamp, value: f64) {
        self.last = Some((ts, value));
        self.run = None;
    }
}

/// Watches the frame clock: a frame stamped more than `max_time_jump_s` ahead of the newest
/// accepted stamp is rejected, unless [`RESYNC_READINGS`] consecutive frames all are (the log's
/// clock really jumped).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ClockGate {
    newest: Option<Timestamp>,
    jumped: u32,
}

impl ClockGate {
    /// Whether a frame stamped `ts` may enter; `Err(newest)` when it is rejected as a jump.
    ///
    /// ```
    /// use infraloc_core::passive::plausibility::ClockGate;
    /// use infraloc_core::time::Timestamp;
    /// let mut g = ClockGate::default();
    /// let s = Timestamp::from_secs_f64;
    /// assert!(g.admit(s(1.0), 60.0).is_ok());
    /// assert_eq!(g.admit(s(1e6), 60.0), Err(s(1.0)));
    /// assert!(g.admit(s(1.01), 60.0).is_ok());
    /// ```
    pub fn admit(&mut self, ts: Timestamp, max_jump_s: f64) -> Result<(), Timestamp> {
        match self.newest {
            Some(n) if ts.secs_since(n) > max_jump_s => {
                self.jumped += 1;
                if self.jumped < RESYNC_READINGS {
                    return Err(n);
                }
                self.jumped = 0;
                self.newest = Some(ts);
                Ok(())
            }
            _ => {
                self.jumped = 0;
                self.newest = Some(self.newest.map_or(ts, |n| n.max(ts)));
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gate_resyncs_on_a_run_of_consistent_readings() {
        let lim = SignalLimits { max_abs: 100.0, max_rate: 15.0, tolerance: 0.25 };
        let mut g = RateGate::default();
        let at = |k: i64| Timestamp::from_nanos(k * 10_000_000);
        // A wrong first reading: the true signal is rejected RESYNC_READINGS - 1 times, then
        // accepted.
        assert_eq!(g.vet(at(0), 80.0, &lim), Ok(()));
        for k in 1..RESYNC_READINGS as i64 {
            assert_eq!(g.vet(at(k), 10.0, &lim), Err(Implausible::Jump), "{k}");
        }
        assert_eq!(g.vet(at(RESYNC_READINGS as i64), 10.0, &lim), Ok(()));
        assert_eq!(g.vet(at(10), 10.05, &lim), Ok(()));
    }

    #[test]
    fn a_real_clock_jump_is_accepted_after_a_run() {
        let mut g = ClockGate::default();
        let s = Timestamp::from_secs_f64;
        assert!(g.admit(s(0.0), 60.0).is_ok());
        for k in 1..RESYNC_READINGS {
            assert!(g.admit(s(100.0 + k as f64 * 0.01), 60.0).is_err());
        }
        assert!(g.admit(s(100.1), 60.0).is_ok());
        assert!(g.admit(s(100.2), 60.0).is_ok());
    }

    #[test]
    fn bad_limits_are_named() {
        let c = PlausibilityConfig { max_time_jump_s: 0.0, ..PlausibilityConfig::default() };
        assert!(
            matches!(c.validate(), Err(Error::Config { key, .. }) if key == "plausibility.max_time_jump_s")
        );
    }
}

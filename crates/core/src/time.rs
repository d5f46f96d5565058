//! Time: nanosecond timestamps and durations.
//!
//! Every measurement in infraloc carries a [`Timestamp`]: signed nanoseconds since an epoch that
//! the data source chooses (the log start, the UNIX epoch, GPS time...). Integer nanoseconds keep
//! ordering exact and make logs replay bit-for-bit; conversion to seconds (`f64`) happens only
//! where the maths needs a `dt`.

use core::fmt;
use core::ops::{Add, Sub};

use serde::{Deserialize, Serialize};

/// A point in time, in integer nanoseconds since a source-defined epoch.
///
/// ```
/// use infraloc_core::time::{Timestamp, Duration};
/// let t0 = Timestamp::from_nanos(1_000_000_000);
/// let t1 = t0 + Duration::from_secs_f64(0.05);
/// assert_eq!((t1 - t0).as_secs_f64(), 0.05);
/// assert_eq!(t1.as_nanos(), 1_050_000_000);
/// ```
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
#[serde(transparent)]
pub struct Timestamp(i64);

/// A signed span of time in integer nanoseconds.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
#[serde(transparent)]
pub struct Duration(i64);

const NANOS_PER_SEC: f64 = 1e9;

impl Timestamp {
    /// The epoch itself (0 ns).
    pub const ZERO: Timestamp = Timestamp(0);

    /// A timestamp from integer nanoseconds since the epoch.
    pub const fn from_nanos(ns: i64) -> Self {
        Timestamp(ns)
    }

    /// A timestamp from seconds since the epoch, rounded to the nearest nanosecond.
    ///
    /// ```
    /// # use infraloc_core::time::Timestamp;
    /// assert_eq!(Timestamp::from_secs_f64(1.5).as_nanos(), 1_500_000_000);
    /// ```
    pub fn from_secs_f64(s: f64) -> Self {
        Timestamp((s * NANOS_PER_SEC).round() as i64)
    }

    /// Nanoseconds since the epoch.
    pub const fn as_nanos(self) -> i64 {
        self.0
    }

    /// Seconds since the epoch (lossy above about 104 days at nanosecond resolution).
    pub fn as_secs_f64(self) -> f64 {
        self.0 as f64 / NANOS_PER_SEC
    }

    /// Seconds from `earlier` to `self` (negative when `self` is earlier).
    ///
    /// ```
    /// # use infraloc_core::time::Timestamp;
    /// let a = Timestamp::from_nanos(0);
    /// let b = Timestamp::from_nanos(250_000_000);
    /// assert_eq!(b.secs_since(a), 0.25);
    /// ```
    pub fn secs_since(self, earlier: Timestamp) -> f64 {
        (self - earlier).as_secs_f64()
    }
}

impl Duration {
    /// Zero length.
    pub const ZERO: Duration = Duration(0);

    /// A duration of integer nanoseconds.
    pub const fn from_nanos(ns: i64) -> Self {
        Duration(ns)
    }

    /// A duration of integer milliseconds.
    pub const fn from_millis(ms: i64) -> Self {
        Duration(ms * 1_000_000)
    }

    /// A duration from seconds, rounded to the nearest nanosecond.
    pub fn from_secs_f64(s: f64) -> Self {
        Duration((s * NANOS_PER_SEC).round() as i64)
    }

    /// Nanoseconds.
    pub const fn as_nanos(self) -> i64 {
        self.0
    }

    /// Seconds.
    pub fn as_secs_f64(self) -> f64 {
        self.0 as f64 / NANOS_PER_SEC
    }
}

impl Add<Duration> for Timestamp {
    type Output = Timestamp;
    fn add(self, d: Duration) -> Timestamp {
        Timestamp(self.0 + d.0)
    }
}

impl Sub<Duration> for Timestamp {
    type Output = Timestamp;
    fn sub(self, d: Duration) -> Timestamp {
        Timestamp(self.0 - d.0)
    }
}

impl Sub for Timestamp {
    type Output = Duration;
    fn sub(self, other: Timestamp) -> Duration {
        Duration(self.0 - other.0)
    }
}

impl Add for Duration {
    type Output = Duration;
    fn add(self, d: Duration) -> Duration {
        Duration(self.0 + d.0)
    }
}

impl fmt::Display for Timestamp {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:.9} s", self.as_secs_f64())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ordering_and_arithmetic_are_exact() {
        let a = Timestamp::from_nanos(7);
        let b = a + Duration::from_nanos(3);
        assert!(b > a);
        assert_eq!(b - a, Duration::from_nanos(3));
        assert_eq!(b - Duration::from_nanos(3), a);
        assert_eq!(Duration::from_millis(2).as_nanos(), 2_000_000);
        assert_eq!(a.secs_since(b), -3e-9);
    }
}

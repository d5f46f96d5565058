//! Angles: wrapping and unit conversion.
//!
//! infraloc's yaw is counter-clockwise from East (the ENU x axis), in radians, wrapped to
//! (-pi, pi]. Every angle difference in a residual goes through [`wrap_angle`].

use core::f64::consts::PI;

/// Wraps an angle in radians to (-pi, pi].
///
/// ```
/// use infraloc_core::angle::wrap_angle;
/// use std::f64::consts::PI;
/// assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
/// assert_eq!(wrap_angle(-PI), PI);
/// assert_eq!(wrap_angle(0.25), 0.25);
/// ```
pub fn wrap_angle(a: f64) -> f64 {
    if a > -PI && a <= PI {
        return a;
    }
    let w = a.rem_euclid(2.0 * PI); // [0, 2pi)
    if w > PI { w - 2.0 * PI } else { w }
}

/// Wraps an angle in degrees to (-180, 180] (exact for values already in range).
///
/// ```
/// use infraloc_core::angle::wrap_deg;
/// assert_eq!(wrap_deg(270.0), -90.0);
/// assert_eq!(wrap_deg(-180.0), 180.0);
/// assert_eq!(wrap_deg(180.0), 180.0);
/// assert_eq!(wrap_deg(-450.0), -90.0);
/// assert_eq!(wrap_deg(720.0), 0.0);
/// ```
pub fn wrap_deg(deg: f64) -> f64 {
    if deg > -180.0 && deg <= 180.0 {
        return deg;
    }
    let r = deg.rem_euclid(360.0);
    if r > 180.0 { r - 360.0 } else { r }
}

/// Converts a compass heading (degrees clockwise from North) to an ENU yaw (radians,
/// counter-clockwise from East, wrapped). Use only at I/O edges.
///
/// ```
/// use infraloc_core::angle::yaw_from_heading_deg;
/// assert!((yaw_from_heading_deg(90.0)).abs() < 1e-12); // due East
/// assert!((yaw_from_heading_deg(0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-12); // North
/// ```
pub fn yaw_from_heading_deg(heading_deg: f64) -> f64 {
    wrap_angle((90.0 - heading_deg).to_radians())
}

/// Converts an ENU yaw (radians, counter-clockwise from East) to a compass heading in degrees
/// clockwise from North, in [0, 360). Use only at I/O edges.
///
/// ```
/// use infraloc_core::angle::heading_deg_from_yaw;
/// assert!((heading_deg_from_yaw(0.0) - 90.0).abs() < 1e-12);
/// ```
pub fn heading_deg_from_yaw(yaw_rad: f64) -> f64 {
    (90.0 - yaw_rad.to_degrees()).rem_euclid(360.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn wrap_is_in_range_and_equivalent(a in -1e4f64..1e4) {
            let w = wrap_angle(a);
            prop_assert!(w > -PI && w <= PI);
            prop_assert!(((a - w) / (2.0 * PI)).fract().abs() < 1e-9
                || (1.0 - ((a - w) / (2.0 * PI)).fract().abs()) < 1e-9);
        }

        #[test]
        fn heading_round_trip(h in 0.0f64..359.999) {
            let back = heading_deg_from_yaw(yaw_from_heading_deg(h));
            prop_assert!((back - h).abs() < 1e-9);
        }
    }
}

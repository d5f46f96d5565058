//! Geodesy: exact WGS84 geodetic <-> ECEF <-> local ENU conversion (no flat-earth shortcut).
//!
//! WGS84 coordinates appear only at the edges (sign database, RTK ground truth, configs); inside,
//! everything is in a local East-North-Up tangent plane ([`LocalTangentPlane`]) about a
//! configured origin.

use nalgebra::{Matrix3, Vector3};

use crate::error::Error;
use crate::frames::{Enu, Point3};

/// WGS84 semi-major axis, metres.
pub const WGS84_A: f64 = 6_378_137.0;
/// WGS84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// WGS84 first eccentricity squared, e^2 = f (2 - f).
pub const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);

/// A WGS84 geodetic position: latitude and longitude in radians, ellipsoidal height in metres.
///
/// ```
/// use infraloc_core::geo::Geodetic;
/// let p = Geodetic::from_degrees(30.6185, -96.3365, 100.0).unwrap();
/// assert!((p.lat_deg() - 30.6185).abs() < 1e-12);
/// assert!(Geodetic::from_degrees(91.0, 0.0, 0.0).is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Geodetic {
    /// Geodetic latitude, radians, in [-pi/2, pi/2].
    pub lat_rad: f64,
    /// Longitude, radians, in [-pi, pi].
    pub lon_rad: f64,
    /// Height above the WGS84 ellipsoid, metres.
    pub height_m: f64,
}

/// An Earth-Centred Earth-Fixed (WGS84) position, metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ecef(pub Vector3<f64>);

impl Geodetic {
    /// From degrees and metres, validated.
    pub fn from_degrees(lat_deg: f64, lon_deg: f64, height_m: f64) -> Result<Self, Error> {
        if !(lat_deg.is_finite() && (-90.0..=90.0).contains(&lat_deg)) {
            return Err(Error::Latitude(lat_deg));
        }
        if !(lon_deg.is_finite() && (-180.0..=180.0).contains(&lon_deg)) {
            return Err(Error::Longitude(lon_deg));
        }
        if !height_m.is_finite() {
            return Err(Error::Height(height_m));
        }
        Ok(Self { lat_rad: lat_deg.to_radians(), lon_rad: lon_deg.to_radians(), height_m })
    }

    /// Latitude in degrees.
    pub fn lat_deg(&self) -> f64 {
        self.lat_rad.to_degrees()
    }

    /// Longitude in degrees.
    pub fn lon_deg(&self) -> f64 {
        self.lon_rad.to_degrees()
    }

    /// Exact conversion to ECEF.
    ///
    /// ```
    /// use infraloc_core::geo::{Geodetic, WGS84_A};
    /// let e = Geodetic::from_degrees(0.0, 0.0, 0.0).unwrap().to_ecef();
    /// assert!((e.0.x - WGS84_A).abs() < 1e-9);
    /// ```
    pub fn to_ecef(&self) -> Ecef {
        let (sl, cl) = self.lat_rad.sin_cos();
        let (so, co) = self.lon_rad.sin_cos();
        let n = WGS84_A / (1.0 - WGS84_E2 * sl * sl).sqrt();
        Ecef(Vector3::new(
            (n + self.height_m) * cl * co,
            (n + self.height_m) * cl * so,
            (n * (1.0 - WGS84_E2) + self.height_m) * sl,
        ))
    }
}

impl Ecef {
    /// Exact conversion to geodetic coordinates (fixed-point iteration on latitude with the
    /// pole-safe height formula; converges to machine precision in a few steps for any point
    /// outside the Earth's core).
    ///
    /// ```
    /// use infraloc_core::geo::Geodetic;
    /// let g = Geodetic::from_degrees(45.0, 7.0, 1234.5).unwrap();
    /// let back = g.to_ecef().to_geodetic();
    /// assert!((back.lat_deg() - 45.0).abs() < 1e-11 && (back.height_m - 1234.5).abs() < 1e-6);
    /// ```
    pub fn to_geodetic(&self) -> Geodetic {
        let (x, y, z) = (self.0.x, self.0.y, self.0.z);
        let p = (x * x + y * y).sqrt();
        let lon = y.atan2(x);
        let mut lat = z.atan2(p * (1.0 - WGS84_E2));
        let mut h = 0.0;
        for _ in 0..20 {
            let (sl, cl) = lat.sin_cos();
            let n = WGS84_A / (1.0 - WGS84_E2 * sl * sl).sqrt();
            h = p * cl + z * sl - WGS84_A * (1.0 - WGS84_E2 * sl * sl).sqrt();
            let next = z.atan2(p * (1.0 - WGS84_E2 * n / (n + h)));
            let done = (next - lat).abs() < 1e-15;
            lat = next;
            if done {
                break;
            }
        }
        let (sl, cl) = lat.sin_cos();
        h = if h.is_finite() {
            p * cl + z * sl - WGS84_A * (1.0 - WGS84_E2 * sl * sl).sqrt()
        } else {
            h
        };
        Geodetic { lat_rad: lat, lon_rad: lon, height_m: h }
    }
}

/// A local East-North-Up tangent plane at a WGS84 origin.
///
/// ```
/// use infraloc_core::geo::{Geodetic, LocalTangentPlane};
/// let origin = Geodetic::from_degrees(30.6185, -96.3365, 100.0).unwrap();
/// let ltp = LocalTangentPlane::new(origin);
/// let p = Geodetic::from_degrees(30.6195, -96.3365, 100.0).unwrap();
/// let enu = ltp.enu_from_geodetic(&p);
/// assert!(enu.x().abs() < 1e-6 && (enu.y() - 110.86).abs() < 0.05); // ~111 m north
/// let back = ltp.geodetic_from_enu(&enu);
/// assert!((back.lat_deg() - 30.6195).abs() < 1e-11);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalTangentPlane {
    origin: Geodetic,
    origin_ecef: Vector3<f64>,
    /// Rotation ECEF -> ENU (rows: east, north, up unit vectors in ECEF).
    enu_from_ecef_rot: Matrix3<f64>,
}

impl LocalTangentPlane {
    /// A tangent plane at `origin`.
    pub fn new(origin: Geodetic) -> Self {
        let (sl, cl) = origin.lat_rad.sin_cos();
        let (so, co) = origin.lon_rad.sin_cos();
        #[rustfmt::skip]
        let rot = Matrix3::new(
            -so,       co,      0.0,
            -sl * co, -sl * so, cl,
            cl * co,   cl * so, sl,
        );
        Self { origin, origin_ecef: origin.to_ecef().0, enu_from_ecef_rot: rot }
    }

    /// The origin.
    pub fn origin(&self) -> Geodetic {
        self.origin
    }

    /// ECEF -> ENU point.
    pub fn enu_from_ecef(&self, p: &Ecef) -> Point3<Enu> {
        Point3::from_coords(self.enu_from_ecef_rot * (p.0 - self.origin_ecef))
    }

    /// ENU point -> ECEF.
    pub fn ecef_from_enu(&self, p: &Point3<Enu>) -> Ecef {
        Ecef(self.enu_from_ecef_rot.transpose() * p.coords + self.origin_ecef)
    }

    /// Geodetic -> ENU point.
    pub fn enu_from_geodetic(&self, p: &Geodetic) -> Point3<Enu> {
        self.enu_from_ecef(&p.to_ecef())
    }

    /// ENU point -> geodetic.
    pub fn geodetic_from_enu(&self, p: &Point3<Enu>) -> Geodetic {
        self.ecef_from_enu(p).to_geodetic()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn geodetic_ecef_round_trip(lat in -89.999f64..89.999, lon in -180.0f64..180.0, h in -500.0f64..20_000.0) {
            let g = Geodetic::from_degrees(lat, lon, h).unwrap();
            let b = g.to_ecef().to_geodetic();
            prop_assert!((b.lat_deg() - lat).abs() < 1e-10);
            prop_assert!((crate::angle::wrap_angle(b.lon_rad - g.lon_rad)).abs() < 1e-12);
            prop_assert!((b.height_m - h).abs() < 1e-5);
        }
    }

    #[test]
    fn poles_do_not_break() {
        for lat in [90.0, -90.0] {
            let g = Geodetic::from_degrees(lat, 10.0, 50.0).unwrap();
            let b = g.to_ecef().to_geodetic();
            assert!((b.lat_deg() - lat).abs() < 1e-9);
            assert!((b.height_m - 50.0).abs() < 1e-6);
        }
    }
}

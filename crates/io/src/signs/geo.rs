//! Minimal WGS84 geodetic -> ECEF -> local ENU projection, private to the sign
//! database.
//!
// TODO: use infraloc_core::geo once merged (and delete this module).

/// WGS84 semi-major axis (m).
const WGS84_A: f64 = 6_378_137.0;
/// WGS84 flattening.
const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// First eccentricity squared, e^2 = f (2 - f).
const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);

/// WGS84 geodetic (latitude, longitude in degrees, ellipsoidal height in m) to
/// Earth-centred Earth-fixed Cartesian coordinates (m).
pub(crate) fn geodetic_to_ecef(lat_deg: f64, lon_deg: f64, height_m: f64) -> [f64; 3] {
    let (sin_lat, cos_lat) = lat_deg.to_radians().sin_cos();
    let (sin_lon, cos_lon) = lon_deg.to_radians().sin_cos();
    // Prime-vertical radius of curvature.
    let n = WGS84_A / (1.0 - WGS84_E2 * sin_lat * sin_lat).sqrt();
    [
        (n + height_m) * cos_lat * cos_lon,
        (n + height_m) * cos_lat * sin_lon,
        (n * (1.0 - WGS84_E2) + height_m) * sin_lat,
    ]
}

/// A local East-North-Up tangent frame at a geodetic origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct EnuFrame {
    origin_ecef: [f64; 3],
    sin_lat: f64,
    cos_lat: f64,
    sin_lon: f64,
    cos_lon: f64,
}

impl EnuFrame {
    /// The frame tangent to the ellipsoid normal at the given origin.
    pub(crate) fn new(lat_deg: f64, lon_deg: f64, height_m: f64) -> Self {
        let (sin_lat, cos_lat) = lat_deg.to_radians().sin_cos();
        let (sin_lon, cos_lon) = lon_deg.to_radians().sin_cos();
        Self {
            origin_ecef: geodetic_to_ecef(lat_deg, lon_deg, height_m),
            sin_lat,
            cos_lat,
            sin_lon,
            cos_lon,
        }
    }

    /// ENU coordinates (east, north, up in m) of a geodetic point: the ECEF
    /// offset from the origin rotated into the local frame.
    pub(crate) fn enu_of(&self, lat_deg: f64, lon_deg: f64, height_m: f64) -> [f64; 3] {
        let p = geodetic_to_ecef(lat_deg, lon_deg, height_m);
        let dx = p[0] - self.origin_ecef[0];
        let dy = p[1] - self.origin_ecef[1];
        let dz = p[2] - self.origin_ecef[2];
        let east = -self.sin_lon * dx + self.cos_lon * dy;
        let north = -self.sin_lat * self.cos_lon * dx - self.sin_lat * self.sin_lon * dy
            + self.cos_lat * dz;
        let up =
            self.cos_lat * self.cos_lon * dx + self.cos_lat * self.sin_lon * dy + self.sin_lat * dz;
        [east, north, up]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn ecef_of_reference_points() {
        let p = geodetic_to_ecef(0.0, 0.0, 0.0);
        assert!(close(p[0], WGS84_A, 1e-9) && close(p[1], 0.0, 1e-9) && close(p[2], 0.0, 1e-9));
        // North pole: z = b = a (1 - f).
        let b = WGS84_A * (1.0 - WGS84_F);
        let p = geodetic_to_ecef(90.0, 0.0, 0.0);
        assert!(close(p[0], 0.0, 1e-6) && close(p[2], b, 1e-6), "{p:?}");
        assert!(close(b, 6_356_752.314_245, 1e-6));
        // lon 90 E, 100 m up: on the +y axis.
        let p = geodetic_to_ecef(0.0, 90.0, 100.0);
        assert!(close(p[0], 0.0, 1e-6) && close(p[1], WGS84_A + 100.0, 1e-6));
    }

    #[test]
    fn ecef_matches_proj_reference() {
        // Reference from PROJ 9.1 (`cs2cs -f %.4f EPSG:4979 EPSG:4978`):
        // 30.6185 N, 96.3365 W, 100 m.
        let p = geodetic_to_ecef(30.6185, -96.3365, 100.0);
        let expected = [-606_330.291_2, -5_460_178.035_0, 3_229_617.915_4];
        for k in 0..3 {
            assert!(close(p[k], expected[k], 1e-3), "{p:?} vs {expected:?}");
        }
    }

    #[test]
    fn enu_matches_proj_topocentric_reference() {
        // Reference from PROJ 9.1: `cct +proj=pipeline +step +proj=cart +ellps=WGS84
        // +step +proj=topocentric +ellps=WGS84 +lat_0=30.6 +lon_0=-96.3 +h_0=50`.
        let frame = EnuFrame::new(30.6, -96.3, 50.0);
        let p = frame.enu_of(30.6185, -96.3365, 100.0);
        let expected = [-3_499.760_416, 2_051.561_016, 48.709_367];
        for k in 0..3 {
            assert!(close(p[k], expected[k], 1e-5), "{p:?} vs {expected:?}");
        }
    }

    #[test]
    fn enu_small_offsets_follow_radii_of_curvature() {
        let (lat, lon, h) = (30.6185, -96.3365, 100.0);
        let frame = EnuFrame::new(lat, lon, h);
        let origin = frame.enu_of(lat, lon, h);
        assert!(origin.iter().all(|c| c.abs() < 1e-9), "{origin:?}");

        // Straight up.
        let up = frame.enu_of(lat, lon, h + 10.0);
        assert!(close(up[0], 0.0, 1e-9) && close(up[1], 0.0, 1e-9) && close(up[2], 10.0, 1e-9));

        let sin_lat = lat.to_radians().sin();
        let w = (1.0 - WGS84_E2 * sin_lat * sin_lat).sqrt();
        let n_radius = WGS84_A / w;
        let m_radius = WGS84_A * (1.0 - WGS84_E2) / (w * w * w);

        // A micro-degree east: east = (N + h) cos(lat) dlon.
        let dlon = 1e-6_f64;
        let e = frame.enu_of(lat, lon + dlon, h);
        let expected_e = (n_radius + h) * lat.to_radians().cos() * dlon.to_radians();
        assert!(close(e[0], expected_e, 1e-6), "{} vs {expected_e}", e[0]);
        assert!(close(e[1], 0.0, 1e-6) && close(e[2], 0.0, 1e-6));

        // A micro-degree north: north = (M + h) dlat.
        let n = frame.enu_of(lat + dlon, lon, h);
        let expected_n = (m_radius + h) * dlon.to_radians();
        assert!(close(n[1], expected_n, 1e-6), "{} vs {expected_n}", n[1]);
        assert!(close(n[0], 0.0, 1e-6) && close(n[2], 0.0, 1e-6));
    }
}

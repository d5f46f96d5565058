//! The radar front-end: a road-side radar's object list (or raw points) -> radar detections in
//! the radar's own polar coordinates with its calibrated pose attached, so the tracker updates
//! in range / azimuth / radial velocity (docs/design.md 3, "Radar").
//!
//! Each return (range `r`, azimuth `az` counter-clockwise from the boresight, radial velocity)
//! is dropped and counted when a number is not finite or the range negative
//! ([`DropReason::InvalidReturn`]), when `|az|` exceeds half the field of view
//! ([`DropReason::OutsideFov`]) or `r > max_range_m` ([`DropReason::BeyondRange`]). Kept, its
//! covariance is `diag(sigma_r^2, sigma_az^2, sigma_rdot^2)` with `sigma_r` from
//! [`radar_range_sigma_m`] (a floor plus a fraction of the range) and `sigma_az` from
//! [`radar_azimuth_sigma_rad`] (growing toward the edges of the field of view, as the array's
//! aperture shrinks with `cos az`), all three scaled by [`radar_low_snr_factor`] when the
//! radar has a `low_snr_knee_db` (a NaN SNR is then [`DropReason::InvalidReturn`]). The radial
//! velocity is passed on when `use_range_rate`.
//!
//! Raw points (`RadarPoints`) are converted one by one like objects: a vehicle may give several,
//! which the tracker's association must absorb (no clustering here).
//!
//! [`radar_position_enu`] gives a radar detection's ENU position and its covariance through
//! the polar -> Cartesian Jacobian, for track initiation and plots.

use std::ops::AddAssign;

use nalgebra::{Matrix2, Matrix3, Vector2};

use super::config::RadarSpec;
use super::outcome::{DropReason, ScanOutcome};
use super::resolved::on_pack_clock;
use crate::angle::wrap_angle;
use crate::frames::{Enu, Point2, Pose2, Radar};
use crate::linalg::Matrix;
use crate::models::noise::{radar_azimuth_sigma_rad, radar_low_snr_factor, radar_range_sigma_m};
use crate::stream::RadarPoint;
use crate::time::Timestamp;
use crate::track::{Detection, DetectionMeasurement, Scan};

/// The class label of a radar detection (a radar gives none).
pub const RADAR_CLASS: &str = "unknown";

/// Turns one configured radar's returns into radar detections (one verb: converts).
#[derive(Debug, Clone, PartialEq)]
pub struct RadarFrontEnd {
    spec: RadarSpec,
}

impl RadarFrontEnd {
    /// The front-end of a resolved radar.
    pub fn new(spec: RadarSpec) -> Self {
        RadarFrontEnd { spec }
    }

    /// The radar this front-end serves.
    pub fn spec(&self) -> &RadarSpec {
        &self.spec
    }

    /// Converts the returns of one radar frame taken at `stamp` (the radar's clock; the
    /// configured time offset is added) into a [`Scan`] of radar detections and the drop counts.
    pub fn convert<'a>(
        &self,
        stamp: Timestamp,
        returns: impl IntoIterator<Item = &'a RadarPoint>,
    ) -> ScanOutcome {
        let stamp = on_pack_clock(stamp, self.spec.time_offset);
        let mut out =
            ScanOutcome::empty(Scan { stamp, sensor: self.spec.id.clone(), detections: vec![] });
        for p in returns {
            match self.measurement(p) {
                Ok(measurement) => out.scan.detections.push(Detection {
                    stamp,
                    sensor: self.spec.id.clone(),
                    class: RADAR_CLASS.to_string(),
                    score: 1.0,
                    measurement,
                    systematic_cov: self.systematic_cov(p),
                }),
                Err(reason) => out.dropped.add(reason),
            }
        }
        out
    }

    fn measurement(&self, p: &RadarPoint) -> Result<DetectionMeasurement, DropReason> {
        let s = &self.spec;
        let rate_ok = !s.use_range_rate || p.range_rate_mps.is_finite();
        let snr_ok = s.low_snr_knee_db.is_none() || p.snr_db.is_finite();
        if !(p.range_m.is_finite() && p.azimuth_rad.is_finite() && rate_ok && snr_ok)
            || p.range_m < 0.0
        {
            return Err(DropReason::InvalidReturn);
        }
        let az = wrap_angle(p.azimuth_rad);
        if az.abs() > s.half_fov_rad {
            return Err(DropReason::OutsideFov);
        }
        if p.range_m > s.max_range_m {
            return Err(DropReason::BeyondRange);
        }
        let low = s.low_snr_knee_db.map_or(1.0, |k| radar_low_snr_factor(p.snr_db, k));
        let sr = low * radar_range_sigma_m(p.range_m, s.range_sigma_m, s.range_sigma_per_m);
        let sa = low * radar_azimuth_sigma_rad(az, s.azimuth_sigma_rad);
        let srr = low * s.range_rate_sigma_mps;
        let mut cov = Matrix3::from_diagonal(&nalgebra::Vector3::new(sr * sr, sa * sa, srr * srr));
        if let Some(e) = &s.extrinsics_cov {
            let j = polar_from_extrinsics_jacobian(&s.enu_from_radar, p.range_m, az);
            cov.fixed_view_mut::<2, 2>(0, 0).add_assign(&(j * e * j.transpose()));
        }
        Ok(DetectionMeasurement::Radar {
            enu_from_radar: s.enu_from_radar,
            range_m: p.range_m,
            azimuth_rad: az,
            range_rate_mps: s.use_range_rate.then_some(p.range_rate_mps),
            cov,
        })
    }
}

impl RadarFrontEnd {
    /// The ENU covariance its extrinsics' error gives a return (`J E J^T`, `J` the world
    /// point's `d(x, y) / d(P_east, P_north, theta)` = `[I | perp(x - P)]`): common to every
    /// return of an object, so not averaged away (`Detection::systematic_cov`). `None`
    /// without an extrinsics covariance.
    fn systematic_cov(&self, p: &RadarPoint) -> Option<Matrix<2, 2>> {
        let e = self.spec.extrinsics_cov.as_ref()?;
        let pose = &self.spec.enu_from_radar;
        let bearing = pose.yaw + p.azimuth_rad;
        let d = nalgebra::Vector2::new(p.range_m * bearing.cos(), p.range_m * bearing.sin());
        let j = Matrix::<2, 3>::new(1.0, 0.0, -d.y, 0.0, 1.0, d.x);
        Some(j * e * j.transpose())
    }
}

/// `d(range, azimuth) / d(P_east, P_north, theta)` of a fixed world point seen at `range_m`,
/// `azimuth_rad` by a radar whose extrinsics are off by `(dP, dtheta)`: the extrinsics'
/// uncertainty as seen by one return (the calibration's error is a bias common to all returns,
/// carried here as noise of each). The point in the radar frame moves by `-R(theta)^T dP` and
/// turns by `-dtheta`: `dr = -u . R^T dP`, `daz = -(n . R^T dP) / r - dtheta` with `u` the line of
/// sight and `n` its normal in the radar frame. A return at zero range has no azimuth
/// sensitivity to `P` (its row is left at the `theta` term).
pub fn polar_from_extrinsics_jacobian(
    enu_from_radar: &Pose2<Enu, Radar>,
    range_m: f64,
    azimuth_rad: f64,
) -> Matrix<2, 3> {
    let (s, c) = azimuth_rad.sin_cos();
    let rt = enu_from_radar.rotation().matrix().transpose();
    let u = Vector2::new(c, s).transpose() * rt;
    let n = Vector2::new(-s, c).transpose() * rt;
    let inv_r = if range_m > MIN_RANGE_FOR_BEARING_M { 1.0 / range_m } else { 0.0 };
    Matrix::<2, 3>::new(-u[0], -u[1], 0.0, -n[0] * inv_r, -n[1] * inv_r, -1.0)
}

/// Nearest range at which a return's azimuth is taken to depend on the radar's position, m
/// (below it the bearing of a point at the antenna is undefined).
const MIN_RANGE_FOR_BEARING_M: f64 = 0.1;

/// The ENU position of a radar return and its covariance, `J cov_(r, az) J^T` with the polar ->
/// Cartesian Jacobian `J = R(theta) [[cos az, -r sin az], [sin az, r cos az]]` (the radial
/// velocity plays no part).
///
/// ```
/// use infraloc_core::frames::{Enu, Pose2, Radar};
/// use infraloc_core::linalg::Matrix;
/// use infraloc_core::pack::radar_position_enu;
/// // A radar at (10, -5) looking north; a return 20 m ahead, 0.1 m / 0.01 rad sigma.
/// let pose = Pose2::<Enu, Radar>::new(10.0, -5.0, std::f64::consts::FRAC_PI_2);
/// let cov = Matrix::<3, 3>::from_diagonal(&[0.01, 1e-4, 0.01].into());
/// let (p, c) = radar_position_enu(&pose, 20.0, 0.0, &cov);
/// assert!((p.x() - 10.0).abs() < 1e-12 && (p.y() - 15.0).abs() < 1e-12);
/// // Along the boresight (north) the range sigma, across it r * sigma_az = 0.2 m.
/// assert!((c[(1, 1)] - 0.01).abs() < 1e-12 && (c[(0, 0)] - 0.04).abs() < 1e-12);
/// ```
pub fn radar_position_enu(
    enu_from_radar: &Pose2<Enu, Radar>,
    range_m: f64,
    azimuth_rad: f64,
    cov: &Matrix<3, 3>,
) -> (Point2<Enu>, Matrix<2, 2>) {
    let (s, c) = azimuth_rad.sin_cos();
    let local = Point2::<Radar>::new(range_m * c, range_m * s);
    let polar = Matrix2::new(c, -range_m * s, s, range_m * c);
    let j = enu_from_radar.rotation().matrix() * polar;
    let cov_polar = cov.fixed_view::<2, 2>(0, 0).into_owned();
    let out = j * cov_polar * j.transpose();
    (*enu_from_radar * local, 0.5 * (out + out.transpose()))
}

/// The ENU position and covariance of a detection when it is a radar one ([`radar_position_enu`])
/// or its own position when it is a position one.
pub fn detection_position_enu(m: &DetectionMeasurement) -> (Point2<Enu>, Matrix<2, 2>) {
    match m {
        DetectionMeasurement::Position { position, cov } => (*position, *cov),
        DetectionMeasurement::Radar { enu_from_radar, range_m, azimuth_rad, cov, .. } => {
            radar_position_enu(enu_from_radar, *range_m, *azimuth_rad, cov)
        }
    }
}

/// A radar-frame point's polar coordinates `(range, azimuth)`, the inverse of the position part
/// of [`radar_position_enu`] (for the simulator and tests).
pub fn polar_of(enu_from_radar: &Pose2<Enu, Radar>, p: Point2<Enu>) -> (f64, f64) {
    let local: Vector2<f64> = (enu_from_radar.inverse() * p).coords;
    (local.norm(), local.y.atan2(local.x))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::time::Duration;

    fn spec() -> RadarSpec {
        RadarSpec {
            id: crate::stream::SensorId::new("rsu1_radar"),
            enu_from_radar: Pose2::new(2.0, -6.0, 30f64.to_radians()),
            extrinsics_cov: None,
            half_fov_rad: 60f64.to_radians(),
            max_range_m: 80.0,
            range_sigma_m: 0.1,
            range_sigma_per_m: 0.002,
            azimuth_sigma_rad: 1f64.to_radians(),
            range_rate_sigma_mps: 0.1,
            low_snr_knee_db: None,
            use_range_rate: true,
            time_offset: Duration::from_millis(-20),
        }
    }

    fn ret(range_m: f64, azimuth_rad: f64, range_rate_mps: f64) -> RadarPoint {
        RadarPoint { range_m, azimuth_rad, range_rate_mps, snr_db: 20.0 }
    }

    #[test]
    fn a_return_goes_to_the_world_and_back() {
        let fe = RadarFrontEnd::new(spec());
        let truth = Point2::<Enu>::new(30.0, 12.0);
        let (r, az) = polar_of(&fe.spec().enu_from_radar, truth);
        let out = fe.convert(Timestamp::from_nanos(1_000_000_000), &[ret(r, az, -3.0)]);
        assert_eq!(out.scan.stamp, Timestamp::from_nanos(980_000_000));
        let d = &out.scan.detections[0];
        let (p, cov) = detection_position_enu(&d.measurement);
        assert!((p.coords - truth.coords).norm() < 1e-9, "{p:?}");
        let DetectionMeasurement::Radar { range_rate_mps, cov: c3, .. } = d.measurement else {
            panic!("radar")
        };
        assert_eq!(range_rate_mps, Some(-3.0));
        // The position covariance: range sigma along the line of sight, r sigma_az across.
        let los = (truth - Point2::new(2.0, -6.0)).coords.normalize();
        let across = Vector2::new(-los.y, los.x);
        let along_var = los.dot(&(cov * los));
        let across_var = across.dot(&(cov * across));
        assert!((along_var - c3[(0, 0)]).abs() < 1e-12);
        assert!((across_var - r * r * c3[(1, 1)]).abs() < 1e-9);
        assert!((c3[(0, 0)].sqrt() - (0.1 + 0.002 * r)).abs() < 1e-12);
    }

    #[test]
    fn noise_grows_toward_the_edges_and_with_range() {
        let fe = RadarFrontEnd::new(spec());
        let out = fe.convert(
            Timestamp::ZERO,
            &[ret(20.0, 0.0, 0.0), ret(20.0, 0.9, 0.0), ret(60.0, 0.0, 0.0)],
        );
        let sig = |i: usize| match out.scan.detections[i].measurement {
            DetectionMeasurement::Radar { cov, .. } => (cov[(0, 0)].sqrt(), cov[(1, 1)].sqrt()),
            _ => panic!(),
        };
        let (r0, a0) = sig(0);
        let (r1, a1) = sig(1);
        let (r2, a2) = sig(2);
        assert!((a1 / a0 - 1.0 / 0.9f64.cos()).abs() < 1e-12, "{a1} {a0}");
        assert_eq!(r0, r1);
        assert!(r2 > r0 && a2 == a0);
        // Cross-range position sigma grows with range and toward the edge.
        let across = |i: usize| {
            let (_, c) = detection_position_enu(&out.scan.detections[i].measurement);
            c.symmetric_eigenvalues().max().sqrt()
        };
        assert!(across(1) > 1.5 * across(0) && across(2) > 2.5 * across(0));
    }

    #[test]
    fn out_of_view_beyond_range_and_nan_are_counted() {
        let mut s = spec();
        s.use_range_rate = false;
        let fe = RadarFrontEnd::new(s);
        let returns = [
            ret(10.0, 1.2, 0.0),
            ret(10.0, -1.2, 0.0),
            ret(81.0, 0.0, 0.0),
            ret(f64::NAN, 0.0, 0.0),
            ret(-1.0, 0.0, 0.0),
            ret(10.0, 0.1, f64::NAN),                    // rate unused: kept
            ret(10.0, 0.1 + std::f64::consts::TAU, 1.0), // wrapped into view
        ];
        let out = fe.convert(Timestamp::ZERO, &returns);
        assert_eq!(out.dropped.get(DropReason::OutsideFov), 2);
        assert_eq!(out.dropped.get(DropReason::BeyondRange), 1);
        assert_eq!(out.dropped.get(DropReason::InvalidReturn), 2);
        assert_eq!(out.scan.detections.len(), 2);
        assert!(matches!(
            out.scan.detections[1].measurement,
            DetectionMeasurement::Radar { range_rate_mps: None, azimuth_rad, .. } if (azimuth_rad - 0.1).abs() < 1e-12
        ));
        let strict = RadarFrontEnd::new(spec());
        let out = strict.convert(Timestamp::ZERO, &[ret(10.0, 0.1, f64::NAN)]);
        assert_eq!(out.dropped.get(DropReason::InvalidReturn), 1);
    }

    #[test]
    fn low_snr_returns_are_noisier_when_the_radar_has_a_knee() {
        let mut s = spec();
        s.low_snr_knee_db = Some(15.0);
        let fe = RadarFrontEnd::new(s);
        let mut weak = ret(20.0, 0.0, 1.0);
        weak.snr_db = 15.0;
        let mut strong = weak;
        strong.snr_db = 45.0;
        let mut unknown = weak;
        unknown.snr_db = f64::NAN;
        let out = fe.convert(Timestamp::ZERO, &[weak, strong, unknown]);
        assert_eq!(out.dropped.get(DropReason::InvalidReturn), 1);
        let cov = |i: usize| match out.scan.detections[i].measurement {
            DetectionMeasurement::Radar { cov, .. } => cov,
            _ => panic!(),
        };
        let ratio = (cov(0)[(1, 1)] / cov(1)[(1, 1)]).sqrt();
        assert!((ratio - 2f64.sqrt() / (1.001f64).sqrt()).abs() < 1e-9, "{ratio}");
        assert!((cov(0)[(2, 2)] / cov(1)[(2, 2)] - 2.0 / 1.001).abs() < 1e-9);
    }

    /// A return's systematic covariance is its world point's sensitivity to the extrinsics
    /// (finite differences of the point a fixed return maps to under a perturbed pose) through
    /// the extrinsics covariance; none without one.
    #[test]
    fn the_extrinsics_error_is_each_return_s_systematic_part() {
        let mut s = spec();
        let p = RadarPoint { range_m: 25.0, azimuth_rad: 0.3, range_rate_mps: -3.0, snr_db: 20.0 };
        assert!(RadarFrontEnd::new(s.clone()).systematic_cov(&p).is_none());
        let e = Matrix::<3, 3>::from_diagonal(&nalgebra::Vector3::new(0.04, 0.01, 1e-4));
        s.extrinsics_cov = Some(e);
        let fe = RadarFrontEnd::new(s.clone());
        let world = |px: f64, py: f64, yaw: f64| {
            let b = yaw + p.azimuth_rad;
            Vector2::new(px + p.range_m * b.cos(), py + p.range_m * b.sin())
        };
        let (px, py, yaw) = (2.0, -6.0, 30f64.to_radians());
        let h = 1e-6;
        let mut j = Matrix::<2, 3>::zeros();
        for k in 0..3 {
            let mut d = [0.0; 3];
            d[k] = h;
            let col = (world(px + d[0], py + d[1], yaw + d[2]) - world(px, py, yaw)) / h;
            j.set_column(k, &col);
        }
        let got = fe.systematic_cov(&p).unwrap();
        let expected = j * e * j.transpose();
        assert!((got - expected).norm() < 1e-5 * expected.norm(), "{got} vs {expected}");
        let out = fe.convert(Timestamp::ZERO, &[p]);
        assert_eq!(out.scan.detections[0].systematic_cov, Some(got));
    }

    /// The extrinsics Jacobian matches finite differences of `polar_of` under a perturbed pose,
    /// and the front-end adds exactly `J E J^T` to a return's range / azimuth covariance.
    #[test]
    fn extrinsics_uncertainty_enters_each_return() {
        let pose = Pose2::<Enu, Radar>::new(2.0, -6.0, 30f64.to_radians());
        let world = Point2::<Enu>::new(30.0, 8.0);
        let (r, az) = polar_of(&pose, world);
        let j = polar_from_extrinsics_jacobian(&pose, r, az);
        let h = 1e-6;
        for k in 0..3 {
            let mut d = [0.0; 3];
            d[k] = h;
            let moved =
                Pose2::<Enu, Radar>::new(2.0 + d[0], -6.0 + d[1], 30f64.to_radians() + d[2]);
            let (r1, az1) = polar_of(&moved, world);
            assert!(((r1 - r) / h - j[(0, k)]).abs() < 1e-5, "range column {k}");
            assert!((wrap_angle(az1 - az) / h - j[(1, k)]).abs() < 1e-5, "azimuth column {k}");
        }
        let mut s = spec();
        let plain = RadarFrontEnd::new(s.clone());
        let e = Matrix::<3, 3>::from_diagonal(&nalgebra::Vector3::new(0.04, 0.01, 1e-4));
        s.extrinsics_cov = Some(e);
        let with = RadarFrontEnd::new(s);
        let p = RadarPoint { range_m: r, azimuth_rad: az, range_rate_mps: -3.0, snr_db: 20.0 };
        let cov = |fe: &RadarFrontEnd| match fe.measurement(&p).unwrap() {
            DetectionMeasurement::Radar { cov, .. } => cov,
            DetectionMeasurement::Position { .. } => unreachable!(),
        };
        let added = cov(&with) - cov(&plain);
        let expected = j * e * j.transpose();
        assert!((added.fixed_view::<2, 2>(0, 0) - expected).norm() < 1e-15);
        assert_eq!(added.row(2).norm() + added.column(2).norm(), 0.0);
    }
}

//! Sensor front-ends: turning raw sign-camera boxes and radar returns into measurements.

use crate::angle::wrap_angle;
use crate::frames::{Body, Enu, Frame, Pose2, SignCamera};
use crate::linalg::Matrix;
use crate::models::camera::Distortion;
use crate::models::noise::{box_center_bearing_sigma_rad, box_width_range_sigma_m};
use crate::passive::config::{MountConfig, SignCameraConfig};
use crate::passive::dbscan::dbscan;
use crate::stream::{PixelBox, RadarPoint, SignLandmark};

/// The planar `body_from_sensor` transform of a configured mount, for the 2-D estimator: the
/// horizontal part ([`crate::frames::Pose3::planar`]) of the 3-D mount
/// [`MountConfig::body_from_sensor`].
///
/// ```
/// use infraloc_core::frames::Radar;
/// use infraloc_core::passive::config::MountConfig;
/// use infraloc_core::passive::frontend::mount_pose;
/// let mount = MountConfig { x_m: 1.25, y_m: -0.6, z_m: 0.85, yaw_deg: 0.0 };
/// let body_from_radar = mount_pose::<Radar>(&mount);
/// let t = body_from_radar.translation;
/// assert_eq!((t.x, t.y, body_from_radar.yaw), (1.25, -0.6, 0.0));
/// ```
pub fn mount_pose<S: Frame>(m: &MountConfig) -> Pose2<Body, S> {
    m.body_from_sensor::<S>().planar()
}

/// A code edge less than this far ahead of the camera (along its optical axis), m, counts as
/// behind it: no projection.
const MIN_DEPTH_M: f64 = 0.1;
/// A predicted code narrower than this, px, is seen edge-on: no usable width.
const MIN_PREDICTED_WIDTH_PX: f64 = 1e-3;
/// The foreshortening factor `|cos alpha|` is floored here (about 84 degrees off the normal),
/// so the facing term of the range sigma stays finite.
const MIN_COS_FACING: f64 = 0.1;

/// Why a sign-camera box was not turned into a measurement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoxReject {
    /// NaN / infinite edges or non-positive width or height, or edges the calibrated lens
    /// model cannot undistort ([`undistort_box`]).
    Invalid,
    /// Closer than the configured margin to the image border: the code may be cut.
    AtBorder,
}

/// Checks a sign-camera box.
pub fn check_box(b: &PixelBox, cam: &SignCameraConfig) -> Result<(), BoxReject> {
    if !b.is_valid() {
        return Err(BoxReject::Invalid);
    }
    let m = cam.border_margin_px;
    if b.u_min < m
        || b.v_min < m
        || b.u_max > cam.image_width_px - m
        || b.v_max > cam.image_height_px - m
    {
        return Err(BoxReject::AtBorder);
    }
    Ok(())
}

/// The box `b` (as the camera imaged it, through its lens) with its edges undistorted by the
/// calibrated lens `cam.dist`: the box of an ideal pinhole with the same intrinsics, which
/// [`camera_fix`] models. Unchanged when `dist` is all zeros.
///
/// Each of the four corners is undistorted ([`Distortion::undistort`], square pixels
/// `fy = fx`); the left edge is the mean of the two left corners' undistorted `u`, and so on.
/// A code's left and right edges are vertical lines, which the lens bends slightly: the two
/// corners of an edge differ by `k1 r^2` times the code's normalised height (a few hundredths:
/// below a hundredth of a pixel for these codes). The edge noise is taken as in the raw image:
/// the undistortion stretches it by `1 / (1 + 3 k1 r^2)` at most, 5 % at the border of a lens
/// with `k1 = -0.05`. Call it after [`check_box`] (the border test is on the raw image).
///
/// ```
/// use infraloc_core::models::camera::Distortion;
/// use infraloc_core::passive::LocalizerConfig;
/// use infraloc_core::passive::frontend::undistort_box;
/// use infraloc_core::stream::PixelBox;
/// let mut cam = LocalizerConfig::example().sign_camera.unwrap();
/// cam.dist = [-0.05, 0.01, 0.0, 0.0, 0.0];
/// let (fx, cx, cy) = (cam.fx(), cam.cx(), cam.cy());
/// // A pinhole box 20 degrees right of the axis, and the same box through the lens.
/// let pin = PixelBox { u_min: 1000.0, v_min: 500.0, u_max: 1020.0, v_max: 520.0 };
/// let lens = Distortion::from_array(cam.dist);
/// let through = |u: f64, v: f64| {
///     let d = lens.distort(nalgebra::Vector2::new((u - cx) / fx, (v - cy) / fx));
///     (cx + fx * d.x, cy + fx * d.y)
/// };
/// let (u0, v0) = through(pin.u_min, pin.v_min);
/// let (u1, v1) = through(pin.u_max, pin.v_max);
/// let imaged = PixelBox { u_min: u0, v_min: v0, u_max: u1, v_max: v1 };
/// assert!(pin.u_min - imaged.u_min > 1.0); // barrel: pulled towards the centre
/// let back = undistort_box(&imaged, &cam).unwrap();
/// assert!((back.u_min - pin.u_min).abs() < 0.05 && (back.u_max - pin.u_max).abs() < 0.05);
/// ```
pub fn undistort_box(b: &PixelBox, cam: &SignCameraConfig) -> Result<PixelBox, BoxReject> {
    if cam.dist == [0.0; 5] {
        return Ok(*b);
    }
    let lens = Distortion::from_array(cam.dist);
    let (fx, cx, cy) = (cam.fx(), cam.cx(), cam.cy());
    let corner = |u: f64, v: f64| -> Result<(f64, f64), BoxReject> {
        let xd = nalgebra::Vector2::new((u - cx) / fx, (v - cy) / fx);
        let xn = lens.undistort(xd).map_err(|_| BoxReject::Invalid)?;
        Ok((cx + fx * xn.x, cy + fx * xn.y))
    };
    let tl = corner(b.u_min, b.v_min)?;
    let bl = corner(b.u_min, b.v_max)?;
    let tr = corner(b.u_max, b.v_min)?;
    let br = corner(b.u_max, b.v_max)?;
    let out = PixelBox {
        u_min: 0.5 * (tl.0 + bl.0),
        v_min: 0.5 * (tl.1 + tr.1),
        u_max: 0.5 * (tr.0 + br.0),
        v_max: 0.5 * (bl.1 + br.1),
    };
    if out.is_valid() { Ok(out) } else { Err(BoxReject::Invalid) }
}

/// A sign-camera detection as a bearing + width-range measurement of a known sign
/// (docs/design.md 3), in the camera's sensor frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraFix {
    /// Range from the camera to the code centre, m.
    pub range_m: f64,
    /// Bearing, rad, left positive from the boresight.
    pub bearing_rad: f64,
    /// Covariance of `[range, bearing]`.
    pub cov: Matrix<2, 2>,
}

/// Builds the infraloc camera measurement of `sign` from box `b`, seen from the predicted
/// camera pose `enu_from_camera` (`vehicle_yaw` resolves a sign
/// that is "perpendicular to the road": it then faces the oncoming vehicle).
///
/// The code's left and right edges are projected through the pinhole at the predicted pose,
/// which models foreshortening (a code whose normal makes the angle `alpha` with the line of
/// sight spans `w |cos alpha|` across it) and perspective (the nearer half of a slanted code
/// looks wider, so the box centre is not the image of the code centre) exactly. The measured box
/// then becomes a measurement of the code centre:
/// - bearing: the predicted bearing plus the measured-minus-predicted shift of the box centre,
///   sigma `(edge_sigma_px / sqrt 2) cos^2(theta) / fx`;
/// - range: the predicted range scaled by predicted / measured box width, sigma
///   `d sqrt(2) edge_sigma_px / w_p` (it grows as `d^2 edge_sigma_px / (fx w)`) plus the facing
///   uncertainty `d tan(alpha) sigma_normal`.
///
/// Returns `None` when the predicted code is behind the camera or seen edge-on.
pub fn camera_fix(
    b: &PixelBox,
    sign: &SignLandmark,
    cam: &SignCameraConfig,
    enu_from_camera: &Pose2<Enu, SignCamera>,
    vehicle_yaw: f64,
) -> Option<CameraFix> {
    let fx = cam.fx();
    let cx = cam.cx();
    let (px, py) = (enu_from_camera.translation.x, enu_from_camera.translation.y);
    let yaw = enu_from_camera.yaw;
    let normal = sign.facing.yaw_rad().unwrap_or(vehicle_yaw + core::f64::consts::PI);
    let (sc, cc) = yaw.sin_cos();
    let project = |ex: f64, ey: f64| -> Option<f64> {
        let (rx, ry) = (ex - px, ey - py);
        let xc = rx * cc + ry * sc;
        let yc = -rx * sc + ry * cc;
        (xc > MIN_DEPTH_M).then(|| cx - fx * yc / xc)
    };
    let (sx, sy) = (sign.position.x(), sign.position.y());
    let half = 0.5 * sign.code_width_m;
    let (tx, ty) = (-normal.sin() * half, normal.cos() * half);
    let u1 = project(sx + tx, sy + ty)?;
    let u2 = project(sx - tx, sy - ty)?;
    let w_pred = (u1 - u2).abs();
    if w_pred < MIN_PREDICTED_WIDTH_PX {
        return None;
    }
    let u_pred = 0.5 * (u1 + u2);
    let (dx, dy) = (sx - px, sy - py);
    let range_pred = (dx * dx + dy * dy).sqrt();
    let theta_pred = wrap_angle(dy.atan2(dx) - yaw);
    let (uc, _) = b.center();
    let wp = b.width();
    let theta = theta_pred + ((cx - uc).atan2(fx) - (cx - u_pred).atan2(fx));
    let range = range_pred * w_pred / wp;
    let alpha = wrap_angle(normal - (dy.atan2(dx) + core::f64::consts::PI));
    let cos_a = alpha.cos().abs().max(MIN_COS_FACING);
    let sigma_theta = box_center_bearing_sigma_rad(theta, fx, cam.edge_sigma_px);
    let sigma_range_px = box_width_range_sigma_m(range, wp, cam.edge_sigma_px);
    let sigma_range_facing =
        range * alpha.sin().abs() / cos_a * cam.sign_normal_sigma_deg.to_radians();
    let var_r = sigma_range_px.powi(2) + sigma_range_facing.powi(2);
    Some(CameraFix {
        range_m: range,
        bearing_rad: theta,
        cov: Matrix::<2, 2>::new(var_r, 0.0, 0.0, sigma_theta.powi(2)),
    })
}

/// The thesis' camera range and bearing, as printed: `d = f w / w_p` (eq. 3.1, no
/// foreshortening) and the linear field-of-view bearing `FOV (P_centre / P_image - 1/2)`
/// (eq. 3.3), returned left positive (the thesis measures it to the right).
pub fn thesis_camera_range_bearing(
    b: &PixelBox,
    sign: &SignLandmark,
    cam: &SignCameraConfig,
) -> (f64, f64) {
    let (uc, _) = b.center();
    let d = cam.fx() * sign.code_width_m / b.width();
    let theta_right = cam.hfov_deg.to_radians() * (uc / cam.image_width_px - 0.5);
    (d, -theta_right)
}

/// A radar detection after clustering: the centroid of its points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RadarCluster {
    /// Range, m.
    pub range_m: f64,
    /// Azimuth, rad, left positive from boresight.
    pub azimuth_rad: f64,
    /// Mean radial velocity, m/s.
    pub range_rate_mps: f64,
    /// Strongest SNR, dB.
    pub snr_db: f64,
    /// Points in the cluster.
    pub points: usize,
}

impl From<&RadarPoint> for RadarCluster {
    fn from(p: &RadarPoint) -> Self {
        RadarCluster {
            range_m: p.range_m,
            azimuth_rad: p.azimuth_rad,
            range_rate_mps: p.range_rate_mps,
            snr_db: p.snr_db,
            points: 1,
        }
    }
}

/// Whether every field of a radar point is finite and the range positive.
pub fn radar_point_is_valid(p: &RadarPoint) -> bool {
    p.range_m.is_finite()
        && p.range_m > 0.0
        && p.azimuth_rad.is_finite()
        && p.range_rate_mps.is_finite()
        && p.snr_db.is_finite()
}

/// Clusters raw radar points (sensor-frame Cartesian, DBSCAN) into centroids. Points must be
/// valid ([`radar_point_is_valid`]).
///
/// ```
/// use infraloc_core::passive::frontend::cluster_points;
/// use infraloc_core::stream::RadarPoint;
/// let p = |r: f64, az: f64| RadarPoint { range_m: r, azimuth_rad: az, range_rate_mps: -5.0, snr_db: 20.0 };
/// let c = cluster_points(&[p(30.0, 0.2), p(30.1, 0.2), p(60.0, -0.3)], 1.0, 1);
/// assert_eq!(c.len(), 2);
/// assert_eq!(c[0].points, 2);
/// ```
pub fn cluster_points(points: &[RadarPoint], eps_m: f64, min_points: usize) -> Vec<RadarCluster> {
    let xy: Vec<[f64; 2]> = points
        .iter()
        .map(|p| [p.range_m * p.azimuth_rad.cos(), p.range_m * p.azimuth_rad.sin()])
        .collect();
    let labels = dbscan(&xy, eps_m, min_points);
    let n_clusters = labels.iter().flatten().max().map_or(0, |m| m + 1);
    let mut acc = vec![([0.0f64; 2], 0.0f64, f64::NEG_INFINITY, 0usize); n_clusters];
    for ((label, p), q) in labels.iter().zip(points).zip(&xy) {
        if let Some(c) = label {
            let a = &mut acc[*c];
            a.0[0] += q[0];
            a.0[1] += q[1];
            a.1 += p.range_rate_mps;
            a.2 = a.2.max(p.snr_db);
            a.3 += 1;
        }
    }
    acc.into_iter()
        .filter(|a| a.3 > 0)
        .map(|(s, rr, snr, n)| {
            let (x, y) = (s[0] / n as f64, s[1] / n as f64);
            RadarCluster {
                range_m: (x * x + y * y).sqrt(),
                azimuth_rad: y.atan2(x),
                range_rate_mps: rr / n as f64,
                snr_db: snr,
                points: n,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::Point3;
    use crate::passive::LocalizerConfig;

    /// The box a camera with lens `dist` images of the pinhole box `b` (its four corners
    /// distorted, then their bounding box), as the simulator forms it.
    fn through_lens(b: &PixelBox, cam: &SignCameraConfig) -> PixelBox {
        let lens = Distortion::from_array(cam.dist);
        let (fx, cx, cy) = (cam.fx(), cam.cx(), cam.cy());
        let mut out = PixelBox {
            u_min: f64::INFINITY,
            v_min: f64::INFINITY,
            u_max: f64::NEG_INFINITY,
            v_max: f64::NEG_INFINITY,
        };
        for (u, v) in
            [(b.u_min, b.v_min), (b.u_min, b.v_max), (b.u_max, b.v_min), (b.u_max, b.v_max)]
        {
            let d = lens.distort(nalgebra::Vector2::new((u - cx) / fx, (v - cy) / fx));
            let (ud, vd) = (cx + fx * d.x, cy + fx * d.y);
            out.u_min = out.u_min.min(ud);
            out.u_max = out.u_max.max(ud);
            out.v_min = out.v_min.min(vd);
            out.v_max = out.v_max.max(vd);
        }
        out
    }

    #[test]
    fn an_undistorted_box_gives_the_pinhole_fix_and_a_raw_one_does_not() {
        let mut cam = LocalizerConfig::example().sign_camera.unwrap();
        cam.dist = [-0.05, 0.01, 0.0, 0.0, 0.0];
        let pinhole_cam = SignCameraConfig { dist: [0.0; 5], ..cam };
        let pose = Pose2::<Enu, SignCamera>::new(0.0, 0.0, 0.0);
        let sign = SignLandmark::square("5c0001", Point3::new(10.0, -5.0, 1.4), 0.3734);
        // The noise-free pinhole box of the sign at its true pose, 27 degrees right of the axis.
        let (fx, cx, cy) = (cam.fx(), cam.cx(), cam.cy());
        let u = |y: f64, x: f64| cx - fx * y / x;
        let half = 0.5 * sign.code_width_m;
        let (sx, sy) = (sign.position.x(), sign.position.y());
        let pin = PixelBox {
            u_min: u(sy + half, sx),
            v_min: cy - 0.5 * fx * sign.code_height_m / sx,
            u_max: u(sy - half, sx),
            v_max: cy + 0.5 * fx * sign.code_height_m / sx,
        };
        let truth = camera_fix(&pin, &sign, &pinhole_cam, &pose, 0.0).unwrap();
        let imaged = through_lens(&pin, &cam);
        let undistorted = undistort_box(&imaged, &cam).unwrap();
        let fixed = camera_fix(&undistorted, &sign, &cam, &pose, 0.0).unwrap();
        let raw = camera_fix(&imaged, &sign, &cam, &pose, 0.0).unwrap();
        let sigma_bearing = truth.cov[(1, 1)].sqrt();
        assert!((fixed.bearing_rad - truth.bearing_rad).abs() < 0.01 * sigma_bearing, "{fixed:?}");
        assert!((fixed.range_m / truth.range_m - 1.0).abs() < 1e-4, "{fixed:?}");
        // The lens moves the raw box's bearing by several of its sigmas.
        assert!((raw.bearing_rad - truth.bearing_rad).abs() > 3.0 * sigma_bearing, "{raw:?}");
        // A pinhole configuration leaves the box as it is.
        assert_eq!(undistort_box(&imaged, &pinhole_cam), Ok(imaged));
    }

    #[test]
    fn a_box_the_lens_cannot_undistort_is_invalid() {
        let mut cam = LocalizerConfig::example().sign_camera.unwrap();
        cam.dist = [-0.05, 0.01, 0.0, 0.0, 0.0];
        let b = PixelBox { u_min: f64::NAN, v_min: 500.0, u_max: 1020.0, v_max: 520.0 };
        assert_eq!(undistort_box(&b, &cam), Err(BoxReject::Invalid));
    }
}

//! The road-side camera: pinhole intrinsics with Brown-Conrady distortion (OpenCV's model and
//! coefficient order `k1, k2, p1, p2, k3`), projection with its Jacobian, and the back-projection
//! of a pixel to the road plane with the Jacobian that carries pixel noise to the ground
//! (docs/design.md 3, "Road-side camera").
//!
//! Everything here is written in OpenCV's optical frame ([`Optical`]: x right, y down,
//! z forward); a camera's pose in the world is `enu_from_optical` (its inverse, `optical_from_enu`,
//! is OpenCV's `x_cam = R X + t`). [`camera_from_optical`] relates it to the project's
//! x-forward / y-left / z-up [`Camera`] frame, for mounting a camera on a pole or a vehicle.
//!
//! ```
//! use infraloc_core::frames::{Enu, Optical, Point3, Pose3};
//! use infraloc_core::models::camera::{CameraModel, Distortion, Intrinsics};
//! use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector2, Vector3};
//!
//! let cam = CameraModel {
//!     intrinsics: Intrinsics { fx: 1400.0, fy: 1400.0, cx: 960.0, cy: 540.0, width: 1920, height: 1080 },
//!     distortion: Distortion { k1: -0.1, k2: 0.02, p1: 0.0, p2: 0.0, k3: 0.0 },
//! };
//! // A camera 5.5 m up, looking east and 30 degrees down.
//! let pitch = 30f64.to_radians();
//! let look = Vector3::new(pitch.cos(), 0.0, -pitch.sin());
//! let rot = Rotation3::face_towards(&look, &Vector3::new(0.0, 0.0, -1.0)); // optical z along look, y down
//! let enu_from_optical = Pose3::<Enu, Optical>::from_isometry(Isometry3::from_parts(
//!     Translation3::new(0.0, 0.0, 5.5),
//!     UnitQuaternion::from_rotation_matrix(&rot),
//! ));
//! let on_road = Point3::<Enu>::new(20.0, 1.0, 0.0);
//! let uv = cam.project(enu_from_optical.inverse() * on_road).unwrap();
//! let back = cam.ground_intersection(&enu_from_optical, uv, 0.0).unwrap();
//! assert!((back.point.coords - on_road.coords).norm() < 1e-6);
//! ```

use nalgebra::{Matrix2, Matrix2x3, Matrix3, Rotation3, UnitQuaternion, Vector2, Vector3};

use crate::error::Error;
use crate::frames::{Camera, Enu, Optical, Point3, Pose3, Vector3F};

/// Most Newton steps of [`Distortion::undistort`]; a well-posed pixel converges in 3-6.
const UNDISTORT_MAX_ITERATIONS: usize = 30;
/// Convergence of [`Distortion::undistort`]: step size in normalised coordinates (about 1e-9 px
/// at fx = 1000).
const UNDISTORT_TOLERANCE: f64 = 1e-12;
/// Smallest depth (m, optical z) of a point the camera can image; nearer or behind is refused.
const MIN_DEPTH_M: f64 = 1e-6;
/// Smallest downward ray component (in the world z of the plane) for a ground intersection: a
/// ray closer to parallel with the road meets it beyond any useful range (1e-9 of a unit ray
/// at 5 m height is 5e9 m away).
const MIN_RAY_DESCENT: f64 = 1e-9;

/// Pinhole intrinsics, pixels (zero skew, OpenCV's `K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intrinsics {
    /// Focal length along u, px.
    pub fx: f64,
    /// Focal length along v, px.
    pub fy: f64,
    /// Principal point u, px.
    pub cx: f64,
    /// Principal point v, px.
    pub cy: f64,
    /// Image width, px.
    pub width: u32,
    /// Image height, px.
    pub height: u32,
}

/// Brown-Conrady distortion in OpenCV's order and formula: with `r2 = x^2 + y^2` on normalised
/// coordinates, `x_d = x (1 + k1 r2 + k2 r2^2 + k3 r2^3) + 2 p1 x y + p2 (r2 + 2 x^2)` and
/// `y_d = y (1 + ...) + p1 (r2 + 2 y^2) + 2 p2 x y`.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Distortion {
    /// Radial, r^2 term.
    pub k1: f64,
    /// Radial, r^4 term.
    pub k2: f64,
    /// Tangential (decentring), first.
    pub p1: f64,
    /// Tangential (decentring), second.
    pub p2: f64,
    /// Radial, r^6 term.
    pub k3: f64,
}

impl Distortion {
    /// No distortion (an ideal pinhole).
    pub const NONE: Distortion = Distortion { k1: 0.0, k2: 0.0, p1: 0.0, p2: 0.0, k3: 0.0 };

    /// From OpenCV's coefficient vector `[k1, k2, p1, p2, k3]`.
    pub fn from_array(d: [f64; 5]) -> Self {
        Distortion { k1: d[0], k2: d[1], p1: d[2], p2: d[3], k3: d[4] }
    }

    /// OpenCV's coefficient vector `[k1, k2, p1, p2, k3]`.
    pub fn to_array(&self) -> [f64; 5] {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
    }

    /// Distorted normalised coordinates of undistorted ones.
    pub fn distort(&self, xn: Vector2<f64>) -> Vector2<f64> {
        self.distort_with_jacobian(xn).0
    }

    /// Distorted coordinates and the Jacobian `d(x_d, y_d) / d(x, y)`.
    pub fn distort_with_jacobian(&self, xn: Vector2<f64>) -> (Vector2<f64>, Matrix2<f64>) {
        let (x, y) = (xn.x, xn.y);
        let r2 = x * x + y * y;
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        // d(radial)/d(r2).
        let d_radial = self.k1 + r2 * (2.0 * self.k2 + 3.0 * self.k3 * r2);
        let xd = x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x);
        let yd = y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y;
        let cross = 2.0 * x * y * d_radial + 2.0 * self.p1 * x + 2.0 * self.p2 * y;
        let j = Matrix2::new(
            radial + 2.0 * x * x * d_radial + 2.0 * self.p1 * y + 6.0 * self.p2 * x,
            cross,
            cross,
            radial + 2.0 * y * y * d_radial + 6.0 * self.p1 * y + 2.0 * self.p2 * x,
        );
        (Vector2::new(xd, yd), j)
    }

    /// Whether undistorted normalised coordinates lie inside the region where the radial
    /// distortion is monotonic: `r_d = r (1 + k1 r^2 + k2 r^4 + k3 r^6)` positive and increasing
    /// in `r`. Beyond it (strong barrel distortion far off axis) the polynomial folds back and
    /// maps points into the image that no lens images there.
    pub fn is_before_fold(&self, xn: Vector2<f64>) -> bool {
        let r2 = xn.norm_squared();
        let radial = 1.0 + r2 * (self.k1 + r2 * (self.k2 + r2 * self.k3));
        let d_radial = self.k1 + r2 * (2.0 * self.k2 + 3.0 * self.k3 * r2);
        radial > 0.0 && radial + 2.0 * r2 * d_radial > 0.0
    }

    /// Undistorted normalised coordinates of distorted ones (Newton's method on
    /// [`Self::distort_with_jacobian`], started at the distorted point). An error when it does
    /// not converge or the Jacobian is singular (a point beyond the fold of a strongly
    /// distorting model, where the model has no unique inverse).
    pub fn undistort(&self, xd: Vector2<f64>) -> Result<Vector2<f64>, Error> {
        if !(xd.x.is_finite() && xd.y.is_finite()) {
            return Err(Error::NonFinite { what: "distorted image coordinates" });
        }
        let mut xn = xd;
        for _ in 0..UNDISTORT_MAX_ITERATIONS {
            let (f, j) = self.distort_with_jacobian(xn);
            let step = j
                .try_inverse()
                .ok_or(Error::Projection { what: "undistortion Jacobian is singular" })?
                * (f - xd);
            xn -= step;
            if !(xn.x.is_finite() && xn.y.is_finite()) {
                break;
            }
            if step.norm() < UNDISTORT_TOLERANCE {
                return Ok(xn);
            }
        }
        Err(Error::Projection { what: "undistortion did not converge" })
    }
}

/// A pinhole camera with lens distortion.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CameraModel {
    /// Focal lengths, principal point and image size.
    pub intrinsics: Intrinsics,
    /// Lens distortion.
    pub distortion: Distortion,
}

/// A pixel back-projected to a horizontal plane, with the Jacobian that carries pixel noise to
/// the plane: `cov_xy = J cov_uv J^T`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundPoint {
    /// The intersection of the pixel's ray with the plane, world.
    pub point: Point3<Enu>,
    /// `d(x, y) / d(u, v)`, metres per pixel.
    pub jacobian: Matrix2<f64>,
    /// Distance from the camera centre to the point along the ray, m.
    pub range_m: f64,
}

impl CameraModel {
    /// An ideal pinhole (no distortion).
    pub fn pinhole(intrinsics: Intrinsics) -> Self {
        CameraModel { intrinsics, distortion: Distortion::NONE }
    }

    /// Pixel `(u, v)` of distorted normalised coordinates.
    fn pixel_of_distorted(&self, xd: Vector2<f64>) -> Vector2<f64> {
        let k = &self.intrinsics;
        Vector2::new(k.fx * xd.x + k.cx, k.fy * xd.y + k.cy)
    }

    /// Pixel `(u, v)` of undistorted normalised coordinates `(X/Z, Y/Z)`.
    pub fn pixel_from_normalised(&self, xn: Vector2<f64>) -> Vector2<f64> {
        self.pixel_of_distorted(self.distortion.distort(xn))
    }

    /// Undistorted normalised coordinates of a pixel.
    pub fn normalised_from_pixel(&self, uv: Vector2<f64>) -> Result<Vector2<f64>, Error> {
        let k = &self.intrinsics;
        self.distortion.undistort(Vector2::new((uv.x - k.cx) / k.fx, (uv.y - k.cy) / k.fy))
    }

    /// The pixel of a point in the optical frame; an error for a point at or behind the camera.
    pub fn project(&self, p: Point3<Optical>) -> Result<Vector2<f64>, Error> {
        self.project_with_jacobian(p).map(|(uv, _)| uv)
    }

    /// The pixel of a point in the optical frame and `d(u, v) / d(x, y, z)`.
    pub fn project_with_jacobian(
        &self,
        p: Point3<Optical>,
    ) -> Result<(Vector2<f64>, Matrix2x3<f64>), Error> {
        let (x, y, z) = (p.x(), p.y(), p.z());
        if !(x.is_finite() && y.is_finite() && z.is_finite()) {
            return Err(Error::NonFinite { what: "camera-frame point" });
        }
        if z < MIN_DEPTH_M {
            return Err(Error::Projection { what: "point is at or behind the camera" });
        }
        let xn = Vector2::new(x / z, y / z);
        let (xd, jd) = self.distortion.distort_with_jacobian(xn);
        // Beyond the fold of the distortion polynomial (strong barrel distortion far off axis)
        // the model maps points back into the image; no real lens images them there.
        if !self.distortion.is_before_fold(xn) {
            return Err(Error::Projection {
                what: "point is beyond the lens model's field of view",
            });
        }
        let dxn_dp = Matrix2x3::new(1.0 / z, 0.0, -x / (z * z), 0.0, 1.0 / z, -y / (z * z));
        let k = Matrix2::new(self.intrinsics.fx, 0.0, 0.0, self.intrinsics.fy);
        Ok((self.pixel_of_distorted(xd), k * jd * dxn_dp))
    }

    /// The unit ray of a pixel in the optical frame (lens distortion removed).
    pub fn pixel_ray(&self, uv: Vector2<f64>) -> Result<Vector3F<Optical>, Error> {
        let xn = self.normalised_from_pixel(uv)?;
        Ok(Vector3F::from_coords(Vector3::new(xn.x, xn.y, 1.0).normalize()))
    }

    /// Whether a pixel lies inside the image (`0 <= u <= width`, `0 <= v <= height`).
    pub fn contains(&self, uv: Vector2<f64>) -> bool {
        let k = &self.intrinsics;
        (0.0..=f64::from(k.width)).contains(&uv.x) && (0.0..=f64::from(k.height)).contains(&uv.y)
    }

    /// Back-projects a pixel to the horizontal world plane `z = plane_z` (ray-plane
    /// intersection, distortion removed), with the Jacobian `d(x, y) / d(u, v)`. An error when
    /// the ray does not descend to the plane in front of the camera (at or above the horizon).
    pub fn ground_intersection(
        &self,
        enu_from_optical: &Pose3<Enu, Optical>,
        uv: Vector2<f64>,
        plane_z: f64,
    ) -> Result<GroundPoint, Error> {
        if !plane_z.is_finite() {
            return Err(Error::NonFinite { what: "ground plane height" });
        }
        let xn = self.normalised_from_pixel(uv)?;
        let rot = enu_from_optical.rotation().to_rotation_matrix();
        let centre = enu_from_optical.origin().coords;
        let r = rot * Vector3::new(xn.x, xn.y, 1.0);
        let height = plane_z - centre.z;
        // The ray must travel toward the plane: r.z and height of the same sign.
        if height * r.z <= 0.0 || r.z.abs() < MIN_RAY_DESCENT * r.norm() {
            return Err(Error::Projection { what: "pixel ray does not meet the road plane" });
        }
        let s = height / r.z;
        let point = centre + r * s;
        // d(point)/d(r) for p = C + h r / r_z, the x and y rows.
        let dp_dr = Matrix2x3::new(
            height / r.z,
            0.0,
            -height * r.x / (r.z * r.z),
            0.0,
            height / r.z,
            -height * r.y / (r.z * r.z),
        );
        let dr_dxn = rot.matrix().fixed_view::<3, 2>(0, 0).into_owned();
        // d(xn)/d(uv) = (d(uv)/d(xn))^-1, d(uv)/d(xn) = K_2x2 * d(distort)/d(xn).
        let (_, jd) = self.distortion.distort_with_jacobian(xn);
        let k = Matrix2::new(self.intrinsics.fx, 0.0, 0.0, self.intrinsics.fy);
        let duv_dxn = k * jd;
        let dxn_duv = duv_dxn
            .try_inverse()
            .ok_or(Error::Projection { what: "projection Jacobian is singular" })?;
        let jacobian = dp_dr * dr_dxn * dxn_duv;
        Ok(GroundPoint { point: Point3::from_coords(point), jacobian, range_m: (r * s).norm() })
    }
}

/// The fixed rotation from OpenCV's optical frame (x right, y down, z forward) to the project's
/// camera frame (x forward, y left, z up): `camera_from_optical * p_optical = p_camera`.
pub fn camera_from_optical() -> Pose3<Camera, Optical> {
    let m = Matrix3::new(0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0);
    let rot = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m));
    Pose3::new(Vector3::zeros(), rot)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Isometry3;
    use proptest::prelude::*;

    fn camera(d: [f64; 5]) -> CameraModel {
        CameraModel {
            intrinsics: Intrinsics {
                fx: 1400.0,
                fy: 1380.0,
                cx: 955.0,
                cy: 545.0,
                width: 1920,
                height: 1080,
            },
            distortion: Distortion::from_array(d),
        }
    }

    /// A pole camera at (x0, y0, h) looking along `yaw` and `pitch` down, through the project's
    /// camera frame (so the test also checks `camera_from_optical`).
    fn pole(x0: f64, y0: f64, h: f64, yaw: f64, pitch: f64) -> Pose3<Enu, Optical> {
        let enu_from_camera = Pose3::<Enu, Camera>::from_xyz_rpy(x0, y0, h, 0.0, pitch, yaw);
        enu_from_camera * camera_from_optical()
    }

    #[test]
    fn camera_from_optical_maps_axes() {
        let c = camera_from_optical();
        let fwd = c * Point3::<Optical>::new(0.0, 0.0, 1.0);
        let right = c * Point3::<Optical>::new(1.0, 0.0, 0.0);
        let down = c * Point3::<Optical>::new(0.0, 1.0, 0.0);
        assert!((fwd.coords - Vector3::x()).norm() < 1e-15);
        assert!((right.coords + Vector3::y()).norm() < 1e-15);
        assert!((down.coords + Vector3::z()).norm() < 1e-15);
    }

    #[test]
    fn behind_camera_and_above_horizon_are_errors() {
        let cam = camera([-0.2, 0.05, 0.001, -0.001, 0.0]);
        assert!(matches!(cam.project(Point3::new(0.0, 0.0, -1.0)), Err(Error::Projection { .. })));
        // Looking level: the top half of the image is sky.
        let pose = pole(0.0, 0.0, 5.0, 0.0, 0.0);
        let sky = cam.ground_intersection(&pose, Vector2::new(960.0, 100.0), 0.0);
        assert!(matches!(sky, Err(Error::Projection { .. })));
        assert!(cam.ground_intersection(&pose, Vector2::new(960.0, 1000.0), 0.0).is_ok());
        assert!(matches!(
            cam.ground_intersection(&pose, Vector2::new(f64::NAN, 1000.0), 0.0),
            Err(Error::NonFinite { .. })
        ));
    }

    #[test]
    fn a_point_beyond_the_distortion_fold_is_not_imaged() {
        // k1 = -0.25: r_d = r (1 - 0.25 r^2) folds back at r = 1.15 (49 degrees off axis).
        let cam = camera([-0.25, 0.0, 0.0, 0.0, 0.0]);
        assert!(cam.project(Point3::new(0.5, 0.0, 1.0)).is_ok());
        let far = cam.project(Point3::new(2.1, 0.0, 1.0));
        assert!(matches!(far, Err(Error::Projection { .. })), "{far:?}");
    }

    #[test]
    fn ground_noise_grows_with_distance_along_the_line_of_sight() {
        let cam = camera([0.0; 5]);
        let pose = pole(0.0, 0.0, 5.5, 0.0, 12f64.to_radians());
        let cov_at = |x: f64| {
            let uv = cam.project(pose.inverse() * Point3::<Enu>::new(x, 0.0, 0.0)).unwrap();
            let g = cam.ground_intersection(&pose, uv, 0.0).unwrap();
            g.jacobian * g.jacobian.transpose()
        };
        let near = cov_at(15.0);
        let far = cov_at(60.0);
        // Along the line of sight (east) dominates, and grows faster than across.
        assert!(near[(0, 0)] > near[(1, 1)]);
        assert!(far[(0, 0)] > 10.0 * near[(0, 0)]);
        assert!(far[(0, 0)] / far[(1, 1)] > near[(0, 0)] / near[(1, 1)]);
    }

    proptest! {
        #[test]
        fn undistort_inverts_distort(
            x in -0.6f64..0.6, y in -0.45f64..0.45,
            k1 in -0.3f64..0.1, k2 in -0.05f64..0.1, p1 in -2e-3f64..2e-3, p2 in -2e-3f64..2e-3,
        ) {
            let d = Distortion { k1, k2, p1, p2, k3: 0.0 };
            let xn = Vector2::new(x, y);
            let back = d.undistort(d.distort(xn)).unwrap();
            prop_assert!((back - xn).norm() < 1e-10);
        }

        #[test]
        fn distortion_jacobian_matches_differences(
            x in -0.6f64..0.6, y in -0.45f64..0.45,
            k1 in -0.3f64..0.1, k2 in -0.05f64..0.1, p1 in -2e-3f64..2e-3, p2 in -2e-3f64..2e-3,
            k3 in -0.02f64..0.02,
        ) {
            let d = Distortion { k1, k2, p1, p2, k3 };
            let (_, j) = d.distort_with_jacobian(Vector2::new(x, y));
            let h = 1e-6;
            for c in 0..2 {
                let mut e = Vector2::zeros();
                e[c] = h;
                let num = (d.distort(Vector2::new(x, y) + e) - d.distort(Vector2::new(x, y) - e)) / (2.0 * h);
                prop_assert!((j.column(c) - num).norm() < 1e-7);
            }
        }

        #[test]
        fn projection_jacobian_matches_differences(
            x in -3.0f64..3.0, y in -2.0f64..2.0, z in 2.0f64..60.0, k1 in -0.3f64..0.1,
        ) {
            let cam = camera([k1, 0.02, 5e-4, -5e-4, 0.0]);
            let p = Point3::<Optical>::new(x, y, z);
            // A point beyond the lens model's fold is refused (tested above); the Jacobian is
            // checked where the projection is defined.
            let projected = cam.project_with_jacobian(p);
            prop_assume!(projected.is_ok());
            let (_, j) = projected.unwrap();
            let h = 1e-5;
            for c in 0..3 {
                let mut e = Vector3::zeros();
                e[c] = h;
                let num = (cam.project(Point3::from_coords(p.coords + e)).unwrap()
                    - cam.project(Point3::from_coords(p.coords - e)).unwrap()) / (2.0 * h);
                prop_assert!((j.column(c) - num).norm() < 1e-4 * (1.0 + j.column(c).norm()));
            }
        }

        #[test]
        fn ground_intersection_inverts_projection_and_its_jacobian_matches(
            gx in 8.0f64..70.0, gy in -6.0f64..10.0, yaw_deg in -10.0f64..10.0,
            pitch_deg in 5.0f64..25.0, k1 in -0.25f64..0.05,
        ) {
            let cam = camera([k1, 0.01, 3e-4, -2e-4, 0.0]);
            let pose = pole(0.0, -4.5, 5.5, yaw_deg.to_radians(), pitch_deg.to_radians());
            let truth = Point3::<Enu>::new(gx, gy, 0.0);
            let projected = cam.project(pose.inverse() * truth);
            prop_assume!(projected.is_ok());
            let uv = projected.unwrap();
            prop_assume!(cam.contains(uv));
            let g = cam.ground_intersection(&pose, uv, 0.0).unwrap();
            prop_assert!((g.point.coords - truth.coords).norm() < 1e-6 * (1.0 + g.range_m));
            let h = 1e-3;
            for c in 0..2 {
                let mut e = Vector2::zeros();
                e[c] = h;
                let plus = cam.ground_intersection(&pose, uv + e, 0.0).unwrap().point.coords;
                let minus = cam.ground_intersection(&pose, uv - e, 0.0).unwrap().point.coords;
                let num = (plus - minus).xy() / (2.0 * h);
                prop_assert!((g.jacobian.column(c) - num).norm() < 1e-5 * (1.0 + num.norm()));
            }
        }
    }

    #[test]
    fn opencv_convention_pose_round_trips() {
        // x_cam = R X + t with t = -R C: the camera centre maps to the optical origin.
        let pose = pole(3.0, -4.5, 5.5, 0.3, 0.2);
        let optical_from_enu = pose.inverse();
        let c = pose.origin();
        assert!((optical_from_enu * c).coords.norm() < 1e-12);
        let iso: Isometry3<f64> = optical_from_enu.iso;
        let r = iso.rotation.to_rotation_matrix();
        let t = iso.translation.vector;
        assert!((-(r.transpose() * t) - c.coords).norm() < 1e-12);
    }
}

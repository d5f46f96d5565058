//! Typed coordinate frames: a world (ENU) point cannot be passed where a body or sensor point is
//! expected.
//!
//! Conventions (ARCHITECTURE.md, "Conventions"):
//! - [`Enu`]: local East-North-Up tangent plane at a configured origin, metres.
//! - [`Body`]: vehicle body frame, ISO 8855: x forward, y left, z up, origin at the centre of mass.
//! - Sensor frames ([`SignCamera`], [`Radar`], [`Imu`], [`Camera`], [`Sensor`] for a sensor of
//!   no particular kind): the sensor's own frame in the same right-handed "x along boresight,
//!   y left, z up" convention (radar and sign camera bearings are counter-clockwise, left
//!   positive). Drivers convert vendor frames (TI radar: x right, y boresight; OpenCV camera:
//!   x right, y down, z forward) at the edge. A new frame is one line: [`frame!`](crate::frame).
//!
//! Transforms are named for what they do: a [`Pose2<Enu, Body>`] (alias [`EnuFromBody`]) maps
//! body coordinates to ENU coordinates, `p_enu = enu_from_body * p_body`; [`Pose3`] is the 3-D
//! rigid transform (on nalgebra's `Isometry3`), e.g. `enu_from_sensor = enu_from_body *
//! body_from_sensor`. Composition only compiles when the inner frames match.
//!
//! ```compile_fail
//! use infraloc_core::frames::{Body, Enu, Point2, Pose2, Radar};
//! let enu_from_body = Pose2::<Enu, Body>::identity();
//! let p = Point2::<Radar>::new(1.0, 0.0);
//! let _ = enu_from_body * p; // a radar point must go through body_from_radar first
//! ```

use core::fmt;
use core::marker::PhantomData;
use core::ops::{Add, Mul, Sub};

use nalgebra::{Isometry3, Rotation2, Translation3, UnitQuaternion, Vector2, Vector3};

use crate::angle::wrap_angle;

/// A coordinate frame marker. Zero-sized; used only as a type parameter.
pub trait Frame: Copy + Clone + fmt::Debug + PartialEq + 'static {
    /// Human-readable name, used in `Debug` output.
    const NAME: &'static str;
}

/// Declares a zero-sized coordinate-frame marker type implementing [`Frame`].
///
/// ```
/// use infraloc_core::frame;
/// use infraloc_core::frames::{Body, Frame, Point3, Pose3};
/// frame!(
///     /// A lidar on the roof (x forward, y left, z up).
///     pub RoofLidar, "roof_lidar"
/// );
/// let body_from_lidar = Pose3::<Body, RoofLidar>::from_planar(1.0, 0.0, 1.8, 0.0);
/// let p = body_from_lidar * Point3::<RoofLidar>::new(10.0, 0.0, 0.0);
/// assert_eq!((p.x(), p.z()), (11.0, 1.8));
/// assert_eq!(RoofLidar::NAME, "roof_lidar");
/// ```
#[macro_export]
macro_rules! frame {
    ($(#[$doc:meta])* $vis:vis $name:ident, $label:literal) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq)]
        $vis struct $name;
        impl $crate::frames::Frame for $name {
            const NAME: &'static str = $label;
        }
    };
}

frame!(
    /// Local East-North-Up world frame (metres) about a [`crate::geo::LocalTangentPlane`] origin.
    pub Enu, "enu"
);
frame!(
    /// Vehicle body frame (ISO 8855: x forward, y left, z up) at the centre of mass.
    pub Body, "body"
);
frame!(
    /// A sensor frame of no particular kind (x along boresight, y left, z up), at its mount.
    pub Sensor, "sensor"
);
frame!(
    /// The vehicle's IR sign camera (x along the optical axis, y left, z up).
    pub SignCamera, "sign_camera"
);
frame!(
    /// A mmWave radar (x along boresight, y left, z up; TI's x right / y boresight is converted
    /// by the driver).
    pub Radar, "radar"
);
frame!(
    /// An IMU's own axes (x forward, y left, z up when mounted level and aligned).
    pub Imu, "imu"
);
frame!(
    /// A road-side (or any object-detecting) camera, x along the optical axis, y left, z up.
    /// OpenCV's optical frame (x right, y down, z forward) is converted at the camera model.
    pub Camera, "camera"
);
frame!(
    /// OpenCV's camera optical frame (x right, y down, z forward along the optical axis), in
    /// which the pinhole and distortion maths of [`crate::models::camera`] are written. A world
    /// -> camera pose in OpenCV's convention (`x_cam = R X + t`) is a `Pose3<Optical, Enu>`.
    pub Optical, "optical"
);
frame!(
    /// A road-side pole (unit) frame: x along the unit's reference direction, z up.
    pub Pole, "pole"
);

macro_rules! typed_vector {
    ($name:ident, $inner:ident, $dim:literal, $doc:literal, [$($c:ident),+]) => {
        #[doc = $doc]
        #[derive(Clone, Copy, PartialEq)]
        pub struct $name<F: Frame> {
            /// Raw coordinates in frame `F`, metres.
            pub coords: $inner<f64>,
            _frame: PhantomData<F>,
        }

        impl<F: Frame> $name<F> {
            /// From coordinates in frame `F` (metres).
            pub fn new($($c: f64),+) -> Self {
                Self { coords: $inner::new($($c),+), _frame: PhantomData }
            }
            /// From a raw nalgebra vector already expressed in frame `F`.
            pub fn from_coords(coords: $inner<f64>) -> Self {
                Self { coords, _frame: PhantomData }
            }
            $(
                #[doc = concat!("The `", stringify!($c), "` coordinate, metres.")]
                pub fn $c(&self) -> f64 { self.coords.$c }
            )+
        }

        impl<F: Frame> fmt::Debug for $name<F> {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "{}<{}>{:?}", stringify!($name), F::NAME, self.coords.as_slice())
            }
        }
    };
}

typed_vector!(Point2, Vector2, 2, "A 2-D point (x, y) in frame `F`, metres.", [x, y]);
typed_vector!(Vector2F, Vector2, 2, "A 2-D displacement (x, y) in frame `F`, metres.", [x, y]);
typed_vector!(Point3, Vector3, 3, "A 3-D point (x, y, z) in frame `F`, metres.", [x, y, z]);
typed_vector!(
    Vector3F,
    Vector3,
    3,
    "A 3-D displacement (x, y, z) in frame `F`, metres.",
    [x, y, z]
);

/// Point arithmetic of one dimension: `point - point = displacement`, `point + displacement =
/// point`, both in the same frame.
macro_rules! point_ops {
    ($point:ident, $disp:ident) => {
        impl<F: Frame> Sub for $point<F> {
            type Output = $disp<F>;
            fn sub(self, o: Self) -> $disp<F> {
                $disp::from_coords(self.coords - o.coords)
            }
        }

        impl<F: Frame> Add<$disp<F>> for $point<F> {
            type Output = $point<F>;
            fn add(self, v: $disp<F>) -> $point<F> {
                $point::from_coords(self.coords + v.coords)
            }
        }
    };
}

point_ops!(Point2, Vector2F);
point_ops!(Point3, Vector3F);

impl<F: Frame> Vector2F<F> {
    /// Euclidean length, metres.
    pub fn norm(&self) -> f64 {
        self.coords.norm()
    }
    /// Direction angle atan2(y, x), radians, counter-clockwise from the frame's x axis.
    pub fn angle(&self) -> f64 {
        self.coords.y.atan2(self.coords.x)
    }
}

impl<F: Frame> Point3<F> {
    /// The horizontal (x, y) part.
    pub fn xy(&self) -> Point2<F> {
        Point2::new(self.coords.x, self.coords.y)
    }
    /// The origin of frame `F`.
    pub fn origin() -> Self {
        Self::new(0.0, 0.0, 0.0)
    }
    /// From an `[x, y, z]` array in frame `F` (metres), for file and message edges.
    pub fn from_array(a: [f64; 3]) -> Self {
        Self::new(a[0], a[1], a[2])
    }
    /// As an `[x, y, z]` array (metres), for file and message edges.
    pub fn to_array(&self) -> [f64; 3] {
        [self.coords.x, self.coords.y, self.coords.z]
    }
}

impl<F: Frame> Vector3F<F> {
    /// Euclidean length, metres.
    pub fn norm(&self) -> f64 {
        self.coords.norm()
    }
    /// The horizontal (x, y) part.
    pub fn xy(&self) -> Vector2F<F> {
        Vector2F::new(self.coords.x, self.coords.y)
    }
}

impl<F: Frame> serde::Serialize for Point3<F> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.to_array().serialize(s)
    }
}

impl<'de, F: Frame> serde::Deserialize<'de> for Point3<F> {
    /// An `[x, y, z]` array of metres.
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        <[f64; 3]>::deserialize(d).map(Self::from_array)
    }
}

/// A rigid 2-D transform (rotation by `yaw` then translation) mapping coordinates in frame `From`
/// to frame `To`: `p_to = R(yaw) p_from + translation`.
///
/// `yaw` is the angle of `From`'s x axis measured counter-clockwise from `To`'s x axis, radians.
///
/// ```
/// use infraloc_core::frames::{Body, Enu, EnuFromBody, Point2};
/// // Vehicle at (10, 5) in ENU, heading North.
/// let enu_from_body = EnuFromBody::new(10.0, 5.0, std::f64::consts::FRAC_PI_2);
/// let ahead = enu_from_body * Point2::<Body>::new(2.0, 0.0); // 2 m in front of the car
/// assert!((ahead.x() - 10.0).abs() < 1e-12 && (ahead.y() - 7.0).abs() < 1e-12);
/// let back = enu_from_body.inverse() * ahead;
/// assert!((back.x() - 2.0).abs() < 1e-12);
/// ```
#[derive(Clone, Copy, PartialEq)]
pub struct Pose2<To: Frame, From: Frame> {
    /// Origin of `From` expressed in `To`, metres.
    pub translation: Vector2<f64>,
    /// Rotation of `From` relative to `To`, radians, wrapped to (-pi, pi].
    pub yaw: f64,
    _frames: PhantomData<(To, From)>,
}

/// Body -> ENU: the vehicle pose in the world.
pub type EnuFromBody = Pose2<Enu, Body>;
/// Sensor -> body: a sensor mount (lever arm and yaw on the vehicle).
pub type BodyFromSensor = Pose2<Body, Sensor>;

impl<To: Frame, From: Frame> Pose2<To, From> {
    /// A transform from the origin of `From` in `To` (metres) and its rotation (radians).
    pub fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { translation: Vector2::new(x, y), yaw: wrap_angle(yaw), _frames: PhantomData }
    }

    /// The identity transform.
    pub fn identity() -> Self {
        Self::new(0.0, 0.0, 0.0)
    }

    /// The rotation part.
    pub fn rotation(&self) -> Rotation2<f64> {
        Rotation2::new(self.yaw)
    }

    /// The inverse transform (`To` -> `From`).
    pub fn inverse(&self) -> Pose2<From, To> {
        let r_inv = Rotation2::new(-self.yaw);
        let t = -(r_inv * self.translation);
        Pose2 { translation: t, yaw: wrap_angle(-self.yaw), _frames: PhantomData }
    }

    /// Rotates a displacement from `From` into `To` (no translation).
    pub fn rotate(&self, v: Vector2F<From>) -> Vector2F<To> {
        Vector2F::from_coords(self.rotation() * v.coords)
    }
}

impl<To: Frame, From: Frame> Mul<Point2<From>> for Pose2<To, From> {
    type Output = Point2<To>;
    fn mul(self, p: Point2<From>) -> Point2<To> {
        Point2::from_coords(self.rotation() * p.coords + self.translation)
    }
}

impl<A: Frame, B: Frame, C: Frame> Mul<Pose2<B, C>> for Pose2<A, B> {
    type Output = Pose2<A, C>;
    /// Composition: `(a_from_b * b_from_c)` maps C to A.
    fn mul(self, rhs: Pose2<B, C>) -> Pose2<A, C> {
        Pose2 {
            translation: self.rotation() * rhs.translation + self.translation,
            yaw: wrap_angle(self.yaw + rhs.yaw),
            _frames: PhantomData,
        }
    }
}

impl<To: Frame, From: Frame> fmt::Debug for Pose2<To, From> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "Pose2<{}_from_{}>(t = [{}, {}], yaw = {})",
            To::NAME,
            From::NAME,
            self.translation.x,
            self.translation.y,
            self.yaw
        )
    }
}

/// A rigid 3-D transform mapping coordinates in frame `From` to frame `To`
/// (`p_to = R p_from + t`), on nalgebra's [`Isometry3`].
///
/// Names follow what it does: `body_from_sensor` (a mount), `enu_from_body` (a vehicle pose),
/// `enu_from_camera` (a road-side camera's calibrated pose); `a_from_b * b_from_c` is
/// `a_from_c`, and only compiles when the inner frames agree.
///
/// ```
/// use infraloc_core::frames::{Body, Enu, Point3, Pose3, Radar};
/// let body_from_radar = Pose3::<Body, Radar>::from_planar(1.25, -0.6, 0.85, 0.0);
/// let enu_from_body =
///     Pose3::<Enu, Body>::from_planar(100.0, 5.0, 0.0, std::f64::consts::FRAC_PI_2);
/// let enu_from_radar = enu_from_body * body_from_radar;
/// let p = enu_from_radar * Point3::<Radar>::new(10.0, 0.0, 0.0); // 10 m along the boresight
/// assert!((p.x() - 100.6).abs() < 1e-12 && (p.y() - 16.25).abs() < 1e-12);
/// assert!((p.z() - 0.85).abs() < 1e-12);
/// assert!((enu_from_radar.yaw() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
/// let back = enu_from_radar.inverse() * p;
/// assert!((back.x() - 10.0).abs() < 1e-12);
/// ```
#[derive(Clone, Copy, PartialEq)]
pub struct Pose3<To: Frame, From: Frame> {
    /// The rigid transform itself: `From` coordinates to `To` coordinates.
    pub iso: Isometry3<f64>,
    _frames: PhantomData<(To, From)>,
}

/// Body -> ENU in 3-D: the vehicle pose in the world.
pub type EnuFromBody3 = Pose3<Enu, Body>;

impl<To: Frame, From: Frame> Pose3<To, From> {
    /// From a rigid transform mapping `From` coordinates to `To` coordinates.
    pub fn from_isometry(iso: Isometry3<f64>) -> Self {
        Self { iso, _frames: PhantomData }
    }

    /// From the origin of `From` in `To` (metres) and the rotation of `From` relative to `To`.
    pub fn new(translation: Vector3<f64>, rotation: UnitQuaternion<f64>) -> Self {
        Self::from_isometry(Isometry3::from_parts(Translation3::from(translation), rotation))
    }

    /// A level mount or pose: origin at `(x, y, z)` metres, rotated by `yaw` radians about `z`
    /// (counter-clockwise seen from above). A yaw of exactly 0 gives the exact identity rotation.
    pub fn from_planar(x: f64, y: f64, z: f64, yaw: f64) -> Self {
        Self::new(Vector3::new(x, y, z), UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw))
    }

    /// From the origin and roll, pitch, yaw (radians; intrinsic z-y'-x'', i.e.
    /// `R = Rz(yaw) Ry(pitch) Rx(roll)`, as nalgebra's `from_euler_angles`).
    pub fn from_xyz_rpy(x: f64, y: f64, z: f64, roll: f64, pitch: f64, yaw: f64) -> Self {
        Self::new(Vector3::new(x, y, z), UnitQuaternion::from_euler_angles(roll, pitch, yaw))
    }

    /// The identity transform.
    pub fn identity() -> Self {
        Self::from_isometry(Isometry3::identity())
    }

    /// The origin of `From` expressed in `To`.
    pub fn origin(&self) -> Point3<To> {
        Point3::from_coords(self.iso.translation.vector)
    }

    /// The rotation of `From` relative to `To`.
    pub fn rotation(&self) -> UnitQuaternion<f64> {
        self.iso.rotation
    }

    /// Yaw of `From`'s x axis about `To`'s z axis, radians in (-pi, pi] (the heading of the
    /// x axis projected on the `To` horizontal plane).
    pub fn yaw(&self) -> f64 {
        let x = self.iso.rotation * Vector3::x();
        wrap_angle(x.y.atan2(x.x))
    }

    /// The horizontal part: translation (x, y) and [`Self::yaw`], for planar estimators.
    pub fn planar(&self) -> Pose2<To, From> {
        let t = self.iso.translation.vector;
        Pose2::new(t.x, t.y, self.yaw())
    }

    /// The inverse transform (`To` -> `From`).
    pub fn inverse(&self) -> Pose3<From, To> {
        Pose3::from_isometry(self.iso.inverse())
    }

    /// Rotates a displacement from `From` into `To` (no translation).
    pub fn rotate(&self, v: Vector3F<From>) -> Vector3F<To> {
        Vector3F::from_coords(self.iso.rotation * v.coords)
    }
}

impl<To: Frame, From: Frame> Mul<Point3<From>> for Pose3<To, From> {
    type Output = Point3<To>;
    fn mul(self, p: Point3<From>) -> Point3<To> {
        Point3::from_coords(self.iso.rotation * p.coords + self.iso.translation.vector)
    }
}

impl<A: Frame, B: Frame, C: Frame> Mul<Pose3<B, C>> for Pose3<A, B> {
    type Output = Pose3<A, C>;
    /// Composition: `(a_from_b * b_from_c)` maps C to A.
    fn mul(self, rhs: Pose3<B, C>) -> Pose3<A, C> {
        Pose3::from_isometry(self.iso * rhs.iso)
    }
}

impl<To: Frame, From: Frame> fmt::Debug for Pose3<To, From> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let t = self.iso.translation.vector;
        let (r, p, y) = self.iso.rotation.euler_angles();
        write!(
            f,
            "Pose3<{}_from_{}>(t = [{}, {}, {}], rpy = [{r}, {p}, {y}])",
            To::NAME,
            From::NAME,
            t.x,
            t.y,
            t.z
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn compose_with_inverse_is_identity(x in -1e3f64..1e3, y in -1e3f64..1e3, yaw in -4.0f64..4.0,
                                            px in -50.0f64..50.0, py in -50.0f64..50.0) {
            let a = EnuFromBody::new(x, y, yaw);
            let id = a.inverse() * a;
            prop_assert!(id.translation.norm() < 1e-9 && id.yaw.abs() < 1e-12);
            let p = Point2::<Body>::new(px, py);
            let q = a.inverse() * (a * p);
            prop_assert!((q.coords - p.coords).norm() < 1e-9);
        }

        #[test]
        fn composition_matches_sequential_application(yaw1 in -3.0f64..3.0, yaw2 in -3.0f64..3.0,
                                                       px in -5.0f64..5.0) {
            let enu_from_body = EnuFromBody::new(3.0, -2.0, yaw1);
            let body_from_sensor = BodyFromSensor::new(1.2, -0.6, yaw2);
            let p = Point2::<Sensor>::new(px, 1.0);
            let a = (enu_from_body * body_from_sensor) * p;
            let b = enu_from_body * (body_from_sensor * p);
            prop_assert!((a.coords - b.coords).norm() < 1e-9);
        }

        #[test]
        fn pose3_compose_with_inverse_is_identity(x in -1e3f64..1e3, y in -1e3f64..1e3,
                                                  z in -10.0f64..10.0, roll in -0.5f64..0.5,
                                                  pitch in -0.5f64..0.5, yaw in -4.0f64..4.0,
                                                  px in -50.0f64..50.0, pz in -5.0f64..5.0) {
            let a = Pose3::<Enu, Body>::from_xyz_rpy(x, y, z, roll, pitch, yaw);
            let id = a.inverse() * a;
            prop_assert!(id.iso.translation.vector.norm() < 1e-9 && id.iso.rotation.angle() < 1e-9);
            let p = Point3::<Body>::new(px, 1.0, pz);
            let q = a.inverse() * (a * p);
            prop_assert!((q.coords - p.coords).norm() < 1e-9);
        }

        #[test]
        fn pose3_planar_agrees_with_pose2(x in -1e3f64..1e3, y in -1e3f64..1e3, yaw1 in -3.0f64..3.0,
                                          yaw2 in -3.0f64..3.0, px in -5.0f64..5.0, py in -5.0f64..5.0) {
            let enu_from_body = Pose3::<Enu, Body>::from_planar(x, y, 1.0, yaw1);
            let body_from_radar = Pose3::<Body, Radar>::from_planar(1.2, -0.6, 0.5, yaw2);
            let p3 = (enu_from_body * body_from_radar) * Point3::<Radar>::new(px, py, 0.0);
            let p2 = (enu_from_body.planar() * body_from_radar.planar()) * Point2::<Radar>::new(px, py);
            prop_assert!((p3.xy().coords - p2.coords).norm() < 1e-9);
            prop_assert!((p3.z() - 1.5).abs() < 1e-9);
            let yaw = (enu_from_body * body_from_radar).yaw();
            prop_assert!(crate::angle::wrap_angle(yaw - (yaw1 + yaw2)).abs() < 1e-9);
        }
    }

    #[test]
    fn a_zero_yaw_mount_is_exact() {
        let m = Pose3::<Body, SignCamera>::from_planar(1.2, -0.5, 0.9, 0.0);
        let p = m * Point3::<SignCamera>::new(0.1, 0.2, 0.3);
        assert_eq!(p.to_array(), [1.2 + 0.1, -0.5 + 0.2, 0.9 + 0.3]);
        assert_eq!(m.yaw(), 0.0);
    }
}

//! Typed coordinate frames: a world (ENU) point cannot be passed where a body or sensor point is
//! expected.
//!
//! Conventions (DESIGN.md section 2):
//! - [`Enu`]: local East-North-Up tangent plane at a configured origin, metres.
//! - [`Body`]: vehicle body frame, ISO 8855: x forward, y left, z up, origin at the centre of mass.
//! - [`Sensor`]: a sensor's own frame in the same right-handed "x along boresight, y left, z up"
//!   convention (radar and sign camera bearings are counter-clockwise, left positive). Drivers
//!   convert vendor frames (TI radar: x right, y boresight; OpenCV camera: x right, y down,
//!   z forward) at the edge.
//!
//! Transforms are named for what they do: an [`Pose2<Enu, Body>`] (alias [`EnuFromBody`]) maps
//! body coordinates to ENU coordinates, `p_enu = enu_from_body * p_body`.

use core::fmt;
use core::marker::PhantomData;
use core::ops::{Add, Mul, Sub};

use nalgebra::{Rotation2, Vector2, Vector3};

use crate::angle::wrap_angle;

/// A coordinate frame marker. Zero-sized; used only as a type parameter.
pub trait Frame: Copy + Clone + fmt::Debug + PartialEq + 'static {
    /// Human-readable name, used in `Debug` output.
    const NAME: &'static str;
}

/// Local East-North-Up world frame (metres) about a [`crate::geo::LocalTangentPlane`] origin.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Enu;
/// Vehicle body frame (ISO 8855: x forward, y left, z up) at the centre of mass.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Body;
/// A sensor frame (x along boresight, y left, z up), at the sensor's mount.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Sensor;

impl Frame for Enu {
    const NAME: &'static str = "enu";
}
impl Frame for Body {
    const NAME: &'static str = "body";
}
impl Frame for Sensor {
    const NAME: &'static str = "sensor";
}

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

impl<F: Frame> Sub for Point2<F> {
    type Output = Vector2F<F>;
    fn sub(self, o: Self) -> Vector2F<F> {
        Vector2F::from_coords(self.coords - o.coords)
    }
}

impl<F: Frame> Add<Vector2F<F>> for Point2<F> {
    type Output = Point2<F>;
    fn add(self, v: Vector2F<F>) -> Point2<F> {
        Point2::from_coords(self.coords + v.coords)
    }
}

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
    }
}

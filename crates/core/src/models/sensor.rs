//! Measurement models: linear position; range / bearing (/ range rate) and bearing-only from a
//! sensor mounted on the body to a known world point.
//!
//! Bearings are measured in the sensor frame, counter-clockwise (left) positive from the
//! boresight, radians; residuals of angle components are wrapped.

use crate::angle::wrap_angle;
use crate::frames::{Body, Enu, Frame, Point2, Pose2, Sensor};
use crate::linalg::{Matrix, Vector};

/// A measurement model `z = h(x) + v`, `v ~ N(0, R)`, with `N` state and `M` measurement
/// components. A model value is cheap to build, so a per-measurement noise (e.g. range noise
/// growing with distance) is simply a new model value per measurement.
pub trait SensorModel<const N: usize, const M: usize> {
    /// Indices of measurement components that are angles (their residuals are wrapped).
    const ANGLES: &'static [usize] = &[];

    /// The predicted measurement h(x).
    fn measure(&self, x: &Vector<N>) -> Vector<M>;

    /// dh/dx at x.
    fn jacobian(&self, x: &Vector<N>) -> Matrix<M, N>;

    /// Measurement-noise covariance R (may depend on the state, e.g. range-dependent noise).
    fn noise_covariance(&self, x: &Vector<N>) -> Matrix<M, M>;

    /// The residual z - z_pred with angle components wrapped to (-pi, pi].
    fn residual(&self, z: &Vector<M>, z_pred: &Vector<M>) -> Vector<M> {
        let mut y = z - z_pred;
        for &i in Self::ANGLES {
            y[i] = wrap_angle(y[i]);
        }
        y
    }
}

/// A linear measurement model `z = H x + v`, usable by the linear KF.
pub trait LinearSensorModel<const N: usize, const M: usize>: SensorModel<N, M> {
    /// The measurement matrix H.
    fn matrix(&self) -> Matrix<M, N>;
    /// When H only picks state components (row `k` of H is the unit row of component
    /// `sel[k]`): those components. The KF then takes rows and columns instead of multiplying
    /// by 0 and 1 (the same result to the last bit). Default: `None` (a general H).
    #[inline]
    fn selection(&self) -> Option<[usize; M]> {
        None
    }
}

/// Where the pose lives inside a state vector: east/north position (m), yaw (rad, CCW from
/// East) and, for range-rate measurements, speed along the heading (m/s).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PoseLayout {
    /// Index of the east position.
    pub x: usize,
    /// Index of the north position.
    pub y: usize,
    /// Index of the yaw.
    pub yaw: usize,
    /// Index of the speed (None when the state has no speed).
    pub speed: Option<usize>,
}

impl PoseLayout {
    /// The layout of the kinematic bicycle state `[x, y, v, psi]`.
    pub const BICYCLE: PoseLayout = PoseLayout { x: 0, y: 1, yaw: 3, speed: Some(2) };
    /// The layout of the CTRV state `[x, y, v, psi, omega]`.
    pub const CTRV: PoseLayout = PoseLayout { x: 0, y: 1, yaw: 3, speed: Some(2) };
}

/// Direct observation of two state components (east and north position), e.g. a GNSS fix or a
/// road-side track of the vehicle.
///
/// ```
/// use infraloc_core::models::{PositionSensor, SensorModel};
/// use infraloc_core::{linalg::{Matrix, Vector}};
/// let gps = PositionSensor::new(0, 2, Matrix::<2, 2>::identity() * 0.25); // CV state [x, vx, y, vy]
/// let z = SensorModel::<4, 2>::measure(&gps, &Vector::<4>::new(3.0, 1.0, 4.0, 0.0));
/// assert_eq!((z[0], z[1]), (3.0, 4.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionSensor {
    /// Index of the east position in the state.
    pub x_index: usize,
    /// Index of the north position in the state.
    pub y_index: usize,
    /// Measurement covariance, m^2.
    pub cov: Matrix<2, 2>,
}

impl PositionSensor {
    /// A position sensor observing state components `x_index`, `y_index` with covariance `cov`.
    pub fn new(x_index: usize, y_index: usize, cov: Matrix<2, 2>) -> Self {
        Self { x_index, y_index, cov }
    }
}

impl<const N: usize> SensorModel<N, 2> for PositionSensor {
    #[inline]
    fn measure(&self, x: &Vector<N>) -> Vector<2> {
        Vector::<2>::new(x[self.x_index], x[self.y_index])
    }
    #[inline]
    fn jacobian(&self, _x: &Vector<N>) -> Matrix<2, N> {
        self.matrix()
    }
    #[inline]
    fn noise_covariance(&self, _x: &Vector<N>) -> Matrix<2, 2> {
        self.cov
    }
}

impl<const N: usize> LinearSensorModel<N, 2> for PositionSensor {
    #[inline]
    fn matrix(&self) -> Matrix<2, N> {
        let mut h = Matrix::<2, N>::zeros();
        h[(0, self.x_index)] = 1.0;
        h[(1, self.y_index)] = 1.0;
        h
    }
    #[inline]
    fn selection(&self) -> Option<[usize; 2]> {
        Some([self.x_index, self.y_index])
    }
}

/// Geometry of a known landmark seen from a body-mounted sensor, with partial derivatives.
struct LandmarkGeometry {
    range: f64,
    bearing: f64,
    /// d range / d (x, y, yaw)
    dr: [f64; 3],
    /// d bearing / d (x, y, yaw)
    db: [f64; 3],
}

fn landmark_geometry<const N: usize, S: Frame>(
    x: &Vector<N>,
    layout: &PoseLayout,
    mount: &Pose2<Body, S>,
    landmark: &Point2<Enu>,
) -> LandmarkGeometry {
    let (s, c) = x[layout.yaw].sin_cos();
    let (lx, ly) = (mount.translation.x, mount.translation.y);
    // Sensor position in ENU: p + R(psi) l.
    let sx = x[layout.x] + c * lx - s * ly;
    let sy = x[layout.y] + s * lx + c * ly;
    let dx = landmark.x() - sx;
    let dy = landmark.y() - sy;
    let r2 = (dx * dx + dy * dy).max(1e-12);
    let range = r2.sqrt();
    let bearing = wrap_angle(dy.atan2(dx) - x[layout.yaw] - mount.yaw);
    // d(dx, dy)/d(x, y, yaw).
    let ddx = [-1.0, 0.0, s * lx + c * ly];
    let ddy = [0.0, -1.0, -(c * lx - s * ly)];
    let mut dr = [0.0; 3];
    let mut db = [0.0; 3];
    for k in 0..3 {
        dr[k] = (dx * ddx[k] + dy * ddy[k]) / range;
        db[k] = (dx * ddy[k] - dy * ddx[k]) / r2;
    }
    db[2] -= 1.0;
    LandmarkGeometry { range, bearing, dr, db }
}

macro_rules! fill_row {
    ($h:expr, $row:expr, $layout:expr, $d:expr) => {
        $h[($row, $layout.x)] += $d[0];
        $h[($row, $layout.y)] += $d[1];
        $h[($row, $layout.yaw)] += $d[2];
    };
}

/// Range (m) and bearing (rad, CCW from the sensor boresight) of a known world point seen by a
/// sensor at `mount` on the body: `z = [range, bearing]`.
///
/// ```
/// use infraloc_core::frames::{BodyFromSensor, Point2};
/// use infraloc_core::{linalg::{Matrix, Vector}};
/// use infraloc_core::models::{PoseLayout, RangeBearing, SensorModel};
/// let m = RangeBearing {
///     layout: PoseLayout::BICYCLE,
///     mount: BodyFromSensor::identity(),
///     landmark: Point2::new(10.0, 10.0),
///     cov: Matrix::<2, 2>::from_diagonal(&Vector::<2>::new(0.01, 1e-4)),
/// };
/// let z = m.measure(&Vector::<4>::new(0.0, 0.0, 5.0, 0.0));
/// assert!((z[0] - 200f64.sqrt()).abs() < 1e-12);
/// assert!((z[1] - std::f64::consts::FRAC_PI_4).abs() < 1e-12); // 45 deg to the left
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeBearing<S: Frame = Sensor> {
    /// Where the pose lives in the state.
    pub layout: PoseLayout,
    /// The sensor mount on the body, `body_from_sensor`.
    pub mount: Pose2<Body, S>,
    /// The landmark, ENU metres.
    pub landmark: Point2<Enu>,
    /// Noise covariance of [range m, bearing rad].
    pub cov: Matrix<2, 2>,
}

impl<const N: usize, S: Frame> SensorModel<N, 2> for RangeBearing<S> {
    const ANGLES: &'static [usize] = &[1];
    fn measure(&self, x: &Vector<N>) -> Vector<2> {
        let g = landmark_geometry(x, &self.layout, &self.mount, &self.landmark);
        Vector::<2>::new(g.range, g.bearing)
    }
    fn jacobian(&self, x: &Vector<N>) -> Matrix<2, N> {
        let g = landmark_geometry(x, &self.layout, &self.mount, &self.landmark);
        let mut h = Matrix::<2, N>::zeros();
        fill_row!(h, 0, self.layout, g.dr);
        fill_row!(h, 1, self.layout, g.db);
        h
    }
    fn noise_covariance(&self, _x: &Vector<N>) -> Matrix<2, 2> {
        self.cov
    }
}

/// Bearing only (rad, CCW from the sensor boresight) of a known world point.
///
/// ```
/// use infraloc_core::frames::{BodyFromSensor, Point2};
/// use infraloc_core::{linalg::{Matrix, Vector}};
/// use infraloc_core::models::{Bearing, PoseLayout, SensorModel};
/// let m = Bearing { layout: PoseLayout::BICYCLE, mount: BodyFromSensor::identity(),
///                   landmark: Point2::new(0.0, 5.0), var: 1e-4 };
/// let z = m.measure(&Vector::<4>::new(0.0, 0.0, 5.0, 0.0));
/// assert!((z[0] - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bearing<S: Frame = Sensor> {
    /// Where the pose lives in the state.
    pub layout: PoseLayout,
    /// The sensor mount on the body, `body_from_sensor`.
    pub mount: Pose2<Body, S>,
    /// The landmark, ENU metres.
    pub landmark: Point2<Enu>,
    /// Bearing variance, rad^2.
    pub var: f64,
}

impl<const N: usize, S: Frame> SensorModel<N, 1> for Bearing<S> {
    const ANGLES: &'static [usize] = &[0];
    fn measure(&self, x: &Vector<N>) -> Vector<1> {
        Vector::<1>::new(landmark_geometry(x, &self.layout, &self.mount, &self.landmark).bearing)
    }
    fn jacobian(&self, x: &Vector<N>) -> Matrix<1, N> {
        let g = landmark_geometry(x, &self.layout, &self.mount, &self.landmark);
        let mut h = Matrix::<1, N>::zeros();
        fill_row!(h, 0, self.layout, g.db);
        h
    }
    fn noise_covariance(&self, _x: &Vector<N>) -> Matrix<1, 1> {
        Matrix::<1, 1>::new(self.var)
    }
}

/// Range (m), bearing (rad) and range rate (m/s) of a *stationary* known world point seen by a
/// body-mounted sensor: `rdot = -v cos(bearing + mount_yaw)` (docs/design.md 3; the sensor moves with
/// the body's speed along its heading, lever-arm rotation and side slip neglected).
/// Requires `layout.speed`; without it the range rate is predicted as 0.
///
/// ```
/// use infraloc_core::frames::{BodyFromSensor, Point2};
/// use infraloc_core::{linalg::{Matrix, Vector}};
/// use infraloc_core::models::{PoseLayout, RangeBearingRate, SensorModel};
/// let m = RangeBearingRate { layout: PoseLayout::BICYCLE, mount: BodyFromSensor::identity(),
///                            landmark: Point2::new(20.0, 0.0), cov: Matrix::<3, 3>::identity() };
/// let z = m.measure(&Vector::<4>::new(0.0, 0.0, 8.0, 0.0));
/// assert!((z[2] + 8.0).abs() < 1e-12); // closing at 8 m/s
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeBearingRate<S: Frame = Sensor> {
    /// Where the pose and speed live in the state.
    pub layout: PoseLayout,
    /// The sensor mount on the body, `body_from_sensor`.
    pub mount: Pose2<Body, S>,
    /// The landmark, ENU metres.
    pub landmark: Point2<Enu>,
    /// Noise covariance of [range m, bearing rad, range rate m/s].
    pub cov: Matrix<3, 3>,
}

impl<const N: usize, S: Frame> SensorModel<N, 3> for RangeBearingRate<S> {
    const ANGLES: &'static [usize] = &[1];
    fn measure(&self, x: &Vector<N>) -> Vector<3> {
        let g = landmark_geometry(x, &self.layout, &self.mount, &self.landmark);
        let v = self.layout.speed.map_or(0.0, |i| x[i]);
        Vector::<3>::new(g.range, g.bearing, -v * (g.bearing + self.mount.yaw).cos())
    }
    fn jacobian(&self, x: &Vector<N>) -> Matrix<3, N> {
        let g = landmark_geometry(x, &self.layout, &self.mount, &self.landmark);
        let mut h = Matrix::<3, N>::zeros();
        fill_row!(h, 0, self.layout, g.dr);
        fill_row!(h, 1, self.layout, g.db);
        if let Some(iv) = self.layout.speed {
            let v = x[iv];
            let (s, c) = (g.bearing + self.mount.yaw).sin_cos();
            let d = [v * s * g.db[0], v * s * g.db[1], v * s * g.db[2]];
            fill_row!(h, 2, self.layout, d);
            h[(2, iv)] += -c;
        }
        h
    }
    fn noise_covariance(&self, _x: &Vector<N>) -> Matrix<3, 3> {
        self.cov
    }
}

/// Direct observation of one state component (e.g. wheel speed of the speed state).
///
/// ```
/// use infraloc_core::models::{ScalarSensor, SensorModel};
/// use infraloc_core::linalg::Vector;
/// let speed = ScalarSensor { index: 2, var: 0.01 };
/// assert_eq!(SensorModel::<4, 1>::measure(&speed, &Vector::<4>::new(0.0, 0.0, 7.0, 0.0))[0], 7.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalarSensor {
    /// Index of the observed state component.
    pub index: usize,
    /// Measurement variance, in the component's units squared.
    pub var: f64,
}

impl<const N: usize> SensorModel<N, 1> for ScalarSensor {
    fn measure(&self, x: &Vector<N>) -> Vector<1> {
        Vector::<1>::new(x[self.index])
    }
    fn jacobian(&self, _x: &Vector<N>) -> Matrix<1, N> {
        self.matrix()
    }
    fn noise_covariance(&self, _x: &Vector<N>) -> Matrix<1, 1> {
        Matrix::<1, 1>::new(self.var)
    }
}

impl<const N: usize> LinearSensorModel<N, 1> for ScalarSensor {
    fn matrix(&self) -> Matrix<1, N> {
        let mut h = Matrix::<1, N>::zeros();
        h[(0, self.index)] = 1.0;
        h
    }
    #[inline]
    fn selection(&self) -> Option<[usize; 1]> {
        Some([self.index])
    }
}

/// A landmark measurement whose landmark position carries a survey error that is estimated in
/// the state: the landmark is at `(surveyed position) + (x[offset], x[offset + 1])` (ENU m).
///
/// A surveyed sign is off by its survey error on *every* observation, so the error is static
/// and cannot be averaged away: modelling it as white measurement noise would let a filter that
/// sees the sign 20 times a second become far more confident than the map allows. As two state
/// components per landmark the error is exact, and the filter's world-frame position covariance
/// stays honest.
///
/// `inner` is any landmark model that depends on the sensor position only through
/// `landmark - sensor` (every model here: [`RangeBearing`], [`Bearing`], [`RangeBearingRate`]).
/// Moving the landmark by `d` is then the same as moving the vehicle by `-d`, so this model
/// evaluates `inner` at the state with `(x, y)` shifted by minus the offset, and the Jacobian
/// columns of the offset are minus those of the position.
///
/// ```
/// use infraloc_core::frames::{BodyFromSensor, Point2};
/// use infraloc_core::{linalg::{Matrix, Vector}};
/// use infraloc_core::models::{LandmarkOffset, PoseLayout, RangeBearing, SensorModel};
/// let inner = RangeBearing {
///     layout: PoseLayout::BICYCLE,
///     mount: BodyFromSensor::identity(),
///     landmark: Point2::new(10.0, 0.0),
///     cov: Matrix::<2, 2>::identity() * 1e-2,
/// };
/// // State [x, y, v, psi, dx, dy]: the landmark is really 0.5 m further east.
/// let m = LandmarkOffset { inner, layout: PoseLayout::BICYCLE, offset: 4 };
/// let x = Vector::<6>::from_column_slice(&[0.0, 0.0, 5.0, 0.0, 0.5, 0.0]);
/// assert!((m.measure(&x)[0] - 10.5).abs() < 1e-12);
/// let h = m.jacobian(&x);
/// assert_eq!(h[(0, 4)], -h[(0, 0)]); // d range / d offset = -d range / d x
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandmarkOffset<S> {
    /// The measurement model of the surveyed landmark.
    pub inner: S,
    /// Where the pose lives in the state (the position indices `inner` uses).
    pub layout: PoseLayout,
    /// Index of the landmark's east offset in the state; the north offset follows it.
    pub offset: usize,
}

impl<S> LandmarkOffset<S> {
    fn shifted<const N: usize>(&self, x: &Vector<N>) -> Vector<N> {
        let mut xs = *x;
        xs[self.layout.x] -= x[self.offset];
        xs[self.layout.y] -= x[self.offset + 1];
        xs
    }
}

impl<const N: usize, const M: usize, S: SensorModel<N, M>> SensorModel<N, M> for LandmarkOffset<S> {
    const ANGLES: &'static [usize] = S::ANGLES;
    fn measure(&self, x: &Vector<N>) -> Vector<M> {
        self.inner.measure(&self.shifted(x))
    }
    fn jacobian(&self, x: &Vector<N>) -> Matrix<M, N> {
        let mut h = self.inner.jacobian(&self.shifted(x));
        for r in 0..M {
            h[(r, self.offset)] -= h[(r, self.layout.x)];
            h[(r, self.offset + 1)] -= h[(r, self.layout.y)];
        }
        h
    }
    fn noise_covariance(&self, x: &Vector<N>) -> Matrix<M, M> {
        self.inner.noise_covariance(&self.shifted(x))
    }
    fn residual(&self, z: &Vector<M>, z_pred: &Vector<M>) -> Vector<M> {
        self.inner.residual(z, z_pred)
    }
}

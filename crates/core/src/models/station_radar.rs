//! A road-side radar at a known world pose observing a moving target: range, azimuth and range
//! rate of the target's Cartesian state (the tracker's measurement model for radar detections;
//! the inverse geometry of [`crate::models::RangeBearingRate`], where the sensor moves and the
//! point is fixed).
//!
//! With `d = p - P` the target position relative to the radar (ENU), `r = |d|`:
//! `range = r`, `azimuth = wrap(atan2(d_y, d_x) - theta)` (the radar's frame: x boresight, y left,
//! azimuth counter-clockwise from boresight), `range rate = d . v / r` (positive moving away).
//! The Jacobian is analytic and checked against central differences in a property test. The
//! geometry is singular at the radar itself (`r = 0`, no azimuth): a target there gives a
//! non-finite Jacobian, which the filters report as an error, never a NaN estimate.

use crate::angle::wrap_angle;
use crate::frames::{Enu, Pose2, Radar};
use crate::linalg::{Matrix, Vector};
use crate::models::{SensorModel, ca, cv};

/// Where the Cartesian kinematics live inside a state vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CartesianLayout {
    /// Index of the east position, m.
    pub x: usize,
    /// Index of the east velocity, m/s.
    pub vx: usize,
    /// Index of the north position, m.
    pub y: usize,
    /// Index of the north velocity, m/s.
    pub vy: usize,
}

impl CartesianLayout {
    /// The constant-velocity state `[x, vx, y, vy]` ([`crate::models::cv`]).
    pub const CV: CartesianLayout = CartesianLayout { x: cv::X, vx: cv::VX, y: cv::Y, vy: cv::VY };
    /// The constant-acceleration state `[x, vx, ax, y, vy, ay]` ([`crate::models::ca`]).
    pub const CA: CartesianLayout = CartesianLayout { x: ca::X, vx: ca::VX, y: ca::Y, vy: ca::VY };
}

/// Range, azimuth and their derivatives for one state.
struct Geometry {
    dx: f64,
    dy: f64,
    r: f64,
    vx: f64,
    vy: f64,
}

impl Geometry {
    fn of<const N: usize>(pose: &Pose2<Enu, Radar>, l: CartesianLayout, x: &Vector<N>) -> Self {
        let dx = x[l.x] - pose.translation.x;
        let dy = x[l.y] - pose.translation.y;
        Self { dx, dy, r: dx.hypot(dy), vx: x[l.vx], vy: x[l.vy] }
    }
    fn azimuth(&self, theta: f64) -> f64 {
        wrap_angle(self.dy.atan2(self.dx) - theta)
    }
    fn range_rate(&self) -> f64 {
        (self.dx * self.vx + self.dy * self.vy) / self.r
    }
    /// Fills the range and azimuth rows (0 and 1) of a Jacobian.
    fn polar_rows<const M: usize, const N: usize>(&self, l: CartesianLayout) -> Matrix<M, N> {
        let mut j = Matrix::<M, N>::zeros();
        let r2 = self.r * self.r;
        j[(0, l.x)] = self.dx / self.r;
        j[(0, l.y)] = self.dy / self.r;
        j[(1, l.x)] = -self.dy / r2;
        j[(1, l.y)] = self.dx / r2;
        j
    }
}

/// Range (m), azimuth (rad) and range rate (m/s) of a target from a road-side radar (`M = 3`),
/// or range and azimuth only (`M = 2`, [`StationRadarPolar`], a radar without range rate).
///
/// ```
/// use infraloc_core::frames::Pose2;
/// use infraloc_core::linalg::{Matrix, Vector};
/// use infraloc_core::models::{SensorModel, StationRadar, station_radar::CartesianLayout};
/// // Radar at (0, -5) looking north; target 10 m north of it moving away at 2 m/s.
/// let radar = StationRadar {
///     enu_from_radar: Pose2::new(0.0, -5.0, std::f64::consts::FRAC_PI_2),
///     layout: CartesianLayout::CV,
///     cov: Matrix::<3, 3>::identity(),
/// };
/// let z = radar.measure(&Vector::<4>::new(0.0, 0.0, 5.0, 2.0));
/// assert!((z[0] - 10.0).abs() < 1e-12 && z[1].abs() < 1e-12 && (z[2] - 2.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StationRadar<const M: usize = 3> {
    /// The radar's calibrated pose in the world.
    pub enu_from_radar: Pose2<Enu, Radar>,
    /// Where the target's position and velocity are in the state.
    pub layout: CartesianLayout,
    /// Noise covariance of (range m, azimuth rad[, range rate m/s]).
    pub cov: Matrix<M, M>,
}

/// Range (m) and azimuth (rad) only, for a radar that gives no range rate.
pub type StationRadarPolar = StationRadar<2>;

impl<const N: usize> SensorModel<N, 3> for StationRadar<3> {
    const ANGLES: &'static [usize] = &[1];

    fn measure(&self, x: &Vector<N>) -> Vector<3> {
        let g = Geometry::of(&self.enu_from_radar, self.layout, x);
        Vector::<3>::new(g.r, g.azimuth(self.enu_from_radar.yaw), g.range_rate())
    }

    fn jacobian(&self, x: &Vector<N>) -> Matrix<3, N> {
        let l = self.layout;
        let g = Geometry::of(&self.enu_from_radar, l, x);
        let mut j = g.polar_rows::<3, N>(l);
        let rdot = g.range_rate();
        j[(2, l.x)] = (g.vx - rdot * g.dx / g.r) / g.r;
        j[(2, l.y)] = (g.vy - rdot * g.dy / g.r) / g.r;
        j[(2, l.vx)] = g.dx / g.r;
        j[(2, l.vy)] = g.dy / g.r;
        j
    }

    fn noise_covariance(&self, _x: &Vector<N>) -> Matrix<3, 3> {
        self.cov
    }
}

impl<const N: usize> SensorModel<N, 2> for StationRadar<2> {
    const ANGLES: &'static [usize] = &[1];

    fn measure(&self, x: &Vector<N>) -> Vector<2> {
        let g = Geometry::of(&self.enu_from_radar, self.layout, x);
        Vector::<2>::new(g.r, g.azimuth(self.enu_from_radar.yaw))
    }

    fn jacobian(&self, x: &Vector<N>) -> Matrix<2, N> {
        Geometry::of(&self.enu_from_radar, self.layout, x).polar_rows::<2, N>(self.layout)
    }

    fn noise_covariance(&self, _x: &Vector<N>) -> Matrix<2, 2> {
        self.cov
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Central-difference step, m or m/s: small against the 1-50 m geometry of the test, large
    /// enough that round-off (~1e-16 / 1e-5) stays far below the tolerance.
    const STEP: f64 = 1e-5;

    fn numeric<const M: usize, S: SensorModel<4, M>>(s: &S, x: &Vector<4>) -> Matrix<M, 4> {
        let mut j = Matrix::<M, 4>::zeros();
        for k in 0..4 {
            let mut hi = *x;
            let mut lo = *x;
            hi[k] += STEP;
            lo[k] -= STEP;
            let d = s.residual(&s.measure(&hi), &s.measure(&lo)) / (2.0 * STEP);
            j.set_column(k, &d);
        }
        j
    }

    proptest! {
        #[test]
        fn jacobians_match_central_differences(
            px in -20.0f64..20.0, py in -20.0f64..20.0, theta in -3.1f64..3.1,
            dist in 1.0f64..50.0, bearing in -3.1f64..3.1, vx in -30.0f64..30.0, vy in -30.0f64..30.0,
        ) {
            let pose = Pose2::<Enu, Radar>::new(px, py, theta);
            let x = Vector::<4>::new(px + dist * bearing.cos(), vx, py + dist * bearing.sin(), vy);
            let full = StationRadar { enu_from_radar: pose, layout: CartesianLayout::CV, cov: Matrix::<3, 3>::identity() };
            let polar = StationRadarPolar { enu_from_radar: pose, layout: CartesianLayout::CV, cov: Matrix::<2, 2>::identity() };
            let err3 = (SensorModel::<4, 3>::jacobian(&full, &x) - numeric(&full, &x)).amax();
            let err2 = (SensorModel::<4, 2>::jacobian(&polar, &x) - numeric(&polar, &x)).amax();
            prop_assert!(err3 < 1e-6, "range/azimuth/rate Jacobian off by {err3}");
            prop_assert!(err2 < 1e-6, "range/azimuth Jacobian off by {err2}");
            let z = SensorModel::<4, 3>::measure(&full, &x);
            prop_assert!((z[0] - dist).abs() < 1e-9);
            prop_assert!(z[1] > -std::f64::consts::PI && z[1] <= std::f64::consts::PI);
        }
    }

    #[test]
    fn azimuth_residual_is_wrapped() {
        let radar = StationRadar {
            enu_from_radar: Pose2::new(0.0, 0.0, std::f64::consts::PI),
            layout: CartesianLayout::CV,
            cov: Matrix::<3, 3>::identity(),
        };
        let y = SensorModel::<4, 3>::residual(
            &radar,
            &Vector::<3>::new(1.0, 3.1, 0.0),
            &Vector::<3>::new(1.0, -3.1, 0.0),
        );
        assert!((y[1] - (6.2 - std::f64::consts::TAU)).abs() < 1e-12);
    }
}

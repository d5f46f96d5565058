//! Constant-velocity model (thesis eq. 2.19-2.22, corrected per docs/design.md 3: the thesis calls it
//! "constant acceleration" but its F is constant velocity, and its single Gamma couples the x and
//! y noise; here Q is block diagonal, one piecewise-white-acceleration block per axis).

use crate::linalg::{Matrix, Vector};
use crate::models::motion::{LinearMotionModel, MotionModel, two_axis_white_noise};

/// State index: east position x, metres.
pub const X: usize = 0;
/// State index: east velocity, m/s.
pub const VX: usize = 1;
/// State index: north position y, metres.
pub const Y: usize = 2;
/// State index: north velocity, m/s.
pub const VY: usize = 3;
/// State dimension.
pub const DIM: usize = 4;

/// Constant velocity in 2-D, state `[x, vx, y, vy]`, no input.
///
/// Q per axis = `accel_var * [[dt^4/4, dt^3/2], [dt^3/2, dt^2]]` (FilterPy's
/// `Q_discrete_white_noise(dim=2)`), with `accel_var` the variance of the piecewise-constant
/// acceleration, (m/s^2)^2.
///
/// ```
/// use infraloc_core::models::{ConstantVelocity, MotionModel};
/// use infraloc_core::linalg::Vector;
/// let cv = ConstantVelocity::new(1.0);
/// let x = cv.transition(&Vector::<4>::new(0.0, 2.0, 0.0, -1.0), &Vector::<0>::zeros(), 0.5);
/// assert_eq!((x[0], x[2]), (1.0, -0.5));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ConstantVelocity {
    /// Acceleration variance along east, (m/s^2)^2.
    pub accel_var_x: f64,
    /// Acceleration variance along north, (m/s^2)^2.
    pub accel_var_y: f64,
}

impl ConstantVelocity {
    /// The same acceleration variance (m/s^2)^2 on both axes.
    pub fn new(accel_var: f64) -> Self {
        Self { accel_var_x: accel_var, accel_var_y: accel_var }
    }
}

impl MotionModel<4, 0> for ConstantVelocity {
    fn transition(&self, x: &Vector<4>, _u: &Vector<0>, dt: f64) -> Vector<4> {
        Vector::<4>::new(x[X] + x[VX] * dt, x[VX], x[Y] + x[VY] * dt, x[VY])
    }
    fn jacobian_state(&self, _x: &Vector<4>, _u: &Vector<0>, dt: f64) -> Matrix<4, 4> {
        self.transition_matrix(dt)
    }
    fn jacobian_input(&self, _x: &Vector<4>, _u: &Vector<0>, _dt: f64) -> Matrix<4, 0> {
        Matrix::<4, 0>::zeros()
    }
    fn process_noise(&self, _x: &Vector<4>, _u: &Vector<0>, dt: f64) -> Matrix<4, 4> {
        two_axis_white_noise::<4, 2>(dt, self.accel_var_x, self.accel_var_y)
    }
}

impl LinearMotionModel<4, 0> for ConstantVelocity {
    fn transition_matrix(&self, dt: f64) -> Matrix<4, 4> {
        let mut f = Matrix::<4, 4>::identity();
        f[(X, VX)] = dt;
        f[(Y, VY)] = dt;
        f
    }
    fn control_matrix(&self, _dt: f64) -> Matrix<4, 0> {
        Matrix::<4, 0>::zeros()
    }
}

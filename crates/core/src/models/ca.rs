//! Constant-acceleration model (a real one: the thesis' "constant acceleration" is constant
//! velocity, see [`crate::models::cv`]).

use crate::linalg::{Matrix, Vector};
use crate::models::motion::{LinearMotionModel, MotionModel, two_axis_white_noise};

/// State index: east position, m.
pub const X: usize = 0;
/// State index: east velocity, m/s.
pub const VX: usize = 1;
/// State index: east acceleration, m/s^2.
pub const AX: usize = 2;
/// State index: north position, m.
pub const Y: usize = 3;
/// State index: north velocity, m/s.
pub const VY: usize = 4;
/// State index: north acceleration, m/s^2.
pub const AY: usize = 5;

/// Constant acceleration in 2-D, state `[x, vx, ax, y, vy, ay]`, no input.
///
/// Q per axis is the piecewise-constant white-jerk block `jerk_var * g g^T`,
/// g = [dt^2/2, dt, 1] (FilterPy's `Q_discrete_white_noise(dim=3)`).
///
/// ```
/// use infraloc_core::models::{ConstantAcceleration, MotionModel};
/// use infraloc_core::linalg::Vector;
/// let ca = ConstantAcceleration::new(0.1);
/// let x0 = Vector::<6>::from_column_slice(&[0.0, 1.0, 2.0, 0.0, 0.0, 0.0]);
/// let x1 = ca.transition(&x0, &Vector::<0>::zeros(), 1.0);
/// assert_eq!((x1[0], x1[1]), (2.0, 3.0)); // x = v t + a t^2 / 2
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ConstantAcceleration {
    /// Jerk variance along east, (m/s^3)^2.
    pub jerk_var_x: f64,
    /// Jerk variance along north, (m/s^3)^2.
    pub jerk_var_y: f64,
}

impl ConstantAcceleration {
    /// The same jerk variance (m/s^3)^2 on both axes.
    pub fn new(jerk_var: f64) -> Self {
        Self { jerk_var_x: jerk_var, jerk_var_y: jerk_var }
    }
}

impl MotionModel<6, 0> for ConstantAcceleration {
    fn transition(&self, x: &Vector<6>, _u: &Vector<0>, dt: f64) -> Vector<6> {
        self.transition_matrix(dt) * x
    }
    fn jacobian_state(&self, _x: &Vector<6>, _u: &Vector<0>, dt: f64) -> Matrix<6, 6> {
        self.transition_matrix(dt)
    }
    fn jacobian_input(&self, _x: &Vector<6>, _u: &Vector<0>, _dt: f64) -> Matrix<6, 0> {
        Matrix::<6, 0>::zeros()
    }
    fn process_noise(&self, _x: &Vector<6>, _u: &Vector<0>, dt: f64) -> Matrix<6, 6> {
        two_axis_white_noise::<6, 3>(dt, self.jerk_var_x, self.jerk_var_y)
    }
}

impl LinearMotionModel<6, 0> for ConstantAcceleration {
    fn transition_matrix(&self, dt: f64) -> Matrix<6, 6> {
        let mut f = Matrix::<6, 6>::identity();
        for base in [X, Y] {
            f[(base, base + 1)] = dt;
            f[(base, base + 2)] = 0.5 * dt * dt;
            f[(base + 1, base + 2)] = dt;
        }
        f
    }
    fn control_matrix(&self, _dt: f64) -> Matrix<6, 0> {
        Matrix::<6, 0>::zeros()
    }
}

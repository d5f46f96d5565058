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
    #[inline]
    fn transition(&self, x: &Vector<4>, _u: &Vector<0>, dt: f64) -> Vector<4> {
        Vector::<4>::new(x[X] + x[VX] * dt, x[VX], x[Y] + x[VY] * dt, x[VY])
    }
    #[inline]
    fn jacobian_state(&self, _x: &Vector<4>, _u: &Vector<0>, dt: f64) -> Matrix<4, 4> {
        self.transition_matrix(dt)
    }
    #[inline]
    fn jacobian_input(&self, _x: &Vector<4>, _u: &Vector<0>, _dt: f64) -> Matrix<4, 0> {
        Matrix::<4, 0>::zeros()
    }
    #[inline]
    fn process_noise(&self, _x: &Vector<4>, _u: &Vector<0>, dt: f64) -> Matrix<4, 4> {
        two_axis_white_noise::<4, 2>(dt, self.accel_var_x, self.accel_var_y)
    }
}

impl LinearMotionModel<4, 0> for ConstantVelocity {
    #[inline]
    fn transition_matrix(&self, dt: f64) -> Matrix<4, 4> {
        let mut f = Matrix::<4, 4>::identity();
        f[(X, VX)] = dt;
        f[(Y, VY)] = dt;
        f
    }
    #[inline]
    fn control_matrix(&self, _dt: f64) -> Matrix<4, 0> {
        Matrix::<4, 0>::zeros()
    }
    /// `F P F^T` with `F = I + dt (e_x e_vx^T + e_y e_vy^T)`: `G = F P` adds `dt` times the
    /// velocity row to the position row, `G F^T` the same with columns — the dense product's
    /// sums without its terms in 0 and 1 (identical to the last bit).
    #[inline]
    fn propagate_covariance(&self, p: &Matrix<4, 4>, dt: f64) -> Matrix<4, 4> {
        let mut g = *p;
        for j in 0..4 {
            g[(X, j)] = p[(X, j)] + dt * p[(VX, j)];
            g[(Y, j)] = p[(Y, j)] + dt * p[(VY, j)];
        }
        let mut out = g;
        for i in 0..4 {
            out[(i, X)] = g[(i, X)] + g[(i, VX)] * dt;
            out[(i, Y)] = g[(i, Y)] + g[(i, VY)] * dt;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::sandwich;

    #[test]
    fn the_sparse_propagation_is_the_dense_product_to_the_bit() {
        let a = Matrix::<4, 4>::from_fn(|i, j| ((i * 7 + j * 3) % 5) as f64 * 0.37 - 0.6);
        let p = a * a.transpose();
        let cv = ConstantVelocity::new(1.0);
        for dt in [0.0, 0.01, 0.1, 0.333, 2.5] {
            assert_eq!(cv.propagate_covariance(&p, dt), sandwich(&cv.transition_matrix(dt), &p));
        }
    }
}

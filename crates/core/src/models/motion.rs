//! The motion-model traits.

use crate::linalg::{Matrix, Vector, sandwich};

/// A discrete-time motion model `x_{k+1} = f(x_k, u_k, dt) + w_k`, `w_k ~ N(0, Q)`, with `N`
/// state components and `U` inputs (`U = 0` for models without inputs).
///
/// Implementors hold the maths; the filters in [`crate::filter`] are generic over this trait.
pub trait MotionModel<const N: usize, const U: usize> {
    /// Indices of state components that are angles (wrapped to (-pi, pi] after each step and in
    /// every state difference).
    const ANGLES: &'static [usize] = &[];

    /// The transition f(x, u, dt). `dt` in seconds.
    fn transition(&self, x: &Vector<N>, u: &Vector<U>, dt: f64) -> Vector<N>;

    /// df/dx at (x, u, dt).
    fn jacobian_state(&self, x: &Vector<N>, u: &Vector<U>, dt: f64) -> Matrix<N, N>;

    /// df/du at (x, u, dt).
    fn jacobian_input(&self, x: &Vector<N>, u: &Vector<U>, dt: f64) -> Matrix<N, U>;

    /// Process-noise covariance Q over a step of `dt` seconds (symmetric positive semidefinite).
    fn process_noise(&self, x: &Vector<N>, u: &Vector<U>, dt: f64) -> Matrix<N, N>;
}

/// A linear motion model `x_{k+1} = F(dt) x_k + B(dt) u_k + w_k`, usable by the linear KF.
pub trait LinearMotionModel<const N: usize, const U: usize>: MotionModel<N, U> {
    /// The transition matrix F(dt).
    fn transition_matrix(&self, dt: f64) -> Matrix<N, N>;
    /// The control matrix B(dt).
    fn control_matrix(&self, dt: f64) -> Matrix<N, U>;
    /// `F(dt) P F(dt)^T`. The default is the dense product; a model whose F is sparse may
    /// override it with the same sums (skipping the products by 0 and 1, so the result is the
    /// same to the last bit).
    #[inline]
    fn propagate_covariance(&self, p: &Matrix<N, N>, dt: f64) -> Matrix<N, N> {
        sandwich(&self.transition_matrix(dt), p)
    }
}

/// The discrete piecewise-constant white-noise block for one axis (FilterPy's
/// `Q_discrete_white_noise`): `var * g g^T` with `g = [dt^2/2, dt, 1][..K]`. K = 2 gives the
/// constant-velocity block `[[dt^4/4, dt^3/2], [dt^3/2, dt^2]]`, K = 3 the constant-acceleration
/// one. Only K in 1..=3 is meaningful.
pub(crate) fn piecewise_white_block<const K: usize>(dt: f64, var: f64) -> Matrix<K, K> {
    let full = [0.5 * dt * dt, dt, 1.0];
    let g = Vector::<K>::from_fn(|i, _| full[i]);
    g * g.transpose() * var
}

/// Block-diagonal process noise of two independent axes laid out `[east.., north..]`, each a
/// `K`-state [`piecewise_white_block`]: east at index 0 with `var_east`, north at index `K` with
/// `var_north` (state dimension `N = 2 K`). The constant-velocity and constant-acceleration Q.
pub(crate) fn two_axis_white_noise<const N: usize, const K: usize>(
    dt: f64,
    var_east: f64,
    var_north: f64,
) -> Matrix<N, N> {
    const { assert!(N == 2 * K, "two axes of K states each") };
    let mut q = Matrix::<N, N>::zeros();
    q.fixed_view_mut::<K, K>(0, 0).copy_from(&piecewise_white_block::<K>(dt, var_east));
    q.fixed_view_mut::<K, K>(K, K).copy_from(&piecewise_white_block::<K>(dt, var_north));
    q
}

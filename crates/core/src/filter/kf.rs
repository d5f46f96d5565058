//! The linear Kalman filter.

use crate::error::Error;
use crate::filter::{Linearised, check_finite_vec, check_predicted, check_step};
use crate::gaussian::symmetrize;
use crate::linalg::mul_vec;
use crate::models::{LinearMotionModel, LinearSensorModel};
use crate::{
    gaussian::{Gaussian, Innovation, Updated},
    linalg::Vector,
};

/// Predicts `prior` over `dt` seconds with input `u`: `x' = F x + B u`, `P' = F P F^T + Q`.
///
/// ```
/// use infraloc_core::filter::kf;
/// use infraloc_core::{gaussian::Gaussian, linalg::{Matrix, Vector}};
/// use infraloc_core::models::ConstantVelocity;
/// let prior = Gaussian::new(Vector::<4>::new(0.0, 1.0, 0.0, 0.0), Matrix::<4, 4>::identity()).unwrap();
/// let pred = kf::predict(&ConstantVelocity::new(0.1), &prior, &Vector::<0>::zeros(), 1.0).unwrap();
/// assert_eq!(pred.mean[0], 1.0);
/// assert!(pred.cov[(0, 0)] > prior.cov[(0, 0)]);
/// ```
pub fn predict<const N: usize, const U: usize, Mo: LinearMotionModel<N, U>>(
    model: &Mo,
    prior: &Gaussian<N>,
    u: &Vector<U>,
    dt: f64,
) -> Result<Gaussian<N>, Error> {
    check_step(u, dt)?;
    let f = model.transition_matrix(dt);
    let mean = mul_vec(&f, &prior.mean) + mul_vec(&model.control_matrix(dt), u);
    let cov = model.propagate_covariance(&prior.cov, dt) + model.process_noise(&prior.mean, u, dt);
    let g = Gaussian { mean, cov: symmetrize(&cov) };
    check_predicted(&g)?;
    Ok(g)
}

/// The linearised form of a linear measurement: `H`, the residual `z - H x` (angles wrapped),
/// `R`, and H's selection when it only picks components.
#[inline]
fn linearise<const N: usize, const M: usize, S: LinearSensorModel<N, M>>(
    sensor: &S,
    prior: &Gaussian<N>,
    z: &Vector<M>,
) -> Linearised<N, M> {
    let h = sensor.matrix();
    let sel = sensor.selection();
    let hx = match sel {
        Some(sel) => Vector::<M>::from_fn(|i, _| prior.mean[sel[i]]),
        None => mul_vec(&h, &prior.mean),
    };
    let y = sensor.residual(z, &hx);
    Linearised { y, h, r: sensor.noise_covariance(&prior.mean), sel }
}

/// The innovation of measurement `z` against `prior` without updating (for gating).
pub fn innovation<const N: usize, const M: usize, S: LinearSensorModel<N, M>>(
    sensor: &S,
    prior: &Gaussian<N>,
    z: &Vector<M>,
) -> Result<Innovation<M>, Error> {
    linearise(sensor, prior, z).innovation(prior)
}

/// Updates `prior` with measurement `z` (Joseph form, Cholesky solve of S).
///
/// ```
/// use infraloc_core::filter::kf;
/// use infraloc_core::{gaussian::Gaussian, linalg::{Matrix, Vector}};
/// use infraloc_core::models::PositionSensor;
/// let prior = Gaussian::new(Vector::<4>::zeros(), Matrix::<4, 4>::identity()).unwrap();
/// let gps = PositionSensor::new(0, 2, Matrix::<2, 2>::identity());
/// let out = kf::update(&gps, &prior, &Vector::<2>::new(2.0, 0.0)).unwrap();
/// assert!((out.posterior.mean[0] - 1.0).abs() < 1e-12); // equal weights: halfway
/// assert!((out.innovation.nis - 2.0).abs() < 1e-12);    // y = 2, S = 2
/// ```
pub fn update<const N: usize, const M: usize, S: LinearSensorModel<N, M>>(
    sensor: &S,
    prior: &Gaussian<N>,
    z: &Vector<M>,
) -> Result<Updated<N, M>, Error> {
    check_finite_vec(z, "measurement z")?;
    linearise(sensor, prior, z).joseph_update(prior)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::ekf;
    use crate::linalg::Matrix;
    use crate::models::{ConstantVelocity, PositionSensor};

    /// The KF's shortcuts (the constant-velocity model's sparse `F P F^T`, the position
    /// sensor's selection H) give the dense products' results to the last bit: the EKF, which
    /// multiplies the dense Jacobians, agrees exactly over a long run.
    #[test]
    fn shortcuts_equal_the_dense_products_to_the_bit() {
        let cv = ConstantVelocity { accel_var_x: 2.0, accel_var_y: 0.3 };
        let gps = PositionSensor::new(0, 2, Matrix::<2, 2>::new(0.3, 0.05, 0.05, 0.2));
        let p0 = Matrix::<4, 4>::from_fn(|i, j| if i == j { 4.0 } else { 0.1 * (i + j) as f64 });
        let mut a = Gaussian::new(Vector::<4>::new(1.0, 2.0, -3.0, 0.5), p0).unwrap();
        let mut b = a;
        let u = Vector::<0>::zeros();
        for k in 0..200 {
            let dt = 0.05 + 0.01 * (k % 7) as f64;
            let z = Vector::<2>::new(0.3 * k as f64 + (k % 3) as f64 * 0.1, -(k % 5) as f64 * 0.2);
            a = update(&gps, &predict(&cv, &a, &u, dt).unwrap(), &z).unwrap().posterior;
            b = ekf::update(&gps, &ekf::predict(&cv, &b, &u, dt).unwrap(), &z).unwrap().posterior;
            assert_eq!(a, b, "step {k}");
            assert_eq!(
                innovation(&gps, &a, &z).unwrap(),
                ekf::innovation(&gps, &b, &z).unwrap(),
                "step {k}"
            );
        }
    }
}

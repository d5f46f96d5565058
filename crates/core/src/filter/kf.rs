//! The linear Kalman filter.

use crate::error::Error;
use crate::filter::{Linearised, check_finite_vec, check_step, propagate};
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
    propagate(mean, &prior.cov, &f, &model.process_noise(&prior.mean, u, dt))
}

/// The innovation of measurement `z` against `prior` without updating (for gating).
pub fn innovation<const N: usize, const M: usize, S: LinearSensorModel<N, M>>(
    sensor: &S,
    prior: &Gaussian<N>,
    z: &Vector<M>,
) -> Result<Innovation<M>, Error> {
    let h = sensor.matrix();
    let y = sensor.residual(z, &(h * prior.mean));
    Linearised { y, h, r: sensor.noise_covariance(&prior.mean) }.innovation(prior)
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
    let h = sensor.matrix();
    let y = sensor.residual(z, &mul_vec(&h, &prior.mean));
    Linearised { y, h, r: sensor.noise_covariance(&prior.mean) }.joseph_update(prior)
}

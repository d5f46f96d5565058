//! The extended Kalman filter.

use crate::error::Error;
use crate::filter::{check_dt, check_finite_vec, innovation_with_chol, joseph_update, propagate};
use crate::gaussian::{Gaussian, Innovation, Updated, Vector};
use crate::models::{MotionModel, SensorModel};

/// Predicts over `dt` seconds with input `u` (held constant over the step): `x' = f(x, u, dt)`,
/// `P' = F P F^T + Q`, F and Q evaluated at the prior mean. Angle components are wrapped.
///
/// ```
/// use infraloc_core::filter::ekf;
/// use infraloc_core::gaussian::{Gaussian, Matrix, Vector};
/// use infraloc_core::models::KinematicBicycle;
/// let bike = KinematicBicycle::new(1.4, 1.4, 0.5, 0.02).with_q_floor([1e-6; 4]);
/// let prior = Gaussian::new(Vector::<4>::new(0.0, 0.0, 10.0, 0.0), Matrix::<4, 4>::identity()).unwrap();
/// let pred = ekf::predict(&bike, &prior, &Vector::<2>::new(0.0, 0.05), 0.1).unwrap();
/// assert!(pred.mean[3] > 0.0); // steering left turns left
/// ```
pub fn predict<const N: usize, const U: usize, Mo: MotionModel<N, U>>(
    model: &Mo,
    prior: &Gaussian<N>,
    u: &Vector<U>,
    dt: f64,
) -> Result<Gaussian<N>, Error> {
    check_dt(dt)?;
    check_finite_vec(u, "input u")?;
    let f = model.jacobian_state(&prior.mean, u, dt);
    let q = model.process_noise(&prior.mean, u, dt);
    let mut g = propagate(model.transition(&prior.mean, u, dt), &prior.cov, &f, &q)?;
    g.wrap_angles(Mo::ANGLES);
    Ok(g)
}

/// The innovation of measurement `z` against `prior` without updating (for gating).
pub fn innovation<const N: usize, const M: usize, S: SensorModel<N, M>>(
    sensor: &S,
    prior: &Gaussian<N>,
    z: &Vector<M>,
) -> Result<Innovation<M>, Error> {
    check_finite_vec(z, "measurement z")?;
    let y = sensor.residual(z, &sensor.measure(&prior.mean));
    let h = sensor.jacobian(&prior.mean);
    innovation_with_chol(prior, &h, &sensor.noise_covariance(&prior.mean), y).map(|(i, _, _)| i)
}

/// Updates `prior` with measurement `z`, linearising h at the prior mean (Joseph form, Cholesky
/// solve of S). Angle residuals are wrapped by the sensor model.
///
/// ```
/// use infraloc_core::filter::ekf;
/// use infraloc_core::frames::{BodyFromSensor, Point2};
/// use infraloc_core::gaussian::{Gaussian, Matrix, Vector};
/// use infraloc_core::models::{PoseLayout, RangeBearing};
/// let prior = Gaussian::new(Vector::<4>::new(0.0, 0.0, 5.0, 0.0), Matrix::<4, 4>::identity()).unwrap();
/// let sign = RangeBearing { layout: PoseLayout::BICYCLE, mount: BodyFromSensor::identity(),
///                           landmark: Point2::new(20.0, 0.0),
///                           cov: Matrix::<2, 2>::from_diagonal(&Vector::<2>::new(0.01, 1e-4)) };
/// // The sign reads 19 m away: we are 1 m further east than we thought.
/// let out = ekf::update(&sign, &prior, &Vector::<2>::new(19.0, 0.0)).unwrap();
/// assert!((out.posterior.mean[0] - 1.0).abs() < 0.02);
/// ```
pub fn update<const N: usize, const M: usize, S: SensorModel<N, M>>(
    sensor: &S,
    prior: &Gaussian<N>,
    z: &Vector<M>,
) -> Result<Updated<N, M>, Error> {
    check_finite_vec(z, "measurement z")?;
    let y = sensor.residual(z, &sensor.measure(&prior.mean));
    let h = sensor.jacobian(&prior.mean);
    joseph_update(prior, &h, &sensor.noise_covariance(&prior.mean), y)
}

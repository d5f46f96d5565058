//! The extended Kalman filter.

use crate::error::Error;
use crate::filter::{Linearised, check_finite_vec, check_predicted, check_step, propagate};
use crate::linalg::sandwich;
use crate::models::{MotionModel, SensorModel};
use crate::{
    gaussian::{Gaussian, Innovation, Updated, symmetrize},
    linalg::{Matrix, Vector},
};

/// Predicts over `dt` seconds with input `u` (held constant over the step): `x' = f(x, u, dt)`,
/// `P' = F P F^T + Q`, F and Q evaluated at the prior mean. Angle components are wrapped.
///
/// ```
/// use infraloc_core::filter::ekf;
/// use infraloc_core::{gaussian::Gaussian, linalg::{Matrix, Vector}};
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
    check_step(u, dt)?;
    let f = model.jacobian_state(&prior.mean, u, dt);
    let q = model.process_noise(&prior.mean, u, dt);
    let mut g = propagate(model.transition(&prior.mean, u, dt), &prior.cov, &f, &q)?;
    g.wrap_angles(Mo::ANGLES);
    Ok(g)
}

/// [`predict`] for a state whose components `K..N` are static parameters (sign survey offsets,
/// calibration constants): the model's transition leaves them unchanged, its Jacobian is
/// `[[F_k, 0], [0, I]]` and its process noise `[[Q_k, 0], [0, 0]]`. Then
/// `P' = [[F_k P_kk F_k^T + Q_k, F_k P_ks], [P_sk F_k^T, P_ss]]`: the same result as [`predict`]
/// (to rounding) with the `N x N` sandwich replaced by a `K x K` one and `N - K` columns, which
/// for 6 moving states beside 6 static ones is about four times fewer multiplications. The
/// block structure is checked in debug builds.
///
/// ```
/// use infraloc_core::filter::ekf;
/// use infraloc_core::{gaussian::Gaussian, linalg::{Matrix, Vector}};
/// use infraloc_core::models::ConstantVelocity;
/// // A constant-velocity target [x, vx, y, vy] ...
/// let cv = ConstantVelocity::new(0.5);
/// let prior = Gaussian::new(Vector::<4>::new(0.0, 1.0, 0.0, 2.0), Matrix::<4, 4>::identity()).unwrap();
/// let u = Vector::<0>::zeros();
/// let full = ekf::predict(&cv, &prior, &u, 0.1).unwrap();
/// // ... whose last K.. components would be static: with K = N it is the plain predict.
/// let same = ekf::predict_static_tail::<4, 0, 4, _>(&cv, &prior, &u, 0.1).unwrap();
/// assert!((full.cov - same.cov).amax() < 1e-15 && (full.mean - same.mean).amax() < 1e-15);
/// ```
pub fn predict_static_tail<
    const N: usize,
    const U: usize,
    const K: usize,
    Mo: MotionModel<N, U>,
>(
    model: &Mo,
    prior: &Gaussian<N>,
    u: &Vector<U>,
    dt: f64,
) -> Result<Gaussian<N>, Error> {
    const { assert!(K <= N, "the moving block cannot be larger than the state") };
    check_step(u, dt)?;
    let f = model.jacobian_state(&prior.mean, u, dt);
    let q = model.process_noise(&prior.mean, u, dt);
    debug_assert!(
        (0..N).all(|r| (K..N).all(|c| {
            let identity = if r == c { 1.0 } else { 0.0 };
            f[(r, c)] == identity && f[(c, r)] == identity && q[(r, c)] == 0.0 && q[(c, r)] == 0.0
        })),
        "predict_static_tail: components {K}.. are not static in this model"
    );
    let fk: Matrix<K, K> = f.fixed_view::<K, K>(0, 0).into_owned();
    let pkk: Matrix<K, K> = prior.cov.fixed_view::<K, K>(0, 0).into_owned();
    let mut cov = prior.cov;
    let moving = symmetrize(&(sandwich(&fk, &pkk) + q.fixed_view::<K, K>(0, 0)));
    cov.fixed_view_mut::<K, K>(0, 0).copy_from(&moving);
    for j in K..N {
        let col: Vector<K> = fk * prior.cov.fixed_view::<K, 1>(0, j);
        cov.fixed_view_mut::<K, 1>(0, j).copy_from(&col);
        cov.fixed_view_mut::<1, K>(j, 0).copy_from(&col.transpose());
    }
    let mut g = Gaussian { mean: model.transition(&prior.mean, u, dt), cov };
    check_predicted(&g)?;
    g.wrap_angles(Mo::ANGLES);
    Ok(g)
}

/// The innovation of measurement `z` against `prior` without updating (for gating).
pub fn innovation<const N: usize, const M: usize, S: SensorModel<N, M>>(
    sensor: &S,
    prior: &Gaussian<N>,
    z: &Vector<M>,
) -> Result<Innovation<M>, Error> {
    linearise(sensor, prior, z)?.innovation(prior)
}

/// Updates `prior` with measurement `z`, linearising h at the prior mean (Joseph form, Cholesky
/// solve of S). Angle residuals are wrapped by the sensor model.
///
/// ```
/// use infraloc_core::filter::ekf;
/// use infraloc_core::frames::{BodyFromSensor, Point2};
/// use infraloc_core::{gaussian::Gaussian, linalg::{Matrix, Vector}};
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
    linearise(sensor, prior, z)?.joseph_update(prior)
}

/// Checks `z` and linearises `sensor` at the prior mean: residual, Jacobian, noise.
fn linearise<const N: usize, const M: usize, S: SensorModel<N, M>>(
    sensor: &S,
    prior: &Gaussian<N>,
    z: &Vector<M>,
) -> Result<Linearised<N, M>, Error> {
    check_finite_vec(z, "measurement z")?;
    let y = sensor.residual(z, &sensor.measure(&prior.mean));
    let h = sensor.jacobian(&prior.mean);
    Ok(Linearised { y, h, r: sensor.noise_covariance(&prior.mean), sel: None })
}

//! Kalman filters as stateless functions of (estimate, model, measurement).
//!
//! - [`kf`]: linear Kalman filter over [`crate::models::LinearMotionModel`] /
//!   [`crate::models::LinearSensorModel`].
//! - [`ekf`]: extended Kalman filter over any [`crate::models::MotionModel`] /
//!   [`crate::models::SensorModel`] using their Jacobians.
//! - [`ukf`]: unscented Kalman filter (scaled sigma points) over the same traits.
//!
//! Every update returns the posterior *and* the [`crate::gaussian::Innovation`] (residual, S,
//! NIS) which gating, association and consistency metrics reuse. Updates use the Joseph form
//! `P = (I - K H) P (I - K H)^T + K R K^T` with `K` from a Cholesky solve of S (never an explicit
//! inverse); a non-positive-definite S or a non-finite result is a typed
//! [`crate::error::FilterError`], never a panic or a NaN estimate. Everything is on fixed-size
//! nalgebra matrices: no heap allocation on the hot path.

pub mod ekf;
pub mod kf;
pub mod ukf;

use crate::error::FilterError;
use crate::gaussian::{Gaussian, Innovation, Matrix, Updated, Vector, symmetrize};

/// Checks a time step.
#[inline]
pub(crate) fn check_dt(dt: f64) -> Result<(), FilterError> {
    if dt.is_finite() && dt >= 0.0 {
        Ok(())
    } else {
        Err(FilterError::BadTimeStep { dt_s: dt })
    }
}

/// Checks that every entry of a vector is finite.
#[inline]
pub(crate) fn check_finite_vec<const M: usize>(
    v: &Vector<M>,
    what: &'static str,
) -> Result<(), FilterError> {
    if v.iter().all(|e| e.is_finite()) {
        Ok(())
    } else {
        Err(FilterError::NonFinite { what })
    }
}

/// Final sanity check of a posterior: finite, positive diagonal.
#[inline]
pub(crate) fn check_posterior<const N: usize>(g: &Gaussian<N>) -> Result<(), FilterError> {
    check_finite_vec(&g.mean, "posterior mean")?;
    for i in 0..N {
        let d = g.cov[(i, i)];
        if !d.is_finite() {
            return Err(FilterError::NonFinite {
                what: "posterior covariance",
            });
        }
        if d <= 0.0 {
            return Err(FilterError::NotPositiveDefinite {
                what: "posterior covariance P",
            });
        }
    }
    Ok(())
}

/// Linear(ised) predict: `x' = f`, `P' = F P F^T + Q`.
#[inline]
pub(crate) fn propagate<const N: usize>(
    mean: Vector<N>,
    prior_cov: &Matrix<N, N>,
    f: &Matrix<N, N>,
    q: &Matrix<N, N>,
) -> Result<Gaussian<N>, FilterError> {
    let g = Gaussian {
        mean,
        cov: symmetrize(&(f * prior_cov * f.transpose() + q)),
    };
    check_finite_vec(&g.mean, "predicted mean")?;
    if !g.cov.iter().all(|v| v.is_finite()) {
        return Err(FilterError::NonFinite {
            what: "predicted covariance",
        });
    }
    Ok(g)
}

/// The innovation of residual `y` with measurement matrix `h` and noise `r` against `prior`,
/// plus the Cholesky factor of S for the gain.
#[inline]
pub(crate) fn innovation_with_chol<const N: usize, const M: usize>(
    prior: &Gaussian<N>,
    h: &Matrix<M, N>,
    r: &Matrix<M, M>,
    y: Vector<M>,
) -> Result<(Innovation<M>, nalgebra::Cholesky<f64, nalgebra::Const<M>>), FilterError> {
    check_finite_vec(&y, "innovation (measurement or prediction)")?;
    let s = symmetrize(&(h * prior.cov * h.transpose() + r));
    let chol = s.cholesky().ok_or(FilterError::NotPositiveDefinite {
        what: "innovation covariance S",
    })?;
    let nis = y.dot(&chol.solve(&y));
    Ok((
        Innovation {
            residual: y,
            cov: s,
            nis,
        },
        chol,
    ))
}

/// The Joseph-form update shared by the KF and the EKF.
#[inline]
pub(crate) fn joseph_update<const N: usize, const M: usize>(
    prior: &Gaussian<N>,
    h: &Matrix<M, N>,
    r: &Matrix<M, M>,
    y: Vector<M>,
) -> Result<Updated<N, M>, FilterError> {
    let (innovation, chol) = innovation_with_chol(prior, h, r, y)?;
    // K = P H^T S^-1  <=>  K^T = S^-1 (H P)  (P, S symmetric).
    let hp = h * prior.cov;
    let k = chol.solve(&hp).transpose();
    let i_kh = Matrix::<N, N>::identity() - k * h;
    let cov = symmetrize(&(i_kh * prior.cov * i_kh.transpose() + k * r * k.transpose()));
    let posterior = Gaussian {
        mean: prior.mean + k * innovation.residual,
        cov,
    };
    check_posterior(&posterior)?;
    Ok(Updated {
        posterior,
        innovation,
    })
}

//! Gaussian estimates and innovations: the data every filter, gate and metric shares.

use crate::angle::wrap_angle;
use crate::error::Error;
use crate::linalg::{Matrix, Vector};

/// A Gaussian state estimate: mean and covariance.
///
/// ```
/// use infraloc_core::{gaussian::Gaussian, linalg::{Matrix, Vector}};
/// let g = Gaussian::new(Vector::<2>::new(1.0, 2.0), Matrix::<2, 2>::identity()).unwrap();
/// assert_eq!(g.mean[1], 2.0);
/// assert!(Gaussian::new(Vector::<2>::zeros(), -Matrix::<2, 2>::identity()).is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gaussian<const N: usize> {
    /// State mean.
    pub mean: Vector<N>,
    /// State covariance (symmetric positive definite).
    pub cov: Matrix<N, N>,
}

impl<const N: usize> Gaussian<N> {
    /// A validated estimate: the mean must be finite and the covariance symmetric (to 1e-9
    /// relative) and positive definite.
    pub fn new(mean: Vector<N>, cov: Matrix<N, N>) -> Result<Self, Error> {
        if !mean.iter().all(|v| v.is_finite()) {
            return Err(Error::NonFinite { what: "state mean" });
        }
        check_spd(&cov, "state covariance P")?;
        Ok(Self { mean, cov })
    }

    /// Wraps the components listed in `angles` to (-pi, pi].
    pub fn wrap_angles(&mut self, angles: &[usize]) {
        for &i in angles {
            self.mean[i] = wrap_angle(self.mean[i]);
        }
    }

    /// Normalised estimation error squared (NEES) of this estimate against a true state:
    /// e^T P^-1 e with e = mean - truth (angle components wrapped).
    ///
    /// ```
    /// use infraloc_core::{gaussian::Gaussian, linalg::{Matrix, Vector}};
    /// let g = Gaussian::new(Vector::<2>::zeros(), Matrix::<2, 2>::identity() * 4.0).unwrap();
    /// let nees = g.nees(&Vector::<2>::new(2.0, 0.0), &[]).unwrap();
    /// assert!((nees - 1.0).abs() < 1e-12);
    /// ```
    pub fn nees(&self, truth: &Vector<N>, angles: &[usize]) -> Result<f64, Error> {
        let mut e = self.mean - truth;
        for &i in angles {
            e[i] = wrap_angle(e[i]);
        }
        let chol =
            self.cov.cholesky().ok_or(Error::NotPositiveDefinite { what: "state covariance P" })?;
        Ok(e.dot(&chol.solve(&e)))
    }
}

/// The innovation of a measurement against a prediction: residual `y = z - h(x)` (angles
/// wrapped), its covariance `S`, and the normalised innovation squared `nis = y^T S^-1 y`
/// (the squared Mahalanobis distance used by gating, association and consistency tests).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Innovation<const M: usize> {
    /// Residual y = z - h(x_pred), measurement units.
    pub residual: Vector<M>,
    /// Innovation covariance S = H P H^T + R.
    pub cov: Matrix<M, M>,
    /// Normalised innovation squared, y^T S^-1 y (dimensionless).
    pub nis: f64,
}

impl<const M: usize> Innovation<M> {
    /// ln det(2 pi S): with `nis` it gives the Gaussian log-likelihood
    /// `-0.5 * (nis + ln_det_2pi_s)` that JPDA and track scoring use.
    pub fn ln_det_2pi_s(&self) -> f64 {
        // ln det S = 2 sum ln L_ii from the Cholesky factor (S was factorised when this
        // innovation was made, so the factor exists unless S was edited by hand).
        let ln_det = crate::linalg::Chol::new(&self.cov).map_or(f64::INFINITY, |c| c.ln_det());
        (M as f64) * (2.0 * core::f64::consts::PI).ln() + ln_det
    }

    /// Gaussian log-likelihood of the measurement, ln N(y; 0, S).
    pub fn log_likelihood(&self) -> f64 {
        -0.5 * (self.nis + self.ln_det_2pi_s())
    }
}

/// A posterior together with the innovation that produced it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Updated<const N: usize, const M: usize> {
    /// Posterior estimate.
    pub posterior: Gaussian<N>,
    /// Innovation of the measurement against the prior.
    pub innovation: Innovation<M>,
}

/// Checks that `m` is finite, symmetric (to 1e-9 relative) and positive definite.
pub(crate) fn check_spd<const N: usize>(m: &Matrix<N, N>, what: &'static str) -> Result<(), Error> {
    if !m.iter().all(|v| v.is_finite()) {
        return Err(Error::NonFinite { what });
    }
    let scale = m.amax().max(f64::MIN_POSITIVE);
    if (m - m.transpose()).amax() > 1e-9 * scale {
        return Err(Error::NotSymmetric { what });
    }
    if m.cholesky().is_none() {
        return Err(Error::NotPositiveDefinite { what });
    }
    Ok(())
}

/// Returns (m + m^T) / 2.
#[inline]
pub(crate) fn symmetrize<const N: usize>(m: &Matrix<N, N>) -> Matrix<N, N> {
    (m + m.transpose()) * 0.5
}

//! The unscented Kalman filter with scaled (Van der Merwe) sigma points.

use crate::angle::wrap_angle;
use crate::error::Error;
use crate::filter::{
    check_finite_vec, check_posterior, check_predicted, check_step, innovation_of,
};
use crate::linalg::Chol;
use crate::models::{MotionModel, SensorModel};
use crate::{
    gaussian::{Gaussian, Innovation, Updated, symmetrize},
    linalg::{Matrix, Vector},
};

/// Scaled sigma-point parameters. A value of this type is the whole filter: `predict` and
/// `update` are pure functions of it, the model, the estimate and the measurement.
///
/// `lambda = alpha^2 (n + kappa) - n`; weights `Wm0 = lambda / (n + lambda)`,
/// `Wc0 = Wm0 + 1 - alpha^2 + beta`, `Wi = 1 / (2 (n + lambda))`.
///
/// ```
/// use infraloc_core::filter::ukf::Ukf;
/// use infraloc_core::{gaussian::Gaussian, linalg::{Matrix, Vector}};
/// use infraloc_core::models::{KinematicBicycle, PositionSensor};
/// let ukf = Ukf::default();
/// let bike = KinematicBicycle::new(1.4, 1.4, 0.5, 0.02).with_q_floor([1e-6; 4]);
/// let prior = Gaussian::new(Vector::<4>::new(0.0, 0.0, 10.0, 0.0), Matrix::<4, 4>::identity()).unwrap();
/// let pred = ukf.predict(&bike, &prior, &Vector::<2>::zeros(), 0.1).unwrap();
/// let gps = PositionSensor::new(0, 1, Matrix::<2, 2>::identity() * 0.25);
/// let out = ukf.update(&gps, &pred, &Vector::<2>::new(1.0, 0.0)).unwrap();
/// assert!(out.innovation.nis < 1.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Ukf {
    /// Spread of the sigma points, (0, 1]. Default 1 (well conditioned weights).
    pub alpha: f64,
    /// Prior knowledge of the distribution; 2 is optimal for Gaussians.
    pub beta: f64,
    /// Secondary scaling; default 0.
    pub kappa: f64,
}

impl Default for Ukf {
    fn default() -> Self {
        Self { alpha: 1.0, beta: 2.0, kappa: 0.0 }
    }
}

/// 2P + 1 sigma points of dimension D, stored as centre, +columns and -columns of a P-dimensional
/// square root (fixed size, no allocation).
struct SigmaPoints<const D: usize, const P: usize> {
    center: Vector<D>,
    plus: [Vector<D>; P],
    minus: [Vector<D>; P],
}

impl<const D: usize, const P: usize> SigmaPoints<D, P> {
    fn map<const K: usize>(&self, f: impl Fn(&Vector<D>) -> Vector<K>) -> SigmaPoints<K, P> {
        SigmaPoints {
            center: f(&self.center),
            plus: core::array::from_fn(|i| f(&self.plus[i])),
            minus: core::array::from_fn(|i| f(&self.minus[i])),
        }
    }

    fn iter(&self) -> impl Iterator<Item = &Vector<D>> {
        self.plus.iter().chain(self.minus.iter())
    }
}

struct Weights {
    m0: f64,
    c0: f64,
    i: f64,
}

/// Difference with angle components wrapped.
fn diff<const N: usize>(a: &Vector<N>, b: &Vector<N>, angles: &[usize]) -> Vector<N> {
    let mut d = a - b;
    for &i in angles {
        d[i] = wrap_angle(d[i]);
    }
    d
}

/// Weighted mean, circular for angle components.
fn mean<const N: usize, const P: usize>(
    pts: &SigmaPoints<N, P>,
    w: &Weights,
    angles: &[usize],
) -> Vector<N> {
    let mut m = pts.center * w.m0;
    for p in pts.iter() {
        m += p * w.i;
    }
    for &a in angles {
        let (mut s, mut c) = (w.m0 * pts.center[a].sin(), w.m0 * pts.center[a].cos());
        for p in pts.iter() {
            s += w.i * p[a].sin();
            c += w.i * p[a].cos();
        }
        m[a] = s.atan2(c);
    }
    m
}

/// Weighted cross-covariance sum_i Wc_i (a_i - ma)(b_i - mb)^T.
fn cross<const N: usize, const M: usize, const P: usize>(
    a: &SigmaPoints<N, P>,
    ma: &Vector<N>,
    a_angles: &[usize],
    b: &SigmaPoints<M, P>,
    mb: &Vector<M>,
    b_angles: &[usize],
    w: &Weights,
) -> Matrix<N, M> {
    let mut c = diff(&a.center, ma, a_angles) * diff(&b.center, mb, b_angles).transpose() * w.c0;
    for (pa, pb) in a.iter().zip(b.iter()) {
        c += diff(pa, ma, a_angles) * diff(pb, mb, b_angles).transpose() * w.i;
    }
    c
}

impl Ukf {
    /// Validated parameters: `alpha` in (0, 1], `beta` >= 0, finite `kappa`.
    pub fn new(alpha: f64, beta: f64, kappa: f64) -> Result<Self, Error> {
        if !(alpha > 0.0 && alpha <= 1.0) {
            return Err(Error::BadParameter("UKF alpha must be in (0, 1]"));
        }
        if !(beta >= 0.0 && beta.is_finite()) {
            return Err(Error::BadParameter("UKF beta must be finite and >= 0"));
        }
        if !kappa.is_finite() {
            return Err(Error::BadParameter("UKF kappa must be finite"));
        }
        Ok(Self { alpha, beta, kappa })
    }

    fn weights(&self, n: usize) -> Result<(Weights, f64), Error> {
        let n = n as f64;
        let lambda = self.alpha * self.alpha * (n + self.kappa) - n;
        if n + lambda <= 0.0 {
            return Err(Error::BadParameter("UKF n + lambda must be positive"));
        }
        let m0 = lambda / (n + lambda);
        Ok((
            Weights {
                m0,
                c0: m0 + 1.0 - self.alpha * self.alpha + self.beta,
                i: 0.5 / (n + lambda),
            },
            n + lambda,
        ))
    }

    fn sigma_points<const N: usize>(
        &self,
        g: &Gaussian<N>,
    ) -> Result<(SigmaPoints<N, N>, Weights), Error> {
        let (w, scale) = self.weights(N)?;
        let chol = Chol::new(&(g.cov * scale))
            .ok_or(Error::NotPositiveDefinite { what: "state covariance P" })?;
        let l = chol.l();
        let pts = SigmaPoints {
            center: g.mean,
            plus: core::array::from_fn(|i| g.mean + l.column(i)),
            minus: core::array::from_fn(|i| g.mean - l.column(i)),
        };
        Ok((pts, w))
    }

    /// Predicts `prior` over `dt` seconds with input `u`: sigma points through f, weighted mean
    /// (circular for angle components) and covariance plus Q evaluated at the prior mean.
    pub fn predict<const N: usize, const U: usize, Mo: MotionModel<N, U>>(
        &self,
        model: &Mo,
        prior: &Gaussian<N>,
        u: &Vector<U>,
        dt: f64,
    ) -> Result<Gaussian<N>, Error> {
        check_step(u, dt)?;
        let (pts, w) = self.sigma_points(prior)?;
        let prop = pts.map(|x| model.transition(x, u, dt));
        let m = mean(&prop, &w, Mo::ANGLES);
        let cov = cross(&prop, &m, Mo::ANGLES, &prop, &m, Mo::ANGLES, &w)
            + model.process_noise(&prior.mean, u, dt);
        let mut g = Gaussian { mean: m, cov: symmetrize(&cov) };
        g.wrap_angles(Mo::ANGLES);
        check_predicted(&g)?;
        Ok(g)
    }

    /// The innovation of `z` against `prior` (unscented transform of h), without updating.
    pub fn innovation<const N: usize, const M: usize, S: SensorModel<N, M>>(
        &self,
        sensor: &S,
        prior: &Gaussian<N>,
        z: &Vector<M>,
    ) -> Result<Innovation<M>, Error> {
        self.update(sensor, prior, z).map(|u| u.innovation)
    }

    /// Updates `prior` with `z`: `K = Pxz S^-1` via a Cholesky solve of S,
    /// `P' = P - K S K^T` (symmetrised). State-difference angles are not wrapped here: the sigma
    /// points of one estimate differ by its covariance columns only.
    pub fn update<const N: usize, const M: usize, S: SensorModel<N, M>>(
        &self,
        sensor: &S,
        prior: &Gaussian<N>,
        z: &Vector<M>,
    ) -> Result<Updated<N, M>, Error> {
        check_finite_vec(z, "measurement z")?;
        let (pts, w) = self.sigma_points(prior)?;
        let zs = pts.map(|x| sensor.measure(x));
        let zm = mean(&zs, &w, S::ANGLES);
        let s = symmetrize(
            &(cross(&zs, &zm, S::ANGLES, &zs, &zm, S::ANGLES, &w)
                + sensor.noise_covariance(&prior.mean)),
        );
        let pxz = cross(&pts, &prior.mean, &[], &zs, &zm, S::ANGLES, &w);
        let y = sensor.residual(z, &zm);
        let (innovation, chol) = innovation_of(y, s)?;
        let k = chol.solve(&pxz.transpose()).transpose();
        let cov = symmetrize(&(prior.cov - k * s * k.transpose()));
        let posterior = Gaussian { mean: prior.mean + k * y, cov };
        check_posterior(&posterior)?;
        Ok(Updated { posterior, innovation })
    }
}

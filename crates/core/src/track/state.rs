//! The per-track filter state: a constant-velocity (`[x, vx, y, vy]`, the default) or a
//! constant-acceleration (`[x, vx, ax, y, vy, ay]`) Gaussian, chosen once by
//! `[motion] model`. Both are linear (KF predict); everything else reads the position and
//! velocity through the state's [`CartesianLayout`].

use crate::error::Error;
use crate::filter::kf;
use crate::gaussian::Gaussian;
use crate::linalg::{Matrix, Vector};
use crate::models::station_radar::CartesianLayout;
use crate::models::{ConstantAcceleration, ConstantVelocity, ca};
use crate::track::config::{MotionConfig, MotionKind};

/// A track's estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TrackState {
    /// Constant velocity, `[x, vx, y, vy]` (`models::cv`).
    Cv(Gaussian<4>),
    /// Constant acceleration, `[x, vx, ax, y, vy, ay]` (`models::ca`).
    Ca(Gaussian<6>),
}

/// Applies `$body` to the inner Gaussian `$g` of a [`TrackState`] with its layout `$l`.
macro_rules! with_state {
    ($state:expr, $g:ident, $l:ident => $body:expr) => {
        match $state {
            TrackState::Cv($g) => {
                let $l = CartesianLayout::CV;
                $body
            }
            TrackState::Ca($g) => {
                let $l = CartesianLayout::CA;
                $body
            }
        }
    };
}
pub(crate) use with_state;

impl TrackState {
    /// Where position and velocity live in the state vector.
    pub fn layout(&self) -> CartesianLayout {
        with_state!(self, _g, l => l)
    }

    /// ENU position (x, y), m.
    pub fn position(&self) -> Vector<2> {
        with_state!(self, g, l => Vector::<2>::new(g.mean[l.x], g.mean[l.y]))
    }

    /// ENU velocity (vx, vy), m/s.
    pub fn velocity(&self) -> Vector<2> {
        with_state!(self, g, l => Vector::<2>::new(g.mean[l.vx], g.mean[l.vy]))
    }

    /// The 2x2 position covariance, m^2.
    pub fn position_cov(&self) -> Matrix<2, 2> {
        with_state!(self, g, l => Matrix::<2, 2>::new(
            g.cov[(l.x, l.x)], g.cov[(l.x, l.y)], g.cov[(l.y, l.x)], g.cov[(l.y, l.y)]
        ))
    }

    /// `(x, y, vx, vy)` and its 4x4 covariance in that order (the tracks CSV's).
    pub fn xy_vxvy(&self) -> (Vector<4>, Matrix<4, 4>) {
        with_state!(self, g, l => {
            let order = [l.x, l.y, l.vx, l.vy];
            let mean = Vector::<4>::from_fn(|i, _| g.mean[order[i]]);
            let cov = Matrix::<4, 4>::from_fn(|i, j| g.cov[(order[i], order[j])]);
            (mean, cov)
        })
    }

    /// Every mean component finite.
    pub fn is_finite(&self) -> bool {
        with_state!(self, g, _l => g.mean.iter().all(|v| v.is_finite()))
    }
}

/// The motion model of every track, chosen once.
///
/// Both noises are piecewise constant over a step: constant velocity's acceleration (sigma
/// `a`, so the velocity changes by `a dt`) and constant acceleration's jerk (sigma `j`, so the
/// acceleration changes by `j dt`). `models::ca` takes the variance of that acceleration
/// change per step, `(j dt)^2`, so its model value is made for each step's `dt`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// Constant velocity.
    Cv(ConstantVelocity),
    /// Constant acceleration, with the jerk sigmas (m/s^3) on each axis.
    Ca {
        /// Jerk sigma along east, m/s^3.
        jerk_sigma_x_mps3: f64,
        /// Jerk sigma along north, m/s^3.
        jerk_sigma_y_mps3: f64,
    },
}

impl Motion {
    /// The model of a motion configuration.
    pub fn new(cfg: &MotionConfig) -> Self {
        match cfg.model {
            MotionKind::Cv => Motion::Cv(ConstantVelocity {
                accel_var_x: cfg.accel_sigma_x_mps2.powi(2),
                accel_var_y: cfg.accel_sigma_y_mps2.powi(2),
            }),
            MotionKind::Ca => Motion::Ca {
                jerk_sigma_x_mps3: cfg.jerk_sigma_x_mps3,
                jerk_sigma_y_mps3: cfg.jerk_sigma_y_mps3,
            },
        }
    }

    /// `state` predicted over `dt` seconds.
    ///
    /// # Errors
    /// A negative or non-finite `dt`, a non-finite prediction, or a state of the other model.
    pub fn predict(&self, state: &TrackState, dt: f64) -> Result<TrackState, Error> {
        match (self, state) {
            (Motion::Cv(m), TrackState::Cv(g)) => {
                Ok(TrackState::Cv(kf::predict(m, g, &Vector::<0>::zeros(), dt)?))
            }
            (Motion::Ca { jerk_sigma_x_mps3: jx, jerk_sigma_y_mps3: jy }, TrackState::Ca(g)) => {
                let m = ConstantAcceleration {
                    jerk_var_x: (jx * dt).powi(2),
                    jerk_var_y: (jy * dt).powi(2),
                };
                Ok(TrackState::Ca(kf::predict(&m, g, &Vector::<0>::zeros(), dt)?))
            }
            _ => Err(Error::BadParameter("a track state of another motion model")),
        }
    }

    /// A new state at `position` (covariance `position_cov`) with velocity `velocity`
    /// (covariance `velocity_cov`) and, for constant acceleration, zero acceleration with
    /// variance `accel_var` on each axis; position and velocity uncorrelated.
    pub fn initial_state(
        &self,
        position: &Vector<2>,
        position_cov: &Matrix<2, 2>,
        velocity: &Vector<2>,
        velocity_cov: &Matrix<2, 2>,
        accel_var: f64,
    ) -> TrackState {
        fn fill<const N: usize>(
            l: CartesianLayout,
            p: &Vector<2>,
            pc: &Matrix<2, 2>,
            v: &Vector<2>,
            vc: &Matrix<2, 2>,
        ) -> Gaussian<N> {
            let mut g = Gaussian { mean: Vector::<N>::zeros(), cov: Matrix::<N, N>::zeros() };
            let (pi, vi) = ([l.x, l.y], [l.vx, l.vy]);
            for a in 0..2 {
                g.mean[pi[a]] = p[a];
                g.mean[vi[a]] = v[a];
                for b in 0..2 {
                    g.cov[(pi[a], pi[b])] = pc[(a, b)];
                    g.cov[(vi[a], vi[b])] = vc[(a, b)];
                }
            }
            g
        }
        match self {
            Motion::Cv(_) => TrackState::Cv(fill::<4>(
                CartesianLayout::CV,
                position,
                position_cov,
                velocity,
                velocity_cov,
            )),
            Motion::Ca { .. } => {
                let mut g =
                    fill::<6>(CartesianLayout::CA, position, position_cov, velocity, velocity_cov);
                g.cov[(ca::AX, ca::AX)] = accel_var;
                g.cov[(ca::AY, ca::AY)] = accel_var;
                TrackState::Ca(g)
            }
        }
    }
}

//! A detection as the filters see it: a validated measurement model with its measurement
//! vector, and the ENU position it implies (for spatial gating and initiation).
//!
//! - camera `Position`: linear `H` on `(x, y)` with the detection's covariance (or, for the
//!   thesis method, the constant R), the KF;
//! - radar with a range rate: [`StationRadar`] (range, azimuth, range rate) through the EKF;
//! - radar without one: [`StationRadarPolar`] (range, azimuth).
//!
//! The thesis method turns a radar return into a position (polar to ENU) with the constant R.

use crate::error::Error;
use crate::filter::{ekf, kf, kf_cv};
use crate::frames::{Enu, Point2, Pose2, Radar};
use crate::gaussian::{Gaussian, check_spd};
use crate::linalg::{Matrix, Vector};
use crate::models::ctrv_cartesian;
use crate::models::station_radar::CartesianLayout;
use crate::models::{PositionSensor, StationRadar, StationRadarPolar};
use crate::track::detection::{Detection, DetectionMeasurement};
use crate::track::imm;
use crate::track::state::{TrackState, with_state};

/// The filter-side form of one detection (the sensor models are built for the state's layout
/// when used).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Model {
    /// A linear position measurement with its covariance.
    Position { z: Vector<2>, cov: Matrix<2, 2> },
    /// Range, azimuth, range rate.
    Radar { enu_from_radar: Pose2<Enu, Radar>, z: Vector<3>, cov: Matrix<3, 3> },
    /// Range, azimuth.
    RadarPolar { enu_from_radar: Pose2<Enu, Radar>, z: Vector<2>, cov: Matrix<2, 2> },
}

/// A validated detection: its model, and the position it implies with that position's
/// covariance (exact for a camera, first order for a radar).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Measurement {
    /// Index of the detection in its scan.
    pub index: usize,
    /// What the filters update with.
    pub model: Model,
    /// The implied ENU position, m.
    pub position: Vector<2>,
    /// Its covariance, m^2.
    pub position_cov: Matrix<2, 2>,
    /// Variance of the detection's stamp about the true sampling time, s^2 (unsynchronised
    /// road-side clocks, latency): each fit and update adds `var (dz/dt)(dz/dt)^T` at the
    /// prior's velocity to the measurement covariance ([`Measurement::with_stamp_sigma`]).
    pub stamp_var: f64,
    /// The detection's systematic position covariance (`Detection::systematic_cov`), m^2: the
    /// floor of the position covariance of a track it updates. `None` for the thesis method.
    pub floor: Option<Matrix<2, 2>>,
}

/// The gate / innovation of a measurement against a prediction: squared Mahalanobis distance,
/// measurement dimension and ln det(2 pi S).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Fit {
    /// y^T S^-1 y.
    pub d2: f64,
    /// Measurement dimension (the gate's degrees of freedom).
    pub dof: usize,
    /// ln det(2 pi S) (JPDA's likelihood normaliser).
    pub ln_det_2pi_s: f64,
}

impl Measurement {
    /// Validates detection `index` of a scan: finite values, symmetric positive-definite
    /// covariance, non-negative range. `thesis_r` is the thesis method's constant position
    /// covariance (every detection becomes a position with it).
    pub(crate) fn new(
        index: usize,
        d: &Detection,
        thesis_r: Option<Matrix<2, 2>>,
    ) -> Result<Self, Rejection> {
        let floor = match (thesis_r, d.systematic_cov) {
            (None, Some(f)) => {
                let ok = f.iter().all(|v| v.is_finite())
                    && (f[(0, 1)] - f[(1, 0)]).abs() <= 1e-9 * (1.0 + f.amax())
                    && f[(0, 0)] >= 0.0
                    && f[(1, 1)] >= 0.0;
                if !ok {
                    return Err(Rejection::NotPositiveDefinite { what: "systematic covariance" });
                }
                Some(f)
            }
            _ => None,
        };
        Ok(Self { floor, ..Self::validated(index, d, thesis_r)? })
    }

    fn validated(
        index: usize,
        d: &Detection,
        thesis_r: Option<Matrix<2, 2>>,
    ) -> Result<Self, Rejection> {
        match d.measurement {
            DetectionMeasurement::Position { position, cov } => {
                let z = Vector::<2>::new(position.x(), position.y());
                finite(&z, "position")?;
                spd(&cov, "position covariance")?;
                Ok(Self::position(index, z, thesis_r.unwrap_or(cov)))
            }
            DetectionMeasurement::Radar {
                enu_from_radar,
                range_m,
                azimuth_rad,
                range_rate_mps,
                cov,
            } => {
                let t = enu_from_radar.translation;
                finite(&Vector::<4>::new(t.x, t.y, enu_from_radar.yaw, azimuth_rad), "radar pose")?;
                finite(&Vector::<1>::new(range_m), "radar range")?;
                if range_m <= 0.0 {
                    return Err(Rejection::Range);
                }
                let polar_cov = cov.fixed_view::<2, 2>(0, 0).into_owned();
                spd(&polar_cov, "radar range/azimuth covariance")?;
                let (position, position_cov) =
                    polar_to_enu(&enu_from_radar, range_m, azimuth_rad, &polar_cov);
                if let Some(r) = thesis_r {
                    return Ok(Self::position(index, position, r));
                }
                let model = match range_rate_mps {
                    Some(rate) => {
                        finite(&Vector::<1>::new(rate), "radar range rate")?;
                        spd(&cov, "radar covariance")?;
                        Model::Radar {
                            enu_from_radar,
                            z: Vector::<3>::new(range_m, azimuth_rad, rate),
                            cov,
                        }
                    }
                    None => Model::RadarPolar {
                        enu_from_radar,
                        z: Vector::<2>::new(range_m, azimuth_rad),
                        cov: polar_cov,
                    },
                };
                Ok(Self { index, model, position, position_cov, stamp_var: 0.0, floor: None })
            }
        }
    }

    fn position(index: usize, z: Vector<2>, cov: Matrix<2, 2>) -> Self {
        Self {
            index,
            model: Model::Position { z, cov },
            position: z,
            position_cov: cov,
            stamp_var: 0.0,
            floor: None,
        }
    }

    /// The same measurement with a stamp uncertainty of `sigma_s` (1 sigma, s).
    pub(crate) fn with_stamp_sigma(mut self, sigma_s: f64) -> Self {
        self.stamp_var = sigma_s * sigma_s;
        self
    }

    /// The model with its covariance grown by the stamp uncertainty at `prior`'s velocity: a
    /// stamp off by `dt` sees the object where it was `dt` earlier, `dz = (dz/dt) dt` with
    /// `dz/dt` the measurement's rate along the predicted motion (position: `v`; radar: range
    /// rate `u . v`, azimuth rate `(n . v) / r` and the range rate's own rate
    /// `(|v|^2 - (u . v)^2) / r`; constant velocity, so the acceleration's share is left out).
    fn timed<const N: usize>(&self, prior: &Gaussian<N>, l: CartesianLayout) -> Model {
        if self.stamp_var <= 0.0 {
            return self.model;
        }
        let v = Vector::<2>::new(prior.mean[l.vx], prior.mean[l.vy]);
        let var = self.stamp_var;
        match self.model {
            Model::Position { z, cov } => Model::Position { z, cov: cov + v * v.transpose() * var },
            Model::Radar { enu_from_radar, z, cov } => {
                let Some((u, n, r)) = sight(&enu_from_radar, prior, l) else { return self.model };
                let (uv, nv) = (u.dot(&v), n.dot(&v));
                let rate = Vector::<3>::new(uv, nv / r, (v.norm_squared() - uv * uv) / r);
                Model::Radar { enu_from_radar, z, cov: cov + rate * rate.transpose() * var }
            }
            Model::RadarPolar { enu_from_radar, z, cov } => {
                let Some((u, n, r)) = sight(&enu_from_radar, prior, l) else { return self.model };
                let rate = Vector::<2>::new(u.dot(&v), n.dot(&v) / r);
                Model::RadarPolar { enu_from_radar, z, cov: cov + rate * rate.transpose() * var }
            }
        }
    }

    /// The fit of this measurement against a predicted state.
    pub(crate) fn fit(&self, prior: &TrackState) -> Result<Fit, Error> {
        with_state!(prior, g, l => self.fit_n(g, l))
    }

    /// The squared Mahalanobis distance and the measurement dimension only (the
    /// hypothesiser's hot path: no log-determinant).
    pub(crate) fn d2(&self, prior: &TrackState) -> Result<(f64, usize), Error> {
        with_state!(prior, g, l => self.d2_n(g, l))
    }

    /// The posterior of `prior` updated with this measurement.
    pub(crate) fn update(&self, prior: &TrackState) -> Result<TrackState, Error> {
        Ok(match prior {
            TrackState::Cv(g) => TrackState::Cv(self.update_cv(g)?),
            TrackState::Ca(g) => TrackState::Ca(self.update_n(g, CartesianLayout::CA)?),
            TrackState::Ctrv(g) => TrackState::Ctrv(self.update_n(g, ctrv_cartesian::LAYOUT)?),
            TrackState::Imm(s) => TrackState::Imm(imm::update(s, self)?),
        })
    }

    /// [`Measurement::update_n`] of a constant-velocity state: a camera position through the
    /// written-out CV Kalman update ([`kf_cv::update`], the tracker's inner loop), a radar
    /// return through the generic EKF.
    fn update_cv(&self, prior: &Gaussian<4>) -> Result<Gaussian<4>, Error> {
        let l = CartesianLayout::CV;
        match self.timed(prior, l) {
            Model::Position { z, cov } => {
                Ok(kf_cv::update(&PositionSensor::new(l.x, l.y, cov), prior, &z)?.posterior)
            }
            _ => self.update_n(prior, l),
        }
    }

    fn fit_n<const N: usize>(&self, prior: &Gaussian<N>, l: CartesianLayout) -> Result<Fit, Error> {
        let fit = |nis: f64, dof: usize, ln_det_2pi_s: f64| Fit { d2: nis, dof, ln_det_2pi_s };
        match self.timed(prior, l) {
            Model::Position { z, cov } => {
                let i = kf::innovation(&PositionSensor::new(l.x, l.y, cov), prior, &z)?;
                Ok(fit(i.nis, 2, i.ln_det_2pi_s()))
            }
            Model::Radar { enu_from_radar, z, cov } => {
                let i =
                    ekf::innovation(&StationRadar { enu_from_radar, layout: l, cov }, prior, &z)?;
                Ok(fit(i.nis, 3, i.ln_det_2pi_s()))
            }
            Model::RadarPolar { enu_from_radar, z, cov } => {
                let i = ekf::innovation(
                    &StationRadarPolar { enu_from_radar, layout: l, cov },
                    prior,
                    &z,
                )?;
                Ok(fit(i.nis, 2, i.ln_det_2pi_s()))
            }
        }
    }

    fn d2_n<const N: usize>(
        &self,
        prior: &Gaussian<N>,
        l: CartesianLayout,
    ) -> Result<(f64, usize), Error> {
        Ok(match self.timed(prior, l) {
            Model::Position { z, cov } => {
                (kf::innovation(&PositionSensor::new(l.x, l.y, cov), prior, &z)?.nis, 2)
            }
            Model::Radar { enu_from_radar, z, cov } => (
                ekf::innovation(&StationRadar { enu_from_radar, layout: l, cov }, prior, &z)?.nis,
                3,
            ),
            Model::RadarPolar { enu_from_radar, z, cov } => (
                ekf::innovation(&StationRadarPolar { enu_from_radar, layout: l, cov }, prior, &z)?
                    .nis,
                2,
            ),
        })
    }

    /// The posterior of a Gaussian of layout `l` updated with this measurement.
    pub(crate) fn update_n<const N: usize>(
        &self,
        prior: &Gaussian<N>,
        l: CartesianLayout,
    ) -> Result<Gaussian<N>, Error> {
        Ok(match self.timed(prior, l) {
            Model::Position { z, cov } => {
                kf::update(&PositionSensor::new(l.x, l.y, cov), prior, &z)?.posterior
            }
            Model::Radar { enu_from_radar, z, cov } => {
                ekf::update(&StationRadar { enu_from_radar, layout: l, cov }, prior, &z)?.posterior
            }
            Model::RadarPolar { enu_from_radar, z, cov } => {
                ekf::update(&StationRadarPolar { enu_from_radar, layout: l, cov }, prior, &z)?
                    .posterior
            }
        })
    }

    /// For a radar return with a range rate: the unit line of sight (radar to target, ENU), the
    /// range rate and its variance (the initiator's radial-velocity information).
    pub(crate) fn radial(&self) -> Option<(Vector<2>, f64, f64)> {
        match &self.model {
            Model::Radar { enu_from_radar, z, cov } => {
                let t = enu_from_radar.translation;
                let los = self.position - Vector::<2>::new(t.x, t.y);
                let n = los.norm();
                (n > 0.0).then(|| (los / n, z[2], cov[(2, 2)]))
            }
            _ => None,
        }
    }
}

/// The unit line of sight `u` from a radar to a prior's position, its left normal `n` (ENU) and
/// the range; `None` at the radar itself.
fn sight<const N: usize>(
    enu_from_radar: &Pose2<Enu, Radar>,
    prior: &Gaussian<N>,
    l: CartesianLayout,
) -> Option<(Vector<2>, Vector<2>, f64)> {
    let t = enu_from_radar.translation;
    let los = Vector::<2>::new(prior.mean[l.x] - t.x, prior.mean[l.y] - t.y);
    let r = los.norm();
    (r > MIN_SIGHT_RANGE_M).then(|| {
        let u = los / r;
        (u, Vector::<2>::new(-u.y, u.x), r)
    })
}

/// Nearest a prior may be to a radar for its line of sight to be used, m.
const MIN_SIGHT_RANGE_M: f64 = 0.1;

/// A radar return (range, azimuth with covariance) as an ENU position with its first-order
/// covariance `J C J^T`, `J` the Jacobian of `(r, az) -> P + R(theta) r (cos az, sin az)`.
pub(crate) fn polar_to_enu(
    enu_from_radar: &Pose2<Enu, Radar>,
    range: f64,
    azimuth: f64,
    cov: &Matrix<2, 2>,
) -> (Vector<2>, Matrix<2, 2>) {
    let (s, c) = azimuth.sin_cos();
    let p = *enu_from_radar * Point2::<Radar>::new(range * c, range * s);
    let rot = enu_from_radar.rotation();
    let j_radar = Matrix::<2, 2>::new(c, -range * s, s, range * c);
    let j = rot.matrix() * j_radar;
    (Vector::<2>::new(p.x(), p.y()), j * cov * j.transpose())
}

fn finite<const N: usize>(v: &Vector<N>, what: &'static str) -> Result<(), Rejection> {
    if v.iter().all(|x| x.is_finite()) { Ok(()) } else { Err(Rejection::NonFinite { what }) }
}

fn spd<const N: usize>(m: &Matrix<N, N>, what: &'static str) -> Result<(), Rejection> {
    check_spd(m, what).map_err(|_| Rejection::NotPositiveDefinite { what })
}

/// Why a detection was refused (an outcome the tracker counts and reports, never a panic).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Rejection {
    /// A value that must be finite is NaN or infinite.
    #[error("{what} is not finite")]
    NonFinite {
        /// Which value.
        what: &'static str,
    },
    /// A covariance that is not symmetric positive definite.
    #[error("{what} is not symmetric positive definite")]
    NotPositiveDefinite {
        /// Which covariance.
        what: &'static str,
    },
    /// A radar range that is not > 0.
    #[error("radar range is not > 0")]
    Range,
}

//! The road's track of the vehicle, fused into the vehicle's own filter (docs/design.md 6,
//! "Fusing the road's track of the vehicle"): the vehicle finds itself among a pack's tracks
//! ([`SelfMatcher`], one verb: matches) and fuses that track as a position (and velocity)
//! measurement ([`fuse_road_track`]) — by covariance intersection by default, because the
//! road's track and the vehicle's estimate may share information (the pack may have fused the
//! vehicle's earlier broadcast, and both see the same motion), so their cross-covariance is
//! unknown and a plain Kalman update would be over-confident.
//!
//! Self-matching: each confirmed track is gated against the predicted position (and velocity)
//! of the point the road tracks (the box centre, `track_point_x_m` ahead of the centre of mass);
//! a track is fused only after it has been the one plausible match for `confirm_frames`
//! consecutive pack frames, and never while a second track is nearly as likely (two cars side
//! by side while the vehicle's own position is still uncertain): a wrong self-match would pull
//! the vehicle onto another road user.

use crate::assoc::chi2_quantile;
use crate::error::Error;
use crate::filter::ekf;
use crate::gaussian::Gaussian;
use crate::linalg::{Matrix, Vector};
use crate::models::SensorModel;
use crate::passive::config::{RoadFusion, RoadTrackConfig};
use crate::passive::fusion::Fusion;
use crate::passive::state::{PSI, STATE_DIM, V, X, Y, position_sd};
use crate::stream::{RoadTrack, TrackStatus};

/// Golden-section iterations of the covariance-intersection weight: the bracket shrinks by
/// 0.618 per iteration, so 30 iterations locate omega to 1e-6 of (0, 1).
const CI_WEIGHT_ITERATIONS: usize = 30;
/// The covariance-intersection weight is searched in `[OMEGA_MIN, 1 - OMEGA_MIN]`: at the ends
/// one of the two covariances is inflated without bound.
const OMEGA_MIN: f64 = 1e-3;
/// Below this speed (m/s) the road track's velocity is not fused: a velocity of nearly zero
/// says nothing about the heading, and `H P H^T` of the velocity rows becomes singular.
pub const MIN_SPEED_FOR_VELOCITY_MPS: f64 = 1.0;

/// The road's track of the vehicle as a measurement of the localizer state: the tracked
/// point's position (`M = 2`) or position and velocity (`M = 4`), with the track's covariance.
/// The velocity is taken along the heading (the body slip angle, under 1 degree at road speeds
/// on gentle curves, is not modelled).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoadTrackSensor<const M: usize> {
    /// Body x of the tracked point ahead of the centre of mass, m.
    pub track_point_x_m: f64,
    /// The track's covariance of the measured components.
    pub cov: Matrix<M, M>,
}

impl<const M: usize> RoadTrackSensor<M> {
    fn predicted(&self, x: &Vector<STATE_DIM>) -> [f64; 4] {
        let (s, c) = x[PSI].sin_cos();
        let d = self.track_point_x_m;
        [x[X] + c * d, x[Y] + s * d, x[V] * c, x[V] * s]
    }

    fn jacobian_rows(&self, x: &Vector<STATE_DIM>) -> Matrix<4, STATE_DIM> {
        let (s, c) = x[PSI].sin_cos();
        let d = self.track_point_x_m;
        let mut h = Matrix::<4, STATE_DIM>::zeros();
        h[(0, X)] = 1.0;
        h[(0, PSI)] = -s * d;
        h[(1, Y)] = 1.0;
        h[(1, PSI)] = c * d;
        h[(2, V)] = c;
        h[(2, PSI)] = -x[V] * s;
        h[(3, V)] = s;
        h[(3, PSI)] = x[V] * c;
        h
    }
}

impl SensorModel<STATE_DIM, 2> for RoadTrackSensor<2> {
    fn measure(&self, x: &Vector<STATE_DIM>) -> Vector<2> {
        let p = self.predicted(x);
        Vector::<2>::new(p[0], p[1])
    }
    fn jacobian(&self, x: &Vector<STATE_DIM>) -> Matrix<2, STATE_DIM> {
        self.jacobian_rows(x).fixed_rows::<2>(0).into_owned()
    }
    fn noise_covariance(&self, _x: &Vector<STATE_DIM>) -> Matrix<2, 2> {
        self.cov
    }
}

impl SensorModel<STATE_DIM, 4> for RoadTrackSensor<4> {
    fn measure(&self, x: &Vector<STATE_DIM>) -> Vector<4> {
        Vector::<4>::from(self.predicted(x))
    }
    fn jacobian(&self, x: &Vector<STATE_DIM>) -> Matrix<4, STATE_DIM> {
        self.jacobian_rows(x)
    }
    fn noise_covariance(&self, _x: &Vector<STATE_DIM>) -> Matrix<4, 4> {
        self.cov
    }
}

/// What the self-matcher decided for one pack frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SelfMatch {
    /// The frame held no confirmed track to match.
    NoTracks,
    /// The vehicle's own position is too uncertain (`max_match_sigma_m`) to tell it from
    /// another road user, and no track carries its announced id.
    TooUncertain,
    /// No track is within the gate of the vehicle's prediction.
    NoneInGate,
    /// Two or more tracks are about equally likely to be the vehicle: nothing is fused.
    Ambiguous,
    /// One track is the plausible match but has not been so for `confirm_frames` frames yet.
    Confirming {
        /// The candidate track.
        track_id: u64,
        /// Consecutive frames it has been the match so far.
        frames: u32,
    },
    /// The track at this index of the frame is the vehicle.
    Matched {
        /// Index into the frame's tracks.
        index: usize,
        /// Its squared Mahalanobis distance to the prediction.
        nis: f64,
    },
}

/// Finds the vehicle among a pack's tracks, with hysteresis over consecutive frames.
#[derive(Debug, Clone, Default)]
pub struct SelfMatcher {
    candidate: Option<(u64, u32)>,
}

impl SelfMatcher {
    /// Decides which track of `tracks` (one pack frame) is the vehicle whose estimate is `est`.
    pub fn select(
        &mut self,
        est: &Gaussian<STATE_DIM>,
        tracks: &[RoadTrack],
        cfg: &RoadTrackConfig,
    ) -> SelfMatch {
        let dof = if cfg.use_velocity { 4 } else { 2 };
        let gate = chi2_quantile(cfg.gate_probability, dof).unwrap_or(f64::INFINITY);
        // (index, nis, ln det S) of every gated track.
        let mut gated: Vec<(usize, f64, f64)> = Vec::new();
        let mut any = false;
        let mut skipped_vague = false;
        let vague = position_sd(est) > cfg.max_match_sigma_m;
        for (i, t) in tracks.iter().enumerate() {
            if !accepts(t, cfg) {
                continue;
            }
            let announced = match (&t.announced_id, &cfg.own_id) {
                (Some(theirs), Some(ours)) if theirs == ours => true,
                (Some(_), _) => continue, // another connected road user
                (None, _) => false,
            };
            if vague && !announced {
                skipped_vague = true;
                continue;
            }
            any = true;
            let Ok((nis, ln_det)) = track_distance(est, t, cfg) else { continue };
            if nis <= gate {
                gated.push((i, nis, ln_det));
            }
        }
        if !any {
            self.candidate = None;
            return if skipped_vague { SelfMatch::TooUncertain } else { SelfMatch::NoTracks };
        }
        // The most likely first (Gaussian log-likelihood -0.5 (nis + ln det S)).
        gated.sort_by(|a, b| (a.1 + a.2).total_cmp(&(b.1 + b.2)));
        let Some(&(best, nis, ln_det)) = gated.first() else {
            self.candidate = None;
            return SelfMatch::NoneInGate;
        };
        if let Some(&(_, nis2, ln_det2)) = gated.get(1) {
            // Log-likelihood ratio of the best to the runner-up.
            let llr = 0.5 * ((nis2 + ln_det2) - (nis + ln_det));
            if llr < cfg.min_likelihood_ratio.ln() {
                self.candidate = None;
                return SelfMatch::Ambiguous;
            }
        }
        let id = tracks[best].track_id;
        let frames = match self.candidate {
            Some((c, n)) if c == id => n.saturating_add(1),
            _ => 1,
        };
        self.candidate = Some((id, frames));
        if frames < cfg.confirm_frames {
            SelfMatch::Confirming { track_id: id, frames }
        } else {
            SelfMatch::Matched { index: best, nis }
        }
    }
}

fn accepts(t: &RoadTrack, cfg: &RoadTrackConfig) -> bool {
    match t.status {
        TrackStatus::Confirmed => true,
        TrackStatus::Coasting => cfg.accept_coasting,
        TrackStatus::Tentative => false,
    }
}

/// Squared Mahalanobis distance and ln det S of a track against the prediction.
fn track_distance(
    est: &Gaussian<STATE_DIM>,
    t: &RoadTrack,
    cfg: &RoadTrackConfig,
) -> Result<(f64, f64), Error> {
    let (nis, s) = if cfg.use_velocity {
        let (sensor, z) = measurement4(t, cfg);
        let inn = ekf::innovation(&sensor, est, &z)?;
        (inn.nis, inn.cov.determinant())
    } else {
        let (sensor, z) = measurement2(t, cfg);
        let inn = ekf::innovation(&sensor, est, &z)?;
        (inn.nis, inn.cov.determinant())
    };
    if !(s > 0.0 && nis.is_finite()) {
        return Err(Error::NotPositiveDefinite { what: "road-track innovation covariance" });
    }
    Ok((nis, s.ln()))
}

fn measurement4(t: &RoadTrack, cfg: &RoadTrackConfig) -> (RoadTrackSensor<4>, Vector<4>) {
    let z = Vector::<4>::new(t.position.x(), t.position.y(), t.velocity.x(), t.velocity.y());
    (RoadTrackSensor { track_point_x_m: cfg.track_point_x_m, cov: t.cov }, z)
}

fn measurement2(t: &RoadTrack, cfg: &RoadTrackConfig) -> (RoadTrackSensor<2>, Vector<2>) {
    let z = Vector::<2>::new(t.position.x(), t.position.y());
    let cov = t.cov.fixed_view::<2, 2>(0, 0).into_owned();
    (RoadTrackSensor { track_point_x_m: cfg.track_point_x_m, cov }, z)
}

/// Covariance intersection of the vehicle's predicted measurement `N(z_pred, A)`,
/// `A = H P H^T`, with the road's `N(z, R)`, in measurement space:
/// `C = (omega A^-1 + (1 - omega) R^-1)^-1`, `z_f = C (omega A^-1 z_pred + (1 - omega) R^-1 z)`,
/// with `omega` in (0, 1) minimising the trace of the position part of `C`. The state is then
/// conditioned on the fused marginal (Jeffrey's rule: the state given `Hx` is unchanged):
/// `G = P H^T A^-1`, `x' = x + G (z_f - z_pred)`, `P' = P - G (A - C) G^T`.
///
/// Intersecting in measurement space rather than over the whole state keeps the states the road
/// does not observe (sign offsets, biases) from being inflated by `1 / omega` at every fix,
/// which over a 10 Hz stream of fixes would grow them without bound.
pub fn ci_update<const M: usize>(
    est: &Gaussian<STATE_DIM>,
    h: &Matrix<M, STATE_DIM>,
    z_pred: &Vector<M>,
    z: &Vector<M>,
    r: &Matrix<M, M>,
) -> Result<(Gaussian<STATE_DIM>, f64), Error> {
    let not_pd = |what| move || Error::NotPositiveDefinite { what };
    let a = h * est.cov * h.transpose();
    let a_inv =
        a.cholesky().ok_or_else(not_pd("predicted road-track covariance H P H^T"))?.inverse();
    let r_inv = r.cholesky().ok_or_else(not_pd("road-track covariance"))?.inverse();
    let fused = |w: f64| (a_inv * w + r_inv * (1.0 - w)).cholesky().map(|c| c.inverse());
    let cost = |w: f64| fused(w).map_or(f64::INFINITY, |c| c[(0, 0)] + c[(1, 1)]);
    let omega = golden_section_min(cost, OMEGA_MIN, 1.0 - OMEGA_MIN);
    let c = fused(omega).ok_or_else(not_pd("fused road-track covariance"))?;
    let z_f = c * (a_inv * z_pred * omega + r_inv * z * (1.0 - omega));
    let g = est.cov * h.transpose() * a_inv;
    let mut out = Gaussian {
        mean: est.mean + g * (z_f - z_pred),
        cov: est.cov - g * (a - c) * g.transpose(),
    };
    out.cov = 0.5 * (out.cov + out.cov.transpose());
    if !(out.mean.iter().all(|v| v.is_finite()) && out.cov.iter().all(|v| v.is_finite())) {
        return Err(Error::NonFinite { what: "road-track fused estimate" });
    }
    if (0..STATE_DIM).any(|i| out.cov[(i, i)] <= 0.0) {
        return Err(Error::NotPositiveDefinite { what: "road-track fused covariance" });
    }
    Ok((out, omega))
}

/// The minimiser of a unimodal `f` on `[lo, hi]` by golden-section search.
fn golden_section_min(f: impl Fn(f64) -> f64, lo: f64, hi: f64) -> f64 {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (lo, hi);
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..CI_WEIGHT_ITERATIONS {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

/// Fuses the matched road track `t` into the shared filter state: covariance intersection
/// (`fusion = "covariance_intersection"`, default; [`ci_update`]) or a plain Kalman update
/// (`"independent"`, right only when the pack never saw the vehicle's own broadcast). The
/// velocity is fused only above [`MIN_SPEED_FOR_VELOCITY_MPS`] (at standstill it says nothing
/// about the heading). `true` when fused; `false` when the filter refused it (counted in
/// `filter_errors`).
pub fn fuse_road_track(fu: &mut Fusion, t: &RoadTrack, cfg: &RoadTrackConfig) -> bool {
    if cfg.use_velocity && fu.est.mean[V].abs() >= MIN_SPEED_FOR_VELOCITY_MPS {
        let (sensor, z) = measurement4(t, cfg);
        fuse(fu, sensor, &z, cfg)
    } else {
        let (sensor, z) = measurement2(t, cfg);
        fuse(fu, sensor, &z, cfg)
    }
}

fn fuse<const M: usize>(
    fu: &mut Fusion,
    sensor: RoadTrackSensor<M>,
    z: &Vector<M>,
    cfg: &RoadTrackConfig,
) -> bool
where
    RoadTrackSensor<M>: SensorModel<STATE_DIM, M>,
{
    match cfg.fusion {
        RoadFusion::Independent => fu.update(&sensor, z, f64::INFINITY).is_some(),
        RoadFusion::CovarianceIntersection => {
            let h = sensor.jacobian(&fu.est.mean);
            let z_pred = sensor.measure(&fu.est.mean);
            match ci_update(&fu.est, &h, &z_pred, z, &sensor.cov) {
                Ok((est, _omega)) => {
                    fu.est = est;
                    fu.est.wrap_angles(&[PSI]);
                    true
                }
                Err(_) => {
                    fu.stats.filter_errors += 1;
                    false
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::{Point2, Vector2F};

    fn cfg() -> RoadTrackConfig {
        RoadTrackConfig::default()
    }

    fn est(x: f64, y: f64, sigma: f64) -> Gaussian<STATE_DIM> {
        let mut mean = Vector::<STATE_DIM>::zeros();
        mean[X] = x;
        mean[Y] = y;
        mean[V] = 5.0;
        let mut var = Vector::<STATE_DIM>::from_element(1e-4);
        var[X] = sigma * sigma;
        var[Y] = sigma * sigma;
        var[V] = 0.25;
        var[PSI] = 1e-3;
        Gaussian::new(mean, Matrix::from_diagonal(&var)).unwrap()
    }

    fn track(id: u64, x: f64, y: f64, vx: f64) -> RoadTrack {
        let mut cov = Matrix::<4, 4>::zeros();
        cov[(0, 0)] = 0.25;
        cov[(1, 1)] = 0.04;
        cov[(2, 2)] = 0.09;
        cov[(3, 3)] = 0.09;
        RoadTrack {
            track_id: id,
            class: "car".into(),
            status: TrackStatus::Confirmed,
            position: Point2::new(x, y),
            velocity: Vector2F::new(vx, 0.0),
            cov,
            announced_id: None,
        }
    }

    #[test]
    fn sensor_jacobian_matches_differences() {
        let s = RoadTrackSensor::<4> { track_point_x_m: 1.3, cov: Matrix::identity() };
        let mut x = est(3.0, -2.0, 1.0).mean;
        x[PSI] = 0.7;
        let j = SensorModel::<STATE_DIM, 4>::jacobian(&s, &x);
        let h = 1e-6;
        for c in 0..STATE_DIM {
            let mut e = Vector::<STATE_DIM>::zeros();
            e[c] = h;
            let num = (SensorModel::<STATE_DIM, 4>::measure(&s, &(x + e))
                - SensorModel::<STATE_DIM, 4>::measure(&s, &(x - e)))
                / (2.0 * h);
            assert!((j.column(c) - num).norm() < 1e-8, "column {c}");
        }
    }

    #[test]
    fn the_vehicle_is_matched_after_confirmation_and_a_neighbour_is_not() {
        let c = cfg();
        let mut m = SelfMatcher::default();
        // Own track at the predicted position; another car 3.7 m to the left (next lane).
        let tracks = vec![track(7, 0.3, 3.7, 5.0), track(9, 0.2, 0.1, 5.0)];
        let e = est(0.0, 0.0, 0.5);
        for k in 1..c.confirm_frames {
            assert_eq!(m.select(&e, &tracks, &c), SelfMatch::Confirming { track_id: 9, frames: k });
        }
        assert!(matches!(m.select(&e, &tracks, &c), SelfMatch::Matched { index: 1, .. }));
        // With a vague prediction both lanes are plausible: nothing is fused.
        let mut m = SelfMatcher::default();
        assert_eq!(m.select(&est(0.0, 1.85, 3.0), &tracks, &c), SelfMatch::TooUncertain);
        let loose = RoadTrackConfig { max_match_sigma_m: 10.0, ..cfg() };
        assert_eq!(m.select(&est(0.0, 1.85, 3.0), &tracks, &loose), SelfMatch::Ambiguous);
        // The vehicle's announced id matches whatever the sigma; another's id never does.
        let own = RoadTrackConfig { own_id: Some("ego".into()), confirm_frames: 1, ..cfg() };
        let mut tagged = tracks.clone();
        tagged[0].announced_id = Some("ego".into());
        tagged[1].announced_id = Some("bus-12".into());
        assert!(matches!(
            m.select(&est(0.0, 1.85, 3.0), &tagged, &own),
            SelfMatch::Matched { index: 0, .. }
        ));
        // Tentative tracks are never the vehicle.
        let mut t = track(9, 0.0, 0.0, 5.0);
        t.status = TrackStatus::Tentative;
        assert_eq!(m.select(&e, &[t], &c), SelfMatch::NoTracks);
        assert_eq!(m.select(&e, &[track(3, 30.0, 0.0, 5.0)], &c), SelfMatch::NoneInGate);
    }

    #[test]
    fn covariance_intersection_is_never_more_confident_than_either_input() {
        let c = cfg();
        // The prior is better along x (0.16 vs 0.25 m^2), the track along y (0.04 vs 0.16):
        // the optimal weight is inside (0, 1).
        let e = est(0.0, 0.0, 0.4);
        let t = track(1, 0.5, 0.0, 5.0);
        let (sensor, z) = measurement4(&t, &c);
        let h = SensorModel::<STATE_DIM, 4>::jacobian(&sensor, &e.mean);
        let z_pred = SensorModel::<STATE_DIM, 4>::measure(&sensor, &e.mean);
        let (ci, omega) = ci_update(&e, &h, &z_pred, &z, &sensor.cov).unwrap();
        assert!(omega > 0.1 && omega < 0.9, "{omega}");
        let kf = ekf::update(&sensor, &e, &z).unwrap().posterior;
        // The fused position trace is no larger than either input's, and larger than the
        // independent update's, which assumes no shared information.
        let trace = |p: &Matrix<STATE_DIM, STATE_DIM>| p[(X, X)] + p[(Y, Y)];
        let track_trace = t.cov[(0, 0)] + t.cov[(1, 1)];
        assert!(trace(&ci.cov) <= trace(&e.cov).min(track_trace), "{}", trace(&ci.cov));
        assert!(ci.cov[(X, X)] > kf.cov[(X, X)] && ci.cov[(Y, Y)] > kf.cov[(Y, Y)]);
        assert!(ci.mean[X] > 0.0 && ci.mean[X] < 0.5);
        // States the road does not observe keep their variance (no 1 / omega inflation).
        for i in PSI + 2..STATE_DIM {
            assert!((ci.cov[(i, i)] - e.cov[(i, i)]).abs() < 1e-15, "state {i}");
        }
        // Repeated fusion of the same track converges to about the track's own covariance,
        // never far below it (the road's information is not counted twice).
        let mut g = e;
        for _ in 0..200 {
            let h = SensorModel::<STATE_DIM, 4>::jacobian(&sensor, &g.mean);
            let zp = SensorModel::<STATE_DIM, 4>::measure(&sensor, &g.mean);
            g = ci_update(&g, &h, &zp, &z, &sensor.cov).unwrap().0;
        }
        assert!(g.cov[(X, X)] > 0.5 * t.cov[(0, 0)].min(e.cov[(X, X)]), "{}", g.cov[(X, X)]);
        assert!(g.cov.iter().all(|v| v.is_finite()));
    }
}

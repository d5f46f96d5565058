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
use crate::time::Timestamp;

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
    /// another road user, no track carries its announced id, and it moves too slowly for a
    /// kinematic signature ([`MIN_SIGNATURE_SPEED_MPS`]).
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

/// Length of the kinematic signature, s: the speed and the heading change over this window are
/// compared. 2 s at 15 Hz is 30 pack frames; a heading rate differing by 2 deg/s (a car turning
/// into a side road, a lane change) accumulates 4 deg, several times a road track's heading sigma
/// at 5 m/s (0.3 m/s across: 3.4 deg), while a track of the vehicle itself keeps up with it.
pub const KINEMATIC_WINDOW_S: f64 = 2.0;
/// 1-sigma error of the vehicle's own heading change per second, rad/s: what remains of a MEMS
/// gyro's bias after the filter's estimate (active-base.toml draws biases of 2-3 mrad/s), plus
/// the steering model's error when the heading comes from the bicycle.
pub const OWN_HEADING_RATE_SIGMA_RADPS: f64 = 5e-3;
/// Below this own speed, m/s, the kinematic signature is no signature: a parked car, the base
/// station and the vehicle at rest all look alike.
pub const MIN_SIGNATURE_SPEED_MPS: f64 = MIN_SPEED_FOR_VELOCITY_MPS;
/// Two samples closer than this, s, are taken as the same pack frame.
const SAME_FRAME_S: f64 = 1e-6;

/// The motion of one road user at one pack frame: speed and heading with their variances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// Time, s.
    pub t_s: f64,
    /// Speed, m/s.
    pub speed_mps: f64,
    /// Its variance, (m/s)^2.
    pub speed_var: f64,
    /// Heading (course over ground), rad, CCW from East.
    pub heading_rad: f64,
    /// Its variance, rad^2 (infinite below [`MIN_SPEED_FOR_VELOCITY_MPS`]).
    pub heading_var: f64,
}

impl Motion {
    /// A road track's motion: the speed is the velocity's norm, its variance the velocity
    /// covariance along the velocity; the heading's variance the covariance across it over the
    /// speed squared.
    pub fn of_track(t_s: f64, t: &RoadTrack) -> Self {
        let (vx, vy) = (t.velocity.x(), t.velocity.y());
        let speed = vx.hypot(vy);
        let c = t.cov.fixed_view::<2, 2>(2, 2);
        let (ux, uy) = if speed > 0.0 { (vx / speed, vy / speed) } else { (1.0, 0.0) };
        let along = ux * ux * c[(0, 0)] + 2.0 * ux * uy * c[(0, 1)] + uy * uy * c[(1, 1)];
        let across = uy * uy * c[(0, 0)] - 2.0 * ux * uy * c[(0, 1)] + ux * ux * c[(1, 1)];
        let heading_var = if speed >= MIN_SPEED_FOR_VELOCITY_MPS {
            across / (speed * speed)
        } else {
            f64::INFINITY
        };
        Motion { t_s, speed_mps: speed, speed_var: along, heading_rad: vy.atan2(vx), heading_var }
    }

    /// The vehicle's own motion from its estimate (speed from CAN, heading integrated from the
    /// gyro or the steering): only its heading *change* is used, whose error is
    /// [`OWN_HEADING_RATE_SIGMA_RADPS`] per second, not the absolute heading's variance.
    pub fn of_estimate(t_s: f64, est: &Gaussian<STATE_DIM>) -> Self {
        Motion {
            t_s,
            speed_mps: est.mean[V],
            speed_var: est.cov[(V, V)].max(0.0),
            heading_rad: est.mean[PSI],
            heading_var: 0.0,
        }
    }
}

/// A road user's motion history over the last [`KINEMATIC_WINDOW_S`] (and the one sample just
/// before it).
#[derive(Debug, Clone, Default)]
pub struct MotionHistory {
    samples: std::collections::VecDeque<Motion>,
}

impl MotionHistory {
    /// Appends a sample (time order) and forgets what the window no longer needs.
    pub fn push(&mut self, m: Motion) {
        self.samples.push_back(m);
        while self.samples.get(1).is_some_and(|s| s.t_s <= m.t_s - KINEMATIC_WINDOW_S) {
            self.samples.pop_front();
        }
    }

    /// The latest sample.
    pub fn last(&self) -> Option<&Motion> {
        self.samples.back()
    }

    /// The sample starting the window that ends at the latest one: the latest at or before
    /// `now - KINEMATIC_WINDOW_S`; `None` while the history is shorter than the window.
    pub fn window_start(&self) -> Option<&Motion> {
        let now = self.samples.back()?.t_s;
        self.samples.iter().rev().find(|s| s.t_s <= now - KINEMATIC_WINDOW_S + SAME_FRAME_S)
    }

    /// The sample at `t_s` (the same pack frame), if recorded.
    pub fn at(&self, t_s: f64) -> Option<&Motion> {
        self.samples.iter().find(|s| (s.t_s - t_s).abs() < SAME_FRAME_S)
    }
}

/// The kinematic signature test of a road user's history against another's (the vehicle's own,
/// or a V2X announcement's) over the same window: speed now, and heading change over the window
/// (when both move). `(nis, ln det, dof)`; `None` while either history is shorter than the window
/// or the two do not share its frames.
///
/// Same test on both sides of the V2X link: the vehicle finding itself among the tracks
/// ([`SelfMatcher`]) and the pack tagging a track with an announced id
/// ([`associate_announcement`]).
pub fn kinematic_distance(track: &MotionHistory, own: &MotionHistory) -> Option<(f64, f64, usize)> {
    let (t_now, t_then) = (track.last()?, track.window_start()?);
    let (o_now, o_then) = (own.at(t_now.t_s)?, own.at(t_then.t_s)?);
    let dv = t_now.speed_mps - o_now.speed_mps;
    let var_v = t_now.speed_var + o_now.speed_var;
    let mut nis = dv * dv / var_v;
    let mut ln_det = var_v.ln();
    let mut dof = 1;
    let moving = [t_now, t_then, o_now, o_then]
        .iter()
        .all(|m| m.speed_mps.abs() >= MIN_SPEED_FOR_VELOCITY_MPS);
    if moving {
        let dt = t_now.t_s - t_then.t_s;
        let dh = crate::angle::wrap_angle(
            (t_now.heading_rad - t_then.heading_rad) - (o_now.heading_rad - o_then.heading_rad),
        );
        let var_h = t_now.heading_var
            + t_then.heading_var
            + o_now.heading_var
            + o_then.heading_var
            + (OWN_HEADING_RATE_SIGMA_RADPS * dt).powi(2);
        nis += dh * dh / var_h;
        ln_det += var_h.ln();
        dof = 2;
    }
    (var_v > 0.0 && nis.is_finite()).then_some((nis, ln_det, dof))
}

/// The pack's side of V2X: which of a frame's tracks (their histories, by track id) carries the
/// announcement whose motion history is `announced` (the broadcast speed and the heading
/// integrated from the broadcast yaw rate). The one track passing the kinematic gate and at
/// least `min_likelihood_ratio` times as likely as the runner-up; `None` when none passes, two
/// are about equally likely, or a track's history is still shorter than the window.
pub fn associate_announcement<'a>(
    tracks: impl IntoIterator<Item = (u64, &'a MotionHistory)>,
    announced: &MotionHistory,
    gate_probability: f64,
    min_likelihood_ratio: f64,
) -> Option<u64> {
    let mut scored: Vec<(u64, f64)> = Vec::new();
    for (id, h) in tracks {
        let Some((nis, ln_det, dof)) = kinematic_distance(h, announced) else {
            if h.last().is_some_and(|m| m.speed_mps >= MIN_SIGNATURE_SPEED_MPS) {
                return None; // a moving track not yet assessed could be the one
            }
            continue;
        };
        if nis <= chi2_quantile(gate_probability, dof).unwrap_or(f64::INFINITY) {
            scored.push((id, nis + ln_det));
        }
    }
    scored.sort_by(|a, b| a.1.total_cmp(&b.1));
    let &(best, cost) = scored.first()?;
    match scored.get(1) {
        Some(&(_, cost2)) if 0.5 * (cost2 - cost) < min_likelihood_ratio.ln() => None,
        _ => Some(best),
    }
}

/// Finds the vehicle among a pack's tracks, with hysteresis over consecutive frames.
///
/// While the vehicle's own position sigma is below `max_match_sigma_m`, the gate on its
/// predicted position and velocity tells it from its neighbours. Above it (no signs for a while,
/// no prior), a track is matched by its *kinematic signature* as well ([`kinematic_distance`]:
/// the vehicle's CAN speed and heading change over [`KINEMATIC_WINDOW_S`] against the track's),
/// still within the (wide) position gate; it is fused only after having been the one plausible
/// match for the whole window, never while another track in the gate is about as likely or has
/// not been observed for a window yet. Two road users with the same motion side by side are
/// ambiguous: nothing is fused until one of them changes speed or heading, or a V2X id tells
/// them apart. (The vehicle cannot know whether the pack sees it at all: if the pack misses it
/// while another road user with the same motion is within the wide gate, that one is matched.
/// An announced id, tagged by the pack, is the safeguard against it.)
#[derive(Debug, Clone, Default)]
pub struct SelfMatcher {
    /// (track id, consecutive frames, time of the first of them, s).
    candidate: Option<(u64, u32, f64)>,
    own: MotionHistory,
    tracks: std::collections::HashMap<u64, MotionHistory>,
    matched: std::collections::BTreeMap<u64, u64>,
}

impl SelfMatcher {
    /// A frame without a match: the candidate is kept (neither advanced nor reset) while its
    /// track is in the frame but not accepted — coasting in this frame's scan because the
    /// sensor that scanned does not see it (a multi-sensor pack reports every track at every
    /// sensor's scan); otherwise it is dropped.
    fn hold_or_reset(&mut self, tracks: &[RoadTrack], cfg: &RoadTrackConfig) {
        let held = self
            .candidate
            .is_some_and(|(c, _, _)| tracks.iter().any(|t| t.track_id == c && !accepts(t, cfg)));
        if !held {
            self.candidate = None;
        }
    }

    /// How many frames each track id was matched as the vehicle (what the evaluation checks
    /// against the truth: a match to another road user is a wrong self-match).
    pub fn matches(&self) -> &std::collections::BTreeMap<u64, u64> {
        &self.matched
    }

    fn record(&mut self, t_s: f64, est: &Gaussian<STATE_DIM>, tracks: &[RoadTrack]) {
        self.own.push(Motion::of_estimate(t_s, est));
        for t in tracks {
            self.tracks.entry(t.track_id).or_default().push(Motion::of_track(t_s, t));
        }
        // Forget the tracks the pack no longer reports.
        self.tracks.retain(|_, h| h.last().is_some_and(|m| m.t_s > t_s - KINEMATIC_WINDOW_S));
    }

    /// Decides which track of `tracks` (one pack frame, stamped `stamp`) is the vehicle whose
    /// estimate is `est`.
    pub fn select(
        &mut self,
        stamp: Timestamp,
        est: &Gaussian<STATE_DIM>,
        tracks: &[RoadTrack],
        cfg: &RoadTrackConfig,
    ) -> SelfMatch {
        let t_s = stamp.as_secs_f64();
        self.record(t_s, est, tracks);
        let vague = position_sd(est) > cfg.max_match_sigma_m;
        // While vague the velocity is left to the kinematic signature (the speed would count
        // twice, and the absolute heading may be as vague as the position).
        let with_velocity = cfg.use_velocity && !vague;
        let dof = if with_velocity { 4 } else { 2 };
        let gate = chi2_quantile(cfg.gate_probability, dof).unwrap_or(f64::INFINITY);
        let signature =
            cfg.kinematic_match && vague && est.mean[V].abs() >= MIN_SIGNATURE_SPEED_MPS;
        // (index, cost = nis + ln det S) of every gated track; announced ones apart.
        let mut gated: Vec<(usize, f64, f64)> = Vec::new();
        let mut announced: Vec<(usize, f64, f64)> = Vec::new();
        let mut any = false;
        let mut skipped_vague = false;
        let mut unassessed: Vec<usize> = Vec::new();
        for (i, t) in tracks.iter().enumerate() {
            if !accepts(t, cfg) {
                continue;
            }
            let ours = match (&t.announced_id, &cfg.own_id) {
                (Some(theirs), Some(own)) if theirs == own => true,
                (Some(_), _) => continue, // another connected road user
                (None, _) => false,
            };
            if vague && !ours && !signature {
                skipped_vague = true;
                continue;
            }
            any = true;
            let Ok((nis, ln_det)) = track_distance(est, t, cfg, with_velocity) else { continue };
            if nis > gate {
                continue;
            }
            if ours {
                announced.push((i, nis, nis + ln_det));
            } else if !vague {
                gated.push((i, nis, nis + ln_det));
            } else {
                let kd =
                    self.tracks.get(&t.track_id).and_then(|h| kinematic_distance(h, &self.own));
                match kd {
                    None => unassessed.push(i),
                    Some((k, k_ln_det, k_dof)) => {
                        let k_gate =
                            chi2_quantile(cfg.gate_probability, k_dof).unwrap_or(f64::INFINITY);
                        if k <= k_gate {
                            gated.push((i, nis, nis + ln_det + k + k_ln_det));
                        }
                    }
                }
            }
        }
        if !any {
            self.hold_or_reset(tracks, cfg);
            return if skipped_vague { SelfMatch::TooUncertain } else { SelfMatch::NoTracks };
        }
        // An announced track of ours decides; otherwise the most likely first (Gaussian
        // log-likelihood -0.5 cost).
        let from_id = !announced.is_empty();
        let mut pool = if from_id { announced } else { gated };
        pool.sort_by(|a, b| a.2.total_cmp(&b.2));
        let Some(&(best, nis, cost)) = pool.first() else {
            self.hold_or_reset(tracks, cfg);
            return if unassessed.is_empty() {
                SelfMatch::NoneInGate
            } else {
                SelfMatch::Ambiguous
            };
        };
        // Tracks compatible with the best one are the same road user seen twice (a pack's
        // duplicate tracks, one per camera): they neither compete with it nor break the
        // hysteresis. Another road user is a lane (3.66 m) away, far outside this gate.
        let same = |j: usize| j == best || duplicates(&tracks[best], &tracks[j], cfg);
        let runner_up = pool.iter().find(|r| !same(r.0)).map(|r| r.2);
        let close = runner_up.is_some_and(|c2| 0.5 * (c2 - cost) < cfg.min_likelihood_ratio.ln());
        let unknown_rival = !from_id && unassessed.iter().any(|&j| !same(j));
        if close || unknown_rival {
            self.candidate = None;
            return SelfMatch::Ambiguous;
        }
        let id = tracks[best].track_id;
        let continues =
            |c: u64| c == id || tracks.iter().enumerate().any(|(j, t)| t.track_id == c && same(j));
        let (frames, since) = match self.candidate {
            Some((c, n, since)) if continues(c) => (n.saturating_add(1), since),
            _ => (1, t_s),
        };
        self.candidate = Some((id, frames, since));
        // A kinematic match must have held over a whole window of its own.
        let held = from_id || !vague || t_s - since >= KINEMATIC_WINDOW_S - SAME_FRAME_S;
        if frames < cfg.confirm_frames || !held {
            SelfMatch::Confirming { track_id: id, frames }
        } else {
            *self.matched.entry(id).or_default() += 1;
            SelfMatch::Matched { index: best, nis }
        }
    }
}

/// Whether two tracks of one frame are the same road user: their positions agree within the
/// self-match gate (2 degrees of freedom) of their summed covariances.
fn duplicates(a: &RoadTrack, b: &RoadTrack, cfg: &RoadTrackConfig) -> bool {
    let d = Vector::<2>::new(a.position.x() - b.position.x(), a.position.y() - b.position.y());
    let s = a.cov.fixed_view::<2, 2>(0, 0) + b.cov.fixed_view::<2, 2>(0, 0);
    let gate = chi2_quantile(cfg.gate_probability, 2).unwrap_or(f64::INFINITY);
    s.cholesky().is_some_and(|c| (d.transpose() * c.inverse() * d)[(0, 0)] <= gate)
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
    with_velocity: bool,
) -> Result<(f64, f64), Error> {
    let (nis, s) = if with_velocity {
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
        RoadTrackConfig { kinematic_match: true, ..RoadTrackConfig::default() }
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

    /// Pack frame `k` at 10 Hz.
    fn at(k: u32) -> Timestamp {
        Timestamp::from_secs_f64(0.1 * f64::from(k))
    }

    #[test]
    fn the_vehicle_is_matched_after_confirmation_and_a_neighbour_is_not() {
        let c = cfg();
        let mut m = SelfMatcher::default();
        // Own track at the predicted position; another car 3.7 m to the left (next lane).
        let tracks = vec![track(7, 0.3, 3.7, 5.0), track(9, 0.2, 0.1, 5.0)];
        let e = est(0.0, 0.0, 0.5);
        for k in 1..c.confirm_frames {
            assert_eq!(
                m.select(at(k), &e, &tracks, &c),
                SelfMatch::Confirming { track_id: 9, frames: k }
            );
        }
        assert!(matches!(m.select(at(9), &e, &tracks, &c), SelfMatch::Matched { index: 1, .. }));
        // With a vague prediction both lanes are plausible: nothing is fused (their kinematic
        // signatures are not known yet, then equal).
        let mut m = SelfMatcher::default();
        assert_eq!(m.select(at(0), &est(0.0, 1.85, 3.0), &tracks, &c), SelfMatch::Ambiguous);
        let loose = RoadTrackConfig { max_match_sigma_m: 10.0, ..cfg() };
        assert_eq!(m.select(at(1), &est(0.0, 1.85, 3.0), &tracks, &loose), SelfMatch::Ambiguous);
        // At a standstill there is no kinematic signature.
        let mut still = est(0.0, 1.85, 3.0);
        still.mean[V] = 0.0;
        assert_eq!(m.select(at(2), &still, &tracks, &c), SelfMatch::TooUncertain);
        // The vehicle's announced id matches whatever the sigma; another's id never does.
        let own = RoadTrackConfig { own_id: Some("ego".into()), confirm_frames: 1, ..cfg() };
        let mut tagged = tracks.clone();
        tagged[0].announced_id = Some("ego".into());
        tagged[1].announced_id = Some("bus-12".into());
        assert!(matches!(
            m.select(at(3), &est(0.0, 1.85, 3.0), &tagged, &own),
            SelfMatch::Matched { index: 0, .. }
        ));
        // Tentative tracks are never the vehicle.
        let mut t = track(9, 0.0, 0.0, 5.0);
        t.status = TrackStatus::Tentative;
        assert_eq!(m.select(at(4), &e, &[t], &c), SelfMatch::NoTracks);
        assert_eq!(m.select(at(5), &e, &[track(3, 30.0, 0.0, 5.0)], &c), SelfMatch::NoneInGate);
    }

    /// The vehicle at 5 m/s with a vague position (3 m) between two cars in the gate: the one
    /// at `other_mps` and its own track. Returns each frame's decision over `frames` frames.
    fn vague_run(other_mps: f64, frames: u32) -> Vec<SelfMatch> {
        let c = cfg();
        let mut m = SelfMatcher::default();
        let mut e = est(0.0, 1.0, 3.0);
        e.cov[(V, V)] = 0.02f64.powi(2); // CAN speed
        (0..frames)
            .map(|k| {
                let t = 0.1 * f64::from(k);
                let tracks =
                    vec![track(4, other_mps * t, 3.66, other_mps), track(8, 5.0 * t, 0.0, 5.0)];
                e.mean[X] = 5.0 * t;
                m.select(at(k), &e, &tracks, &c)
            })
            .collect()
    }

    #[test]
    fn a_kinematic_signature_finds_the_vehicle_without_a_position() {
        // 1 m/s slower than the vehicle: 3.3 track speed sigmas (0.3 m/s), within the gate but
        // 250 times less likely.
        let got = vague_run(4.0, 60);
        let window = (KINEMATIC_WINDOW_S * 10.0).round() as usize;
        // Nothing while the signatures are shorter than the window, nor while the match has not
        // held for a window.
        assert!(got[..window].iter().all(|d| *d == SelfMatch::Ambiguous), "{got:?}");
        assert!(
            got[window..2 * window]
                .iter()
                .all(|d| matches!(d, SelfMatch::Confirming { track_id: 8, .. }))
        );
        assert!(
            got[2 * window + 1..].iter().all(|d| matches!(d, SelfMatch::Matched { index: 1, .. })),
            "{got:?}"
        );
    }

    #[test]
    fn two_road_users_with_the_same_motion_are_never_matched_without_a_position() {
        let got = vague_run(5.0, 80);
        assert!(got.iter().all(|d| *d == SelfMatch::Ambiguous), "{got:?}");
    }

    #[test]
    fn the_pack_associates_an_announcement_by_its_motion() {
        let history = |speed: f64, yaw_rate: f64, speed_var: f64, heading_var: f64| {
            let mut h = MotionHistory::default();
            for k in 0..30 {
                let t_s = 0.1 * f64::from(k);
                h.push(Motion {
                    t_s,
                    speed_mps: speed,
                    speed_var,
                    heading_rad: yaw_rate * t_s,
                    heading_var,
                });
            }
            h
        };
        let tv = (0.3f64.powi(2), (0.3f64 / 5.0).powi(2));
        let announced = history(5.0, 0.0, 0.02f64.powi(2), 0.0);
        // A car turning into a side road (0.3 rad/s, 17 deg/s) and one going straight, both at
        // 5 m/s: the straight one.
        let (turning, straight) = (history(5.0, 0.3, tv.0, tv.1), history(5.0, 0.0, tv.0, tv.1));
        let pair = [(1, &turning), (2, &straight)];
        assert_eq!(associate_announcement(pair, &announced, 0.999, 100.0), Some(2));
        // Two going straight at the same speed: no tag.
        let twins = [(1, &straight), (2, &straight)];
        assert_eq!(associate_announcement(twins, &announced, 0.999, 100.0), None);
        // A moving track too young to assess holds the tag back.
        let mut young = MotionHistory::default();
        young.push(*straight.last().unwrap());
        let with_young = [(1, &turning), (2, &straight), (3, &young)];
        assert_eq!(associate_announcement(with_young, &announced, 0.999, 100.0), None);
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

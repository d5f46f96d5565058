//! The passive localizer: a short loop over its parts. Frames are put in time order (bounded
//! reorder window), the filter is predicted to each frame ([`crate::passive::fusion`], EKF or
//! UKF chosen once) under zero-order-hold inputs from the vehicle (wheel speed, steering, IMU),
//! and each sign-camera or radar frame goes to the method strategy chosen once
//! ([`crate::passive::method`]). What happened is counted ([`LocalizerStats`]) and recorded
//! ([`LocalizerEvent`], drained by [`Localizer::take_events`]); core logs nothing.
//!
//! The parts: the state model ([`crate::passive::state`]), the sign-offset slots
//! ([`crate::passive::slots`]), the radar hypothesiser and associator
//! ([`crate::passive::radar`]), the two methods ([`crate::passive::method`],
//! [`crate::passive::thesis`]).

use std::collections::HashMap;

use crate::angle::wrap_angle;
use crate::error::Error;
use crate::frames::{Enu, Point2, Pose2, SignCamera};
use crate::gaussian::Gaussian;
use crate::geo::{Geodetic, LocalTangentPlane};
use crate::linalg::{Matrix, Vector};
use crate::models::bicycle::KinematicBicycle;
use crate::passive::acquire::{HeadingBank, SignSighting};
use crate::passive::config::{LocalizerConfig, RadarInput};
use crate::passive::events::{EventQueue, LocalizerEvent};
use crate::passive::frontend::{
    BoxReject, RadarCluster, camera_fix, check_box, cluster_points, radar_point_is_valid,
    undistort_box,
};
use crate::passive::fusion::{Fusion, survey_variance};
use crate::passive::integrity::Status;
use crate::passive::integrity::{IntegrityMonitor, Reacquire};
use crate::passive::map::SignMap;
use crate::passive::method::{CameraOutcome, MethodStrategy, RadarFrame, Sighting};
use crate::passive::plausibility::ClockGate;
use crate::passive::road::{SelfMatch, SelfMatcher, fuse_road_track};
use crate::passive::selfcal::{self, CALIBRATION, Calibrated, CalibrationEstimate};
use crate::passive::state::{
    ACCEL_BIAS_WALK, PSI, V, X, Y, body_position_from_sighting, enu_from_sensor, pose_block,
    position_sd,
};
use crate::passive::vehicle::{VehicleInputs, fuse_wheel_speed};
use crate::reorder::ReorderBuffer;
use crate::stream::{FrameData, RadarPoint, RoadTrack, SensorFrame, SensorId, SignDetection};
use crate::time::{Duration, Timestamp};

pub use crate::passive::method::Method;
pub use crate::passive::output::{LocalizerStats, PoseEstimate};
pub use crate::passive::state::{
    ACCEL_BIAS, FIRST_SIGN_OFFSET, SCALE, SIGN_SLOTS, STATE_DIM, ScaledBicycle, WheelSpeedSensor,
};

/// Prior sigma of the accelerometer bias when the accelerometer is the input, m/s^2 (MEMS
/// accelerometers carry 0.05-0.1 m/s^2).
pub const ACCEL_BIAS_PRIOR_SIGMA_MPS2: f64 = 0.1;
/// Prior variance of the (inert) bias state without an accelerometer input, (m/s^2)^2: small,
/// only to keep the covariance definite.
pub const INERT_BIAS_PRIOR_VAR: f64 = 1e-6;
/// The wheel-speed scale's prior sigma (`can.speed_scale_sigma`) is raised to at least this,
/// so the scale state never starts singular.
pub const MIN_SCALE_PRIOR_SIGMA: f64 = 1e-4;
/// A re-initialised position's variance is the sighting's own range variance plus its bearing
/// and the yaw variances swept over the range, plus this floor, m^2 (1 m of sigma: the
/// linearisation, the sign's survey error and the lever arm of a close sign).
pub const REINIT_POSITION_VAR_FLOOR_M2: f64 = 1.0;
/// Variance of the position before any is known (no prior), m^2 per axis: a placeholder the
/// filter predicts but never outputs (no estimate is emitted before the first position), large
/// beyond any road yet finite.
pub const UNKNOWN_POSITION_VAR_M2: f64 = 1e10;
/// Variance of the heading before any is known, rad^2: that of a heading uniform on the circle,
/// `pi^2 / 3`.
pub const UNKNOWN_HEADING_VAR_RAD2: f64 = core::f64::consts::PI * core::f64::consts::PI / 3.0;

/// The passive localizer. Push frames in arrival order; estimates come out at the configured
/// rate, in time order.
///
/// ```
/// use infraloc_core::geo::{Geodetic, LocalTangentPlane};
/// use infraloc_core::passive::{Localizer, LocalizerConfig, Method, SignMap};
/// use infraloc_core::frames::Point3;
/// use infraloc_core::stream::{Facing, FrameData, SensorFrame, SensorId, SignLandmark, WheelSpeed};
/// use infraloc_core::time::Timestamp;
/// let cfg = LocalizerConfig::example();
/// let ltp = LocalTangentPlane::new(Geodetic::from_degrees(cfg.prior.lat_deg.unwrap(), cfg.prior.lon_deg.unwrap(), 100.0).unwrap());
/// let sign = SignLandmark { id: "c0de01".into(), position: Point3::new(42.0, -7.5, 1.4), code_width_m: 0.374,
///     code_height_m: 0.374, facing: Facing::PerpendicularToRoad, retroreflector: false };
/// let mut loc = Localizer::new(cfg, SignMap::new(vec![sign]).unwrap(), &ltp, Method::Infraloc).unwrap();
/// let mut out = Vec::new();
/// for k in 0..100 {
///     let f = SensorFrame { stamp: Timestamp::from_nanos(k * 10_000_000), sensor: SensorId::new("can"),
///                           data: FrameData::WheelSpeed(WheelSpeed { speed_mps: 0.0 }) };
///     out.extend(loc.push(f));
/// }
/// out.extend(loc.finish());
/// assert!(out.len() >= 9); // 10 Hz over ~1 s
/// // Nothing late, silent or re-initialised: no events for the edge to log.
/// assert!(loc.take_events().is_empty());
/// ```
pub struct Localizer {
    fusion: Fusion,
    method: Box<dyn MethodStrategy>,
    ltp: LocalTangentPlane,
    model: ScaledBicycle,
    t: Option<Timestamp>,
    vehicle: VehicleInputs,
    reorder: ReorderBuffer<SensorFrame>,
    next_output: Option<Timestamp>,
    output_period: Duration,
    last_seen: HashMap<SensorId, Timestamp>,
    /// Consecutive gated-out camera fixes.
    rejections: u32,
    /// Finds the vehicle among the road's tracks.
    /// One self-matcher per source of road tracks (the frame's sensor id: one per pack), so
    /// two packs' batches interleaved in an overlap do not reset each other's hysteresis, and
    /// two packs' unrelated track ids never meet.
    self_match: std::collections::BTreeMap<SensorId, SelfMatcher>,
    /// Status, protection level, consistency.
    monitor: IntegrityMonitor,
    /// Rejects frames stamped far ahead of the log.
    clock: ClockGate,
    /// Whether the method lets the monitor adapt its noise and re-acquire.
    adapts: bool,
    /// A re-initialisation waiting for a second sighting to agree: the position the first
    /// implied and its variance per axis, m^2.
    pending_reinit: Option<(Point2<Enu>, f64)>,
    /// Whether a position exists (a prior, the bank's or the resolved one's); none before the
    /// cold start's first sighting, and no estimate is emitted then.
    positioned: bool,
    /// The heading hypotheses while the heading is open ([`crate::passive::acquire`]).
    bank: Option<HeadingBank>,
    /// The position sigma the filter started from (the prior's, or the resolved bank's), m: a
    /// filter as uncertain again has not converged.
    start_sigma_m: f64,
    /// The self-calibration unknowns are held at their prior until the filter is tracking
    /// (`self_calibration.hold_until_tracking`, [`selfcal::hold_calibration`]).
    calibration_held: bool,
    events: EventQueue,
}

impl Localizer {
    /// A localizer for `map` (ENU about `ltp`) running `method`. The configuration is validated
    /// here, once.
    pub fn new(
        cfg: LocalizerConfig,
        map: SignMap,
        ltp: &LocalTangentPlane,
        method: Method,
    ) -> Result<Self, Error> {
        cfg.validate()?;
        if cfg.self_calibration.file.is_some() {
            return Err(selfcal::unresolved_file());
        }
        if map.is_empty() {
            return Err(Error::EmptyMap);
        }
        let f = &cfg.filter;
        let bike = KinematicBicycle::new(
            cfg.vehicle.lf_m,
            cfg.vehicle.lr_m,
            f.accel_sigma_mps2,
            f.steering_sigma_deg.to_radians(),
        )
        .with_q_floor(f.q_floor);
        let p = &cfg.prior;
        let prior_xy = match p.position_deg() {
            Some((lat, lon)) => {
                let prior_geo = Geodetic::from_degrees(lat, lon, ltp.origin().height_m)
                    .map_err(|e| Error::Config { key: "prior".into(), message: e.to_string() })?;
                let enu = ltp.enu_from_geodetic(&prior_geo);
                Some(Point2::<Enu>::new(enu.x(), enu.y()))
            }
            None => None,
        };
        let mut mean = Vector::<STATE_DIM>::zeros();
        mean[X] = prior_xy.map_or(0.0, |q| q.x());
        mean[Y] = prior_xy.map_or(0.0, |q| q.y());
        mean[V] = p.speed_mps;
        mean[PSI] = wrap_angle(p.yaw_deg.unwrap_or(0.0).to_radians());
        mean[SCALE] = 1.0;
        let accel_input = cfg.imu.is_some_and(|i| i.use_accel);
        let mut var = Vector::<STATE_DIM>::from_element(survey_variance(&cfg));
        let var_xy =
            if prior_xy.is_some() { p.position_sigma_m.powi(2) } else { UNKNOWN_POSITION_VAR_M2 };
        var[X] = var_xy;
        var[Y] = var_xy;
        var[V] = p.speed_sigma_mps.powi(2);
        var[PSI] = match p.yaw_deg {
            Some(_) => p.yaw_sigma_deg.to_radians().powi(2),
            None => UNKNOWN_HEADING_VAR_RAD2,
        };
        var[SCALE] = cfg.can.speed_scale_sigma.max(MIN_SCALE_PRIOR_SIGMA).powi(2);
        var[ACCEL_BIAS] =
            if accel_input { ACCEL_BIAS_PRIOR_SIGMA_MPS2.powi(2) } else { INERT_BIAS_PRIOR_VAR };
        let calibrated = Calibrated::of(&cfg, method == Method::Infraloc);
        for (i, (m, v)) in CALIBRATION.into_iter().zip(calibrated.prior(&cfg.self_calibration)) {
            (mean[i], var[i]) = (m, v);
        }
        let steering_offset_gain =
            if calibrated.steering_offset { 1.0 / cfg.vehicle.steering_ratio } else { 0.0 };
        let mut cov = Matrix::<STATE_DIM, STATE_DIM>::from_diagonal(&var);
        let calibration_held = cfg.self_calibration.hold_until_tracking
            && CALIBRATION.into_iter().any(|i| calibrated.at(i));
        if calibration_held {
            selfcal::hold_calibration(&calibrated, &mut cov);
        }
        let est = Gaussian::new(mean, cov).map_err(|e| Error::Prior(Box::new(e)))?;
        let scale_walk = cfg.can.speed_scale_walk_per_sqrt_s;
        let reorder = ReorderBuffer::new(Duration::from_secs_f64(f.reorder_window_s));
        let output_period = Duration::from_secs_f64(1.0 / f.output_rate_hz);
        let start_sigma_m = p.position_sigma_m;
        let acq = cfg.acquisition;
        let mut fusion = Fusion::new(cfg, map, est);
        fusion.calibrated = calibrated;
        // A position without a heading: the heading is found as in a cold start.
        let bank = prior_xy
            .filter(|_| fusion.cfg.prior.yaw_deg.is_none())
            .map(|q| HeadingBank::from_position(&fusion.est, &acq, q, var_xy, fusion.survey_var));
        let monitor = IntegrityMonitor::new(fusion.cfg.integrity, fusion.gate2)?;
        let method = method.strategy();
        Ok(Self {
            reorder,
            output_period,
            model: ScaledBicycle {
                bike,
                scale_walk,
                bias_walk: ACCEL_BIAS_WALK,
                accel_input,
                steering_offset_gain,
            },
            adapts: method.adapts(),
            method,
            monitor,
            clock: ClockGate::default(),
            pending_reinit: None,
            positioned: prior_xy.is_some(),
            bank,
            start_sigma_m,
            calibration_held,
            ltp: *ltp,
            t: None,
            vehicle: VehicleInputs::default(),
            next_output: None,
            last_seen: HashMap::new(),
            rejections: 0,
            self_match: std::collections::BTreeMap::new(),
            events: EventQueue::default(),
            fusion,
        })
    }

    /// The tangent plane the estimates are expressed in.
    pub fn tangent_plane(&self) -> &LocalTangentPlane {
        &self.ltp
    }

    /// The current filter estimate `[x, y, v, psi, wheel-speed scale, accel bias, sign offsets]`
    /// (at the time of the last processed frame; see [`STATE_DIM`]).
    pub fn estimate(&self) -> &Gaussian<STATE_DIM> {
        &self.fusion.est
    }

    /// The estimate at `stamp`: `None` before any position exists; while the heading is open,
    /// the bank's moment-matched mixture, `acquiring`.
    fn pose_estimate(&mut self, stamp: Timestamp) -> Option<PoseEstimate> {
        if !self.positioned {
            return None;
        }
        let full = self.bank.as_ref().map(HeadingBank::mixture);
        let full = full.as_ref().unwrap_or(&self.fusion.est);
        let state = pose_block(full);
        let cov_xy = state.cov.fixed_view::<2, 2>(X, X).into_owned();
        let integrity = self.monitor.assess(stamp, (state.mean[X], state.mean[Y]), &cov_xy);
        let status = if self.bank.is_some() { Status::Acquiring } else { integrity.status };
        Some(PoseEstimate {
            stamp,
            state,
            wheel_speed_scale: full.mean[SCALE],
            status,
            hpl_m: integrity.hpl_m,
        })
    }

    /// Whether the position and heading are resolved (no heading hypotheses open).
    fn resolved(&self) -> bool {
        self.positioned && self.bank.is_none()
    }

    /// What the filter has learnt so far about the car's mounts and steering offset (the
    /// self-calibration unknowns it estimates, [`crate::passive::selfcal`]).
    pub fn calibration(&self) -> CalibrationEstimate {
        CalibrationEstimate::of(&self.fusion.est, &self.fusion.calibrated)
    }

    /// How the vehicle found itself among the road's tracks so far, per source of road tracks
    /// (a frame's sensor id: one per pack): which tracks it matched.
    pub fn self_matchers(&self) -> &std::collections::BTreeMap<SensorId, SelfMatcher> {
        &self.self_match
    }

    /// What the localizer counted so far.
    pub fn stats(&self) -> &LocalizerStats {
        &self.fusion.stats
    }

    /// The events recorded since the last call, oldest first: late frames dropped, sensors
    /// silent, re-initialisations. At most [`crate::passive::events::MAX_PENDING_EVENTS`] are
    /// held between calls (the rest are counted in a final [`LocalizerEvent::Dropped`]), so a
    /// caller that logs them should drain them after every [`Self::push`] / [`Self::finish`].
    pub fn take_events(&mut self) -> Vec<LocalizerEvent> {
        self.events.take()
    }

    /// Adds a frame (arrival order) and returns the estimates that became due.
    pub fn push(&mut self, frame: SensorFrame) -> Vec<PoseEstimate> {
        self.fusion.stats.frames_in += 1;
        let mut out = Vec::new();
        let max_jump_s = self.fusion.cfg.plausibility.max_time_jump_s;
        if let Err(newest) = self.clock.admit(frame.stamp, max_jump_s) {
            self.fusion.stats.time_jumps += 1;
            let (sensor, stamp) = (frame.sensor, frame.stamp);
            self.events.record(LocalizerEvent::TimeJump { sensor, stamp, newest });
            return out;
        }
        if let Err((stamp, f)) = self.reorder.push(frame.stamp, frame) {
            self.fusion.stats.late_frames += 1;
            self.events.record(LocalizerEvent::LateFrame { sensor: f.sensor, stamp });
        }
        while let Some((_, f)) = self.reorder.pop_ready() {
            self.process(f, &mut out);
        }
        out
    }

    /// Processes everything still held (end of the stream) and returns the last estimates.
    pub fn finish(&mut self) -> Vec<PoseEstimate> {
        let mut out = Vec::new();
        while let Some((_, f)) = self.reorder.pop() {
            self.process(f, &mut out);
        }
        if let Some(t) = self.t {
            let ids: Vec<SensorId> = self.last_seen.keys().cloned().collect();
            for id in ids {
                self.note_silence(&id, t, false);
            }
        }
        out
    }

    /// Runs a whole stream: every estimate, in order.
    pub fn run(&mut self, frames: impl IntoIterator<Item = SensorFrame>) -> Vec<PoseEstimate> {
        let mut out = Vec::new();
        for f in frames {
            out.extend(self.push(f));
        }
        out.extend(self.finish());
        out
    }

    fn note_silence(&mut self, id: &SensorId, now: Timestamp, update: bool) {
        if let Some(prev) = self.last_seen.get(id).copied() {
            let gap = now.secs_since(prev);
            if gap > self.fusion.cfg.filter.silence_warning_s {
                self.fusion.stats.silences.push((
                    id.to_string(),
                    prev.as_secs_f64(),
                    now.as_secs_f64(),
                ));
                self.events.record(LocalizerEvent::SensorSilent {
                    sensor: id.clone(),
                    from: prev,
                    to: now,
                });
            }
        }
        if update {
            self.last_seen.insert(id.clone(), now);
        }
    }

    fn process(&mut self, f: SensorFrame, out: &mut Vec<PoseEstimate>) {
        self.fusion.stats.frames_processed += 1;
        let ts = f.stamp;
        if self.t.is_none() {
            self.t = Some(ts);
            self.next_output = Some(ts);
        }
        self.note_silence(&f.sensor, ts, true);
        self.bridge_clock_jump(ts);
        // Emit the estimates due up to this frame, then predict to its stamp.
        while let Some(next) = self.next_output.filter(|n| *n <= ts) {
            self.predict_to(next);
            out.extend(self.pose_estimate(next));
            self.next_output = Some(next + self.output_period);
        }
        self.predict_to(ts);
        let radar_input = self.fusion.cfg.radar.map(|r| r.input);
        let fixes_before = (self.fusion.stats.radar_fixes, self.fusion.stats.road_fixes);
        let implausible = match &f.data {
            FrameData::WheelSpeed(w) => {
                let verdict = self.vehicle.wheel_speed(&mut self.fusion, ts, w.speed_mps);
                if let (Ok(()), Some(bank)) = (&verdict, self.bank.as_mut()) {
                    bank.for_each(&mut self.fusion, |fu| fuse_wheel_speed(fu, w.speed_mps));
                }
                verdict.err().map(|why| ("wheel speed", w.speed_mps, why))
            }
            FrameData::Steering(s) => {
                let a = s.steering_wheel_angle_rad;
                self.vehicle.steering(&mut self.fusion, ts, a).err().map(|why| ("steering", a, why))
            }
            FrameData::Imu(imu) => self
                .vehicle
                .imu(&mut self.fusion, &self.model, ts, imu)
                .err()
                .map(|(why, v)| ("imu", v, why)),
            _ => None,
        };
        if let Some((signal, value, why)) = implausible {
            let sensor = f.sensor.clone();
            self.events.record(LocalizerEvent::ImplausibleValue {
                sensor,
                stamp: ts,
                signal,
                value,
                why,
            });
        }
        match &f.data {
            FrameData::WheelSpeed(_) | FrameData::Steering(_) | FrameData::Imu(_) => {}
            FrameData::SignDetections(dets) => self.on_sign_detections(ts, dets),
            FrameData::RadarPoints(_) | FrameData::RadarObjects(_) if !self.resolved() => {
                // A return carries no id, and each heading hypothesis would put the signs
                // elsewhere: no radar until the heading is resolved.
                self.fusion.stats.radar_while_acquiring += 1;
            }
            FrameData::RadarPoints(points) => {
                if radar_input == Some(RadarInput::Points) {
                    self.on_radar_points(ts, points)
                } else {
                    self.fusion.stats.radar_frames_ignored += 1;
                }
            }
            FrameData::RadarObjects(_) if radar_input.is_some_and(|i| i != RadarInput::Objects) => {
                self.fusion.stats.radar_frames_ignored += 1;
            }
            FrameData::RadarObjects(objs) => {
                let clusters: Vec<RadarCluster> = objs
                    .iter()
                    .filter(|o| radar_point_is_valid(&o.point))
                    .map(|o| RadarCluster::from(&o.point))
                    .collect();
                self.fusion.stats.invalid_radar_points += (objs.len() - clusters.len()) as u64;
                self.on_radar_clusters(ts, &clusters);
            }
            FrameData::Gnss(fix) if !self.positioned => self.start_from_gnss(fix),
            FrameData::Gnss(_) => self.fusion.stats.gnss_ignored += 1,
            FrameData::RoadTracks(_) if !self.resolved() => {
                self.fusion.stats.road_frames += 1;
                self.fusion.stats.road_too_uncertain += 1;
            }
            FrameData::RoadTracks(tracks) => self.on_road_tracks(ts, &f.sensor, tracks),
            _ => {}
        }
        if (self.fusion.stats.radar_fixes, self.fusion.stats.road_fixes) != fixes_before {
            self.monitor.accepted(ts);
        }
    }

    /// After a clock jump the monitor let through ([`ClockGate`]: several frames agreed on it),
    /// the gap is not dead-reckoned step by step nor filled with estimates: the filter jumps to
    /// `ts` with its position variance grown by the distance it could have covered, and the
    /// estimates resume at `ts` (the output stays bounded by the frames' own span).
    fn bridge_clock_jump(&mut self, ts: Timestamp) {
        let Some(t0) = self.t else { return };
        let gap = ts.secs_since(t0);
        if gap <= self.fusion.cfg.plausibility.max_time_jump_s {
            return;
        }
        let est = &mut self.fusion.est;
        let reach = gap * (est.mean[V].abs() + 3.0 * est.cov[(V, V)].max(0.0).sqrt());
        est.cov[(X, X)] += reach * reach;
        est.cov[(Y, Y)] += reach * reach;
        self.t = Some(ts);
        self.next_output = Some(ts);
    }

    fn predict_to(&mut self, t: Timestamp) {
        let Some(t0) = self.t else {
            self.t = Some(t);
            return;
        };
        let total = t.secs_since(t0);
        if total <= 0.0 {
            return;
        }
        let t_ref = self.fusion.cfg.filter.max_step_s;
        let steps = (total / t_ref).ceil().max(1.0) as usize;
        let dt = total / steps as f64;
        // The input sigmas are those of an input held over `max_step_s`; over a shorter step
        // the held-input noise is scaled by sqrt(t_ref / dt), so that the noise accumulated over
        // an interval does not depend on how many frames happen to split it (Q ~ B B^T ~ dt^2
        // per step would otherwise shrink as frames get denser).
        let scale = (t_ref / dt).sqrt();
        let mut model = self.model;
        model.bike.sigma_a *= scale;
        model.bike.sigma_delta *= scale;
        let u = *self.vehicle.held();
        let predict = |fu: &mut Fusion| {
            for _ in 0..steps {
                match fu.filter.predict(&model, &fu.est, &u, dt) {
                    Ok(g) => fu.est = g,
                    Err(_) => {
                        fu.stats.filter_errors += 1;
                        break;
                    }
                }
            }
        };
        predict(&mut self.fusion);
        if let Some(bank) = self.bank.as_mut() {
            bank.for_each(&mut self.fusion, predict);
        }
        self.t = Some(t);
    }

    fn on_sign_detections(&mut self, ts: Timestamp, dets: &[SignDetection]) {
        let Some(cam) = self.fusion.cfg.sign_camera else {
            return;
        };
        for d in dets {
            let checked = check_box(&d.bbox, &cam).and_then(|()| undistort_box(&d.bbox, &cam));
            let undistorted;
            let d = match checked {
                Ok(bbox) if bbox == d.bbox => d,
                Ok(bbox) => {
                    undistorted = SignDetection { bbox, ..d.clone() };
                    &undistorted
                }
                Err(BoxReject::Invalid) => {
                    self.fusion.stats.invalid_boxes += 1;
                    continue;
                }
                Err(BoxReject::AtBorder) => {
                    self.fusion.stats.border_boxes += 1;
                    continue;
                }
            };
            let Some(idx) = self.fusion.map.index_of(&d.code_id) else {
                *self
                    .fusion
                    .stats
                    .unknown_sign_ids
                    .entry(d.code_id.trim().to_ascii_lowercase())
                    .or_insert(0) += 1;
                continue;
            };
            self.fusion.camera_seen[idx] = Some(ts);
            if !self.resolved() {
                self.acquire(ts, idx, d, &cam);
                continue;
            }
            let landmark = self.fusion.map.signs()[idx].position.xy();
            let enu_from_camera =
                enu_from_sensor(&self.fusion.est.mean, &self.fusion.camera_mount());
            let sighting = Sighting { ts, idx, detection: d, cam: &cam, enu_from_camera };
            let outcome = self.method.camera(&mut self.fusion, &sighting);
            let CameraOutcome::Fix { range_m, bearing_rad, var, nis, fused } = outcome else {
                self.fusion.stats.camera_gated += 1;
                continue;
            };
            let world_bearing = bearing_rad + enu_from_camera.yaw;
            let verdict = nis.and_then(|nis| self.monitor.camera_fix(ts, idx, nis, fused));
            if self.adapts {
                self.fusion.noise_scale = self.monitor.noise_scale();
            }
            let pending = self.pending_reinit.is_some();
            match verdict.filter(|_| self.adapts) {
                // The fixes are accepted but disagree with the covariance beyond what the
                // noise adaptation explains: the estimate is not usable until the signs agree
                // again (acquiring), the protection level inflated meanwhile. The position
                // stays: the fixes still pull it, and moving it on one far sighting would be
                // worse.
                Some(reason @ Reacquire::Inconsistent { .. }) => {
                    self.fusion.stats.reacquisitions += 1;
                    self.events.record(LocalizerEvent::SignsDisagree { stamp: ts, reason });
                    self.monitor.reacquired();
                    self.fusion.noise_scale = self.monitor.noise_scale();
                }
                // The fixes of several signs keep being rejected, whatever the covariance
                // claims: re-initialise the position from the sightings.
                Some(reason @ Reacquire::Rejections(_)) => {
                    if !pending {
                        self.fusion.stats.reacquisitions += 1;
                        self.events.record(LocalizerEvent::SignsDisagree { stamp: ts, reason });
                    }
                    self.fusion.stats.camera_gated += u64::from(!fused);
                    self.reinitialise(ts, &landmark, range_m, world_bearing, var);
                    continue;
                }
                None => {}
            }
            if pending && !fused {
                self.fusion.stats.camera_gated += 1;
                self.reinitialise(ts, &landmark, range_m, world_bearing, var);
                continue;
            }
            if fused {
                self.fusion.stats.camera_fixes += 1;
                self.rejections = 0;
                if self.calibration_held && self.monitor.acquired() {
                    let fu = &mut self.fusion;
                    selfcal::release_calibration(
                        &fu.calibrated,
                        &fu.cfg.self_calibration,
                        &mut fu.est.cov,
                    );
                    self.calibration_held = false;
                }
            } else {
                self.fusion.stats.camera_gated += 1;
                self.rejections += 1;
                // Re-initialise only while the filter has not yet accepted an id-confirmed
                // (camera) fix, or its position has become as uncertain as the prior again: a
                // converged filter rejecting an outlier keeps its estimate. Radar fixes do not
                // count: a radar return carries no id, so a wrong prior can make it match the
                // wrong sign.
                let unconverged = self.fusion.stats.camera_fixes == 0
                    || position_sd(&self.fusion.est) > self.start_sigma_m;
                if unconverged && self.rejections >= self.fusion.cfg.filter.reinit_after_rejections
                {
                    self.reinitialise(ts, &landmark, range_m, world_bearing, var);
                }
            }
        }
    }

    /// A sighting of the known sign `idx` while no position or heading is resolved: starts the
    /// heading bank (none yet, or every hypothesis dropped), or updates every hypothesis and
    /// resolves the bank when one mode is left ([`crate::passive::acquire`]).
    fn acquire(
        &mut self,
        ts: Timestamp,
        idx: usize,
        d: &SignDetection,
        cam: &crate::passive::config::SignCameraConfig,
    ) {
        self.fusion.stats.acquisition_sightings += 1;
        let acq = self.fusion.cfg.acquisition;
        let gate2 = self.fusion.gate2;
        if let Some(bank) = self.bank.as_mut().filter(|b| !b.replaces(idx)) {
            let method = &mut self.method;
            let outcomes = bank.for_each(&mut self.fusion, |fu| {
                let enu_from_camera = enu_from_sensor(&fu.est.mean, &fu.camera_mount());
                let s = Sighting { ts, idx, detection: d, cam, enu_from_camera };
                match method.camera(fu, &s) {
                    CameraOutcome::Fix { nis, fused, .. } => (nis, fused),
                    CameraOutcome::NoFix => (None, false),
                }
            });
            bank.record(&outcomes, gate2, acq.hypothesis_misses);
            if let Some((est, slots)) = bank.resolved(self.fusion.gate3) {
                let hypotheses = bank.len();
                self.bank = None;
                self.fusion.est = est;
                self.fusion.slots = slots;
                self.start_sigma_m = position_sd(&self.fusion.est);
                self.monitor.reacquired();
                self.fusion.stats.acquisitions += 1;
                let position = Point2::new(est.mean[X], est.mean[Y]);
                self.events.record(LocalizerEvent::Acquired { stamp: ts, position, hypotheses });
                return;
            }
            if !bank.is_empty() {
                return;
            }
            // Every hypothesis dropped: the sighting that started the bank named another sign
            // (a misread), or the known position was wrong. Start again from this one.
            self.fusion.stats.acquisition_restarts += 1;
            self.bank = None;
        }
        let sign = self.fusion.map.signs()[idx].clone();
        let body_from_camera = self.fusion.camera_mount();
        let base = self.fusion.est;
        let sightings: Vec<Option<SignSighting>> = (0..acq.heading_hypotheses)
            .map(|k| {
                let psi = core::f64::consts::TAU * f64::from(k) / f64::from(acq.heading_hypotheses);
                self.cold_sighting(d, &sign, cam, psi)
            })
            .collect();
        let bank = HeadingBank::from_sightings(
            &base,
            &acq,
            &sightings,
            &body_from_camera,
            self.fusion.survey_var,
            REINIT_POSITION_VAR_FLOOR_M2,
        );
        if !bank.is_empty() {
            self.bank = Some(bank.placed_from(idx));
            self.positioned = true;
        }
    }

    /// The camera's range and body bearing of `sign` in box `d`, seen by a car heading `psi`
    /// (rad) from where the box puts it: the camera is first placed on the box's bearing at the
    /// pinhole range of the code's width, then the front-end's measurement (perspective and
    /// foreshortening at that pose) is taken from there.
    fn cold_sighting(
        &self,
        d: &SignDetection,
        sign: &crate::stream::SignLandmark,
        cam: &crate::passive::config::SignCameraConfig,
        psi: f64,
    ) -> Option<SignSighting> {
        let (uc, _) = d.bbox.center();
        let bearing0 = (cam.cx() - uc).atan2(cam.fx());
        let range0 = cam.fx() * sign.code_width_m / d.bbox.width();
        let mount_yaw = self.fusion.camera_mount().yaw;
        let cam_yaw = psi + mount_yaw;
        let (sx, sy) = (sign.position.x(), sign.position.y());
        let at = |r: f64, b: f64| {
            Pose2::<Enu, SignCamera>::new(
                sx - r * (cam_yaw + b).cos(),
                sy - r * (cam_yaw + b).sin(),
                cam_yaw,
            )
        };
        let fix = camera_fix(&d.bbox, sign, cam, &at(range0, bearing0), psi)?;
        let fix = camera_fix(&d.bbox, sign, cam, &at(fix.range_m, fix.bearing_rad), psi)?;
        let ok = fix.range_m.is_finite() && fix.range_m > 0.0 && fix.bearing_rad.is_finite();
        ok.then(|| SignSighting {
            landmark: sign.position.xy(),
            range_m: fix.range_m,
            body_bearing_rad: fix.bearing_rad + mount_yaw,
            var: (fix.cov[(0, 0)], fix.cov[(1, 1)]),
        })
    }

    /// The log's first GNSS fix, with no position yet: the heading bank starts at it, with the
    /// receiver's own horizontal sigma (floored at [`REINIT_POSITION_VAR_FLOOR_M2`]: the antenna
    /// is not the centre of mass).
    fn start_from_gnss(&mut self, fix: &crate::stream::GnssFix) {
        let g = Geodetic::from_degrees(
            fix.position.lat_deg(),
            fix.position.lon_deg(),
            self.ltp.origin().height_m,
        );
        let Ok(g) = g else {
            self.fusion.stats.gnss_ignored += 1;
            return;
        };
        if !fix.horizontal_sigma_m.is_finite() || fix.horizontal_sigma_m <= 0.0 {
            self.fusion.stats.gnss_ignored += 1;
            return;
        }
        let enu = self.ltp.enu_from_geodetic(&g);
        let var = fix.horizontal_sigma_m.powi(2) + REINIT_POSITION_VAR_FLOOR_M2;
        let acq = self.fusion.cfg.acquisition;
        self.bank = Some(HeadingBank::from_position(
            &self.fusion.est,
            &acq,
            Point2::new(enu.x(), enu.y()),
            var,
            self.fusion.survey_var,
        ));
        self.positioned = true;
        self.start_sigma_m = var.sqrt();
        self.fusion.stats.gnss_used += 1;
    }

    /// Restarts the position from a camera sighting of `landmark` at `range_m` along the ENU
    /// direction `world_bearing`, whose own variances are `var` (range m^2, bearing rad^2):
    /// the yaw, speed, scale and bias keep their variances (their correlations with the old
    /// position are dropped), the sign offsets and the self-calibration unknowns start afresh, the integrity monitor re-acquires.
    ///
    /// One sighting is not enough: a misread code names the wrong sign, and a position taken
    /// from it would be off by the signs' spacing. The first sighting is held; the position is
    /// re-initialised (from the later one) when a second sighting implies the same position
    /// within their variances (chi-square gate, 2 dof), else the later one is held instead.
    fn reinitialise(
        &mut self,
        ts: Timestamp,
        landmark: &Point2<Enu>,
        range_m: f64,
        world_bearing: f64,
        var: (f64, f64),
    ) {
        let fu = &mut self.fusion;
        let z = body_position_from_sighting(
            &fu.est.mean,
            landmark,
            range_m,
            world_bearing,
            &fu.camera_mount(),
        );
        let var_yaw = fu.est.cov[(PSI, PSI)];
        let (var_range, var_bearing) = var;
        let var_pos =
            var_range + range_m * range_m * (var_yaw + var_bearing) + REINIT_POSITION_VAR_FLOOR_M2;
        let agrees = self.pending_reinit.is_some_and(|(z0, v0)| {
            (z.x() - z0.x()).powi(2) + (z.y() - z0.y()).powi(2) <= fu.gate2 * (var_pos + v0)
        });
        if !agrees {
            self.pending_reinit = Some((z, var_pos));
            return;
        }
        self.pending_reinit = None;
        fu.est.mean[X] = z.x();
        fu.est.mean[Y] = z.y();
        let mut cov = Matrix::<STATE_DIM, STATE_DIM>::zeros();
        cov[(ACCEL_BIAS, ACCEL_BIAS)] = fu.est.cov[(ACCEL_BIAS, ACCEL_BIAS)];
        cov[(X, X)] = var_pos;
        cov[(Y, Y)] = var_pos;
        cov[(V, V)] = fu.est.cov[(V, V)];
        cov[(PSI, PSI)] = var_yaw;
        cov[(SCALE, SCALE)] = fu.est.cov[(SCALE, SCALE)];
        let sc = &fu.cfg.self_calibration;
        selfcal::restart_calibration(&fu.calibrated, sc, &mut fu.est.mean, &mut cov);
        if sc.hold_until_tracking && CALIBRATION.into_iter().any(|i| fu.calibrated.at(i)) {
            selfcal::hold_calibration(&fu.calibrated, &mut cov);
            self.calibration_held = true;
        }
        // Start the sign offsets afresh: the new position owes nothing to them.
        for i in FIRST_SIGN_OFFSET..STATE_DIM {
            fu.est.mean[i] = 0.0;
            cov[(i, i)] = fu.survey_var;
        }
        fu.slots.clear();
        fu.est.cov = cov;
        self.rejections = 0;
        self.monitor.reacquired();
        fu.noise_scale = 1.0;
        fu.stats.reinitialisations += 1;
        self.events.record(LocalizerEvent::Reinitialised { stamp: ts, position: z });
    }

    fn on_road_tracks(&mut self, ts: Timestamp, source: &SensorId, tracks: &[RoadTrack]) {
        let Some(cfg) = self.fusion.cfg.road_tracks.clone() else {
            self.fusion.stats.road_ignored += 1;
            return;
        };
        self.fusion.stats.road_frames += 1;
        let matcher = self.self_match.entry(source.clone()).or_default();
        match matcher.select(ts, &self.fusion.est, tracks, &cfg) {
            SelfMatch::Matched { index, .. } => {
                if fuse_road_track(&mut self.fusion, &tracks[index], &cfg) {
                    self.fusion.stats.road_fixes += 1;
                }
            }
            SelfMatch::NoneInGate => self.fusion.stats.road_unmatched += 1,
            SelfMatch::Ambiguous => self.fusion.stats.road_ambiguous += 1,
            SelfMatch::TooUncertain => self.fusion.stats.road_too_uncertain += 1,
            SelfMatch::NoTracks | SelfMatch::Confirming { .. } => {}
        }
    }

    fn on_radar_points(&mut self, ts: Timestamp, points: &[RadarPoint]) {
        let Some(radar) = self.fusion.cfg.radar else { return };
        let valid: Vec<RadarPoint> = points.iter().copied().filter(radar_point_is_valid).collect();
        self.fusion.stats.invalid_radar_points += (points.len() - valid.len()) as u64;
        let clusters = cluster_points(&valid, radar.dbscan_eps_m, radar.dbscan_min_points);
        self.on_radar_clusters(ts, &clusters);
    }

    fn on_radar_clusters(&mut self, ts: Timestamp, clusters: &[RadarCluster]) {
        let Some(radar) = self.fusion.cfg.radar else { return };
        self.fusion.stats.radar_clusters += clusters.len() as u64;
        self.method.radar(&mut self.fusion, &RadarFrame { ts, clusters, radar: &radar });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::Point3;
    use crate::stream::{SignLandmark, WheelSpeed};

    fn localizer() -> Localizer {
        let cfg = LocalizerConfig::example();
        let origin =
            Geodetic::from_degrees(cfg.prior.lat_deg.unwrap(), cfg.prior.lon_deg.unwrap(), 100.0)
                .unwrap();
        let sign = SignLandmark::square("c0de01", Point3::new(40.0, -4.0, 1.4), 0.37);
        let map = SignMap::new(vec![sign]).unwrap();
        Localizer::new(cfg, map, &LocalTangentPlane::new(origin), Method::Infraloc).unwrap()
    }

    fn can(t_s: f64) -> SensorFrame {
        SensorFrame {
            stamp: Timestamp::from_secs_f64(t_s),
            sensor: SensorId::new("can"),
            data: FrameData::WheelSpeed(WheelSpeed { speed_mps: 0.0 }),
        }
    }

    #[test]
    fn late_frames_and_silences_are_events_not_logs() {
        let mut loc = localizer();
        let _ = loc.push(can(1.0));
        let _ = loc.push(can(20.0));
        let _ = loc.push(can(0.5)); // far older than the reorder window
        let _ = loc.finish();
        let events = loc.take_events();
        assert!(
            events.contains(&LocalizerEvent::LateFrame {
                sensor: SensorId::new("can"),
                stamp: Timestamp::from_secs_f64(0.5)
            }),
            "{events:?}"
        );
        assert!(events.iter().any(|e| matches!(e, LocalizerEvent::SensorSilent { from, to, .. }
            if *from == Timestamp::from_secs_f64(1.0) && *to == Timestamp::from_secs_f64(20.0))));
        assert_eq!(loc.stats().late_frames, 1);
        assert_eq!(loc.stats().silences.len(), 1);
        assert!(loc.take_events().is_empty(), "drained");
    }
}

//! The passive localizer: a kinematic-bicycle EKF/UKF fed by a time-ordered frame stream.

use std::collections::{BTreeMap, HashMap};

use crate::angle::wrap_angle;
use crate::assoc::{CostMatrix, chi2_quantile, gnn_assign};
use crate::error::Error;
use crate::filter::{ekf, ukf::Ukf};
use crate::frames::{BodyFromSensor, Point2};
use crate::geo::{Geodetic, LocalTangentPlane};
use crate::models::bicycle::{self, KinematicBicycle};
use crate::models::motion::MotionModel;
use crate::models::{
    LandmarkOffset, PoseLayout, PositionSensor, RangeBearing, RangeBearingRate, SensorModel,
};
use crate::passive::config::{FilterKind, LocalizerConfig, RadarInput, YawSource};
use crate::passive::frontend::{
    BoxReject, RadarCluster, camera_fix, check_box, cluster_points, mount_pose,
    radar_point_is_valid, thesis_camera_range_bearing,
};
use crate::passive::map::SignMap;
use crate::reorder::ReorderBuffer;
use crate::stream::{FrameData, RadarPoint, SensorFrame, SensorId, SignDetection};
use crate::time::{Duration, Timestamp};
use crate::{
    gaussian::{Gaussian, Innovation},
    linalg::{Matrix, Vector},
};

/// Which localization method runs.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The thesis' method as printed (baseline).
    Thesis,
    /// infraloc's own method (default).
    #[default]
    Infraloc,
}

impl Method {
    /// Lower-case name.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Thesis => "thesis",
            Method::Infraloc => "infraloc",
        }
    }
}

/// One output estimate: the bicycle state `[x, y, v, psi]` (ENU m, m/s, rad CCW from East) and
/// its covariance at `stamp`, plus the estimated wheel-speed scale factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseEstimate {
    /// Time, ns.
    pub stamp: Timestamp,
    /// State estimate `[x, y, v, psi]` (the pose block of the filter state).
    pub state: Gaussian<4>,
    /// Estimated wheel-speed scale (measured / true speed).
    pub wheel_speed_scale: f64,
}

/// How many signs' survey errors the filter carries at once: the signs it is observing (with
/// a 80 m radar and signs 42 m apart, two ahead plus the one being passed). A further sign takes
/// the slot of the one used least recently.
pub const SIGN_SLOTS: usize = 3;
/// Index of the first sign-offset slot `[dx, dy]` (ENU m) in the filter state.
pub const FIRST_SIGN_OFFSET: usize = 6;
/// Dimension of the localizer's filter state `[x, y, v, psi, scale, accel_bias]` followed by
/// [`SIGN_SLOTS`] sign offsets `[dx, dy]`.
pub const STATE_DIM: usize = FIRST_SIGN_OFFSET + 2 * SIGN_SLOTS;
/// Index of the wheel-speed scale factor in the filter state.
pub const SCALE: usize = 4;
/// Index of the accelerometer bias (m/s^2) in the filter state.
pub const ACCEL_BIAS: usize = 5;
/// Survey sigmas below this (m) are raised to it, so the sign-offset states stay well
/// conditioned next to a metre-level prior.
const MIN_MAP_SIGMA_M: f64 = 1e-3;

/// The kinematic bicycle augmented with a wheel-speed scale factor `s` (CAN speed = s * v) and
/// the forward accelerometer's bias `b` (the acceleration input is `a_measured - b`): state
/// `[x, y, v, psi, s, b]`, both slow random walks. Odometry scale errors of about 1 % are
/// normal (tyre wear and pressure; the comma2k19 car reads 0.9 % low) and MEMS accelerometers
/// carry biases of 0.05-0.1 m/s^2; estimating both from the sign fixes removes the systematic
/// lag they would otherwise cause. Without an accelerometer input (`accel_input = false`) the
/// bias state is inert. The sign offsets after them are static (identity transition, no
/// process noise).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaledBicycle {
    /// The bicycle model.
    pub bike: KinematicBicycle,
    /// Random-walk density of the scale, 1/sqrt(s).
    pub scale_walk: f64,
    /// Random-walk density of the accelerometer bias, m/s^2/sqrt(s).
    pub bias_walk: f64,
    /// Whether the acceleration input comes from the accelerometer (and so carries its bias).
    pub accel_input: bool,
}

impl ScaledBicycle {
    fn pose(x: &Vector<STATE_DIM>) -> Vector<4> {
        x.fixed_rows::<4>(0).into_owned()
    }
    fn input(&self, x: &Vector<STATE_DIM>, u: &Vector<2>) -> Vector<2> {
        if self.accel_input {
            Vector::<2>::new(u[bicycle::A] - x[ACCEL_BIAS], u[bicycle::DELTA])
        } else {
            *u
        }
    }
}

impl MotionModel<STATE_DIM, 2> for ScaledBicycle {
    const ANGLES: &'static [usize] = &[bicycle::PSI];
    fn transition(&self, x: &Vector<STATE_DIM>, u: &Vector<2>, dt: f64) -> Vector<STATE_DIM> {
        let p = self.bike.transition(&Self::pose(x), &self.input(x, u), dt);
        let mut next = *x;
        next.fixed_rows_mut::<4>(0).copy_from(&p);
        next
    }
    fn jacobian_state(
        &self,
        x: &Vector<STATE_DIM>,
        u: &Vector<2>,
        dt: f64,
    ) -> Matrix<STATE_DIM, STATE_DIM> {
        let ue = self.input(x, u);
        let mut f = Matrix::<STATE_DIM, STATE_DIM>::identity();
        f.fixed_view_mut::<4, 4>(0, 0).copy_from(&self.bike.jacobian_state(
            &Self::pose(x),
            &ue,
            dt,
        ));
        if self.accel_input {
            let b = self.bike.jacobian_input(&Self::pose(x), &ue, dt);
            for r in 0..4 {
                f[(r, ACCEL_BIAS)] = -b[(r, bicycle::A)];
            }
        }
        f
    }
    fn jacobian_input(
        &self,
        x: &Vector<STATE_DIM>,
        u: &Vector<2>,
        dt: f64,
    ) -> Matrix<STATE_DIM, 2> {
        let mut b = Matrix::<STATE_DIM, 2>::zeros();
        b.fixed_view_mut::<4, 2>(0, 0).copy_from(&self.bike.jacobian_input(
            &Self::pose(x),
            &self.input(x, u),
            dt,
        ));
        b
    }
    fn process_noise(
        &self,
        x: &Vector<STATE_DIM>,
        u: &Vector<2>,
        dt: f64,
    ) -> Matrix<STATE_DIM, STATE_DIM> {
        let mut q = Matrix::<STATE_DIM, STATE_DIM>::zeros();
        q.fixed_view_mut::<4, 4>(0, 0).copy_from(&self.bike.process_noise(
            &Self::pose(x),
            &self.input(x, u),
            dt,
        ));
        q[(SCALE, SCALE)] = self.scale_walk.powi(2) * dt;
        q[(ACCEL_BIAS, ACCEL_BIAS)] =
            if self.accel_input { self.bias_walk.powi(2) * dt } else { 1e-12 * dt };
        q
    }
}

/// CAN wheel speed of the scaled bicycle: `z = s v`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelSpeedSensor {
    /// Measurement variance, (m/s)^2.
    pub var: f64,
}

impl SensorModel<STATE_DIM, 1> for WheelSpeedSensor {
    fn measure(&self, x: &Vector<STATE_DIM>) -> Vector<1> {
        Vector::<1>::new(x[SCALE] * x[bicycle::V])
    }
    fn jacobian(&self, x: &Vector<STATE_DIM>) -> Matrix<1, STATE_DIM> {
        let mut h = Matrix::<1, STATE_DIM>::zeros();
        h[(0, bicycle::V)] = x[SCALE];
        h[(0, SCALE)] = x[bicycle::V];
        h
    }
    fn noise_covariance(&self, _x: &Vector<STATE_DIM>) -> Matrix<1, 1> {
        Matrix::<1, 1>::new(self.var)
    }
}

/// Counters of everything the localizer saw, used, rejected or recovered from.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct LocalizerStats {
    /// Frames pushed.
    pub frames_in: u64,
    /// Frames processed in timestamp order.
    pub frames_processed: u64,
    /// Frames older than the reorder window allows (dropped, counted).
    pub late_frames: u64,
    /// Frames with NaN / infinite fields (dropped).
    pub invalid_frames: u64,
    /// Radar points with NaN / infinite fields or non-positive range (dropped).
    pub invalid_radar_points: u64,
    /// Sign detections whose id is not in the map, by id.
    pub unknown_sign_ids: BTreeMap<String, u64>,
    /// Sign-camera boxes with NaN edges or zero width / height.
    pub invalid_boxes: u64,
    /// Sign-camera boxes at the image border (cut, unreliable).
    pub border_boxes: u64,
    /// Camera measurements fused.
    pub camera_fixes: u64,
    /// Camera measurements rejected by the gate.
    pub camera_gated: u64,
    /// Radar clusters seen.
    pub radar_clusters: u64,
    /// Radar clusters rejected as moving (velocity filter).
    pub radar_moving: u64,
    /// Radar frames of the kind the configuration does not consume (`radar.input`).
    pub radar_frames_ignored: u64,
    /// Radar measurements fused.
    pub radar_fixes: u64,
    /// Stationary radar clusters not associated with any sign.
    pub radar_unassociated: u64,
    /// Re-initialisations from sign observations.
    pub reinitialisations: u64,
    /// Measurements skipped because the filter reported a numerical error.
    pub filter_errors: u64,
    /// GNSS frames ignored (the localizer runs GPS-denied).
    pub gnss_ignored: u64,
    /// Silences longer than the configured warning: (sensor, from s, to s).
    pub silences: Vec<(String, f64, f64)>,
}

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
/// let ltp = LocalTangentPlane::new(Geodetic::from_degrees(cfg.prior.lat_deg, cfg.prior.lon_deg, 100.0).unwrap());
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
/// ```
pub struct Localizer {
    cfg: LocalizerConfig,
    method: Method,
    map: SignMap,
    ltp: LocalTangentPlane,
    model: ScaledBicycle,
    ukf: Ukf,
    est: Gaussian<STATE_DIM>,
    t: Option<Timestamp>,
    /// Held input `[a, delta]`.
    u: Vector<2>,
    reorder: ReorderBuffer<SensorFrame>,
    next_output: Option<Timestamp>,
    output_period: Duration,
    stats: LocalizerStats,
    last_seen: HashMap<SensorId, Timestamp>,
    camera_seen: Vec<Option<Timestamp>>,
    /// Thesis method: recent camera observations (time, sign index, range, bearing).
    recent_camera: Vec<(Timestamp, usize, f64, f64)>,
    rejections: u32,
    gyro_bias: (f64, u64),
    last_wheel_speed: f64,
    /// Which sign each sign-offset slot carries, and when it was last used.
    slots: [Option<SignSlot>; SIGN_SLOTS],
    gate2: f64,
    gate3: f64,
}

const LAYOUT: PoseLayout = PoseLayout::BICYCLE;

/// The sign a sign-offset slot carries.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SignSlot {
    /// Index of the sign in the map.
    sign: usize,
    /// Last time a measurement of the sign was fused or gated.
    last_used: Timestamp,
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
        if map.is_empty() {
            return Err(Error::EmptyMap);
        }
        let f = &cfg.filter;
        let bike = KinematicBicycle::new(
            cfg.vehicle.lf_m,
            cfg.vehicle.lr_m,
            f.sigma_accel_mps2,
            f.sigma_steering_deg.to_radians(),
        )
        .with_q_floor(f.q_floor);
        let p = &cfg.prior;
        let prior_geo = Geodetic::from_degrees(p.lat_deg, p.lon_deg, ltp.origin().height_m)
            .map_err(|e| Error::Config { key: "prior".into(), message: e.to_string() })?;
        let enu = ltp.enu_from_geodetic(&prior_geo);
        let mut mean = Vector::<STATE_DIM>::zeros();
        mean[bicycle::X] = enu.x();
        mean[bicycle::Y] = enu.y();
        mean[bicycle::V] = p.speed_mps;
        mean[bicycle::PSI] = wrap_angle(p.yaw_deg.to_radians());
        mean[SCALE] = 1.0;
        let accel_input = cfg.imu.is_some_and(|i| i.use_accel);
        let mut var = Vector::<STATE_DIM>::from_element(map_variance(&cfg));
        var[bicycle::X] = p.sigma_pos_m.powi(2);
        var[bicycle::Y] = p.sigma_pos_m.powi(2);
        var[bicycle::V] = p.sigma_speed_mps.powi(2);
        var[bicycle::PSI] = p.sigma_yaw_deg.to_radians().powi(2);
        var[SCALE] = cfg.can.speed_scale_sigma.max(1e-4).powi(2);
        var[ACCEL_BIAS] = if accel_input { 0.1f64.powi(2) } else { 1e-6 };
        let cov = Matrix::<STATE_DIM, STATE_DIM>::from_diagonal(&var);
        let est = Gaussian::new(mean, cov).map_err(|e| Error::Prior(Box::new(e)))?;
        let q = |dof| chi2_quantile(f.gate_probability, dof).unwrap_or(f64::INFINITY);
        let scale_walk = cfg.can.speed_scale_walk_per_sqrt_s;
        Ok(Self {
            reorder: ReorderBuffer::new(Duration::from_secs_f64(f.reorder_window_s)),
            output_period: Duration::from_secs_f64(1.0 / f.output_rate_hz),
            gate2: q(2),
            gate3: q(3),
            camera_seen: vec![None; map.len()],
            cfg,
            method,
            map,
            ltp: *ltp,
            model: ScaledBicycle { bike, scale_walk, bias_walk: 1e-3, accel_input },
            ukf: Ukf::default(),
            est,
            t: None,
            u: Vector::<2>::zeros(),
            next_output: None,
            stats: LocalizerStats::default(),
            last_seen: HashMap::new(),
            recent_camera: Vec::new(),
            rejections: 0,
            gyro_bias: (0.0, 0),
            last_wheel_speed: f64::NAN,
            slots: [None; SIGN_SLOTS],
        })
    }

    /// The tangent plane the estimates are expressed in.
    pub fn tangent_plane(&self) -> &LocalTangentPlane {
        &self.ltp
    }

    /// The current filter estimate `[x, y, v, psi, wheel-speed scale, accel bias, sign offsets]`
    /// (at the time of the last processed frame; see [`STATE_DIM`]).
    pub fn estimate(&self) -> &Gaussian<STATE_DIM> {
        &self.est
    }

    fn pose_estimate(&self, stamp: Timestamp) -> PoseEstimate {
        PoseEstimate {
            stamp,
            state: Gaussian {
                mean: self.est.mean.fixed_rows::<4>(0).into_owned(),
                cov: self.est.cov.fixed_view::<4, 4>(0, 0).into_owned(),
            },
            wheel_speed_scale: self.est.mean[SCALE],
        }
    }

    /// What the localizer counted so far.
    pub fn stats(&self) -> &LocalizerStats {
        &self.stats
    }

    /// Adds a frame (arrival order) and returns the estimates that became due.
    pub fn push(&mut self, frame: SensorFrame) -> Vec<PoseEstimate> {
        self.stats.frames_in += 1;
        let mut out = Vec::new();
        if let Err((stamp, f)) = self.reorder.push(frame.stamp, frame) {
            self.stats.late_frames += 1;
            tracing::warn!(
                "late frame from {} at {stamp} dropped (older than the reorder window)",
                f.sensor
            );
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
            if gap > self.cfg.filter.silence_warning_s {
                self.stats.silences.push((id.to_string(), prev.as_secs_f64(), now.as_secs_f64()));
                tracing::warn!("sensor {id} silent for {gap:.1} s (from {prev} to {now})");
            }
        }
        if update {
            self.last_seen.insert(id.clone(), now);
        }
    }

    fn process(&mut self, f: SensorFrame, out: &mut Vec<PoseEstimate>) {
        self.stats.frames_processed += 1;
        let ts = f.stamp;
        if self.t.is_none() {
            self.t = Some(ts);
            self.next_output = Some(ts);
        }
        self.note_silence(&f.sensor, ts, true);
        // Emit the estimates due up to this frame, then predict to its stamp.
        while let Some(next) = self.next_output.filter(|n| *n <= ts) {
            self.predict_to(next);
            out.push(self.pose_estimate(next));
            self.next_output = Some(next + self.output_period);
        }
        self.predict_to(ts);
        match &f.data {
            FrameData::WheelSpeed(w) => self.on_wheel_speed(w.speed_mps),
            FrameData::Steering(s) => {
                if !s.steering_wheel_angle_rad.is_finite() {
                    self.stats.invalid_frames += 1;
                } else if self.cfg.filter.yaw_source == YawSource::Steering {
                    self.u[bicycle::DELTA] =
                        s.steering_wheel_angle_rad / self.cfg.vehicle.steering_ratio;
                }
            }
            FrameData::Imu(imu) => self.on_imu(imu.accel_mps2, imu.gyro_radps),
            FrameData::SignDetections(dets) => self.on_sign_detections(ts, dets),
            FrameData::RadarPoints(points) => {
                if self.cfg.radar.is_some_and(|r| r.input == RadarInput::Points) {
                    self.on_radar_points(ts, points)
                } else {
                    self.stats.radar_frames_ignored += 1;
                }
            }
            FrameData::RadarObjects(_)
                if self.cfg.radar.is_some_and(|r| r.input != RadarInput::Objects) =>
            {
                self.stats.radar_frames_ignored += 1;
            }
            FrameData::RadarObjects(objs) => {
                let pts: Vec<RadarPoint> = objs.iter().map(|o| o.point).collect();
                let valid: Vec<RadarPoint> = pts.into_iter().filter(radar_point_is_valid).collect();
                self.stats.invalid_radar_points += (objs.len() - valid.len()) as u64;
                let clusters: Vec<RadarCluster> = valid.iter().map(RadarCluster::from).collect();
                self.on_radar_clusters(ts, &clusters);
            }
            FrameData::Gnss(_) => self.stats.gnss_ignored += 1,
            _ => {}
        }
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
        let t_ref = self.cfg.filter.max_step_s;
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
        for _ in 0..steps {
            let next = match self.cfg.filter.kind {
                // The sign offsets are static: only the first block moves.
                FilterKind::Ekf => ekf::predict_static_tail::<STATE_DIM, 2, FIRST_SIGN_OFFSET, _>(
                    &model, &self.est, &self.u, dt,
                ),
                FilterKind::Ukf => self.ukf.predict(&model, &self.est, &self.u, dt),
            };
            match next {
                Ok(g) => self.est = g,
                Err(_) => {
                    self.stats.filter_errors += 1;
                    break;
                }
            }
        }
        self.t = Some(t);
    }

    /// An update gated at `gate` (squared Mahalanobis distance): `Ok(Some(innovation))` when
    /// fused, `Ok(None)` when gated out.
    fn update<const M: usize, S: SensorModel<STATE_DIM, M>>(
        &mut self,
        s: &S,
        z: &Vector<M>,
        gate: f64,
    ) -> Option<Innovation<M>> {
        let r = match self.cfg.filter.kind {
            FilterKind::Ekf => ekf::update(s, &self.est, z),
            FilterKind::Ukf => self.ukf.update(s, &self.est, z),
        };
        match r {
            Ok(up) if up.innovation.nis <= gate => {
                self.est = up.posterior;
                self.est.wrap_angles(&[bicycle::PSI]);
                Some(up.innovation)
            }
            Ok(_) => None,
            Err(_) => {
                self.stats.filter_errors += 1;
                None
            }
        }
    }

    fn on_wheel_speed(&mut self, v: f64) {
        if !v.is_finite() {
            self.stats.invalid_frames += 1;
            return;
        }
        self.last_wheel_speed = v;
        let c = &self.cfg.can;
        // The scale error is a state (`SCALE`), not noise: added to R as well it would be
        // counted twice and, at speed, drown the speed information in the reading.
        let var = c.sigma_speed_mps.powi(2);
        // The wheel speed is the primary speed sensor: always fused (not gated), so the filter
        // follows hard acceleration and braking that the held input does not predict.
        let _ = self.update(&WheelSpeedSensor { var }, &Vector::<1>::new(v), f64::INFINITY);
    }

    fn on_imu(&mut self, accel: [f64; 3], gyro: [f64; 3]) {
        if !accel.iter().chain(gyro.iter()).all(|v| v.is_finite()) {
            self.stats.invalid_frames += 1;
            return;
        }
        let standing = self.last_wheel_speed.abs() < 0.05 && self.est.mean[bicycle::V].abs() < 0.1;
        if standing {
            let (mean, n) = self.gyro_bias;
            let n1 = n + 1;
            self.gyro_bias = (mean + (gyro[2] - mean) / n1 as f64, n1);
        }
        if let Some(imu) = &self.cfg.imu {
            if imu.use_accel {
                self.u[bicycle::A] = accel[0];
            }
            if self.cfg.filter.yaw_source == YawSource::Gyro {
                let rate = if standing { 0.0 } else { gyro[2] - self.gyro_bias.0 };
                self.u[bicycle::DELTA] =
                    self.model.bike.steering_for_yaw_rate(self.est.mean[bicycle::V], rate);
            }
        }
    }

    /// Predicted ENU position of a sensor at `mount`.
    fn sensor_position(&self, mount: &BodyFromSensor) -> (f64, f64, f64) {
        let m = &self.est.mean;
        let (s, c) = m[bicycle::PSI].sin_cos();
        let (lx, ly) = (mount.translation.x, mount.translation.y);
        (
            m[bicycle::X] + c * lx - s * ly,
            m[bicycle::Y] + s * lx + c * ly,
            m[bicycle::PSI] + mount.yaw,
        )
    }

    fn on_sign_detections(&mut self, ts: Timestamp, dets: &[SignDetection]) {
        let Some(cam) = self.cfg.sign_camera else {
            return;
        };
        let mount = mount_pose(&cam.mount);
        for d in dets {
            match check_box(&d.bbox, &cam) {
                Err(BoxReject::Invalid) => {
                    self.stats.invalid_boxes += 1;
                    continue;
                }
                Err(BoxReject::AtBorder) => {
                    self.stats.border_boxes += 1;
                    continue;
                }
                Ok(()) => {}
            }
            let Some(idx) = self.map.index_of(&d.code_id) else {
                *self
                    .stats
                    .unknown_sign_ids
                    .entry(d.code_id.trim().to_ascii_lowercase())
                    .or_insert(0) += 1;
                continue;
            };
            self.camera_seen[idx] = Some(ts);
            let mut sign = self.map.signs()[idx].clone();
            let landmark = Point2::new(sign.position.x(), sign.position.y());
            let (cx, cy, cam_yaw) = self.sensor_position(&mount);
            let (range, bearing, fused) = match self.method {
                Method::Infraloc => {
                    // The front-end sees the sign where the filter currently believes it is.
                    // (`landmark` keeps the surveyed position: the offset state adds to it.)
                    let offset = self.sign_offset_index(idx, ts);
                    sign.position.coords.x += self.est.mean[offset];
                    sign.position.coords.y += self.est.mean[offset + 1];
                    let Some(fix) = camera_fix(
                        &d.bbox,
                        &sign,
                        &cam,
                        (cx, cy, cam_yaw),
                        self.est.mean[bicycle::PSI],
                    ) else {
                        self.stats.camera_gated += 1;
                        continue;
                    };
                    let inner = RangeBearing { layout: LAYOUT, mount, landmark, cov: fix.cov };
                    let model = LandmarkOffset { inner, layout: LAYOUT, offset };
                    let z = Vector::<2>::new(fix.range_m, fix.bearing_rad);
                    (fix.range_m, fix.bearing_rad, self.update(&model, &z, self.gate2).is_some())
                }
                Method::Thesis => {
                    let (range, bearing) = thesis_camera_range_bearing(&d.bbox, &sign, &cam);
                    // Keep only observations young enough to pair with a radar frame, so the
                    // list stays bounded even when no radar frame arrives.
                    let window = self.cfg.radar.map_or(0.0, |r| r.camera_confirm_window_s);
                    self.recent_camera.retain(|(t, ..)| ts.secs_since(*t) <= window);
                    self.recent_camera.push((ts, idx, range, bearing));
                    let z = self.thesis_position_fix(&landmark, range, bearing + cam_yaw, &mount);
                    let s = PositionSensor::new(
                        bicycle::X,
                        bicycle::Y,
                        Matrix::<2, 2>::identity() * cam.thesis_sigma_m.powi(2),
                    );
                    (range, bearing, self.update(&s, &z, self.gate2).is_some())
                }
            };
            if fused {
                self.stats.camera_fixes += 1;
                self.rejections = 0;
            } else {
                self.stats.camera_gated += 1;
                self.rejections += 1;
                // Re-initialise only while the filter has not yet accepted an id-confirmed
                // (camera) fix, or its position has become as uncertain as the prior again: a
                // converged filter rejecting an outlier keeps its estimate. Radar fixes do not
                // count: a radar return carries no id, so a wrong prior can make it match the
                // wrong sign.
                let pos_sd = self.est.cov[(0, 0)].max(self.est.cov[(1, 1)]).sqrt();
                let unconverged =
                    self.stats.camera_fixes == 0 || pos_sd > self.cfg.prior.sigma_pos_m;
                if unconverged && self.rejections >= self.cfg.filter.reinit_after_rejections {
                    self.reinitialise(&landmark, range, bearing + cam_yaw, &mount);
                }
            }
        }
    }

    /// Vehicle (centre-of-mass) position implied by seeing `landmark` at `range` along the ENU
    /// direction `psi_hat + mount yaw + bearing` (`world_bearing`), from a sensor at `mount`:
    /// the thesis' eq. 3.2 in ENU form, `X = X_s - d cos(.)`, `Y = Y_s - d sin(.)`, then the
    /// lever arm removed.
    fn thesis_position_fix(
        &self,
        landmark: &Point2<crate::frames::Enu>,
        range: f64,
        world_bearing: f64,
        mount: &BodyFromSensor,
    ) -> Vector<2> {
        let sx = landmark.x() - range * world_bearing.cos();
        let sy = landmark.y() - range * world_bearing.sin();
        let (s, c) = self.est.mean[bicycle::PSI].sin_cos();
        let (lx, ly) = (mount.translation.x, mount.translation.y);
        Vector::<2>::new(sx - (c * lx - s * ly), sy - (s * lx + c * ly))
    }

    fn reinitialise(
        &mut self,
        landmark: &Point2<crate::frames::Enu>,
        range: f64,
        world_bearing: f64,
        mount: &BodyFromSensor,
    ) {
        let z = self.thesis_position_fix(landmark, range, world_bearing, mount);
        let var_yaw = self.est.cov[(bicycle::PSI, bicycle::PSI)];
        let var_pos = (0.05 * range).powi(2) + range * range * var_yaw + 1.0;
        self.est.mean[bicycle::X] = z[0];
        self.est.mean[bicycle::Y] = z[1];
        let mut cov = Matrix::<STATE_DIM, STATE_DIM>::zeros();
        cov[(ACCEL_BIAS, ACCEL_BIAS)] = self.est.cov[(ACCEL_BIAS, ACCEL_BIAS)];
        cov[(0, 0)] = var_pos;
        cov[(1, 1)] = var_pos;
        cov[(2, 2)] = self.est.cov[(2, 2)];
        cov[(3, 3)] = var_yaw;
        cov[(SCALE, SCALE)] = self.est.cov[(SCALE, SCALE)];
        // Start the sign offsets afresh: the new position owes nothing to them.
        for i in FIRST_SIGN_OFFSET..STATE_DIM {
            self.est.mean[i] = 0.0;
            cov[(i, i)] = map_variance(&self.cfg);
        }
        self.slots = [None; SIGN_SLOTS];
        self.est.cov = cov;
        self.rejections = 0;
        self.stats.reinitialisations += 1;
        tracing::warn!(
            "sign fixes disagree with the estimate: re-initialised at ({:.1}, {:.1}) m",
            z[0],
            z[1]
        );
    }

    /// The slot of the sign with map index `sign`, if the filter carries its survey error.
    fn slot_of(&self, sign: usize) -> Option<usize> {
        self.slots.iter().position(|s| s.is_some_and(|s| s.sign == sign))
    }

    /// The state index of the east survey offset of the sign `sign` (the north one follows),
    /// claiming a slot for it if it has none: a free one, else the least recently used. The
    /// sign that held it is marginalised out (dropping its two states is exact
    /// marginalisation) and the slot restarts as the new sign's survey error, `N(0,
    /// map_sigma^2 I)`, independent of everything estimated so far.
    fn sign_offset_index(&mut self, sign: usize, ts: Timestamp) -> usize {
        let k = self.slot_of(sign).unwrap_or_else(|| {
            let k = self.slots.iter().position(Option::is_none).unwrap_or_else(|| {
                let last =
                    |k: usize| self.slots[k].map_or(Timestamp::from_nanos(0), |s| s.last_used);
                (0..SIGN_SLOTS).min_by_key(|&k| last(k)).unwrap_or(0)
            });
            let var = map_variance(&self.cfg);
            let i = offset_index(k);
            for j in i..i + 2 {
                self.est.mean[j] = 0.0;
                self.est.cov.row_mut(j).fill(0.0);
                self.est.cov.column_mut(j).fill(0.0);
                self.est.cov[(j, j)] = var;
            }
            k
        });
        self.slots[k] = Some(SignSlot { sign, last_used: ts });
        offset_index(k)
    }

    fn on_radar_points(&mut self, ts: Timestamp, points: &[RadarPoint]) {
        let Some(radar) = self.cfg.radar else { return };
        let valid: Vec<RadarPoint> = points.iter().copied().filter(radar_point_is_valid).collect();
        self.stats.invalid_radar_points += (points.len() - valid.len()) as u64;
        let clusters = cluster_points(&valid, radar.dbscan_eps_m, radar.dbscan_min_points);
        self.on_radar_clusters(ts, &clusters);
    }

    fn on_radar_clusters(&mut self, ts: Timestamp, clusters: &[RadarCluster]) {
        let Some(radar) = self.cfg.radar else { return };
        self.stats.radar_clusters += clusters.len() as u64;
        match self.method {
            Method::Infraloc => self.radar_infraloc(ts, clusters),
            Method::Thesis => self.radar_thesis(ts, clusters, &radar),
        }
    }

    fn radar_infraloc(&mut self, ts: Timestamp, clusters: &[RadarCluster]) {
        let Some(radar) = self.cfg.radar else { return };
        let mount = mount_pose(&radar.mount);
        let v = self.est.mean[bicycle::V];
        let var_v = self.est.cov[(bicycle::V, bicycle::V)];
        let sig_az = radar.sigma_azimuth_deg.to_radians();
        let (sig_range, sig_range_rate) = radar.sigmas_at(v);
        // Doppler of a stationary reflector at azimuth az: rdot = -v cos(az + mount yaw). With a
        // known unambiguous interval, an aliased reading is unwrapped to the candidate nearest
        // that prediction before the velocity filter.
        let vmax = radar.max_unambiguous_speed_mps;
        let unwrapped: Vec<RadarCluster> = clusters
            .iter()
            .map(|c| {
                let mut c = *c;
                if vmax > 0.0 {
                    let expected = -v * (c.azimuth_rad + mount.yaw).cos();
                    let k = ((expected - c.range_rate_mps) / (2.0 * vmax)).round();
                    c.range_rate_mps += 2.0 * vmax * k;
                }
                c
            })
            .collect();
        // Velocity filter.
        let stationary: Vec<&RadarCluster> = unwrapped
            .iter()
            .filter(|c| {
                let a = c.azimuth_rad + mount.yaw;
                let expected = -v * a.cos();
                let var = sig_range_rate.powi(2)
                    + a.cos().powi(2) * var_v
                    + (v * a.sin() * sig_az).powi(2);
                let keep =
                    (c.range_rate_mps - expected).abs() <= radar.stationary_gate_sigma * var.sqrt();
                if !keep {
                    self.stats.radar_moving += 1;
                }
                keep
            })
            .collect();
        if stationary.is_empty() {
            return;
        }
        // Map-aided association: signs predicted inside the radar's field of view and range.
        let (rx, ry, ryaw) = self.sensor_position(&mount);
        let half_fov = 0.5 * radar.fov_deg.to_radians() + 3.0 * sig_az;
        let candidates: Vec<usize> = self
            .map
            .within(rx, ry, radar.max_range_m + 5.0)
            .filter(|(_, s)| {
                let b = wrap_angle((s.position.y() - ry).atan2(s.position.x() - rx) - ryaw);
                b.abs() <= half_fov
            })
            .map(|(i, _)| i)
            .collect();
        if candidates.is_empty() {
            self.stats.radar_unassociated += stationary.len() as u64;
            return;
        }
        let cov = Matrix::<3, 3>::from_diagonal(&Vector::<3>::new(
            sig_range.powi(2),
            sig_az.powi(2),
            sig_range_rate.powi(2),
        ));
        let window = radar.camera_confirm_window_s;
        let map_var = map_variance(&self.cfg);
        let (rx0, ry0) = (rx, ry);
        let model = |i: usize, map: &SignMap| {
            let p = map.signs()[i].position.to_array();
            RangeBearingRate { layout: LAYOUT, mount, landmark: Point2::new(p[0], p[1]), cov }
        };
        let z_of = |c: &RadarCluster| Vector::<3>::new(c.range_m, c.azimuth_rad, c.range_rate_mps);
        // The innovation of a measurement of sign `i`: through its offset state when the filter
        // carries it; otherwise its survey error (not yet correlated with anything) as extra
        // range and bearing noise, the same innovation covariance to first order.
        let innovation = |i: usize, z: &Vector<3>| match self.slot_of(i) {
            Some(k) => {
                let m = LandmarkOffset {
                    inner: model(i, &self.map),
                    layout: LAYOUT,
                    offset: offset_index(k),
                };
                ekf::innovation(&m, &self.est, z)
            }
            None => {
                let mut m = model(i, &self.map);
                let p = self.map.signs()[i].position.to_array();
                let d2 = ((p[0] - rx0).powi(2) + (p[1] - ry0).powi(2)).max(1.0);
                m.cov[(0, 0)] += map_var;
                m.cov[(1, 1)] += map_var / d2;
                ekf::innovation(&m, &self.est, z)
            }
        };
        let gate = self.gate3;
        let costs = CostMatrix::from_fn(candidates.len(), stationary.len(), |i, j| {
            match innovation(candidates[i], &z_of(stationary[j])) {
                Ok(inn) if inn.nis <= gate => {
                    // A sign the camera saw recently is the likelier source.
                    let confirmed =
                        self.camera_seen[candidates[i]].is_some_and(|t| ts.secs_since(t) <= window);
                    inn.nis + if confirmed { 0.0 } else { 2.0 }
                }
                _ => f64::INFINITY,
            }
        });
        let Ok(costs) = costs else {
            self.stats.filter_errors += 1;
            return;
        };
        let Ok(assignment) = gnn_assign(&costs, 0.5 * (gate + 2.0)) else {
            self.stats.filter_errors += 1;
            return;
        };
        let pairs: Vec<(usize, usize)> = assignment.pairs().collect();
        self.stats.radar_unassociated += (stationary.len() - pairs.len()) as u64;
        for (i, j) in pairs {
            let offset = self.sign_offset_index(candidates[i], ts);
            let m =
                LandmarkOffset { inner: model(candidates[i], &self.map), layout: LAYOUT, offset };
            if self.update(&m, &z_of(stationary[j]), gate).is_some() {
                self.stats.radar_fixes += 1;
            }
        }
    }

    fn radar_thesis(
        &mut self,
        ts: Timestamp,
        clusters: &[RadarCluster],
        radar: &crate::passive::config::RadarConfig,
    ) {
        let mount = mount_pose(&radar.mount);
        let v = self.est.mean[bicycle::V];
        // Velocity filter as printed: stationary objects have "exact velocities negative of the
        // vehicle", |rdot + v| < threshold (no cos(azimuth) term).
        let stationary: Vec<&RadarCluster> = clusters
            .iter()
            .filter(|c| {
                let keep = (c.range_rate_mps + v).abs() < radar.thesis_velocity_threshold_mps;
                if !keep {
                    self.stats.radar_moving += 1;
                }
                keep
            })
            .collect();
        let window = radar.camera_confirm_window_s;
        self.recent_camera.retain(|(t, ..)| ts.secs_since(*t) <= window);
        if stationary.is_empty() || self.recent_camera.is_empty() {
            self.stats.radar_unassociated += stationary.len() as u64;
            return;
        }
        // Nearest neighbour of each camera observation among the radar objects (Mahalanobis with
        // fixed spreads: 2 m in range, 3 degrees in bearing), gated at chi2(2).
        let (sr, sb) = (2.0f64, 3.0f64.to_radians());
        let observations: Vec<(usize, f64, f64)> =
            self.recent_camera.iter().map(|(_, i, r, b)| (*i, *r, *b)).collect();
        let (_, _, ryaw) = self.sensor_position(&mount);
        for (idx, r_cam, b_cam) in observations {
            let best = stationary
                .iter()
                .map(|c| {
                    let d2 = ((c.range_m - r_cam) / sr).powi(2)
                        + (wrap_angle(c.azimuth_rad - b_cam) / sb).powi(2);
                    (d2, *c)
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            if let Some((d2, c)) = best
                && d2 <= self.gate2
            {
                let p = self.map.signs()[idx].position.to_array();
                let z = self.thesis_position_fix(
                    &Point2::new(p[0], p[1]),
                    c.range_m,
                    c.azimuth_rad + ryaw,
                    &mount,
                );
                let s = PositionSensor::new(
                    bicycle::X,
                    bicycle::Y,
                    Matrix::<2, 2>::identity() * radar.thesis_sigma_m.powi(2),
                );
                if self.update(&s, &z, self.gate2).is_some() {
                    self.stats.radar_fixes += 1;
                }
            }
        }
    }
}

/// The state index of the east offset of sign-offset slot `k` (the north one follows).
const fn offset_index(k: usize) -> usize {
    FIRST_SIGN_OFFSET + 2 * k
}

/// The variance of a sign's surveyed position per horizontal axis, m^2 (`filter.map_sigma_m`,
/// at least [`MIN_MAP_SIGMA_M`]).
fn map_variance(cfg: &LocalizerConfig) -> f64 {
    cfg.filter.map_sigma_m.max(MIN_MAP_SIGMA_M).powi(2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::Point3;
    use crate::stream::{Facing, SignLandmark};

    fn localizer(signs: usize) -> Localizer {
        let cfg = LocalizerConfig::example();
        let origin = Geodetic::from_degrees(cfg.prior.lat_deg, cfg.prior.lon_deg, 100.0).unwrap();
        let map = SignMap::new(
            (0..signs)
                .map(|k| SignLandmark {
                    id: format!("c0de{k:02}"),
                    position: Point3::new(40.0 * k as f64, -4.0, 1.4),
                    code_width_m: 0.37,
                    code_height_m: 0.37,
                    facing: Facing::PerpendicularToRoad,
                    retroreflector: false,
                })
                .collect(),
        )
        .unwrap();
        Localizer::new(cfg, map, &LocalTangentPlane::new(origin), Method::Infraloc).unwrap()
    }

    #[test]
    fn a_new_sign_takes_the_least_recently_used_slot_afresh() {
        let mut loc = localizer(SIGN_SLOTS + 1);
        let at = Timestamp::from_secs_f64;
        let first: Vec<usize> =
            (0..SIGN_SLOTS).map(|s| loc.sign_offset_index(s, at(s as f64))).collect();
        // Distinct slots, and asking again returns the same one.
        let mut sorted = first.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), SIGN_SLOTS);
        assert_eq!(loc.sign_offset_index(1, at(10.0)), first[1]);
        // Give every slot a mean and correlations, as fusion would.
        for i in FIRST_SIGN_OFFSET..STATE_DIM {
            loc.est.mean[i] = 0.01;
            for j in 0..STATE_DIM {
                if i != j {
                    loc.est.cov[(i, j)] = 1e-6;
                    loc.est.cov[(j, i)] = 1e-6;
                }
            }
        }
        // Sign 0 was used longest ago: the new sign takes its slot, with the survey prior and no
        // correlation with anything; the others keep theirs.
        let k = loc.sign_offset_index(SIGN_SLOTS, at(11.0));
        assert_eq!(k, first[0]);
        let var = map_variance(&loc.cfg);
        for i in k..k + 2 {
            assert_eq!(loc.est.mean[i], 0.0);
            assert_eq!(loc.est.cov[(i, i)], var);
            for j in (0..STATE_DIM).filter(|&j| j != i) {
                assert_eq!((loc.est.cov[(i, j)], loc.est.cov[(j, i)]), (0.0, 0.0), "({i}, {j})");
            }
        }
        assert_eq!(loc.slot_of(0), None);
        assert_eq!(loc.sign_offset_index(1, at(12.0)), first[1]);
        assert_eq!(loc.est.mean[first[1]], 0.01);
        // Still a covariance.
        assert!(loc.est.cov.cholesky().is_some());
    }
}

//! Configuration of the passive localizer: plain serde data, unknown keys rejected, validated
//! once by [`LocalizerConfig::validate`]. Every key is documented in
//! `examples/config/passive.toml`; units are in the key names.

use serde::{Deserialize, Serialize};

use crate::config::{Check, Config};
use crate::error::Error;
use crate::frames::{Body, Frame, Pose3};
pub use crate::passive::integrity::IntegrityConfig;
pub use crate::passive::plausibility::PlausibilityConfig;

/// Which estimator runs the bicycle model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum FilterKind {
    /// Extended Kalman filter (default).
    #[default]
    Ekf,
    /// Unscented Kalman filter.
    Ukf,
}

/// Where the heading change between sign fixes comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum YawSource {
    /// The CAN steering-wheel angle through the steering ratio (the thesis' bicycle input).
    #[default]
    Steering,
    /// The IMU yaw rate, turned into the equivalent road-wheel angle by inverting the bicycle
    /// model (robust to steering offsets; the gyro bias is estimated while standing still).
    Gyro,
}

/// A sensor mount on the body (ISO 8855: x forward, y left, z up; yaw CCW), metres / degrees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct MountConfig {
    /// Forward offset from the centre of mass, m.
    pub x_m: f64,
    /// Leftward offset from the centre of mass, m (negative: right side).
    pub y_m: f64,
    /// Height above the centre of mass, m.
    #[serde(default)]
    pub z_m: f64,
    /// Boresight yaw relative to the body x axis, degrees CCW.
    #[serde(default)]
    pub yaw_deg: f64,
}

/// Vehicle geometry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleConfig {
    /// Centre of mass to front axle, m.
    pub lf_m: f64,
    /// Centre of mass to rear axle, m.
    pub lr_m: f64,
    /// Steering-wheel angle / road-wheel angle.
    pub steering_ratio: f64,
}

/// Filter tuning.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FilterConfig {
    /// EKF or UKF.
    pub kind: FilterKind,
    /// Heading source between fixes.
    pub yaw_source: YawSource,
    /// Input noise on the longitudinal acceleration, m/s^2 (1 sigma) of an input held over
    /// `max_step_s` (scaled by sqrt(max_step_s / dt) for shorter steps, so the accumulated
    /// noise does not depend on the frame rate).
    pub accel_sigma_mps2: f64,
    /// Input noise on the road-wheel angle, degrees (1 sigma), held over `max_step_s` like
    /// `accel_sigma_mps2`.
    pub steering_sigma_deg: f64,
    /// Additive Q floor per second, `[x m^2, y m^2, v (m/s)^2, yaw rad^2]`.
    pub q_floor: [f64; 4],
    /// Longest single prediction step, s (longer gaps are split); also the hold time the input
    /// sigmas refer to.
    pub max_step_s: f64,
    /// Reorder window for late measurements, s.
    pub reorder_window_s: f64,
    /// Estimate output rate, Hz (at most [`MAX_OUTPUT_RATE_HZ`]).
    pub output_rate_hz: f64,
    /// Gate probability for sign measurements (chi-square).
    pub gate_probability: f64,
    /// Consecutive gated-out sign fixes after which the filter re-initialises its position
    /// from the sign observation.
    pub reinit_after_rejections: u32,
    /// A sensor silent for longer than this is reported, s.
    pub silence_warning_s: f64,
    /// Horizontal uncertainty of the surveyed sign positions, m (1 sigma; RTK about 0.01 m):
    /// the prior of each sign's survey-offset state, `N(0, survey_sigma_m^2 I)` (values below
    /// 1 mm are raised to 1 mm to keep the state well conditioned).
    pub survey_sigma_m: f64,
}

impl Default for FilterConfig {
    fn default() -> Self {
        Self {
            kind: FilterKind::Ekf,
            yaw_source: YawSource::Steering,
            accel_sigma_mps2: 0.5,
            steering_sigma_deg: 0.3,
            q_floor: [1e-4, 1e-4, 1e-4, 1e-6],
            max_step_s: 0.05,
            reorder_window_s: 0.2,
            output_rate_hz: 10.0,
            gate_probability: 0.999,
            reinit_after_rejections: 3,
            silence_warning_s: 10.0,
            survey_sigma_m: 0.02,
        }
    }
}

/// The prior the localizer starts from (e.g. the last GNSS fix before the outage). Without a
/// position (`lat_deg` / `lon_deg` absent, the default) the localizer starts cold from the signs
/// ([`crate::passive::acquire`]); with a position but no `yaw_deg`, the heading is found the
/// same way. The sigmas are also those of a prior given on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PriorConfig {
    /// Latitude, degrees (WGS84); absent: no position prior.
    pub lat_deg: Option<f64>,
    /// Longitude, degrees (WGS84); given with `lat_deg`.
    pub lon_deg: Option<f64>,
    /// Yaw, degrees CCW from East (not a compass heading); absent: the heading is open.
    pub yaw_deg: Option<f64>,
    /// Speed, m/s.
    pub speed_mps: f64,
    /// Horizontal position sigma, m.
    pub position_sigma_m: f64,
    /// Yaw sigma, degrees.
    pub yaw_sigma_deg: f64,
    /// Speed sigma, m/s.
    pub speed_sigma_mps: f64,
}

impl Default for PriorConfig {
    /// No pose; the sigmas of a GNSS fix before the outage (3 m: a consumer receiver's CEP
    /// under trees; 3 degrees: its course over ground at town speeds; 0.5 m/s).
    fn default() -> Self {
        Self {
            lat_deg: None,
            lon_deg: None,
            yaw_deg: None,
            speed_mps: 0.0,
            position_sigma_m: 3.0,
            yaw_sigma_deg: 3.0,
            speed_sigma_mps: 0.5,
        }
    }
}

impl PriorConfig {
    /// The prior position `(lat, lon)`, degrees, when one is given.
    pub fn position_deg(&self) -> Option<(f64, f64)> {
        self.lat_deg.zip(self.lon_deg)
    }
}

/// The IR sign camera.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SignCameraConfig {
    /// Mount on the body.
    pub mount: MountConfig,
    /// Image width, px.
    pub image_width_px: f64,
    /// Image height, px.
    pub image_height_px: f64,
    /// Horizontal field of view, degrees (gives fx = W / 2 / tan(fov / 2) when `fx_px` is 0).
    pub hfov_deg: f64,
    /// Focal length in pixels; 0 = derive from `hfov_deg`.
    #[serde(default)]
    pub fx_px: f64,
    /// Principal point u, px; 0 = image centre.
    #[serde(default)]
    pub cx_px: f64,
    /// Principal point v, px; 0 = image centre (square pixels: fy = fx).
    #[serde(default)]
    pub cy_px: f64,
    /// The lens's calibrated Brown-Conrady distortion `[k1, k2, p1, p2, k3]` (OpenCV's order
    /// and formula, [`crate::models::camera::Distortion`]); the box edges are undistorted
    /// before they are used ([`crate::passive::frontend::undistort_box`]). Default zeros (a
    /// pinhole).
    #[serde(default)]
    pub dist: [f64; 5],
    /// Box-edge noise, px (1 sigma).
    pub edge_sigma_px: f64,
    /// Boxes closer than this to the image border are dropped (cut boxes lie), px.
    #[serde(default = "default_border")]
    pub border_margin_px: f64,
    /// Uncertainty of the sign's facing direction, degrees (foreshortening model error).
    #[serde(default = "default_normal_sigma")]
    pub sign_normal_sigma_deg: f64,
    /// Thesis method only: constant position sigma of a camera fix, m.
    #[serde(default = "default_thesis_camera_sigma")]
    pub thesis_sigma_m: f64,
}

fn default_border() -> f64 {
    2.0
}
fn default_normal_sigma() -> f64 {
    3.0
}
fn default_thesis_camera_sigma() -> f64 {
    0.5
}

impl RadarConfig {
    /// Range and radial-velocity sigmas (m, m/s) at the vehicle speed `speed_mps`:
    /// `sigma + per_mps |v|` for each.
    ///
    /// ```
    /// use infraloc_core::passive::LocalizerConfig;
    /// let mut radar = LocalizerConfig::example().radar.unwrap();
    /// radar.range_sigma_m = 0.10;
    /// radar.range_sigma_per_mps = 0.003;
    /// radar.range_rate_sigma_mps = 0.1;
    /// radar.range_rate_sigma_per_mps = 0.02;
    /// let (r, rr) = radar.sigmas_at(-10.0); // reversing at 10 m/s
    /// assert!((r - 0.13).abs() < 1e-12 && (rr - 0.3).abs() < 1e-12);
    /// ```
    pub fn sigmas_at(&self, speed_mps: f64) -> (f64, f64) {
        let v = speed_mps.abs();
        (
            self.range_sigma_m + self.range_sigma_per_mps * v,
            self.range_rate_sigma_mps + self.range_rate_sigma_per_mps * v,
        )
    }
}

impl SignCameraConfig {
    /// Focal length, px.
    pub fn fx(&self) -> f64 {
        if self.fx_px > 0.0 {
            self.fx_px
        } else {
            0.5 * self.image_width_px / (0.5 * self.hfov_deg.to_radians()).tan()
        }
    }
    /// Principal point u, px.
    pub fn cx(&self) -> f64 {
        if self.cx_px > 0.0 { self.cx_px } else { 0.5 * self.image_width_px }
    }
    /// Principal point v, px.
    pub fn cy(&self) -> f64 {
        if self.cy_px > 0.0 { self.cy_px } else { 0.5 * self.image_height_px }
    }
}

/// Largest magnitude of a distortion coefficient accepted in `sign_camera.dist` (as the
/// simulator's limit: beyond it the polynomial model does not describe a lens).
pub const MAX_DISTORTION_COEFFICIENT: f64 = 10.0;

/// Which radar output the localizer consumes (a radar may publish both).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum RadarInput {
    /// The on-chip tracker's object list (thesis 3.1.3).
    #[default]
    Objects,
    /// The raw point cloud, clustered here with DBSCAN.
    Points,
}

/// The mmWave radar.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RadarConfig {
    /// Mount on the body.
    pub mount: MountConfig,
    /// Which output to use: `objects` (default) or `points`; frames of the other kind are
    /// ignored.
    #[serde(default)]
    pub input: RadarInput,
    /// Full azimuth field of view, degrees.
    pub fov_deg: f64,
    /// Maximum range, m.
    pub max_range_m: f64,
    /// Range noise at standstill, m (1 sigma).
    pub range_sigma_m: f64,
    /// Growth of the range sigma with the vehicle's speed, m per m/s (thesis A.2: the
    /// detections spread more at 40 mph). Default 0.
    #[serde(default)]
    pub range_sigma_per_mps: f64,
    /// Azimuth noise, degrees (1 sigma).
    pub azimuth_sigma_deg: f64,
    /// Radial-velocity noise at standstill, m/s (1 sigma).
    pub range_rate_sigma_mps: f64,
    /// Growth of the radial-velocity sigma with the vehicle's speed, m/s per m/s (thesis A.3:
    /// the velocity error grows with speed). Default 0.
    #[serde(default)]
    pub range_rate_sigma_per_mps: f64,
    /// Maximum unambiguous radial speed of the chirp configuration, m/s (0 = unknown). The
    /// infraloc method unwraps aliased Doppler of stationary reflectors with it; the thesis
    /// method does not.
    #[serde(default)]
    pub max_unambiguous_speed_mps: f64,
    /// DBSCAN neighbourhood radius for raw points, m.
    #[serde(default = "default_eps")]
    pub dbscan_eps_m: f64,
    /// DBSCAN core-point threshold.
    #[serde(default = "default_min_points")]
    pub dbscan_min_points: usize,
    /// Stationarity gate: |rdot - rdot_stationary| below this many sigmas.
    #[serde(default = "default_stationary_gate")]
    pub stationary_gate_sigma: f64,
    /// A camera detection of a sign within this many seconds confirms its radar association.
    #[serde(default = "default_confirm")]
    pub camera_confirm_window_s: f64,
    /// Thesis method only: velocity-filter threshold |rdot + v|, m/s.
    #[serde(default = "default_thesis_vel")]
    pub thesis_velocity_threshold_mps: f64,
    /// Thesis method only: constant position sigma of a radar fix, m.
    #[serde(default = "default_thesis_radar_sigma")]
    pub thesis_sigma_m: f64,
    /// A radar return is associated with a sign the camera has not confirmed (within
    /// `camera_confirm_window_s`) only while the horizontal position sigma is below this, m:
    /// with a vaguer position a clutter return (a light pole metres from a sign) can pass the
    /// gate as the sign.
    #[serde(default = "default_max_unconfirmed_sigma")]
    pub max_unconfirmed_sigma_m: f64,
}

/// Default of `radar.max_unconfirmed_sigma_m`, m: above the dead-reckoned sigma with which the
/// car reaches the thesis road's first sign at 10 mph (5-8 m from a 3 m prior after 200 m: the
/// radar's unconfirmed returns of the signs are what brings it in), below the 9 m at which a
/// light pole's return was taken for a sign (issue 8).
fn default_max_unconfirmed_sigma() -> f64 {
    8.0
}

fn default_eps() -> f64 {
    1.0
}
fn default_min_points() -> usize {
    1
}
fn default_stationary_gate() -> f64 {
    3.0
}
fn default_confirm() -> f64 {
    0.5
}
fn default_thesis_vel() -> f64 {
    0.5
}
fn default_thesis_radar_sigma() -> f64 {
    0.2
}

/// CAN bus signals.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CanConfig {
    /// Wheel-speed noise, m/s (1 sigma).
    pub speed_sigma_mps: f64,
    /// Prior sigma of the wheel-speed scale factor (e.g. 0.01 = 1 %), which the filter
    /// estimates.
    #[serde(default)]
    pub speed_scale_sigma: f64,
    /// Random-walk density of the scale factor, 1/sqrt(s) (tyre temperature and pressure drift
    /// slowly). Default 1e-4.
    #[serde(default = "default_scale_walk")]
    pub speed_scale_walk_per_sqrt_s: f64,
}

/// The smallest speed floor `filter.q_floor[2]`, (m/s)^2 per s, accepted without an acceleration
/// input (see [`LocalizerConfig::validate`]).
pub const MIN_SPEED_FLOOR_WITHOUT_ACCEL: f64 = 0.1;

/// The largest `filter.output_rate_hz`, Hz: faster than any input the localizer has (CAN
/// 50-100 Hz, IMU 100-400 Hz), so rows beyond it would repeat the same prediction, and the
/// output of a 1 h drive stays within a few GB.
pub const MAX_OUTPUT_RATE_HZ: f64 = 1000.0;

fn default_scale_walk() -> f64 {
    1e-4
}

/// The IMU.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImuConfig {
    /// Use the forward accelerometer as the acceleration input.
    #[serde(default)]
    pub use_accel: bool,
    /// Gyro noise, rad/s (1 sigma).
    pub gyro_sigma_radps: f64,
}

/// How the road's track of the vehicle is fused (`road_tracks.fusion`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoadFusion {
    /// Covariance intersection (Julier and Uhlmann 1997): consistent whatever the unknown
    /// cross-covariance between the road's track and the vehicle's estimate (default).
    #[default]
    CovarianceIntersection,
    /// A plain Kalman update: right only when the road's track is independent of the vehicle's
    /// estimate (the pack never fused anything the vehicle sent).
    Independent,
}

/// The road's tracks of the vehicle (`[road_tracks]`; omit to ignore them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RoadTrackConfig {
    /// How a matched track is fused.
    pub fusion: RoadFusion,
    /// Chi-square gate probability of the self-match (2 or 4 degrees of freedom).
    pub gate_probability: f64,
    /// Consecutive pack frames a track must be the one plausible match before it is fused.
    pub confirm_frames: u32,
    /// The best match must be at least this many times as likely as the runner-up, else the
    /// frame is ambiguous and nothing is fused.
    pub min_likelihood_ratio: f64,
    /// Fuse the track's velocity as well as its position.
    pub use_velocity: bool,
    /// Also accept coasting (predicted-only) tracks.
    pub accept_coasting: bool,
    /// Body x of the point the road tracks (the box centre) ahead of the centre of mass, m.
    pub track_point_x_m: f64,
    /// A track without the vehicle's announced id is matched only while the vehicle's own
    /// horizontal position sigma is below this, m: with a vaguer position another road user in
    /// the next lane (3.66 m away) could pass the gate while the pack misses the vehicle.
    pub max_match_sigma_m: f64,
    /// The identity this vehicle announces (V2X); a track the pack tagged with it is the
    /// vehicle whatever the position sigma (still gated), a track tagged with another id never
    /// is. Absent: the vehicle announces nothing.
    pub own_id: Option<String>,
    /// Above `max_match_sigma_m`, match a track by its kinematic signature (speed and heading
    /// change over a window, [`crate::passive::road::SelfMatcher`]). Off by default: the
    /// vehicle cannot know whether the pack sees it, and a missed vehicle beside another road
    /// user with the same motion would take that one's track.
    pub kinematic_match: bool,
}

impl Default for RoadTrackConfig {
    fn default() -> Self {
        RoadTrackConfig {
            fusion: RoadFusion::CovarianceIntersection,
            gate_probability: 0.999,
            confirm_frames: 3,
            min_likelihood_ratio: 100.0,
            use_velocity: true,
            accept_coasting: false,
            track_point_x_m: 0.0,
            max_match_sigma_m: 1.0,
            own_id: None,
            kinematic_match: false,
        }
    }
}

/// Everything the passive localizer needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalizerConfig {
    /// Vehicle geometry.
    pub vehicle: VehicleConfig,
    /// Filter tuning.
    #[serde(default)]
    pub filter: FilterConfig,
    /// Starting prior (default: none, a cold start from the signs).
    #[serde(default)]
    pub prior: PriorConfig,
    /// Cold start and the radar association while the position is uncertain.
    #[serde(default)]
    pub acquisition: crate::passive::acquire::AcquisitionConfig,
    /// Sign camera (omit to run without).
    pub sign_camera: Option<SignCameraConfig>,
    /// Radar (omit to run without).
    pub radar: Option<RadarConfig>,
    /// CAN signals.
    pub can: CanConfig,
    /// IMU (omit to run without).
    pub imu: Option<ImuConfig>,
    /// The road's tracks of the vehicle (omit to ignore them).
    #[serde(default)]
    pub road_tracks: Option<RoadTrackConfig>,
    /// Status, protection level and consistency monitor.
    #[serde(default)]
    pub integrity: IntegrityConfig,
    /// Plausibility limits of the vehicle's own sensor values.
    #[serde(default)]
    pub plausibility: PlausibilityConfig,
    /// Online self-calibration of the mounts and the steering offset (`[self_calibration]`).
    #[serde(default)]
    pub self_calibration: crate::passive::selfcal::SelfCalibrationConfig,
}

impl MountConfig {
    /// The mount as the rigid transform `body_from_sensor` (level: the yaw about the body z
    /// axis, no roll or pitch). A yaw of 0 gives the exact identity rotation.
    ///
    /// ```
    /// use infraloc_core::frames::Radar;
    /// use infraloc_core::passive::config::MountConfig;
    /// let m = MountConfig { x_m: 1.25, y_m: -0.6, z_m: 0.85, yaw_deg: 0.0 };
    /// let body_from_radar = m.body_from_sensor::<Radar>();
    /// assert_eq!(body_from_radar.origin().to_array(), [1.25, -0.6, 0.85]);
    /// ```
    pub fn body_from_sensor<S: Frame>(&self) -> Pose3<Body, S> {
        Pose3::from_planar(self.x_m, self.y_m, self.z_m, self.yaw_deg.to_radians())
    }

    fn validate(&self, at: &Check) -> Result<(), Error> {
        let m = at.child("mount");
        m.finite("x_m", self.x_m)?;
        m.finite("y_m", self.y_m)?;
        m.finite("z_m", self.z_m)?;
        m.finite("yaw_deg", self.yaw_deg)
    }
}

impl Config for LocalizerConfig {
    const RENAMED: &'static [(&'static str, &'static str)] = &[
        ("filter.sigma_accel_mps2", "filter.accel_sigma_mps2"),
        ("filter.sigma_steering_deg", "filter.steering_sigma_deg"),
        ("filter.map_sigma_m", "filter.survey_sigma_m"),
        ("prior.sigma_pos_m", "prior.position_sigma_m"),
        ("prior.sigma_yaw_deg", "prior.yaw_sigma_deg"),
        ("prior.sigma_speed_mps", "prior.speed_sigma_mps"),
        ("sign_camera.sigma_px", "sign_camera.edge_sigma_px"),
        ("radar.sigma_range_m", "radar.range_sigma_m"),
        ("radar.sigma_range_per_mps", "radar.range_sigma_per_mps"),
        ("radar.sigma_azimuth_deg", "radar.azimuth_sigma_deg"),
        ("radar.sigma_range_rate_mps", "radar.range_rate_sigma_mps"),
        ("radar.sigma_range_rate_per_mps", "radar.range_rate_sigma_per_mps"),
        ("can.sigma_speed_mps", "can.speed_sigma_mps"),
        ("imu.sigma_gyro_radps", "imu.gyro_sigma_radps"),
    ];

    fn validate(&self) -> Result<(), Error> {
        LocalizerConfig::validate(self)
    }
}

impl LocalizerConfig {
    /// Checks every value once; the first problem is returned naming its key. (Files are best
    /// read with [`crate::config::load`], which also refuses renamed and unknown keys.)
    ///
    /// ```
    /// let mut cfg = infraloc_core::passive::config::LocalizerConfig::example();
    /// assert!(cfg.validate().is_ok());
    /// cfg.vehicle.lr_m = -1.0;
    /// let err = cfg.validate().unwrap_err();
    /// assert!(matches!(err, infraloc_core::Error::Config { ref key, .. } if key == "vehicle.lr_m"));
    /// ```
    pub fn validate(&self) -> Result<(), Error> {
        let v = Check::at("vehicle");
        v.positive("lf_m", self.vehicle.lf_m)?;
        v.positive("lr_m", self.vehicle.lr_m)?;
        v.positive("steering_ratio", self.vehicle.steering_ratio)?;
        let f = &self.filter;
        let fc = Check::at("filter");
        fc.non_negative("accel_sigma_mps2", f.accel_sigma_mps2)?;
        fc.non_negative("steering_sigma_deg", f.steering_sigma_deg)?;
        for (i, q) in f.q_floor.iter().enumerate() {
            fc.non_negative(&format!("q_floor[{i}]"), *q)?;
        }
        fc.positive("max_step_s", f.max_step_s)?;
        fc.non_negative("reorder_window_s", f.reorder_window_s)?;
        fc.in_left_open_range("output_rate_hz", f.output_rate_hz, 0.0, MAX_OUTPUT_RATE_HZ)?;
        fc.in_open_range("gate_probability", f.gate_probability, 0.0, 1.0)?;
        fc.positive("silence_warning_s", f.silence_warning_s)?;
        fc.non_negative("survey_sigma_m", f.survey_sigma_m)?;
        // Without an acceleration input the held input is 0, and the speed follows the car's
        // accelerations only through the speed floor: too small a floor makes the filter lag
        // every acceleration, explain the lag with the wheel-speed scale and diverge (tens of
        // metres on passive-30mph at 1e-2), which must not pass silently.
        let accel_input = self.imu.is_some_and(|i| i.use_accel);
        if !accel_input && f.q_floor[2] < MIN_SPEED_FLOOR_WITHOUT_ACCEL {
            return Err(fc.fail(
                "q_floor[2]",
                format!(
                    "{} (m/s)^2 per s is too small without an acceleration input (imu.use_accel \
                     = false or no [imu]): the speed would lag every acceleration; use at least \
                     {MIN_SPEED_FLOOR_WITHOUT_ACCEL} (about 1 for a car driven normally), or \
                     set imu.use_accel = true",
                    f.q_floor[2]
                ),
            ));
        }
        let p = &self.prior;
        let pc = Check::at("prior");
        if p.lat_deg.is_some() != p.lon_deg.is_some() {
            return Err(pc.fail("lat_deg", "give both lat_deg and lon_deg, or neither"));
        }
        if let Some((lat, lon)) = p.position_deg() {
            pc.in_range("lat_deg", lat, -90.0, 90.0)?;
            pc.in_range("lon_deg", lon, -180.0, 180.0)?;
        }
        if let Some(yaw) = p.yaw_deg {
            pc.finite("yaw_deg", yaw)?;
        }
        pc.finite("speed_mps", p.speed_mps)?;
        pc.positive("position_sigma_m", p.position_sigma_m)?;
        pc.positive("yaw_sigma_deg", p.yaw_sigma_deg)?;
        pc.positive("speed_sigma_mps", p.speed_sigma_mps)?;
        if let Some(r) = &self.road_tracks {
            let rc = Check::at("road_tracks");
            rc.in_open_range("gate_probability", r.gate_probability, 0.0, 1.0)?;
            rc.at_least("confirm_frames", r.confirm_frames as usize, 1)?;
            rc.in_range("min_likelihood_ratio", r.min_likelihood_ratio, 1.0, f64::MAX)?;
            rc.finite("track_point_x_m", r.track_point_x_m)?;
            rc.positive("max_match_sigma_m", r.max_match_sigma_m)?;
        }
        if let Some(c) = &self.sign_camera {
            let cc = Check::at("sign_camera");
            c.mount.validate(&cc)?;
            cc.positive("image_width_px", c.image_width_px)?;
            cc.positive("image_height_px", c.image_height_px)?;
            cc.in_open_range("hfov_deg", c.hfov_deg, 0.0, 180.0)?;
            cc.non_negative("fx_px", c.fx_px)?;
            cc.non_negative("cx_px", c.cx_px)?;
            cc.non_negative("cy_px", c.cy_px)?;
            for (i, d) in c.dist.iter().enumerate() {
                cc.in_range(
                    &format!("dist[{i}]"),
                    *d,
                    -MAX_DISTORTION_COEFFICIENT,
                    MAX_DISTORTION_COEFFICIENT,
                )?;
            }
            cc.positive("edge_sigma_px", c.edge_sigma_px)?;
            cc.non_negative("border_margin_px", c.border_margin_px)?;
            cc.non_negative("sign_normal_sigma_deg", c.sign_normal_sigma_deg)?;
            cc.positive("thesis_sigma_m", c.thesis_sigma_m)?;
        }
        if let Some(r) = &self.radar {
            let rc = Check::at("radar");
            r.mount.validate(&rc)?;
            rc.in_left_open_range("fov_deg", r.fov_deg, 0.0, 360.0)?;
            rc.positive("max_range_m", r.max_range_m)?;
            rc.positive("range_sigma_m", r.range_sigma_m)?;
            rc.positive("azimuth_sigma_deg", r.azimuth_sigma_deg)?;
            rc.positive("range_rate_sigma_mps", r.range_rate_sigma_mps)?;
            rc.non_negative("range_sigma_per_mps", r.range_sigma_per_mps)?;
            rc.non_negative("range_rate_sigma_per_mps", r.range_rate_sigma_per_mps)?;
            rc.non_negative("max_unambiguous_speed_mps", r.max_unambiguous_speed_mps)?;
            rc.positive("dbscan_eps_m", r.dbscan_eps_m)?;
            rc.at_least("dbscan_min_points", r.dbscan_min_points, 1)?;
            rc.positive("stationary_gate_sigma", r.stationary_gate_sigma)?;
            rc.non_negative("camera_confirm_window_s", r.camera_confirm_window_s)?;
            rc.positive("thesis_velocity_threshold_mps", r.thesis_velocity_threshold_mps)?;
            rc.positive("thesis_sigma_m", r.thesis_sigma_m)?;
            rc.positive("max_unconfirmed_sigma_m", r.max_unconfirmed_sigma_m)?;
        }
        let can = Check::at("can");
        can.positive("speed_sigma_mps", self.can.speed_sigma_mps)?;
        can.non_negative("speed_scale_sigma", self.can.speed_scale_sigma)?;
        can.non_negative("speed_scale_walk_per_sqrt_s", self.can.speed_scale_walk_per_sqrt_s)?;
        if let Some(i) = &self.imu {
            Check::at("imu").positive("gyro_sigma_radps", i.gyro_sigma_radps)?;
        }
        self.integrity.validate()?;
        self.self_calibration.validate()?;
        self.acquisition.validate()?;
        self.plausibility.validate()
    }

    /// A complete example configuration: a Lincoln MKZ-like car with the sensors on the front
    /// right of the roof, the accelerometer not used as an input (hence the large speed floor
    /// `filter.q_floor[2]`). `examples/config/passive.toml` is the tuned one the demo uses.
    pub fn example() -> Self {
        let roof = MountConfig { x_m: 1.2, y_m: -0.5, z_m: 0.9, yaw_deg: 0.0 };
        LocalizerConfig {
            vehicle: VehicleConfig { lf_m: 1.2, lr_m: 1.65, steering_ratio: 14.8 },
            // No acceleration input (use_accel = false below): the speed floor carries the
            // car's accelerations.
            filter: FilterConfig { q_floor: [1e-4, 1e-4, 1.0, 1e-6], ..FilterConfig::default() },
            prior: PriorConfig {
                lat_deg: Some(30.6185),
                lon_deg: Some(-96.3365),
                yaw_deg: Some(0.0),
                speed_mps: 0.0,
                position_sigma_m: 5.0,
                yaw_sigma_deg: 5.0,
                speed_sigma_mps: 0.5,
            },
            sign_camera: Some(SignCameraConfig {
                mount: roof,
                image_width_px: 1280.0,
                image_height_px: 1024.0,
                hfov_deg: 60.0,
                fx_px: 0.0,
                cx_px: 0.0,
                cy_px: 0.0,
                dist: [0.0; 5],
                edge_sigma_px: 1.0,
                border_margin_px: 2.0,
                sign_normal_sigma_deg: 3.0,
                thesis_sigma_m: 0.5,
            }),
            radar: Some(RadarConfig {
                mount: MountConfig { x_m: 1.25, y_m: -0.6, z_m: 0.85, yaw_deg: 0.0 },
                input: RadarInput::Objects,
                fov_deg: 120.0,
                max_unambiguous_speed_mps: 0.0,
                max_range_m: 80.0,
                range_sigma_m: 0.1,
                range_sigma_per_mps: 0.0,
                azimuth_sigma_deg: 1.0,
                range_rate_sigma_mps: 0.1,
                range_rate_sigma_per_mps: 0.0,
                dbscan_eps_m: 1.0,
                dbscan_min_points: 1,
                stationary_gate_sigma: 3.0,
                camera_confirm_window_s: 0.5,
                thesis_velocity_threshold_mps: 0.5,
                thesis_sigma_m: 0.2,
                max_unconfirmed_sigma_m: default_max_unconfirmed_sigma(),
            }),
            can: CanConfig {
                speed_sigma_mps: 0.05,
                speed_scale_sigma: 0.01,
                speed_scale_walk_per_sqrt_s: default_scale_walk(),
            },
            imu: Some(ImuConfig { use_accel: false, gyro_sigma_radps: 0.01 }),
            road_tracks: None,
            integrity: IntegrityConfig::default(),
            acquisition: Default::default(),
            plausibility: PlausibilityConfig::default(),
            self_calibration: Default::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn without_an_acceleration_input_a_tiny_speed_floor_is_refused() {
        let mut cfg = LocalizerConfig::example();
        assert!(cfg.validate().is_ok());
        cfg.filter.q_floor[2] = 1e-5;
        let Err(Error::Config { key, message }) = cfg.validate() else {
            panic!("a 1e-5 speed floor without an accelerometer input was accepted")
        };
        assert_eq!(key, "filter.q_floor[2]");
        assert!(message.contains("use_accel"), "{message}");
        // With the accelerometer as the input the same floor is fine; so is no IMU with a
        // large floor.
        cfg.imu = Some(ImuConfig { use_accel: true, gyro_sigma_radps: 0.01 });
        assert!(cfg.validate().is_ok());
        cfg.imu = None;
        assert!(cfg.validate().is_err());
        cfg.filter.q_floor[2] = 1.0;
        assert!(cfg.validate().is_ok());
    }

    #[test]
    fn an_old_key_spelling_is_refused_naming_the_new_key() {
        let text = toml::to_string(&LocalizerConfig::example()).unwrap();
        let ok: LocalizerConfig = crate::config::load(&text).unwrap();
        assert_eq!(ok, LocalizerConfig::example());
        for (old, new) in <LocalizerConfig as Config>::RENAMED {
            let (section, old_key) = old.split_once('.').unwrap();
            let new_key = new.split_once('.').unwrap().1;
            let needle = format!("{new_key} = ");
            // Spell the key the old way inside its own section.
            let start = text.find(&format!("[{section}]\n")).unwrap();
            let at = start + text[start..].find(&needle).unwrap();
            let old_text = format!("{}{old_key} = {}", &text[..at], &text[at + needle.len()..]);
            let Err(Error::Config { key, message }) =
                crate::config::load::<LocalizerConfig>(&old_text)
            else {
                panic!("the old spelling `{old}` was accepted")
            };
            assert_eq!(key, *old);
            assert!(message.contains(new), "{old}: {message}");
        }
    }
}

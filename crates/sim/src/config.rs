//! The scenario file format: serde types for the TOML, their defaults and their validation.
//!
//! Every key carries its unit as a suffix (`_m`, `_deg`, `_mps`, `_mph`, `_mps2`, `_hz`, `_px`,
//! `_s`, `_db`, `_dbsm`, `_radps`); unknown keys are errors. The field documentation below is
//! the reference of every key; `crates/sim/scenarios/README.md` shows them in a commented file.
//!
//! Conventions (DESIGN.md 2): ENU world frame; stations `s_m` along the road reference line from
//! its start at the ENU origin; lateral offsets `offset_m` positive to the **left** of the
//! direction of travel; body frame x forward, y left, z up at the centre of mass; mount yaws
//! counter-clockwise (left) positive. Heights are above the ground (the ENU z = 0 plane).

use serde::{Deserialize, Serialize};

use crate::error::SimError;

/// 1 mph in m/s (exact: 1609.344 m / 3600 s).
pub const MPH: f64 = 0.447_04;

// ---------------------------------------------------------------------------------------------
// Top level
// ---------------------------------------------------------------------------------------------

/// A whole scenario file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct ScenarioConfig {
    /// Short name of the scenario (written into the log info). Default: empty.
    #[serde(default)]
    pub name: String,
    /// Free text. Default: empty.
    #[serde(default)]
    pub description: String,
    /// Seed of every random draw; same scenario + seed gives bit-identical output. Default 0.
    #[serde(default)]
    pub seed: u64,
    /// Optional cap on the simulated time, s. Without it the run ends when the vehicle's track
    /// ends (reaches `vehicle.track.end_s_m`, or stops there when `decel_mps2` is set). Required
    /// when the cruise speed is 0.
    #[serde(default)]
    pub duration_s: Option<f64>,
    /// Rate of the ground-truth output, Hz. Default 100.
    #[serde(default = "d_truth_rate")]
    pub truth_rate_hz: f64,
    /// The WGS84 origin of the local ENU frame (the road starts there).
    pub origin: OriginConfig,
    /// The road geometry.
    pub road: RoadConfig,
    /// The coded signs. Default: none.
    #[serde(default)]
    pub signs: SignsConfig,
    /// The ego vehicle and its track.
    pub vehicle: VehicleConfig,
    /// The sensors on the ego vehicle. A sensor whose section is absent is not simulated.
    #[serde(default)]
    pub sensors: SensorsConfig,
    /// Stationary radar clutter (poles, guard-rail posts, parked objects). Default: none.
    #[serde(default)]
    pub clutter: ClutterConfig,
    /// Other vehicles (seen by the radar only). Default: none.
    #[serde(default)]
    pub traffic: Vec<TrafficConfig>,
}

fn d_truth_rate() -> f64 {
    100.0
}

/// `[origin]`: WGS84 origin of the local ENU tangent plane.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct OriginConfig {
    /// Geodetic latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees (east positive).
    pub lon_deg: f64,
    /// Height above the WGS84 ellipsoid, m (of the ground at the origin).
    pub height_m: f64,
}

// ---------------------------------------------------------------------------------------------
// Road
// ---------------------------------------------------------------------------------------------

/// `[road]`: a carriageway of `lanes` lanes, all in the direction of travel, along a reference
/// line (the carriageway's centre line) made of straight and circular segments. The line starts
/// at the ENU origin; stations before 0 and after the last segment extend it straight.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct RoadConfig {
    /// Number of lanes (numbered from the right: lane 1 is the rightmost). Default 2.
    #[serde(default = "d_lanes")]
    pub lanes: u32,
    /// Lane width, m. Default 3.66 (12 ft, thesis 3.2).
    #[serde(default = "d_lane_width")]
    pub lane_width_m: f64,
    /// Compass heading of the road at its start, degrees clockwise from North. Default 90 (East).
    #[serde(default = "d_heading")]
    pub start_heading_deg: f64,
    /// The segments, in order (`[[road.segments]]`, each with a `kind`).
    pub segments: Vec<SegmentConfig>,
}

fn d_lanes() -> u32 {
    2
}
fn d_lane_width() -> f64 {
    3.66
}
fn d_heading() -> f64 {
    90.0
}

/// One road segment: `kind = "straight"` or `kind = "arc"`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
#[non_exhaustive]
pub enum SegmentConfig {
    /// A straight segment.
    Straight {
        /// Length along the reference line, m.
        length_m: f64,
    },
    /// A circular arc.
    Arc {
        /// Length along the reference line, m.
        length_m: f64,
        /// Radius of the reference line, m.
        radius_m: f64,
        /// Which way it turns.
        direction: TurnDirection,
    },
}

/// Direction of an arc.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TurnDirection {
    /// Counter-clockwise seen from above.
    Left,
    /// Clockwise seen from above.
    Right,
}

// ---------------------------------------------------------------------------------------------
// Signs
// ---------------------------------------------------------------------------------------------

/// `[signs]`: generated rows and/or listed signs (both may be present), and their radar
/// cross-section model.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct SignsConfig {
    /// 1-sigma horizontal error of the surveyed sign positions written to the map (the truth is
    /// exact), m. Default 0.
    #[serde(default)]
    pub survey_sigma_m: f64,
    /// A row of evenly spaced identical signs (`[signs.generated]`).
    #[serde(default)]
    pub generated: Option<GeneratedSigns>,
    /// Individually listed signs (`[[signs.list]]`).
    #[serde(default)]
    pub list: Vec<ListedSign>,
    /// Radar cross-section of the signs (`[signs.rcs]`).
    #[serde(default)]
    pub rcs: SignRcsConfig,
}

/// Which way a sign faces (the yaw of its normal).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Facing {
    /// `"perpendicular"`: perpendicular to the road, facing oncoming (approaching) traffic: the
    /// normal points against the direction of travel. The map says "perpendicular" (no yaw).
    #[default]
    Perpendicular,
    /// `{ yaw_deg = .. }`: the normal's ENU yaw, degrees counter-clockwise from East. The map
    /// carries this yaw.
    YawDeg(f64),
    /// `{ rotated_deg = .. }`: perpendicular, then rotated counter-clockwise by this many degrees
    /// (to test incidence angles). The map carries the resulting yaw.
    RotatedDeg(f64),
}

/// `[signs.generated]`: `count` signs `spacing_m` apart from station `first_s_m`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct GeneratedSigns {
    /// Number of signs.
    pub count: u32,
    /// Station of the first sign's code centre, m.
    pub first_s_m: f64,
    /// Distance between consecutive signs along the road, m.
    pub spacing_m: f64,
    /// Lateral offset of the code centre from the road reference line, m, left positive
    /// (negative = right of the road).
    pub offset_m: f64,
    /// Height of the sign's top edge above the ground, m; the code fills the top of the sign,
    /// so its centre is `code_height_m / 2` lower.
    pub top_height_m: f64,
    /// Code width, m.
    pub code_width_m: f64,
    /// Code height, m.
    pub code_height_m: f64,
    /// Which way the signs face. Default `"perpendicular"`.
    #[serde(default)]
    pub facing: Facing,
    /// 1-sigma installation yaw error of each sign (truth only; the map keeps the nominal
    /// facing), degrees. Default 0.
    #[serde(default)]
    pub facing_error_deg: f64,
    /// Whether the signs carry a trihedral radar retro-reflector. Default false.
    #[serde(default)]
    pub retroreflector: bool,
    /// Lower-case hex prefix of the generated ids; sign i (from 0) gets
    /// `format!("{prefix}{:04x}", i + 1)`. Default `"5c"`.
    #[serde(default = "d_id_prefix")]
    pub id_prefix: String,
}

fn d_id_prefix() -> String {
    "5c".to_string()
}

/// One `[[signs.list]]` entry.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct ListedSign {
    /// The code id, lower-case hex.
    pub id: String,
    /// Station of the code centre, m.
    pub s_m: f64,
    /// Lateral offset of the code centre, m, left positive.
    pub offset_m: f64,
    /// Height of the code centre above the ground, m.
    pub center_height_m: f64,
    /// Code width, m.
    pub code_width_m: f64,
    /// Code height, m.
    pub code_height_m: f64,
    /// Which way the sign faces. Default `"perpendicular"`.
    #[serde(default)]
    pub facing: Facing,
    /// Whether it carries a trihedral radar retro-reflector. Default false.
    #[serde(default)]
    pub retroreflector: bool,
    /// Whether the sign is in the map (sign database). `false` makes a real, readable sign that
    /// the map does not know (robustness tests). Default true.
    #[serde(default = "d_true")]
    pub in_map: bool,
}

fn d_true() -> bool {
    true
}

/// `[signs.rcs]`: radar cross-section of a sign versus incidence angle (the angle between the
/// sign's normal and the direction to the radar).
///
/// Flat plate (thesis A.3: "good retro-reflective properties at incident angles under about
/// 10 degrees, degrades drastically past that"): a phenomenological steep fall-off,
/// `rcs(θ) = plate_peak_dbsm - plate_depth_db / (1 + exp(-(|θ| - plate_edge_deg) /
/// plate_edge_width_deg))`. Trihedral retro-reflector: `retro_peak_dbsm - 3 (θ / retro_3db_deg)^2`
/// dB, added (in m^2) to the plate's. Behind the sign (|θ| >= 90 deg) the RCS is the plate's
/// floor.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct SignRcsConfig {
    /// Flat-plate RCS at normal incidence, dBsm. Default 15.
    #[serde(default = "d_plate_peak")]
    pub plate_peak_dbsm: f64,
    /// Incidence angle at which the plate has lost half of `plate_depth_db`, degrees. Default 12.
    #[serde(default = "d_plate_edge")]
    pub plate_edge_deg: f64,
    /// Width of the fall-off, degrees. Default 1.5.
    #[serde(default = "d_plate_edge_width")]
    pub plate_edge_width_deg: f64,
    /// Total fall-off from the peak to the floor, dB. Default 60.
    #[serde(default = "d_plate_depth")]
    pub plate_depth_db: f64,
    /// Retro-reflector RCS on its axis, dBsm. Default 6.5 (2.5 in trihedral at 77 GHz).
    #[serde(default = "d_retro_peak")]
    pub retro_peak_dbsm: f64,
    /// Incidence angle at which the retro-reflector is 3 dB down, degrees. Default 25.
    #[serde(default = "d_retro_3db")]
    pub retro_3db_deg: f64,
}

fn d_plate_peak() -> f64 {
    15.0
}
fn d_plate_edge() -> f64 {
    12.0
}
fn d_plate_edge_width() -> f64 {
    1.5
}
fn d_plate_depth() -> f64 {
    60.0
}
fn d_retro_peak() -> f64 {
    6.5
}
fn d_retro_3db() -> f64 {
    25.0
}

impl Default for SignRcsConfig {
    fn default() -> Self {
        Self {
            plate_peak_dbsm: d_plate_peak(),
            plate_edge_deg: d_plate_edge(),
            plate_edge_width_deg: d_plate_edge_width(),
            plate_depth_db: d_plate_depth(),
            retro_peak_dbsm: d_retro_peak(),
            retro_3db_deg: d_retro_3db(),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Vehicle
// ---------------------------------------------------------------------------------------------

/// `[vehicle]`: the true vehicle (kinematic bicycle) and its track.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct VehicleConfig {
    /// Centre of mass to front axle, m. Default 1.20 (Lincoln MKZ, 2.85 m wheelbase).
    #[serde(default = "d_lf")]
    pub lf_m: f64,
    /// Centre of mass to rear axle, m. Default 1.65.
    #[serde(default = "d_lr")]
    pub lr_m: f64,
    /// Height of the centre of mass (the body-frame origin) above the ground, m. Default 0.55.
    #[serde(default = "d_cg_height")]
    pub cg_height_m: f64,
    /// Steering-wheel angle / road-wheel angle. Default 14.8.
    #[serde(default = "d_steering_ratio")]
    pub steering_ratio: f64,
    /// Road-wheel angle limit, degrees. Default 30.
    #[serde(default = "d_max_steer")]
    pub max_steer_deg: f64,
    /// The track (`[vehicle.track]`).
    pub track: TrackConfig,
}

fn d_lf() -> f64 {
    1.20
}
fn d_lr() -> f64 {
    1.65
}
fn d_cg_height() -> f64 {
    0.55
}
fn d_steering_ratio() -> f64 {
    14.8
}
fn d_max_steer() -> f64 {
    30.0
}

/// `[vehicle.track]`: start at rest at a station in a lane, wait, accelerate to the cruise speed,
/// cruise (with optional lane changes), end at a station. The vehicle follows the (blended) lane
/// centre with a pure-pursuit controller on its centre of mass and a first-order steering
/// actuator; the truth is the integrated kinematic bicycle.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct TrackConfig {
    /// Start station of the centre of mass, m. Default 0.
    #[serde(default)]
    pub start_s_m: f64,
    /// Start lane (1 = rightmost). Default 1.
    #[serde(default = "d_lane")]
    pub start_lane: u32,
    /// Time at rest before moving off, s. Default 2.
    #[serde(default = "d_start_delay")]
    pub start_delay_s: f64,
    /// Acceleration from rest to the cruise speed, m/s^2. Default 2.
    #[serde(default = "d_accel")]
    pub accel_mps2: f64,
    /// Cruise speed, mph (give exactly one of `cruise_speed_mph` / `cruise_speed_mps`).
    #[serde(default)]
    pub cruise_speed_mph: Option<f64>,
    /// Cruise speed, m/s.
    #[serde(default)]
    pub cruise_speed_mps: Option<f64>,
    /// End station, m: the run ends when the centre of mass passes it, or, with `decel_mps2`,
    /// the vehicle brakes to stop there.
    pub end_s_m: f64,
    /// Optional braking deceleration to stop at `end_s_m`, m/s^2 (positive); the run then goes
    /// on for 1 s at rest.
    #[serde(default)]
    pub decel_mps2: Option<f64>,
    /// Lane changes, in station order.
    #[serde(default)]
    pub lane_changes: Vec<LaneChangeConfig>,
    /// Pure-pursuit look-ahead: `max(lookahead_min_m, lookahead_time_s * v)`. Default 6 m.
    #[serde(default = "d_lookahead_min")]
    pub lookahead_min_m: f64,
    /// Pure-pursuit look-ahead time, s. Default 0.8.
    #[serde(default = "d_lookahead_time")]
    pub lookahead_time_s: f64,
    /// Steering actuator time constant, s. Default 0.1.
    #[serde(default = "d_steer_tau")]
    pub steer_time_constant_s: f64,
}

fn d_lane() -> u32 {
    1
}
fn d_start_delay() -> f64 {
    2.0
}
fn d_accel() -> f64 {
    2.0
}
fn d_lookahead_min() -> f64 {
    6.0
}
fn d_lookahead_time() -> f64 {
    0.8
}
fn d_steer_tau() -> f64 {
    0.1
}

/// One `lane_changes` entry: from station `at_s_m` the target lateral offset blends (quintic
/// smoothstep) to the centre of `to_lane` over `duration_s * cruise speed` metres of road.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct LaneChangeConfig {
    /// Station where the manoeuvre starts, m.
    pub at_s_m: f64,
    /// Target lane (1 = rightmost).
    pub to_lane: u32,
    /// Duration at cruise speed, s.
    pub duration_s: f64,
}

// ---------------------------------------------------------------------------------------------
// Sensors
// ---------------------------------------------------------------------------------------------

/// `[sensors]`: one optional section per sensor.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct SensorsConfig {
    /// The IR sign camera (`[sensors.sign_camera]`).
    #[serde(default)]
    pub sign_camera: Option<CameraConfig>,
    /// The FMCW radar (`[sensors.radar]`).
    #[serde(default)]
    pub radar: Option<RadarConfig>,
    /// CAN wheel speed and steering-wheel angle (`[sensors.can]`).
    #[serde(default)]
    pub can: Option<CanConfig>,
    /// The IMU (`[sensors.imu]`).
    #[serde(default)]
    pub imu: Option<ImuConfig>,
}

/// A sensor mount in the body frame (`mount = { x_m, y_m, z_m, yaw_deg }`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct MountConfig {
    /// Lever arm forward of the centre of mass, m.
    #[serde(default)]
    pub x_m: f64,
    /// Lever arm to the left, m.
    #[serde(default)]
    pub y_m: f64,
    /// Lever arm up from the centre of mass, m.
    #[serde(default)]
    pub z_m: f64,
    /// Boresight yaw relative to the body x axis, degrees, left positive.
    #[serde(default)]
    pub yaw_deg: f64,
}

/// A period during which a sensor is silent (`{ start_s, duration_s }`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct DropoutConfig {
    /// Start of the silence, s.
    pub start_s: f64,
    /// Length of the silence, s.
    pub duration_s: f64,
}

/// `[sensors.sign_camera]`: pinhole IR camera with a code detector.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct CameraConfig {
    /// Sensor id in the frame stream. Default `"sign_camera"`.
    #[serde(default = "d_camera_name")]
    pub name: String,
    /// Mount on the body.
    #[serde(default)]
    pub mount: MountConfig,
    /// Frame rate, Hz. Default 30.
    #[serde(default = "d_camera_rate")]
    pub rate_hz: f64,
    /// Time of the first frame, s. Default 0.
    #[serde(default)]
    pub start_offset_s: f64,
    /// Fixed delay from sample to arrival, s. Default 0 (arrival order = stamp order).
    #[serde(default)]
    pub latency_s: f64,
    /// Extra uniform random delay in [0, jitter_s), s. Default 0.
    #[serde(default)]
    pub jitter_s: f64,
    /// Silent periods. Default none.
    #[serde(default)]
    pub dropouts: Vec<DropoutConfig>,
    /// Image width, px. Default 1280.
    #[serde(default = "d_img_w")]
    pub image_width_px: u32,
    /// Image height, px. Default 1024.
    #[serde(default = "d_img_h")]
    pub image_height_px: u32,
    /// Horizontal field of view, degrees (fx = width / 2 / tan(hfov / 2); square pixels,
    /// principal point at the image centre). Default 60.
    #[serde(default = "d_hfov")]
    pub hfov_deg: f64,
    /// Maximum distance from the camera to a code centre for decoding, m. Default 60.
    #[serde(default = "d_cam_range")]
    pub max_range_m: f64,
    /// Minimum (noise-free) box width for decoding, px. Default 8.
    #[serde(default = "d_min_box")]
    pub min_box_width_px: f64,
    /// 1-sigma independent noise on each box edge, px. Default 1.
    #[serde(default = "d_edge_sigma")]
    pub edge_sigma_px: f64,
    /// Probability of decoding a visible code in one image. Default 0.95.
    #[serde(default = "d_cam_pd")]
    pub detection_probability: f64,
    /// Probability that a decoded id is another map sign's id. Default 0.
    #[serde(default)]
    pub misread_probability: f64,
    /// Probability that a decoded id is a random id that is not in the map. Default 0.
    #[serde(default)]
    pub unknown_id_probability: f64,
}

fn d_camera_name() -> String {
    "sign_camera".into()
}
fn d_camera_rate() -> f64 {
    30.0
}
fn d_img_w() -> u32 {
    1280
}
fn d_img_h() -> u32 {
    1024
}
fn d_hfov() -> f64 {
    60.0
}
fn d_cam_range() -> f64 {
    60.0
}
fn d_min_box() -> f64 {
    8.0
}
fn d_edge_sigma() -> f64 {
    1.0
}
fn d_cam_pd() -> f64 {
    0.95
}

impl Default for CameraConfig {
    fn default() -> Self {
        toml::from_str("").expect("all camera keys have defaults")
    }
}

/// What the radar driver publishes per radar frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RadarOutput {
    /// Only the raw point cloud (`RadarPoints`).
    Points,
    /// Only the on-chip tracker's objects (`RadarObjects`).
    Objects,
    /// Both, as two frames with the same stamp (points first).
    #[default]
    Both,
}

/// `[sensors.radar]`: FMCW radar (TI AWR1843-like, DESIGN.md 5).
///
/// Per frame and target: SNR = `snr_1m_0dbsm_db + rcs_dbsm - 40 log10(range) - edge_loss_db
/// (az / half_fov)^2`; detection is Swerling-I, `Pd = pfa^(1 / (1 + snr))`, times the speed factor
/// `1 - (1 - pd_high_speed_factor) / (1 + exp(-(v - pd_speed_knee_mps) / pd_speed_width_mps))`.
/// Noise (common to all points of one target in one frame, plus half as much independently per
/// point): `sigma = (floor + per_mps * v) * sqrt(1 + knee / snr)`, azimuth also `/ cos(az)`.
/// Doppler wraps into `[-max_unambiguous_speed_mps, max_unambiguous_speed_mps)`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct RadarConfig {
    /// Sensor id in the frame stream. Default `"radar"`.
    #[serde(default = "d_radar_name")]
    pub name: String,
    /// Mount on the body.
    #[serde(default)]
    pub mount: MountConfig,
    /// Frame rate, Hz. Default 20.
    #[serde(default = "d_radar_rate")]
    pub rate_hz: f64,
    /// Time of the first frame, s. Default 0.
    #[serde(default)]
    pub start_offset_s: f64,
    /// Fixed delay from sample to arrival, s. Default 0.
    #[serde(default)]
    pub latency_s: f64,
    /// Extra uniform random delay in [0, jitter_s), s. Default 0.
    #[serde(default)]
    pub jitter_s: f64,
    /// Silent periods. Default none.
    #[serde(default)]
    pub dropouts: Vec<DropoutConfig>,
    /// What is published: `"points"`, `"objects"` or `"both"`. Default `"both"`.
    #[serde(default)]
    pub output: RadarOutput,
    /// Horizontal field of view, degrees (symmetric about the boresight). Default 120.
    #[serde(default = "d_radar_hfov")]
    pub hfov_deg: f64,
    /// Vertical field of view, degrees. Default 30.
    #[serde(default = "d_radar_vfov")]
    pub vfov_deg: f64,
    /// Minimum range, m. Default 1.
    #[serde(default = "d_radar_min_range")]
    pub min_range_m: f64,
    /// Maximum range (chirp configuration), m. Default 80.
    #[serde(default = "d_radar_max_range")]
    pub max_range_m: f64,
    /// Radar-equation constant: SNR of a 0 dBsm target at 1 m on boresight, dB. Default 76.
    #[serde(default = "d_snr_ref")]
    pub snr_1m_0dbsm_db: f64,
    /// Two-way antenna-pattern loss at the edge of the field of view, dB. Default 6.
    #[serde(default = "d_edge_loss")]
    pub edge_loss_db: f64,
    /// Probability of false alarm per cell (Swerling-I detection law). Default 1e-6.
    #[serde(default = "d_pfa")]
    pub pfa: f64,
    /// 1-sigma fluctuation of the reported SNR, dB. Default 2.
    #[serde(default = "d_snr_sigma")]
    pub snr_sigma_db: f64,
    /// Range noise floor (strong target, at rest), m. Default 0.10.
    #[serde(default = "d_range_sigma")]
    pub range_sigma_m: f64,
    /// Range noise growth per m/s of ego speed, m/(m/s). Default 0.003.
    #[serde(default = "d_range_per_mps")]
    pub range_sigma_per_mps: f64,
    /// Azimuth noise floor, degrees. Default 1.
    #[serde(default = "d_az_sigma")]
    pub azimuth_sigma_deg: f64,
    /// Doppler noise floor, m/s. Default 0.10.
    #[serde(default = "d_doppler_sigma")]
    pub doppler_sigma_mps: f64,
    /// Doppler noise growth per m/s of ego speed, (m/s)/(m/s). Default 0.02.
    #[serde(default = "d_doppler_per_mps")]
    pub doppler_sigma_per_mps: f64,
    /// SNR at which the noise is sqrt(2) times its floor, dB. Default 15.
    #[serde(default = "d_low_snr_knee")]
    pub low_snr_knee_db: f64,
    /// Maximum unambiguous radial speed of the chirp configuration, m/s; measured Doppler wraps
    /// beyond it. 0 disables aliasing. Default 13.
    #[serde(default = "d_vmax")]
    pub max_unambiguous_speed_mps: f64,
    /// Ego speed at which the detection probability has lost half of its speed loss, m/s.
    /// Default 13.
    #[serde(default = "d_pd_knee")]
    pub pd_speed_knee_mps: f64,
    /// Width of that transition, m/s. Default 1.5.
    #[serde(default = "d_pd_width")]
    pub pd_speed_width_mps: f64,
    /// Detection-probability factor at high speed (1 disables the effect). Default 0.35.
    #[serde(default = "d_pd_high")]
    pub pd_high_speed_factor: f64,
    /// Mean number of extra points per target per 10 dB of SNR above the 50 % detection SNR.
    /// Default 0.7.
    #[serde(default = "d_points_per_10db")]
    pub points_per_10db: f64,
    /// Maximum points per target per frame. Default 4.
    #[serde(default = "d_max_points")]
    pub max_points_per_target: u32,
    /// Mean number of random false-alarm points per frame (Poisson). Default 1.
    #[serde(default = "d_false_alarms")]
    pub false_alarms_per_frame: f64,
    /// The on-chip tracker starts a new track id when a target was missed for longer, s.
    /// Default 0.5.
    #[serde(default = "d_track_timeout")]
    pub track_timeout_s: f64,
}

fn d_radar_name() -> String {
    "radar".into()
}
fn d_radar_rate() -> f64 {
    20.0
}
fn d_radar_hfov() -> f64 {
    120.0
}
fn d_radar_vfov() -> f64 {
    30.0
}
fn d_radar_min_range() -> f64 {
    1.0
}
fn d_radar_max_range() -> f64 {
    80.0
}
fn d_snr_ref() -> f64 {
    76.0
}
fn d_edge_loss() -> f64 {
    6.0
}
fn d_pfa() -> f64 {
    1e-6
}
fn d_snr_sigma() -> f64 {
    2.0
}
fn d_range_sigma() -> f64 {
    0.10
}
fn d_range_per_mps() -> f64 {
    0.003
}
fn d_az_sigma() -> f64 {
    1.0
}
fn d_doppler_sigma() -> f64 {
    0.10
}
fn d_doppler_per_mps() -> f64 {
    0.02
}
fn d_low_snr_knee() -> f64 {
    15.0
}
fn d_vmax() -> f64 {
    13.0
}
fn d_pd_knee() -> f64 {
    13.0
}
fn d_pd_width() -> f64 {
    1.5
}
fn d_pd_high() -> f64 {
    0.35
}
fn d_points_per_10db() -> f64 {
    0.7
}
fn d_max_points() -> u32 {
    4
}
fn d_false_alarms() -> f64 {
    1.0
}
fn d_track_timeout() -> f64 {
    0.5
}

impl Default for RadarConfig {
    fn default() -> Self {
        toml::from_str("").expect("all radar keys have defaults")
    }
}

/// `[sensors.can]`: vehicle speed and steering-wheel angle from the drive-by-wire CAN bus. Both
/// frames carry this sensor's name.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct CanConfig {
    /// Sensor id in the frame stream. Default `"can"`.
    #[serde(default = "d_can_name")]
    pub name: String,
    /// Wheel-speed message rate, Hz. Default 50.
    #[serde(default = "d_can_rate")]
    pub speed_rate_hz: f64,
    /// Steering message rate, Hz. Default 50.
    #[serde(default = "d_can_rate")]
    pub steering_rate_hz: f64,
    /// Time of the first message, s. Default 0.
    #[serde(default)]
    pub start_offset_s: f64,
    /// Fixed delay from sample to arrival, s. Default 0.
    #[serde(default)]
    pub latency_s: f64,
    /// Extra uniform random delay in [0, jitter_s), s. Default 0.
    #[serde(default)]
    pub jitter_s: f64,
    /// Silent periods (both messages). Default none.
    #[serde(default)]
    pub dropouts: Vec<DropoutConfig>,
    /// Relative scale error of the reported speed (-0.009 reads 0.9 % low). Default -0.009.
    #[serde(default = "d_scale")]
    pub speed_scale_error: f64,
    /// 1-sigma white noise of the reported speed, m/s. Default 0.02.
    #[serde(default = "d_speed_sigma")]
    pub speed_sigma_mps: f64,
    /// Quantisation step of the speed, m/s (0 = none). Default 0.01 km/h.
    #[serde(default = "d_speed_quantum")]
    pub speed_quantum_mps: f64,
    /// 1-sigma white noise of the steering-wheel angle, degrees. Default 0.5.
    #[serde(default = "d_steer_sigma")]
    pub steering_sigma_deg: f64,
    /// Quantisation step of the steering-wheel angle, degrees (0 = none). Default 0.1.
    #[serde(default = "d_steer_quantum")]
    pub steering_quantum_deg: f64,
    /// Constant offset of the steering-wheel angle (mis-centred wheel), degrees. Default 0.
    #[serde(default)]
    pub steering_offset_deg: f64,
}

fn d_can_name() -> String {
    "can".into()
}
fn d_can_rate() -> f64 {
    50.0
}
fn d_scale() -> f64 {
    -0.009
}
fn d_speed_sigma() -> f64 {
    0.02
}
fn d_speed_quantum() -> f64 {
    0.01 / 3.6
}
fn d_steer_sigma() -> f64 {
    0.5
}
fn d_steer_quantum() -> f64 {
    0.1
}

impl Default for CanConfig {
    fn default() -> Self {
        toml::from_str("").expect("all CAN keys have defaults")
    }
}

/// `[sensors.imu]`: 6-axis MEMS IMU, flat road (no roll or pitch).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct ImuConfig {
    /// Sensor id in the frame stream. Default `"imu"`.
    #[serde(default = "d_imu_name")]
    pub name: String,
    /// Mount on the body (the lever arm adds centripetal and tangential acceleration; the yaw
    /// rotates the measured vectors).
    #[serde(default)]
    pub mount: MountConfig,
    /// Sample rate, Hz. Default 100.
    #[serde(default = "d_imu_rate")]
    pub rate_hz: f64,
    /// Time of the first sample, s. Default 0.
    #[serde(default)]
    pub start_offset_s: f64,
    /// Fixed delay from sample to arrival, s. Default 0.
    #[serde(default)]
    pub latency_s: f64,
    /// Extra uniform random delay in [0, jitter_s), s. Default 0.
    #[serde(default)]
    pub jitter_s: f64,
    /// Silent periods. Default none.
    #[serde(default)]
    pub dropouts: Vec<DropoutConfig>,
    /// 1-sigma white noise per gyro sample, rad/s. Default 0.01.
    #[serde(default = "d_gyro_sigma")]
    pub gyro_sigma_radps: f64,
    /// Initial gyro bias `[x, y, z]`, rad/s. Default `[0.002, -0.002, 0.003]`.
    #[serde(default = "d_gyro_bias")]
    pub gyro_bias_radps: [f64; 3],
    /// Gyro bias random walk, rad/s per sqrt(s). Default 1e-4.
    #[serde(default = "d_gyro_walk")]
    pub gyro_bias_walk_radps_per_sqrt_s: f64,
    /// 1-sigma white noise per accelerometer sample, m/s^2. Default 0.05.
    #[serde(default = "d_accel_sigma")]
    pub accel_sigma_mps2: f64,
    /// Constant accelerometer bias `[x, y, z]`, m/s^2. Default `[0.05, -0.03, 0.02]`.
    #[serde(default = "d_accel_bias")]
    pub accel_bias_mps2: [f64; 3],
}

fn d_imu_name() -> String {
    "imu".into()
}
fn d_imu_rate() -> f64 {
    100.0
}
fn d_gyro_sigma() -> f64 {
    0.01
}
fn d_gyro_bias() -> [f64; 3] {
    [0.002, -0.002, 0.003]
}
fn d_gyro_walk() -> f64 {
    1e-4
}
fn d_accel_sigma() -> f64 {
    0.05
}
fn d_accel_bias() -> [f64; 3] {
    [0.05, -0.03, 0.02]
}

impl Default for ImuConfig {
    fn default() -> Self {
        toml::from_str("").expect("all IMU keys have defaults")
    }
}

// ---------------------------------------------------------------------------------------------
// Clutter and traffic
// ---------------------------------------------------------------------------------------------

/// `[clutter]`: stationary radar scatterers (isotropic RCS).
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct ClutterConfig {
    /// Rows of evenly spaced scatterers: poles, guard-rail posts (`[[clutter.rows]]`).
    #[serde(default)]
    pub rows: Vec<ClutterRow>,
    /// Single scatterers (`[[clutter.points]]`).
    #[serde(default)]
    pub points: Vec<ClutterPoint>,
}

/// One `[[clutter.rows]]` entry.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct ClutterRow {
    /// A label ("pole", "rail", ...), for humans only.
    #[serde(default)]
    pub label: String,
    /// Station of the first scatterer, m.
    pub first_s_m: f64,
    /// Spacing, m.
    pub spacing_m: f64,
    /// Number of scatterers.
    pub count: u32,
    /// Lateral offset, m, left positive.
    pub offset_m: f64,
    /// Height of the scattering centre above the ground, m. Default 1.
    #[serde(default = "d_clutter_height")]
    pub height_m: f64,
    /// RCS, dBsm.
    pub rcs_dbsm: f64,
    /// Extent along the road over which its points spread, m. Default 0.2.
    #[serde(default = "d_clutter_extent")]
    pub extent_m: f64,
}

/// One `[[clutter.points]]` entry.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct ClutterPoint {
    /// A label, for humans only.
    #[serde(default)]
    pub label: String,
    /// Station, m.
    pub s_m: f64,
    /// Lateral offset, m, left positive.
    pub offset_m: f64,
    /// Height of the scattering centre above the ground, m. Default 1.
    #[serde(default = "d_clutter_height")]
    pub height_m: f64,
    /// RCS, dBsm.
    pub rcs_dbsm: f64,
    /// Extent along the road over which its points spread, m. Default 0.2.
    #[serde(default = "d_clutter_extent")]
    pub extent_m: f64,
}

fn d_clutter_height() -> f64 {
    1.0
}
fn d_clutter_extent() -> f64 {
    0.2
}

/// Direction of another vehicle relative to the road's direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TrafficDirection {
    /// Drives in the direction of increasing station.
    #[default]
    Same,
    /// Drives towards decreasing station.
    Oncoming,
}

/// One `[[traffic]]` entry: a car driving at constant speed along a lane centre from time 0.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct TrafficConfig {
    /// Lane (1 = rightmost; may be outside `1..=lanes` for a parallel road).
    pub lane: i32,
    /// Station at time 0, m.
    pub start_s_m: f64,
    /// Speed, mph (exactly one of `speed_mph` / `speed_mps`).
    #[serde(default)]
    pub speed_mph: Option<f64>,
    /// Speed, m/s.
    #[serde(default)]
    pub speed_mps: Option<f64>,
    /// Direction. Default `"same"`.
    #[serde(default)]
    pub direction: TrafficDirection,
    /// RCS, dBsm. Default 10.
    #[serde(default = "d_car_rcs")]
    pub rcs_dbsm: f64,
    /// Length over which its points spread, m. Default 4.5.
    #[serde(default = "d_car_len")]
    pub length_m: f64,
    /// Height of the scattering centre, m. Default 0.6.
    #[serde(default = "d_car_height")]
    pub height_m: f64,
}

fn d_car_rcs() -> f64 {
    10.0
}
fn d_car_len() -> f64 {
    4.5
}
fn d_car_height() -> f64 {
    0.6
}

// ---------------------------------------------------------------------------------------------
// Validation
// ---------------------------------------------------------------------------------------------

/// Longest run the simulator accepts, s (memory bound of the 500 Hz truth).
pub const MAX_DURATION_S: f64 = 1800.0;

struct V<'a> {
    prefix: &'a str,
}

impl V<'_> {
    fn key(&self, k: &str) -> String {
        if self.prefix.is_empty() { k.to_string() } else { format!("{}.{}", self.prefix, k) }
    }
    fn finite(&self, k: &str, x: f64) -> Result<(), SimError> {
        if x.is_finite() {
            Ok(())
        } else {
            Err(SimError::invalid(self.key(k), format!("{x} is not finite")))
        }
    }
    fn positive(&self, k: &str, x: f64) -> Result<(), SimError> {
        if x.is_finite() && x > 0.0 {
            Ok(())
        } else {
            Err(SimError::invalid(self.key(k), format!("{x} must be > 0")))
        }
    }
    fn non_negative(&self, k: &str, x: f64) -> Result<(), SimError> {
        if x.is_finite() && x >= 0.0 {
            Ok(())
        } else {
            Err(SimError::invalid(self.key(k), format!("{x} must be >= 0")))
        }
    }
    fn range(&self, k: &str, x: f64, lo: f64, hi: f64) -> Result<(), SimError> {
        if x.is_finite() && x >= lo && x <= hi {
            Ok(())
        } else {
            Err(SimError::invalid(self.key(k), format!("{x} must be in [{lo}, {hi}]")))
        }
    }
    fn open_range(&self, k: &str, x: f64, lo: f64, hi: f64) -> Result<(), SimError> {
        if x.is_finite() && x > lo && x < hi {
            Ok(())
        } else {
            Err(SimError::invalid(self.key(k), format!("{x} must be in ({lo}, {hi})")))
        }
    }
    fn fail(&self, k: &str, reason: impl Into<String>) -> SimError {
        SimError::invalid(self.key(k), reason)
    }
}

fn is_hex(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| matches!(c, '0'..='9' | 'a'..='f'))
}

fn check_mount(v: &V, m: &MountConfig) -> Result<(), SimError> {
    v.finite("mount.x_m", m.x_m)?;
    v.finite("mount.y_m", m.y_m)?;
    v.finite("mount.z_m", m.z_m)?;
    v.range("mount.yaw_deg", m.yaw_deg, -180.0, 180.0)
}

fn check_timing(
    v: &V,
    start_offset_s: f64,
    latency_s: f64,
    jitter_s: f64,
    dropouts: &[DropoutConfig],
) -> Result<(), SimError> {
    v.non_negative("start_offset_s", start_offset_s)?;
    v.non_negative("latency_s", latency_s)?;
    v.non_negative("jitter_s", jitter_s)?;
    for (i, d) in dropouts.iter().enumerate() {
        v.finite(&format!("dropouts[{i}].start_s"), d.start_s)?;
        v.non_negative(&format!("dropouts[{i}].duration_s"), d.duration_s)?;
    }
    Ok(())
}

fn check_rate(v: &V, k: &str, x: f64) -> Result<(), SimError> {
    v.positive(k, x)?;
    if x > 1000.0 {
        return Err(v.fail(k, format!("{x} Hz is above the simulator's 1000 Hz limit")));
    }
    Ok(())
}

impl CameraConfig {
    /// Checks every key of a camera section whose dotted path is `prefix`.
    pub(crate) fn check(&self, prefix: &str) -> Result<(), SimError> {
        let cv = V { prefix };
        check_name(&cv, &self.name)?;
        check_mount(&cv, &self.mount)?;
        check_rate(&cv, "rate_hz", self.rate_hz)?;
        check_timing(&cv, self.start_offset_s, self.latency_s, self.jitter_s, &self.dropouts)?;
        if self.image_width_px < 2 {
            return Err(cv.fail("image_width_px", "must be >= 2"));
        }
        if self.image_height_px < 2 {
            return Err(cv.fail("image_height_px", "must be >= 2"));
        }
        cv.open_range("hfov_deg", self.hfov_deg, 0.0, 170.0)?;
        cv.positive("max_range_m", self.max_range_m)?;
        cv.non_negative("min_box_width_px", self.min_box_width_px)?;
        cv.non_negative("edge_sigma_px", self.edge_sigma_px)?;
        cv.range("detection_probability", self.detection_probability, 0.0, 1.0)?;
        cv.range("misread_probability", self.misread_probability, 0.0, 1.0)?;
        cv.range("unknown_id_probability", self.unknown_id_probability, 0.0, 1.0)?;
        if self.misread_probability + self.unknown_id_probability > 1.0 {
            return Err(cv.fail(
                "unknown_id_probability",
                "misread_probability + unknown_id_probability must be <= 1",
            ));
        }
        Ok(())
    }
}

impl RadarConfig {
    /// Checks every key of a radar section whose dotted path is `prefix`.
    pub(crate) fn check(&self, prefix: &str) -> Result<(), SimError> {
        let rv = V { prefix };
        check_name(&rv, &self.name)?;
        check_mount(&rv, &self.mount)?;
        check_rate(&rv, "rate_hz", self.rate_hz)?;
        check_timing(&rv, self.start_offset_s, self.latency_s, self.jitter_s, &self.dropouts)?;
        rv.open_range("hfov_deg", self.hfov_deg, 0.0, 180.0)?;
        rv.open_range("vfov_deg", self.vfov_deg, 0.0, 180.0)?;
        rv.non_negative("min_range_m", self.min_range_m)?;
        rv.positive("max_range_m", self.max_range_m)?;
        if self.max_range_m <= self.min_range_m {
            return Err(rv.fail("max_range_m", "must be above `min_range_m`"));
        }
        rv.finite("snr_1m_0dbsm_db", self.snr_1m_0dbsm_db)?;
        rv.non_negative("edge_loss_db", self.edge_loss_db)?;
        rv.open_range("pfa", self.pfa, 0.0, 1.0)?;
        rv.non_negative("snr_sigma_db", self.snr_sigma_db)?;
        rv.non_negative("range_sigma_m", self.range_sigma_m)?;
        rv.non_negative("range_sigma_per_mps", self.range_sigma_per_mps)?;
        rv.non_negative("azimuth_sigma_deg", self.azimuth_sigma_deg)?;
        rv.non_negative("doppler_sigma_mps", self.doppler_sigma_mps)?;
        rv.non_negative("doppler_sigma_per_mps", self.doppler_sigma_per_mps)?;
        rv.finite("low_snr_knee_db", self.low_snr_knee_db)?;
        rv.non_negative("max_unambiguous_speed_mps", self.max_unambiguous_speed_mps)?;
        rv.non_negative("pd_speed_knee_mps", self.pd_speed_knee_mps)?;
        rv.positive("pd_speed_width_mps", self.pd_speed_width_mps)?;
        rv.range("pd_high_speed_factor", self.pd_high_speed_factor, 0.0, 1.0)?;
        rv.non_negative("points_per_10db", self.points_per_10db)?;
        if self.max_points_per_target == 0 {
            return Err(rv.fail("max_points_per_target", "must be >= 1"));
        }
        rv.range("false_alarms_per_frame", self.false_alarms_per_frame, 0.0, 1000.0)?;
        rv.non_negative("track_timeout_s", self.track_timeout_s)?;
        Ok(())
    }
}

impl SignRcsConfig {
    /// Checks every key of a sign-RCS section whose dotted path is `prefix`.
    pub(crate) fn check(&self, prefix: &str) -> Result<(), SimError> {
        let rc = V { prefix };
        rc.finite("plate_peak_dbsm", self.plate_peak_dbsm)?;
        rc.range("plate_edge_deg", self.plate_edge_deg, 0.0, 90.0)?;
        rc.positive("plate_edge_width_deg", self.plate_edge_width_deg)?;
        rc.non_negative("plate_depth_db", self.plate_depth_db)?;
        rc.finite("retro_peak_dbsm", self.retro_peak_dbsm)?;
        rc.positive("retro_3db_deg", self.retro_3db_deg)
    }
}

fn cruise_speed(t: &TrackConfig) -> Result<f64, SimError> {
    let v = V { prefix: "vehicle.track" };
    match (t.cruise_speed_mph, t.cruise_speed_mps) {
        (Some(mph), None) => {
            v.non_negative("cruise_speed_mph", mph)?;
            Ok(mph * MPH)
        }
        (None, Some(mps)) => {
            v.non_negative("cruise_speed_mps", mps)?;
            Ok(mps)
        }
        (None, None) => {
            Err(v.fail("cruise_speed_mph", "give one of `cruise_speed_mph` or `cruise_speed_mps`"))
        }
        (Some(_), Some(_)) => Err(v.fail(
            "cruise_speed_mps",
            "give only one of `cruise_speed_mph` and `cruise_speed_mps`",
        )),
    }
}

impl TrackConfig {
    /// The cruise speed in m/s (from whichever of the two keys is given). Valid after
    /// validation.
    pub fn cruise_speed(&self) -> f64 {
        self.cruise_speed_mps.or(self.cruise_speed_mph.map(|m| m * MPH)).unwrap_or(0.0)
    }
}

impl TrafficConfig {
    /// The speed in m/s. Valid after validation.
    pub fn speed(&self) -> f64 {
        self.speed_mps.or(self.speed_mph.map(|m| m * MPH)).unwrap_or(0.0)
    }
}

impl ScenarioConfig {
    /// Checks every key once; the error names the key.
    pub fn validate(&self) -> Result<(), SimError> {
        let top = V { prefix: "" };
        if let Some(d) = self.duration_s {
            top.positive("duration_s", d)?;
            if d > MAX_DURATION_S {
                return Err(
                    top.fail("duration_s", format!("{d} s is longer than {MAX_DURATION_S} s"))
                );
            }
        }
        check_rate(&top, "truth_rate_hz", self.truth_rate_hz)?;

        let o = V { prefix: "origin" };
        infraloc_core::geo::Geodetic::from_degrees(
            self.origin.lat_deg,
            self.origin.lon_deg,
            self.origin.height_m,
        )
        .map_err(|e| {
            let k = match e {
                infraloc_core::Error::Latitude(_) => "lat_deg",
                infraloc_core::Error::Longitude(_) => "lon_deg",
                _ => "height_m",
            };
            o.fail(k, e.to_string())
        })?;

        // Road.
        let r = V { prefix: "road" };
        if self.road.lanes == 0 {
            return Err(r.fail("lanes", "must be >= 1"));
        }
        r.positive("lane_width_m", self.road.lane_width_m)?;
        r.finite("start_heading_deg", self.road.start_heading_deg)?;
        if self.road.segments.is_empty() {
            return Err(r.fail("segments", "needs at least one segment"));
        }
        for (i, s) in self.road.segments.iter().enumerate() {
            match *s {
                SegmentConfig::Straight { length_m } => {
                    r.positive(&format!("segments[{i}].length_m"), length_m)?
                }
                SegmentConfig::Arc { length_m, radius_m, .. } => {
                    r.positive(&format!("segments[{i}].length_m"), length_m)?;
                    r.positive(&format!("segments[{i}].radius_m"), radius_m)?;
                    let half_road = 0.5 * self.road.lanes as f64 * self.road.lane_width_m;
                    if radius_m <= half_road + 1.0 {
                        return Err(r.fail(
                            &format!("segments[{i}].radius_m"),
                            format!("{radius_m} m is too tight for the carriageway"),
                        ));
                    }
                    if length_m / radius_m >= 1.9 * std::f64::consts::PI {
                        return Err(r.fail(
                            &format!("segments[{i}].length_m"),
                            "an arc must turn by less than 342 degrees",
                        ));
                    }
                }
            }
        }

        // Signs.
        let s = V { prefix: "signs" };
        s.non_negative("survey_sigma_m", self.signs.survey_sigma_m)?;
        let mut ids = std::collections::BTreeSet::new();
        if let Some(g) = &self.signs.generated {
            let gv = V { prefix: "signs.generated" };
            gv.finite("first_s_m", g.first_s_m)?;
            if g.count > 1 {
                gv.positive("spacing_m", g.spacing_m)?;
            } else {
                gv.finite("spacing_m", g.spacing_m)?;
            }
            gv.finite("offset_m", g.offset_m)?;
            gv.positive("code_width_m", g.code_width_m)?;
            gv.positive("code_height_m", g.code_height_m)?;
            gv.finite("top_height_m", g.top_height_m)?;
            if g.top_height_m - g.code_height_m < 0.0 {
                return Err(gv.fail("top_height_m", "the code would reach below the ground"));
            }
            check_facing(&gv, "facing", g.facing)?;
            gv.range("facing_error_deg", g.facing_error_deg, 0.0, 45.0)?;
            if !is_hex(&g.id_prefix) {
                return Err(gv.fail("id_prefix", "must be lower-case hex digits"));
            }
            for i in 0..g.count {
                ids.insert(generated_id(&g.id_prefix, i));
            }
        }
        for (i, l) in self.signs.list.iter().enumerate() {
            let lv = V { prefix: &format!("signs.list[{i}]") };
            if !is_hex(&l.id) {
                return Err(lv.fail("id", format!("`{}` is not lower-case hex", l.id)));
            }
            if !ids.insert(l.id.clone()) {
                return Err(lv.fail("id", format!("`{}` is used twice", l.id)));
            }
            lv.finite("s_m", l.s_m)?;
            lv.finite("offset_m", l.offset_m)?;
            lv.finite("center_height_m", l.center_height_m)?;
            lv.positive("code_width_m", l.code_width_m)?;
            lv.positive("code_height_m", l.code_height_m)?;
            check_facing(&lv, "facing", l.facing)?;
        }
        self.signs.rcs.check("signs.rcs")?;

        // Vehicle.
        let vv = V { prefix: "vehicle" };
        let veh = &self.vehicle;
        vv.positive("lf_m", veh.lf_m)?;
        vv.positive("lr_m", veh.lr_m)?;
        vv.non_negative("cg_height_m", veh.cg_height_m)?;
        vv.positive("steering_ratio", veh.steering_ratio)?;
        vv.open_range("max_steer_deg", veh.max_steer_deg, 0.0, 60.0)?;
        let tv = V { prefix: "vehicle.track" };
        let t = &veh.track;
        tv.finite("start_s_m", t.start_s_m)?;
        if t.start_lane == 0 || t.start_lane > self.road.lanes {
            return Err(tv.fail(
                "start_lane",
                format!("{} is not in 1..={}", t.start_lane, self.road.lanes),
            ));
        }
        tv.non_negative("start_delay_s", t.start_delay_s)?;
        tv.positive("accel_mps2", t.accel_mps2)?;
        let cruise = cruise_speed(t)?;
        if cruise > 70.0 {
            return Err(tv.fail("cruise_speed_mps", format!("{cruise} m/s is not a car")));
        }
        tv.finite("end_s_m", t.end_s_m)?;
        if t.end_s_m <= t.start_s_m {
            return Err(tv.fail("end_s_m", "must be after `start_s_m`"));
        }
        if let Some(d) = t.decel_mps2 {
            tv.positive("decel_mps2", d)?;
        }
        tv.positive("lookahead_min_m", t.lookahead_min_m)?;
        tv.non_negative("lookahead_time_s", t.lookahead_time_s)?;
        tv.positive("steer_time_constant_s", t.steer_time_constant_s)?;
        let mut prev_end = f64::NEG_INFINITY;
        for (i, lc) in t.lane_changes.iter().enumerate() {
            let k = |f: &str| format!("lane_changes[{i}].{f}");
            tv.finite(&k("at_s_m"), lc.at_s_m)?;
            tv.positive(&k("duration_s"), lc.duration_s)?;
            if lc.to_lane == 0 || lc.to_lane > self.road.lanes {
                return Err(tv.fail(
                    &k("to_lane"),
                    format!("{} is not in 1..={}", lc.to_lane, self.road.lanes),
                ));
            }
            if lc.at_s_m < prev_end {
                return Err(tv.fail(
                    &k("at_s_m"),
                    "lane changes must be in station order and must not overlap",
                ));
            }
            if cruise <= 0.0 {
                return Err(tv.fail(&k("at_s_m"), "a lane change needs a cruise speed > 0"));
            }
            prev_end = lc.at_s_m + lc.duration_s * cruise;
        }
        if cruise <= 0.0 && self.duration_s.is_none() {
            return Err(top
                .fail("duration_s", "required when the cruise speed is 0 (the track never ends)"));
        }
        if self.duration_s.is_none() {
            let est = estimated_track_time(t, cruise);
            if est > MAX_DURATION_S {
                return Err(tv.fail(
                    "end_s_m",
                    format!(
                        "the track takes about {est:.0} s, longer than {MAX_DURATION_S} s; \
                         set `duration_s`"
                    ),
                ));
            }
        }

        // Sensors.
        if let Some(c) = &self.sensors.sign_camera {
            c.check("sensors.sign_camera")?;
        }
        if let Some(rd) = &self.sensors.radar {
            rd.check("sensors.radar")?;
        }
        if let Some(c) = &self.sensors.can {
            let cv = V { prefix: "sensors.can" };
            check_name(&cv, &c.name)?;
            check_rate(&cv, "speed_rate_hz", c.speed_rate_hz)?;
            check_rate(&cv, "steering_rate_hz", c.steering_rate_hz)?;
            check_timing(&cv, c.start_offset_s, c.latency_s, c.jitter_s, &c.dropouts)?;
            cv.range("speed_scale_error", c.speed_scale_error, -0.5, 0.5)?;
            cv.non_negative("speed_sigma_mps", c.speed_sigma_mps)?;
            cv.non_negative("speed_quantum_mps", c.speed_quantum_mps)?;
            cv.non_negative("steering_sigma_deg", c.steering_sigma_deg)?;
            cv.non_negative("steering_quantum_deg", c.steering_quantum_deg)?;
            cv.finite("steering_offset_deg", c.steering_offset_deg)?;
        }
        if let Some(c) = &self.sensors.imu {
            let iv = V { prefix: "sensors.imu" };
            check_name(&iv, &c.name)?;
            check_mount(&iv, &c.mount)?;
            check_rate(&iv, "rate_hz", c.rate_hz)?;
            check_timing(&iv, c.start_offset_s, c.latency_s, c.jitter_s, &c.dropouts)?;
            iv.non_negative("gyro_sigma_radps", c.gyro_sigma_radps)?;
            for (i, b) in c.gyro_bias_radps.iter().enumerate() {
                iv.finite(&format!("gyro_bias_radps[{i}]"), *b)?;
            }
            iv.non_negative("gyro_bias_walk_radps_per_sqrt_s", c.gyro_bias_walk_radps_per_sqrt_s)?;
            iv.non_negative("accel_sigma_mps2", c.accel_sigma_mps2)?;
            for (i, b) in c.accel_bias_mps2.iter().enumerate() {
                iv.finite(&format!("accel_bias_mps2[{i}]"), *b)?;
            }
        }
        let names: Vec<&str> = [
            self.sensors.sign_camera.as_ref().map(|c| c.name.as_str()),
            self.sensors.radar.as_ref().map(|c| c.name.as_str()),
            self.sensors.can.as_ref().map(|c| c.name.as_str()),
            self.sensors.imu.as_ref().map(|c| c.name.as_str()),
        ]
        .into_iter()
        .flatten()
        .collect();
        for (i, n) in names.iter().enumerate() {
            if names[..i].contains(n) {
                return Err(SimError::invalid("sensors", format!("two sensors are named `{n}`")));
            }
        }

        // Clutter and traffic.
        for (i, row) in self.clutter.rows.iter().enumerate() {
            let cv = V { prefix: &format!("clutter.rows[{i}]") };
            cv.finite("first_s_m", row.first_s_m)?;
            if row.count > 1 {
                cv.positive("spacing_m", row.spacing_m)?;
            }
            if row.count > 100_000 {
                return Err(cv.fail("count", "more than 100000 scatterers"));
            }
            cv.finite("offset_m", row.offset_m)?;
            cv.finite("height_m", row.height_m)?;
            cv.finite("rcs_dbsm", row.rcs_dbsm)?;
            cv.non_negative("extent_m", row.extent_m)?;
        }
        for (i, p) in self.clutter.points.iter().enumerate() {
            let cv = V { prefix: &format!("clutter.points[{i}]") };
            cv.finite("s_m", p.s_m)?;
            cv.finite("offset_m", p.offset_m)?;
            cv.finite("height_m", p.height_m)?;
            cv.finite("rcs_dbsm", p.rcs_dbsm)?;
            cv.non_negative("extent_m", p.extent_m)?;
        }
        for (i, c) in self.traffic.iter().enumerate() {
            let cv = V { prefix: &format!("traffic[{i}]") };
            cv.finite("start_s_m", c.start_s_m)?;
            match (c.speed_mph, c.speed_mps) {
                (Some(x), None) => cv.non_negative("speed_mph", x)?,
                (None, Some(x)) => cv.non_negative("speed_mps", x)?,
                _ => {
                    return Err(
                        cv.fail("speed_mph", "give exactly one of `speed_mph`, `speed_mps`")
                    );
                }
            }
            cv.finite("rcs_dbsm", c.rcs_dbsm)?;
            cv.non_negative("length_m", c.length_m)?;
            cv.finite("height_m", c.height_m)?;
        }
        Ok(())
    }
}

fn check_name(v: &V, name: &str) -> Result<(), SimError> {
    if name.trim().is_empty() { Err(v.fail("name", "must not be empty")) } else { Ok(()) }
}

fn check_facing(v: &V, k: &str, f: Facing) -> Result<(), SimError> {
    match f {
        Facing::Perpendicular => Ok(()),
        Facing::YawDeg(y) | Facing::RotatedDeg(y) => v.finite(k, y),
    }
}

/// The id of generated sign `i` (from 0).
pub(crate) fn generated_id(prefix: &str, i: u32) -> String {
    format!("{prefix}{:04x}", i + 1)
}

/// A rough time for the whole track (start delay + acceleration + cruise + braking), s.
fn estimated_track_time(t: &TrackConfig, cruise: f64) -> f64 {
    let dist = t.end_s_m - t.start_s_m;
    let t_acc = cruise / t.accel_mps2;
    let d_acc = 0.5 * cruise * t_acc;
    let t_brake = t.decel_mps2.map_or(0.0, |d| cruise / d);
    t.start_delay_s + t_acc + ((dist - d_acc).max(0.0) / cruise.max(1e-9)) + t_brake
}

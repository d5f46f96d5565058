//! `[[poles]]` (road-side units: a pole with a camera and optionally a radar), `[sensors.gnss]`
//! (the ego vehicle's RTK rover) and `[calibration]` (the simulated calibration sessions).

use serde::{Deserialize, Serialize};

use infraloc_core::config::Check;

use super::sensors::sensor_config;
use super::{MountConfig, RadarConfig};
use crate::error::SimError;

/// `[[poles]]`: a road-side pole at a station and lateral offset of the road, its body frame on
/// the ground at its foot (x along `yaw_deg`, y left, z up); its sensors are mounted on it by
/// their `mount` keys (lever arm and boresight yaw in the pole's body frame).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
#[non_exhaustive]
pub struct PoleConfig {
    /// Id of the road-side unit (for humans and file names: `points_<camera name>.csv`).
    pub id: String,
    /// Station of the pole's foot along the road, m.
    pub s_m: f64,
    /// Lateral offset of the pole's foot, m, left positive.
    pub offset_m: f64,
    /// Yaw of the pole's body x axis, degrees counter-clockwise from East. Default 0.
    #[serde(default)]
    pub yaw_deg: f64,
    /// The pole's camera (`[poles.camera]`). Default: none.
    #[serde(default)]
    pub camera: Option<RoadsideCameraConfig>,
    /// The pole's traffic radar (`[poles.radar]`, the keys of `[sensors.radar]`; its `mount` is
    /// on the pole). Default: none.
    #[serde(default)]
    pub radar: Option<RadarConfig>,
    /// 1-sigma installation error of each mount angle of its sensors (camera yaw, pitch, roll;
    /// radar yaw), degrees: the sensors are mounted off the nominal keys by a seeded draw the
    /// site plan does not know. Default 0.
    #[serde(default)]
    pub mount_error_sigma_deg: f64,
    /// 1-sigma installation error of each lever-arm coordinate of its sensors, m. Default 0.
    #[serde(default)]
    pub mount_error_sigma_m: f64,
    /// How this pole's sensors are calibrated (`[poles.calibration]`). Default: the defaults
    /// of [`PoleCalibrationConfig`].
    #[serde(default)]
    pub calibration: PoleCalibrationConfig,
    /// The pack (MSSP) the pole belongs to: a corridor's poles are grouped into packs, each
    /// with its own pack config (`LOG.<pack>.mssp.toml`) and tracker. Letters, digits, `_` and
    /// `-` only (a key-expression chunk of live mode). Default: the scenario's one pack, named
    /// after the scenario.
    #[serde(default)]
    pub pack: Option<String>,
}

/// Whether `s` may name a pack: non-empty, letters, digits, `_` and `-` only.
pub(crate) fn is_pack_name(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

sensor_config! {
    /// `[poles.camera]`: a road-side camera with an object detector. Each road user's 3-D box
    /// (length, width, height, yaw) is projected through the true camera (pinhole + Brown-Conrady
    /// distortion): its 8 corners give the pixel box, so the box bottom is not the ground contact
    /// point. Road users nearer the camera hide the ones behind: a box with less than
    /// `min_visible_fraction` of its area visible (in the image and not covered by nearer boxes)
    /// is missed, otherwise the detector reports the bounding box of its visible part (clipped at
    /// the image border). Each edge then gets N(0, edge_sigma_px) noise. Detected with
    /// `detection_probability`; `false_positives_per_frame` (Poisson) random plausible boxes are
    /// added per image.
    pub struct RoadsideCameraConfig("roadside_camera", "frame") {
        /// Mount on the pole: `z_m` is the height of the camera centre above the ground,
        /// `yaw_deg` its boresight yaw relative to the pole's body. Default: at the foot.
        pub mount: MountConfig,
        /// Downward tilt of the boresight, degrees (positive looks down). Default 15.
        pub pitch_deg: f64,
        /// Roll about the boresight, degrees (positive: right side down). Default 0.
        pub roll_deg: f64,
        /// Frame rate, Hz. Default 15.
        pub rate_hz: f64,
        ..timing,
        /// Image width, px. Default 1920.
        pub image_width_px: u32,
        /// Image height, px. Default 1080.
        pub image_height_px: u32,
        /// Focal length along u, px. Default 1400.
        pub fx_px: f64,
        /// Focal length along v, px. Default 1400.
        pub fy_px: f64,
        /// Principal point u, px. Default 960.
        pub cx_px: f64,
        /// Principal point v, px. Default 540.
        pub cy_px: f64,
        /// Brown-Conrady distortion `[k1, k2, p1, p2, k3]` (OpenCV's order). Default zeros.
        pub dist: [f64; 5],
        /// Farthest road user the detector finds, m (camera centre to box centre). Default 120.
        pub max_range_m: f64,
        /// Smallest detectable box height, px (noise-free visible part). Default 12.
        pub min_box_height_px: f64,
        /// Smallest visible share of a box's area for a detection. Default 0.4.
        pub min_visible_fraction: f64,
        /// 1-sigma independent noise on each box edge, px. Default 2.
        pub edge_sigma_px: f64,
        /// Probability of detecting a visible road user in one image. Default 0.95.
        pub detection_probability: f64,
        /// Mean number of false boxes per image (Poisson). Default 0.05.
        pub false_positives_per_frame: f64,
    }
    impl Default {
        mount: MountConfig::default(),
        pitch_deg: 15.0,
        roll_deg: 0.0,
        rate_hz: 15.0,
        ..timing,
        image_width_px: 1920,
        image_height_px: 1080,
        fx_px: 1400.0,
        fy_px: 1400.0,
        cx_px: 960.0,
        cy_px: 540.0,
        dist: [0.0; 5],
        max_range_m: 120.0,
        min_box_height_px: 12.0,
        min_visible_fraction: 0.4,
        edge_sigma_px: 2.0,
        detection_probability: 0.95,
        false_positives_per_frame: 0.05,
    }
}

impl RoadsideCameraConfig {
    /// Checks every key of a road-side camera section whose dotted path is `prefix`.
    pub(crate) fn check(&self, prefix: &str) -> Result<(), SimError> {
        let v = self.check_shared(prefix)?;
        v.in_range("pitch_deg", self.pitch_deg, -90.0, 90.0)?;
        v.in_range("roll_deg", self.roll_deg, -180.0, 180.0)?;
        if self.image_width_px < 2 {
            return Err(v.fail("image_width_px", "must be >= 2").into());
        }
        if self.image_height_px < 2 {
            return Err(v.fail("image_height_px", "must be >= 2").into());
        }
        v.positive("fx_px", self.fx_px)?;
        v.positive("fy_px", self.fy_px)?;
        v.in_range("cx_px", self.cx_px, 0.0, f64::from(self.image_width_px))?;
        v.in_range("cy_px", self.cy_px, 0.0, f64::from(self.image_height_px))?;
        for (i, d) in self.dist.iter().enumerate() {
            v.finite(&format!("dist[{i}]"), *d)?;
        }
        v.positive("max_range_m", self.max_range_m)?;
        v.non_negative("min_box_height_px", self.min_box_height_px)?;
        v.in_left_open_range("min_visible_fraction", self.min_visible_fraction, 0.0, 1.0)?;
        v.non_negative("edge_sigma_px", self.edge_sigma_px)?;
        v.in_range("detection_probability", self.detection_probability, 0.0, 1.0)?;
        Ok(v.in_range("false_positives_per_frame", self.false_positives_per_frame, 0.0, 100.0)?)
    }
}

/// `[poles.calibration]`: how the pole's sensors are calibrated in the simulated sessions (only
/// used with a top-level `[calibration]`).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct PoleCalibrationConfig {
    /// Camera control points to collect (rover detections paired with its RTK fix). Default 40.
    pub camera_points: u32,
    /// When set, the camera's control points all come from one window of this length of the
    /// drive-through, every lane's pass through it (clustered, as a badly calibrated camera's
    /// were), s. Default: none (spread
    /// over every frame the rover is seen in).
    pub camera_cluster_window_s: Option<f64>,
    /// Share of camera control points whose pixel is a wrong detection (another box). Default
    /// 0.05.
    pub camera_outlier_fraction: f64,
    /// Chessboard views of the intrinsics session. Default 15.
    pub chessboard_views: u32,
    /// 1-sigma chessboard corner noise, px. Default 0.2.
    pub corner_sigma_px: f64,
    /// Radar control points to collect (rover radar object paired with its RTK fix). Default 60.
    pub radar_points: u32,
    /// Share of radar control points that are a wrong radar object. Default 0.05.
    pub radar_outlier_fraction: f64,
}

impl Default for PoleCalibrationConfig {
    fn default() -> Self {
        PoleCalibrationConfig {
            camera_points: 40,
            camera_cluster_window_s: None,
            camera_outlier_fraction: 0.05,
            chessboard_views: 15,
            corner_sigma_px: 0.2,
            radar_points: 60,
            radar_outlier_fraction: 0.05,
        }
    }
}

impl PoleCalibrationConfig {
    fn check(&self, v: &Check) -> Result<(), SimError> {
        if let Some(w) = self.camera_cluster_window_s {
            v.positive("camera_cluster_window_s", w)?;
        }
        v.in_range("camera_outlier_fraction", self.camera_outlier_fraction, 0.0, 0.9)?;
        v.non_negative("corner_sigma_px", self.corner_sigma_px)?;
        Ok(v.in_range("radar_outlier_fraction", self.radar_outlier_fraction, 0.0, 0.9)?)
    }
}

impl PoleConfig {
    /// Checks every key of pole `i`.
    pub(crate) fn check(&self, i: usize) -> Result<(), SimError> {
        let v = Check::at(format!("poles[{i}]"));
        if self.id.trim().is_empty() {
            return Err(v.fail("id", "must not be empty").into());
        }
        if self.pack.as_deref().is_some_and(|p| !is_pack_name(p)) {
            return Err(v.fail("pack", "letters, digits, `_` and `-` only").into());
        }
        v.finite("s_m", self.s_m)?;
        v.finite("offset_m", self.offset_m)?;
        v.in_range("yaw_deg", self.yaw_deg, -180.0, 180.0)?;
        v.in_range("mount_error_sigma_deg", self.mount_error_sigma_deg, 0.0, 10.0)?;
        v.in_range("mount_error_sigma_m", self.mount_error_sigma_m, 0.0, 1.0)?;
        if let Some(c) = &self.camera {
            c.check(&format!("poles[{i}].camera"))?;
        }
        if let Some(r) = &self.radar {
            r.check(&format!("poles[{i}].radar"))?;
        }
        self.calibration.check(&v.child("calibration"))
    }
}

sensor_config! {
    /// `[sensors.gnss]`: a GNSS receiver on the ego vehicle (an RTK rover): the antenna's WGS84
    /// position with independent N(0, position_sigma_m) east and north errors per fix.
    pub struct GnssConfig("gnss", "fix") {
        /// Antenna position on the body (lever arm from the centre of mass). Default: at the
        /// centre of mass.
        pub mount: MountConfig,
        /// Fix rate, Hz. Default 10.
        pub rate_hz: f64,
        ..timing,
        /// 1-sigma horizontal error per axis, m (also what the receiver reports). Default 0.015.
        pub position_sigma_m: f64,
    }
    impl Default {
        mount: MountConfig::default(),
        rate_hz: 10.0,
        ..timing,
        position_sigma_m: 0.015,
    }
}

impl GnssConfig {
    /// Checks every key of a GNSS section whose dotted path is `prefix`.
    pub(crate) fn check(&self, prefix: &str) -> Result<(), SimError> {
        let v = self.check_shared(prefix)?;
        Ok(v.non_negative("position_sigma_m", self.position_sigma_m)?)
    }
}

/// `[calibration]`: the simulated calibration sessions of the poles' sensors (written by
/// `infraloc simulate` into `LOG.calib/`). The drive-through is the ego vehicle with its RTK
/// rover (`[sensors.gnss]`, required) driving the scenario's track once in each of
/// `drive_lanes`; the chessboard session is per camera.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct CalibrationConfig {
    /// Lanes of the drive-through passes (1 = rightmost), one pass per entry. Default `[1, 2]`.
    pub drive_lanes: Vec<u32>,
    /// Chessboard inner corners per column (rows). Default 6.
    pub board_rows: u32,
    /// Chessboard inner corners per row (columns). Default 9.
    pub board_cols: u32,
    /// Chessboard square size, m. Default 0.1.
    pub board_square_m: f64,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        CalibrationConfig {
            drive_lanes: vec![1, 2],
            board_rows: 6,
            board_cols: 9,
            board_square_m: 0.1,
        }
    }
}

impl CalibrationConfig {
    /// Checks every key of `[calibration]` on a road of `lanes` lanes.
    pub(crate) fn check(&self, lanes: u32, has_gnss: bool) -> Result<(), SimError> {
        let v = Check::at("calibration");
        if !has_gnss {
            return Err(v
                .fail("drive_lanes", "the drive-through needs the RTK rover `[sensors.gnss]`")
                .into());
        }
        if self.drive_lanes.is_empty() {
            return Err(v.fail("drive_lanes", "needs at least one pass").into());
        }
        for (i, l) in self.drive_lanes.iter().enumerate() {
            if *l == 0 || *l > lanes {
                return Err(v
                    .fail(&format!("drive_lanes[{i}]"), format!("{l} is not in 1..={lanes}"))
                    .into());
            }
        }
        if self.board_rows < 2 {
            return Err(v.fail("board_rows", "must be >= 2").into());
        }
        if self.board_cols < 2 {
            return Err(v.fail("board_cols", "must be >= 2").into());
        }
        Ok(v.positive("board_square_m", self.board_square_m)?)
    }
}

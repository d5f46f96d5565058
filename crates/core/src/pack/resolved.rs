//! The resolved form of a pack config: every referenced file loaded ([`PackFiles`], which the
//! I/O layer implements), every position in the pack's ENU frame, every value in SI units.
//! [`super::PackConfig::resolve`] makes a [`ResolvedPack`]; [`super::Pack`] is built from it.

use std::collections::BTreeMap;

use super::config::{BorderPolicy, ContactModel, ObjectClass};
use crate::calib::files::{CameraIntrinsicsFile, CameraPoseFile, RadarExtrinsicsFile};
use crate::error::Error;
use crate::frames::{Enu, Optical, Point3, Pose2, Pose3, Radar};
use crate::geo::Geodetic;
use crate::models::camera::CameraModel;
use crate::stream::SensorId;
use crate::time::{Duration, Timestamp};

/// `stamp` moved by a sensor's clock offset, saturating at the ends of the nanosecond range (a
/// log's stamps are far inside it; never a panic on a corrupt one).
pub(crate) fn on_pack_clock(stamp: Timestamp, offset: Duration) -> Timestamp {
    Timestamp::from_nanos(stamp.as_nanos().saturating_add(offset.as_nanos()))
}

/// A file the pack config refers to, for [`PackFiles`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileRef<'a> {
    /// The dotted key that names it (`unit[0].camera.pose_file`).
    pub key: String,
    /// The path as written (relative to the pack file's directory unless absolute).
    pub path: &'a str,
}

/// Loads the files a pack config refers to (the I/O layer implements it; core reads no files).
pub trait PackFiles {
    /// The loader's error (it must carry core's errors, for the resolution's own checks).
    type Error: From<Error>;
    /// The `CAM.toml` at `file`, parsed and validated.
    fn intrinsics(&mut self, file: &FileRef<'_>) -> Result<CameraIntrinsicsFile, Self::Error>;
    /// The `POSE.toml` at `file`, parsed and validated.
    fn pose(&mut self, file: &FileRef<'_>) -> Result<CameraPoseFile, Self::Error>;
    /// The `RADAR.toml` at `file`, parsed and validated (default: no such files, an error
    /// naming the key).
    fn radar(&mut self, file: &FileRef<'_>) -> Result<RadarExtrinsicsFile, Self::Error> {
        Err(no_files(file).into())
    }
}

/// A [`PackFiles`] that has no files: every file reference is an error naming its key. For
/// packs written fully inline (tests, the simulator).
#[derive(Debug, Clone, Copy, Default)]
pub struct InlineOnly;

impl PackFiles for InlineOnly {
    type Error = Error;
    fn intrinsics(&mut self, file: &FileRef<'_>) -> Result<CameraIntrinsicsFile, Error> {
        Err(no_files(file))
    }
    fn pose(&mut self, file: &FileRef<'_>) -> Result<CameraPoseFile, Error> {
        Err(no_files(file))
    }
}

pub(crate) fn no_files(file: &FileRef<'_>) -> Error {
    Error::Config {
        key: file.key.clone(),
        message: format!(
            "refers to the file `{}`: load the pack with `infraloc_io::pack::load`",
            file.path
        ),
    }
}

/// A pack with every file read and every position in its ENU frame: what [`super::Pack`] is
/// built from.
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedPack {
    /// The pack's id.
    pub id: String,
    /// Where it stands (free text).
    pub region: String,
    /// The WGS84 origin of its ENU frame.
    pub origin: Geodetic,
    /// Its units, in file order.
    pub units: Vec<ResolvedUnit>,
}

/// One resolved road-side unit.
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedUnit {
    /// The unit's id.
    pub id: String,
    /// The pole's foot, ENU.
    pub position: Point3<Enu>,
    /// Its camera, if any.
    pub camera: Option<CameraSpec>,
    /// Its radar, if any.
    pub radar: Option<RadarSpec>,
}

/// A road-side camera, calibrated, with its front-end settings (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct CameraSpec {
    /// Sensor id.
    pub id: SensorId,
    /// Intrinsics and distortion.
    pub model: CameraModel,
    /// Calibrated pose (optical frame -> ENU).
    pub enu_from_optical: Pose3<Enu, Optical>,
    /// The calibration's pose covariance over (camera-side rotation vector, centre), when the
    /// pose file has one (`calib::files` states the convention); added to every ground point.
    pub pose_covariance: Option<crate::linalg::Matrix<6, 6>>,
    /// Box-edge pixel sigma, px.
    pub edge_sigma_px: f64,
    /// Border policy.
    pub border: BorderPolicy,
    /// Border margin, px.
    pub border_margin_px: f64,
    /// Sigma factor of a kept cut box.
    pub border_inflation: f64,
    /// Kept classes with their footprints.
    pub classes: BTreeMap<String, ObjectClass>,
    /// Lowest score kept.
    pub min_score: f64,
    /// Road plane height, m ENU.
    pub road_height_m: f64,
    /// The contact-point model.
    pub contact: ContactModel,
    /// With [`ContactModel::Calibrated`]: the calibration vehicle's class.
    pub calibration_class: Option<ObjectClass>,
    /// Direction of the road, rad (for classes with `heading = "road"`).
    pub road_yaw_rad: Option<f64>,
    /// Spread of road-aligned headings, rad.
    pub road_heading_sigma_rad: f64,
    /// Added to the frame stamps.
    pub time_offset: Duration,
    /// The `thesis` method's constant position sigma, m.
    pub thesis_sigma_m: f64,
}

/// A road-side radar, calibrated, with its noise (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct RadarSpec {
    /// Sensor id.
    pub id: SensorId,
    /// Calibrated extrinsics (`P`, `theta`).
    pub enu_from_radar: Pose2<Enu, Radar>,
    /// Covariance of the extrinsics over (`P` east m, `P` north m, `theta` rad), diagonal, from
    /// the calibration file's sigmas; `None` for inline extrinsics (taken as exact).
    pub extrinsics_cov: Option<crate::linalg::Matrix<3, 3>>,
    /// Half the azimuth field of view, rad.
    pub half_fov_rad: f64,
    /// Farthest range kept, m.
    pub max_range_m: f64,
    /// Range sigma floor, m.
    pub range_sigma_m: f64,
    /// Range sigma per metre of range.
    pub range_sigma_per_m: f64,
    /// Boresight azimuth sigma, rad.
    pub azimuth_sigma_rad: f64,
    /// Radial-velocity sigma, m/s.
    pub range_rate_sigma_mps: f64,
    /// Low-SNR knee, dB (`None`: no SNR scaling).
    pub low_snr_knee_db: Option<f64>,
    /// Whether the radial velocity is passed on.
    pub use_range_rate: bool,
    /// Added to the frame stamps.
    pub time_offset: Duration,
}

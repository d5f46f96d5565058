//! The pack config (`MSSP.toml`): a multi smart sensor pack's road-side units, each a camera, a
//! radar or both, with their calibration and the front-ends' noise and policies.
//!
//! [`PackConfig`] is the file as written (plain serde, unknown keys refused, validated once by
//! [`crate::config::load`], every error naming its dotted key, e.g. `unit[1].radar.fov_deg`).
//! A camera's intrinsics and pose are either inline (`intrinsics = { ... }`, `pose = { ... }`,
//! the same keys as `CAM.toml` / `POSE.toml`) or file references (`intrinsics_file`,
//! `pose_file`). Core reads no files: [`PackConfig::resolve`] asks a [`PackFiles`] for each
//! referenced file (`infraloc_io::pack` reads them relative to the pack file) and converts
//! WGS84 positions to the pack's ENU frame, giving the [`ResolvedPack`] a
//! [`super::Pack`] is built from. `examples/config/mssp.toml` documents every key.
//!
//! ```
//! use infraloc_core::config;
//! use infraloc_core::pack::PackConfig;
//!
//! let text = r#"
//! id = "mssp1"
//! origin = { lat_deg = 30.6, lon_deg = -96.3, height_m = 100.0 }
//! [objects.car]
//! length_m = 4.5
//! width_m = 1.8
//! height_m = 1.5
//! [[unit]]
//! id = "rsu1"
//! position_m = [0.0, -4.5, 0.0]
//! [unit.camera]
//! id = "rsu1_camera"
//! intrinsics = { fx = 1400.0, fy = 1400.0, cx = 960.0, cy = 540.0, width = 1920, height = 1080 }
//! pose = { rotation = [0.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0], camera_centre_m = [0.0, -4.5, 5.5] }
//! edge_sigma_px = 2.0
//! classes = ["car"]
//! "#;
//! let cfg: PackConfig = config::load(text).unwrap();
//! let pack = cfg.resolve_inline().unwrap();
//! assert_eq!(pack.units[0].camera.as_ref().unwrap().id.as_str(), "rsu1_camera");
//! let bad = config::load::<PackConfig>(&text.replace("edge_sigma_px = 2.0", "edge_sigma_px = -2.0"));
//! assert!(bad.unwrap_err().to_string().contains("unit[0].camera.edge_sigma_px"));
//! ```

use std::collections::{BTreeMap, BTreeSet};

pub use super::resolved::{
    CameraSpec, FileRef, InlineOnly, PackFiles, RadarSpec, ResolvedPack, ResolvedUnit,
};
use crate::calib::files::{CameraIntrinsicsFile, CameraPoseFile, RadarExtrinsicsFile};
use crate::config::{Check, Config};
use crate::error::Error;
use crate::frames::{Enu, Point3, Pose2};
use crate::geo::{Geodetic, LocalTangentPlane};
use crate::linalg::Matrix;
use crate::stream::SensorId;
use crate::time::Duration;

/// Farthest a camera's calibrated centre may be from its unit's position, horizontally, m: a
/// camera sits on its unit's pole, so a pose farther away than this is a pose file of another
/// unit (or of another pack's origin).
pub const MAX_CAMERA_FROM_UNIT_M: f64 = 10.0;

/// Largest clock offset a sensor may be given, s: a day. A larger one is a unit mistake (ms for
/// s, an epoch for an offset), and it keeps `stamp + offset` far inside the nanosecond range.
pub const MAX_TIME_OFFSET_S: f64 = 86_400.0;

/// Widest radar field of view, degrees: the azimuth model (boresight-relative, `cos az`
/// aperture) covers a half-plane at most.
const MAX_FOV_DEG: f64 = 180.0;

/// `MSSP.toml`: one multi smart sensor pack.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PackConfig {
    /// The pack's id (`"mssp1"`).
    pub id: String,
    /// Where the pack stands, free text (informative; `""` when absent).
    #[serde(default)]
    pub region: String,
    /// The WGS84 origin of the pack's ENU frame.
    pub origin: OriginConfig,
    /// Footprint of each object class the cameras keep, for the box-bottom contact-point model.
    #[serde(default)]
    pub objects: BTreeMap<String, ObjectClass>,
    /// The road-side units (`[[unit]]`).
    pub unit: Vec<UnitConfig>,
}

/// `origin`: WGS84 origin of the pack's ENU frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OriginConfig {
    /// Geodetic latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees (east positive).
    pub lon_deg: f64,
    /// Height above the WGS84 ellipsoid, m.
    pub height_m: f64,
}

/// `objects.<class>`: the cuboid a class of object is modelled as, for the box-bottom
/// contact-point model ([`super::contact`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectClass {
    /// Length along the object's heading, m.
    pub length_m: f64,
    /// Width across it, m.
    pub width_m: f64,
    /// Height, m.
    pub height_m: f64,
    /// Spread of the length over the class's objects, m (1 sigma). Default 0.
    #[serde(default)]
    pub length_sigma_m: f64,
    /// Spread of the width, m (1 sigma). Default 0.
    #[serde(default)]
    pub width_sigma_m: f64,
    /// `"any"` (default): the heading is unknown; `"road"`: the object moves along the road
    /// (the camera's `road_yaw_deg`, either way).
    #[serde(default)]
    pub heading: HeadingPrior,
}

/// What the contact-point model assumes of an object's heading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HeadingPrior {
    /// Unknown (uniform).
    #[default]
    Any,
    /// Along the road seen by the camera (`road_yaw_deg`, within `road_heading_sigma_deg`).
    Road,
}

/// `[[unit]]`: one road-side unit (a pole with a camera and optionally a radar).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitConfig {
    /// The unit's id (`"rsu1"`).
    pub id: String,
    /// Position of the pole's foot, ENU `[x, y, z]` m about the pack origin (or give
    /// `lat_deg`, `lon_deg`, `height_m`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_m: Option<[f64; 3]>,
    /// Latitude of the pole's foot, degrees (with `lon_deg`, `height_m`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lat_deg: Option<f64>,
    /// Longitude of the pole's foot, degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lon_deg: Option<f64>,
    /// Ellipsoidal height of the pole's foot, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height_m: Option<f64>,
    /// The unit's camera (a unit may have only a radar: a pole whose camera is not calibrated,
    /// or has none; it needs at least one of the two).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera: Option<CameraConfig>,
    /// The unit's radar, if it has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radar: Option<RadarConfig>,
}

/// What the camera front-end does with a box cut by the image border.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BorderPolicy {
    /// Drop it (counted).
    Drop,
    /// Keep it with its position sigma multiplied by `border_inflation`.
    #[default]
    Inflate,
}

/// Where the camera front-end puts an object from its box bottom.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactModel {
    /// At the expected footprint centre: the bottom-centre ground point moved away from the
    /// camera along the line of sight by the class's mean contact offset, with the offset's
    /// variance added along the line of sight.
    #[default]
    Centre,
    /// At the bottom-centre ground point, with the offset's whole second moment (mean^2 +
    /// variance) added along the line of sight as noise.
    Bottom,
    /// For a pose calibrated from a drive-through (`calibrate camera` on box-bottom pixels
    /// paired with the rover's RTK position, as `calibrate collect` and the simulator's
    /// sessions make them): such a pose already maps the box bottom of the calibration vehicle
    /// (`calibration_class`) to its RTK reference, so adding the class's whole contact offset
    /// again would count it twice (the objects land about 2 m ahead of the truth for a car).
    /// The object is moved by the difference of its class's offset and the calibration
    /// class's at this pixel (zero for a car like the rover), with its class's spread added.
    Calibrated,
}

/// `[unit.camera]`: a road-side camera and its front-end.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraConfig {
    /// The camera's sensor id, as its frames carry it (`"rsu1_camera"`).
    pub id: String,
    /// `CAM.toml` of this camera, relative to the pack file (or give `intrinsics`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intrinsics_file: Option<String>,
    /// Inline intrinsics, the keys of `CAM.toml`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intrinsics: Option<CameraIntrinsicsFile>,
    /// `POSE.toml` of this camera, relative to the pack file (or give `pose`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose_file: Option<String>,
    /// Inline pose, the keys of `POSE.toml`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose: Option<CameraPoseFile>,
    /// Detector noise on each box edge, px (1 sigma).
    pub edge_sigma_px: f64,
    /// Boxes cut by the image border: `"drop"` or `"inflate"` (default).
    #[serde(default)]
    pub border: BorderPolicy,
    /// A box edge this close to the image border counts as cut, px. Default 2.
    #[serde(default = "CameraConfig::default_border_margin_px")]
    pub border_margin_px: f64,
    /// Factor (>= 1) on the position sigma of a cut box kept by `border = "inflate"`.
    /// Default 3.
    #[serde(default = "CameraConfig::default_border_inflation")]
    pub border_inflation: f64,
    /// Object classes kept (each needs an `objects.<class>` footprint); others are dropped.
    pub classes: Vec<String>,
    /// Boxes with a detector score below this are dropped. Default 0 (all kept).
    #[serde(default)]
    pub min_score: f64,
    /// Height of the road plane, m ENU. Default 0.
    #[serde(default)]
    pub road_height_m: f64,
    /// `"centre"` (default), `"bottom"` or `"calibrated"`: see [`ContactModel`].
    #[serde(default)]
    pub contact: ContactModel,
    /// With `contact = "calibrated"`: the class of the vehicle whose box bottoms calibrated
    /// the pose (it needs an `objects.<class>` footprint).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration_class: Option<String>,
    /// Added to the camera's frame stamps to put them on the pack's clock, s. Default 0.
    #[serde(default)]
    pub time_offset_s: f64,
    /// Direction of the road the camera watches, degrees counter-clockwise from East (either
    /// direction of travel); needed when a kept class has `heading = "road"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub road_yaw_deg: Option<f64>,
    /// Spread of road-aligned headings about `road_yaw_deg` (lane changes, curvature),
    /// degrees. Default 5.
    #[serde(default = "CameraConfig::default_road_heading_sigma_deg")]
    pub road_heading_sigma_deg: f64,
    /// The `thesis` method only: the constant position sigma of every camera detection, m.
    /// Default 0.5 (the thesis prints no value; the passive thesis method's camera fix uses
    /// the same).
    #[serde(default = "CameraConfig::default_thesis_sigma_m")]
    pub thesis_sigma_m: f64,
}

impl CameraConfig {
    fn default_road_heading_sigma_deg() -> f64 {
        5.0
    }
    fn default_thesis_sigma_m() -> f64 {
        0.5
    }
    fn default_border_margin_px() -> f64 {
        2.0
    }
    fn default_border_inflation() -> f64 {
        3.0
    }
}

/// `[unit.radar]`: a road-side traffic radar, `world = P + R(theta) r` with `r` in the radar
/// frame (x along the boresight, y left).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RadarConfig {
    /// The radar's sensor id (`"rsu1_radar"`).
    pub id: String,
    /// `RADAR.toml` of this radar (from `infraloc calibrate radar --out`), relative to the pack
    /// file: its `px_m, py_m, theta_deg`, their sigmas (added to every return's covariance) and
    /// its `time_offset_s`. Give it or the three inline keys below, not both.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extrinsics_file: Option<String>,
    /// `P` east, m ENU (inline extrinsics).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub px_m: Option<f64>,
    /// `P` north, m ENU (inline extrinsics).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub py_m: Option<f64>,
    /// Boresight yaw `theta`, degrees counter-clockwise from East (inline extrinsics).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub theta_deg: Option<f64>,
    /// Full azimuth field of view, degrees (symmetric about the boresight), in (0, 180].
    pub fov_deg: f64,
    /// Farthest range kept, m.
    pub max_range_m: f64,
    /// Range sigma floor, m.
    pub range_sigma_m: f64,
    /// Range sigma per metre of range (a fraction). Default 0.
    #[serde(default)]
    pub range_sigma_per_m: f64,
    /// Azimuth sigma at the boresight, degrees (grows toward the edges of the field of view).
    pub azimuth_sigma_deg: f64,
    /// Radial-velocity sigma, m/s.
    pub range_rate_sigma_mps: f64,
    /// SNR at which the sigmas are `sqrt 2` times the floors above, dB (they grow as
    /// `sqrt(1 + knee / snr)`); absent: the floors whatever the SNR.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub low_snr_knee_db: Option<f64>,
    /// Whether detections carry the radial velocity to the tracker. Default true.
    #[serde(default = "RadarConfig::default_use_range_rate")]
    pub use_range_rate: bool,
    /// Added to the radar's frame stamps to put them on the pack's clock, s. Default: the
    /// `extrinsics_file`'s `time_offset_s` (the radar-to-RTK offset `calibrate radar --track`
    /// estimates, on-chip tracker lag included), else 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_offset_s: Option<f64>,
}

impl RadarConfig {
    fn default_use_range_rate() -> bool {
        true
    }
}

impl Config for PackConfig {
    fn validate(&self) -> Result<(), Error> {
        let top = Check::at("");
        non_empty(&top, "id", &self.id)?;
        origin(&self.origin)?;
        for (class, size) in &self.objects {
            let c = Check::at("objects").child(class);
            c.positive("length_m", size.length_m)?;
            c.positive("width_m", size.width_m)?;
            c.positive("height_m", size.height_m)?;
            c.in_range("length_sigma_m", size.length_sigma_m, 0.0, 0.5 * size.length_m)?;
            c.in_range("width_sigma_m", size.width_sigma_m, 0.0, 0.5 * size.width_m)?;
        }
        if self.unit.is_empty() {
            return Err(top.fail("unit", "a pack needs at least one [[unit]]"));
        }
        let mut unit_ids = BTreeSet::new();
        let mut sensor_ids = BTreeSet::new();
        for (i, u) in self.unit.iter().enumerate() {
            let c = Check::at(format!("unit[{i}]"));
            non_empty(&c, "id", &u.id)?;
            if !unit_ids.insert(u.id.as_str()) {
                return Err(c.fail("id", format!("`{}` is used by another unit", u.id)));
            }
            u.validate_position(&c)?;
            if u.camera.is_none() && u.radar.is_none() {
                return Err(c.fail("camera", "a unit needs a [unit.camera] or a [unit.radar]"));
            }
            if let Some(camera) = &u.camera {
                let cam = c.child("camera");
                non_empty(&cam, "id", &camera.id)?;
                if !sensor_ids.insert(camera.id.as_str()) {
                    return Err(
                        cam.fail("id", format!("`{}` is used by another sensor", camera.id))
                    );
                }
                camera.validate(&cam, &self.objects)?;
            }
            if let Some(r) = &u.radar {
                let rc = c.child("radar");
                non_empty(&rc, "id", &r.id)?;
                if !sensor_ids.insert(r.id.as_str()) {
                    return Err(rc.fail("id", format!("`{}` is used by another sensor", r.id)));
                }
                r.validate(&rc)?;
            }
        }
        Ok(())
    }
}

fn non_empty(c: &Check, k: &str, s: &str) -> Result<(), Error> {
    if s.trim().is_empty() { Err(c.fail(k, "must not be empty")) } else { Ok(()) }
}

fn origin(o: &OriginConfig) -> Result<Geodetic, Error> {
    geodetic(&Check::at("origin"), o.lat_deg, o.lon_deg, o.height_m)
}

/// A WGS84 position from degrees, its error naming the key under `c`.
fn geodetic(c: &Check, lat_deg: f64, lon_deg: f64, height_m: f64) -> Result<Geodetic, Error> {
    Geodetic::from_degrees(lat_deg, lon_deg, height_m).map_err(|e| {
        let k = match e {
            Error::Latitude(_) => "lat_deg",
            Error::Longitude(_) => "lon_deg",
            _ => "height_m",
        };
        c.fail(k, e.to_string())
    })
}

/// Puts a nested file's own error key (`fx`) under the key that holds it
/// (`unit[0].camera.intrinsics.fx`).
fn nested(c: &Check, holder: &str, e: Error) -> Error {
    match e {
        Error::Config { key, message } => c.child(holder).fail(&key, message),
        other => other,
    }
}

impl UnitConfig {
    fn validate_position(&self, c: &Check) -> Result<(), Error> {
        match (self.position_m, self.lat_deg, self.lon_deg, self.height_m) {
            (Some(p), None, None, None) => {
                for v in p {
                    c.finite("position_m", v)?;
                }
                Ok(())
            }
            (None, Some(lat), Some(lon), Some(h)) => geodetic(c, lat, lon, h).map(|_| ()),
            (Some(_), ..) => Err(c.fail(
                "position_m",
                "give either `position_m` or `lat_deg`/`lon_deg`/`height_m`, not both",
            )),
            (None, ..) => Err(c.fail(
                "position_m",
                "missing: give `position_m = [x, y, z]` (ENU m) or all of \
                 `lat_deg`, `lon_deg`, `height_m`",
            )),
        }
    }

    fn position(&self, ltp: &LocalTangentPlane, c: &Check) -> Result<Point3<Enu>, Error> {
        match (self.position_m, self.lat_deg, self.lon_deg, self.height_m) {
            (Some(p), ..) => Ok(Point3::from_array(p)),
            (None, Some(lat), Some(lon), Some(h)) => {
                Ok(ltp.enu_from_geodetic(&geodetic(c, lat, lon, h)?))
            }
            _ => self.validate_position(c).map(|_| Point3::origin()),
        }
    }
}

impl CameraConfig {
    fn validate(&self, c: &Check, objects: &BTreeMap<String, ObjectClass>) -> Result<(), Error> {
        match (&self.intrinsics_file, &self.intrinsics) {
            (Some(f), None) => non_empty(c, "intrinsics_file", f)?,
            (None, Some(k)) => k.validate().map_err(|e| nested(c, "intrinsics", e))?,
            (Some(_), Some(_)) => {
                return Err(
                    c.fail("intrinsics_file", "give `intrinsics_file` or `intrinsics`, not both")
                );
            }
            (None, None) => {
                return Err(
                    c.fail("intrinsics_file", "missing: give `intrinsics_file` or `intrinsics`")
                );
            }
        }
        match (&self.pose_file, &self.pose) {
            (Some(f), None) => non_empty(c, "pose_file", f)?,
            (None, Some(p)) => p.validate().map_err(|e| nested(c, "pose", e))?,
            (Some(_), Some(_)) => {
                return Err(c.fail("pose_file", "give `pose_file` or `pose`, not both"));
            }
            (None, None) => {
                return Err(c.fail("pose_file", "missing: give `pose_file` or `pose`"));
            }
        }
        c.positive("edge_sigma_px", self.edge_sigma_px)?;
        c.non_negative("border_margin_px", self.border_margin_px)?;
        if !(self.border_inflation.is_finite() && self.border_inflation >= 1.0) {
            return Err(c.fail(
                "border_inflation",
                format!("must be a finite number >= 1, got {}", self.border_inflation),
            ));
        }
        if self.classes.is_empty() {
            return Err(c.fail("classes", "must name at least one class"));
        }
        for class in &self.classes {
            if !objects.contains_key(class) {
                return Err(c.fail(
                    "classes",
                    format!("`{class}` has no footprint: add `[objects.{class}]` with `length_m`, `width_m`"),
                ));
            }
        }
        if let Some(class) = self
            .classes
            .iter()
            .find(|k| objects.get(*k).is_some_and(|o| o.heading == HeadingPrior::Road))
        {
            match self.road_yaw_deg {
                Some(y) => c.in_range("road_yaw_deg", y, -360.0, 360.0)?,
                None => {
                    return Err(c.fail(
                        "road_yaw_deg",
                        format!("missing: class `{class}` has heading = \"road\""),
                    ));
                }
            }
        }
        match (self.contact, &self.calibration_class) {
            (ContactModel::Calibrated, Some(k)) if !objects.contains_key(k) => {
                return Err(c.fail(
                    "calibration_class",
                    format!("`{k}` has no footprint: add `[objects.{k}]`"),
                ));
            }
            (ContactModel::Calibrated, None) => {
                return Err(c.fail(
                    "calibration_class",
                    "missing: contact = \"calibrated\" needs the calibration vehicle's class",
                ));
            }
            (ContactModel::Centre | ContactModel::Bottom, Some(_)) => {
                return Err(c.fail("calibration_class", "only with contact = \"calibrated\""));
            }
            _ => {}
        }
        c.in_range("road_heading_sigma_deg", self.road_heading_sigma_deg, 0.0, 45.0)?;
        c.in_range("min_score", self.min_score, 0.0, 1.0)?;
        c.finite("road_height_m", self.road_height_m)?;
        c.positive("thesis_sigma_m", self.thesis_sigma_m)?;
        c.in_range("time_offset_s", self.time_offset_s, -MAX_TIME_OFFSET_S, MAX_TIME_OFFSET_S)
    }

    fn resolve<F: PackFiles>(
        &self,
        c: &Check,
        files: &mut F,
        objects: &BTreeMap<String, ObjectClass>,
    ) -> Result<CameraSpec, F::Error> {
        let intrinsics = match (&self.intrinsics, &self.intrinsics_file) {
            (Some(k), _) => *k,
            (None, Some(path)) => {
                files.intrinsics(&FileRef { key: c.key("intrinsics_file"), path })?
            }
            (None, None) => return Err(c.fail("intrinsics_file", "missing").into()),
        };
        let pose = match (&self.pose, &self.pose_file) {
            (Some(p), _) => p.clone(),
            (None, Some(path)) => files.pose(&FileRef { key: c.key("pose_file"), path })?,
            (None, None) => return Err(c.fail("pose_file", "missing").into()),
        };
        Ok(CameraSpec {
            id: SensorId::new(&self.id),
            model: intrinsics.model(),
            enu_from_optical: pose.enu_from_optical(),
            pose_covariance: pose.pose_covariance_matrix(),
            edge_sigma_px: self.edge_sigma_px,
            border: self.border,
            border_margin_px: self.border_margin_px,
            border_inflation: self.border_inflation,
            classes: self
                .classes
                .iter()
                .filter_map(|k| objects.get(k).map(|s| (k.clone(), *s)))
                .collect(),
            min_score: self.min_score,
            road_height_m: self.road_height_m,
            contact: self.contact,
            calibration_class: self
                .calibration_class
                .as_ref()
                .and_then(|k| objects.get(k).copied()),
            road_yaw_rad: self.road_yaw_deg.map(f64::to_radians),
            road_heading_sigma_rad: self.road_heading_sigma_deg.to_radians(),
            time_offset: Duration::from_secs_f64(self.time_offset_s),
            thesis_sigma_m: self.thesis_sigma_m,
        })
    }
}

impl RadarConfig {
    fn validate(&self, c: &Check) -> Result<(), Error> {
        match (&self.extrinsics_file, self.px_m, self.py_m, self.theta_deg) {
            (Some(f), None, None, None) => non_empty(c, "extrinsics_file", f)?,
            (None, Some(px), Some(py), Some(theta)) => {
                c.finite("px_m", px)?;
                c.finite("py_m", py)?;
                c.in_range("theta_deg", theta, -360.0, 360.0)?;
            }
            (Some(_), ..) => {
                return Err(c.fail(
                    "extrinsics_file",
                    "give `extrinsics_file` or `px_m`/`py_m`/`theta_deg`, not both",
                ));
            }
            (None, ..) => {
                return Err(c.fail(
                    "extrinsics_file",
                    "missing: give `extrinsics_file` (RADAR.toml) or all of `px_m`, `py_m`, \
                     `theta_deg`",
                ));
            }
        }
        c.in_left_open_range("fov_deg", self.fov_deg, 0.0, MAX_FOV_DEG)?;
        c.positive("max_range_m", self.max_range_m)?;
        c.positive("range_sigma_m", self.range_sigma_m)?;
        c.non_negative("range_sigma_per_m", self.range_sigma_per_m)?;
        c.positive("azimuth_sigma_deg", self.azimuth_sigma_deg)?;
        c.positive("range_rate_sigma_mps", self.range_rate_sigma_mps)?;
        if let Some(k) = self.low_snr_knee_db {
            c.in_range("low_snr_knee_db", k, -50.0, 100.0)?;
        }
        if let Some(t) = self.time_offset_s {
            c.in_range("time_offset_s", t, -MAX_TIME_OFFSET_S, MAX_TIME_OFFSET_S)?;
        }
        Ok(())
    }

    fn resolve<F: PackFiles>(&self, c: &Check, files: &mut F) -> Result<RadarSpec, F::Error> {
        let file = match (&self.extrinsics_file, self.px_m, self.py_m, self.theta_deg) {
            (Some(path), ..) => {
                let f = files.radar(&FileRef { key: c.key("extrinsics_file"), path })?;
                let off = f.time_offset_s.unwrap_or(0.0);
                if off.is_nan() || off.abs() > MAX_TIME_OFFSET_S {
                    return Err(c
                        .fail(
                            "extrinsics_file",
                            format!("its time_offset_s {off} s is beyond +-{MAX_TIME_OFFSET_S} s"),
                        )
                        .into());
                }
                f
            }
            (None, Some(px_m), Some(py_m), Some(theta_deg)) => RadarExtrinsicsFile {
                px_m,
                py_m,
                theta_deg,
                sigma_px_m: None,
                sigma_py_m: None,
                sigma_theta_deg: None,
                time_offset_s: None,
                residual_rmse_m: None,
            },
            _ => return Err(c.fail("extrinsics_file", "missing").into()),
        };
        let sigmas = [file.sigma_px_m, file.sigma_py_m, file.sigma_theta_deg.map(f64::to_radians)];
        let extrinsics_cov = sigmas.iter().any(Option::is_some).then(|| {
            Matrix::<3, 3>::from_diagonal(&nalgebra::Vector3::from_fn(|i, _| {
                sigmas[i].unwrap_or(0.0).powi(2)
            }))
        });
        let offset_s = self.time_offset_s.or(file.time_offset_s).unwrap_or(0.0);
        Ok(RadarSpec {
            id: SensorId::new(&self.id),
            enu_from_radar: Pose2::new(file.px_m, file.py_m, file.theta_deg.to_radians()),
            extrinsics_cov,
            half_fov_rad: 0.5 * self.fov_deg.to_radians(),
            max_range_m: self.max_range_m,
            range_sigma_m: self.range_sigma_m,
            range_sigma_per_m: self.range_sigma_per_m,
            azimuth_sigma_rad: self.azimuth_sigma_deg.to_radians(),
            range_rate_sigma_mps: self.range_rate_sigma_mps,
            low_snr_knee_db: self.low_snr_knee_db,
            use_range_rate: self.use_range_rate,
            time_offset: Duration::from_secs_f64(offset_s),
        })
    }
}

impl PackConfig {
    /// Every file the config refers to, with the key that names it.
    pub fn file_references(&self) -> Vec<FileRef<'_>> {
        let mut out = Vec::new();
        for (i, u) in self.unit.iter().enumerate() {
            let c = Check::at(format!("unit[{i}]")).child("camera");
            if let Some(path) = u.camera.as_ref().and_then(|k| k.intrinsics_file.as_ref()) {
                out.push(FileRef { key: c.key("intrinsics_file"), path });
            }
            if let Some(path) = u.camera.as_ref().and_then(|k| k.pose_file.as_ref()) {
                out.push(FileRef { key: c.key("pose_file"), path });
            }
            if let Some(path) = u.radar.as_ref().and_then(|r| r.extrinsics_file.as_ref()) {
                let r = Check::at(format!("unit[{i}]")).child("radar");
                out.push(FileRef { key: r.key("extrinsics_file"), path });
            }
        }
        out
    }

    /// Resolves a validated config: referenced files loaded through `files`, WGS84 unit
    /// positions converted to the pack's ENU frame, and each camera's calibrated centre checked
    /// to be within [`MAX_CAMERA_FROM_UNIT_M`] of its unit (an error naming the pose key).
    pub fn resolve<F: PackFiles>(&self, files: &mut F) -> Result<ResolvedPack, F::Error> {
        let origin = origin(&self.origin)?;
        let ltp = LocalTangentPlane::new(origin);
        let mut units = Vec::with_capacity(self.unit.len());
        for (i, u) in self.unit.iter().enumerate() {
            let c = Check::at(format!("unit[{i}]"));
            let position = u.position(&ltp, &c)?;
            let camera = match &u.camera {
                Some(k) => Some(resolve_camera(k, &c, u, position, files, &self.objects)?),
                None => None,
            };
            units.push(ResolvedUnit {
                id: u.id.clone(),
                position,
                camera,
                radar: match &u.radar {
                    Some(r) => Some(r.resolve(&c.child("radar"), files)?),
                    None => None,
                },
            });
        }
        Ok(ResolvedPack { id: self.id.clone(), region: self.region.clone(), origin, units })
    }

    /// Resolves a config that refers to no file ([`InlineOnly`]).
    pub fn resolve_inline(&self) -> Result<ResolvedPack, Error> {
        self.resolve(&mut InlineOnly)
    }
}

/// Resolves unit `u`'s camera `k` (under key `c`), its calibrated centre checked to be within
/// [`MAX_CAMERA_FROM_UNIT_M`] of the unit's `position`.
fn resolve_camera<F: PackFiles>(
    k: &CameraConfig,
    c: &Check,
    u: &UnitConfig,
    position: Point3<Enu>,
    files: &mut F,
    objects: &BTreeMap<String, ObjectClass>,
) -> Result<CameraSpec, F::Error> {
    let cam = c.child("camera");
    let camera = k.resolve(&cam, files, objects)?;
    let off = (camera.enu_from_optical.origin().xy() - position.xy()).norm();
    if off > MAX_CAMERA_FROM_UNIT_M {
        let key = if k.pose.is_some() { "pose.camera_centre_m" } else { "pose_file" };
        return Err(cam
            .fail(
                key,
                format!(
                    "the camera centre is {off:.1} m from unit `{}` (at most \
                     {MAX_CAMERA_FROM_UNIT_M} m): a pose of another unit or origin?",
                    u.id
                ),
            )
            .into());
    }
    Ok(camera)
}

#[cfg(test)]
#[path = "config_tests.rs"]
mod tests;

//! Foxglove output: estimates and tracks as an MCAP file that Foxglove opens as a run — a map of
//! the estimated positions (`foxglove.LocationFix`), the vehicle's frame (`foxglove.FrameTransform`)
//! and the 3-D scene of boxes and covariance ellipses (`foxglove.SceneUpdate`).
//!
//! The messages are Foxglove's own schemas, JSON-encoded (message encoding `json`, schema
//! encoding `jsonschema`), which Foxglove reads as it reads its protobuf form; the schemas are
//! written here (the fields infraloc fills, with Foxglove's names), so no protobuf toolchain or
//! SDK dependency is needed (ARCHITECTURE.md, dependencies). Times are `{sec, nsec}` of the log
//! clock. The file is written through [`crate::atomic`]: nothing appears at the destination
//! unless the whole file was written.
//!
//! ```
//! use infraloc_io::foxglove::{FoxgloveWriter, LocationFix, Time};
//!
//! let path = std::env::temp_dir().join(format!("infraloc-foxglove-doc-{}.mcap", std::process::id()));
//! let mut w = FoxgloveWriter::create(&path)?;
//! let fix = LocationFix::new(Time::from_nanos(1_500_000_000), "ego", 30.6, -96.3, [0.04, 0.0, 0.01]);
//! w.location_fix("/infraloc/fix", &fix)?;
//! assert_eq!(w.finish()?, 1);
//! assert!(std::fs::metadata(&path)?.len() > 0);
//! # std::fs::remove_file(&path).ok();
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::collections::HashMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::MessageHeader;
use serde::Serialize;

use crate::IoError;
use crate::atomic::AtomicFile;

/// The probability inside a drawn covariance ellipse (2-D Gaussian): 95 %, the usual
/// confidence region.
pub const ELLIPSE_PROBABILITY: f64 = 0.95;
/// Height of a drawn covariance ellipse (a flattened sphere), m: thin enough to read as a disc on
/// the road, thick enough to render.
pub const ELLIPSE_THICKNESS_M: f64 = 0.05;
/// Target uncompressed chunk size of the written file, bytes.
const CHUNK_BYTES: u64 = 1024 * 1024;
/// Schema names (Foxglove's), the keys of [`SCHEMAS`].
const LOCATION_FIX: &str = "foxglove.LocationFix";
const FRAME_TRANSFORM: &str = "foxglove.FrameTransform";
const SCENE_UPDATE: &str = "foxglove.SceneUpdate";

/// A log-clock time as Foxglove writes it: whole seconds and nanoseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Time {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds, `0..1e9`.
    pub nsec: u32,
}

impl Time {
    /// From nanoseconds on the log clock (negative stamps clamp to 0, beyond `u32` seconds to
    /// the largest time: Foxglove's time is unsigned 32-bit seconds).
    pub fn from_nanos(ns: i64) -> Self {
        let ns = ns.max(0);
        let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
        Time { sec, nsec: (ns % 1_000_000_000) as u32 }
    }

    fn as_nanos(self) -> u64 {
        u64::from(self.sec) * 1_000_000_000 + u64::from(self.nsec)
    }
}

/// `foxglove.Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `foxglove.Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Quaternion {
    /// A rotation by `yaw_rad` about z (counter-clockwise from x = east).
    pub fn from_yaw(yaw_rad: f64) -> Self {
        let h = 0.5 * yaw_rad;
        Quaternion { x: 0.0, y: 0.0, z: h.sin(), w: h.cos() }
    }
}

/// `foxglove.Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Pose {
    /// Position, m.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
}

impl Pose {
    /// At `(x, y, z)` turned by `yaw_rad` about z.
    pub fn planar(x: f64, y: f64, z: f64, yaw_rad: f64) -> Self {
        Pose { position: Vector3 { x, y, z }, orientation: Quaternion::from_yaw(yaw_rad) }
    }
}

/// `foxglove.Color`, components in `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Color {
    /// Red.
    pub r: f64,
    /// Green.
    pub g: f64,
    /// Blue.
    pub b: f64,
    /// Opacity.
    pub a: f64,
}

/// `foxglove.LocationFix`: a WGS84 position with its ENU covariance (Foxglove's Map panel).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LocationFix {
    /// Stamp.
    pub timestamp: Time,
    /// The frame of the located point.
    pub frame_id: String,
    /// Latitude, degrees.
    pub latitude: f64,
    /// Longitude, degrees.
    pub longitude: f64,
    /// Altitude, m (0: infraloc localizes in the road plane).
    pub altitude: f64,
    /// ENU position covariance, row-major 3x3, m².
    pub position_covariance: [f64; 9],
    /// `0` unknown, `1` approximated, `2` diagonal known, `3` known.
    pub position_covariance_type: u8,
}

/// `position_covariance_type` KNOWN.
const COVARIANCE_KNOWN: u8 = 3;

impl LocationFix {
    /// A fix at `lat_deg, lon_deg` with the horizontal covariance `[var_e, cov_en, var_n]`, m²
    /// (the vertical variance is left 0 and the covariance marked known).
    pub fn new(
        timestamp: Time,
        frame_id: &str,
        lat_deg: f64,
        lon_deg: f64,
        cov_en: [f64; 3],
    ) -> Self {
        let [ee, en, nn] = cov_en;
        LocationFix {
            timestamp,
            frame_id: frame_id.to_string(),
            latitude: lat_deg,
            longitude: lon_deg,
            altitude: 0.0,
            position_covariance: [ee, en, 0.0, en, nn, 0.0, 0.0, 0.0, 0.0],
            position_covariance_type: COVARIANCE_KNOWN,
        }
    }
}

/// `foxglove.FrameTransform`: `child_frame_id`'s pose in `parent_frame_id`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameTransform {
    /// Stamp.
    pub timestamp: Time,
    /// The parent frame.
    pub parent_frame_id: String,
    /// The child frame.
    pub child_frame_id: String,
    /// The child's origin in the parent, m.
    pub translation: Vector3,
    /// The child's orientation in the parent.
    pub rotation: Quaternion,
}

/// `foxglove.CubePrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CubePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Extent along the cube's axes, m.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.SpherePrimitive` (an ellipsoid when `size` differs per axis).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpherePrimitive {
    /// Centre and orientation.
    pub pose: Pose,
    /// Diameters along the axes, m.
    pub size: Vector3,
    /// Colour.
    pub color: Color,
}

/// `foxglove.TextPrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TextPrimitive {
    /// Where.
    pub pose: Pose,
    /// Always face the camera.
    pub billboard: bool,
    /// Font size (px when `scale_invariant`).
    pub font_size: f64,
    /// Keep the size on screen.
    pub scale_invariant: bool,
    /// Colour.
    pub color: Color,
    /// The text.
    pub text: String,
}

/// `foxglove.KeyValuePair`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KeyValuePair {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// `foxglove.SceneEntity`: one object of the scene (the primitive kinds infraloc draws; the
/// others are written empty).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneEntity {
    /// Stamp.
    pub timestamp: Time,
    /// The frame the primitives are in.
    pub frame_id: String,
    /// Id, unique within the topic: an update with the same id replaces the entity.
    pub id: String,
    /// How long the entity shows without an update (`0`: until replaced or deleted).
    pub lifetime: Time,
    /// Move with the frame (`false`: stay where drawn).
    pub frame_locked: bool,
    /// Free key-value pairs (class, status).
    pub metadata: Vec<KeyValuePair>,
    /// Boxes.
    pub cubes: Vec<CubePrimitive>,
    /// Spheres and ellipsoids.
    pub spheres: Vec<SpherePrimitive>,
    /// Labels.
    pub texts: Vec<TextPrimitive>,
    /// Unused kinds, written empty.
    pub arrows: Vec<serde_json::Value>,
    /// Unused.
    pub cylinders: Vec<serde_json::Value>,
    /// Unused.
    pub lines: Vec<serde_json::Value>,
    /// Unused.
    pub triangles: Vec<serde_json::Value>,
    /// Unused.
    pub models: Vec<serde_json::Value>,
}

impl SceneEntity {
    /// An entity with no primitives yet.
    pub fn new(timestamp: Time, frame_id: &str, id: impl Into<String>, lifetime: Time) -> Self {
        SceneEntity {
            timestamp,
            frame_id: frame_id.to_string(),
            id: id.into(),
            lifetime,
            frame_locked: false,
            metadata: Vec::new(),
            cubes: Vec::new(),
            spheres: Vec::new(),
            texts: Vec::new(),
            arrows: Vec::new(),
            cylinders: Vec::new(),
            lines: Vec::new(),
            triangles: Vec::new(),
            models: Vec::new(),
        }
    }
}

/// `foxglove.SceneEntityDeletion`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneEntityDeletion {
    /// Stamp: entities older than it are deleted.
    pub timestamp: Time,
    /// `0`: the entity `id`; `1`: every entity.
    #[serde(rename = "type")]
    pub kind: u8,
    /// The entity's id (with `kind` 0).
    pub id: String,
}

/// `foxglove.SceneUpdate`: deletions, then new or replaced entities.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct SceneUpdate {
    /// Deletions.
    pub deletions: Vec<SceneEntityDeletion>,
    /// Entities.
    pub entities: Vec<SceneEntity>,
}

/// The covariance ellipse of a horizontal covariance `[var_x, cov_xy, var_y]` (m²) holding
/// [`ELLIPSE_PROBABILITY`]: `(major_m, minor_m, yaw_rad)`, the full axis lengths and the major
/// axis' direction. `None` unless the matrix is finite and positive semi-definite.
///
/// For a 2-D Gaussian, `P(d² <= k²) = 1 - exp(-k²/2)`, so the semi-axes are `k sqrt(lambda_i)`
/// with `k² = -2 ln(1 - p)`.
///
/// ```
/// use infraloc_io::foxglove::covariance_ellipse;
/// let (major, minor, yaw) = covariance_ellipse([4.0, 0.0, 1.0]).unwrap();
/// let k = (-2.0 * (1.0f64 - 0.95).ln()).sqrt();
/// assert!((major - 2.0 * k * 2.0).abs() < 1e-9 && (minor - 2.0 * k).abs() < 1e-9);
/// assert!(yaw.abs() < 1e-12);
/// assert!(covariance_ellipse([1.0, 2.0, 1.0]).is_none()); // not positive semi-definite
/// ```
pub fn covariance_ellipse(cov_xy: [f64; 3]) -> Option<(f64, f64, f64)> {
    let [a, b, c] = cov_xy;
    if !(a.is_finite() && b.is_finite() && c.is_finite()) {
        return None;
    }
    let mean = 0.5 * (a + c);
    let half_diff = 0.5 * (a - c);
    let r = half_diff.hypot(b);
    let (l1, l2) = (mean + r, mean - r);
    // Round-off may leave a singular matrix's smaller eigenvalue a hair below zero.
    let tolerance = 1e-12 * l1.abs().max(1.0);
    if l2 < -tolerance {
        return None;
    }
    let k = (-2.0 * (1.0 - ELLIPSE_PROBABILITY).ln()).sqrt();
    let yaw = 0.5 * (2.0 * b).atan2(a - c);
    Some((2.0 * k * l1.max(0.0).sqrt(), 2.0 * k * l2.max(0.0).sqrt(), yaw))
}

/// The JSON schemas of the messages (the fields written here, with Foxglove's names and types).
fn schema(name: &str) -> Option<serde_json::Value> {
    use serde_json::json;
    let time = json!({"type": "object", "properties": {
        "sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0}}});
    let vec3 = json!({"type": "object", "properties": {
        "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}});
    let quat = json!({"type": "object", "properties": {
        "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"},
        "w": {"type": "number"}}});
    let pose = json!({"type": "object", "properties": {"position": vec3, "orientation": quat}});
    let color = json!({"type": "object", "properties": {
        "r": {"type": "number"}, "g": {"type": "number"}, "b": {"type": "number"},
        "a": {"type": "number"}}});
    let shape = json!({"type": "object", "properties": {
        "pose": pose, "size": vec3, "color": color}});
    let any_array = json!({"type": "array", "items": {"type": "object"}});
    let s = match name {
        LOCATION_FIX => json!({
            "title": LOCATION_FIX,
            "description": "A navigation satellite fix for any Global Navigation Satellite System",
            "type": "object",
            "properties": {
                "timestamp": time, "frame_id": {"type": "string"},
                "latitude": {"type": "number"}, "longitude": {"type": "number"},
                "altitude": {"type": "number"},
                "position_covariance": {"type": "array", "items": {"type": "number"},
                                        "minItems": 9, "maxItems": 9},
                "position_covariance_type": {"type": "integer",
                    "oneOf": [{"const": 0, "title": "UNKNOWN"}, {"const": 1, "title": "APPROXIMATED"},
                              {"const": 2, "title": "DIAGONAL_KNOWN"}, {"const": 3, "title": "KNOWN"}]}
            }
        }),
        FRAME_TRANSFORM => json!({
            "title": FRAME_TRANSFORM,
            "description": "A transform between two reference frames in 3D space",
            "type": "object",
            "properties": {
                "timestamp": time, "parent_frame_id": {"type": "string"},
                "child_frame_id": {"type": "string"}, "translation": vec3, "rotation": quat
            }
        }),
        SCENE_UPDATE => json!({
            "title": SCENE_UPDATE,
            "description": "An update to the entities displayed in a 3D scene",
            "type": "object",
            "properties": {
                "deletions": {"type": "array", "items": {"type": "object", "properties": {
                    "timestamp": time, "type": {"type": "integer"}, "id": {"type": "string"}}}},
                "entities": {"type": "array", "items": {"type": "object", "properties": {
                    "timestamp": time, "frame_id": {"type": "string"}, "id": {"type": "string"},
                    "lifetime": time, "frame_locked": {"type": "boolean"},
                    "metadata": {"type": "array", "items": {"type": "object", "properties": {
                        "key": {"type": "string"}, "value": {"type": "string"}}}},
                    "cubes": {"type": "array", "items": shape},
                    "spheres": {"type": "array", "items": shape},
                    "texts": {"type": "array", "items": {"type": "object", "properties": {
                        "pose": pose, "billboard": {"type": "boolean"},
                        "font_size": {"type": "number"}, "scale_invariant": {"type": "boolean"},
                        "color": color, "text": {"type": "string"}}}},
                    "arrows": any_array, "cylinders": any_array, "lines": any_array,
                    "triangles": any_array, "models": any_array
                }}}
            }
        }),
        _ => return None,
    };
    Some(s)
}

/// A Foxglove MCAP file being written (see the module docs). Channels are made on first use,
/// one per topic; [`FoxgloveWriter::finish`] writes the summary and renames the file into place.
pub struct FoxgloveWriter {
    path: PathBuf,
    out: AtomicFile,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    schemas: HashMap<&'static str, u16>,
    channels: HashMap<String, (u16, &'static str, u32)>,
    messages: u64,
    scratch: Vec<u8>,
}

impl FoxgloveWriter {
    /// Starts writing `path` (its directory must exist); nothing at `path` changes until
    /// [`Self::finish`].
    pub fn create(path: impl AsRef<Path>) -> Result<Self, IoError> {
        let path = path.as_ref().to_path_buf();
        let out = AtomicFile::create(&path)?;
        let file = File::options()
            .write(true)
            .truncate(true)
            .open(out.temp_path())
            .map_err(|source| IoError::Io { path: path.clone(), source })?;
        let writer = mcap::WriteOptions::new()
            .profile("")
            .library(concat!("infraloc-io/", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .chunk_size(Some(CHUNK_BYTES))
            .create(BufWriter::new(file))
            .map_err(|e| log_err(&path, None, format!("cannot start the MCAP file: {e}")))?;
        Ok(FoxgloveWriter {
            path,
            out,
            writer: Some(writer),
            schemas: HashMap::new(),
            channels: HashMap::new(),
            messages: 0,
            scratch: Vec::with_capacity(4096),
        })
    }

    /// The destination path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes a `foxglove.LocationFix` on `topic`.
    pub fn location_fix(&mut self, topic: &str, msg: &LocationFix) -> Result<(), IoError> {
        self.write(topic, LOCATION_FIX, msg.timestamp, msg)
    }

    /// Writes a `foxglove.FrameTransform` on `topic` (Foxglove's convention: `/tf`).
    pub fn frame_transform(&mut self, topic: &str, msg: &FrameTransform) -> Result<(), IoError> {
        self.write(topic, FRAME_TRANSFORM, msg.timestamp, msg)
    }

    /// Writes a `foxglove.SceneUpdate` on `topic`, logged at `stamp`.
    pub fn scene_update(
        &mut self,
        topic: &str,
        stamp: Time,
        msg: &SceneUpdate,
    ) -> Result<(), IoError> {
        self.write(topic, SCENE_UPDATE, stamp, msg)
    }

    fn write<T: Serialize>(
        &mut self,
        topic: &str,
        schema_name: &'static str,
        stamp: Time,
        msg: &T,
    ) -> Result<(), IoError> {
        let path = self.path.clone();
        let err = |m: String| log_err(&path, Some(topic), m);
        let Some(writer) = self.writer.as_mut() else {
            return Err(err("the writer has already failed".into()));
        };
        let channel_id = match self.channels.get(topic) {
            Some(&(id, name, _)) if name == schema_name => id,
            Some((_, name, _)) => {
                return Err(err(format!(
                    "the topic already carries {name}; cannot also write {schema_name}"
                )));
            }
            None => {
                let schema_id = match self.schemas.get(schema_name) {
                    Some(&id) => id,
                    None => {
                        let text = schema(schema_name).map(|s| s.to_string()).unwrap_or_default();
                        let id = writer
                            .add_schema(schema_name, "jsonschema", text.as_bytes())
                            .map_err(|e| err(format!("cannot add the schema: {e}")))?;
                        self.schemas.insert(schema_name, id);
                        id
                    }
                };
                let id = writer
                    .add_channel(schema_id, topic, "json", &Default::default())
                    .map_err(|e| err(format!("cannot add the channel: {e}")))?;
                self.channels.insert(topic.to_string(), (id, schema_name, 0));
                id
            }
        };
        self.scratch.clear();
        serde_json::to_writer(&mut self.scratch, msg)
            .map_err(|e| err(format!("cannot encode the message: {e}")))?;
        let entry = self.channels.get_mut(topic).expect("the channel was just found or added");
        let sequence = entry.2;
        entry.2 = entry.2.wrapping_add(1);
        let time = stamp.as_nanos();
        let header = MessageHeader { channel_id, sequence, log_time: time, publish_time: time };
        if let Err(e) = writer.write_to_known_channel(&header, &self.scratch) {
            self.writer = None;
            return Err(err(format!("cannot write message: {e}")));
        }
        self.messages += 1;
        Ok(())
    }

    /// Finishes the file (summary, indexes, footer), flushes it and renames it into place;
    /// returns the number of messages written.
    pub fn finish(mut self) -> Result<u64, IoError> {
        let path = self.path.clone();
        let err = |m: String| log_err(&path, None, m);
        let Some(mut w) = self.writer.take() else {
            return Err(err("the writer has already failed".into()));
        };
        w.finish().map_err(|e| err(format!("cannot finish the MCAP file: {e}")))?;
        w.into_inner()
            .into_inner()
            .map_err(|e| err(format!("cannot flush: {}", e.error())))?
            .sync_all()
            .map_err(|source| IoError::Io { path: path.clone(), source })?;
        self.out.commit()?;
        Ok(self.messages)
    }
}

fn log_err(path: &Path, topic: Option<&str>, message: String) -> IoError {
    IoError::Log {
        path: path.to_path_buf(),
        channel: topic.map(str::to_string),
        offset: None,
        message,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_splits_and_clamps() {
        assert_eq!(Time::from_nanos(3_250_000_001), Time { sec: 3, nsec: 250_000_001 });
        assert_eq!(Time::from_nanos(-5), Time { sec: 0, nsec: 0 });
        assert_eq!(Time::from_nanos(i64::MAX).sec, u32::MAX);
    }

    #[test]
    fn ellipse_axes_follow_the_rotated_covariance() {
        // diag(9, 1) turned by 30 degrees.
        let th: f64 = 30f64.to_radians();
        let (c, s) = (th.cos(), th.sin());
        let (l1, l2) = (9.0, 1.0);
        let cov = [l1 * c * c + l2 * s * s, (l1 - l2) * c * s, l1 * s * s + l2 * c * c];
        let (major, minor, yaw) = covariance_ellipse(cov).unwrap();
        assert!((major / minor - 3.0).abs() < 1e-9);
        assert!((yaw - th).abs() < 1e-9);
        assert!(covariance_ellipse([f64::NAN, 0.0, 1.0]).is_none());
        assert!(covariance_ellipse([0.0, 0.0, 0.0]).is_some());
    }

    #[test]
    fn schemas_exist_for_every_kind_and_topics_keep_their_type() {
        for n in [LOCATION_FIX, FRAME_TRANSFORM, SCENE_UPDATE] {
            assert_eq!(schema(n).unwrap()["title"], n);
        }
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.mcap");
        let mut w = FoxgloveWriter::create(&path).unwrap();
        let fix = LocationFix::new(Time::default(), "ego", 1.0, 2.0, [1.0, 0.0, 1.0]);
        w.location_fix("/a", &fix).unwrap();
        let e = w.scene_update("/a", Time::default(), &SceneUpdate::default()).unwrap_err();
        assert!(e.to_string().contains("/a"), "{e}");
        assert!(!path.exists(), "nothing at the destination before finish");
        assert_eq!(w.finish().unwrap(), 1);
        let bytes = std::fs::read(&path).unwrap();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        assert_eq!(summary.channels.len(), 1);
        assert_eq!(summary.channels.values().next().unwrap().message_encoding, "json");
    }
}

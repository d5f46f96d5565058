#![doc = include_str!("README.md")]

pub mod cdr;
pub mod msgdef;
pub mod msgs;
mod reader;
mod writer;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use infraloc_core::geo::Geodetic;
use infraloc_core::stream::SensorFrame;

pub use msgs::MsgKind;
pub use reader::{Frames, LogReader, SKIPPED_EXAMPLES, SkippedFrames, TruthReader, TruthStates};
pub use writer::{LogCompression, LogWriteOptions, LogWriter, TruthWriter};

use crate::IoError;

/// The version of the log format this crate writes (stored in the `infraloc` metadata record).
/// Readers accept files of this version or older.
pub const FORMAT_VERSION: u32 = 1;

/// MCAP profile of the logs (the files are ROS 2 bags as far as MCAP tools are concerned).
pub const MCAP_PROFILE: &str = "ros2";

/// Name of the MCAP metadata record that identifies an infraloc file.
pub const METADATA_NAME: &str = "infraloc";

/// `kind` value of a sensor log's metadata record.
pub const KIND_SENSOR_LOG: &str = "sensor_log";

/// `kind` value of a ground-truth file's metadata record.
pub const KIND_TRUTH: &str = "truth";

/// What a log says about itself (stored in the MCAP metadata record `infraloc`).
#[derive(Debug, Clone, PartialEq)]
pub struct LogMetadata {
    /// WGS84 origin of the local ENU frame the log's ENU quantities refer to (the estimators'
    /// and the ground truth's `x` = east, `y` = north, metres).
    pub origin: Geodetic,
    /// Format version the file was written with. Writers always write [`FORMAT_VERSION`]
    /// whatever this says.
    pub format_version: u32,
    /// Free-form key/value pairs (scenario name, random seed, ...), stored as `extra.<key>`.
    pub extra: BTreeMap<String, String>,
}

impl LogMetadata {
    /// Metadata for a new log with this ENU origin, the current format version and no extras.
    pub fn new(origin: Geodetic) -> Self {
        LogMetadata { origin, format_version: FORMAT_VERSION, extra: BTreeMap::new() }
    }

    /// The key/value pairs of the `infraloc` metadata record for a file of `kind`.
    pub(crate) fn to_record(&self, kind: &str) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        m.insert("kind".into(), kind.into());
        m.insert("format_version".into(), FORMAT_VERSION.to_string());
        // `{}` on f64 prints the shortest text that parses back to the same bits.
        m.insert("origin_lat_rad".into(), self.origin.lat_rad.to_string());
        m.insert("origin_lon_rad".into(), self.origin.lon_rad.to_string());
        m.insert("origin_height_m".into(), self.origin.height_m.to_string());
        // For people and other tools only; the reader uses the radians.
        m.insert("origin_lat_deg".into(), self.origin.lat_rad.to_degrees().to_string());
        m.insert("origin_lon_deg".into(), self.origin.lon_rad.to_degrees().to_string());
        m.insert("writer".into(), concat!("infraloc-io/", env!("CARGO_PKG_VERSION")).into());
        for (k, v) in &self.extra {
            m.insert(format!("extra.{k}"), v.clone());
        }
        m
    }

    /// Parses the `infraloc` metadata record: returns the file's kind and its metadata.
    pub(crate) fn from_record(m: &BTreeMap<String, String>) -> Result<(String, Self), String> {
        let get = |k: &str| {
            m.get(k).ok_or_else(|| format!("metadata record `{METADATA_NAME}` lacks key `{k}`"))
        };
        let kind = get("kind")?.clone();
        let version: u32 = get("format_version")?
            .parse()
            .map_err(|_| format!("bad format_version {:?}", m["format_version"]))?;
        if version == 0 || version > FORMAT_VERSION {
            return Err(format!(
                "format version {version} is not supported (this reader knows 1..={FORMAT_VERSION}: \
                 written by a newer infraloc?)"
            ));
        }
        let num = |k: &str| -> Result<f64, String> {
            let s = get(k)?;
            let v: f64 = s.parse().map_err(|_| format!("key `{k}` = {s:?} is not a number"))?;
            if v.is_finite() { Ok(v) } else { Err(format!("key `{k}` = {s:?} is not finite")) }
        };
        let origin = Geodetic {
            lat_rad: num("origin_lat_rad")?,
            lon_rad: num("origin_lon_rad")?,
            height_m: num("origin_height_m")?,
        };
        let extra = m
            .iter()
            .filter_map(|(k, v)| k.strip_prefix("extra.").map(|k| (k.to_string(), v.clone())))
            .collect();
        Ok((kind, LogMetadata { origin, format_version: version, extra }))
    }
}

/// The conventional ground-truth file beside a sensor log: `run.mcap` -> `run.truth.mcap`.
///
/// ```
/// # use std::path::Path;
/// use infraloc_io::log::truth_path;
/// assert_eq!(truth_path(Path::new("out/run.mcap")), Path::new("out/run.truth.mcap"));
/// ```
pub fn truth_path(sensor_log: &Path) -> PathBuf {
    let stem = sensor_log.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    sensor_log.with_file_name(format!("{stem}.truth.mcap"))
}

/// Reads a whole sensor log into memory: its metadata and every frame in file order. For long
/// logs prefer [`LogReader::frames`], which streams.
pub fn read_all(path: impl AsRef<Path>) -> Result<(LogMetadata, Vec<SensorFrame>), IoError> {
    let mut reader = LogReader::open(path)?;
    let frames = reader.frames().collect::<Result<Vec<_>, _>>()?;
    Ok((reader.metadata().clone(), frames))
}

/// Reads a whole ground-truth file into memory (see [`TruthReader`]).
pub fn read_all_truth(
    path: impl AsRef<Path>,
) -> Result<(LogMetadata, Vec<infraloc_core::stream::TruthState>), IoError> {
    let mut reader = TruthReader::open(path)?;
    let states = reader.states().collect::<Result<Vec<_>, _>>()?;
    Ok((reader.metadata().clone(), states))
}

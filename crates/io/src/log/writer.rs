//! Writing sensor logs and ground-truth files.

use std::collections::HashMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use infraloc_core::stream::{SensorFrame, TruthState};
use infraloc_core::time::Timestamp;
use mcap::records::MessageHeader;

use super::cdr::CdrWriter;
use super::msgs::{self, MsgKind, TRUTH_TOPIC};
use super::{KIND_SENSOR_LOG, KIND_TRUTH, LogMetadata, MCAP_PROFILE, METADATA_NAME};
use crate::IoError;

/// Chunk compression of a written log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum LogCompression {
    /// zstd (the default; what `ros2 bag` and Foxglove use too).
    #[default]
    Zstd,
    /// No compression.
    None,
}

/// Options of [`LogWriter::create_with`] / [`TruthWriter::create_with`].
#[derive(Debug, Clone)]
#[non_exhaustive]
pub struct LogWriteOptions {
    /// Chunk compression (default zstd).
    pub compression: LogCompression,
    /// Target uncompressed chunk size, bytes (default 1 MiB). Readers hold about one chunk in
    /// memory.
    pub chunk_size: u64,
    /// Write raw radar points as the float64 `infraloc_msgs/msg/RadarPointArray` (lossless)
    /// instead of the standard float32 `radar_msgs/msg/RadarScan` (default `false`).
    pub lossless_radar_points: bool,
}

impl Default for LogWriteOptions {
    fn default() -> Self {
        LogWriteOptions {
            compression: LogCompression::Zstd,
            chunk_size: 1024 * 1024,
            lossless_radar_points: false,
        }
    }
}

impl LogWriteOptions {
    /// Sets the chunk compression.
    pub fn compression(mut self, compression: LogCompression) -> Self {
        self.compression = compression;
        self
    }
    /// Sets the target uncompressed chunk size, bytes (at least 4 KiB is used).
    pub fn chunk_size(mut self, bytes: u64) -> Self {
        self.chunk_size = bytes.max(4096);
        self
    }
    /// Chooses lossless float64 radar points (see [`LogWriteOptions::lossless_radar_points`]).
    pub fn lossless_radar_points(mut self, lossless: bool) -> Self {
        self.lossless_radar_points = lossless;
        self
    }
}

/// The MCAP file under construction, shared by both writers.
struct McapSink {
    path: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    schemas: HashMap<MsgKind, u16>,
    sequences: HashMap<u16, u32>,
    scratch: Vec<u8>,
}

impl McapSink {
    fn create(
        path: &Path,
        meta: &LogMetadata,
        kind: &str,
        opts: &LogWriteOptions,
    ) -> Result<Self, IoError> {
        let err = |message: String| IoError::Log {
            path: path.to_path_buf(),
            channel: None,
            offset: None,
            message,
        };
        let file = File::create(path)
            .map_err(|source| IoError::Io { path: path.to_path_buf(), source })?;
        let options = mcap::WriteOptions::new()
            .profile(MCAP_PROFILE)
            .library(concat!("infraloc-io/", env!("CARGO_PKG_VERSION")))
            .compression(match opts.compression {
                LogCompression::Zstd => Some(mcap::Compression::Zstd),
                LogCompression::None => None,
            })
            .compression_threads(0)
            .chunk_size(Some(opts.chunk_size));
        let mut writer = options
            .create(BufWriter::with_capacity(256 * 1024, file))
            .map_err(|e| err(format!("cannot start the MCAP file: {e}")))?;
        // The identifying metadata goes first, so a streaming reader sees it before any message.
        writer
            .write_metadata(&mcap::records::Metadata {
                name: METADATA_NAME.into(),
                metadata: meta.to_record(kind),
            })
            .map_err(|e| err(format!("cannot write the metadata record: {e}")))?;
        Ok(McapSink {
            path: path.to_path_buf(),
            writer: Some(writer),
            schemas: HashMap::new(),
            sequences: HashMap::new(),
            scratch: Vec::with_capacity(4096),
        })
    }

    fn err(&self, channel: Option<&str>, message: String) -> IoError {
        IoError::Log {
            path: self.path.clone(),
            channel: channel.map(str::to_string),
            offset: None,
            message,
        }
    }

    fn writer(&mut self) -> Result<&mut mcap::Writer<BufWriter<File>>, IoError> {
        match self.writer.as_mut() {
            Some(w) => Ok(w),
            None => Err(IoError::Log {
                path: self.path.clone(),
                channel: None,
                offset: None,
                message: "the writer has already failed or finished".into(),
            }),
        }
    }

    fn add_channel(&mut self, kind: MsgKind, topic: &str) -> Result<u16, IoError> {
        let schema_id = match self.schemas.get(&kind) {
            Some(&id) => id,
            None => {
                let text = kind.schema_text();
                let id = self
                    .writer()?
                    .add_schema(kind.schema_name(), "ros2msg", text.as_bytes())
                    .map_err(|e| self.err(Some(topic), format!("cannot add the schema: {e}")))?;
                self.schemas.insert(kind, id);
                id
            }
        };
        self.writer()?
            .add_channel(schema_id, topic, "cdr", &Default::default())
            .map_err(|e| self.err(Some(topic), format!("cannot add the channel: {e}")))
    }

    fn write(
        &mut self,
        channel_id: u16,
        topic: &str,
        stamp: Timestamp,
        payload: &[u8],
    ) -> Result<(), IoError> {
        let time = u64::try_from(stamp.as_nanos()).map_err(|_| {
            self.err(
                Some(topic),
                format!(
                    "timestamp {} ns is negative; MCAP log times are unsigned",
                    stamp.as_nanos()
                ),
            )
        })?;
        let seq = self.sequences.entry(channel_id).or_insert(0);
        let sequence = *seq;
        *seq = seq.wrapping_add(1);
        let header = MessageHeader { channel_id, sequence, log_time: time, publish_time: time };
        let result = self.writer()?.write_to_known_channel(&header, payload);
        if let Err(e) = result {
            self.writer = None;
            return Err(self.err(Some(topic), format!("cannot write message: {e}")));
        }
        Ok(())
    }

    fn finish(mut self) -> Result<(), IoError> {
        let Some(mut w) = self.writer.take() else {
            return Err(self.err(None, "the writer has already failed".into()));
        };
        w.finish().map_err(|e| self.err(None, format!("cannot finish the MCAP file: {e}")))?;
        w.into_inner()
            .into_inner()
            .map_err(|e| self.err(None, format!("cannot flush: {}", e.error())))?;
        Ok(())
    }
}

/// The constructors and `path` of both writers (each holds its [`McapSink`] in `sink`): the file
/// is started as kind `$kind`, then `$build` makes the writer from the sink and the options.
macro_rules! writer_constructors {
    (
        $(#[$create_doc:meta])*
        create;
        $(#[$with_doc:meta])*
        create_with($kind:expr) |$sink:ident, $options:ident| $build:expr
    ) => {
        $(#[$create_doc])*
        pub fn create(path: impl AsRef<Path>, meta: &LogMetadata) -> Result<Self, IoError> {
            Self::create_with(path, meta, &LogWriteOptions::default())
        }

        $(#[$with_doc])*
        pub fn create_with(
            path: impl AsRef<Path>,
            meta: &LogMetadata,
            options: &LogWriteOptions,
        ) -> Result<Self, IoError> {
            let $sink = McapSink::create(path.as_ref(), meta, $kind, options)?;
            let $options = options;
            Ok($build)
        }

        /// The file being written.
        pub fn path(&self) -> &Path {
            &self.sink.path
        }
    };
}

/// Writes a sensor log: an MCAP file of ROS 2 (CDR) messages, one channel per sensor and
/// message kind, with topic `/<sensor id>/<kind>` (see the [module docs](crate::log)).
///
/// Frames are written in the order given (file order is the order [`LogReader`] yields them;
/// nothing is sorted). A frame that cannot be encoded (a NaN, a negative timestamp, an empty
/// sensor id...) is refused with an error and leaves the log as it was; an I/O error leaves the
/// writer failed. Call [`LogWriter::finish`]: dropping the writer also finishes the file, but
/// silently ignores errors.
///
/// [`LogReader`]: super::LogReader
///
/// ```
/// use infraloc_core::geo::Geodetic;
/// use infraloc_core::stream::{FrameData, SensorFrame, SensorId, WheelSpeed};
/// use infraloc_core::time::Timestamp;
/// use infraloc_io::log::{LogMetadata, LogReader, LogWriter};
///
/// let path = std::env::temp_dir().join(format!("infraloc-doc-writer-{}.mcap", std::process::id()));
/// let origin = Geodetic { lat_rad: 30.6f64.to_radians(), lon_rad: (-96.3f64).to_radians(), height_m: 100.0 };
/// let mut log = LogWriter::create(&path, &LogMetadata::new(origin))?;
/// for k in 0..10 {
///     log.write(&SensorFrame {
///         stamp: Timestamp::from_nanos(k * 10_000_000),
///         sensor: SensorId::new("can"),
///         data: FrameData::WheelSpeed(WheelSpeed { speed_mps: 13.4 }),
///     })?;
/// }
/// log.finish()?;
///
/// let mut reader = LogReader::open(&path)?;
/// assert_eq!(reader.metadata().origin, origin);
/// assert_eq!(reader.frames().count(), 10);
/// # std::fs::remove_file(&path).ok();
/// # Ok::<(), infraloc_io::IoError>(())
/// ```
pub struct LogWriter {
    sink: McapSink,
    lossless_radar: bool,
    /// Channel id by sensor id and kind.
    channels: HashMap<String, HashMap<MsgKind, u16>>,
    /// Topic by channel id.
    topics: HashMap<u16, String>,
}

impl std::fmt::Debug for LogWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LogWriter")
            .field("path", &self.sink.path)
            .field("channels", &self.topics.len())
            .finish_non_exhaustive()
    }
}

fn check_sensor_id(id: &str) -> Result<(), String> {
    if id.is_empty() {
        return Err("the sensor id is empty".into());
    }
    if let Some(c) = id.chars().find(|c| *c == '/' || c.is_whitespace() || c.is_control()) {
        return Err(format!(
            "sensor id {id:?} contains {c:?}; it must be usable as a topic name component"
        ));
    }
    Ok(())
}

impl LogWriter {
    writer_constructors! {
        /// Creates (truncating) a sensor log at `path` with default options (zstd chunks of 1 MiB,
        /// standard float32 `radar_msgs/msg/RadarScan` for radar points).
        create;
        /// Creates (truncating) a sensor log at `path` with the given options.
        create_with(KIND_SENSOR_LOG) |sink, options| LogWriter {
            sink,
            lossless_radar: options.lossless_radar_points,
            channels: HashMap::new(),
            topics: HashMap::new(),
        }
    }

    /// Appends one frame. Its MCAP log and publish times are its stamp.
    pub fn write(&mut self, frame: &SensorFrame) -> Result<(), IoError> {
        let kind = msgs::kind_of(&frame.data, self.lossless_radar)
            .map_err(|e| self.sink.err(None, e.0))?;
        let sensor = frame.sensor.as_str();
        if frame.stamp.as_nanos() < 0 {
            return Err(self.sink.err(
                Some(&format!("/{sensor}/{}", kind.topic_suffix())),
                format!(
                    "frame not written: timestamp {} ns is negative; MCAP log times are unsigned",
                    frame.stamp.as_nanos()
                ),
            ));
        }
        // Encode first: a frame that cannot be encoded leaves the file untouched (no channel).
        let mut w = CdrWriter::with_buffer(std::mem::take(&mut self.sink.scratch));
        let encoded = msgs::encode_frame(&mut w, kind, frame);
        let payload = w.into_bytes();
        let result = match encoded {
            Ok(()) => self.write_payload(sensor, kind, frame, &payload),
            Err(e) => Err(self.sink.err(
                Some(&format!("/{sensor}/{}", kind.topic_suffix())),
                format!("frame at {} ns not written: {}", frame.stamp.as_nanos(), e.0),
            )),
        };
        self.sink.scratch = payload;
        result
    }

    fn write_payload(
        &mut self,
        sensor: &str,
        kind: MsgKind,
        frame: &SensorFrame,
        payload: &[u8],
    ) -> Result<(), IoError> {
        let known = self.channels.get(sensor).and_then(|by_kind| by_kind.get(&kind)).copied();
        let channel_id = match known {
            Some(id) => id,
            None => {
                let topic = format!("/{sensor}/{}", kind.topic_suffix());
                check_sensor_id(sensor).map_err(|m| self.sink.err(Some(&topic), m))?;
                let id = self.sink.add_channel(kind, &topic)?;
                self.channels.entry(sensor.to_string()).or_default().insert(kind, id);
                self.topics.insert(id, topic);
                id
            }
        };
        let topic = self.topics.get(&channel_id).map_or("", String::as_str);
        self.sink.write(channel_id, topic, frame.stamp, payload)
    }

    /// Finishes the file (summary, indexes, footer) and flushes it to disk.
    pub fn finish(self) -> Result<(), IoError> {
        self.sink.finish()
    }
}

/// Writes a ground-truth file: `nav_msgs/msg/Odometry` on topic `/truth/odometry`, in a file
/// separate from the sensor log (by convention [`truth_path`](super::truth_path)) that
/// estimators never open; [`LogReader`](super::LogReader) refuses it.
///
/// ```
/// use infraloc_core::geo::Geodetic;
/// use infraloc_core::stream::TruthState;
/// use infraloc_core::time::Timestamp;
/// use infraloc_io::log::{LogMetadata, LogReader, TruthReader, TruthWriter};
///
/// let path = std::env::temp_dir().join(format!("infraloc-doc-truth-{}.truth.mcap", std::process::id()));
/// let meta = LogMetadata::new(Geodetic { lat_rad: 0.5, lon_rad: -1.7, height_m: 80.0 });
/// let mut truth = TruthWriter::create(&path, &meta)?;
/// truth.write(&TruthState {
///     stamp: Timestamp::from_nanos(0),
///     x_m: 1.0, y_m: 2.0, yaw_rad: 0.25, speed_mps: 10.0, yaw_rate_radps: 0.0,
/// })?;
/// truth.finish()?;
///
/// assert!(LogReader::open(&path).is_err()); // estimators cannot read ground truth
/// let mut reader = TruthReader::open(&path)?;
/// let state = reader.states().next().unwrap()?;
/// assert!((state.yaw_rad - 0.25).abs() < 1e-15);
/// # std::fs::remove_file(&path).ok();
/// # Ok::<(), infraloc_io::IoError>(())
/// ```
pub struct TruthWriter {
    sink: McapSink,
    channel: Option<u16>,
}

impl std::fmt::Debug for TruthWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TruthWriter").field("path", &self.sink.path).finish_non_exhaustive()
    }
}

impl TruthWriter {
    writer_constructors! {
        /// Creates (truncating) a ground-truth file at `path` with default options.
        create;
        /// Creates (truncating) a ground-truth file at `path` with the given options (the radar
        /// option does not apply).
        create_with(KIND_TRUTH) |sink, _options| TruthWriter { sink, channel: None }
    }

    /// Appends one ground-truth state (pose in the ENU frame of the metadata's origin).
    pub fn write(&mut self, state: &TruthState) -> Result<(), IoError> {
        let mut w = CdrWriter::with_buffer(std::mem::take(&mut self.sink.scratch));
        let encoded = msgs::encode_truth(&mut w, state);
        let payload = w.into_bytes();
        let result = match encoded {
            Ok(()) => self.write_payload(state, &payload),
            Err(e) => Err(self.sink.err(
                Some(TRUTH_TOPIC),
                format!("state at {} ns not written: {}", state.stamp.as_nanos(), e.0),
            )),
        };
        self.sink.scratch = payload;
        result
    }

    fn write_payload(&mut self, state: &TruthState, payload: &[u8]) -> Result<(), IoError> {
        if state.stamp.as_nanos() < 0 {
            return Err(self.sink.err(
                Some(TRUTH_TOPIC),
                format!(
                    "state not written: timestamp {} ns is negative; MCAP log times are unsigned",
                    state.stamp.as_nanos()
                ),
            ));
        }
        let channel = match self.channel {
            Some(c) => c,
            None => {
                let c = self.sink.add_channel(MsgKind::Odometry, TRUTH_TOPIC)?;
                self.channel = Some(c);
                c
            }
        };
        self.sink.write(channel, TRUTH_TOPIC, state.stamp, payload)
    }

    /// Finishes the file and flushes it to disk.
    pub fn finish(self) -> Result<(), IoError> {
        self.sink.finish()
    }
}

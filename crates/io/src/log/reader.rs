//! Streaming readers of sensor logs and ground-truth files.
//!
//! The file is read sequentially through a 64 KiB [`BufReader`] into mcap's sans-io
//! [`LinearReader`]: no mmap, no index, no seeking. The reader holds at most one chunk
//! (compressed and decompressed, about 2 x the writer's chunk size, 1 MiB by default) plus the
//! schema and channel records, whatever the length of the log. Chunk CRCs are checked before any
//! message of the chunk is yielded, so a corrupt chunk yields an error, not wrong frames.

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, Read};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use infraloc_core::stream::{SensorFrame, TruthState};
use mcap::McapError;
use mcap::records::{Record, op};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::cdr::CdrError;
use super::msgdef::Schema;
use super::msgs::{self, MsgKind};
use super::{KIND_SENSOR_LOG, KIND_TRUTH, LogMetadata, METADATA_NAME};
use crate::IoError;

/// Largest record or chunk the reader accepts, bytes (a corrupt length field cannot make it
/// allocate more).
const RECORD_LENGTH_LIMIT: usize = 256 * 1024 * 1024;
/// Largest single read handed to the MCAP parser, bytes.
const MAX_READ: usize = 1024 * 1024;

fn record_name(opcode: u8) -> &'static str {
    match opcode {
        op::HEADER => "header",
        op::FOOTER => "footer",
        op::SCHEMA => "schema",
        op::CHANNEL => "channel",
        op::MESSAGE => "message",
        op::CHUNK => "chunk",
        op::MESSAGE_INDEX => "message index",
        op::CHUNK_INDEX => "chunk index",
        op::ATTACHMENT => "attachment",
        op::ATTACHMENT_INDEX => "attachment index",
        op::STATISTICS => "statistics",
        op::METADATA => "metadata",
        op::METADATA_INDEX => "metadata index",
        op::SUMMARY_OFFSET => "summary offset",
        op::DATA_END => "data end",
        _ => "unknown",
    }
}

/// Follows the top-level record framing of the bytes fed to the parser, to name the file offset
/// of the record being parsed in error messages.
#[derive(Debug)]
struct RecordTracker {
    pos: u64,
    state: TrackState,
    record_start: u64,
    record_opcode: Option<u8>,
}

#[derive(Debug)]
enum TrackState {
    Magic { left: u64 },
    Head { have: usize, buf: [u8; 9] },
    Body { left: u64 },
}

impl RecordTracker {
    fn new() -> Self {
        RecordTracker {
            pos: 0,
            state: TrackState::Magic { left: 8 },
            record_start: 0,
            record_opcode: None,
        }
    }

    fn feed(&mut self, mut data: &[u8]) {
        while !data.is_empty() {
            match &mut self.state {
                TrackState::Magic { left } => {
                    let n = (*left).min(data.len() as u64);
                    *left -= n;
                    self.pos += n;
                    data = &data[n as usize..];
                    if *left == 0 {
                        self.state = TrackState::Head { have: 0, buf: [0; 9] };
                    }
                }
                TrackState::Head { have, buf } => {
                    if *have == 0 {
                        self.record_start = self.pos;
                        self.record_opcode = None;
                    }
                    let n = (9 - *have).min(data.len());
                    buf[*have..*have + n].copy_from_slice(&data[..n]);
                    *have += n;
                    self.pos += n as u64;
                    data = &data[n..];
                    if *have == 9 {
                        let opcode = buf[0];
                        let len = u64::from_le_bytes(buf[1..9].try_into().unwrap_or([0; 8]));
                        self.record_opcode = Some(opcode);
                        self.state = if len > 0 {
                            TrackState::Body { left: len }
                        } else {
                            self.after_record(opcode)
                        };
                    }
                }
                TrackState::Body { left } => {
                    let n = (*left).min(data.len() as u64);
                    *left -= n;
                    self.pos += n;
                    data = &data[n as usize..];
                    if *left == 0 {
                        self.state = self.after_record(self.record_opcode.unwrap_or(0));
                    }
                }
            }
        }
    }

    fn after_record(&self, opcode: u8) -> TrackState {
        if opcode == op::FOOTER {
            TrackState::Magic { left: 8 }
        } else {
            TrackState::Head { have: 0, buf: [0; 9] }
        }
    }

    fn describe(&self) -> String {
        match self.record_opcode {
            Some(o) => format!("{} record at byte {}", record_name(o), self.record_start),
            None if self.pos <= 8 => "file magic".to_string(),
            None => format!("record header at byte {}", self.record_start),
        }
    }
}

/// What a channel's messages decode as, or why they cannot be.
#[derive(Debug, Clone)]
struct ChannelInfo {
    topic: String,
    kind: Result<MsgKind, String>,
}

#[derive(Debug, Clone)]
struct SchemaInfo {
    name: String,
    encoding: String,
    data: Vec<u8>,
}

/// The MCAP side of both readers.
struct McapSource {
    path: PathBuf,
    file: BufReader<File>,
    reader: LinearReader,
    tracker: RecordTracker,
    schemas: HashMap<u16, SchemaInfo>,
    channels: HashMap<u16, ChannelInfo>,
    layouts: HashMap<MsgKind, String>,
    past_data_end: bool,
    done: bool,
    messages: u64,
    /// The log times of the messages since the last message index: the chunk being read, whose
    /// index records come right after its messages.
    chunk_log_times: std::collections::BTreeSet<u64>,
    /// A message index has been read since the last message (the next message starts a chunk).
    indexed: bool,
    /// The payload of the last message event.
    payload: Vec<u8>,
    /// Messages dropped for a NaN or infinite field (sensor logs only).
    skipped: SkippedFrames,
}

/// How many sensor frames a [`LogReader`] dropped because a field was NaN or infinite, with the
/// first few of them described (channel, message number, log time, field). A bad value in one
/// frame is a documented recovery (the frame is dropped and counted), not the end of the run.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SkippedFrames {
    /// Frames dropped.
    pub count: u64,
    /// The first [`SKIPPED_EXAMPLES`] of them, described.
    pub examples: Vec<String>,
}

/// How many dropped frames [`SkippedFrames`] describes.
pub const SKIPPED_EXAMPLES: usize = 10;

enum Event {
    Metadata(String, std::collections::BTreeMap<String, String>),
    /// A message on this channel, its payload in `McapSource::payload`.
    Message {
        channel_id: u16,
        log_time: u64,
    },
    DataEnd,
}

impl McapSource {
    fn open(path: &Path) -> Result<Self, IoError> {
        let file =
            File::open(path).map_err(|source| IoError::Io { path: path.to_path_buf(), source })?;
        let options = LinearReaderOptions::default()
            .with_prevalidate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_record_length_limit(RECORD_LENGTH_LIMIT);
        Ok(McapSource {
            path: path.to_path_buf(),
            file: BufReader::with_capacity(64 * 1024, file),
            reader: LinearReader::new_with_options(options),
            tracker: RecordTracker::new(),
            schemas: HashMap::new(),
            channels: HashMap::new(),
            layouts: HashMap::new(),
            past_data_end: false,
            done: false,
            messages: 0,
            chunk_log_times: std::collections::BTreeSet::new(),
            indexed: false,
            payload: Vec::with_capacity(4096),
            skipped: SkippedFrames::default(),
        })
    }

    fn error(&self, channel: Option<&str>, offset: Option<u64>, message: String) -> IoError {
        IoError::Log {
            path: self.path.clone(),
            channel: channel.map(str::to_string),
            offset,
            message,
        }
    }

    /// An error of the MCAP layer, placed in the record being parsed.
    fn mcap_error(&self, e: &McapError) -> IoError {
        match e {
            McapError::UnexpectedEof => self.error(
                None,
                Some(self.tracker.pos),
                format!(
                    "file ends at byte {} inside the {} (truncated file?)",
                    self.tracker.pos,
                    self.tracker.describe()
                ),
            ),
            McapError::BadDataCrc { .. } => self.error(
                None,
                Some(self.tracker.record_start),
                format!(
                    "the data section (bytes 0..{}) is corrupt: {e}",
                    self.tracker.record_start
                ),
            ),
            McapError::BadChunkCrc { .. } => self.error(
                None,
                Some(self.tracker.record_start),
                format!("corrupt {}: {e}; none of its messages were read", self.tracker.describe()),
            ),
            other => self.error(
                None,
                Some(self.tracker.record_start),
                format!("corrupt {}: {other}", self.tracker.describe()),
            ),
        }
    }

    fn fail(&mut self, e: IoError) -> IoError {
        self.done = true;
        e
    }

    fn resolve_channel(
        &mut self,
        schema_id: u16,
        message_encoding: &str,
    ) -> Result<MsgKind, String> {
        if message_encoding != "cdr" {
            return Err(format!(
                "message encoding {message_encoding:?} is not supported (only \"cdr\")"
            ));
        }
        let Some(schema) = self.schemas.get(&schema_id) else {
            return Err(format!("the channel's schema (id {schema_id}) is not in the file"));
        };
        if schema.encoding != "ros2msg" {
            return Err(format!(
                "schema {} has encoding {:?}; only \"ros2msg\" is supported",
                schema.name, schema.encoding
            ));
        }
        let Some(kind) = MsgKind::from_schema_name(&schema.name) else {
            let known: Vec<&str> = MsgKind::ALL.iter().map(|k| k.schema_name()).collect();
            return Err(format!(
                "unknown schema {}: infraloc reads only {}",
                schema.name,
                known.join(", ")
            ));
        };
        let text = std::str::from_utf8(&schema.data)
            .map_err(|_| format!("schema {} text is not UTF-8", schema.name))?;
        let parsed = Schema::parse(&schema.name, text)
            .map_err(|e| format!("schema {} does not parse: {e}", schema.name))?;
        let layout = parsed.layout().map_err(|e| format!("schema {}: {e}", schema.name))?;
        let expected = self.layouts.entry(kind).or_insert_with(|| kind.layout());
        if layout != *expected {
            return Err(format!(
                "schema {} has a field layout infraloc does not decode: file has {layout}, \
                 expected {expected}",
                schema.name
            ));
        }
        Ok(kind)
    }

    /// The next metadata record, message or data end, in file order; `None` at the end.
    fn next_event(&mut self) -> Option<Result<Event, IoError>> {
        if self.done {
            return None;
        }
        loop {
            let reader = &mut self.reader;
            let event = catch_unwind(AssertUnwindSafe(move || {
                let reader = reader; // moved in: makes the closure FnOnce
                reader.next_event()
            }));
            let event = match event {
                Ok(e) => e,
                Err(_) => {
                    let e = self.error(
                        None,
                        Some(self.tracker.record_start),
                        format!("the MCAP parser failed on the {}", self.tracker.describe()),
                    );
                    return Some(Err(self.fail(e)));
                }
            };
            let Some(event) = event else {
                self.done = true;
                return None;
            };
            let event = match event {
                Ok(e) => e,
                Err(e) => {
                    let e = self.mcap_error(&e);
                    return Some(Err(self.fail(e)));
                }
            };
            match event {
                LinearReadEvent::ReadRequest(need) => {
                    let n = need.clamp(1, MAX_READ);
                    let buf = self.reader.insert(n);
                    let got = loop {
                        match self.file.read(buf) {
                            Ok(k) => break Ok(k),
                            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                            Err(e) => break Err(e),
                        }
                    };
                    match got {
                        Ok(k) => {
                            self.tracker.feed(&buf[..k]);
                            self.reader.notify_read(k);
                        }
                        Err(e) => {
                            let e = self.error(
                                None,
                                Some(self.tracker.pos),
                                format!("read error: {e}"),
                            );
                            return Some(Err(self.fail(e)));
                        }
                    }
                }
                LinearReadEvent::Record { opcode, data } => {
                    if opcode == op::DATA_END {
                        self.past_data_end = true;
                        return Some(Ok(Event::DataEnd));
                    }
                    if self.past_data_end {
                        // Summary section: repeats of schemas/channels and indexes; the
                        // parser still checks its framing, CRC and the end magic.
                        continue;
                    }
                    let record = match mcap::parse_record(opcode, data) {
                        Ok(r) => r,
                        Err(e) => {
                            let e = self.mcap_error(&e);
                            return Some(Err(self.fail(e)));
                        }
                    };
                    match record {
                        Record::Schema { header, data } => {
                            self.schemas.insert(
                                header.id,
                                SchemaInfo {
                                    name: header.name,
                                    encoding: header.encoding,
                                    data: data.into_owned(),
                                },
                            );
                        }
                        Record::Channel(ch) => {
                            let kind = self.resolve_channel(ch.schema_id, &ch.message_encoding);
                            self.channels.insert(ch.id, ChannelInfo { topic: ch.topic, kind });
                        }
                        Record::Metadata(m) => {
                            return Some(Ok(Event::Metadata(m.name, m.metadata)));
                        }
                        Record::Message { header, data } => {
                            if self.indexed {
                                self.chunk_log_times.clear();
                                self.indexed = false;
                            }
                            self.chunk_log_times.insert(header.log_time);
                            self.messages += 1;
                            self.payload.clear();
                            self.payload.extend_from_slice(&data);
                            return Some(Ok(Event::Message {
                                channel_id: header.channel_id,
                                log_time: header.log_time,
                            }));
                        }
                        Record::Header(_) => {}
                        Record::MessageIndex(index) => {
                            // The writer indexes each chunk's messages right after it, per
                            // channel: an index of an unknown channel, or of messages the chunk
                            // did not hold, is another record whose opcode was damaged (a chunk's
                            // 0x06 reads as an index's 0x07), whose frames would be lost.
                            let known = self.channels.contains_key(&index.channel_id);
                            let held = !index.records.is_empty()
                                && index
                                    .records
                                    .iter()
                                    .all(|e| self.chunk_log_times.contains(&e.log_time));
                            if !(known && held) {
                                let e = self.error(
                                    None,
                                    Some(self.tracker.record_start),
                                    format!(
                                        "corrupt data section: a message index at byte {} that \
                                         indexes no message of the chunk before it (a damaged \
                                         opcode?)",
                                        self.tracker.record_start
                                    ),
                                );
                                return Some(Err(self.fail(e)));
                            }
                            self.indexed = true;
                        }
                        other => {
                            let opcode = other.opcode();
                            // The writer puts nothing else in the data section: a summary or
                            // unknown record here is a damaged opcode (one bit turns a chunk into
                            // a summary offset), and skipping it would drop a chunk's frames
                            // before the data section's CRC says so at the end.
                            let e = self.error(
                                None,
                                Some(self.tracker.record_start),
                                format!(
                                    "corrupt data section: a record of opcode {:#04x} at byte {},                                      which an infraloc log never holds there (a damaged opcode?)",
                                    opcode,
                                    self.tracker.record_start
                                ),
                            );
                            return Some(Err(self.fail(e)));
                        }
                    }
                }
            }
        }
    }

    /// Reads up to the `infraloc` metadata record and returns the file's kind and metadata.
    fn read_metadata(&mut self) -> Result<(String, LogMetadata), IoError> {
        loop {
            match self.next_event() {
                None | Some(Ok(Event::DataEnd)) => {
                    let e = self.error(
                        None,
                        None,
                        format!(
                            "not an infraloc log: no `{METADATA_NAME}` metadata record in the \
                             data section (an MCAP another tool wrote: convert it with \
                             `infraloc import mcap FILE --out LOG.mcap`)"
                        ),
                    );
                    return Err(self.fail(e));
                }
                Some(Err(e)) => return Err(e),
                Some(Ok(Event::Message { channel_id, .. })) => {
                    let topic = self.channels.get(&channel_id).map(|c| c.topic.clone());
                    let e = self.error(
                        topic.as_deref(),
                        Some(self.tracker.record_start),
                        format!(
                            "not an infraloc log: a message comes before the `{METADATA_NAME}` \
                             metadata record (an MCAP another tool wrote: convert it with \
                             `infraloc import mcap FILE --out LOG.mcap`)"
                        ),
                    );
                    return Err(self.fail(e));
                }
                Some(Ok(Event::Metadata(name, map))) if name == METADATA_NAME => {
                    let offset = self.tracker.record_start;
                    return LogMetadata::from_record(&map).map_err(|m| {
                        let e = self.error(
                            None,
                            Some(offset),
                            format!("bad `{METADATA_NAME}` metadata record: {m}"),
                        );
                        self.fail(e)
                    });
                }
                Some(Ok(Event::Metadata(..))) => {}
            }
        }
    }

    /// The next message decoded with `decode`: any problem is an error, except, with
    /// `skip_non_finite`, a NaN or infinite field, whose message is dropped and counted in
    /// [`SkippedFrames`].
    fn next_decoded<T>(
        &mut self,
        skip_non_finite: bool,
        accept: impl Fn(MsgKind) -> Result<(), String>,
        decode: impl Fn(MsgKind, &[u8]) -> Result<T, CdrError>,
    ) -> Option<Result<T, IoError>> {
        loop {
            let (channel_id, log_time) = match self.next_event()? {
                Err(e) => return Some(Err(e)),
                Ok(Event::Metadata(..)) | Ok(Event::DataEnd) => continue,
                Ok(Event::Message { channel_id, log_time }) => (channel_id, log_time),
            };
            let index = self.messages - 1;
            let Some(ch) = self.channels.get(&channel_id) else {
                let e = self.error(
                    None,
                    Some(self.tracker.record_start),
                    format!(
                        "message #{index} in the {} refers to channel {channel_id}, which is not \
                         defined before it",
                        self.tracker.describe()
                    ),
                );
                return Some(Err(self.fail(e)));
            };
            let decoded = match &ch.kind {
                Err(why) => Err(why.clone()),
                Ok(kind) => accept(*kind).and_then(|()| match decode(*kind, &self.payload) {
                    Err(e) if skip_non_finite && e.non_finite => Ok(None),
                    other => other.map(Some).map_err(|e| e.to_string()),
                }),
            };
            let decoded = match decoded {
                Ok(Some(v)) => Ok(v),
                Err(why) => Err(why),
                Ok(None) => {
                    self.skipped.count += 1;
                    if self.skipped.examples.len() < SKIPPED_EXAMPLES {
                        let why = match ch.kind.as_ref().map(|k| decode(*k, &self.payload)) {
                            Ok(Err(e)) => e.to_string(),
                            _ => String::new(),
                        };
                        self.skipped.examples.push(format!(
                            "channel {:?}, message #{index} (log time {log_time} ns): {why}",
                            ch.topic
                        ));
                    }
                    continue;
                }
            };
            let why = match decoded {
                Ok(v) => return Some(Ok(v)),
                Err(why) => why,
            };
            let topic = self.channels.get(&channel_id).map(|c| c.topic.clone());
            let e = self.error(
                topic.as_deref(),
                Some(self.tracker.record_start),
                format!(
                    "message #{index} (log time {log_time} ns) in the {}: {why}",
                    self.tracker.describe()
                ),
            );
            return Some(Err(self.fail(e)));
        }
    }
}

/// The `open`, `metadata` and `path` of both readers (each holds its [`McapSource`] in `src` and
/// its metadata in `meta`): `open` refuses a file whose kind is not `$kind`.
macro_rules! reader_common {
    (
        $(#[$open_doc:meta])*
        open($kind:expr);
        $(#[$meta_doc:meta])*
        metadata;
    ) => {
        $(#[$open_doc])*
        pub fn open(path: impl AsRef<Path>) -> Result<Self, IoError> {
            let (src, meta) = open_kind(path.as_ref(), $kind)?;
            Ok(Self { src, meta })
        }

        $(#[$meta_doc])*
        pub fn metadata(&self) -> &LogMetadata {
            &self.meta
        }

        /// The file being read.
        pub fn path(&self) -> &Path {
            &self.src.path
        }
    };
}

/// A streaming iterator type `$iter` over a reader, yielding what `$reader::$next` yields.
macro_rules! reader_iterator {
    ($(#[$doc:meta])* $iter:ident: $reader:ident::$next:ident -> $item:ty) => {
        $(#[$doc])*
        #[derive(Debug)]
        pub struct $iter<'a> {
            reader: &'a mut $reader,
        }

        impl Iterator for $iter<'_> {
            type Item = Result<$item, IoError>;
            fn next(&mut self) -> Option<Self::Item> {
                self.reader.$next()
            }
        }

        impl std::iter::FusedIterator for $iter<'_> {}
    };
}

/// The `Debug` of a reader: its path and metadata.
macro_rules! reader_debug {
    ($($reader:ident),*) => {
        $(
            impl std::fmt::Debug for $reader {
                fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                    f.debug_struct(stringify!($reader))
                        .field("path", &self.src.path)
                        .field("metadata", &self.meta)
                        .finish_non_exhaustive()
                }
            }
        )*
    };
}

reader_debug!(LogReader, TruthReader);

/// Reads a sensor log written by [`LogWriter`](super::LogWriter) (or any MCAP file of the same
/// ROS 2 types with an `infraloc` metadata record), streaming.
///
/// **Streaming:** the file is read sequentially through a 64 KiB buffer (no mmap, nothing
/// indexed or collected): memory is bounded by one MCAP chunk, about 2 x the writer's chunk
/// size (1 MiB by default), whatever the log's length. Frames come in file order.
///
/// **Errors:** a file that is not an infraloc sensor log, a ground-truth file
/// ([`IoError::LogKind`]), truncation, a corrupt chunk (CRC checked before any of its frames is
/// yielded), an unknown or mismatching schema, a short CDR payload or a non-finite number are
/// errors naming the file, the topic and the byte offset (of the record, or where the file
/// ends), never panics. After the first error the iterator ends.
///
/// ```
/// use infraloc_core::geo::Geodetic;
/// use infraloc_core::stream::{FrameData, RadarPoint, SensorFrame, SensorId};
/// use infraloc_core::time::Timestamp;
/// use infraloc_io::log::{LogMetadata, LogReader, LogWriter};
///
/// let path = std::env::temp_dir().join(format!("infraloc-doc-reader-{}.mcap", std::process::id()));
/// let meta = LogMetadata::new(Geodetic { lat_rad: 0.534, lon_rad: -1.681, height_m: 95.0 });
/// let mut log = LogWriter::create(&path, &meta)?;
/// let point = RadarPoint { range_m: 42.0, azimuth_rad: 0.125, range_rate_mps: -8.5, snr_db: 20.0 };
/// log.write(&SensorFrame {
///     stamp: Timestamp::from_nanos(50_000_000),
///     sensor: SensorId::new("radar_front"),
///     data: FrameData::RadarPoints(vec![point]),
/// })?;
/// log.finish()?;
///
/// let mut reader = LogReader::open(&path)?;
/// assert_eq!(reader.metadata().format_version, 1);
/// for frame in reader.frames() {
///     let frame = frame?;
///     assert_eq!(frame.sensor.as_str(), "radar_front");
///     assert_eq!(frame.data, FrameData::RadarPoints(vec![point]));
/// }
/// # std::fs::remove_file(&path).ok();
/// # Ok::<(), infraloc_io::IoError>(())
/// ```
pub struct LogReader {
    src: McapSource,
    meta: LogMetadata,
}

fn open_kind(path: &Path, expected: &'static str) -> Result<(McapSource, LogMetadata), IoError> {
    let mut src = McapSource::open(path)?;
    let (kind, meta) = src.read_metadata()?;
    if kind != expected {
        return Err(IoError::LogKind { path: path.to_path_buf(), expected, found: kind });
    }
    Ok((src, meta))
}

impl LogReader {
    reader_common! {
        /// Opens a sensor log and reads its header and `infraloc` metadata record (the first
        /// records of the file). Refuses a ground-truth file with [`IoError::LogKind`].
        open(KIND_SENSOR_LOG);
        /// The log's metadata (ENU origin, format version, extras).
        metadata;
    }

    /// The next frame in file order, `None` at the end of the file or after an error.
    pub fn next_frame(&mut self) -> Option<Result<SensorFrame, IoError>> {
        self.src.next_decoded(
            true,
            |kind| {
                if kind == MsgKind::Odometry {
                    Err("ground-truth odometry in a sensor log: estimators must not read \
                         ground truth"
                        .into())
                } else {
                    Ok(())
                }
            },
            msgs::decode_frame,
        )
    }

    /// The frames dropped so far because a field was NaN or infinite (each counted, the first
    /// few described); the reader goes on with the next frame.
    pub fn skipped(&self) -> &SkippedFrames {
        &self.src.skipped
    }

    /// An iterator over the remaining frames, streaming (see the type's docs).
    pub fn frames(&mut self) -> Frames<'_> {
        Frames { reader: self }
    }
}

reader_iterator! {
    /// Iterator over a sensor log's frames (see [`LogReader::frames`]).
    Frames: LogReader::next_frame -> SensorFrame
}

/// Reads a ground-truth file written by [`TruthWriter`](super::TruthWriter), streaming like
/// [`LogReader`]. Refuses a sensor log with [`IoError::LogKind`].
///
/// Yaw comes back from the quaternion as `2 atan2(z, w)`, wrapped to (-pi, pi]: within a few
/// 1e-16 rad of what was written, not bit for bit. Everything else is exact.
pub struct TruthReader {
    src: McapSource,
    meta: LogMetadata,
}

impl TruthReader {
    reader_common! {
        /// Opens a ground-truth file and reads its `infraloc` metadata record.
        open(KIND_TRUTH);
        /// The file's metadata (ENU origin of the poses, format version, extras).
        metadata;
    }

    /// The next state in file order, `None` at the end of the file or after an error.
    pub fn next_state(&mut self) -> Option<Result<TruthState, IoError>> {
        self.src.next_decoded(
            false,
            |kind| {
                if kind == MsgKind::Odometry {
                    Ok(())
                } else {
                    Err(format!(
                        "{} in a ground-truth file (only nav_msgs/msg/Odometry)",
                        kind.schema_name()
                    ))
                }
            },
            |_, data| msgs::decode_truth(data),
        )
    }

    /// An iterator over the remaining states, streaming.
    pub fn states(&mut self) -> TruthStates<'_> {
        TruthStates { reader: self }
    }
}

reader_iterator! {
    /// Iterator over a ground-truth file's states (see [`TruthReader::states`]).
    TruthStates: TruthReader::next_state -> TruthState
}

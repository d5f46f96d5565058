//! Damaged, foreign and wrong-kind files: always a clear error, never a panic.

mod log_util;

use std::collections::BTreeMap;
use std::path::Path;

use infraloc_core::stream::{FrameData, SensorFrame, WheelSpeed};
use infraloc_io::IoError;
use infraloc_io::log::cdr::CdrWriter;
use infraloc_io::log::{
    LogCompression, LogMetadata, LogReader, LogWriteOptions, LogWriter, MsgKind, TruthReader,
    TruthWriter,
};
use log_util::*;
use proptest::prelude::*;

/// A log of a few chunks holding every frame kind.
fn reference_log(compression: LogCompression) -> (Vec<u8>, Vec<SensorFrame>) {
    let file = temp_file("ref");
    let opts = LogWriteOptions::default().compression(compression).chunk_size(4096);
    let mut w = LogWriter::create_with(&file.0, &LogMetadata::new(origin()), &opts).unwrap();
    let mut frames = Vec::new();
    for k in 0..40 {
        for mut f in every_kind() {
            f.stamp = infraloc_core::time::Timestamp::from_nanos(
                f.stamp.as_nanos() % 1_000_000_000_000 + k,
            );
            w.write(&f).unwrap();
            frames.push(f);
        }
    }
    w.finish().unwrap();
    (std::fs::read(&file.0).unwrap(), frames)
}

/// Reads a whole file: the frames before the first error, and that error.
fn read_damaged(path: &Path) -> (Vec<SensorFrame>, Option<IoError>) {
    let mut reader = match LogReader::open(path) {
        Ok(r) => r,
        Err(e) => return (Vec::new(), Some(e)),
    };
    let mut frames = Vec::new();
    for f in reader.frames() {
        match f {
            Ok(f) => frames.push(f),
            Err(e) => return (frames, Some(e)),
        }
    }
    (frames, None)
}

fn assert_prefix(got: &[SensorFrame], want: &[SensorFrame]) {
    assert!(got.len() <= want.len());
    for (g, w) in got.iter().zip(want) {
        assert_bitwise_eq(g, w);
    }
}

#[test]
fn truncation_at_chosen_offsets_names_the_offset() {
    let (bytes, frames) = reference_log(LogCompression::Zstd);
    let file = temp_file("trunc");
    for cut in
        [0, 1, 7, 8, 9, 20, 100, bytes.len() / 3, bytes.len() / 2, bytes.len() - 9, bytes.len() - 1]
    {
        std::fs::write(&file.0, &bytes[..cut]).unwrap();
        let (got, err) = read_damaged(&file.0);
        assert_prefix(&got, &frames);
        let err = err.unwrap_or_else(|| panic!("cut at {cut}: no error"));
        let text = err.to_string();
        assert!(text.contains(file.0.to_str().unwrap()), "{text}");
        let IoError::Log { offset, message, .. } = &err else { panic!("{err:?}") };
        assert_eq!(*offset, Some(cut as u64), "{text}");
        assert!(
            message.contains(&format!("byte {cut}")) && message.contains("truncated"),
            "{text}"
        );
    }
}

#[test]
fn a_kind_mismatch_is_refused_both_ways() {
    let log = temp_file("kind_log");
    let truth_file = temp_file("kind_truth");
    let meta = LogMetadata::new(origin());
    let mut w = LogWriter::create(&log.0, &meta).unwrap();
    w.write(&every_kind()[0]).unwrap();
    w.finish().unwrap();
    let mut t = TruthWriter::create(&truth_file.0, &meta).unwrap();
    t.write(&truth(0)).unwrap();
    t.finish().unwrap();

    let e = LogReader::open(&truth_file.0).unwrap_err();
    match &e {
        IoError::LogKind { expected, found, path } => {
            assert_eq!((*expected, found.as_str()), ("sensor_log", "truth"));
            assert_eq!(path, &truth_file.0);
        }
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().contains("truth") && e.to_string().contains("TruthReader"), "{e}");
    assert!(infraloc_io::log::read_all(&truth_file.0).is_err());

    let e = TruthReader::open(&log.0).unwrap_err();
    assert!(matches!(e, IoError::LogKind { expected: "truth", .. }), "{e:?}");
    assert!(TruthReader::open(&truth_file.0).is_ok());
}

/// Builds an MCAP file by hand (no CRCs, so corrupt payloads reach the CDR decoder).
struct Crafted {
    kind: &'static str,
    metadata: bool,
    channels: Vec<(String, String, String, String)>,
    messages: Vec<(usize, u64, Vec<u8>)>,
}

impl Crafted {
    fn new() -> Self {
        Crafted { kind: "sensor_log", metadata: true, channels: Vec::new(), messages: Vec::new() }
    }
    fn channel(&mut self, topic: &str, schema: &str, text: &str, encoding: &str) -> usize {
        self.channels.push((topic.into(), schema.into(), text.into(), encoding.into()));
        self.channels.len() - 1
    }
    fn write(&self, path: &Path) {
        let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .compression(None)
            .calculate_chunk_crcs(false)
            .calculate_data_section_crc(false)
            .calculate_summary_section_crc(false)
            .create(file)
            .unwrap();
        if self.metadata {
            let mut m = BTreeMap::new();
            m.insert("kind".to_string(), self.kind.to_string());
            m.insert("format_version".to_string(), "1".to_string());
            m.insert("origin_lat_rad".to_string(), "0.5".to_string());
            m.insert("origin_lon_rad".to_string(), "-1.5".to_string());
            m.insert("origin_height_m".to_string(), "10".to_string());
            w.write_metadata(&mcap::records::Metadata { name: "infraloc".into(), metadata: m })
                .unwrap();
        }
        let ids: Vec<u16> = self
            .channels
            .iter()
            .map(|(topic, schema, text, enc)| {
                let s = w.add_schema(schema, "ros2msg", text.as_bytes()).unwrap();
                w.add_channel(s, topic, enc, &BTreeMap::new()).unwrap()
            })
            .collect();
        for (i, (ch, t, data)) in self.messages.iter().enumerate() {
            w.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: ids[*ch],
                    sequence: i as u32,
                    log_time: *t,
                    publish_time: *t,
                },
                data,
            )
            .unwrap();
        }
        w.finish().unwrap();
    }
}

fn wheel_speed_payload(speed: f64) -> Vec<u8> {
    let mut w = CdrWriter::new();
    w.i32(1);
    w.u32(0);
    w.string("can").unwrap();
    w.f64(speed);
    w.into_bytes()
}

fn log_error(e: &IoError) -> (Option<&str>, Option<u64>, &str) {
    match e {
        IoError::Log { channel, offset, message, .. } => {
            (channel.as_deref(), *offset, message.as_str())
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn bad_payloads_name_the_channel_offset_and_message() {
    let ws = MsgKind::WheelSpeed;
    let file = temp_file("payloads");

    // A good file first: the crafted files are readable at all.
    let mut c = Crafted::new();
    let ch = c.channel("/can/wheel_speed", ws.schema_name(), &ws.schema_text(), "cdr");
    c.messages.push((ch, 1, wheel_speed_payload(3.0)));
    c.write(&file.0);
    let (frames, err) = read_damaged(&file.0);
    assert!(err.is_none(), "{err:?}");
    assert_eq!(frames[0].data, FrameData::WheelSpeed(WheelSpeed { speed_mps: 3.0 }));

    // NaN where a finite number is required: the frame is dropped and counted (described with
    // its channel, message number and field), and the reader goes on with the next frame.
    c.messages.push((ch, 2, wheel_speed_payload(f64::NAN)));
    c.messages.push((ch, 3, wheel_speed_payload(4.0)));
    c.write(&file.0);
    let mut reader = LogReader::open(&file.0).unwrap();
    let frames: Vec<SensorFrame> = reader.frames().collect::<Result<_, _>>().unwrap();
    assert_eq!(frames.len(), 2);
    assert_eq!(frames[1].data, FrameData::WheelSpeed(WheelSpeed { speed_mps: 4.0 }));
    let skipped = reader.skipped();
    assert_eq!(skipped.count, 1);
    let why = &skipped.examples[0];
    assert!(
        why.contains("/can/wheel_speed") && why.contains("message #1") && why.contains("NaN"),
        "{why}"
    );
    c.messages.truncate(1);

    // The element of a sequence is named; an infinite field drops the whole frame too.
    let ro = MsgKind::RadarObjects;
    let mut c2 = Crafted::new();
    let ch2 = c2.channel("/radar/objects", ro.schema_name(), &ro.schema_text(), "cdr");
    let mut w = CdrWriter::new();
    w.i32(0);
    w.u32(5);
    w.string("radar").unwrap();
    w.seq_len(2).unwrap();
    for rr in [1.0, f64::INFINITY] {
        w.u32(9);
        w.f64(10.0);
        w.f64(0.1);
        w.f64(rr);
        w.f64(12.0);
    }
    c2.messages.push((ch2, 5, w.into_bytes()));
    c2.write(&file.0);
    let mut reader = LogReader::open(&file.0).unwrap();
    assert_eq!(reader.frames().count(), 0);
    let why = &reader.skipped().examples[0];
    assert!(why.contains("/radar/objects"), "{why}");
    assert!(why.contains("field `objects[1].point.range_rate`: inf"), "{why}");

    // Payload too short, at every length.
    let good = wheel_speed_payload(3.0);
    for len in 0..good.len() {
        c.messages.truncate(1);
        c.messages.push((ch, 2, good[..len].to_vec()));
        c.write(&file.0);
        let (frames, err) = read_damaged(&file.0);
        assert_eq!(frames.len(), 1);
        let err = err.unwrap_or_else(|| panic!("len {len}"));
        let (channel, offset, message) = log_error(&err);
        assert_eq!(channel, Some("/can/wheel_speed"));
        assert!(offset.is_some());
        assert!(
            message.contains("message #1")
                && (message.contains("short") || message.contains("header")),
            "{err}"
        );
    }

    // Trailing garbage: the payload does not match the schema.
    let mut long = good.clone();
    long.extend_from_slice(&[0; 8]);
    c.messages.truncate(1);
    c.messages.push((ch, 2, long));
    c.write(&file.0);
    let err = read_damaged(&file.0).1.unwrap();
    assert!(log_error(&err).2.contains("unread bytes"), "{err}");
}

#[test]
fn foreign_schemas_and_encodings_are_refused() {
    let file = temp_file("schemas");
    let ws = MsgKind::WheelSpeed;
    let cases: [(&str, String, &str, &str); 5] = [
        (
            "geometry_msgs/msg/PoseStamped",
            "std_msgs/Header header\n".into(),
            "cdr",
            "unknown schema",
        ),
        (
            ws.schema_name(),
            ws.schema_text().replace("float64 speed", "float32 speed"),
            "cdr",
            "field layout",
        ),
        (
            ws.schema_name(),
            "std_msgs/Header header\nfloat64 speed\n".into(),
            "cdr",
            "does not parse",
        ),
        (ws.schema_name(), ws.schema_text(), "json", "message encoding"),
        (MsgKind::Odometry.schema_name(), MsgKind::Odometry.schema_text(), "cdr", "ground truth"),
    ];
    for (schema, text, enc, want) in cases {
        let mut c = Crafted::new();
        let ch = c.channel("/x/y", schema, &text, enc);
        c.messages.push((ch, 1, wheel_speed_payload(1.0)));
        c.write(&file.0);
        let err = read_damaged(&file.0).1.unwrap_or_else(|| panic!("{schema}: no error"));
        let (channel, offset, message) = log_error(&err);
        assert_eq!(channel, Some("/x/y"));
        assert!(offset.is_some());
        assert!(message.contains(want), "{want}: {err}");
    }
}

#[test]
fn files_without_infraloc_metadata_are_refused() {
    let file = temp_file("nometa");
    let mut c = Crafted::new();
    c.metadata = false;
    let ws = MsgKind::WheelSpeed;
    let ch = c.channel("/can/wheel_speed", ws.schema_name(), &ws.schema_text(), "cdr");
    c.messages.push((ch, 1, wheel_speed_payload(1.0)));
    c.write(&file.0);
    let err = LogReader::open(&file.0).unwrap_err();
    assert!(err.to_string().contains("not an infraloc log"), "{err}");
    // Not an MCAP file at all.
    std::fs::write(&file.0, b"hello, this is not an MCAP file at all").unwrap();
    let err = LogReader::open(&file.0).unwrap_err();
    assert!(err.to_string().contains("magic"), "{err}");
    std::fs::write(&file.0, b"").unwrap();
    assert!(LogReader::open(&file.0).is_err());
    // A newer format version.
    let mut c = Crafted::new();
    c.kind = "sensor_log";
    c.write(&file.0);
    let mut bytes = std::fs::read(&file.0).unwrap();
    let at = bytes.windows(14).position(|w| w == b"format_version").unwrap();
    let digit = at + 14 + 4;
    assert_eq!(bytes[digit], b'1');
    bytes[digit] = b'9';
    std::fs::write(&file.0, &bytes).unwrap();
    let err = LogReader::open(&file.0).unwrap_err();
    assert!(err.to_string().contains("version 9"), "{err}");
}

fn cases() -> ProptestConfig {
    ProptestConfig { cases: 96, failure_persistence: None, ..ProptestConfig::default() }
}

proptest! {
    #![proptest_config(cases())]

    /// Any truncation: the frames read are a prefix of the written ones, then an error that
    /// names the file and the offset where it ends.
    #[test]
    fn truncation_anywhere_is_an_error_at_that_offset(frac in 0.0..1.0_f64, zstd in any::<bool>()) {
        let (bytes, frames) = reference_log(if zstd { LogCompression::Zstd } else { LogCompression::None });
        let cut = ((bytes.len() as f64) * frac) as usize;
        let file = temp_file("ptrunc");
        std::fs::write(&file.0, &bytes[..cut]).unwrap();
        let (got, err) = read_damaged(&file.0);
        assert_prefix(&got, &frames);
        let err = err.expect("a truncated file must give an error");
        let IoError::Log { offset, .. } = &err else { panic!("{err:?}") };
        prop_assert_eq!(*offset, Some(cut as u64), "{}", err);
    }

    /// Any single bit flip: never a panic; the frames yielded are the written ones (chunk CRCs
    /// are checked before a chunk's frames are yielded), and the damage is reported.
    #[test]
    fn bit_flips_never_panic_nor_yield_wrong_frames(frac in 0.0..1.0_f64, bit in 0..8u8, zstd in any::<bool>()) {
        let (mut bytes, frames) = reference_log(if zstd { LogCompression::Zstd } else { LogCompression::None });
        let at = ((bytes.len() as f64) * frac) as usize;
        bytes[at] ^= 1 << bit;
        let file = temp_file("pflip");
        std::fs::write(&file.0, &bytes).unwrap();
        let (got, err) = read_damaged(&file.0);
        assert_prefix(&got, &frames);
        prop_assert!(err.is_some(), "flip at byte {} bit {} went unnoticed", at, bit);
        prop_assert!(err.unwrap().to_string().contains(file.0.to_str().unwrap()));
    }

    /// Bit flips in CDR payloads of a file without CRCs reach the decoder: an error naming the
    /// channel, or a frame; never a panic.
    #[test]
    fn corrupt_payloads_without_crcs_never_panic(which in 0..13usize, frac in 0.0..1.0_f64, bit in 0..8u8,
                                                 cut in prop::option::of(0.0..1.0_f64)) {
        let (bytes, _) = reference_log(LogCompression::None);
        let msgs: Vec<(String, String, String, Vec<u8>)> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .take(13)
            .map(|m| {
                let m = m.unwrap();
                let s = m.channel.schema.as_ref().unwrap();
                (m.channel.topic.clone(), s.name.clone(), String::from_utf8(s.data.to_vec()).unwrap(), m.data.to_vec())
            })
            .collect();
        let (topic, schema, text, payload) = &msgs[which % msgs.len()];
        let mut payload = payload.clone();
        let at = ((payload.len() as f64) * frac) as usize;
        payload[at] ^= 1 << bit;
        if let Some(c) = cut {
            payload.truncate(((payload.len() as f64) * c) as usize);
        }
        let mut c = Crafted::new();
        let ch = c.channel(topic, schema, text, "cdr");
        c.messages.push((ch, 1, payload));
        let file = temp_file("pcdr");
        c.write(&file.0);
        let (_, err) = read_damaged(&file.0);
        if let Some(err) = err {
            let (channel, offset, _) = log_error(&err);
            prop_assert_eq!(channel, Some(topic.as_str()));
            prop_assert!(offset.is_some());
        }
    }
}

/// The flip proptest found in CI (session 8): a zstd log, the byte at 0.2327 of its length, bit
/// 3 — a chunk's opcode (0x06) turned into a summary offset's (0x0e), which the reader skipped,
/// dropping the chunk's frames until the data section's CRC failed at the end.
#[test]
fn the_bit_flip_ci_found_is_reported_and_yields_only_written_frames() {
    let (mut bytes, frames) = reference_log(LogCompression::Zstd);
    let at = ((bytes.len() as f64) * 0.23268394966302394) as usize;
    bytes[at] ^= 1 << 3;
    let file = temp_file("ciflip");
    std::fs::write(&file.0, &bytes).unwrap();
    let (got, err) = read_damaged(&file.0);
    assert_prefix(&got, &frames);
    let err = err.expect("the flip went unnoticed").to_string();
    assert!(err.contains("opcode 0x0e") && err.contains(&format!("byte {at}")), "{err}");
}

/// Every bit of every record's opcode flipped, one at a time, in both compressions: an error
/// every time, and never a frame that was not written in its place (a record of another kind
/// in the data section is corruption, not something to skip).
#[test]
fn every_flipped_opcode_bit_is_an_error_before_any_wrong_frame() {
    for compression in [LogCompression::None, LogCompression::Zstd] {
        let (bytes, frames) = reference_log(compression);
        // The top-level records after the 8-byte magic: opcode, u64 length, content.
        let mut starts = Vec::new();
        let mut pos = 8;
        while pos + 9 <= bytes.len() - 8 {
            starts.push(pos);
            let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
            pos += 9 + len;
        }
        assert_eq!(pos, bytes.len() - 8, "the walk ends at the closing magic");
        let file = temp_file("opflip");
        for &at in &starts {
            for bit in 0..8 {
                let mut damaged = bytes.clone();
                damaged[at] ^= 1 << bit;
                std::fs::write(&file.0, &damaged).unwrap();
                let (got, err) = read_damaged(&file.0);
                assert_prefix(&got, &frames);
                assert!(err.is_some(), "opcode at byte {at}, bit {bit}: unnoticed");
            }
        }
    }
}

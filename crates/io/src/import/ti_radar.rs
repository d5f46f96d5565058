//! TI mmWave SDK out-of-box demo UART output (SDK 3.x) to [`FrameData::RadarPoints`].
//!
//! The layout follows TI's "Understanding the Out of Box Demo Data Output"
//! (mmWave Industrial Toolbox 4.10, `labs/Out_Of_Box_Demo/docs/understanding_oob_uart_data`,
//! and the SDK's `mmw_output.h` / `dpif_pointcloud.h`), all little-endian:
//!
//! - **Frame header**, 40 bytes: the magic word `02 01 04 03 06 05 08 07`, then eight `u32`:
//!   version (`major << 24 | minor << 16 | bugfix << 8 | build`), total packet length (bytes,
//!   header included; packets are padded to a multiple of 32), platform (e.g. `0xA6843`), frame
//!   number, time in CPU cycles, number of detected objects, number of TLVs, sub-frame number.
//! - **TLVs**, `numTLVs` of them: type `u32`, length `u32` (of the payload, the 8-byte TLV
//!   header excluded), payload.
//! - **Type 1, detected points**: per point `x, y, z, velocity` as `f32` (m, m/s; TI's sensor
//!   frame: x right, y boresight, z up; `velocity` the radial velocity, positive receding).
//! - **Type 7, side info of the detected points**: per point `snr, noise` as `i16`, 0.1 dB.
//! - Other types (2 range profile, 3 noise profile, 4 / 8 heat maps, 5 range-Doppler heat map,
//!   6 statistics, 9 temperature statistics, ...) are listed in the report as not mapped.
//!
//! # Conversion to infraloc's radar frame
//!
//! infraloc's radar frame is x boresight, y left (REP 103), and its radar model is planar, so a
//! TI point `(x, y, z, v)` becomes, with `x' = y` (boresight) and `y' = -x` (left):
//! `range_m = hypot(x', y')` (the range in the radar's horizontal plane; the height `z` is
//! dropped), `azimuth_rad = atan2(y', x')` (left positive) and
//! `range_rate_mps = v * r / range_m` with `r` the slant range `sqrt(x² + y² + z²)`: for a
//! target at a fixed height relative to the radar (a road user seen by a mast-mounted radar)
//! that is exactly the rate of the horizontal range. `snr_db` is the side info's SNR / 10 when
//! a type-7 TLV with one entry per point is present, otherwise
//! [`TiRadarOptions::snr_db_without_side_info`]. A point with a non-finite coordinate or at zero
//! horizontal range is dropped (counted).
//!
//! # Timing
//!
//! The UART stream carries no wall-clock time. A frame is stamped
//! `start + (frame number - first frame number) × frame period`, where the frame period is the
//! chirp configuration's `frameCfg` periodicity ([`TiRadarOptions::frame_period`]) and `start`
//! a configured stamp ([`TiRadarOptions::start`], default 0). Frames whose number is below the
//! first frame's (a device reset mid-capture) are dropped (counted). Sub-frames of one frame
//! share its stamp.
//!
//! # Damaged input
//!
//! The parser resynchronises on the magic word: bytes before a magic word are skipped
//! (counted); a packet whose length is impossible (below the header, above
//! [`MAX_PACKET_BYTES`]), whose TLVs do not fit in it, or whose type-1 TLV does not hold
//! `numDetectedObj` points is *corrupt*; a packet that runs past the end of the input or into
//! the next magic word is *truncated*. Both are dropped (counted) and the search for the next
//! magic word resumes one byte after the bad packet's magic word. Packets of an SDK older than
//! 3.0 (a different point layout) are counted as not mapped. A packet's points are allocated only
//! once its TLV is known to lie inside the input, so memory stays a small multiple of the input's
//! length (the capture is read whole: about 3 MB a minute at 10 Hz with 300 points a frame).

use std::path::Path;

use infraloc_core::stream::{FrameData, RadarPoint, SensorFrame, SensorId};
use infraloc_core::time::{Duration, Timestamp};

use super::report::ImportReport;
use crate::IoError;

/// The sync word that starts every packet.
pub const MAGIC: [u8; 8] = [0x02, 0x01, 0x04, 0x03, 0x06, 0x05, 0x08, 0x07];
/// Frame header length, magic word included, bytes.
pub const HEADER_BYTES: usize = 40;
/// TLV header length (type, length), bytes.
pub const TLV_HEADER_BYTES: usize = 8;
/// Largest packet accepted, bytes: a full range-Doppler heat map (1024 range x 256 Doppler
/// bins of `u16`, 512 KiB) plus points fits; a longer length field is taken as corrupt.
pub const MAX_PACKET_BYTES: u32 = 1 << 20;
/// TLV type of the detected points.
pub const TLV_DETECTED_POINTS: u32 = 1;
/// TLV type of the detected points' side info (SNR, noise).
pub const TLV_SIDE_INFO: u32 = 7;
/// Bytes of one detected point (`x, y, z, velocity` as `f32`).
const POINT_BYTES: usize = 16;
/// Bytes of one side-info entry (`snr, noise` as `i16`).
const SIDE_INFO_BYTES: usize = 4;
/// Side-info values are in tenths of a dB.
const SIDE_INFO_DB_PER_UNIT: f64 = 0.1;
/// First SDK major version with the float point cloud (`DPIF_PointCloudCartesian`).
const FIRST_FLOAT_POINTS_SDK_MAJOR: u32 = 3;

// Offsets of the header fields after the magic word.
const OFF_VERSION: usize = 8;
const OFF_TOTAL_LEN: usize = 12;
const OFF_FRAME_NUMBER: usize = 20;
const OFF_NUM_OBJECTS: usize = 28;
const OFF_NUM_TLVS: usize = 32;
const OFF_SUBFRAME: usize = 36;

// Report keys.
const MAPPED_POINTS: &str = "TLV 1 detected points (packets)";
const MAPPED_SIDE_INFO: &str = "TLV 7 detected-points side info (packets)";
const SKIP_BYTES: &str = "bytes outside packets (before a magic word)";
const SKIP_CORRUPT: &str = "corrupt packets";
const SKIP_TRUNCATED: &str = "truncated packets";
const SKIP_OLD_FRAME: &str = "packets numbered before the first packet";
const SKIP_BAD_POINT: &str = "points non-finite or at zero horizontal range";
const SKIP_SIDE_INFO: &str = "side-info TLVs not one entry per point (SNR defaulted)";
const UNMAPPED_OLD_SDK: &str = "packets of an SDK before 3.0 (other point layout)";

/// How a capture is stamped and named.
#[derive(Debug, Clone, PartialEq)]
pub struct TiRadarOptions {
    /// Sensor id of the frames (default `radar`).
    pub sensor: SensorId,
    /// The chirp configuration's frame period (`frameCfg` periodicity, e.g. 100 ms).
    pub frame_period: Duration,
    /// Stamp of the first packet (default 0).
    pub start: Timestamp,
    /// SNR written when a packet has no usable side info, dB (default 0).
    pub snr_db_without_side_info: f64,
}

impl TiRadarOptions {
    /// Options with this frame period and the defaults otherwise.
    pub fn new(frame_period: Duration) -> Self {
        TiRadarOptions {
            sensor: SensorId::new("radar"),
            frame_period,
            start: Timestamp::ZERO,
            snr_db_without_side_info: 0.0,
        }
    }
}

/// One decoded packet (header fields kept for the caller; points in infraloc's radar frame).
#[derive(Debug, Clone, PartialEq)]
pub struct TiPacket {
    /// Byte offset of the packet's magic word in the input.
    pub offset: usize,
    /// SDK version field.
    pub version: u32,
    /// Frame number.
    pub frame_number: u32,
    /// Sub-frame number.
    pub subframe: u32,
    /// Detected points, converted (see the module docs); `None` if the packet had no type-1 TLV.
    pub points: Option<Vec<RadarPoint>>,
}

/// Parses a UART capture held in memory, resynchronising after damage (module docs).
///
/// Returns the packets in input order; everything seen is counted in `report`.
pub fn parse(bytes: &[u8], snr_db_default: f64, report: &mut ImportReport) -> Vec<TiPacket> {
    let mut packets = Vec::new();
    let mut pos = 0usize;
    while let Some(start) = find_magic(bytes, pos) {
        report.skipped(SKIP_BYTES, (start - pos) as u64);
        match parse_packet(bytes, start, snr_db_default, report) {
            Ok((packet, end)) => {
                if let Some(p) = packet {
                    packets.push(p);
                }
                pos = end;
            }
            Err(kind) => {
                report.skipped(kind, 1);
                // Resume right after this magic word's first byte; those bytes count as skipped.
                report.skipped(SKIP_BYTES, 1);
                pos = start + 1;
            }
        }
    }
    report.skipped(SKIP_BYTES, (bytes.len().saturating_sub(pos)) as u64);
    packets
}

fn find_magic(bytes: &[u8], from: usize) -> Option<usize> {
    bytes.get(from..)?.windows(MAGIC.len()).position(|w| w == MAGIC).map(|i| i + from)
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

fn f32_at(bytes: &[u8], at: usize) -> f32 {
    f32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
}

fn i16_at(bytes: &[u8], at: usize) -> i16 {
    i16::from_le_bytes([bytes[at], bytes[at + 1]])
}

/// Parses the packet at `start` (a magic word). `Ok((packet, end))`: `packet` is `None` for a
/// packet counted as not mapped; `Err(kind)`: the report key of the damage.
fn parse_packet(
    bytes: &[u8],
    start: usize,
    snr_db_default: f64,
    report: &mut ImportReport,
) -> Result<(Option<TiPacket>, usize), &'static str> {
    let Some(header) = bytes.get(start..start + HEADER_BYTES) else {
        return Err(SKIP_TRUNCATED);
    };
    let field = |off| u32_at(header, off).unwrap_or(0);
    let total_len = field(OFF_TOTAL_LEN);
    if (total_len as usize) < HEADER_BYTES || total_len > MAX_PACKET_BYTES {
        return Err(SKIP_CORRUPT);
    }
    let end = start + total_len as usize;
    let Some(packet) = bytes.get(start..end) else {
        return Err(SKIP_TRUNCATED);
    };
    if find_magic(packet, 1).is_some() {
        return Err(SKIP_TRUNCATED);
    }
    let version = field(OFF_VERSION);
    let num_objects = field(OFF_NUM_OBJECTS) as usize;
    let num_tlvs = field(OFF_NUM_TLVS) as usize;
    // Each TLV takes at least its header: a larger count cannot fit.
    if num_tlvs > (packet.len() - HEADER_BYTES) / TLV_HEADER_BYTES {
        return Err(SKIP_CORRUPT);
    }
    let mut at = HEADER_BYTES;
    let mut raw_points: Option<&[u8]> = None;
    let mut side_info: Option<&[u8]> = None;
    let mut other: Vec<u32> = Vec::new();
    for _ in 0..num_tlvs {
        let (Some(kind), Some(len)) = (u32_at(packet, at), u32_at(packet, at + 4)) else {
            return Err(SKIP_CORRUPT);
        };
        let body = at + TLV_HEADER_BYTES;
        let Some(payload) = body.checked_add(len as usize).and_then(|e| packet.get(body..e)) else {
            return Err(SKIP_CORRUPT);
        };
        match kind {
            TLV_DETECTED_POINTS if raw_points.is_none() => raw_points = Some(payload),
            TLV_SIDE_INFO if side_info.is_none() => side_info = Some(payload),
            _ => other.push(kind),
        }
        at = body + payload.len();
    }
    if let Some(raw) = raw_points
        && (raw.len() % POINT_BYTES != 0 || raw.len() / POINT_BYTES != num_objects)
    {
        return Err(SKIP_CORRUPT);
    }
    if version >> 24 < FIRST_FLOAT_POINTS_SDK_MAJOR {
        report.unmapped(UNMAPPED_OLD_SDK, 1);
        return Ok((None, end));
    }
    for kind in other {
        report.unmapped(&format!("TLV {kind} ({})", tlv_name(kind)), 1);
    }
    let points = raw_points.map(|raw| {
        report.mapped(MAPPED_POINTS, 1);
        let n = raw.len() / POINT_BYTES;
        let snrs = side_info.filter(|s| s.len() == n * SIDE_INFO_BYTES);
        match (side_info, snrs) {
            (Some(_), Some(_)) => report.mapped(MAPPED_SIDE_INFO, 1),
            (Some(_), None) => report.skipped(SKIP_SIDE_INFO, 1),
            _ => {}
        }
        let mut out = Vec::with_capacity(n);
        for k in 0..n {
            let p = k * POINT_BYTES;
            let snr_db = match snrs {
                Some(s) => f64::from(i16_at(s, k * SIDE_INFO_BYTES)) * SIDE_INFO_DB_PER_UNIT,
                None => snr_db_default,
            };
            let xyzv =
                [f32_at(raw, p), f32_at(raw, p + 4), f32_at(raw, p + 8), f32_at(raw, p + 12)];
            match convert_point(xyzv.map(f64::from), snr_db) {
                Some(point) => out.push(point),
                None => report.skipped(SKIP_BAD_POINT, 1),
            }
        }
        out
    });
    if raw_points.is_none() && side_info.is_some() {
        report.unmapped("TLV 7 side info without detected points", 1);
    }
    let packet = TiPacket {
        offset: start,
        version,
        frame_number: field(OFF_FRAME_NUMBER),
        subframe: field(OFF_SUBFRAME),
        points,
    };
    Ok((Some(packet), end))
}

/// A TI point `[x right, y boresight, z up, radial velocity]` in infraloc's planar radar frame
/// (module docs); `None` if non-finite or at zero horizontal range.
pub fn convert_point([x_right, y_bore, z_up, v]: [f64; 4], snr_db: f64) -> Option<RadarPoint> {
    let (x, y) = (y_bore, -x_right);
    let range_m = x.hypot(y);
    let slant_m = range_m.hypot(z_up);
    let point = RadarPoint {
        range_m,
        azimuth_rad: y.atan2(x),
        range_rate_mps: v * slant_m / range_m,
        snr_db,
    };
    let finite = [point.range_m, point.azimuth_rad, point.range_rate_mps, point.snr_db]
        .iter()
        .all(|q| q.is_finite());
    (finite && range_m > 0.0).then_some(point)
}

/// TI's name of a TLV type (out-of-box demo), for the report.
fn tlv_name(kind: u32) -> &'static str {
    match kind {
        1 => "detected points",
        2 => "range profile",
        3 => "noise profile",
        4 => "azimuth static heat map",
        5 => "range-Doppler heat map",
        6 => "statistics",
        7 => "detected-points side info",
        8 => "azimuth-elevation static heat map",
        9 => "temperature statistics",
        _ => "unknown",
    }
}

/// Stamps parsed packets as frames (module docs, "Timing"); packets without a type-1 TLV give
/// no frame (a packet with an empty type-1 TLV gives an empty scan).
pub fn frames(
    packets: Vec<TiPacket>,
    options: &TiRadarOptions,
    report: &mut ImportReport,
) -> Vec<SensorFrame> {
    let Some(first) = packets.first().map(|p| p.frame_number) else {
        return Vec::new();
    };
    let mut out = Vec::with_capacity(packets.len());
    for packet in packets {
        let Some(points) = packet.points else { continue };
        let Some(since_first) = packet.frame_number.checked_sub(first) else {
            report.skipped(SKIP_OLD_FRAME, 1);
            continue;
        };
        let offset_ns = i64::from(since_first).saturating_mul(options.frame_period.as_nanos());
        out.push(SensorFrame {
            stamp: Timestamp::from_nanos(options.start.as_nanos().saturating_add(offset_ns)),
            sensor: options.sensor.clone(),
            data: FrameData::RadarPoints(points),
        });
    }
    out
}

/// Reads a UART capture file and returns its frames (module docs) and the report.
pub fn read_file(
    input: &Path,
    options: &TiRadarOptions,
) -> Result<(Vec<SensorFrame>, ImportReport), IoError> {
    check_options(options)?;
    let bytes =
        std::fs::read(input).map_err(|source| IoError::Io { path: input.to_path_buf(), source })?;
    let mut report = ImportReport::default();
    let packets = parse(&bytes, options.snr_db_without_side_info, &mut report);
    let frames = frames(packets, options, &mut report);
    Ok((frames, report))
}

fn check_options(options: &TiRadarOptions) -> Result<(), IoError> {
    if options.frame_period.as_nanos() <= 0 {
        return Err(IoError::InvalidArgument {
            name: "frame period".into(),
            message: format!("must be > 0, got {} ns", options.frame_period.as_nanos()),
        });
    }
    if !options.snr_db_without_side_info.is_finite() {
        return Err(IoError::InvalidArgument {
            name: "SNR without side info".into(),
            message: "must be finite".into(),
        });
    }
    Ok(())
}

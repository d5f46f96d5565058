//! TI mmWave UART output to [`FrameData::RadarPoints`] (the SDK 3.x out-of-box demo's point
//! cloud) and [`FrameData::RadarObjects`] (the target lists of TI's tracking labs).
//!
//! All layouts are little-endian and start every packet with the magic word
//! `02 01 04 03 06 05 08 07`. Two packet layouts exist, chosen with [`TiLayout`] (the bytes do
//! not tell them apart reliably: both headers start with the same fields):
//!
//! ## [`TiLayout::OutOfBox`]: 40-byte header, TLV length = payload
//!
//! Sources: TI's "Understanding the Out of Box Demo Data Output" (mmWave Industrial Toolbox
//! 4.10, `labs/Out_Of_Box_Demo/docs/understanding_oob_uart_data`) and the SDK's
//! `mmw_output.h` / `dpif_pointcloud.h`; for the tracker TLVs the 3D People Tracking lab of the
//! Industrial Toolbox 4.x (`labs/people_counting/3D_people_tracking`, its "output data format"
//! page and the visualizer's `parseTLVs.py`), which keeps this header.
//!
//! - **Frame header**, 40 bytes: the magic word, then eight `u32`: version
//!   (`major << 24 | minor << 16 | bugfix << 8 | build`), total packet length (bytes, header
//!   included; packets are padded to a multiple of 32), platform (e.g. `0xA6843`), frame number,
//!   time in CPU cycles, number of detected objects, number of TLVs, sub-frame number.
//! - **TLVs**, `numTLVs` of them: type `u32`, length `u32` (of the payload, the 8-byte TLV
//!   header excluded), payload.
//! - **Type 1, detected points**: per point `x, y, z, velocity` as `f32` (m, m/s; TI's sensor
//!   frame: x right, y boresight, z up; `velocity` the radial velocity, positive receding).
//! - **Type 7, side info of the detected points**: per point `snr, noise` as `i16`, 0.1 dB.
//! - **Type 1010, target list**: per target the 112-byte record below.
//! - **Type 1011, target index**: one `u8` per point of the *previous* frame's point cloud, the
//!   track id it was associated with (253 too weak, 254 outside the boundary box, 255 not
//!   associated).
//! - Other types (2 range profile, 3 noise profile, 4 / 8 heat maps, 5 range-Doppler heat map,
//!   6 statistics, 9 temperature statistics, 1012 target height, 1020 compressed point cloud,
//!   1021 presence, ...) are listed in the report as not mapped.
//!
//! ## [`TiLayout::TrafficMonitoring`]: 52-byte header, TLV length includes its header
//!
//! Source: TI's Traffic Monitoring lab (TIDEP-0090, design guide TIDUD31, Industrial Toolbox
//! `labs/traffic_monitoring`, SDK 2.x / 3.x), whose header and TLV framing are those of the
//! SDK 2.x people-counting labs (their MATLAB / Python visualizers read
//! `valueLength = tlvLength - tlvHeaderLengthInBytes`).
//!
//! - **Frame header**, 52 bytes: the magic word, then ten `u32`: version, platform, time stamp
//!   (600 MHz clocks), total packet length (bytes, header included), frame number, sub-frame
//!   number, chirp processing margin, frame processing margin, UART sending time, tracker
//!   processing time; then `u16` number of TLVs and `u16` header checksum (not verified: the
//!   magic word, the lengths and the TLV walk already catch damage).
//! - **TLVs**: type `u32`, length `u32` *including* the 8-byte TLV header, payload.
//! - **Type 7, target list** (the 112-byte record below), **type 8, target index** (one `u8`
//!   per point, as type 1011). Type 6 (the lab's spherical point cloud) and type 9 (its side
//!   info) are listed as not mapped.
//!
//! ## The target record (3-D group tracker, `trackerProc_Target` / `GTRACK_targetDesc`)
//!
//! 112 bytes: track id `u32`; position `x, y, z`, velocity `x, y, z`, acceleration `x, y, z` as
//! `f32` (m, m/s, m/s², the tracker's scene frame: x right, y forward, z up; with no sensor
//! tilt that is the sensor frame, with a tilt the tracker has levelled it); the 4x4 error
//! covariance (16 `f32`), the gating gain and the confidence level (`f32`), not carried into the
//! log. A target-list TLV whose length is not a multiple of 112 bytes (the 68-byte record of
//! the 2-D tracker of older labs) is listed as not mapped.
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
//! A target becomes a [`RadarObject`] with the track id as `id` and its position converted the
//! same way; as the tracker gives the full velocity, `range_rate_mps` is the rate of the
//! horizontal range, `(x'·vx' + y'·vy') / range_m`. The target list carries no SNR: objects get
//! [`TiRadarOptions::snr_db_without_side_info`]. The target index is checked and counted (the
//! log has no point-to-object membership to carry it).
//!
//! # Timing
//!
//! The UART stream carries no wall-clock time. A frame is stamped
//! `start + (frame number - first frame number) × frame period`, where the frame period is the
//! chirp configuration's `frameCfg` periodicity ([`TiRadarOptions::frame_period`]) and `start`
//! a configured stamp ([`TiRadarOptions::start`], default 0). Frames whose number is below the
//! first frame's (a device reset mid-capture) are dropped (counted). Sub-frames of one frame
//! share its stamp; a packet's points and objects share its stamp.
//!
//! # Damaged input
//!
//! The parser resynchronises on the magic word: bytes before a magic word are skipped
//! (counted); a packet whose length is impossible (below the header, above
//! [`MAX_PACKET_BYTES`]), whose TLVs do not fit in it, or whose type-1 TLV does not hold
//! `numDetectedObj` points is *corrupt*; a packet that runs past the end of the input or into
//! the next magic word is *truncated*. Both are dropped (counted) and the search for the next
//! magic word resumes one byte after the bad packet's magic word. Out-of-box packets of an SDK
//! older than 3.0 (a different point layout) are counted as not mapped. A packet's points and
//! targets are allocated only once their TLV is known to lie inside the input, so memory stays
//! a small multiple of the input's length (the capture is read whole: about 3 MB a minute at
//! 10 Hz with 300 points a frame).

use std::path::Path;

use infraloc_core::stream::{FrameData, RadarObject, RadarPoint, SensorFrame, SensorId};
use infraloc_core::time::{Duration, Timestamp};

use super::report::ImportReport;
use crate::IoError;

/// The sync word that starts every packet.
pub const MAGIC: [u8; 8] = [0x02, 0x01, 0x04, 0x03, 0x06, 0x05, 0x08, 0x07];
/// Frame header length of the out-of-box layout, magic word included, bytes.
pub const HEADER_BYTES: usize = 40;
/// Frame header length of the traffic-monitoring layout, magic word included, bytes.
pub const TM_HEADER_BYTES: usize = 52;
/// TLV header length (type, length), bytes.
pub const TLV_HEADER_BYTES: usize = 8;
/// Largest packet accepted, bytes: a full range-Doppler heat map (1024 range x 256 Doppler
/// bins of `u16`, 512 KiB) plus points fits; a longer length field is taken as corrupt.
pub const MAX_PACKET_BYTES: u32 = 1 << 20;
/// TLV type of the detected points (out-of-box layout).
pub const TLV_DETECTED_POINTS: u32 = 1;
/// TLV type of the detected points' side info (SNR, noise; out-of-box layout).
pub const TLV_SIDE_INFO: u32 = 7;
/// TLV type of the target list (out-of-box layout, Industrial Toolbox 4.x tracking labs).
pub const TLV_TARGET_LIST: u32 = 1010;
/// TLV type of the target index (out-of-box layout, Industrial Toolbox 4.x tracking labs).
pub const TLV_TARGET_INDEX: u32 = 1011;
/// TLV type of the target list (traffic-monitoring layout).
pub const TM_TLV_TARGET_LIST: u32 = 7;
/// TLV type of the target index (traffic-monitoring layout).
pub const TM_TLV_TARGET_INDEX: u32 = 8;
/// Bytes of one target record of the 3-D group tracker.
pub const TARGET_BYTES: usize = 112;
/// Bytes of one detected point (`x, y, z, velocity` as `f32`).
const POINT_BYTES: usize = 16;
/// Bytes of one side-info entry (`snr, noise` as `i16`).
const SIDE_INFO_BYTES: usize = 4;
/// Side-info values are in tenths of a dB.
const SIDE_INFO_DB_PER_UNIT: f64 = 0.1;
/// First SDK major version with the float point cloud (`DPIF_PointCloudCartesian`).
const FIRST_FLOAT_POINTS_SDK_MAJOR: u32 = 3;
/// Target-index values at and above this are not track ids (253 weak, 254 outside the
/// boundary box, 255 not associated).
const FIRST_INDEX_SENTINEL: u8 = 253;

// Offsets of the header fields, magic word included.
const OFF_VERSION: usize = 8;
// Out-of-box layout.
const OFF_TOTAL_LEN: usize = 12;
const OFF_FRAME_NUMBER: usize = 20;
const OFF_NUM_OBJECTS: usize = 28;
const OFF_NUM_TLVS: usize = 32;
const OFF_SUBFRAME: usize = 36;
// Traffic-monitoring layout.
const TM_OFF_TOTAL_LEN: usize = 20;
const TM_OFF_FRAME_NUMBER: usize = 24;
const TM_OFF_SUBFRAME: usize = 28;
const TM_OFF_NUM_TLVS: usize = 48;

// Offsets inside a target record.
const TARGET_OFF_POS: usize = 4;
const TARGET_OFF_VEL: usize = 16;

// Report keys.
const MAPPED_POINTS: &str = "TLV 1 detected points (packets)";
const MAPPED_SIDE_INFO: &str = "TLV 7 detected-points side info (packets)";
const MAPPED_TARGETS: &str = "target list TLVs (packets)";
const MAPPED_INDEX: &str = "target index TLVs (packets; checked, membership not carried)";
const MAPPED_INDEX_POINTS: &str = "target index entries naming a track";
const SKIP_BYTES: &str = "bytes outside packets (before a magic word)";
const SKIP_CORRUPT: &str = "corrupt packets";
const SKIP_TRUNCATED: &str = "truncated packets";
const SKIP_OLD_FRAME: &str = "packets numbered before the first packet";
const SKIP_BAD_POINT: &str = "points non-finite or at zero horizontal range";
const SKIP_BAD_TARGET: &str = "targets non-finite or at zero horizontal range";
const SKIP_SIDE_INFO: &str = "side-info TLVs not one entry per point (SNR defaulted)";
const UNMAPPED_OLD_SDK: &str = "packets of an SDK before 3.0 (other point layout)";
const UNMAPPED_TARGET_SIZE: &str =
    "target list TLVs not a multiple of 112 bytes (2-D tracker record?)";

/// Which packet layout a capture uses (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TiLayout {
    /// 40-byte header, TLV length of the payload: the SDK 3.x out-of-box demo (TLVs 1, 7) and
    /// the Industrial Toolbox 4.x tracking labs (TLVs 1010, 1011).
    #[default]
    OutOfBox,
    /// 52-byte header, TLV length including its header: the Traffic Monitoring lab (TLVs 7, 8).
    TrafficMonitoring,
}

impl TiLayout {
    /// Header length, magic word included, bytes.
    pub fn header_bytes(self) -> usize {
        match self {
            TiLayout::OutOfBox => HEADER_BYTES,
            TiLayout::TrafficMonitoring => TM_HEADER_BYTES,
        }
    }

    /// TLV types of the target list and the target index.
    pub fn tracker_tlvs(self) -> (u32, u32) {
        match self {
            TiLayout::OutOfBox => (TLV_TARGET_LIST, TLV_TARGET_INDEX),
            TiLayout::TrafficMonitoring => (TM_TLV_TARGET_LIST, TM_TLV_TARGET_INDEX),
        }
    }
}

/// How a capture is read, stamped and named.
#[derive(Debug, Clone, PartialEq)]
pub struct TiRadarOptions {
    /// Sensor id of the frames (default `radar`).
    pub sensor: SensorId,
    /// The chirp configuration's frame period (`frameCfg` periodicity, e.g. 100 ms).
    pub frame_period: Duration,
    /// Stamp of the first packet (default 0).
    pub start: Timestamp,
    /// SNR written when a packet has no usable side info, and for tracker objects, dB
    /// (default 0).
    pub snr_db_without_side_info: f64,
    /// The packet layout (default [`TiLayout::OutOfBox`]).
    pub layout: TiLayout,
}

impl TiRadarOptions {
    /// Options with this frame period and the defaults otherwise.
    pub fn new(frame_period: Duration) -> Self {
        TiRadarOptions {
            sensor: SensorId::new("radar"),
            frame_period,
            start: Timestamp::ZERO,
            snr_db_without_side_info: 0.0,
            layout: TiLayout::OutOfBox,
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
    /// Tracker targets, converted (module docs); `None` if the packet had no target list.
    pub objects: Option<Vec<RadarObject>>,
}

/// Parses a UART capture held in memory, resynchronising after damage (module docs).
///
/// Returns the packets in input order; everything seen is counted in `report`.
pub fn parse(
    bytes: &[u8],
    layout: TiLayout,
    snr_db_default: f64,
    report: &mut ImportReport,
) -> Vec<TiPacket> {
    let mut packets = Vec::new();
    let mut pos = 0usize;
    while let Some(start) = find_magic(bytes, pos) {
        report.skipped(SKIP_BYTES, (start - pos) as u64);
        match parse_packet(bytes, start, layout, snr_db_default, report) {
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

fn u16_at(bytes: &[u8], at: usize) -> Option<u16> {
    let b = bytes.get(at..at.checked_add(2)?)?;
    Some(u16::from_le_bytes([b[0], b[1]]))
}

fn f32_at(bytes: &[u8], at: usize) -> f32 {
    f32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]])
}

fn i16_at(bytes: &[u8], at: usize) -> i16 {
    i16::from_le_bytes([bytes[at], bytes[at + 1]])
}

/// The TLV payloads a packet's walk found (the first of each mapped type).
#[derive(Default)]
struct Tlvs<'a> {
    points: Option<&'a [u8]>,
    side_info: Option<&'a [u8]>,
    targets: Option<&'a [u8]>,
    index: Option<&'a [u8]>,
    other: Vec<u32>,
}

/// Parses the packet at `start` (a magic word). `Ok((packet, end))`: `packet` is `None` for a
/// packet counted as not mapped; `Err(kind)`: the report key of the damage.
fn parse_packet(
    bytes: &[u8],
    start: usize,
    layout: TiLayout,
    snr_db_default: f64,
    report: &mut ImportReport,
) -> Result<(Option<TiPacket>, usize), &'static str> {
    let header_bytes = layout.header_bytes();
    let Some(header) = bytes.get(start..start + header_bytes) else {
        return Err(SKIP_TRUNCATED);
    };
    let field = |off| u32_at(header, off).unwrap_or(0);
    let (off_total_len, off_frame_number) = match layout {
        TiLayout::OutOfBox => (OFF_TOTAL_LEN, OFF_FRAME_NUMBER),
        TiLayout::TrafficMonitoring => (TM_OFF_TOTAL_LEN, TM_OFF_FRAME_NUMBER),
    };
    let total_len = field(off_total_len);
    if (total_len as usize) < header_bytes || total_len > MAX_PACKET_BYTES {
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
    let (num_tlvs, subframe, num_objects) = match layout {
        TiLayout::OutOfBox => (
            field(OFF_NUM_TLVS) as usize,
            field(OFF_SUBFRAME),
            Some(field(OFF_NUM_OBJECTS) as usize),
        ),
        TiLayout::TrafficMonitoring => (
            usize::from(u16_at(header, TM_OFF_NUM_TLVS).unwrap_or(0)),
            field(TM_OFF_SUBFRAME),
            None,
        ),
    };
    // Each TLV takes at least its header: a larger count cannot fit.
    if num_tlvs > (packet.len() - header_bytes) / TLV_HEADER_BYTES {
        return Err(SKIP_CORRUPT);
    }
    let tlvs = walk_tlvs(packet, header_bytes, num_tlvs, layout)?;
    if let Some(raw) = tlvs.points
        && (raw.len() % POINT_BYTES != 0 || Some(raw.len() / POINT_BYTES) != num_objects)
    {
        return Err(SKIP_CORRUPT);
    }
    if layout == TiLayout::OutOfBox && version >> 24 < FIRST_FLOAT_POINTS_SDK_MAJOR {
        report.unmapped(UNMAPPED_OLD_SDK, 1);
        return Ok((None, end));
    }
    for &kind in &tlvs.other {
        report.unmapped(&format!("TLV {kind} ({})", tlv_name(layout, kind)), 1);
    }
    let points = tlvs.points.map(|raw| decode_points(raw, tlvs.side_info, snr_db_default, report));
    if tlvs.points.is_none() && tlvs.side_info.is_some() {
        report.unmapped("TLV 7 side info without detected points", 1);
    }
    let objects = tlvs.targets.and_then(|raw| decode_targets(raw, snr_db_default, report));
    if let Some(index) = tlvs.index {
        report.mapped(MAPPED_INDEX, 1);
        let named = index.iter().filter(|&&t| t < FIRST_INDEX_SENTINEL).count();
        report.mapped(MAPPED_INDEX_POINTS, named as u64);
    }
    let packet = TiPacket {
        offset: start,
        version,
        frame_number: field(off_frame_number),
        subframe,
        points,
        objects,
    };
    Ok((Some(packet), end))
}

/// Walks `num_tlvs` TLVs after the header; a TLV that does not fit makes the packet corrupt.
fn walk_tlvs(
    packet: &[u8],
    header_bytes: usize,
    num_tlvs: usize,
    layout: TiLayout,
) -> Result<Tlvs<'_>, &'static str> {
    let (target_list, target_index) = layout.tracker_tlvs();
    let mut tlvs = Tlvs::default();
    let mut at = header_bytes;
    for _ in 0..num_tlvs {
        let (Some(kind), Some(len)) = (u32_at(packet, at), u32_at(packet, at + 4)) else {
            return Err(SKIP_CORRUPT);
        };
        let payload_len = match layout {
            TiLayout::OutOfBox => len as usize,
            TiLayout::TrafficMonitoring => {
                (len as usize).checked_sub(TLV_HEADER_BYTES).ok_or(SKIP_CORRUPT)?
            }
        };
        let body = at + TLV_HEADER_BYTES;
        let Some(payload) = body.checked_add(payload_len).and_then(|e| packet.get(body..e)) else {
            return Err(SKIP_CORRUPT);
        };
        let oob = layout == TiLayout::OutOfBox;
        let slot = match kind {
            TLV_DETECTED_POINTS if oob => &mut tlvs.points,
            TLV_SIDE_INFO if oob => &mut tlvs.side_info,
            k if k == target_list => &mut tlvs.targets,
            k if k == target_index => &mut tlvs.index,
            _ => {
                tlvs.other.push(kind);
                at = body + payload.len();
                continue;
            }
        };
        if slot.is_none() {
            *slot = Some(payload);
        } else {
            tlvs.other.push(kind);
        }
        at = body + payload.len();
    }
    Ok(tlvs)
}

fn decode_points(
    raw: &[u8],
    side_info: Option<&[u8]>,
    snr_db_default: f64,
    report: &mut ImportReport,
) -> Vec<RadarPoint> {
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
        let xyzv = [f32_at(raw, p), f32_at(raw, p + 4), f32_at(raw, p + 8), f32_at(raw, p + 12)];
        match convert_point(xyzv.map(f64::from), snr_db) {
            Some(point) => out.push(point),
            None => report.skipped(SKIP_BAD_POINT, 1),
        }
    }
    out
}

/// The objects of a target-list payload; `None` (counted) if it is not whole records.
fn decode_targets(raw: &[u8], snr_db: f64, report: &mut ImportReport) -> Option<Vec<RadarObject>> {
    if !raw.len().is_multiple_of(TARGET_BYTES) {
        report.unmapped(UNMAPPED_TARGET_SIZE, 1);
        return None;
    }
    report.mapped(MAPPED_TARGETS, 1);
    let n = raw.len() / TARGET_BYTES;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let t = k * TARGET_BYTES;
        let id = u32_at(raw, t).unwrap_or(0);
        let at = |off: usize| f64::from(f32_at(raw, t + off));
        let pos = [at(TARGET_OFF_POS), at(TARGET_OFF_POS + 4)];
        let vel = [at(TARGET_OFF_VEL), at(TARGET_OFF_VEL + 4)];
        match convert_target(pos, vel, snr_db) {
            Some(point) => out.push(RadarObject { id, point }),
            None => report.skipped(SKIP_BAD_TARGET, 1),
        }
    }
    Some(out)
}

/// A tracker target, position `[x right, y forward]` and velocity `[vx, vy]` in TI's frame, as
/// a point in infraloc's planar radar frame (module docs); `None` if non-finite or at zero
/// horizontal range.
pub fn convert_target(
    [x_right, y_fwd]: [f64; 2],
    [vx_right, vy_fwd]: [f64; 2],
    snr_db: f64,
) -> Option<RadarPoint> {
    let (x, y, vx, vy) = (y_fwd, -x_right, vy_fwd, -vx_right);
    let range_m = x.hypot(y);
    let point = RadarPoint {
        range_m,
        azimuth_rad: y.atan2(x),
        range_rate_mps: (x * vx + y * vy) / range_m,
        snr_db,
    };
    let finite = [point.range_m, point.azimuth_rad, point.range_rate_mps, point.snr_db]
        .iter()
        .all(|q| q.is_finite());
    (finite && range_m > 0.0).then_some(point)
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

/// TI's name of a TLV type in this layout, for the report.
fn tlv_name(layout: TiLayout, kind: u32) -> &'static str {
    match (layout, kind) {
        (TiLayout::OutOfBox, 1) => "detected points",
        (TiLayout::OutOfBox, 2) => "range profile",
        (TiLayout::OutOfBox, 3) => "noise profile",
        (TiLayout::OutOfBox, 4) => "azimuth static heat map",
        (TiLayout::OutOfBox, 5) => "range-Doppler heat map",
        (TiLayout::OutOfBox, 6) => "statistics",
        (TiLayout::OutOfBox, 7) => "detected-points side info",
        (TiLayout::OutOfBox, 8) => "azimuth-elevation static heat map",
        (TiLayout::OutOfBox, 9) => "temperature statistics",
        (TiLayout::OutOfBox, 1010) => "target list",
        (TiLayout::OutOfBox, 1011) => "target index",
        (TiLayout::OutOfBox, 1012) => "target height",
        (TiLayout::OutOfBox, 1020) => "compressed point cloud",
        (TiLayout::OutOfBox, 1021) => "presence indication",
        (TiLayout::TrafficMonitoring, 6) => "point cloud",
        (TiLayout::TrafficMonitoring, 7) => "target list",
        (TiLayout::TrafficMonitoring, 8) => "target index",
        (TiLayout::TrafficMonitoring, 9) => "point cloud side info",
        _ => "unknown",
    }
}

/// Stamps parsed packets as frames (module docs, "Timing"): a packet's points give a
/// [`FrameData::RadarPoints`] frame and its targets a [`FrameData::RadarObjects`] frame of the
/// same stamp (a packet with an empty TLV gives an empty scan / object list; one with neither
/// TLV gives no frame).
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
        if packet.points.is_none() && packet.objects.is_none() {
            continue;
        }
        let Some(since_first) = packet.frame_number.checked_sub(first) else {
            report.skipped(SKIP_OLD_FRAME, 1);
            continue;
        };
        let offset_ns = i64::from(since_first).saturating_mul(options.frame_period.as_nanos());
        let stamp = Timestamp::from_nanos(options.start.as_nanos().saturating_add(offset_ns));
        let data = [
            packet.points.map(FrameData::RadarPoints),
            packet.objects.map(FrameData::RadarObjects),
        ];
        for data in data.into_iter().flatten() {
            out.push(SensorFrame { stamp, sensor: options.sensor.clone(), data });
        }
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
    let packets = parse(&bytes, options.layout, options.snr_db_without_side_info, &mut report);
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

/// Builds packets in TI's documented layouts, for tests and examples (one place shared by the
/// crate's and the binary's tests; not part of the supported API).
#[doc(hidden)]
pub mod testing {
    use super::{MAGIC, TARGET_BYTES, TLV_HEADER_BYTES, TiLayout};

    /// Packets are padded to a multiple of this many bytes.
    pub const PACKET_ALIGN: usize = 32;
    /// SDK 3.5.0.4, as an IWR6843 running the SDK 3.5 out-of-box demo reports it.
    pub const VERSION_3_5: u32 = 0x0305_0004;
    /// Platform field of an IWR6843.
    pub const PLATFORM_6843: u32 = 0x000A_6843;

    /// One packet: header fields and its TLVs in order.
    #[derive(Debug, Clone)]
    pub struct PacketBuilder {
        /// The layout written.
        pub layout: TiLayout,
        /// Version field.
        pub version: u32,
        /// Frame number.
        pub frame: u32,
        /// `numDetectedObj` (out-of-box layout only).
        pub num_points: u32,
        /// TLVs (type, payload) in order.
        pub tlvs: Vec<(u32, Vec<u8>)>,
    }

    impl PacketBuilder {
        /// An empty packet of frame `frame` (SDK 3.5 version field).
        pub fn new(layout: TiLayout, frame: u32) -> Self {
            PacketBuilder { layout, version: VERSION_3_5, frame, num_points: 0, tlvs: Vec::new() }
        }

        /// Adds a type-1 points TLV (`x right, y boresight, z up, radial velocity`) and sets
        /// `numDetectedObj`.
        pub fn points(mut self, points: &[[f32; 4]]) -> Self {
            self.num_points = points.len() as u32;
            self.tlv(
                super::TLV_DETECTED_POINTS,
                points.iter().flatten().flat_map(|v| v.to_le_bytes()).collect(),
            )
        }

        /// Adds a type-7 side-info TLV (`snr, noise`, 0.1 dB).
        pub fn side_info(self, side: &[[i16; 2]]) -> Self {
            self.tlv(
                super::TLV_SIDE_INFO,
                side.iter().flatten().flat_map(|v| v.to_le_bytes()).collect(),
            )
        }

        /// Adds the layout's target-list TLV: `(track id, position [x, y, z], velocity
        /// [x, y, z])`, accelerations 0, covariance identity, gain 3, confidence 1.
        pub fn targets(self, targets: &[(u32, [f32; 3], [f32; 3])]) -> Self {
            let mut payload = Vec::with_capacity(targets.len() * TARGET_BYTES);
            for (id, pos, vel) in targets {
                payload.extend(id.to_le_bytes());
                let mut floats: Vec<f32> = pos.iter().chain(vel).copied().collect();
                floats.extend([0.0; 3]);
                floats.extend((0..16).map(|k| if k % 5 == 0 { 1.0 } else { 0.0 }));
                floats.extend([3.0, 1.0]);
                payload.extend(floats.iter().flat_map(|v| v.to_le_bytes()));
            }
            let kind = self.layout.tracker_tlvs().0;
            self.tlv(kind, payload)
        }

        /// Adds the layout's target-index TLV (one track id per point).
        pub fn target_index(self, index: &[u8]) -> Self {
            let kind = self.layout.tracker_tlvs().1;
            self.tlv(kind, index.to_vec())
        }

        /// Adds any TLV.
        pub fn tlv(mut self, kind: u32, payload: Vec<u8>) -> Self {
            self.tlvs.push((kind, payload));
            self
        }

        /// The packet's bytes, padded to [`PACKET_ALIGN`].
        pub fn bytes(&self) -> Vec<u8> {
            let header = self.layout.header_bytes();
            let body: usize = self.tlvs.iter().map(|(_, p)| TLV_HEADER_BYTES + p.len()).sum();
            let total = (header + body).div_ceil(PACKET_ALIGN) * PACKET_ALIGN;
            let mut out = MAGIC.to_vec();
            let n_tlvs = self.tlvs.len() as u32;
            match self.layout {
                TiLayout::OutOfBox => {
                    let fields = [
                        self.version,
                        total as u32,
                        PLATFORM_6843,
                        self.frame,
                        123_456,
                        self.num_points,
                        n_tlvs,
                        0,
                    ];
                    out.extend(fields.iter().flat_map(|v| v.to_le_bytes()));
                }
                TiLayout::TrafficMonitoring => {
                    // version, platform, time stamp, length, frame, sub-frame, chirp margin,
                    // frame margin, UART time, tracker time; then numTLVs and checksum as u16.
                    let fields = [
                        self.version,
                        PLATFORM_6843,
                        123_456,
                        total as u32,
                        self.frame,
                        0,
                        10,
                        20,
                        30,
                        40,
                    ];
                    out.extend(fields.iter().flat_map(|v| v.to_le_bytes()));
                    out.extend((n_tlvs as u16).to_le_bytes());
                    out.extend(0u16.to_le_bytes());
                }
            }
            for (kind, payload) in &self.tlvs {
                let len = match self.layout {
                    TiLayout::OutOfBox => payload.len(),
                    TiLayout::TrafficMonitoring => payload.len() + TLV_HEADER_BYTES,
                };
                out.extend(kind.to_le_bytes());
                out.extend((len as u32).to_le_bytes());
                out.extend(payload);
            }
            out.resize(total, 0);
            out
        }
    }
}

//! Swift Navigation SBP logs (Piksi / Duro receivers) to [`FrameData::Gnss`].
//!
//! An SBP log is a stream of frames (Swift's "SBP specification"; libsbp's `sbp` crate):
//! preamble `0x55`, `u16` message type, `u16` sender, `u8` payload length, payload, `u16`
//! CRC-16/CCITT (XMODEM, over type .. payload), little-endian. This module frames the stream
//! itself — so that a corrupt frame costs one byte of resynchronisation, not the frame after it
//! — and decodes the payloads with the `sbp` crate ([`sbp::Sbp::from_parts`]).
//!
//! | SBP message | becomes |
//! |---|---|
//! | `MSG_POS_LLH` (522) | [`GnssFix`]: lat / lon degrees -> radians, `height` (m above the WGS84 ellipsoid), `horizontal_sigma_m` = `h_accuracy` / 1000 (the receiver's horizontal standard deviation, mm) |
//! | `MSG_POS_LLH_COV` (529) | [`GnssFix`] with `horizontal_sigma_m` = sqrt((`cov_n_n` + `cov_e_e`) / 2) (m², as the log reader's NavSatFix convention) |
//! | `MSG_GPS_TIME` (258) | the GPS week used to stamp the positions (not written) |
//! | everything else (`MSG_VEL_NED`, `MSG_BASELINE_NED`, observations, ephemerides, ...) | listed as not mapped, by name and type: infraloc's logs have no velocity or baseline channel |
//!
//! A position whose fix mode (`flags` bits 0-2) is 0 ("invalid") or whose accuracy is 0 is
//! skipped (counted). **Stamps** are GPS time, ns since the GPS epoch (1980-01-06 00:00:00
//! GPS): the position's time of week (`tow`, ms) in the week of the latest valid
//! `MSG_GPS_TIME` (moved by one week when the two times of week are more than half a week
//! apart: a rollover between them). Positions before any valid `MSG_GPS_TIME` are skipped
//! (counted). Frames with a bad CRC and bytes between frames are skipped (counted).

use std::path::Path;

use infraloc_core::geo::Geodetic;
use infraloc_core::stream::{FrameData, GnssFix, SensorFrame, SensorId};
use infraloc_core::time::Timestamp;
use sbp::{SbpMessage, messages::Sbp};

use super::report::ImportReport;
use crate::IoError;

/// Frame preamble.
pub const PREAMBLE: u8 = 0x55;
/// Bytes before the payload: preamble, type, sender, length.
const HEADER_BYTES: usize = 6;
/// Bytes of the CRC after the payload.
const CRC_BYTES: usize = 2;
/// CRC-16/CCITT (XMODEM) polynomial.
const CRC_POLY: u16 = 0x1021;
/// `flags` bits holding the fix mode of a position.
const FIX_MODE_MASK: u8 = 0b111;
/// `flags` bits of `MSG_GPS_TIME` holding the time source (0 = none).
const TIME_SOURCE_MASK: u8 = 0b111;
/// Millimetres per metre (SBP accuracies are in mm).
const MM_PER_M: f64 = 1000.0;
/// One GPS week, ms.
const WEEK_MS: i64 = 7 * 24 * 3600 * 1000;
/// Nanoseconds per millisecond.
const NS_PER_MS: i64 = 1_000_000;

const SKIP_BYTES: &str = "bytes outside frames (before a preamble)";
const SKIP_CRC: &str = "frames with a bad CRC";
const SKIP_TRUNCATED: &str = "preambles whose frame would run past the end of the file";
const SKIP_PARSE: &str = "frames whose payload does not parse";
const SKIP_NO_FIX: &str = "positions without a fix (fix mode 0) or accuracy";
const SKIP_NO_WEEK: &str = "positions before the first valid MSG_GPS_TIME (week unknown)";
const SKIP_BAD_POSITION: &str = "positions out of range (latitude / longitude / height)";

/// A decoded position message, every field as the receiver sent it (for callers that compare
/// against another decoder, and for the frames).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SbpPosition {
    /// Byte offset of the frame in the input.
    pub offset: usize,
    /// SBP message type (522 `MSG_POS_LLH` or 529 `MSG_POS_LLH_COV`).
    pub msg_type: u16,
    /// GPS time of week, ms.
    pub tow_ms: u32,
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Height above the WGS84 ellipsoid, m.
    pub height_m: f64,
    /// Horizontal 1-sigma accuracy, m (from `h_accuracy` mm or the covariance).
    pub horizontal_sigma_m: f64,
    /// Number of satellites.
    pub n_sats: u8,
    /// Status flags (bits 0-2: fix mode).
    pub flags: u8,
}

/// What [`decode`] found.
#[derive(Debug, Clone, Default)]
pub struct SbpLog {
    /// Every position message, mapped or not, in input order.
    pub positions: Vec<SbpPosition>,
    /// The frames to write, in input order.
    pub frames: Vec<SensorFrame>,
}

/// CRC-16/CCITT (XMODEM: initial 0, no reflection, no final xor).
pub fn crc16_xmodem(bytes: &[u8]) -> u16 {
    let mut crc = 0u16;
    for &b in bytes {
        crc ^= u16::from(b) << 8;
        for _ in 0..8 {
            crc = if crc & 0x8000 != 0 { (crc << 1) ^ CRC_POLY } else { crc << 1 };
        }
    }
    crc
}

/// One well-formed frame (its CRC checked): type, sender, payload, offset.
struct RawFrame<'a> {
    offset: usize,
    msg_type: u16,
    sender: u16,
    payload: &'a [u8],
}

/// Splits a byte stream into frames with a good CRC, resynchronising one byte after a bad one.
fn split_frames<'a>(bytes: &'a [u8], report: &mut ImportReport) -> Vec<RawFrame<'a>> {
    let mut out = Vec::new();
    let mut pos = 0usize;
    while let Some(rel) = bytes.get(pos..).and_then(|b| b.iter().position(|&x| x == PREAMBLE)) {
        let start = pos + rel;
        report.skipped(SKIP_BYTES, rel as u64);
        let Some(header) = bytes.get(start..start + HEADER_BYTES) else {
            report.skipped(SKIP_TRUNCATED, 1);
            report.skipped(SKIP_BYTES, (bytes.len() - start) as u64);
            return out;
        };
        let len = usize::from(header[5]);
        let end = start + HEADER_BYTES + len + CRC_BYTES;
        let Some(frame) = bytes.get(start..end) else {
            // Maybe a preamble byte inside other data: try the next one.
            report.skipped(SKIP_TRUNCATED, 1);
            report.skipped(SKIP_BYTES, 1);
            pos = start + 1;
            continue;
        };
        let crc_at = HEADER_BYTES + len;
        let given = u16::from_le_bytes([frame[crc_at], frame[crc_at + 1]]);
        if crc16_xmodem(&frame[1..crc_at]) != given {
            report.skipped(SKIP_CRC, 1);
            report.skipped(SKIP_BYTES, 1);
            pos = start + 1;
            continue;
        }
        out.push(RawFrame {
            offset: start,
            msg_type: u16::from_le_bytes([header[1], header[2]]),
            sender: u16::from_le_bytes([header[3], header[4]]),
            payload: &frame[HEADER_BYTES..crc_at],
        });
        pos = end;
    }
    report.skipped(SKIP_BYTES, (bytes.len().saturating_sub(pos)) as u64);
    out
}

/// Decodes an SBP log held in memory (module docs); everything seen is counted in `report`.
pub fn decode(bytes: &[u8], sensor: &SensorId, report: &mut ImportReport) -> SbpLog {
    let mut log = SbpLog::default();
    let mut week: Option<(u16, u32)> = None;
    for raw in split_frames(bytes, report) {
        let msg = match Sbp::from_parts(raw.msg_type, raw.sender, raw.payload) {
            Ok(m) => m,
            Err(_) => {
                report.skipped(SKIP_PARSE, 1);
                continue;
            }
        };
        let position = match &msg {
            Sbp::MsgGpsTime(t) => {
                if t.flags & TIME_SOURCE_MASK != 0 {
                    week = Some((t.wn, t.tow));
                }
                report.mapped("MSG_GPS_TIME (258, week for the stamps)", 1);
                continue;
            }
            Sbp::MsgPosLlh(p) => SbpPosition {
                horizontal_sigma_m: f64::from(p.h_accuracy) / MM_PER_M,
                ..base(&raw, p.tow, [p.lat, p.lon, p.height], p.n_sats, p.flags)
            },
            Sbp::MsgPosLlhCov(p) => SbpPosition {
                horizontal_sigma_m: ((f64::from(p.cov_n_n) + f64::from(p.cov_e_e)) / 2.0).sqrt(),
                ..base(&raw, p.tow, [p.lat, p.lon, p.height], p.n_sats, p.flags)
            },
            other => {
                let name = match other {
                    Sbp::Unknown(_) => "unknown",
                    known => known.message_name(),
                };
                report.unmapped(&format!("{name} ({})", raw.msg_type), 1);
                continue;
            }
        };
        log.positions.push(position);
        if let Some(frame) = position_frame(&position, week, sensor, report) {
            report.mapped(&format!("{} ({})", msg.message_name(), raw.msg_type), 1);
            log.frames.push(frame);
        }
    }
    log
}

/// A position of `raw` with these fields and no accuracy yet (the caller sets it).
fn base(raw: &RawFrame<'_>, tow_ms: u32, llh: [f64; 3], n_sats: u8, flags: u8) -> SbpPosition {
    let [lat_deg, lon_deg, height_m] = llh;
    SbpPosition {
        offset: raw.offset,
        msg_type: raw.msg_type,
        tow_ms,
        lat_deg,
        lon_deg,
        height_m,
        horizontal_sigma_m: f64::NAN,
        n_sats,
        flags,
    }
}

/// The frame of a position, or `None` (counted) if it cannot be one.
fn position_frame(
    p: &SbpPosition,
    week: Option<(u16, u32)>,
    sensor: &SensorId,
    report: &mut ImportReport,
) -> Option<SensorFrame> {
    let finite_sigma = p.horizontal_sigma_m.is_finite() && p.horizontal_sigma_m > 0.0;
    if p.flags & FIX_MODE_MASK == 0 || !finite_sigma {
        report.skipped(SKIP_NO_FIX, 1);
        return None;
    }
    let Some((wn, week_tow_ms)) = week else {
        report.skipped(SKIP_NO_WEEK, 1);
        return None;
    };
    let Ok(position) = Geodetic::from_degrees(p.lat_deg, p.lon_deg, p.height_m) else {
        report.skipped(SKIP_BAD_POSITION, 1);
        return None;
    };
    let mut wn = i64::from(wn);
    let dt_ms = i64::from(p.tow_ms) - i64::from(week_tow_ms);
    if dt_ms < -WEEK_MS / 2 {
        wn += 1;
    } else if dt_ms > WEEK_MS / 2 {
        wn -= 1;
    }
    let ms = wn * WEEK_MS + i64::from(p.tow_ms);
    Some(SensorFrame {
        stamp: Timestamp::from_nanos(ms * NS_PER_MS),
        sensor: sensor.clone(),
        data: FrameData::Gnss(GnssFix { position, horizontal_sigma_m: p.horizontal_sigma_m }),
    })
}

/// Reads an SBP log file (module docs) and returns what it holds and the report.
pub fn read_file(input: &Path, sensor: &SensorId) -> Result<(SbpLog, ImportReport), IoError> {
    let bytes =
        std::fs::read(input).map_err(|source| IoError::Io { path: input.to_path_buf(), source })?;
    let mut report = ImportReport::default();
    let log = decode(&bytes, sensor, &mut report);
    Ok((log, report))
}

//! The payload encoding: plain little-endian CDR (XCDR1, as ROS 2 and `infraloc_io::log` write
//! it, through the same [`CdrWriter`] / [`CdrReader`]), one struct per [`PayloadKind`]. The
//! field order and types are the IDL in `docs/wire.md`; the envelope around the payload is
//! [`crate::envelope`]'s.
//!
//! [`encode_payload`] checks the payload first ([`Payload::check`]); [`decode_payload`] reads
//! with every length and count bounds-checked, then applies the same check, so whatever it
//! returns satisfies the schema. Neither panics on any input.
//!
//! ```
//! use infraloc_core::time::Timestamp;
//! use infraloc_wire::codec::{decode_payload, encode_payload};
//! use infraloc_wire::{Payload, TrackBatch};
//!
//! let batch = Payload::Tracks(TrackBatch {
//!     pack_id: "mssp-1".into(),
//!     region: "a9".into(),
//!     stamp: Timestamp::from_nanos(1_000),
//!     tracks: vec![],
//! });
//! let bytes = encode_payload(&batch).unwrap();
//! assert_eq!(decode_payload(batch.kind(), &bytes).unwrap(), batch);
//! assert!(decode_payload(batch.kind(), &bytes[..bytes.len() - 1]).is_err());
//! ```

use infraloc_core::stream::TrackStatus;
use infraloc_core::time::Timestamp;
use infraloc_io::log::cdr::{CdrError, CdrReader, CdrWriter};

use crate::error::WireError;
use crate::schema::{
    MAX_TRACKS_PER_BATCH, Payload, PayloadKind, TrackBatch, VEHICLE_STATUSES, VehicleEstimate,
    WireTrack, parse_status,
};

/// The track statuses in the order of their wire byte (`0 tentative, 1 confirmed, 2 coasting`).
const TRACK_STATUSES: [TrackStatus; 3] =
    [TrackStatus::Tentative, TrackStatus::Confirmed, TrackStatus::Coasting];

/// The smallest encoded track, bytes: `track_id` (8), an empty-ish `class` (4 + 2), `status`
/// (1), four floats and ten covariance terms (14 x 8), the optional id's count (4), before
/// alignment. Bounds the track count a payload's length can hold.
const MIN_TRACK_BYTES: usize = 8 + 6 + 1 + 14 * 8 + 4;

/// A payload that does not decode: the field and the byte offset in the payload (counted from
/// its CDR encapsulation header), or the schema rule it breaks.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct DecodeError(pub String);

impl From<CdrError> for DecodeError {
    fn from(e: CdrError) -> Self {
        DecodeError(e.to_string())
    }
}

/// Encodes a payload as CDR (encapsulation header included), after checking it.
pub fn encode_payload(payload: &Payload) -> Result<Vec<u8>, WireError> {
    payload.check()?;
    let mut w = CdrWriter::new();
    match payload {
        Payload::Tracks(b) => {
            w.string(&b.pack_id).map_err(cdr("pack_id"))?;
            w.string(&b.region).map_err(cdr("region"))?;
            w.i64(b.stamp.as_nanos());
            w.seq_len(b.tracks.len()).map_err(cdr("tracks"))?;
            for t in &b.tracks {
                w.u64(t.track_id);
                w.string(&t.class).map_err(cdr("class"))?;
                w.u8(track_status_byte(t.status));
                w.f64_array(&t.position_m);
                w.f64_array(&t.velocity_mps);
                w.f64_array(&upper_triangle(&t.cov));
                match &t.announced_id {
                    None => w.seq_len(0).map_err(cdr("announced_id"))?,
                    Some(id) => {
                        w.seq_len(1).map_err(cdr("announced_id"))?;
                        w.string(id).map_err(cdr("announced_id"))?;
                    }
                }
            }
        }
        Payload::Vehicle(v) => {
            w.string(&v.vehicle_id).map_err(cdr("vehicle_id"))?;
            w.i64(v.stamp.as_nanos());
            w.f64(v.x_m);
            w.f64(v.y_m);
            w.f64(v.yaw_rad);
            w.f64_array(&upper_triangle(&v.cov_xy));
            let status = parse_status(&v.status)
                .and_then(|s| VEHICLE_STATUSES.iter().position(|k| *k == s))
                .ok_or_else(|| WireError::field("status", format!("{:?} unknown", v.status)))?;
            // At most four statuses: the index fits a byte.
            w.u8(status as u8);
            w.f64(v.hpl_m);
        }
    }
    Ok(w.into_bytes())
}

/// A writer error as a field error of the payload.
fn cdr(field: &'static str) -> impl Fn(CdrError) -> WireError {
    move |e| WireError::field(field, e.message)
}

/// Decodes a payload of the given kind. Every byte must be accounted for (at most the CDR
/// writer's 3 bytes of final padding may follow the last field), and the result must pass
/// [`Payload::check`].
pub fn decode_payload(kind: PayloadKind, bytes: &[u8]) -> Result<Payload, DecodeError> {
    let mut r = CdrReader::new(bytes)?;
    let payload = match kind {
        PayloadKind::Tracks => {
            let pack_id = r.string("pack_id")?;
            let region = r.string("region")?;
            let stamp = Timestamp::from_nanos(r.i64("stamp_ns")?);
            let n = r.seq_len("tracks", MIN_TRACK_BYTES)?;
            if n > MAX_TRACKS_PER_BATCH {
                return Err(DecodeError(format!(
                    "field `tracks`: {n} tracks, at most {MAX_TRACKS_PER_BATCH}"
                )));
            }
            let mut tracks = Vec::with_capacity(n);
            for i in 0..n {
                tracks.push(read_track(&mut r).map_err(|e| e.within("tracks", i))?);
            }
            Payload::Tracks(TrackBatch { pack_id, region, stamp, tracks })
        }
        PayloadKind::Vehicle => {
            let vehicle_id = r.string("vehicle_id")?;
            let stamp = Timestamp::from_nanos(r.i64("stamp_ns")?);
            let [x_m, y_m, yaw_rad] = r.finite_f64s(["x_m", "y_m", "yaw_rad"])?;
            let cov = r.finite_f64s(["cov_xy", "cov_xy", "cov_xy"])?;
            let at = r.position();
            let status_byte = r.u8("status")?;
            let status = VEHICLE_STATUSES.get(usize::from(status_byte)).ok_or_else(|| {
                DecodeError(format!(
                    "CDR payload byte {at}: field `status`: unknown status byte {status_byte}"
                ))
            })?;
            let hpl_m = r.finite_f64("hpl_m")?;
            Payload::Vehicle(VehicleEstimate {
                vehicle_id,
                stamp,
                x_m,
                y_m,
                yaw_rad,
                cov_xy: [[cov[0], cov[1]], [cov[1], cov[2]]],
                status: status.name().to_owned(),
                hpl_m,
            })
        }
    };
    r.finish()?;
    payload.check().map_err(|e| DecodeError(e.to_string()))?;
    Ok(payload)
}

fn read_track(r: &mut CdrReader<'_>) -> Result<WireTrack, CdrError> {
    let track_id = r.u64("track_id")?;
    let class = r.string("class")?;
    let at = r.position();
    let status_byte = r.u8("status")?;
    let status = *TRACK_STATUSES.get(usize::from(status_byte)).ok_or_else(|| CdrError {
        offset: at,
        message: format!("field `status`: unknown track status byte {status_byte}"),
        non_finite: false,
    })?;
    let position_m = r.finite_f64s(["x_m", "y_m"])?;
    let velocity_mps = r.finite_f64s(["vx_mps", "vy_mps"])?;
    let u: [f64; 10] = r.finite_f64s(["cov"; 10])?;
    let cov = [
        [u[0], u[1], u[2], u[3]],
        [u[1], u[4], u[5], u[6]],
        [u[2], u[5], u[7], u[8]],
        [u[3], u[6], u[8], u[9]],
    ];
    let at = r.position();
    let announced_id = match r.u32("announced_id")? {
        0 => None,
        1 => Some(r.string("announced_id")?),
        n => {
            return Err(CdrError {
                offset: at,
                message: format!("field `announced_id`: sequence<string, 1> of {n} elements"),
                non_finite: false,
            });
        }
    };
    Ok(WireTrack { track_id, class, status, position_m, velocity_mps, cov, announced_id })
}

fn track_status_byte(s: TrackStatus) -> u8 {
    match s {
        TrackStatus::Tentative => 0,
        TrackStatus::Confirmed => 1,
        TrackStatus::Coasting => 2,
    }
}

/// The upper triangle of a symmetric `N x N` matrix, row by row (`N (N + 1) / 2` values).
fn upper_triangle<const N: usize>(m: &[[f64; N]; N]) -> Vec<f64> {
    (0..N).flat_map(|r| (r..N).map(move |c| m[r][c])).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn track_status_bytes_follow_the_table() {
        for (i, s) in TRACK_STATUSES.iter().enumerate() {
            assert_eq!(usize::from(track_status_byte(*s)), i);
        }
    }

    #[test]
    fn min_track_bytes_is_a_lower_bound() {
        let t = WireTrack {
            track_id: 0,
            class: "c".into(),
            status: TrackStatus::Tentative,
            position_m: [0.0; 2],
            velocity_mps: [0.0; 2],
            cov: [
                [1.0, 0.0, 0.0, 0.0],
                [0.0, 1.0, 0.0, 0.0],
                [0.0, 0.0, 1.0, 0.0],
                [0.0, 0.0, 0.0, 1.0],
            ],
            announced_id: None,
        };
        let one = Payload::Tracks(TrackBatch {
            pack_id: "p".into(),
            region: "r".into(),
            stamp: Timestamp::ZERO,
            tracks: vec![t],
        });
        let mut none = one.clone();
        if let Payload::Tracks(b) = &mut none {
            b.tracks.clear();
        }
        let d = encode_payload(&one).unwrap().len() - encode_payload(&none).unwrap().len();
        assert!(d >= MIN_TRACK_BYTES, "{d} < {MIN_TRACK_BYTES}");
    }
}

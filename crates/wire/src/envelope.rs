//! The signed envelope around a payload. Little-endian, fixed header, then the CDR payload, then
//! the Ed25519 signature over every byte before it:
//!
//! | offset | bytes | field |
//! |---|---|---|
//! | 0 | 4 | magic `ILWM` (`49 4c 57 4d`) |
//! | 4 | 2 | schema version, `u16` ([`SCHEMA_VERSION`]) |
//! | 6 | 1 | payload kind, `u8` (1 tracks, 2 vehicle) |
//! | 7 | 1 | key id length `k`, `u8` (1 to [`MAX_KEY_ID_BYTES`]) |
//! | 8 | k | key id, ASCII |
//! | 8 + k | 8 | sequence number, `u64` |
//! | 16 + k | 8 | send stamp, `i64` ns (the sender's clock) |
//! | 24 + k | 4 | payload length `n`, `u32` |
//! | 28 + k | n | payload, CDR ([`crate::codec`]) |
//! | 28 + k + n | 64 | Ed25519 signature (RFC 8032) of bytes `0 .. 28 + k + n` |
//!
//! The signature covers the magic, the version and the kind too, so none of them can be
//! changed without breaking it. A message is exactly `92 + k + n` bytes and at most
//! [`MAX_MESSAGE_BYTES`].

use infraloc_core::time::Timestamp;

use crate::SCHEMA_VERSION;
use crate::codec::encode_payload;
use crate::error::WireError;
use crate::keys::PackKey;
use crate::schema::{Payload, PayloadKind};

/// The first four bytes of every message.
pub const MAGIC: [u8; 4] = *b"ILWM";

/// The longest key id an envelope may carry, bytes (ids are 16 hex digits today; the length
/// byte leaves room for other schemes without a new envelope).
pub const MAX_KEY_ID_BYTES: usize = 64;

/// Length of an Ed25519 signature, bytes.
pub const SIGNATURE_BYTES: usize = 64;

/// The header's fixed part: magic, version, kind, key id length (before the key id).
const PREFIX_BYTES: usize = 8;
/// Sequence number, send stamp and payload length (after the key id).
const COUNTERS_BYTES: usize = 8 + 8 + 4;

/// The largest message a receiver reads, bytes. A batch of
/// [`MAX_TRACKS_PER_BATCH`](crate::schema::MAX_TRACKS_PER_BATCH) tracks with every string at
/// its longest fits (a test checks it); anything longer is rejected before any parsing.
pub const MAX_MESSAGE_BYTES: usize = 2 * 1024 * 1024;

/// The smallest possible message: the fixed header with a one-byte key id, the CDR
/// encapsulation header and the signature.
pub const MIN_MESSAGE_BYTES: usize = PREFIX_BYTES + 1 + COUNTERS_BYTES + 4 + SIGNATURE_BYTES;

/// Signs and frames one message: `payload` (checked against the schema first), from `key`'s
/// publisher, with sequence number `seq` (strictly increasing per key: [`Sequence`]) and the
/// sender's clock `sent`.
///
/// Fails, naming the field, if the payload breaks the schema or names a publisher other than
/// the key's (`pack_id` / `vehicle_id` must be [`PackKey::pack_id`]).
///
/// ```
/// use infraloc_core::time::Timestamp;
/// use infraloc_wire::{seal, PackKey, Payload, TrackBatch};
///
/// let key = PackKey::from_seed("mssp-1", [9; 32]).unwrap();
/// let batch = TrackBatch {
///     pack_id: "mssp-1".into(), region: "a9".into(), stamp: Timestamp::from_nanos(10), tracks: vec![],
/// };
/// let bytes = seal(&Payload::Tracks(batch.clone()), &key, 1, Timestamp::from_nanos(11)).unwrap();
/// assert_eq!(&bytes[..4], b"ILWM");
///
/// let rogue = TrackBatch { pack_id: "mssp-2".into(), ..batch };
/// assert!(seal(&Payload::Tracks(rogue), &key, 2, Timestamp::from_nanos(12)).is_err());
/// ```
pub fn seal(
    payload: &Payload,
    key: &PackKey,
    seq: u64,
    sent: Timestamp,
) -> Result<Vec<u8>, WireError> {
    if payload.publisher_id() != key.pack_id() {
        return Err(WireError::IdentityMismatch {
            claimed: payload.publisher_id().to_owned(),
            key_owner: key.pack_id().to_owned(),
            key_id: key.key_id(),
        });
    }
    let body = encode_payload(payload)?;
    let bytes = seal_encoded(payload.kind(), &body, key, seq, sent)?;
    if bytes.len() > MAX_MESSAGE_BYTES {
        return Err(WireError::field(
            "payload",
            format!("message of {} bytes, at most {MAX_MESSAGE_BYTES}", bytes.len()),
        ));
    }
    Ok(bytes)
}

/// Frames and signs already-encoded payload bytes, with **no** schema check: for [`seal`], and
/// for tests and tools that need a validly signed message around arbitrary bytes (a receiver
/// still decodes and checks them: a bad body is [`Rejection::Malformed`](crate::Rejection)).
/// Publishers use [`seal`].
pub fn seal_encoded(
    kind: PayloadKind,
    body: &[u8],
    key: &PackKey,
    seq: u64,
    sent: Timestamp,
) -> Result<Vec<u8>, WireError> {
    let key_id = key.key_id();
    let key_id_len = u8::try_from(key_id.len())
        .ok()
        .filter(|&k| usize::from(k) <= MAX_KEY_ID_BYTES)
        .ok_or_else(|| WireError::field("key_id", "longer than MAX_KEY_ID_BYTES"))?;
    let body_len = u32::try_from(body.len())
        .map_err(|_| WireError::field("payload", format!("{} bytes", body.len())))?;
    let mut out = Vec::with_capacity(
        PREFIX_BYTES + key_id.len() + COUNTERS_BYTES + body.len() + SIGNATURE_BYTES,
    );
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&SCHEMA_VERSION.to_le_bytes());
    out.push(kind as u8);
    out.push(key_id_len);
    out.extend_from_slice(key_id.as_bytes());
    out.extend_from_slice(&seq.to_le_bytes());
    out.extend_from_slice(&sent.as_nanos().to_le_bytes());
    out.extend_from_slice(&body_len.to_le_bytes());
    out.extend_from_slice(body);
    let signature = key.sign(&out);
    out.extend_from_slice(&signature.to_bytes());
    Ok(out)
}

/// A message's envelope, parsed but not yet verified.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Envelope<'a> {
    pub kind: PayloadKind,
    pub key_id: &'a str,
    pub seq: u64,
    pub sent: Timestamp,
    pub body: &'a [u8],
    /// Bytes `0 .. 28 + k + n`: what the signature signs.
    pub signed: &'a [u8],
    pub signature: [u8; SIGNATURE_BYTES],
}

/// Why an envelope does not parse.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum EnvelopeError {
    /// A well-framed message of another schema version (counted apart).
    UnknownVersion(u16),
    /// Anything else: what and at which byte.
    Malformed(String),
}

fn malformed(msg: String) -> EnvelopeError {
    EnvelopeError::Malformed(msg)
}

/// Reads `N` bytes at `at`, or says which field is cut short.
fn take<const N: usize>(bytes: &[u8], at: usize, field: &str) -> Result<[u8; N], EnvelopeError> {
    bytes
        .get(at..at.saturating_add(N))
        .and_then(|s| s.try_into().ok())
        .ok_or_else(|| malformed(format!("byte {at}: message too short for `{field}`")))
}

/// Parses the envelope of `bytes` (no signature check).
pub(crate) fn parse(bytes: &[u8]) -> Result<Envelope<'_>, EnvelopeError> {
    if bytes.len() > MAX_MESSAGE_BYTES {
        return Err(malformed(format!(
            "message of {} bytes, at most {MAX_MESSAGE_BYTES}",
            bytes.len()
        )));
    }
    let magic: [u8; 4] = take(bytes, 0, "magic")?;
    if magic != MAGIC {
        return Err(malformed(format!("bad magic {magic:02x?}, expected {MAGIC:02x?} (\"ILWM\")")));
    }
    let version = u16::from_le_bytes(take(bytes, 4, "schema_version")?);
    if version != SCHEMA_VERSION {
        return Err(EnvelopeError::UnknownVersion(version));
    }
    if bytes.len() < MIN_MESSAGE_BYTES {
        return Err(malformed(format!(
            "message of {} bytes, at least {MIN_MESSAGE_BYTES}",
            bytes.len()
        )));
    }
    let [kind_byte] = take::<1>(bytes, 6, "payload_kind")?;
    let kind = PayloadKind::from_byte(kind_byte)
        .ok_or_else(|| malformed(format!("byte 6: unknown payload kind {kind_byte}")))?;
    let [k] = take::<1>(bytes, 7, "key_id_len")?;
    let k = usize::from(k);
    if k == 0 || k > MAX_KEY_ID_BYTES {
        return Err(malformed(format!("byte 7: key id length {k}, 1 to {MAX_KEY_ID_BYTES}")));
    }
    let key_id_bytes = bytes
        .get(PREFIX_BYTES..PREFIX_BYTES + k)
        .ok_or_else(|| malformed(format!("byte {PREFIX_BYTES}: message too short for `key_id`")))?;
    if !key_id_bytes.iter().all(|b| b.is_ascii_graphic()) {
        return Err(malformed(format!("byte {PREFIX_BYTES}: key id is not printable ASCII")));
    }
    // Printable ASCII is UTF-8.
    let key_id = std::str::from_utf8(key_id_bytes)
        .map_err(|_| malformed(format!("byte {PREFIX_BYTES}: key id is not UTF-8")))?;
    let at = PREFIX_BYTES + k;
    let seq = u64::from_le_bytes(take(bytes, at, "seq")?);
    let sent = Timestamp::from_nanos(i64::from_le_bytes(take(bytes, at + 8, "sent_ns")?));
    let n = u32::from_le_bytes(take(bytes, at + 16, "payload_len")?) as usize;
    let body_at = at + COUNTERS_BYTES;
    let expected = body_at.saturating_add(n).saturating_add(SIGNATURE_BYTES);
    if bytes.len() != expected {
        return Err(malformed(format!(
            "byte {}: payload length {n} makes a {expected}-byte message, got {} bytes",
            at + 16,
            bytes.len()
        )));
    }
    let signed = &bytes[..body_at + n];
    let body = &bytes[body_at..body_at + n];
    let signature: [u8; SIGNATURE_BYTES] = take(bytes, body_at + n, "signature")?;
    Ok(Envelope { kind, key_id, seq, sent, body, signed, signature })
}

/// A publisher's sequence numbers: strictly increasing, and starting above any number an
/// earlier run of the same publisher can have sent, so receivers' replay windows accept a
/// restarted pack at once.
///
/// The first number is the publisher's clock at start-up in nanoseconds (`start`), so a restart
/// continues above the old run as long as the old run sent fewer messages than nanoseconds
/// passed (a billion messages a second). A clock before its epoch starts at 0.
///
/// ```
/// use infraloc_core::time::Timestamp;
/// use infraloc_wire::Sequence;
/// let mut s = Sequence::starting_at(Timestamp::from_nanos(1_000));
/// assert_eq!(s.next_seq(), 1_000);
/// assert_eq!(s.next_seq(), 1_001);
/// let mut restarted = Sequence::starting_at(Timestamp::from_nanos(5_000));
/// assert!(restarted.next_seq() > 1_001);
/// ```
#[derive(Debug, Clone)]
pub struct Sequence {
    next: u64,
}

impl Sequence {
    /// Numbers from the publisher's start-up clock reading `start`.
    pub fn starting_at(start: Timestamp) -> Self {
        Sequence { next: u64::try_from(start.as_nanos()).unwrap_or(0) }
    }

    /// The next sequence number (saturates at `u64::MAX`, some 584 years of nanoseconds).
    pub fn next_seq(&mut self) -> u64 {
        let n = self.next;
        self.next = self.next.saturating_add(1);
        n
    }
}

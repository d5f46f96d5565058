//! Receiving: [`Verifier::open`] accepts a message only if it parses, is of this schema version,
//! is signed by a trusted key, is fresh, is not a replay and decodes to a valid payload from the
//! key's own publisher; otherwise it returns the [`Rejection`] and counts it by reason.
//!
//! The checks run in this order, cheapest and unauthenticated first, so a flood of garbage
//! costs a receiver little and can never change its state:
//!
//! 1. the envelope parses ([`Rejection::Malformed`]) and carries [`SCHEMA_VERSION`]
//!    ([`Rejection::UnknownVersion`]);
//! 2. the key id is in the trust store ([`Rejection::UnknownKey`]);
//! 3. the Ed25519 signature verifies under that key, strictly (RFC 8032, no malleable
//!    signatures; [`Rejection::BadSignature`]): a copied key id without its secret stops here;
//! 4. the send stamp is at most `max_age_s` old ([`Rejection::Stale`]) and at most
//!    `max_future_s` ahead of the receiver's clock ([`Rejection::FromFuture`]);
//! 5. the sequence number is new within the key's replay window ([`Rejection::Replayed`]);
//! 6. the payload decodes and passes the schema's checks ([`Rejection::Malformed`]) and names
//!    the key's publisher ([`Rejection::IdentityMismatch`]).
//!
//! Only a message that passes all six moves the key's replay window.

use std::collections::HashMap;

use ed25519_dalek::Signature;
use infraloc_core::time::Timestamp;
use serde::Deserialize;

use crate::SCHEMA_VERSION;
use crate::codec::decode_payload;
use crate::envelope::{EnvelopeError, parse};
use crate::error::WireError;
use crate::schema::Payload;
use crate::trust::TrustStore;

/// Default oldest accepted message, s. It bounds how old a recorded message an attacker can
/// replay to a receiver that restarted (and so forgot its replay windows): five scans of a
/// 10 Hz pack, well above loopback or city-network latency (milliseconds to tens of them). The
/// localizer's own reorder window (`reorder_window_s`, 0.2 s by default) is the tighter limit on
/// what it still fuses.
pub const DEFAULT_MAX_AGE_S: f64 = 0.5;

/// Default furthest a send stamp may be ahead of the receiver's clock, s: the clock offset of
/// NTP-synchronised machines on one network is milliseconds; 0.1 s leaves margin, and a
/// message stamped further ahead would stay "fresh" longer than `max_age_s` allows.
pub const DEFAULT_MAX_FUTURE_S: f64 = 0.1;

/// How many sequence numbers behind the newest a key's replay window still accepts (once
/// each): a publisher's messages reach a receiver in order over one Zenoh route; a route change
/// (router failover) reorders a few. 64 is 6.4 s of a 10 Hz pack, and one `u64` bitmap.
pub const REPLAY_WINDOW: u64 = 64;

/// Freshness limits (a `[verify]` table in a node's config; plain serde, unknown keys refused).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VerifyConfig {
    /// Oldest accepted send stamp relative to the receiver's clock, s (> 0).
    #[serde(default = "default_max_age_s")]
    pub max_age_s: f64,
    /// Furthest accepted send stamp ahead of the receiver's clock, s (>= 0).
    #[serde(default = "default_max_future_s")]
    pub max_future_s: f64,
}

fn default_max_age_s() -> f64 {
    DEFAULT_MAX_AGE_S
}

fn default_max_future_s() -> f64 {
    DEFAULT_MAX_FUTURE_S
}

impl Default for VerifyConfig {
    fn default() -> Self {
        VerifyConfig { max_age_s: DEFAULT_MAX_AGE_S, max_future_s: DEFAULT_MAX_FUTURE_S }
    }
}

impl VerifyConfig {
    /// Checks the limits (finite; `max_age_s > 0`, `max_future_s >= 0`). A [`Verifier`] built
    /// from limits that fail this check fails closed: it rejects every message as stale or from
    /// the future, never accepts one it should not.
    pub fn check(&self) -> Result<(), WireError> {
        if !(self.max_age_s.is_finite() && self.max_age_s > 0.0) {
            return Err(WireError::field(
                "verify.max_age_s",
                format!("{} is not a finite time > 0", self.max_age_s),
            ));
        }
        if !(self.max_future_s.is_finite() && self.max_future_s >= 0.0) {
            return Err(WireError::field(
                "verify.max_future_s",
                format!("{} is not a finite time >= 0", self.max_future_s),
            ));
        }
        Ok(())
    }
}

/// A message accepted by [`Verifier::open`].
#[derive(Debug, Clone, PartialEq)]
pub struct Opened {
    /// The signing key's id (in the trust store).
    pub key_id: String,
    /// The message's sequence number.
    pub seq: u64,
    /// The sender's send stamp, ns.
    pub sent: Timestamp,
    /// The content.
    pub payload: Payload,
}

/// Why a received message was not accepted. An outcome, counted in [`RejectionCounts`], not an
/// error of the receiver. `#[non_exhaustive]`: match with a wildcard arm.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Rejection {
    /// Not a message of this protocol, cut short, or a payload that breaks the schema: what and
    /// where (byte offset).
    #[error("malformed message: {0}")]
    Malformed(String),
    /// A well-framed message of another schema version.
    #[error("unknown schema version {0} (this receiver reads version {SCHEMA_VERSION})")]
    UnknownVersion(u16),
    /// Signed with a key id the trust store does not list.
    #[error("key id {0:?} is not trusted")]
    UnknownKey(String),
    /// The signature does not verify under the trusted key of its key id.
    #[error("bad signature")]
    BadSignature,
    /// A sequence number already accepted, or older than the key's replay window.
    #[error("replayed or too old sequence number {seq}")]
    Replayed {
        /// The message's sequence number.
        seq: u64,
    },
    /// Sent longer ago than `max_age_s`.
    #[error("stale: sent {age_s:.3} s ago")]
    Stale {
        /// How long ago it was sent, s.
        age_s: f64,
    },
    /// Sent further ahead of the receiver's clock than `max_future_s`.
    #[error("from the future: sent {ahead_s:.3} s ahead of this clock")]
    FromFuture {
        /// How far ahead, s.
        ahead_s: f64,
    },
    /// Validly signed, but the payload names another publisher than the one the key signs for
    /// (a trusted pack posing as another).
    #[error("key {key_id} signs for {trusted:?}, but the message claims to be from {claimed:?}")]
    IdentityMismatch {
        /// The key id.
        key_id: String,
        /// The publisher the trust store binds the key to.
        trusted: String,
        /// The publisher the payload names.
        claimed: String,
    },
}

impl Rejection {
    /// The reason's short name, as in [`RejectionCounts`] and logs (`"bad_signature"`, ...).
    pub fn reason(&self) -> &'static str {
        match self {
            Rejection::Malformed(_) => "malformed",
            Rejection::UnknownVersion(_) => "unknown_version",
            Rejection::UnknownKey(_) => "unknown_key",
            Rejection::BadSignature => "bad_signature",
            Rejection::Replayed { .. } => "replayed",
            Rejection::Stale { .. } => "stale",
            Rejection::FromFuture { .. } => "from_future",
            Rejection::IdentityMismatch { .. } => "identity_mismatch",
        }
    }
}

/// Messages accepted, and rejected by reason, since the verifier was made.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct RejectionCounts {
    /// Accepted.
    pub accepted: u64,
    /// [`Rejection::Malformed`].
    pub malformed: u64,
    /// [`Rejection::UnknownVersion`].
    pub unknown_version: u64,
    /// [`Rejection::UnknownKey`].
    pub unknown_key: u64,
    /// [`Rejection::BadSignature`].
    pub bad_signature: u64,
    /// [`Rejection::Replayed`].
    pub replayed: u64,
    /// [`Rejection::Stale`].
    pub stale: u64,
    /// [`Rejection::FromFuture`].
    pub from_future: u64,
    /// [`Rejection::IdentityMismatch`].
    pub identity_mismatch: u64,
}

impl RejectionCounts {
    /// All rejections, whatever the reason.
    pub fn rejected(&self) -> u64 {
        self.malformed
            + self.unknown_version
            + self.unknown_key
            + self.bad_signature
            + self.replayed
            + self.stale
            + self.from_future
            + self.identity_mismatch
    }

    fn count(&mut self, r: &Rejection) {
        let c = match r {
            Rejection::Malformed(_) => &mut self.malformed,
            Rejection::UnknownVersion(_) => &mut self.unknown_version,
            Rejection::UnknownKey(_) => &mut self.unknown_key,
            Rejection::BadSignature => &mut self.bad_signature,
            Rejection::Replayed { .. } => &mut self.replayed,
            Rejection::Stale { .. } => &mut self.stale,
            Rejection::FromFuture { .. } => &mut self.from_future,
            Rejection::IdentityMismatch { .. } => &mut self.identity_mismatch,
        };
        *c = c.saturating_add(1);
    }
}

/// One key's replay window: the newest accepted sequence number and which of the
/// [`REPLAY_WINDOW`] numbers before it were accepted (bit `i` = newest - i), as IPsec and DTLS
/// keep it.
#[derive(Debug, Clone, Copy)]
struct ReplayWindow {
    newest: u64,
    seen: u64,
}

impl ReplayWindow {
    fn new(seq: u64) -> Self {
        ReplayWindow { newest: seq, seen: 1 }
    }

    fn is_new(&self, seq: u64) -> bool {
        if seq > self.newest {
            return true;
        }
        let behind = self.newest - seq;
        behind < REPLAY_WINDOW && self.seen & (1u64 << behind) == 0
    }

    /// Marks `seq` seen (it passed [`Self::is_new`]).
    fn accept(&mut self, seq: u64) {
        if seq > self.newest {
            let ahead = seq - self.newest;
            self.seen = if ahead >= REPLAY_WINDOW { 0 } else { self.seen << ahead };
            self.seen |= 1;
            self.newest = seq;
        } else {
            self.seen |= 1u64 << (self.newest - seq);
        }
    }
}

/// Checks received messages against a trust store, the freshness limits and each key's replay
/// window; counts every outcome.
///
/// ```
/// use infraloc_core::time::Timestamp;
/// use infraloc_wire::{seal, PackKey, Payload, Rejection, TrackBatch, TrustStore, Verifier, VerifyConfig};
///
/// let key = PackKey::from_seed("mssp-1", [1; 32]).unwrap();
/// let mut trust = TrustStore::new();
/// trust.insert(key.public()).unwrap();
/// let mut verifier = Verifier::new(trust, VerifyConfig::default());
///
/// let t = Timestamp::from_nanos(1_000_000_000);
/// let batch = Payload::Tracks(TrackBatch {
///     pack_id: "mssp-1".into(), region: "a9".into(), stamp: t, tracks: vec![],
/// });
/// let msg = seal(&batch, &key, 1, t).unwrap();
/// let opened = verifier.open(&msg, t).unwrap();
/// assert_eq!(opened.payload, batch);
/// assert_eq!(verifier.open(&msg, t), Err(Rejection::Replayed { seq: 1 }));
/// assert_eq!(verifier.open(b"garbage", t).unwrap_err().reason(), "malformed");
/// assert_eq!(verifier.counts().accepted, 1);
/// assert_eq!(verifier.counts().rejected(), 2);
/// ```
#[derive(Debug, Clone)]
pub struct Verifier {
    trust: TrustStore,
    config: VerifyConfig,
    windows: HashMap<String, ReplayWindow>,
    counts: RejectionCounts,
}

impl Verifier {
    /// A verifier trusting `trust`'s keys with the freshness limits `config` (see
    /// [`VerifyConfig::check`]: invalid limits fail closed).
    pub fn new(trust: TrustStore, config: VerifyConfig) -> Self {
        Verifier { trust, config, windows: HashMap::new(), counts: RejectionCounts::default() }
    }

    /// Accepts or rejects one received message at the receiver's clock `now`. Never panics,
    /// whatever the bytes; a rejected message changes nothing but the counts.
    pub fn open(&mut self, bytes: &[u8], now: Timestamp) -> Result<Opened, Rejection> {
        let outcome = self.check(bytes, now);
        match &outcome {
            Ok(_) => self.counts.accepted = self.counts.accepted.saturating_add(1),
            Err(r) => self.counts.count(r),
        }
        outcome
    }

    fn check(&mut self, bytes: &[u8], now: Timestamp) -> Result<Opened, Rejection> {
        let env = parse(bytes).map_err(|e| match e {
            EnvelopeError::UnknownVersion(v) => Rejection::UnknownVersion(v),
            EnvelopeError::Malformed(m) => Rejection::Malformed(m),
        })?;
        let trusted = self
            .trust
            .get(env.key_id)
            .ok_or_else(|| Rejection::UnknownKey(env.key_id.to_owned()))?;
        trusted
            .key
            .verify_strict(env.signed, &Signature::from_bytes(&env.signature))
            .map_err(|_| Rejection::BadSignature)?;

        // Seconds from the send stamp to `now`, exact in i128 (no overflow for any stamps).
        let age_ns = i128::from(now.as_nanos()) - i128::from(env.sent.as_nanos());
        let age_s = age_ns as f64 / 1e9;
        // Written so that a NaN or negative limit rejects (fails closed).
        if !(age_s <= self.config.max_age_s) {
            return Err(Rejection::Stale { age_s });
        }
        if !(-age_s <= self.config.max_future_s) {
            return Err(Rejection::FromFuture { ahead_s: -age_s });
        }
        if let Some(w) = self.windows.get(env.key_id)
            && !w.is_new(env.seq)
        {
            return Err(Rejection::Replayed { seq: env.seq });
        }

        let payload = decode_payload(env.kind, env.body).map_err(|e| Rejection::Malformed(e.0))?;
        if payload.publisher_id() != trusted.entry.pack_id {
            return Err(Rejection::IdentityMismatch {
                key_id: env.key_id.to_owned(),
                trusted: trusted.entry.pack_id.clone(),
                claimed: payload.publisher_id().to_owned(),
            });
        }

        self.windows
            .entry(env.key_id.to_owned())
            .and_modify(|w| w.accept(env.seq))
            .or_insert_with(|| ReplayWindow::new(env.seq));
        Ok(Opened { key_id: env.key_id.to_owned(), seq: env.seq, sent: env.sent, payload })
    }

    /// Messages accepted and rejected by reason so far.
    pub fn counts(&self) -> &RejectionCounts {
        &self.counts
    }

    /// The trust store.
    pub fn trust(&self) -> &TrustStore {
        &self.trust
    }

    /// The freshness limits.
    pub fn config(&self) -> &VerifyConfig {
        &self.config
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_replay_window_accepts_each_number_once_and_nothing_too_old() {
        let mut w = ReplayWindow::new(100);
        assert!(!w.is_new(100));
        for s in [103, 101, 102] {
            assert!(w.is_new(s), "{s}");
            w.accept(s);
            assert!(!w.is_new(s), "{s} twice");
        }
        assert!(w.is_new(99));
        assert!(w.is_new(103 - (REPLAY_WINDOW - 1)));
        assert!(!w.is_new(103 - REPLAY_WINDOW));
        w.accept(103 + 10 * REPLAY_WINDOW);
        assert!(!w.is_new(103));
        assert!(w.is_new(103 + 10 * REPLAY_WINDOW - 1));
        w.accept(u64::MAX);
        assert!(!w.is_new(u64::MAX));
    }
}

//! # infraloc-wire
//!
//! The live messages of infraloc (issue 11): what road-side packs and vehicles publish, how it
//! is encoded, signed and checked. Not async and no network: the node crate moves the bytes
//! (over Zenoh); this crate says what they mean and whether to believe them.
//!
//! - [`schema`]: the versioned message types ([`TrackBatch`], [`VehicleEstimate`],
//!   [`Payload`]) and the rules both ends check;
//! - [`codec`]: their compact encoding, little-endian CDR (`infraloc_io::log::cdr`);
//! - [`envelope`]: the signed envelope ([`seal`]: magic, schema version, key id, sequence
//!   number, send stamp, payload, Ed25519 signature) and [`Sequence`];
//! - [`keys`]: signing identities ([`PackKey`]) and key files;
//! - [`trust`]: the receiver's [`TrustStore`];
//! - [`verify`]: [`Verifier::open`]: trusted keys only, replay window, staleness, every
//!   rejection counted by reason;
//! - [`queue`]: [`BoundedQueue`], drop-oldest with a drop counter.
//!
//! `docs/wire.md` is the byte-level specification.
//!
//! ```
//! use infraloc_core::time::Timestamp;
//! use infraloc_wire::*;
//!
//! // A pack and its key; a vehicle that trusts it.
//! let pack = PackKey::from_seed("mssp-1", [42; 32])?;
//! let mut trust = TrustStore::new();
//! trust.insert(pack.public())?;
//! let mut vehicle = Verifier::new(trust, VerifyConfig::default());
//!
//! let now = Timestamp::from_nanos(1_700_000_000_000_000_000);
//! let mut seq = Sequence::starting_at(now);
//! let batch = Payload::Tracks(TrackBatch {
//!     pack_id: "mssp-1".into(),
//!     region: "a9".into(),
//!     stamp: now,
//!     tracks: vec![WireTrack {
//!         track_id: 3,
//!         class: "car".into(),
//!         status: infraloc_core::stream::TrackStatus::Confirmed,
//!         position_m: [10.0, 2.0],
//!         velocity_mps: [12.0, 0.0],
//!         cov: [[0.2, 0.0, 0.0, 0.0], [0.0, 0.2, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]],
//!         announced_id: None,
//!     }],
//! });
//! let bytes = seal(&batch, &pack, seq.next_seq(), now)?;
//! let opened = vehicle.open(&bytes, now).expect("a trusted, fresh, new message");
//! assert_eq!(opened.payload, batch);
//!
//! // A rogue with its own key, copying the pack's key id: the signature fails.
//! let rogue = PackKey::from_seed("mssp-1", [13; 32])?;
//! let mut forged = seal(&batch, &rogue, seq.next_seq(), now)?;
//! forged[8..24].copy_from_slice(pack.key_id().as_bytes());
//! assert_eq!(vehicle.open(&forged, now), Err(Rejection::BadSignature));
//! assert_eq!(vehicle.counts().bad_signature, 1);
//! # Ok::<(), WireError>(())
//! ```

#![deny(missing_docs)]

pub mod codec;
pub mod envelope;
pub mod error;
pub mod keys;
pub mod queue;
pub mod schema;
pub mod trust;
pub mod verify;

/// The schema version this crate writes and reads. A message of any other version is rejected
/// and counted ([`Rejection::UnknownVersion`]); `docs/wire.md` says when the version changes.
pub const SCHEMA_VERSION: u16 = 1;

pub use envelope::{MAX_MESSAGE_BYTES, Sequence, seal};
pub use error::WireError;
pub use keys::{PackKey, PublicKeyEntry};
pub use queue::BoundedQueue;
pub use schema::{
    Payload, PayloadKind, TrackBatch, VehicleEstimate, WireTrack, tracks_key_expr, vehicle_key_expr,
};
pub use trust::TrustStore;
pub use verify::{Opened, Rejection, RejectionCounts, Verifier, VerifyConfig};

/// The RNG traits [`PackKey::generate`] takes, and the OS RNG (`rand_core::OsRng`).
pub use rand_core;

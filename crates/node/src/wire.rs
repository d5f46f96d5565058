//! The message API of `infraloc_wire` as the nodes use it, and the small adapters the nodes
//! need on top of it (loading a key or a trust store into a [`crate::NodeError`]).

pub use infraloc_wire::{
    PackKey, Payload, Rejection, RejectionCounts, Sequence, TrackBatch, TrustStore,
    VehicleEstimate, Verifier, VerifyConfig, WireError, WireTrack, seal,
};

use std::path::Path;

use crate::error::NodeError;

/// Loads a signing key file (errors name the file).
pub fn load_key(path: &Path) -> Result<PackKey, NodeError> {
    Ok(PackKey::load(path)?)
}

/// Loads a trust store file (errors name the file and entry).
pub fn load_trust(path: &Path) -> Result<TrustStore, NodeError> {
    Ok(TrustStore::load(path)?)
}

/// A node's sequence numbers: from its start-up wall-clock reading in ns since the UNIX epoch,
/// so that a restarted node numbers above its former self (never taken for a replay of it).
pub fn sequence_from_now() -> Sequence {
    let ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX));
    Sequence::starting_at(infraloc_core::time::Timestamp::from_nanos(ns))
}

//! The message API of `infraloc_wire` as the nodes use it, and the small adapters the nodes
//! need on top of it (loading a key or a trust store into a [`crate::NodeError`]).

pub use crate::wire_stub::{
    PackKey, Payload, Rejection, TrackBatch, TrustStore, VehicleEstimate, Verifier, VerifyConfig,
    WireTrack, seal,
};

use std::path::Path;

use crate::error::NodeError;

/// Loads a signing key file.
pub fn load_key(path: &Path) -> Result<PackKey, NodeError> {
    PackKey::load(path).map_err(|e| NodeError::Wire(format!("{}: {e}", path.display())))
}

/// Loads a trust store file.
pub fn load_trust(path: &Path) -> Result<TrustStore, NodeError> {
    TrustStore::load(path).map_err(|e| NodeError::Wire(format!("{}: {e}", path.display())))
}

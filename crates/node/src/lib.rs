//! infraloc live mode: road-side packs and vehicles talking over Zenoh (the only async crate;
//! the core stays pure and runs here frame by frame, as in the offline commands).
//!
//! * [`keyexpr`]: the key expressions (`infraloc/<region>/sensors/<id>`,
//!   `infraloc/<region>/<pack>/tracks`, `infraloc/<region>/vehicle/<id>/estimate`).
//! * [`net`]: opening a session: peer mode, multicast scouting off, explicit endpoints.
//! * [`codec`]: the sensor-frame encoding a replay publishes.
//! * [`replay`]: `infraloc replay`, a log's frames with their timing.
//! * [`pack`]: `infraloc node mssp`, a pack's tracker publishing signed track batches.
//! * [`vehicle`]: `infraloc node vehicle`, the passive localizer fusing verified batches.
//! * [`queue`]: the bounded drop-oldest receive queue.
//!
//! Messages between nodes are `infraloc_wire` envelopes (Ed25519-signed, versioned); a message
//! that fails verification is counted, never fused.
#![deny(missing_docs)]

pub mod codec;
pub mod config;
pub mod error;
pub mod keyexpr;
pub mod net;
pub mod pack;
pub mod queue;
pub mod replay;
pub mod vehicle;
pub mod wire;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

pub use error::NodeError;

/// A shutdown signal shared by a node's tasks (clone it; trigger once).
#[derive(Debug, Clone, Default)]
pub struct Shutdown(Arc<(AtomicBool, tokio::sync::Notify)>);

impl Shutdown {
    /// A signal not yet triggered.
    pub fn new() -> Self {
        Self::default()
    }
    /// Triggers it: every [`Self::wait`] returns.
    pub fn trigger(&self) {
        self.0.0.store(true, Ordering::SeqCst);
        self.0.1.notify_waiters();
    }
    /// Whether it was triggered.
    pub fn is_triggered(&self) -> bool {
        self.0.0.load(Ordering::SeqCst)
    }
    /// Waits until it is triggered.
    pub async fn wait(&self) {
        loop {
            let notified = self.0.1.notified();
            if self.is_triggered() {
                return;
            }
            notified.await;
        }
    }
}

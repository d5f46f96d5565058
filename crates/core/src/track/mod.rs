//! The active system's multi-target tracker (road-side packs), in Stone Soup's vocabulary: the
//! detections it takes ([`detection`]), its named parts — [`predictor`], [`hypothesiser`]
//! (gated costs with spatial gating, clusters), [`associator`] (GNN / NN / JPDA),
//! [`initiator`] (new tracks, M-of-N confirmation), [`merger`] (track-to-track duplicates),
//! [`handover`] (one track id per road user across a corridor of packs),
//! [`deleter`] (coasting, deletion) — and the
//! [`tracker`], a short loop over them that returns tracks and events (no logging).
//!
//! Each track is a constant-velocity (`[x, vx, y, vy]`, `models::cv`, the default) or
//! constant-acceleration (`models::ca`) estimate ([`state`]); camera positions update it through
//! the linear KF, radar returns (range, azimuth, range rate from the radar's world pose,
//! `models::station_radar`) through the EKF.

pub mod associator;
pub mod bench_support;
pub mod config;
pub mod config_motion;
pub mod deleter;
pub mod detection;
pub mod handover;
pub mod hypothesiser;
pub mod imm;
pub mod initiator;
pub mod measurement;
pub mod merger;
pub mod predictor;
pub mod state;
#[allow(clippy::module_inception)] // Stone Soup's name for the thing the tracker follows.
pub mod track;
pub mod tracker;

pub use config::{Association, Method, MotionKind, TrackerConfig};
pub use deleter::DeleteReason;
pub use detection::{Detection, DetectionMeasurement, Scan};
pub use measurement::Rejection;
pub use state::{Motion, TrackState};
pub use track::{SYSTEMATIC_MEMORY_S, Track, TrackStatus};
pub use tracker::{StepReport, StepStats, TrackEvent, Tracker};

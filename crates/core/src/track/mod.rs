//! The active system's multi-target tracker (road-side packs): the detections it takes, and
//! (to come) its named parts — predictor, hypothesiser, associator, initiator, deleter — and the
//! tracker, a short loop over them.

pub mod detection;

pub use detection::{Detection, DetectionMeasurement, Scan};

//! The predictor: moves every track's estimate to a scan's stamp through the motion model.
//!
//! Scans are applied in timestamp order, each at its own stamp (asynchronous multi-sensor
//! updates): a track is predicted from the stamp it was last brought to, whatever sensor that
//! was. The tracker refuses scans older than the last one before calling this (a counted
//! outcome), so a step is never negative.

use crate::error::Error;
use crate::time::Timestamp;
use crate::track::config::MotionConfig;
use crate::track::state::Motion;
use crate::track::track::Track;

/// Predicts tracks with the configured motion model (constant velocity or acceleration).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Predictor {
    model: Motion,
}

impl Predictor {
    /// The predictor of a motion configuration.
    pub fn new(cfg: &MotionConfig) -> Self {
        Self { model: Motion::new(cfg) }
    }

    /// The motion model.
    pub fn motion(&self) -> &Motion {
        &self.model
    }

    /// Brings `track` to `stamp` (nothing to do when it is already there).
    ///
    /// # Errors
    /// A `stamp` before the track's (a negative step) or a non-finite prediction.
    pub fn predict(&self, track: &mut Track, stamp: Timestamp) -> Result<(), Error> {
        if stamp == track.stamp {
            return Ok(());
        }
        let dt = stamp.secs_since(track.stamp);
        track.state = self.model.predict(&track.state, dt)?;
        track.stamp = stamp;
        Ok(())
    }
}

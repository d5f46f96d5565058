//! The predictor: moves every track's estimate to a scan's stamp through the motion model.
//!
//! Scans are applied in timestamp order, each at its own stamp (asynchronous multi-sensor
//! updates): a track is predicted from the stamp it was last brought to, whatever sensor that
//! was. The tracker refuses scans older than the last one before calling this (a counted
//! outcome), so a step is never negative.

use crate::error::Error;
use crate::filter::kf;
use crate::linalg::Vector;
use crate::models::ConstantVelocity;
use crate::time::Timestamp;
use crate::track::config::MotionConfig;
use crate::track::track::Track;

/// Predicts tracks with a constant-velocity model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Predictor {
    model: ConstantVelocity,
}

impl Predictor {
    /// The predictor of a motion configuration.
    pub fn new(cfg: &MotionConfig) -> Self {
        let model = ConstantVelocity {
            accel_var_x: cfg.accel_sigma_x_mps2.powi(2),
            accel_var_y: cfg.accel_sigma_y_mps2.powi(2),
        };
        Self { model }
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
        track.state = kf::predict(&self.model, &track.state, &Vector::<0>::zeros(), dt)?;
        track.stamp = stamp;
        Ok(())
    }
}

//! The deleter: after each look, a confirmed track that missed coasts (and is confirmed again
//! when hit); a tentative track is deleted after `tentative_misses` consecutive misses, a
//! confirmed one after as many consecutive misses as it has had hits, at least
//! `tentative_misses` and at most `coast_misses` (a track earns its coasting time: a clutter
//! track confirmed on three lucky hits does not coast for a second), and any track whose position sigma grew beyond
//! `max_position_sigma_m`. Nothing here looks at speed: a stationary object (an RTK base
//! station standing still) is a valid track and is never deleted for being still.

use crate::track::config::DeleterConfig;
use crate::track::track::{Track, TrackStatus, max_eigenvalue_2x2};

/// Why a track was deleted.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DeleteReason {
    /// Too many consecutive misses.
    Misses,
    /// Its position covariance grew beyond the limit.
    Covariance,
    /// A duplicate of an older track of the same object, merged into it (`track::merger`).
    Duplicate,
    /// Its filter failed numerically (a non-finite or non-positive-definite estimate).
    Numerical,
}

/// Coasts and deletes tracks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Deleter {
    cfg: DeleterConfig,
}

impl Deleter {
    /// The deleter of a configuration.
    pub fn new(cfg: DeleterConfig) -> Self {
        Self { cfg }
    }

    /// Sets a confirmed track's status from its last look (hit: confirmed, miss: coasting) and
    /// says whether the track must be deleted.
    pub fn review(&self, track: &mut Track) -> Option<DeleteReason> {
        let misses = track.history.consecutive_misses();
        if track.status.is_confirmed() {
            track.status = if misses == 0 { TrackStatus::Confirmed } else { TrackStatus::Coasting };
        }
        let limit = match track.status {
            TrackStatus::Tentative => self.cfg.tentative_misses,
            _ => track.history.total_hits().clamp(
                self.cfg.tentative_misses,
                self.cfg.coast_misses.max(self.cfg.tentative_misses),
            ),
        };
        if misses >= limit {
            return Some(DeleteReason::Misses);
        }
        let sigma2 = max_eigenvalue_2x2(&track.position_cov());
        if !(sigma2.is_finite() && sigma2.sqrt() <= self.cfg.max_position_sigma_m) {
            return Some(DeleteReason::Covariance);
        }
        None
    }
}

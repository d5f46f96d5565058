//! The initiator: a tentative track from each detection no track took, and confirmation M of N.
//!
//! A new track's position is the detection's (a radar return converted to ENU with its
//! first-order covariance), its velocity has mean 0 and the configured prior sigmas; a radar
//! return with a range rate then informs the radial velocity: one scalar Kalman update of the
//! velocity prior with `rdot = u . v` (`u` the unit line of sight from the radar). The thesis'
//! naive one-point initiation confirms a track on its first detection.

use crate::linalg::{Matrix, Vector};
use crate::time::Timestamp;
use crate::track::config::InitiatorConfig;
use crate::track::measurement::Measurement;
use crate::track::state::Motion;
use crate::track::track::{Track, TrackStatus};

/// Starts and confirms tracks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Initiator {
    cfg: InitiatorConfig,
    motion: Motion,
    one_point: bool,
}

impl Initiator {
    /// M-of-N initiation (`one_point = false`) or the thesis' one-point initiation, of tracks
    /// of the motion model `motion`.
    pub fn new(cfg: InitiatorConfig, motion: Motion, one_point: bool) -> Self {
        Self { cfg, motion, one_point }
    }

    /// A new track `id` from measurement `z` of sensor `sensor` at `stamp`.
    pub(crate) fn initiate(
        &self,
        z: &Measurement,
        id: u64,
        stamp: Timestamp,
        sensor: u16,
    ) -> Track {
        let mut v = Vector::<2>::zeros();
        let mut pv = Matrix::<2, 2>::from_diagonal(&Vector::<2>::new(
            self.cfg.vx_sigma_mps.powi(2),
            self.cfg.vy_sigma_mps.powi(2),
        ));
        if let Some((u, rate, var)) = z.radial() {
            let pu = pv * u;
            let s = u.dot(&pu) + var;
            let k = pu / s;
            v = k * rate;
            pv -= k * pu.transpose();
            pv = (pv + pv.transpose()) * 0.5;
        }
        let accel_var = self.cfg.accel_sigma_mps2.powi(2);
        let state = self.motion.initial_state(&z.position, &z.position_cov, &v, &pv, accel_var);
        let mut track = Track::new(id, state, stamp, sensor);
        if self.one_point {
            track.status = TrackStatus::Confirmed;
        }
        track
    }

    /// Confirms a tentative track with `confirm_hits` hits in its last `confirm_window` looks;
    /// `true` when it was confirmed now.
    pub fn confirm(&self, track: &mut Track) -> bool {
        if track.status == TrackStatus::Tentative
            && track.history.hits_in(self.cfg.confirm_window) >= self.cfg.confirm_hits
        {
            track.status = TrackStatus::Confirmed;
            return true;
        }
        false
    }
}

//! The merger: track-to-track duplicate detection (Bar-Shalom's track-to-track association
//! test). Two confirmed tracks of one object — born from two sensors whose detections of it did
//! not gate together at first, or a track split after a coast — are merged: the older id stays,
//! the younger track is dropped and its sensors are counted as looks of the older one.
//!
//! **Test.** For two tracks with states `x_a`, `x_b` (position and velocity, `[x, y, vx, vy]`)
//! and covariances `P_a`, `P_b`, the difference `d = x_a - x_b` of two estimates of one object
//! has covariance `P_a + P_b` (the cross-covariance from their shared process noise is left
//! out, which can only make the test accept more readily), plus, when the two tracks' last
//! detections came from different sensors, each sensor's registration error (`registration_sigma_m` on each
//! position axis per track: a calibration's bias is the same on every detection, so a filter
//! that treats detections as independent shrinks its covariance far below it, and one
//! object's two tracks from two sensors stay apart by the two calibrations' disagreement).
//! `d^T S^-1 d` is then chi-square with 4 degrees of freedom. A pair is a duplicate when it passes the test at
//! `gate_probability` on every step for `agreement_s`: two distinct objects side by side pass
//! it now and then, rarely for long, and never while they move apart. A scan that updates both
//! tracks (two detections of one sensor in one scan: it resolved two objects) ends their
//! agreement: road users closer than the test can tell apart but seen apart by one sensor are
//! two, and a duplicate — one object — gives one sensor one detection.
//!
//! **Cost.** Tracks are swept in order of east position; a pair is tested only if its east
//! positions differ by less than the sum of both tracks' gate radii (`sqrt(gamma tr P)` bounds
//! `|d|` for any pair passing the test), so the work grows with the tracks times their
//! neighbours, not with the square of the tracks.

use crate::assoc::Gate;
use crate::error::Error;
use crate::linalg::{Chol, Matrix, Vector};
use crate::time::Timestamp;
use crate::track::config::MergerConfig;
use crate::track::track::Track;

/// Degrees of freedom of the test: position and velocity in the plane.
const TEST_DOF: usize = 4;
/// Index of east in the `[x, y, vx, vy]` order of [`Track::xy_vxvy`].
const XY_X: usize = 0;
/// Index of north in that order.
const XY_Y: usize = 1;

/// Finds and merges duplicate confirmed tracks; holds the pairs that passed on the last steps.
#[derive(Debug, Clone)]
pub struct Merger {
    cfg: MergerConfig,
    gate: Gate,
    /// (older id, younger id, stamp of the first of its consecutive passes), sorted.
    passes: Vec<(u64, u64, Timestamp)>,
    next: Vec<(u64, u64, Timestamp)>,
    order: Vec<(f64, f64, usize)>,
}

/// One merge: the track kept and the track dropped (its last state).
#[derive(Debug, Clone, PartialEq)]
pub struct Merge {
    /// The id kept (the older track).
    pub kept: u64,
    /// The track dropped.
    pub dropped: Track,
}

impl Merger {
    /// The merger of a configuration.
    ///
    /// # Errors
    /// A gate probability outside (0, 1).
    pub fn new(cfg: MergerConfig) -> Result<Self, Error> {
        Ok(Self {
            gate: Gate::new(TEST_DOF, cfg.gate_probability)?,
            cfg,
            passes: Vec::new(),
            next: Vec::new(),
            order: Vec::new(),
        })
    }

    /// The squared Mahalanobis distance of the difference of two tracks' `[x, y, vx, vy]`,
    /// with `registration_var` (m^2, per position axis and track) added when their last
    /// detections came from different sensors (`None` when the summed covariance is not positive definite).
    pub fn distance2(a: &Track, b: &Track, registration_var: f64) -> Option<f64> {
        let (ma, ca) = a.xy_vxvy();
        let (mb, cb) = b.xy_vxvy();
        let d: Vector<4> = ma - mb;
        let mut s: Matrix<4, 4> = ca + cb;
        if !a.same_last_sensor(b) {
            for k in [XY_X, XY_Y] {
                s[(k, k)] += 2.0 * registration_var;
            }
        }
        Chol::new(&s).map(|c| c.mahalanobis2(&d))
    }

    /// Tests the confirmed tracks (all at `stamp`) pairwise, nearby ones only, and merges the
    /// pairs that passed on every call for `agreement_s`: the younger (larger id) is removed
    /// from `tracks` and returned, the older gains its sensors. Order of `tracks` kept.
    pub fn merge(&mut self, tracks: &mut Vec<Track>, stamp: Timestamp) -> Vec<Merge> {
        if !self.cfg.enabled {
            return Vec::new();
        }
        let threshold = self.gate.threshold();
        let reg_var = self.cfg.registration_sigma_m.powi(2);
        self.order.clear();
        for (i, t) in tracks.iter().enumerate() {
            if t.status.is_confirmed() {
                let (m, c) = t.xy_vxvy();
                let r = (threshold * (c.trace() + 2.0 * reg_var)).sqrt();
                if r.is_finite() && m[0].is_finite() {
                    self.order.push((m[0], r, i));
                }
            }
        }
        self.order.sort_by(|a, b| a.0.total_cmp(&b.0));
        let max_r = self.order.iter().map(|o| o.1).fold(0.0, f64::max);
        self.next.clear();
        for (k, &(x, r, i)) in self.order.iter().enumerate() {
            for &(x2, r2, j) in &self.order[k + 1..] {
                if x2 - x > r + max_r {
                    break;
                }
                if x2 - x > r + r2 {
                    continue;
                }
                let (a, b) = (&tracks[i], &tracks[j]);
                // Both hit by this scan's sensor: it resolved them as two objects.
                let resolved = a.last_update == stamp && b.last_update == stamp;
                if resolved || !Self::distance2(a, b, reg_var).is_some_and(|d2| d2 <= threshold) {
                    continue;
                }
                let key = (a.id.min(b.id), a.id.max(b.id));
                let since = self
                    .passes
                    .binary_search_by(|p| (p.0, p.1).cmp(&key))
                    .map_or(stamp, |at| self.passes[at].2);
                self.next.push((key.0, key.1, since));
            }
        }
        self.next.sort_unstable();
        std::mem::swap(&mut self.passes, &mut self.next);
        // Merge the pairs due, oldest kept first; a track dropped takes no further part.
        let mut merges = Vec::new();
        let agreement = self.cfg.agreement_s;
        let due: Vec<(u64, u64)> = self
            .passes
            .iter()
            .filter(|p| stamp.secs_since(p.2) >= agreement)
            .map(|p| (p.0, p.1))
            .collect();
        for (kept, dropped) in due {
            let Some(d) = tracks.iter().position(|t| t.id == dropped) else { continue };
            let Some(k) = tracks.iter().position(|t| t.id == kept) else { continue };
            let gone = tracks.remove(d);
            let k = if k > d { k - 1 } else { k };
            tracks[k].absorb_sensors(&gone);
            merges.push(Merge { kept, dropped: gone });
        }
        if !merges.is_empty() {
            self.passes
                .retain(|p| !merges.iter().any(|m| m.dropped.id == p.0 || m.dropped.id == p.1));
        }
        merges
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gaussian::Gaussian;
    use crate::time::Timestamp;
    use crate::track::state::TrackState;
    use crate::track::track::TrackStatus;

    fn track(id: u64, x: f64, y: f64, vx: f64, sigma: f64) -> Track {
        let g = Gaussian {
            mean: Vector::<4>::new(x, vx, y, 0.0),
            cov: Matrix::<4, 4>::identity() * sigma * sigma,
        };
        let mut t = Track::new(id, TrackState::Cv(g), Timestamp::ZERO, id as u16);
        t.status = TrackStatus::Confirmed;
        t
    }

    fn merger(agreement_s: f64) -> Merger {
        Merger::new(MergerConfig { enabled: true, agreement_s, ..MergerConfig::default() }).unwrap()
    }

    /// Step `k` of 0.1 s, after the tracks' birth (their last update) at 0.
    fn at(k: i64) -> Timestamp {
        Timestamp::from_nanos((k + 1) * 100_000_000)
    }

    #[test]
    fn a_duplicate_is_merged_after_the_scans_and_keeps_the_older_id() {
        let mut m = merger(0.2);
        let mut tracks = vec![track(4, 10.0, 0.0, 4.0, 0.5), track(9, 10.3, 0.2, 4.1, 0.5)];
        assert!(m.merge(&mut tracks, at(0)).is_empty());
        assert!(m.merge(&mut tracks, at(1)).is_empty());
        let merged = m.merge(&mut tracks, at(2));
        assert_eq!(merged.len(), 1);
        assert_eq!((merged[0].kept, merged[0].dropped.id), (4, 9));
        assert_eq!(tracks.len(), 1);
        assert_eq!(tracks[0].id, 4);
        assert!(tracks[0].seen_by(9), "the dropped track's sensor counts looks of the kept one");
    }

    #[test]
    fn neighbours_in_adjacent_lanes_and_an_interrupted_run_are_not_merged() {
        let mut m = merger(0.2);
        // Two cars side by side one lane (3.66 m) apart at one speed, well estimated.
        let mut lanes = vec![track(1, 10.0, 0.0, 4.0, 0.3), track(2, 10.0, 3.66, 4.0, 0.3)];
        for k in 0..10 {
            assert!(m.merge(&mut lanes, at(k)).is_empty());
        }
        // A close pair whose test fails once in between starts its agreement again.
        let mut m = merger(0.2);
        let near = || vec![track(1, 0.0, 0.0, 0.0, 0.5), track(2, 0.2, 0.0, 0.0, 0.5)];
        let far = vec![track(1, 0.0, 0.0, 0.0, 0.5), track(2, 9.0, 0.0, 0.0, 0.5)];
        for (k, mut t) in [near(), near(), far, near(), near()].into_iter().enumerate() {
            assert!(m.merge(&mut t, at(k as i64)).is_empty());
        }
        assert_eq!(m.merge(&mut near(), at(5)).len(), 1);
    }

    #[test]
    fn registration_error_is_allowed_between_tracks_last_fed_by_different_sensors_only() {
        // One object 1.2 m apart in two sensors' tracks, each well estimated (0.1 m).
        let (a, b) = (track(1, 0.0, 0.0, 0.0, 0.1), track(2, 1.2, 0.0, 0.0, 0.1));
        let d2 = Merger::distance2(&a, &b, 0.25).unwrap();
        assert!(d2 < 13.0, "different sensors: {d2}");
        let mut same = b.clone();
        same.mark_seen(1);
        assert!(Merger::distance2(&a, &same, 0.25).unwrap() > 50.0, "one sensor: no bias");
        // Two cars in adjacent 3 m lanes seen by different sensors stay two.
        let c = track(3, 0.0, 3.0, 0.0, 0.1);
        assert!(Merger::distance2(&a, &c, 0.25).unwrap() > Gate::new(4, 0.99).unwrap().threshold());
    }

    #[test]
    fn a_pair_one_sensor_resolves_in_one_scan_is_two_objects() {
        let mut m = merger(0.2);
        let mut t = vec![track(1, 0.0, 0.0, 0.0, 0.5), track(2, 0.3, 0.0, 0.0, 0.5)];
        for k in 0..10 {
            for tr in &mut t {
                tr.last_update = at(k);
            }
            assert!(m.merge(&mut t, at(k)).is_empty(), "both updated at step {k}");
        }
    }

    #[test]
    fn tentative_tracks_are_left_to_the_initiator_and_disabled_merges_nothing() {
        let mut m = merger(0.0);
        let mut t = vec![track(1, 0.0, 0.0, 0.0, 0.5), track(2, 0.1, 0.0, 0.0, 0.5)];
        t[1].status = TrackStatus::Tentative;
        assert!(m.merge(&mut t, at(0)).is_empty());
        let mut off = Merger::new(MergerConfig {
            enabled: false,
            agreement_s: 0.0,
            ..MergerConfig::default()
        })
        .unwrap();
        let mut t = vec![track(1, 0.0, 0.0, 0.0, 0.5), track(2, 0.1, 0.0, 0.0, 0.5)];
        assert!(off.merge(&mut t, at(0)).is_empty());
        assert_eq!(t.len(), 2);
    }
}

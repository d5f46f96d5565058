//! A track: one object the tracker follows, its estimate, its life-cycle status, its class vote
//! and its hit / miss history.

use crate::frames::{Point2, Vector2F};
use crate::linalg::{Matrix, Vector};
use crate::stream::RoadTrack;
use std::ops::AddAssign;

use crate::time::Timestamp;
use crate::track::state::TrackState;

/// Where a track is in its life cycle (the type road tracks carry in the stream: one fact in
/// one place). A deleted track leaves the tracker's list and is reported, with its last status,
/// in a [`crate::track::TrackEvent::Deleted`].
pub use crate::stream::TrackStatus;

/// The class a track carries before any labelled detection voted.
pub const UNKNOWN_CLASS: &str = "unknown";

/// The hits and misses of a track's last looks (a look: a scan of a sensor that has seen the
/// track), newest in bit 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LookHistory {
    bits: u32,
    len: u32,
    consecutive_misses: u32,
    hits: u32,
}

impl LookHistory {
    /// Records one look.
    pub fn record(&mut self, hit: bool) {
        self.bits = (self.bits << 1) | u32::from(hit);
        self.len = (self.len + 1).min(u32::BITS);
        self.consecutive_misses = if hit { 0 } else { self.consecutive_misses.saturating_add(1) };
        self.hits = self.hits.saturating_add(u32::from(hit));
    }

    /// Hits over the track's whole life.
    pub fn total_hits(&self) -> usize {
        self.hits as usize
    }

    /// Hits among the last `window` looks (`window <= 32`).
    pub fn hits_in(&self, window: usize) -> usize {
        let w = window.min(self.len as usize);
        let mask = if w >= 32 { u32::MAX } else { (1u32 << w) - 1 };
        (self.bits & mask).count_ones() as usize
    }

    /// Looks recorded (saturating at 32).
    pub fn looks(&self) -> usize {
        self.len as usize
    }

    /// Misses since the last hit.
    pub fn consecutive_misses(&self) -> usize {
        self.consecutive_misses as usize
    }
}

/// One tracked object.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// Unique id, increasing in order of birth.
    pub id: u64,
    /// The estimate (ENU m, m/s) at [`Track::stamp`].
    pub state: TrackState,
    /// Life-cycle status.
    pub status: TrackStatus,
    /// When the track was born (its first detection's stamp).
    pub created: Timestamp,
    /// Stamp of its last detection.
    pub last_update: Timestamp,
    /// Stamp the state refers to (the last scan it was predicted to).
    pub stamp: Timestamp,
    /// Hits and misses of its last looks.
    pub history: LookHistory,
    /// Class votes: (label, summed detector scores) of the labelled detections it took.
    votes: Vec<(String, f64)>,
    /// Indices (in the tracker's sensor registry) of the sensors that have seen it.
    seen_by: Vec<u16>,
    /// Registry index of the sensor of its last detection.
    last_sensor: u16,
    /// Per sensor that updated it: the systematic position covariance of its last detection
    /// (`Detection::systematic_cov`) and that detection's stamp.
    systematic: Vec<(u16, Matrix<2, 2>, Timestamp)>,
}

/// How long a sensor's systematic error stays in a track's reported covariance after its last
/// detection of it, s: the bias a sensor's detections share pins the estimate while the sensor
/// keeps updating it; once it stops, the motion noise the prediction adds dominates within a
/// few scans of the slowest road-side sensor (a 10 Hz radar), and the filter's own covariance
/// takes over.
pub const SYSTEMATIC_MEMORY_S: f64 = 1.0;

impl Track {
    /// A new tentative track born from one detection of sensor `sensor` at `stamp`.
    pub(crate) fn new(id: u64, state: TrackState, stamp: Timestamp, sensor: u16) -> Self {
        let mut history = LookHistory::default();
        history.record(true);
        Self {
            id,
            state,
            status: TrackStatus::Tentative,
            created: stamp,
            last_update: stamp,
            stamp,
            history,
            votes: Vec::new(),
            seen_by: vec![sensor],
            last_sensor: sensor,
            systematic: Vec::new(),
        }
    }

    /// The class with the largest summed detector score among the labelled detections the
    /// track took ([`UNKNOWN_CLASS`] before any; ties go to the label seen first).
    pub fn class(&self) -> &str {
        let mut best: Option<&(String, f64)> = None;
        for v in &self.votes {
            if best.is_none_or(|b| v.1 > b.1) {
                best = Some(v);
            }
        }
        best.map_or(UNKNOWN_CLASS, |b| b.0.as_str())
    }

    /// Adds a detection's label to the vote; [`UNKNOWN_CLASS`] (a radar) does not vote.
    pub(crate) fn vote(&mut self, class: &str, score: f64) {
        if class == UNKNOWN_CLASS {
            return;
        }
        // A detector score outside (0, 1] (or none) still counts as one vote.
        let w = if score > 0.0 && score <= 1.0 { score } else { 1.0 };
        match self.votes.iter_mut().find(|v| v.0 == class) {
            Some(v) => v.1 += w,
            None => self.votes.push((class.to_string(), w)),
        }
    }

    /// `true` when sensor `sensor` (registry index) has seen this track.
    pub(crate) fn seen_by(&self, sensor: u16) -> bool {
        self.seen_by.contains(&sensor)
    }

    /// Marks sensor `sensor` as having seen this track (its last detection's sensor).
    pub(crate) fn mark_seen(&mut self, sensor: u16) {
        self.last_sensor = sensor;
        if !self.seen_by(sensor) {
            self.seen_by.push(sensor);
        }
    }

    /// Adds the sensors that have seen `other` (a duplicate merged into this track) to this
    /// track's: their scans are looks at it from now on.
    pub(crate) fn absorb_sensors(&mut self, other: &Track) {
        for &s in &other.seen_by {
            self.mark_seen(s);
        }
    }

    /// `true` when `other`'s last detection came from the same sensor as this track's.
    pub(crate) fn same_last_sensor(&self, other: &Track) -> bool {
        self.last_sensor == other.last_sensor
    }

    /// ENU position (x, y), m.
    pub fn position(&self) -> Vector<2> {
        self.state.position()
    }

    /// ENU velocity (vx, vy), m/s.
    pub fn velocity(&self) -> Vector<2> {
        self.state.velocity()
    }

    /// The 2x2 position covariance, m^2.
    pub fn position_cov(&self) -> Matrix<2, 2> {
        self.state.position_cov()
    }

    /// The state in the tracks-CSV order `(x, y, vx, vy)` and its 4x4 covariance in that order.
    pub fn xy_vxvy(&self) -> (Vector<4>, Matrix<4, 4>) {
        self.state.xy_vxvy()
    }

    /// Records the systematic position covariance of sensor `sensor`'s detection at `stamp`
    /// that updated this track.
    pub(crate) fn record_systematic(&mut self, sensor: u16, cov: Matrix<2, 2>, stamp: Timestamp) {
        match self.systematic.iter_mut().find(|e| e.0 == sensor) {
            Some(e) => (e.1, e.2) = (cov, stamp),
            None => self.systematic.push((sensor, cov, stamp)),
        }
    }

    /// The systematic position covariance the sensors that updated it within
    /// [`SYSTEMATIC_MEMORY_S`] of its stamp leave in its estimate, m^2: their biases are
    /// independent, so the floor is their information sum `(sum F_s^-1)^-1` (one sensor: its
    /// own; a singular `F_s` pins nothing along its null direction and is left out). `None`
    /// when no such sensor.
    pub fn systematic_cov(&self) -> Option<Matrix<2, 2>> {
        let mut info = Matrix::<2, 2>::zeros();
        let mut any = false;
        for (_, f, at) in &self.systematic {
            if self.stamp.secs_since(*at) <= SYSTEMATIC_MEMORY_S
                && let Some(i) = f.try_inverse()
            {
                info += i;
                any = true;
            }
        }
        if any { info.try_inverse() } else { None }
    }

    /// [`Track::xy_vxvy`] with [`Track::systematic_cov`] added to the position covariance:
    /// what the track reports (the tracks CSV, the road track a vehicle fuses). The filter's
    /// own covariance, which sets its gains and gates, treats each detection's share of the
    /// sensor's bias as noise that averages away; the reported one does not (a Schmidt
    /// "consider" covariance in its simplest form). The error is the shared bias plus the
    /// filter's noise-driven error, which the filter's covariance bounds from above (its
    /// measurement covariance holds the bias too): the sum errs on the safe side.
    pub fn reported_xy_vxvy(&self) -> (Vector<4>, Matrix<4, 4>) {
        let (m, mut cov) = self.xy_vxvy();
        if let Some(f) = self.systematic_cov() {
            cov.fixed_view_mut::<2, 2>(0, 0).add_assign(&f);
        }
        (m, cov)
    }

    /// The track as the stream carries road tracks (no announced identity).
    pub fn to_road_track(&self) -> RoadTrack {
        let (m, cov) = self.reported_xy_vxvy();
        RoadTrack {
            track_id: self.id,
            class: self.class().to_string(),
            status: self.status,
            position: Point2::new(m[0], m[1]),
            velocity: Vector2F::new(m[2], m[3]),
            cov,
            announced_id: None,
        }
    }
}

/// Largest eigenvalue of a symmetric 2x2 matrix (closed form).
pub(crate) fn max_eigenvalue_2x2(m: &Matrix<2, 2>) -> f64 {
    let half_trace = 0.5 * (m[(0, 0)] + m[(1, 1)]);
    let half_diff = 0.5 * (m[(0, 0)] - m[(1, 1)]);
    half_trace + half_diff.hypot(m[(0, 1)])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn history_counts_hits_in_the_window_and_consecutive_misses() {
        let mut h = LookHistory::default();
        for hit in [true, false, true, true, false, false] {
            h.record(hit);
        }
        assert_eq!(h.hits_in(4), 2);
        assert_eq!(h.hits_in(2), 0);
        assert_eq!(h.hits_in(6), 3);
        assert_eq!(h.hits_in(32), 3);
        assert_eq!(h.consecutive_misses(), 2);
        assert_eq!(h.looks(), 6);
        assert_eq!(h.total_hits(), 3);
    }

    #[test]
    fn class_is_the_heaviest_vote_and_radar_does_not_vote() {
        let g = crate::gaussian::Gaussian {
            mean: Vector::<4>::zeros(),
            cov: Matrix::<4, 4>::identity(),
        };
        let mut t = Track::new(1, TrackState::Cv(g), Timestamp::ZERO, 0);
        assert_eq!(t.class(), UNKNOWN_CLASS);
        t.vote("car", 0.6);
        t.vote("truck", 0.9);
        t.vote("unknown", 1.0);
        t.vote("car", 0.5);
        assert_eq!(t.class(), "car");
    }

    #[test]
    fn max_eigenvalue() {
        let m = Matrix::<2, 2>::new(3.0, 1.0, 1.0, 3.0);
        assert!((max_eigenvalue_2x2(&m) - 4.0).abs() < 1e-12);
    }
}

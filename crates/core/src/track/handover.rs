//! Hand-over: one track id per road user along a corridor of packs.
//!
//! Each pack's tracker numbers its own tracks; two packs that see one car in the overlap of
//! their stretches would publish it under two unrelated ids, and a pack's id 3 would be another
//! pack's id 3. The [`HandOver`] of a pack (one verb: labels) gives every track it publishes a
//! *corridor id*: the id a neighbouring pack already publishes for the same road user when one
//! of the neighbour's tracks matches it (track-to-track association), else a new id in the
//! pack's own namespace. Ids therefore follow a car from pack to pack, and two packs never mint
//! the same id.
//!
//! **Test.** A local track `a` and a neighbour's track `b` (its last report, predicted to `a`'s
//! stamp by constant velocity with white-acceleration noise `accel_sigma_mps2`) are one road
//! user when `d = [x, y]_a - [x, y]_b` (with `use_velocity`, `[x, y, vx, vy]`) passes the
//! chi-square test (2 or 4 degrees of freedom) at `gate_probability` with covariance
//! `P_a + P_b` plus each pack's registration error
//! (`registration_sigma_m` on each position axis per pack: two packs calibrated apart disagree
//! by their calibrations, which neither track's covariance holds). The cross-covariance of the
//! two estimates is left out (different sensors; their only shared term is the process noise),
//! which can only make the test accept more readily. Among the matches of one local track the
//! most likely is taken only when it is `min_likelihood_ratio` times as likely as the next
//! (another id); otherwise the decision waits for the next batch.
//!
//! **When.** A tentative track has a provisional id of the pack's namespace (it may be clutter;
//! its id may still change). The corridor id is decided once, on the track's first confirmed
//! report: inherited, or (no neighbour track in the gate, or still ambiguous after
//! `decision_s`) minted. It never changes afterwards, and one corridor id is held by at most one
//! of the pack's live tracks: a neighbour id already held is not inherited again.
//!
//! ```
//! use infraloc_core::frames::{Point2, Vector2F};
//! use infraloc_core::linalg::Matrix;
//! use infraloc_core::stream::{RoadTrack, TrackStatus};
//! use infraloc_core::time::Timestamp;
//! use infraloc_core::track::handover::{HandOver, HandOverConfig};
//!
//! let car = |id, x: f64| RoadTrack {
//!     track_id: id,
//!     class: "car".into(),
//!     status: TrackStatus::Confirmed,
//!     position: Point2::new(x, -1.8),
//!     velocity: Vector2F::new(4.5, 0.0),
//!     cov: Matrix::<4, 4>::identity() * 0.1,
//!     announced_id: None,
//! };
//! let mut first = HandOver::new(HandOverConfig::default(), "mssp1").unwrap();
//! let mut second = HandOver::new(HandOverConfig::default(), "mssp2").unwrap();
//! let t = Timestamp::from_secs_f64(10.0);
//! let mut a = vec![car(7, 95.0)];
//! first.label(t, &mut a);
//! // The next pack's tracker calls the same car 1; it hears the first pack's batch.
//! second.observe("mssp1", t, &a);
//! let mut b = vec![car(1, 95.2)];
//! second.label(t, &mut b);
//! assert_eq!(b[0].track_id, a[0].track_id);
//! ```

use std::collections::{BTreeMap, HashMap};

use serde::{Deserialize, Serialize};

use crate::assoc::Gate;
use crate::error::Error;
use crate::linalg::{Matrix, Vector};
use crate::stream::{RoadTrack, TrackStatus};
use crate::time::Timestamp;

/// Degrees of freedom of the test on position in the plane.
const POSITION_DOF: usize = 2;
/// Degrees of freedom of the test on position and velocity in the plane.
const POSITION_VELOCITY_DOF: usize = 4;
/// Bits of a corridor id below the pack's namespace: ids `namespace << COUNTER_BITS | n`
/// (4.3 billion tracks per pack: 13 years at 10 new tracks a second).
pub const COUNTER_BITS: u32 = 32;
/// Bits of a pack's namespace. A corridor id has at most 53 bits, so it is exact as a double
/// (JSON tools, JavaScript, Foxglove's panels).
pub const NAMESPACE_BITS: u32 = 21;

/// The hand-over's settings (the pack node's `[handover]`; every key in
/// `examples/config/mssp-node.toml`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HandOverConfig {
    /// Chi-square probability of the track-to-track test, (0, 1).
    pub gate_probability: f64,
    /// Test velocity as well as position (4 degrees of freedom instead of 2). Off by default:
    /// a just-confirmed track's velocity rests on two or three scans, and its stated covariance
    /// is optimistic (measured on the corridor scenario: vx -0.02 m/s with sigma 2.45 m/s for a
    /// car at 8.9 m/s, 3.6 sigma off), so the 4-dof test refuses most true hand-overs.
    pub use_velocity: bool,
    /// Registration error of one pack's calibration on each position axis, m (1 sigma, >= 0).
    pub registration_sigma_m: f64,
    /// White-acceleration noise of the prediction of a neighbour's report, m/s^2 (>= 0).
    pub accel_sigma_mps2: f64,
    /// The most likely match must be this many times as likely as the next (> 1).
    pub min_likelihood_ratio: f64,
    /// A neighbour's track not reported for this long is forgotten, s (> 0).
    pub memory_s: f64,
    /// A confirmed track still ambiguous this long after its first confirmed report gets a new
    /// id, s (>= 0).
    pub decision_s: f64,
    /// The pack's namespace, 1 to 2^21 - 1: its ids are `namespace << 32 | n`. Give each pack
    /// of a deployment its own; absent, a hash of the pack id ([`namespace_of`]).
    pub namespace: Option<u64>,
}

impl Default for HandOverConfig {
    fn default() -> Self {
        HandOverConfig {
            // As the merger's test (track::config::MergerConfig): one road user's two tracks pass
            // with probability 0.99.
            gate_probability: 0.99,
            use_velocity: false,
            // A drive-through calibration is off by decimetres (thesis 4.5); 0.5 m per pack keeps
            // cars in adjacent 3.0 m lanes apart on position alone (the merger's bound, 0.58 m).
            registration_sigma_m: 0.5,
            // Braking or accelerating road traffic: up to about 3 m/s^2.
            accel_sigma_mps2: 3.0,
            // 10: as the self-match's (passive::config::RoadTrackConfig).
            min_likelihood_ratio: 10.0,
            // A neighbour's track is handed over across a gap of at most 2 s between the two
            // packs' views (28 m at 50 km/h); after that a new id is the honest answer.
            memory_s: 2.0,
            // Wait up to 1 s (a neighbour's batch every 50-70 ms) for an ambiguity to resolve.
            decision_s: 1.0,
            namespace: None,
        }
    }
}

impl HandOverConfig {
    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<(), Error> {
        let bad = |key: &str, why: &str| {
            Err(Error::Config { key: format!("handover.{key}"), message: why.to_string() })
        };
        if !(self.gate_probability > 0.0 && self.gate_probability < 1.0) {
            return bad("gate_probability", "must be in (0, 1)");
        }
        if !(self.registration_sigma_m >= 0.0 && self.registration_sigma_m.is_finite()) {
            return bad("registration_sigma_m", "must be finite and >= 0");
        }
        if !(self.accel_sigma_mps2 >= 0.0 && self.accel_sigma_mps2.is_finite()) {
            return bad("accel_sigma_mps2", "must be finite and >= 0");
        }
        if !(self.min_likelihood_ratio > 1.0 && self.min_likelihood_ratio.is_finite()) {
            return bad("min_likelihood_ratio", "must be finite and > 1");
        }
        if !(self.memory_s > 0.0 && self.memory_s.is_finite()) {
            return bad("memory_s", "must be finite and > 0");
        }
        if !(self.decision_s >= 0.0 && self.decision_s.is_finite()) {
            return bad("decision_s", "must be finite and >= 0");
        }
        if self.namespace.is_some_and(|n| n == 0 || n >= 1 << NAMESPACE_BITS) {
            return bad("namespace", "must be in 1 ..= 2^21 - 1 (2097151)");
        }
        Ok(())
    }
}

/// How one local track got its corridor id.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum HandOverEvent {
    /// It is the road user a neighbour already tracks: that id.
    Inherited {
        /// The pack's own track id.
        local: u64,
        /// The corridor id.
        id: u64,
        /// The neighbour it came from.
        from: String,
    },
    /// No neighbour tracks it (it entered the corridor here, or the hand-over failed): a new id.
    Minted {
        /// The pack's own track id.
        local: u64,
        /// The corridor id.
        id: u64,
        /// Whether a neighbour's track matched about as well as another until `decision_s`.
        ambiguous: bool,
    },
}

/// Counts of what the hand-over did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct HandOverStats {
    /// Tracks that inherited a neighbour's id.
    pub inherited: u64,
    /// Tracks given a new id (no neighbour's track matched).
    pub minted: u64,
    /// Of those, tracks given a new id after staying ambiguous for `decision_s`.
    pub minted_ambiguous: u64,
    /// Neighbour batches observed.
    pub neighbour_batches: u64,
}

/// A neighbour's track as last reported.
#[derive(Debug, Clone)]
struct Heard {
    stamp: Timestamp,
    track: RoadTrack,
}

/// The hand-over of one pack: its neighbours' last reports and its own tracks' corridor ids.
#[derive(Debug, Clone)]
pub struct HandOver {
    cfg: HandOverConfig,
    gate: Gate,
    namespace: u64,
    next: u64,
    /// Neighbour pack -> its tracks' last reports by corridor id.
    heard: BTreeMap<String, BTreeMap<u64, Heard>>,
    /// Local track id -> (corridor id, decided).
    ids: HashMap<u64, (u64, bool)>,
    /// Local track id -> stamp of its first confirmed report (while undecided).
    since: HashMap<u64, Timestamp>,
    stats: HandOverStats,
}

/// The default namespace of a pack id: the top [`NAMESPACE_BITS`] bits of its 64-bit FNV-1a
/// hash, mixed by MurmurHash3's 64-bit finaliser (FNV-1a alone leaves the top bits of ids that
/// differ in their last character equal: `mssp1`, `mssp2`) (never 0, so a corridor id is never a plain tracker id). Some two of `n` packs share one
/// with probability about `n^2 / 2^22` (21 % at 1 000 packs): a deployment of more than a few
/// dozen packs sets `namespace` per pack. Two packs sharing one mint the same ids; a vehicle
/// matches itself per pack ([`crate::passive::Localizer`]), so that changes nothing but the ids
/// a consumer merging several packs sees.
pub fn namespace_of(pack_id: &str) -> u64 {
    const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
    const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;
    const FMIX_1: u64 = 0xff51_afd7_ed55_8ccd;
    const FMIX_2: u64 = 0xc4ce_b9fe_1a85_ec53;
    let mut h = pack_id.bytes().fold(FNV_OFFSET, |h, b| (h ^ u64::from(b)).wrapping_mul(FNV_PRIME));
    h ^= h >> 33;
    h = h.wrapping_mul(FMIX_1);
    h ^= h >> 33;
    h = h.wrapping_mul(FMIX_2);
    h ^= h >> 33;
    (h >> (64 - NAMESPACE_BITS)).max(1)
}

impl HandOver {
    /// The hand-over of pack `pack_id` (its namespace from [`namespace_of`]).
    pub fn new(cfg: HandOverConfig, pack_id: &str) -> Result<Self, Error> {
        cfg.validate()?;
        Ok(HandOver {
            gate: Gate::new(
                if cfg.use_velocity { POSITION_VELOCITY_DOF } else { POSITION_DOF },
                cfg.gate_probability,
            )?,
            cfg,
            namespace: cfg.namespace.unwrap_or_else(|| namespace_of(pack_id)),
            next: 1,
            heard: BTreeMap::new(),
            ids: HashMap::new(),
            since: HashMap::new(),
            stats: HandOverStats::default(),
        })
    }

    /// The counts so far.
    pub fn stats(&self) -> &HandOverStats {
        &self.stats
    }

    /// A neighbour's batch (its tracks, already labelled with corridor ids) at `stamp`.
    pub fn observe(&mut self, neighbour: &str, stamp: Timestamp, tracks: &[RoadTrack]) {
        self.stats.neighbour_batches += 1;
        let heard = self.heard.entry(neighbour.to_string()).or_default();
        for t in tracks.iter().filter(|t| t.status != TrackStatus::Tentative) {
            let newer = heard.get(&t.track_id).is_none_or(|h| h.stamp <= stamp);
            if newer {
                heard.insert(t.track_id, Heard { stamp, track: t.clone() });
            }
        }
    }

    /// The provisional id of local track `local`: its own, or a new one of the namespace.
    fn provisional(&mut self, local: u64) -> u64 {
        if let Some(&(id, _)) = self.ids.get(&local) {
            return id;
        }
        let id = (self.namespace << COUNTER_BITS) | (self.next & ((1 << COUNTER_BITS) - 1));
        self.next += 1;
        self.ids.insert(local, (id, false));
        id
    }

    /// Replaces each track's id of the pack's batch at `stamp` by its corridor id; returns the
    /// decisions taken. Tracks the batch no longer holds are forgotten.
    pub fn label(&mut self, stamp: Timestamp, tracks: &mut [RoadTrack]) -> Vec<HandOverEvent> {
        let memory = self.cfg.memory_s;
        for h in self.heard.values_mut() {
            h.retain(|_, r| (stamp - r.stamp).as_secs_f64() <= memory);
        }
        self.ids.retain(|local, _| tracks.iter().any(|t| t.track_id == *local));
        self.since.retain(|local, _| tracks.iter().any(|t| t.track_id == *local));
        let mut events = Vec::new();
        let held: Vec<u64> =
            self.ids.values().filter(|(_, decided)| *decided).map(|(id, _)| *id).collect();
        let mut taken: std::collections::HashSet<u64> = held.into_iter().collect();
        for t in tracks.iter_mut() {
            let local = t.track_id;
            if let Some(&(id, true)) = self.ids.get(&local) {
                t.track_id = id;
                continue;
            }
            if t.status == TrackStatus::Tentative {
                t.track_id = self.provisional(local);
                continue;
            }
            let first = *self.since.entry(local).or_insert(stamp);
            let (best, ambiguous) = self.best_match(stamp, t, &taken);
            let id = match best {
                Some((id, from)) => {
                    self.stats.inherited += 1;
                    events.push(HandOverEvent::Inherited { local, id, from });
                    Some(id)
                }
                None if !ambiguous || (stamp - first).as_secs_f64() >= self.cfg.decision_s => {
                    // Its provisional id: it was never handed to anyone.
                    let id = self.provisional(local);
                    self.stats.minted += 1;
                    if ambiguous {
                        self.stats.minted_ambiguous += 1;
                    }
                    events.push(HandOverEvent::Minted { local, id, ambiguous });
                    Some(id)
                }
                None => None,
            };
            match id {
                Some(id) => {
                    self.ids.insert(local, (id, true));
                    self.since.remove(&local);
                    taken.insert(id);
                    t.track_id = id;
                }
                // Undecided: published under its provisional id meanwhile.
                None => t.track_id = self.provisional(local),
            }
        }
        events
    }

    /// The neighbour's track `t` is (corridor id, neighbour), if one matches clearly; and
    /// whether the decision is ambiguous (two ids about as likely).
    fn best_match(
        &self,
        stamp: Timestamp,
        t: &RoadTrack,
        taken: &std::collections::HashSet<u64>,
    ) -> (Option<(u64, String)>, bool) {
        let mut scored: Vec<(f64, u64, &str)> = Vec::new();
        for (pack, heard) in &self.heard {
            for (id, h) in heard {
                if taken.contains(id) {
                    continue;
                }
                let Some((d2, ln_det)) = self.distance2(stamp, t, h) else { continue };
                if self.gate.accepts(d2) {
                    scored.push((d2 + ln_det, *id, pack.as_str()));
                }
            }
        }
        scored.sort_by(|a, b| a.0.total_cmp(&b.0));
        let Some(&(cost, id, pack)) = scored.first() else { return (None, false) };
        // The same corridor id heard from two neighbours is one road user, not a rival.
        let rival = scored.iter().find(|s| s.1 != id).map(|s| s.0);
        match rival {
            Some(c2) if 0.5 * (c2 - cost) < self.cfg.min_likelihood_ratio.ln() => (None, true),
            _ => (Some((id, pack.to_string())), false),
        }
    }

    /// The test statistic and `ln det S` of a local track against a neighbour's report.
    fn distance2(&self, stamp: Timestamp, t: &RoadTrack, h: &Heard) -> Option<(f64, f64)> {
        let dt = (stamp - h.stamp).as_secs_f64();
        // Constant velocity in (x, y, vx, vy) order, white-acceleration noise.
        let mut f = Matrix::<4, 4>::identity();
        f[(0, 2)] = dt;
        f[(1, 3)] = dt;
        let q = self.cfg.accel_sigma_mps2.powi(2);
        let (dt2, dt3, dt4) = (dt * dt, dt.powi(3) / 2.0, dt.powi(4) / 4.0);
        let mut qm = Matrix::<4, 4>::zeros();
        for (p, v) in [(0, 2), (1, 3)] {
            qm[(p, p)] = dt4 * q;
            qm[(p, v)] = dt3 * q;
            qm[(v, p)] = dt3 * q;
            qm[(v, v)] = dt2 * q;
        }
        let b = &h.track;
        let xb =
            f * Vector::<4>::new(b.position.x(), b.position.y(), b.velocity.x(), b.velocity.y());
        let pb = f * b.cov * f.transpose() + qm;
        let xa = Vector::<4>::new(t.position.x(), t.position.y(), t.velocity.x(), t.velocity.y());
        let mut s = t.cov + pb;
        let reg = 2.0 * self.cfg.registration_sigma_m.powi(2);
        s[(0, 0)] += reg;
        s[(1, 1)] += reg;
        let d = xa - xb;
        let (d2, ln_det) = if self.cfg.use_velocity {
            mahalanobis(&d, &s)?
        } else {
            mahalanobis(
                &d.fixed_rows::<2>(0).into_owned(),
                &s.fixed_view::<2, 2>(0, 0).into_owned(),
            )?
        };
        (d2.is_finite() && ln_det.is_finite()).then_some((d2, ln_det))
    }
}

/// `d^T S^-1 d` and `ln det S`.
fn mahalanobis<const N: usize>(d: &Vector<N>, s: &Matrix<N, N>) -> Option<(f64, f64)> {
    let chol = s.cholesky()?;
    let d2 = (d.transpose() * chol.inverse() * d)[(0, 0)];
    let ln_det = 2.0 * chol.l().diagonal().iter().map(|v| v.ln()).sum::<f64>();
    Some((d2, ln_det))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frames::{Point2, Vector2F};

    fn track(id: u64, x: f64, y: f64, vx: f64, status: TrackStatus) -> RoadTrack {
        RoadTrack {
            track_id: id,
            class: "car".into(),
            status,
            position: Point2::new(x, y),
            velocity: Vector2F::new(vx, 0.0),
            cov: Matrix::<4, 4>::from_diagonal(&Vector::<4>::new(0.2, 0.2, 0.1, 0.1)),
            announced_id: None,
        }
    }

    fn at(s: f64) -> Timestamp {
        Timestamp::from_secs_f64(s)
    }

    fn pair() -> (HandOver, HandOver) {
        (
            HandOver::new(HandOverConfig::default(), "mssp1").unwrap(),
            HandOver::new(HandOverConfig::default(), "mssp2").unwrap(),
        )
    }

    #[test]
    fn a_car_keeps_its_id_from_pack_to_pack_and_its_neighbour_in_the_next_lane_keeps_its_own() {
        let (mut a, mut b) = pair();
        // Two cars side by side, one lane (3.66 m) apart, both at 15 m/s.
        let mut ids_a = Vec::new();
        for k in 0..20 {
            let t = k as f64 * 0.05;
            let mut batch = vec![
                track(4, 90.0 + 15.0 * t, -1.83, 15.0, TrackStatus::Confirmed),
                track(9, 90.0 + 15.0 * t, 1.83, 15.0, TrackStatus::Confirmed),
            ];
            a.label(at(t), &mut batch);
            ids_a = batch.iter().map(|t| t.track_id).collect();
            b.observe("mssp1", at(t), &batch);
        }
        // Pack 2's tracker picks them up 80 ms after pack 1's last report, 0.3 m off (its own
        // calibration), in the other order and with its own numbers.
        let t = 1.03;
        let mut batch = vec![
            track(1, 90.3 + 15.0 * t, 1.83, 15.0, TrackStatus::Confirmed),
            track(2, 90.3 + 15.0 * t, -1.83, 15.0, TrackStatus::Confirmed),
        ];
        let events = b.label(at(t), &mut batch);
        assert_eq!(batch[0].track_id, ids_a[1]);
        assert_eq!(batch[1].track_id, ids_a[0]);
        assert_eq!(b.stats().inherited, 2);
        assert!(
            events
                .iter()
                .all(|e| matches!(e, HandOverEvent::Inherited { from, .. } if from == "mssp1"))
        );
        // Decided once: a later batch keeps them.
        let mut later = batch.clone();
        later[0].track_id = 1;
        later[1].track_id = 2;
        assert!(b.label(at(1.1), &mut later).is_empty());
        assert_eq!(later[0].track_id, ids_a[1]);
    }

    #[test]
    fn a_road_user_no_neighbour_tracks_gets_a_new_id_of_the_packs_namespace() {
        let (mut a, mut b) = pair();
        let mut batch = vec![track(4, 100.0, -1.8, 15.0, TrackStatus::Confirmed)];
        a.label(at(1.0), &mut batch);
        b.observe("mssp1", at(1.0), &batch);
        // A pedestrian 30 m from the car, and the car itself: only the car inherits.
        let mut mine = vec![
            track(1, 130.0, -6.0, 0.0, TrackStatus::Confirmed),
            track(2, 100.0 + 15.0 * 0.05, -1.8, 15.0, TrackStatus::Confirmed),
        ];
        b.label(at(1.05), &mut mine);
        assert_eq!(mine[0].track_id >> COUNTER_BITS, namespace_of("mssp2"));
        assert_eq!(mine[1].track_id, batch[0].track_id);
        // Ids differing in one character get different namespaces (1 000 pack names: the
        // collisions a uniform hash gives, about n^2 / 2^22 = 0.24 pairs).
        let spaces: std::collections::BTreeSet<u64> =
            (0..1000).map(|i| namespace_of(&format!("mssp{i}"))).collect();
        assert!(spaces.len() >= 997, "{} distinct of 1000", spaces.len());
    }

    #[test]
    fn an_ambiguous_match_waits_then_mints_and_one_id_is_never_held_twice() {
        let (mut a, mut b) = pair();
        // Two cars 0.5 m apart in the neighbour's batch (the test cannot tell which is which).
        let mut batch = vec![
            track(1, 100.0, 0.0, 10.0, TrackStatus::Confirmed),
            track(2, 100.0, 0.5, 10.0, TrackStatus::Confirmed),
        ];
        a.label(at(0.0), &mut batch);
        b.observe("mssp1", at(0.0), &batch);
        let mut mine = vec![track(5, 100.0, 0.25, 10.0, TrackStatus::Confirmed)];
        assert!(b.label(at(0.0), &mut mine).is_empty(), "waits");
        let provisional = mine[0].track_id;
        assert!(!batch.iter().any(|t| t.track_id == provisional));
        // Still between the two 1 s later (where both would be by now).
        let mut mine = vec![track(5, 110.0, 0.25, 10.0, TrackStatus::Confirmed)];
        let ev = b.label(at(1.0), &mut mine);
        assert_eq!(ev, vec![HandOverEvent::Minted { local: 5, id: provisional, ambiguous: true }]);
        // A second local track on the first neighbour track: that id is not inherited twice.
        let (mut a, mut b) = pair();
        let mut batch = vec![track(1, 100.0, 0.0, 10.0, TrackStatus::Confirmed)];
        a.label(at(0.0), &mut batch);
        b.observe("mssp1", at(0.0), &batch);
        let mut mine = vec![
            track(5, 100.0, 0.0, 10.0, TrackStatus::Confirmed),
            track(6, 100.1, 0.0, 10.0, TrackStatus::Confirmed),
        ];
        b.label(at(0.0), &mut mine);
        assert_eq!(mine[0].track_id, batch[0].track_id);
        assert_ne!(mine[1].track_id, batch[0].track_id);
    }

    #[test]
    fn tentative_tracks_and_forgotten_neighbours_are_not_handed_over() {
        let (mut a, mut b) = pair();
        let mut batch = vec![track(1, 100.0, 0.0, 10.0, TrackStatus::Confirmed)];
        a.label(at(0.0), &mut batch);
        b.observe("mssp1", at(0.0), &batch);
        // Tentative: a provisional id, no decision.
        let mut mine = vec![track(3, 100.0, 0.0, 10.0, TrackStatus::Tentative)];
        assert!(b.label(at(0.1), &mut mine).is_empty());
        assert_ne!(mine[0].track_id, batch[0].track_id);
        // Confirmed only after the neighbour's report is older than memory_s: minted.
        let mut mine = vec![track(3, 130.0, 0.0, 10.0, TrackStatus::Confirmed)];
        let ev = b.label(at(3.0), &mut mine);
        assert!(matches!(ev[..], [HandOverEvent::Minted { ambiguous: false, .. }]));
        assert_ne!(mine[0].track_id, batch[0].track_id);
    }

    #[test]
    fn impossible_settings_name_their_key() {
        let cfg = HandOverConfig { min_likelihood_ratio: 1.0, ..HandOverConfig::default() };
        let e = HandOver::new(cfg, "p").unwrap_err().to_string();
        assert!(e.contains("handover.min_likelihood_ratio"), "{e}");
        let cfg = HandOverConfig { memory_s: f64::NAN, ..HandOverConfig::default() };
        assert!(HandOver::new(cfg, "p").unwrap_err().to_string().contains("memory_s"));
        let cfg = HandOverConfig { namespace: Some(1 << 21), ..HandOverConfig::default() };
        assert!(HandOver::new(cfg, "p").unwrap_err().to_string().contains("handover.namespace"));
    }
}

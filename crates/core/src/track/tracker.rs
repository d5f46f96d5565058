//! The tracker: a short loop over the named parts, one scan at a time, in timestamp order.
//!
//! `step(scan)`: refuse a late scan (an outcome) -> validate the detections (bad ones are
//! counted outcomes) -> [`Predictor`] (every track to the scan's stamp) -> [`Hypothesiser`]
//! (gated pairs, clusters) -> [`Associator`] (GNN / NN / JPDA per cluster) -> update (KF for a
//! camera position, EKF for a radar return) -> [`Initiator`] (M-of-N confirmation) ->
//! [`Merger`] (duplicate confirmed tracks of one object merged into the older) -> [`Deleter`]
//! (coast, delete) -> [`Initiator`] (new tracks from unused detections).
//!
//! **Looks.** A scan is a *look* at a track only for a sensor that has seen the track before:
//! a camera whose field of view never held an object does not count misses against it, so
//! packs of sensors with different coverage share one tracker without killing each other's
//! tracks. A track that leaves every sensor's view misses on each and is deleted.

use crate::error::Error;
use crate::gaussian::Gaussian;
use crate::linalg::Matrix;
use crate::models::ctrv_cartesian;
use crate::models::station_radar::CartesianLayout;
use crate::stream::SensorId;
use crate::time::Timestamp;
use crate::track::associator::{Associator, Outcome};
use crate::track::config::{MergerConfig, Method, TrackerConfig};
use crate::track::deleter::{DeleteReason, Deleter};
use crate::track::detection::Scan;
use crate::track::hypothesiser::Hypothesiser;
use crate::track::imm;
use crate::track::initiator::Initiator;
use crate::track::measurement::{Measurement, Rejection};
use crate::track::merger::Merger;
use crate::track::predictor::Predictor;
use crate::track::state::{Motion, TrackState};
use crate::track::track::Track;
use crate::{assoc::JpdaParams, config::Config};

/// Something that happened during a step.
#[derive(Debug, Clone, PartialEq)]
pub enum TrackEvent {
    /// A tentative track was started.
    Born {
        /// Its id.
        id: u64,
    },
    /// A tentative track was confirmed.
    Confirmed {
        /// Its id.
        id: u64,
    },
    /// A track was deleted (it has left [`Tracker::tracks`]).
    Deleted {
        /// The track as it was deleted (with its last live status).
        track: Box<Track>,
        /// Why.
        reason: DeleteReason,
    },
    /// The scan was older than the last one processed and was not applied (the edge reorders
    /// scans with `core::reorder` before they reach the tracker).
    LateScan {
        /// The scan's sensor.
        sensor: SensorId,
        /// The scan's stamp.
        stamp: Timestamp,
        /// The last stamp processed.
        last: Timestamp,
    },
    /// A confirmed track was found to duplicate an older one and merged into it (the dropped
    /// track is reported in a [`TrackEvent::Deleted`] with [`DeleteReason::Duplicate`]).
    Merged {
        /// The id kept.
        kept: u64,
        /// The id dropped.
        dropped: u64,
    },
    /// A detection was refused (NaN, covariance not positive definite, ...) and not used.
    DetectionRejected {
        /// Its index in the scan.
        index: usize,
        /// Why.
        reason: Rejection,
    },
}

/// Counts of one step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct StepStats {
    /// Detections in the scan.
    pub detections: usize,
    /// Detections refused.
    pub rejected: usize,
    /// Gated (track, detection) pairs.
    pub candidates: usize,
    /// Clusters of the gating graph.
    pub clusters: usize,
    /// Tracks updated with a detection.
    pub updated: usize,
    /// Tracks started.
    pub born: usize,
    /// Tracks deleted (merged duplicates included).
    pub deleted: usize,
    /// Duplicate tracks merged into older ones.
    pub merged: usize,
    /// `true` when the scan was late and not applied.
    pub late: bool,
}

/// What one step did: the tracks after the scan, the events and the counts.
#[derive(Debug, Clone, PartialEq)]
pub struct StepReport<'a> {
    /// The scan's stamp.
    pub stamp: Timestamp,
    /// Every live track after the scan, in order of id.
    pub tracks: &'a [Track],
    /// Births, confirmations, deletions, late scan, rejected detections.
    pub events: Vec<TrackEvent>,
    /// Counts.
    pub stats: StepStats,
}

/// The multi-target tracker.
///
/// ```
/// use infraloc_core::frames::Point2;
/// use infraloc_core::linalg::Matrix;
/// use infraloc_core::stream::SensorId;
/// use infraloc_core::time::Timestamp;
/// use infraloc_core::track::{Detection, DetectionMeasurement, Scan, Tracker, TrackerConfig};
/// let mut tracker = Tracker::new(TrackerConfig::default()).unwrap();
/// for k in 0..5 {
///     let stamp = Timestamp::from_nanos(k * 100_000_000);
///     let at = Point2::new(2.0 * k as f64 * 0.1, 0.0); // 2 m/s east
///     let det = Detection {
///         systematic_cov: None,
///         stamp, sensor: SensorId::new("cam1"), class: "car".into(), score: 0.9,
///         measurement: DetectionMeasurement::Position { position: at, cov: Matrix::<2, 2>::identity() * 0.01 },
///     };
///     let scan = Scan { stamp, sensor: SensorId::new("cam1"), detections: vec![det] };
///     tracker.step(&scan).unwrap();
/// }
/// let t = &tracker.tracks()[0];
/// assert!(t.status.is_confirmed());
/// assert_eq!(t.class(), "car");
/// assert!((t.velocity()[0] - 2.0).abs() < 0.5);
/// ```
#[derive(Debug, Clone)]
pub struct Tracker {
    config: TrackerConfig,
    predictor: Predictor,
    hypothesiser: Hypothesiser,
    associator: Associator,
    initiator: Initiator,
    merger: Merger,
    deleter: Deleter,
    tracks: Vec<Track>,
    spare: Vec<Track>,
    measurements: Vec<Measurement>,
    sensors: Vec<SensorId>,
    thesis_r: Option<Matrix<2, 2>>,
    /// The stamp sigma every measurement carries (0 for the thesis method).
    stamp_sigma_s: f64,
    next_id: u64,
    last_stamp: Option<Timestamp>,
    late_scans: u64,
}

impl Tracker {
    /// A tracker of a configuration (validated here too).
    ///
    /// # Errors
    /// An invalid configuration, naming the key.
    pub fn new(config: TrackerConfig) -> Result<Self, Error> {
        config.validate()?;
        let thesis = config.method == Method::Thesis;
        let j = config.jpda;
        let jpda = JpdaParams::new(
            j.detection_probability,
            config.gate_probability.0,
            j.clutter_density_per_m2,
        )?;
        Ok(Self {
            predictor: Predictor::new(&config.motion),
            hypothesiser: Hypothesiser::new(config.gate_probability.0)?,
            associator: Associator::new(config.association(), jpda)?,
            initiator: Initiator::new(config.initiator, Motion::new(&config.motion), thesis),
            merger: Merger::new(MergerConfig {
                enabled: config.merger.enabled && !thesis,
                ..config.merger
            })?,
            deleter: Deleter::new(config.deleter),
            thesis_r: thesis
                .then(|| Matrix::<2, 2>::identity() * config.thesis.position_sigma_m.powi(2)),
            stamp_sigma_s: if thesis { 0.0 } else { config.stamp_sigma_s.0 },
            config,
            tracks: Vec::new(),
            spare: Vec::new(),
            measurements: Vec::new(),
            sensors: Vec::new(),
            next_id: 0,
            last_stamp: None,
            late_scans: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// Every live track, in order of id.
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// Scans refused so far for being older than the last one processed.
    pub fn late_scans(&self) -> u64 {
        self.late_scans
    }

    /// Applies one scan at its own stamp.
    ///
    /// # Errors
    /// [`Error::Scan`] when a detection carries another stamp or sensor than its scan. Bad
    /// detection values, late scans and numerical failures of a track's filter are outcomes
    /// (events), not errors.
    pub fn step(&mut self, scan: &Scan) -> Result<StepReport<'_>, Error> {
        let stamp = scan.stamp;
        let mut events = Vec::new();
        let mut stats = StepStats { detections: scan.detections.len(), ..StepStats::default() };
        if let Some(last) = self.last_stamp
            && stamp < last
        {
            self.late_scans += 1;
            stats.late = true;
            events.push(TrackEvent::LateScan { sensor: scan.sensor.clone(), stamp, last });
            return Ok(StepReport { stamp, tracks: &self.tracks, events, stats });
        }
        for (index, d) in scan.detections.iter().enumerate() {
            if d.stamp != stamp {
                return Err(Error::Scan { index, message: "its stamp is not the scan's" });
            }
            if d.sensor != scan.sensor {
                return Err(Error::Scan { index, message: "its sensor is not the scan's" });
            }
        }
        self.last_stamp = Some(stamp);
        let sensor = self.sensor_index(&scan.sensor);

        // Validate.
        self.measurements.clear();
        for (index, d) in scan.detections.iter().enumerate() {
            match Measurement::new(index, d, self.thesis_r) {
                Ok(m) => self.measurements.push(m.with_stamp_sigma(self.stamp_sigma_s)),
                Err(reason) => {
                    stats.rejected += 1;
                    events.push(TrackEvent::DetectionRejected { index, reason });
                }
            }
        }

        // Predict (a track whose prediction fails numerically is deleted).
        let mut failed = vec![false; self.tracks.len()];
        for (t, f) in self.tracks.iter_mut().zip(failed.iter_mut()) {
            *f = self.predictor.predict(t, stamp).is_err();
        }
        if failed.iter().any(|f| *f) {
            let verdict = |i: usize, _: &mut Track| failed[i].then_some(DeleteReason::Numerical);
            remove(&mut self.tracks, &mut self.spare, verdict, &mut events, &mut stats);
        }

        // Hypothesise, associate: confirmed tracks first, then tentative ones with the
        // detections left (an established track is never robbed by a new one whose wide
        // velocity prior makes every nearby detection look close).
        let widest = *self.hypothesiser.gate(3);
        let (n, m) = (self.tracks.len(), self.measurements.len());
        self.associator.reset(n, m);
        for confirmed in [true, false] {
            let take: Vec<bool> =
                self.tracks.iter().map(|t| t.status.is_confirmed() == confirmed).collect();
            let free: Vec<bool> = self.associator.associations().used.iter().map(|u| !u).collect();
            let hyp = self.hypothesiser.hypothesise(&self.tracks, &take, &self.measurements, &free);
            stats.candidates += hyp.candidates.len();
            stats.clusters += hyp.clusters.len();
            self.associator.associate(hyp, &self.tracks, &self.measurements, &widest)?;
        }
        let assoc = self.associator.associations();

        // Update.
        let mut failed = vec![false; self.tracks.len()];
        for (i, track) in self.tracks.iter_mut().enumerate() {
            let (posterior, best) = match &assoc.per_track[i] {
                Outcome::Missed => {
                    if track.seen_by(sensor) {
                        track.history.record(false);
                    }
                    continue;
                }
                Outcome::Hit(j) => (self.measurements[*j].update(&track.state), Some(*j)),
                Outcome::Weighted { weights, missed } => {
                    let best = (*missed < 0.5)
                        .then(|| weights.iter().max_by(|a, b| a.1.total_cmp(&b.1)).map(|w| w.0))
                        .flatten();
                    (mixture_update(&track.state, weights, *missed, &self.measurements), best)
                }
            };
            match posterior {
                Ok(p) => track.state = p,
                Err(_) => {
                    failed[i] = true;
                    continue;
                }
            }
            match best {
                Some(j) => {
                    let d = &scan.detections[self.measurements[j].index];
                    track.history.record(true);
                    track.last_update = stamp;
                    track.vote(&d.class, d.score);
                    track.mark_seen(sensor);
                    // The stamp's uncertainty is mostly the sensor's clock offset, which every
                    // detection of the sensor shares: systematic along the motion.
                    let m = &self.measurements[j];
                    if let Some(f) = m.floor {
                        let v = track.velocity();
                        track.record_systematic(sensor, f + v * v.transpose() * m.stamp_var, stamp);
                    }
                    stats.updated += 1;
                }
                None if track.seen_by(sensor) => track.history.record(false),
                None => {}
            }
        }

        // Confirm, coast, delete.
        for t in &mut self.tracks {
            if self.initiator.confirm(t) {
                events.push(TrackEvent::Confirmed { id: t.id });
            }
        }
        let deleter = self.deleter;
        let verdict = |i: usize, t: &mut Track| {
            if failed[i] { Some(DeleteReason::Numerical) } else { deleter.review(t) }
        };
        remove(&mut self.tracks, &mut self.spare, verdict, &mut events, &mut stats);
        for m in self.merger.merge(&mut self.tracks, stamp) {
            stats.merged += 1;
            stats.deleted += 1;
            events.push(TrackEvent::Merged { kept: m.kept, dropped: m.dropped.id });
            events.push(TrackEvent::Deleted {
                track: Box::new(m.dropped),
                reason: DeleteReason::Duplicate,
            });
        }

        // Initiate from the detections no track took.
        for (k, m) in self.measurements.iter().enumerate() {
            if !assoc.used[k] {
                let id = self.next_id;
                self.next_id += 1;
                let d = &scan.detections[m.index];
                let mut t = self.initiator.initiate(m, id, stamp, sensor);
                t.vote(&d.class, d.score);
                self.tracks.push(t);
                stats.born += 1;
                events.push(TrackEvent::Born { id });
                if self.tracks.last().is_some_and(|t| t.status.is_confirmed()) {
                    events.push(TrackEvent::Confirmed { id });
                }
            }
        }
        Ok(StepReport { stamp, tracks: &self.tracks, events, stats })
    }

    /// The registry index of a sensor (registered on first sight).
    fn sensor_index(&mut self, id: &SensorId) -> u16 {
        let k = match self.sensors.iter().position(|s| s == id) {
            Some(k) => k,
            None => {
                self.sensors.push(id.clone());
                self.sensors.len() - 1
            }
        };
        // More than 65 535 distinct sensors share the last index (they count looks together).
        u16::try_from(k).unwrap_or(u16::MAX)
    }
}

/// The PDA mixture of a prior updated with each gated measurement (weight `w_j`) and not
/// updated (weight `missed`): mean `sum w x`, covariance `sum w (P + (x - mean)(x - mean)^T)`.
fn mixture_update(
    prior: &TrackState,
    weights: &[(usize, f64)],
    missed: f64,
    meas: &[Measurement],
) -> Result<TrackState, Error> {
    fn mix<const N: usize>(
        prior: &Gaussian<N>,
        layout: CartesianLayout,
        weights: &[(usize, f64)],
        missed: f64,
        meas: &[Measurement],
    ) -> Result<Gaussian<N>, Error> {
        let mut parts: Vec<(f64, Gaussian<N>)> = Vec::with_capacity(weights.len() + 1);
        parts.push((missed, *prior));
        for &(j, w) in weights {
            parts.push((w, meas[j].update_n(prior, layout)?));
        }
        let parts: Vec<(f64, &Gaussian<N>)> = parts.iter().map(|(w, g)| (*w, g)).collect();
        let mixed = imm::moment_match(&parts);
        Gaussian::new(mixed.mean, mixed.cov)
    }
    Ok(match prior {
        TrackState::Cv(g) => TrackState::Cv(mix(g, CartesianLayout::CV, weights, missed, meas)?),
        TrackState::Ca(g) => TrackState::Ca(mix(g, CartesianLayout::CA, weights, missed, meas)?),
        TrackState::Ctrv(g) => {
            TrackState::Ctrv(mix(g, ctrv_cartesian::LAYOUT, weights, missed, meas)?)
        }
        TrackState::Imm(s) => TrackState::Imm(imm::pda_update(s, weights, missed, meas)?),
    })
}

/// Removes the tracks `verdict` condemns (given their index and the track), order kept;
/// `spare` is the reused buffer.
fn remove(
    tracks: &mut Vec<Track>,
    spare: &mut Vec<Track>,
    mut verdict: impl FnMut(usize, &mut Track) -> Option<DeleteReason>,
    events: &mut Vec<TrackEvent>,
    stats: &mut StepStats,
) {
    let mut keep = std::mem::take(spare);
    keep.clear();
    for (i, mut t) in tracks.drain(..).enumerate() {
        match verdict(i, &mut t) {
            None => keep.push(t),
            Some(reason) => {
                stats.deleted += 1;
                events.push(TrackEvent::Deleted { track: Box::new(t), reason });
            }
        }
    }
    *spare = std::mem::replace(tracks, keep);
}

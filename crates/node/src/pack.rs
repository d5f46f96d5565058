//! `infraloc node mssp`: a road-side pack live. It subscribes to its sensors' keys, runs the same
//! core code as `infraloc track` (the pack's front-ends [`Pack`] and the multi-target
//! [`Tracker`], frame by frame behind a reorder window) and publishes a signed
//! [`TrackBatch`] of every live track after every scan at `infraloc/<region>/<pack_id>/tracks`.
//!
//! Along a corridor a pack also listens to its `neighbours`' batches (verified like a vehicle
//! verifies them: trusted keys, good signature, fresh, not replayed) and publishes its tracks
//! under corridor ids ([`HandOver`]): a road user a neighbour already tracks keeps the
//! neighbour's id, so one car has one id from pack to pack.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use infraloc_core::pack::{FrameOutcome, Pack, PackStats};
use infraloc_core::reorder::ReorderBuffer;
use infraloc_core::stream::{SensorFrame, SensorId};
use infraloc_core::time::{Duration, Timestamp};
use infraloc_core::track::handover::{HandOver, HandOverConfig, HandOverStats};
use infraloc_core::track::{Tracker, TrackerConfig};
use infraloc_io::tracks::TrackRow;
use serde::{Deserialize, Serialize};

use crate::Shutdown;
use crate::config::{positive_s, read_toml, resolve};
use crate::error::NodeError;
use crate::keyexpr;
use crate::net::NetConfig;
use crate::queue::DropOldest;
use crate::wire::{
    PackKey, Payload, Rejection, RejectionCounts, TrackBatch, Verifier, VerifyConfig, WireTrack,
    seal,
};

/// Default reorder window of a pack node, s: the same as `infraloc track` offline (road-side
/// sensors stamp at sample time and arrive after their latency and clock offsets, tens of ms,
/// docs/design.md 6), so that a live pack tracks exactly what the offline command tracks.
pub const DEFAULT_PACK_REORDER_WINDOW_S: f64 = 0.5;
/// Default capacity of a node's receive queue, messages: 10 s of a pack's four sensors at
/// 20 Hz; beyond it the oldest are dropped (counted).
pub const DEFAULT_QUEUE_CAPACITY: usize = 800;

/// A pack node's configuration (`infraloc node mssp --config MSSP-NODE.toml`; every key in
/// `examples/config/mssp-node.toml`). Paths are relative to the file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PackNodeConfig {
    /// The region (one key chunk): the pack publishes at `infraloc/<region>/<pack_id>/tracks`
    /// and reads `infraloc/<region>/sensors/<sensor_id>`.
    pub region: String,
    /// The pack id in its key (default: the `id` of the pack configuration).
    #[serde(default)]
    pub pack_id: Option<String>,
    /// The pack configuration (`examples/config/mssp.toml`: units, cameras, radars).
    pub mssp: PathBuf,
    /// The tracker configuration (`examples/config/tracker.toml`); absent: its defaults.
    #[serde(default)]
    pub tracker: Option<PathBuf>,
    /// The pack's signing key (`infraloc keys new`).
    pub key: PathBuf,
    /// The reorder window before the tracker, s.
    #[serde(default = "default_reorder")]
    pub reorder_window_s: f64,
    /// Receive queue capacity, messages (drop-oldest beyond, counted).
    #[serde(default = "default_queue")]
    pub queue_capacity: usize,
    /// The packs (ids, of the same region) whose tracks this one takes over where their
    /// stretches overlap: it reads their batches and keeps their ids for the road users they
    /// already track. Default: none (ids of its own namespace only).
    #[serde(default)]
    pub neighbours: Vec<String>,
    /// The pack keys it trusts (a trust store, `infraloc keys new --public`): required with
    /// `neighbours`; a neighbour's batch is used only through the verifier.
    #[serde(default)]
    pub trust: Option<PathBuf>,
    /// Freshness limits of the neighbours' batches (`[verify]`, by the pack's clock).
    #[serde(default)]
    pub verify: VerifyConfig,
    /// The track-to-track test of the hand-over (`[handover]`).
    #[serde(default)]
    pub handover: HandOverConfig,
    /// Endpoints.
    pub net: NetConfig,
}

fn default_reorder() -> f64 {
    DEFAULT_PACK_REORDER_WINDOW_S
}
fn default_queue() -> usize {
    DEFAULT_QUEUE_CAPACITY
}

impl PackNodeConfig {
    /// Reads and checks the file.
    pub fn load(path: &Path) -> Result<Self, NodeError> {
        let mut c: PackNodeConfig = read_toml(path)?;
        keyexpr::check_chunk("`region`", &c.region)
            .map_err(|e| NodeError::config(path, e.to_string()))?;
        if let Some(id) = &c.pack_id {
            keyexpr::check_pack_id(id).map_err(|e| NodeError::config(path, e.to_string()))?;
        }
        positive_s(path, "reorder_window_s", c.reorder_window_s)?;
        if c.queue_capacity == 0 {
            return Err(NodeError::config(path, "`queue_capacity` must be at least 1"));
        }
        c.net.validate().map_err(|e| NodeError::config(path, e.to_string()))?;
        for n in &c.neighbours {
            keyexpr::check_pack_id(n)
                .map_err(|e| NodeError::config(path, format!("`neighbours`: {e}")))?;
        }
        if !c.neighbours.is_empty() && c.trust.is_none() {
            return Err(NodeError::config(
                path,
                "`neighbours` needs `trust`: a neighbour's batch is used only when signed by a \
                 trusted key",
            ));
        }
        c.verify.check().map_err(|e| NodeError::config(path, format!("[verify]: {e}")))?;
        c.handover.validate().map_err(|e| NodeError::config(path, e.to_string()))?;
        c.mssp = resolve(path, &c.mssp);
        c.key = resolve(path, &c.key);
        c.tracker = c.tracker.map(|t| resolve(path, &t));
        c.trust = c.trust.map(|t| resolve(path, &t));
        Ok(c)
    }
}

/// What a pack node counted.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct PackNodeStats {
    /// Sensor frames received and decoded.
    pub frames: u64,
    /// Received samples that did not decode (garbage, another version): dropped.
    pub bad_frames: u64,
    /// Frames older than the reorder window: dropped.
    pub late_frames: u64,
    /// Frames dropped by a full receive queue.
    pub queue_dropped: u64,
    /// Scans given to the tracker.
    pub scans: u64,
    /// Batches published.
    pub batches: u64,
    /// Batches the envelope refused (a track the schema rejects, a key of another pack):
    /// not published, counted.
    pub unsealable: u64,
    /// Distinct tracks ever confirmed.
    pub confirmed_tracks: u64,
    /// Neighbours' batches accepted (verified, of a listed neighbour) for the hand-over.
    pub neighbour_batches: u64,
    /// Verified batches of a pack that is not a listed neighbour: dropped.
    pub neighbour_unlisted: u64,
    /// The verifier's counts of the neighbours' messages.
    pub verify: RejectionCounts,
    /// What the hand-over decided.
    pub handover: HandOverStats,
    /// The front-ends' counts.
    #[serde(skip)]
    pub pack: PackStats,
}

/// The pack's processing, without the network: frames in (arrival order), batches out.
pub struct PackRunner {
    pack: Pack,
    tracker: Tracker,
    reorder: ReorderBuffer<SensorFrame>,
    region: String,
    pack_id: String,
    newest: Option<Timestamp>,
    confirmed: BTreeSet<u64>,
    handover: HandOver,
    neighbours: Vec<String>,
    verifier: Option<Verifier>,
    stats: PackNodeStats,
}

impl PackRunner {
    /// A runner for `pack` with a tracker of `tracker` (validated here), publishing its own
    /// tracks' ids in its namespace (no neighbours: [`PackRunner::with_neighbours`]).
    pub fn new(
        pack: Pack,
        tracker: TrackerConfig,
        region: &str,
        pack_id: &str,
        reorder_window_s: f64,
    ) -> Result<Self, NodeError> {
        keyexpr::check_chunk("a region", region)?;
        keyexpr::check_pack_id(pack_id)?;
        Ok(PackRunner {
            pack,
            tracker: Tracker::new(tracker)?,
            reorder: ReorderBuffer::new(Duration::from_secs_f64(reorder_window_s)),
            region: region.to_string(),
            pack_id: pack_id.to_string(),
            newest: None,
            confirmed: BTreeSet::new(),
            handover: HandOver::new(HandOverConfig::default(), pack_id)?,
            neighbours: Vec::new(),
            verifier: None,
            stats: PackNodeStats::default(),
        })
    }

    /// Takes over the tracks of `neighbours` (their batches through `verifier`) by the test of
    /// `handover`.
    pub fn with_neighbours(
        mut self,
        neighbours: Vec<String>,
        verifier: Verifier,
        handover: HandOverConfig,
    ) -> Result<Self, NodeError> {
        for n in &neighbours {
            keyexpr::check_pack_id(n)?;
        }
        self.handover = HandOver::new(handover, &self.pack_id)?;
        self.neighbours = neighbours;
        self.verifier = Some(verifier);
        Ok(self)
    }

    /// The neighbours it takes tracks over from.
    pub fn neighbours(&self) -> &[String] {
        &self.neighbours
    }

    /// A message from a neighbour's track key: verified at the pack's clock, then remembered for
    /// the hand-over if it is a listed neighbour's batch. A rejection is counted and returned.
    pub fn push_neighbour(&mut self, bytes: &[u8]) -> Result<(), Rejection> {
        let (Some(now), Some(verifier)) = (self.newest, self.verifier.as_mut()) else {
            return Ok(());
        };
        let opened = verifier.open(bytes, now);
        self.stats.verify = *verifier.counts();
        let Payload::Tracks(batch) = opened?.payload else { return Ok(()) };
        if !self.neighbours.contains(&batch.pack_id) {
            self.stats.neighbour_unlisted += 1;
            return Ok(());
        }
        let tracks: Vec<_> = batch.tracks.iter().map(|t| t.to_road_track()).collect();
        self.handover.observe(&batch.pack_id, batch.stamp, &tracks);
        self.stats.neighbour_batches += 1;
        Ok(())
    }

    /// The sensors the pack reads (its cameras and radars).
    pub fn sensors(&self) -> Vec<SensorId> {
        self.pack.cameras().keys().chain(self.pack.radars().keys()).cloned().collect()
    }

    /// The pack id.
    pub fn pack_id(&self) -> &str {
        &self.pack_id
    }

    /// The newest sensor stamp seen: the pack's clock (the sensors' synchronised time).
    pub fn now(&self) -> Option<Timestamp> {
        self.newest
    }

    /// What was counted so far.
    pub fn stats(&self) -> &PackNodeStats {
        &self.stats
    }

    /// Counts a sample that did not decode.
    pub fn record_bad_frame(&mut self) {
        self.stats.bad_frames += 1;
    }

    /// Adds a frame (arrival order); returns the batches of the scans that became due.
    pub fn push(&mut self, frame: SensorFrame) -> Result<Vec<TrackBatch>, NodeError> {
        self.stats.frames += 1;
        self.newest = Some(self.newest.map_or(frame.stamp, |n| n.max(frame.stamp)));
        if self.reorder.push(frame.stamp, frame).is_err() {
            self.stats.late_frames += 1;
        }
        let mut out = Vec::new();
        while let Some((_, f)) = self.reorder.pop_ready() {
            out.extend(self.step(&f)?);
        }
        Ok(out)
    }

    /// Processes everything still held (end of the stream).
    pub fn finish(&mut self) -> Result<Vec<TrackBatch>, NodeError> {
        let mut out = Vec::new();
        while let Some((_, f)) = self.reorder.pop() {
            out.extend(self.step(&f)?);
        }
        Ok(out)
    }

    fn step(&mut self, f: &SensorFrame) -> Result<Option<TrackBatch>, NodeError> {
        let outcome = self.pack.scan(f);
        self.stats.pack.record(&outcome);
        let FrameOutcome::Scan(o) = outcome else {
            return Ok(None);
        };
        let report = self.tracker.step(&o.scan)?;
        self.stats.scans += 1;
        let t_s = report.stamp.as_secs_f64();
        let mut road = Vec::with_capacity(report.tracks.len());
        for t in report.tracks {
            if t.status.is_confirmed() && self.confirmed.insert(t.id) {
                self.stats.confirmed_tracks += 1;
            }
            // The tracks CSV's row is the one conversion of a track to what is published.
            road.push(TrackRow::from_track(t_s, t).to_road_track());
        }
        for e in self.handover.label(report.stamp, &mut road) {
            tracing::debug!("pack {}: {e:?}", self.pack_id);
        }
        self.stats.handover = *self.handover.stats();
        let tracks = road.iter().map(WireTrack::from).collect();
        Ok(Some(TrackBatch {
            pack_id: self.pack_id.clone(),
            region: self.region.clone(),
            stamp: report.stamp,
            tracks,
        }))
    }
}

/// Loads a pack node from its configuration: the pack, its tracker and its key.
pub fn load(cfg: &PackNodeConfig) -> Result<(PackRunner, PackKey), NodeError> {
    let tracker = match &cfg.tracker {
        None => TrackerConfig::default(),
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .map_err(|source| NodeError::Read { path: p.clone(), source })?;
            infraloc_core::config::load::<TrackerConfig>(&text)
                .map_err(|e| NodeError::config(p, e.to_string()))?
        }
    };
    let pack = Pack::with_method(infraloc_io::pack::load(&cfg.mssp)?, tracker.method);
    let pack_id = cfg.pack_id.clone().unwrap_or_else(|| pack.id().to_string());
    let mut runner = PackRunner::new(pack, tracker, &cfg.region, &pack_id, cfg.reorder_window_s)?;
    if let Some(trust) = &cfg.trust {
        let verifier = Verifier::new(crate::wire::load_trust(trust)?, cfg.verify);
        runner = runner.with_neighbours(cfg.neighbours.clone(), verifier, cfg.handover)?;
    } else {
        runner.handover = HandOver::new(cfg.handover, &pack_id)?;
    }
    let key = crate::wire::load_key(&cfg.key)?;
    if key.pack_id() != pack_id {
        return Err(NodeError::config(
            &cfg.key,
            format!("the key signs for `{}`, but the pack is `{pack_id}`", key.pack_id()),
        ));
    }
    Ok((runner, key))
}

/// Which subscription a received sample came from.
enum Incoming {
    Sensor(Vec<u8>),
    Neighbour(Vec<u8>),
}

/// Runs a pack node on `session` until `shutdown` fires; returns its counts.
pub async fn run(
    session: &zenoh::Session,
    mut runner: PackRunner,
    key: PackKey,
    queue_capacity: usize,
    shutdown: Shutdown,
) -> Result<PackNodeStats, NodeError> {
    let queue: Arc<DropOldest<Incoming>> = Arc::new(DropOldest::new(queue_capacity)?);
    let mut subscribers = Vec::new();
    for s in runner.sensors() {
        let k = keyexpr::sensor_key(&runner.region, s.as_str())?;
        let q = queue.clone();
        let sub = session
            .declare_subscriber(k)
            .callback(move |sample| {
                q.push(Incoming::Sensor(sample.payload().to_bytes().into_owned()))
            })
            .await?;
        subscribers.push(sub);
    }
    for n in runner.neighbours().to_vec() {
        let k = keyexpr::tracks_key(&runner.region, &n)?;
        let q = queue.clone();
        let sub = session
            .declare_subscriber(k)
            .callback(move |sample| {
                q.push(Incoming::Neighbour(sample.payload().to_bytes().into_owned()))
            })
            .await?;
        subscribers.push(sub);
    }
    let publisher =
        session.declare_publisher(keyexpr::tracks_key(&runner.region, &runner.pack_id)?).await?;
    let mut seq = crate::wire::sequence_from_now();
    loop {
        let item = tokio::select! {
            b = queue.pop() => b,
            _ = shutdown.wait() => break,
        };
        let bytes = match item {
            Incoming::Sensor(b) => b,
            Incoming::Neighbour(b) => {
                if let Err(r) = runner.push_neighbour(&b) {
                    tracing::debug!(
                        "pack {}: rejected a neighbour's message: {r:?}",
                        runner.pack_id
                    );
                }
                continue;
            }
        };
        let frame = match crate::codec::decode(&bytes) {
            Ok(f) => f,
            Err(e) => {
                runner.record_bad_frame();
                tracing::warn!("pack {}: dropped a sensor sample: {e}", runner.pack_id);
                continue;
            }
        };
        for batch in runner.push(frame)? {
            let sent = runner.now().unwrap_or(batch.stamp);
            match seal(&Payload::Tracks(batch), &key, seq.next_seq(), sent) {
                Ok(msg) => {
                    publisher.put(msg).await?;
                    runner.stats.batches += 1;
                }
                Err(e) => {
                    runner.stats.unsealable += 1;
                    tracing::warn!("pack {}: a batch was not published: {e}", runner.pack_id);
                }
            }
        }
    }
    runner.stats.queue_dropped = queue.dropped();
    Ok(runner.stats.clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/config/mssp-node.toml")
    }

    #[test]
    fn the_example_config_loads_with_its_documented_values() {
        let c = PackNodeConfig::load(&example()).unwrap();
        assert_eq!(c.region, "local");
        assert_eq!(c.reorder_window_s, DEFAULT_PACK_REORDER_WINDOW_S);
        assert_eq!(c.queue_capacity, DEFAULT_QUEUE_CAPACITY);
        assert!(c.mssp.ends_with("mssp.toml") && c.mssp.is_absolute());
    }

    #[test]
    fn bad_configs_name_the_key() {
        let dir = std::env::temp_dir().join(format!("infraloc-node-cfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let text = std::fs::read_to_string(example()).unwrap();
        for (from, to, key) in [
            ("region = \"local\"", "region = \"a/b\"", "region"),
            ("reorder_window_s = 0.5", "reorder_window_s = -1.0", "reorder_window_s"),
            ("queue_capacity", "queue_capacit", "queue_capacit"),
            ("tcp/127.0.0.1:7448", "tcp/0.0.0.0:7448", "0.0.0.0"),
        ] {
            let p = dir.join("bad.toml");
            std::fs::write(&p, text.replace(from, to)).unwrap();
            let e = PackNodeConfig::load(&p).unwrap_err().to_string();
            assert!(e.contains("bad.toml") && e.contains(key), "{e}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

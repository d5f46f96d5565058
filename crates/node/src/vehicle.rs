//! `infraloc node vehicle`: a connected vehicle live. It runs the passive [`Localizer`] on its
//! own sensors' keys, subscribes to the tracks of every pack of its regions, accepts a batch only
//! through the [`Verifier`] (trusted pack keys, valid signature, fresh, not replayed), turns an
//! accepted batch into the stream's road-track frame (the same self-match and fusion as
//! `infraloc locate --road-tracks`) and publishes each estimate, with the localizer's status
//! and protection level, at `infraloc/<region>/vehicle/<vehicle_id>/estimate`.
//!
//! A pack that goes silent changes nothing but the input: the localizer keeps going on the
//! vehicle's own sensors and reports its own status (`degraded`, then `lost`, as dead
//! reckoning grows), and fuses the road again when batches return.
//!
//! Time: a node's clock is the newest stamp of its own sensors. Live, the sensors stamp on the
//! synchronised wall clock; in a replay, on the log's clock; either way a pack's batch is
//! judged fresh or stale against what the vehicle itself last sensed.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use infraloc_core::geo::{Geodetic, LocalTangentPlane};
use infraloc_core::models::bicycle::{PSI, X, Y};
use infraloc_core::passive::config::RoadTrackConfig;
use infraloc_core::passive::{
    Localizer, LocalizerConfig, LocalizerStats, Method, PoseEstimate, SignMap,
};
use infraloc_core::stream::{FrameData, SensorFrame, SensorId};
use infraloc_core::time::Timestamp;
use infraloc_eval::active::combined::ROAD_TRACKS_SENSOR;
use serde::{Deserialize, Serialize};

use crate::Shutdown;
use crate::config::{positive_s, read_toml, resolve};
use crate::error::NodeError;
use crate::keyexpr;
use crate::net::NetConfig;
use crate::pack::DEFAULT_QUEUE_CAPACITY;
use crate::queue::DropOldest;
use crate::wire::{
    PackKey, Payload, Rejection, RejectionCounts, VehicleEstimate, Verifier, VerifyConfig, seal,
};

/// Default latest a pack's batch arrives behind the vehicle's own frames of the same instant,
/// s: the pack's reorder window ([`crate::pack::DEFAULT_PACK_REORDER_WINDOW_S`]) plus 0.3 s
/// for the network, the pack's processing and the spread of sensor latencies.
pub const DEFAULT_ROAD_LATENCY_S: f64 = crate::pack::DEFAULT_PACK_REORDER_WINDOW_S + 0.3;

/// Widens the localizer's reorder window to `road_latency_s` when it is shorter (a road frame
/// older than the window would be dropped as late); returns whether it did.
pub fn widen_for_road(cfg: &mut LocalizerConfig, road_latency_s: f64) -> bool {
    if cfg.filter.reorder_window_s < road_latency_s {
        cfg.filter.reorder_window_s = road_latency_s;
        return true;
    }
    false
}

/// The road-track source of a pack's batches, `road_tracks/<pack_id>`: the localizer matches
/// itself among each pack's tracks apart (one self-matcher per source), so two packs' batches
/// interleaved where their stretches overlap neither reset each other's hysteresis nor mix
/// their track ids.
pub fn road_tracks_source(pack_id: &str) -> SensorId {
    SensorId::new(format!("{ROAD_TRACKS_SENSOR}/{pack_id}"))
}

/// The region's ENU origin (`[origin]`): every pack and vehicle of a region works in the one
/// local tangent plane about it, the one the packs' tracks are in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OriginConfig {
    /// Latitude, degrees (WGS84).
    pub lat_deg: f64,
    /// Longitude, degrees (WGS84).
    pub lon_deg: f64,
    /// Ellipsoidal height, m.
    #[serde(default)]
    pub height_m: f64,
}

/// A vehicle node's configuration (`infraloc node vehicle --config VEHICLE-NODE.toml`; every key
/// in `examples/config/vehicle-node.toml`). Paths are relative to the file.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleNodeConfig {
    /// The vehicle id (one key chunk).
    pub vehicle_id: String,
    /// The region of its sensors and estimate keys.
    pub region: String,
    /// The regions whose packs it listens to (default: `[region]`).
    #[serde(default)]
    pub track_regions: Vec<String>,
    /// Its own sensors (ids published at `infraloc/<region>/sensors/<id>`).
    pub sensors: Vec<String>,
    /// The localizer configuration (`examples/config/passive.toml`); its `[road_tracks]`
    /// section sets the self-match and fusion (its defaults when absent).
    pub localizer: PathBuf,
    /// The sign database (.gpkg, .geojson or .csv).
    pub signs: PathBuf,
    /// `infraloc` (default) or `thesis`.
    #[serde(default)]
    pub method: Method,
    /// The region's ENU origin.
    pub origin: OriginConfig,
    /// The pack keys it trusts (a trust store file, `infraloc_wire`'s format).
    pub trust: PathBuf,
    /// The vehicle's own signing key (its estimates are signed too).
    pub key: PathBuf,
    /// Latest a pack's batch arrives behind the vehicle's own frames of its instant, s: the
    /// localizer's `filter.reorder_window_s` is widened to it when shorter (estimates come out
    /// that much later; a later batch is dropped as late, counted).
    #[serde(default = "default_road_latency")]
    pub road_latency_s: f64,
    /// Freshness limits of the packs' batches (`[verify]`: `max_age_s`, `max_future_s`, by the
    /// vehicle's clock; `infraloc_wire`'s defaults when absent).
    #[serde(default)]
    pub verify: VerifyConfig,
    /// Receive queue capacity, messages (drop-oldest beyond, counted).
    #[serde(default = "default_queue")]
    pub queue_capacity: usize,
    /// Endpoints.
    pub net: NetConfig,
}

fn default_road_latency() -> f64 {
    DEFAULT_ROAD_LATENCY_S
}
fn default_queue() -> usize {
    DEFAULT_QUEUE_CAPACITY
}

impl VehicleNodeConfig {
    /// Reads and checks the file.
    pub fn load(path: &Path) -> Result<Self, NodeError> {
        let mut c: VehicleNodeConfig = read_toml(path)?;
        let chunk = |what: &str, v: &str| {
            keyexpr::check_chunk(what, v).map_err(|e| NodeError::config(path, e.to_string()))
        };
        chunk("`vehicle_id`", &c.vehicle_id)?;
        chunk("`region`", &c.region)?;
        if c.track_regions.is_empty() {
            c.track_regions.push(c.region.clone());
        }
        for r in &c.track_regions {
            chunk("`track_regions`", r)?;
        }
        if c.sensors.is_empty() {
            return Err(NodeError::config(
                path,
                "`sensors` is empty: name the vehicle's own sensors",
            ));
        }
        for s in &c.sensors {
            chunk("`sensors`", s)?;
        }
        positive_s(path, "road_latency_s", c.road_latency_s)?;
        if c.queue_capacity == 0 {
            return Err(NodeError::config(path, "`queue_capacity` must be at least 1"));
        }
        c.verify.check().map_err(|e| NodeError::config(path, format!("[verify]: {e}")))?;
        Geodetic::from_degrees(c.origin.lat_deg, c.origin.lon_deg, c.origin.height_m)
            .map_err(|e| NodeError::config(path, format!("[origin]: {e}")))?;
        c.net.validate().map_err(|e| NodeError::config(path, e.to_string()))?;
        c.localizer = resolve(path, &c.localizer);
        c.signs = resolve(path, &c.signs);
        c.trust = resolve(path, &c.trust);
        c.key = resolve(path, &c.key);
        Ok(c)
    }
}

/// What a vehicle node counted (the localizer's own counts in [`VehicleRunner::localizer_stats`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct VehicleStats {
    /// Own sensor frames received and decoded.
    pub frames: u64,
    /// Own sensor samples that did not decode: dropped.
    pub bad_frames: u64,
    /// Batches accepted (verified) and given to the localizer.
    pub batches_accepted: u64,
    /// Batches received before the vehicle's first own frame (no clock to judge them): dropped.
    pub batches_before_clock: u64,
    /// Verified messages that were not a track batch: dropped.
    pub batches_not_tracks: u64,
    /// The verifier's counts: accepted, and rejected by reason.
    pub verify: RejectionCounts,
    /// Messages dropped by a full receive queue.
    pub queue_dropped: u64,
    /// Estimates published.
    pub estimates: u64,
    /// Estimates the envelope refused (e.g. a key of another vehicle): not published, counted.
    pub unsealable: u64,
}

/// The vehicle's processing, without the network.
pub struct VehicleRunner {
    loc: Localizer,
    verifier: Verifier,
    vehicle_id: String,
    newest: Option<Timestamp>,
    stats: VehicleStats,
}

impl VehicleRunner {
    /// A runner: the localizer (`cfg` about `ltp` with `map`, validated here) and the verifier.
    pub fn new(
        vehicle_id: &str,
        cfg: LocalizerConfig,
        map: SignMap,
        ltp: &LocalTangentPlane,
        method: Method,
        verifier: Verifier,
    ) -> Result<Self, NodeError> {
        keyexpr::check_chunk("a vehicle id", vehicle_id)?;
        Ok(VehicleRunner {
            loc: Localizer::new(cfg, map, ltp, method)?,
            verifier,
            vehicle_id: vehicle_id.to_string(),
            newest: None,
            stats: VehicleStats::default(),
        })
    }

    /// The vehicle's clock: the newest stamp of its own sensors.
    pub fn now(&self) -> Option<Timestamp> {
        self.newest
    }

    /// The node's counts.
    pub fn stats(&self) -> &VehicleStats {
        &self.stats
    }

    /// The localizer's counts (road frames fused, gated, late ...).
    pub fn localizer_stats(&self) -> &LocalizerStats {
        self.loc.stats()
    }

    /// How it matched itself among each pack's tracks (by source, [`road_tracks_source`]).
    pub fn self_matchers(
        &self,
    ) -> &std::collections::BTreeMap<SensorId, infraloc_core::passive::road::SelfMatcher> {
        self.loc.self_matchers()
    }

    /// Counts a sample of its own sensors that did not decode.
    pub fn record_bad_frame(&mut self) {
        self.stats.bad_frames += 1;
    }

    /// One of its own sensor frames; returns the estimates that became due.
    pub fn push_sensor(&mut self, frame: SensorFrame) -> Vec<PoseEstimate> {
        self.stats.frames += 1;
        self.newest = Some(self.newest.map_or(frame.stamp, |n| n.max(frame.stamp)));
        let out = self.loc.push(frame);
        self.log_events();
        out
    }

    /// A message from a pack's track key: verified at the vehicle's clock, then fused (through
    /// the localizer's reorder window and self-match) if it is a trusted, fresh batch. A
    /// rejection is counted and returned, never an error.
    pub fn push_tracks(&mut self, bytes: &[u8]) -> Result<Vec<PoseEstimate>, Rejection> {
        let Some(now) = self.newest else {
            self.stats.batches_before_clock += 1;
            return Ok(Vec::new());
        };
        let opened = match self.verifier.open(bytes, now) {
            Ok(o) => o,
            Err(r) => {
                self.stats.verify = *self.verifier.counts();
                return Err(r);
            }
        };
        let Payload::Tracks(batch) = opened.payload else {
            self.stats.batches_not_tracks += 1;
            return Ok(Vec::new());
        };
        self.stats.verify = *self.verifier.counts();
        self.stats.batches_accepted += 1;
        let frame = SensorFrame {
            stamp: batch.stamp,
            sensor: road_tracks_source(&batch.pack_id),
            data: FrameData::RoadTracks(batch.tracks.iter().map(|t| t.to_road_track()).collect()),
        };
        let out = self.loc.push(frame);
        self.log_events();
        Ok(out)
    }

    /// Processes everything the localizer still holds (end of the stream).
    pub fn finish(&mut self) -> Vec<PoseEstimate> {
        let out = self.loc.finish();
        self.log_events();
        out
    }

    /// The message of an estimate.
    pub fn message(&self, e: &PoseEstimate) -> VehicleEstimate {
        let m = &e.state.mean;
        let c = &e.state.cov;
        VehicleEstimate {
            vehicle_id: self.vehicle_id.clone(),
            stamp: e.stamp,
            x_m: m[X],
            y_m: m[Y],
            yaw_rad: infraloc_core::angle::wrap_angle(m[PSI]),
            cov_xy: [[c[(X, X)], c[(X, Y)]], [c[(Y, X)], c[(Y, Y)]]],
            status: e.status.name().to_string(),
            hpl_m: e.hpl_m,
        }
    }

    fn log_events(&mut self) {
        for e in self.loc.take_events() {
            tracing::warn!("vehicle {}: {e}", self.vehicle_id);
        }
    }
}

/// Loads a vehicle node from its configuration: the localizer (with `[road_tracks]` defaults
/// when the file has none), the sign map, the trust store and its key.
pub fn load(cfg: &VehicleNodeConfig) -> Result<(VehicleRunner, PackKey), NodeError> {
    let text = std::fs::read_to_string(&cfg.localizer)
        .map_err(|source| NodeError::Read { path: cfg.localizer.clone(), source })?;
    let mut lc = infraloc_core::config::load::<LocalizerConfig>(&text)
        .map_err(|e| NodeError::config(&cfg.localizer, e.to_string()))?;
    if lc.road_tracks.is_none() {
        lc.road_tracks = Some(RoadTrackConfig::default());
    }
    if widen_for_road(&mut lc, cfg.road_latency_s) {
        tracing::info!(
            "{}: filter.reorder_window_s widened to road_latency_s = {} s",
            cfg.localizer.display(),
            cfg.road_latency_s
        );
    }
    let origin =
        Geodetic::from_degrees(cfg.origin.lat_deg, cfg.origin.lon_deg, cfg.origin.height_m)?;
    let ltp = LocalTangentPlane::new(origin);
    let db = infraloc_io::signs::SignDatabase::from_path(&cfg.signs)?;
    let landmarks = db
        .records()
        .iter()
        .map(|r| infraloc_io::signs::landmark_from_record(r, &ltp))
        .collect::<Result<Vec<_>, _>>()?;
    let map = SignMap::new(landmarks)
        .map_err(|id| NodeError::config(&cfg.signs, format!("duplicate sign id {id}")))?;
    let trust = crate::wire::load_trust(&cfg.trust)?;
    let verifier = Verifier::new(trust, cfg.verify);
    let runner = VehicleRunner::new(&cfg.vehicle_id, lc, map, &ltp, cfg.method, verifier)?;
    let key = crate::wire::load_key(&cfg.key)?;
    if key.pack_id() != cfg.vehicle_id {
        return Err(NodeError::config(
            &cfg.key,
            format!(
                "the key signs for `{}`, but the vehicle is `{}`",
                key.pack_id(),
                cfg.vehicle_id
            ),
        ));
    }
    Ok((runner, key))
}

/// Which subscription a received sample came from.
enum Incoming {
    Sensor(Vec<u8>),
    Tracks(Vec<u8>),
}

/// The keys a vehicle node uses.
#[derive(Debug, Clone)]
pub struct VehicleKeys {
    /// Its own sensors' keys.
    pub sensors: Vec<String>,
    /// The packs' track keys (one wildcard per region).
    pub tracks: Vec<String>,
    /// Where it publishes its estimate.
    pub estimate: String,
}

impl VehicleKeys {
    /// The keys of a configuration.
    pub fn of(cfg: &VehicleNodeConfig) -> Result<Self, NodeError> {
        Ok(VehicleKeys {
            sensors: cfg
                .sensors
                .iter()
                .map(|s| keyexpr::sensor_key(&cfg.region, s))
                .collect::<Result<_, _>>()?,
            tracks: cfg
                .track_regions
                .iter()
                .map(|r| keyexpr::all_tracks_key(r))
                .collect::<Result<_, _>>()?,
            estimate: keyexpr::estimate_key(&cfg.region, &cfg.vehicle_id)?,
        })
    }
}

/// Runs a vehicle node on `session` until `shutdown` fires, handing each estimate to `sink` as
/// it publishes it; returns its counts and the localizer's.
pub async fn run<F: FnMut(&PoseEstimate) + Send>(
    session: &zenoh::Session,
    mut runner: VehicleRunner,
    key: PackKey,
    keys: &VehicleKeys,
    queue_capacity: usize,
    shutdown: Shutdown,
    mut sink: F,
) -> Result<(VehicleStats, LocalizerStats), NodeError> {
    let queue: Arc<DropOldest<Incoming>> = Arc::new(DropOldest::new(queue_capacity)?);
    let mut subscribers = Vec::new();
    for k in &keys.sensors {
        let q = queue.clone();
        let sub = session
            .declare_subscriber(k.as_str())
            .callback(move |s| q.push(Incoming::Sensor(s.payload().to_bytes().into_owned())))
            .await?;
        subscribers.push(sub);
    }
    for k in &keys.tracks {
        let q = queue.clone();
        let sub = session
            .declare_subscriber(k.as_str())
            .callback(move |s| q.push(Incoming::Tracks(s.payload().to_bytes().into_owned())))
            .await?;
        subscribers.push(sub);
    }
    let publisher = session.declare_publisher(keys.estimate.as_str()).await?;
    let mut seq = crate::wire::sequence_from_now();
    loop {
        let item = tokio::select! {
            i = queue.pop() => i,
            _ = shutdown.wait() => break,
        };
        let estimates = match item {
            Incoming::Sensor(b) => match crate::codec::decode(&b) {
                Ok(f) => runner.push_sensor(f),
                Err(e) => {
                    runner.record_bad_frame();
                    tracing::warn!("vehicle {}: dropped a sensor sample: {e}", runner.vehicle_id);
                    continue;
                }
            },
            Incoming::Tracks(b) => match runner.push_tracks(&b) {
                Ok(e) => e,
                Err(r) => {
                    tracing::debug!(
                        "vehicle {}: rejected a track message: {r:?}",
                        runner.vehicle_id
                    );
                    continue;
                }
            },
        };
        publish(&mut runner, &publisher, &key, &mut seq, &mut sink, estimates).await?;
    }
    // The end of the stream: what the localizer still holds.
    let last = runner.finish();
    publish(&mut runner, &publisher, &key, &mut seq, &mut sink, last).await?;
    runner.stats.queue_dropped = queue.dropped();
    Ok((runner.stats.clone(), runner.loc.stats().clone()))
}

/// Hands each estimate to `sink`, seals and publishes it.
async fn publish<F: FnMut(&PoseEstimate)>(
    runner: &mut VehicleRunner,
    publisher: &zenoh::pubsub::Publisher<'_>,
    key: &PackKey,
    seq: &mut crate::wire::Sequence,
    sink: &mut F,
    estimates: Vec<PoseEstimate>,
) -> Result<(), NodeError> {
    for e in estimates {
        sink(&e);
        let msg = runner.message(&e);
        let sent = runner.now().unwrap_or(e.stamp);
        match seal(&Payload::Vehicle(msg), key, seq.next_seq(), sent) {
            Ok(m) => {
                publisher.put(m).await?;
                runner.stats.estimates += 1;
            }
            Err(err) => {
                runner.stats.unsealable += 1;
                tracing::warn!(
                    "vehicle {}: an estimate was not published: {err}",
                    runner.vehicle_id
                );
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_example_config_loads_with_its_documented_values() {
        let p =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/config/vehicle-node.toml");
        let c = VehicleNodeConfig::load(&p).unwrap();
        assert_eq!(c.track_regions, vec!["local".to_string()]);
        assert_eq!(c.road_latency_s, DEFAULT_ROAD_LATENCY_S);
        assert_eq!(c.verify, VerifyConfig::default());
        let k = VehicleKeys::of(&c).unwrap();
        assert_eq!(k.estimate, "infraloc/local/vehicle/ego/estimate");
        assert_eq!(k.tracks, vec!["infraloc/local/*/tracks".to_string()]);
        assert_eq!(k.sensors.len(), 4);
    }

    #[test]
    fn widening_only_ever_widens() {
        let mut c = LocalizerConfig::example();
        c.filter.reorder_window_s = 0.2;
        assert!(widen_for_road(&mut c, 0.8));
        assert_eq!(c.filter.reorder_window_s, 0.8);
        assert!(!widen_for_road(&mut c, 0.5));
        assert_eq!(c.filter.reorder_window_s, 0.8);
    }
}

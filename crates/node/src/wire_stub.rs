//! TEMPORARY stand-in for `infraloc_wire` (branch s6-wire), written against the API in
//! wire-api.md so the nodes build and test before that crate is merged. No cryptography:
//! replaced by the real crate on merge.
#![allow(missing_docs, dead_code)]

use std::collections::BTreeMap;
use std::path::Path;

use infraloc_core::frames::{Point2, Vector2F};
use infraloc_core::linalg::Matrix;
use infraloc_core::stream::{RoadTrack, TrackStatus};
use infraloc_core::time::Timestamp;
use serde::{Deserialize, Serialize};

pub const SCHEMA_VERSION: u16 = 1;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WireTrack {
    pub track_id: u64,
    pub class: String,
    pub status: TrackStatus,
    pub position: [f64; 2],
    pub velocity: [f64; 2],
    pub cov: [[f64; 4]; 4],
    pub announced_id: Option<String>,
}
impl From<&RoadTrack> for WireTrack {
    fn from(t: &RoadTrack) -> Self {
        let mut cov = [[0.0; 4]; 4];
        for (i, row) in cov.iter_mut().enumerate() {
            for (j, c) in row.iter_mut().enumerate() {
                *c = t.cov[(i, j)];
            }
        }
        WireTrack {
            track_id: t.track_id,
            class: t.class.clone(),
            status: t.status,
            position: [t.position.x(), t.position.y()],
            velocity: [t.velocity.x(), t.velocity.y()],
            cov,
            announced_id: t.announced_id.clone(),
        }
    }
}
impl WireTrack {
    pub fn to_road_track(&self) -> RoadTrack {
        let mut cov = Matrix::<4, 4>::zeros();
        for i in 0..4 {
            for j in 0..4 {
                cov[(i, j)] = self.cov[i][j];
            }
        }
        RoadTrack {
            track_id: self.track_id,
            class: self.class.clone(),
            status: self.status,
            position: Point2::new(self.position[0], self.position[1]),
            velocity: Vector2F::new(self.velocity[0], self.velocity[1]),
            cov,
            announced_id: self.announced_id.clone(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrackBatch {
    pub pack_id: String,
    pub region: String,
    #[serde(with = "ts")]
    pub stamp: Timestamp,
    pub tracks: Vec<WireTrack>,
}
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VehicleEstimate {
    pub vehicle_id: String,
    #[serde(with = "ts")]
    pub stamp: Timestamp,
    pub x_m: f64,
    pub y_m: f64,
    pub yaw_rad: f64,
    pub cov_xy: [[f64; 2]; 2],
    pub status: String,
    pub hpl_m: f64,
}
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Payload {
    Tracks(TrackBatch),
    Vehicle(VehicleEstimate),
}
mod ts {
    use infraloc_core::time::Timestamp;
    pub fn serialize<S: serde::Serializer>(t: &Timestamp, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_i64(t.as_nanos())
    }
    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Timestamp, D::Error> {
        <i64 as serde::Deserialize>::deserialize(d).map(Timestamp::from_nanos)
    }
}

#[derive(Debug, Clone)]
pub struct PackKey {
    id: String,
    pack: String,
}
#[derive(Debug, Clone)]
pub struct PublicKeyEntry {
    pub key_id: String,
    pub pack_id: String,
}
#[derive(Debug)]
pub struct WireError(pub String);
impl std::fmt::Display for WireError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for WireError {}
#[derive(Debug, Clone)]
pub struct Sequence {
    next: u64,
}
impl Sequence {
    pub fn starting_at(start: Timestamp) -> Self {
        Sequence { next: u64::try_from(start.as_nanos()).unwrap_or(0) }
    }
    pub fn next_seq(&mut self) -> u64 {
        let n = self.next;
        self.next = self.next.saturating_add(1);
        n
    }
}
impl Payload {
    pub fn publisher_id(&self) -> &str {
        match self {
            Payload::Tracks(b) => &b.pack_id,
            Payload::Vehicle(v) => &v.vehicle_id,
        }
    }
}
impl PackKey {
    pub fn from_seed(pack_id: impl Into<String>, seed: [u8; 32]) -> Result<Self, WireError> {
        Ok(PackKey {
            id: format!("{:02x}{:02x}{:02x}{:02x}", seed[0], seed[1], seed[2], seed[3]),
            pack: pack_id.into(),
        })
    }
    pub fn pack_id(&self) -> &str {
        &self.pack
    }
    pub fn key_id(&self) -> String {
        self.id.clone()
    }
    pub fn public(&self) -> PublicKeyEntry {
        PublicKeyEntry { key_id: self.id.clone(), pack_id: self.pack.clone() }
    }
    pub fn load(path: &Path) -> Result<Self, WireError> {
        let t = std::fs::read_to_string(path).map_err(|e| WireError(e.to_string()))?;
        let (id, pack) = t.trim().split_once(' ').ok_or(WireError("bad key".into()))?;
        Ok(PackKey { id: id.into(), pack: pack.into() })
    }
}

#[derive(Serialize, Deserialize)]
struct Envelope {
    key_id: String,
    seq: u64,
    sent: i64,
    payload: Payload,
}
pub fn seal(
    payload: &Payload,
    key: &PackKey,
    seq: u64,
    sent: Timestamp,
) -> Result<Vec<u8>, WireError> {
    if payload.publisher_id() != key.pack {
        return Err(WireError("identity mismatch".into()));
    }
    serde_json::to_vec(&Envelope {
        key_id: key.id.clone(),
        seq,
        sent: sent.as_nanos(),
        payload: payload.clone(),
    })
    .map_err(|e| WireError(e.to_string()))
}

#[derive(Debug, Clone, Default)]
pub struct TrustStore {
    keys: BTreeMap<String, PublicKeyEntry>,
}
impl TrustStore {
    pub fn new() -> Self {
        Self::default()
    }
    pub fn insert(&mut self, e: PublicKeyEntry) -> Result<(), WireError> {
        self.keys.insert(e.key_id.clone(), e);
        Ok(())
    }
    pub fn load(path: &Path) -> Result<Self, WireError> {
        let t = std::fs::read_to_string(path).map_err(|e| WireError(e.to_string()))?;
        let mut s = Self::new();
        for l in t.lines().filter(|l| !l.trim().is_empty()) {
            let (id, pack) = l.trim().split_once(' ').ok_or(WireError("bad".into()))?;
            s.insert(PublicKeyEntry { key_id: id.into(), pack_id: pack.into() })?;
        }
        Ok(s)
    }
}
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VerifyConfig {
    pub max_age_s: f64,
    pub max_future_s: f64,
}
impl Default for VerifyConfig {
    fn default() -> Self {
        VerifyConfig { max_age_s: 0.5, max_future_s: 0.1 }
    }
}
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct RejectionCounts {
    pub accepted: u64,
    pub malformed: u64,
    pub unknown_version: u64,
    pub unknown_key: u64,
    pub bad_signature: u64,
    pub replayed: u64,
    pub stale: u64,
    pub from_future: u64,
    pub identity_mismatch: u64,
}
#[derive(Debug, Clone, PartialEq)]
pub enum Rejection {
    Malformed(String),
    UnknownVersion(u16),
    UnknownKey(String),
    BadSignature,
    Replayed { seq: u64 },
    Stale { age_s: f64 },
    FromFuture { ahead_s: f64 },
    IdentityMismatch { key_id: String, trusted: String, claimed: String },
}
pub struct Opened {
    pub key_id: String,
    pub seq: u64,
    pub sent: Timestamp,
    pub payload: Payload,
}
pub struct Verifier {
    trust: TrustStore,
    config: VerifyConfig,
    last: BTreeMap<String, u64>,
    counts: RejectionCounts,
}
impl Verifier {
    pub fn new(trust: TrustStore, config: VerifyConfig) -> Self {
        Verifier { trust, config, last: BTreeMap::new(), counts: RejectionCounts::default() }
    }
    pub fn open(&mut self, bytes: &[u8], now: Timestamp) -> Result<Opened, Rejection> {
        let r = self.open_inner(bytes, now);
        let c = &mut self.counts;
        match &r {
            Ok(_) => c.accepted += 1,
            Err(Rejection::Malformed(_)) => c.malformed += 1,
            Err(Rejection::UnknownVersion(_)) => c.unknown_version += 1,
            Err(Rejection::UnknownKey(_)) => c.unknown_key += 1,
            Err(Rejection::BadSignature) => c.bad_signature += 1,
            Err(Rejection::Replayed { .. }) => c.replayed += 1,
            Err(Rejection::Stale { .. }) => c.stale += 1,
            Err(Rejection::FromFuture { .. }) => c.from_future += 1,
            Err(Rejection::IdentityMismatch { .. }) => c.identity_mismatch += 1,
        }
        r
    }
    fn open_inner(&mut self, bytes: &[u8], now: Timestamp) -> Result<Opened, Rejection> {
        let e: Envelope =
            serde_json::from_slice(bytes).map_err(|e| Rejection::Malformed(e.to_string()))?;
        let Some(entry) = self.trust.keys.get(&e.key_id) else {
            return Err(Rejection::UnknownKey(e.key_id));
        };
        if entry.pack_id != e.payload.publisher_id() {
            return Err(Rejection::IdentityMismatch {
                key_id: e.key_id.clone(),
                trusted: entry.pack_id.clone(),
                claimed: e.payload.publisher_id().into(),
            });
        }
        if let Some(&l) = self.last.get(&e.key_id)
            && e.seq <= l
        {
            return Err(Rejection::Replayed { seq: e.seq });
        }
        let sent = Timestamp::from_nanos(e.sent);
        let age_s = now.secs_since(sent);
        if age_s > self.config.max_age_s {
            return Err(Rejection::Stale { age_s });
        }
        if -age_s > self.config.max_future_s {
            return Err(Rejection::FromFuture { ahead_s: -age_s });
        }
        self.last.insert(e.key_id.clone(), e.seq);
        Ok(Opened { key_id: e.key_id, seq: e.seq, sent, payload: e.payload })
    }
    pub fn counts(&self) -> &RejectionCounts {
        &self.counts
    }
}

//! Shared fixtures: keys from fixed seeds, valid payloads.

#![allow(dead_code)]

use infraloc_core::stream::TrackStatus;
use infraloc_core::time::Timestamp;
use infraloc_wire::{
    PackKey, Payload, TrackBatch, TrustStore, VehicleEstimate, Verifier, VerifyConfig, WireTrack,
};

/// A receiver's clock for the tests: some time in 2026, ns.
pub const NOW_NS: i64 = 1_781_000_000_000_000_000;

pub fn now() -> Timestamp {
    Timestamp::from_nanos(NOW_NS)
}

pub fn pack_key() -> PackKey {
    PackKey::from_seed("mssp-01", [1; 32]).unwrap()
}

pub fn vehicle_key() -> PackKey {
    PackKey::from_seed("veh-1", [11; 32]).unwrap()
}

/// A key the receivers do not trust.
pub fn rogue_key(pack_id: &str) -> PackKey {
    PackKey::from_seed(pack_id, [99; 32]).unwrap()
}

pub fn verifier() -> Verifier {
    let mut trust = TrustStore::new();
    trust.insert(pack_key().public()).unwrap();
    trust.insert(vehicle_key().public()).unwrap();
    Verifier::new(trust, VerifyConfig::default())
}

pub fn cov4(s: f64) -> [[f64; 4]; 4] {
    let mut c = [[0.0; 4]; 4];
    for (i, row) in c.iter_mut().enumerate() {
        row[i] = s * (1.0 + i as f64);
    }
    c[0][1] = 0.1 * s;
    c[1][0] = 0.1 * s;
    c
}

pub fn track(id: u64) -> WireTrack {
    WireTrack {
        track_id: id,
        class: "car".into(),
        status: TrackStatus::Confirmed,
        position_m: [10.0 + id as f64, -2.5],
        velocity_mps: [13.4, 0.2],
        cov: cov4(0.3),
        announced_id: (id % 2 == 0).then(|| format!("veh-{id}")),
    }
}

pub fn batch(n: u64) -> Payload {
    Payload::Tracks(TrackBatch {
        pack_id: "mssp-01".into(),
        region: "a9-north".into(),
        stamp: now(),
        tracks: (0..n).map(track).collect(),
    })
}

pub fn estimate() -> Payload {
    Payload::Vehicle(VehicleEstimate {
        vehicle_id: "veh-1".into(),
        stamp: now(),
        x_m: 105.25,
        y_m: -3.75,
        yaw_rad: 0.05,
        cov_xy: [[0.04, 0.01], [0.01, 0.09]],
        status: "tracking".into(),
        hpl_m: 1.2,
    })
}

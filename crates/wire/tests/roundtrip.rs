//! Property tests: seal -> open returns every field exactly, for any valid payload, sequence
//! number and send stamp within the freshness limits.

mod common;

use common::*;
use infraloc_core::stream::TrackStatus;
use infraloc_core::time::Timestamp;
use infraloc_wire::schema::VEHICLE_STATUSES;
use infraloc_wire::{Payload, TrackBatch, VehicleEstimate, VerifyConfig, WireTrack, seal};
use proptest::prelude::*;

fn id() -> impl Strategy<Value = String> {
    "[A-Za-z0-9_.-]{1,64}"
}

fn coordinate() -> impl Strategy<Value = f64> {
    -1.0e6..1.0e6f64
}

/// A symmetric positive definite N x N matrix, `L L^T` (exactly symmetric: the products of
/// `[i][j]` and `[j][i]` are the same, summed in the same order).
fn spd<const N: usize>() -> impl Strategy<Value = [[f64; N]; N]> {
    (prop::collection::vec(0.01..10.0f64, N), prop::collection::vec(-1.0..1.0f64, N * N)).prop_map(
        |(diag, off)| {
            let mut l = [[0.0; N]; N];
            for r in 0..N {
                l[r][r] = diag[r];
                for c in 0..r {
                    l[r][c] = off[r * N + c];
                }
            }
            let mut m = [[0.0; N]; N];
            for r in 0..N {
                for c in 0..N {
                    m[r][c] = (0..N).map(|k| l[r][k] * l[c][k]).sum();
                }
            }
            m
        },
    )
}

fn wire_track() -> impl Strategy<Value = WireTrack> {
    (
        any::<u64>(),
        "[a-z][a-z _-]{0,31}",
        prop_oneof![
            Just(TrackStatus::Tentative),
            Just(TrackStatus::Confirmed),
            Just(TrackStatus::Coasting)
        ],
        [coordinate(), coordinate()],
        [-100.0..100.0f64, -100.0..100.0f64],
        spd::<4>(),
        prop::option::of(id()),
    )
        .prop_map(|(track_id, class, status, position_m, velocity_mps, cov, announced_id)| {
            WireTrack { track_id, class, status, position_m, velocity_mps, cov, announced_id }
        })
}

fn stamp() -> impl Strategy<Value = Timestamp> {
    any::<i64>().prop_map(Timestamp::from_nanos)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn a_track_batch_round_trips(
        region in id(),
        stamp in stamp(),
        tracks in prop::collection::vec(wire_track(), 0..12),
        seq in any::<u64>(),
        age_ns in -100_000_000i64..500_000_000,
    ) {
        let key = pack_key();
        let payload = Payload::Tracks(TrackBatch {
            pack_id: key.pack_id().to_owned(), region, stamp, tracks,
        });
        let sent = Timestamp::from_nanos(NOW_NS - age_ns);
        let bytes = seal(&payload, &key, seq, sent).unwrap();
        let opened = verifier().open(&bytes, now()).unwrap();
        prop_assert_eq!(opened.payload, payload);
        prop_assert_eq!(opened.seq, seq);
        prop_assert_eq!(opened.sent, sent);
        prop_assert_eq!(opened.key_id, key.key_id());
    }

    #[test]
    fn a_vehicle_estimate_round_trips(
        stamp in stamp(),
        x_m in coordinate(),
        y_m in coordinate(),
        yaw_rad in -std::f64::consts::PI..=std::f64::consts::PI,
        cov_xy in spd::<2>(),
        status in 0..VEHICLE_STATUSES.len(),
        hpl_m in 0.0..1.0e3f64,
        seq in any::<u64>(),
    ) {
        let key = vehicle_key();
        let payload = Payload::Vehicle(VehicleEstimate {
            vehicle_id: key.pack_id().to_owned(), stamp, x_m, y_m, yaw_rad, cov_xy,
            status: VEHICLE_STATUSES[status].name().to_owned(), hpl_m,
        });
        let bytes = seal(&payload, &key, seq, now()).unwrap();
        let opened = verifier().open(&bytes, now()).unwrap();
        prop_assert_eq!(opened.payload, payload);
        prop_assert_eq!(opened.seq, seq);
    }

    #[test]
    fn the_road_track_conversion_round_trips(t in wire_track()) {
        prop_assert_eq!(WireTrack::from(&t.to_road_track()), t);
    }

    #[test]
    fn the_freshness_limits_are_exact(age_ms in -1_000i64..2_000) {
        let config = VerifyConfig::default();
        let mut trust = infraloc_wire::TrustStore::new();
        trust.insert(pack_key().public()).unwrap();
        let mut v = infraloc_wire::Verifier::new(trust, config);
        let sent = Timestamp::from_nanos(NOW_NS - age_ms * 1_000_000);
        let bytes = seal(&batch(1), &pack_key(), 1, sent).unwrap();
        let age_s = age_ms as f64 / 1e3;
        let fresh = age_s <= config.max_age_s && -age_s <= config.max_future_s;
        prop_assert_eq!(v.open(&bytes, now()).is_ok(), fresh);
    }
}

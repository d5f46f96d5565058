//! The verifier's outcomes, one threat or fault at a time: each rejected for its reason and
//! counted, and none moving the replay window.

mod common;

use common::*;
use infraloc_core::time::{Duration, Timestamp};
use infraloc_wire::envelope::{MAX_MESSAGE_BYTES, seal_encoded};
use infraloc_wire::schema::{MAX_CLASS_BYTES, MAX_ID_BYTES, MAX_TRACKS_PER_BATCH};
use infraloc_wire::{
    Payload, PayloadKind, Rejection, SCHEMA_VERSION, Sequence, TrackBatch, TrustStore, Verifier,
    VerifyConfig, WireTrack, seal,
};

fn secs(s: f64) -> Duration {
    Duration::from_secs_f64(s)
}

#[test]
fn a_trusted_fresh_message_opens_with_every_field() {
    let mut v = verifier();
    for (payload, key) in [(batch(5), pack_key()), (estimate(), vehicle_key())] {
        let sent = now() - secs(0.01);
        let bytes = seal(&payload, &key, 77, sent).unwrap();
        let opened = v.open(&bytes, now()).unwrap();
        assert_eq!(opened.payload, payload);
        assert_eq!(opened.seq, 77);
        assert_eq!(opened.sent, sent);
        assert_eq!(opened.key_id, key.key_id());
    }
    assert_eq!(v.counts().accepted, 2);
    assert_eq!(v.counts().rejected(), 0);
}

#[test]
fn an_untrusted_key_is_rejected_and_counted() {
    let mut v = verifier();
    let rogue = rogue_key("mssp-01");
    let bytes = seal(&batch(3), &rogue, 1, now()).unwrap();
    assert_eq!(v.open(&bytes, now()), Err(Rejection::UnknownKey(rogue.key_id())));
    assert_eq!(v.counts().unknown_key, 1);
}

#[test]
fn a_stolen_looking_key_id_fails_the_signature() {
    // The rogue signs with its own secret but names the trusted pack's key id.
    let mut v = verifier();
    let trusted_id = pack_key().key_id();
    let rogue = rogue_key("mssp-01");
    let mut bytes = seal(&batch(3), &rogue, 1, now()).unwrap();
    let k = usize::from(bytes[7]);
    assert_eq!(k, trusted_id.len());
    bytes[8..8 + k].copy_from_slice(trusted_id.as_bytes());
    assert_eq!(v.open(&bytes, now()), Err(Rejection::BadSignature));
    assert_eq!(v.counts().bad_signature, 1);
    // The genuine pack's next message (same sequence number) is still accepted.
    let genuine = seal(&batch(3), &pack_key(), 1, now()).unwrap();
    assert!(v.open(&genuine, now()).is_ok());
}

#[test]
fn any_flipped_bit_is_rejected() {
    let bytes = seal(&batch(2), &pack_key(), 5, now()).unwrap();
    let mut v = verifier();
    for i in 0..bytes.len() {
        for bit in [0, 3, 7] {
            let mut b = bytes.clone();
            b[i] ^= 1 << bit;
            assert!(v.open(&b, now()).is_err(), "byte {i} bit {bit} flipped and accepted");
        }
    }
    assert_eq!(v.counts().accepted, 0);
    // Nothing moved the window: the original still opens.
    assert!(v.open(&bytes, now()).is_ok());
}

#[test]
fn replayed_and_too_old_sequence_numbers_are_rejected_but_mild_reordering_is_not() {
    let mut v = verifier();
    let key = pack_key();
    let msg = |seq: u64| seal(&batch(1), &key, seq, now()).unwrap();
    assert!(v.open(&msg(1000), now()).is_ok());
    assert_eq!(v.open(&msg(1000), now()), Err(Rejection::Replayed { seq: 1000 }));
    assert!(v.open(&msg(1002), now()).is_ok());
    assert!(v.open(&msg(1001), now()).is_ok(), "one late message within the window");
    assert_eq!(v.open(&msg(1001), now()), Err(Rejection::Replayed { seq: 1001 }));
    assert!(v.open(&msg(5000), now()).is_ok());
    assert_eq!(v.open(&msg(1003), now()), Err(Rejection::Replayed { seq: 1003 }));
    assert_eq!(v.counts().replayed, 3);
    assert_eq!(v.counts().accepted, 4);
}

#[test]
fn replay_windows_are_per_key() {
    let mut v = verifier();
    assert!(v.open(&seal(&batch(1), &pack_key(), 9, now()).unwrap(), now()).is_ok());
    assert!(v.open(&seal(&estimate(), &vehicle_key(), 9, now()).unwrap(), now()).is_ok());
}

#[test]
fn a_restarted_publisher_is_accepted_at_once() {
    let mut v = verifier();
    let key = pack_key();
    let t0 = now() - secs(0.3);
    let mut seq = Sequence::starting_at(t0);
    for _ in 0..100 {
        assert!(v.open(&seal(&batch(1), &key, seq.next_seq(), now()).unwrap(), now()).is_ok());
    }
    // Killed and restarted 0.2 s later: a new counter from its clock.
    let mut seq = Sequence::starting_at(t0 + secs(0.2));
    assert!(v.open(&seal(&batch(1), &key, seq.next_seq(), now()).unwrap(), now()).is_ok());
}

#[test]
fn stale_and_future_messages_are_rejected_at_the_configured_limits() {
    let config = VerifyConfig { max_age_s: 0.5, max_future_s: 0.1 };
    let mut trust = TrustStore::new();
    trust.insert(pack_key().public()).unwrap();
    let mut v = Verifier::new(trust, config);
    let key = pack_key();
    let at = |seq: u64, sent: Timestamp| seal(&batch(1), &key, seq, sent).unwrap();
    assert!(v.open(&at(1, now() - secs(0.49)), now()).is_ok());
    assert!(v.open(&at(2, now() + secs(0.09)), now()).is_ok());
    match v.open(&at(3, now() - secs(0.51)), now()) {
        Err(Rejection::Stale { age_s }) => assert!((age_s - 0.51).abs() < 1e-9, "{age_s}"),
        other => panic!("{other:?}"),
    }
    match v.open(&at(4, now() + secs(0.11)), now()) {
        Err(Rejection::FromFuture { ahead_s }) => assert!((ahead_s - 0.11).abs() < 1e-9),
        other => panic!("{other:?}"),
    }
    // Extreme stamps: no overflow, a rejection.
    assert!(matches!(
        v.open(&at(5, Timestamp::from_nanos(i64::MIN)), Timestamp::from_nanos(i64::MAX)),
        Err(Rejection::Stale { .. })
    ));
    assert!(matches!(
        v.open(&at(6, Timestamp::from_nanos(i64::MAX)), Timestamp::from_nanos(i64::MIN)),
        Err(Rejection::FromFuture { .. })
    ));
    assert_eq!((v.counts().stale, v.counts().from_future), (2, 2));
    // A stale copy of an accepted number is not a reason to forget the number.
    assert_eq!(v.open(&at(1, now()), now()), Err(Rejection::Replayed { seq: 1 }));
}

#[test]
fn invalid_freshness_limits_fail_closed() {
    for config in [
        VerifyConfig { max_age_s: f64::NAN, max_future_s: 0.1 },
        VerifyConfig { max_age_s: 0.5, max_future_s: f64::NAN },
        VerifyConfig { max_age_s: -1.0, max_future_s: 0.1 },
    ] {
        assert!(config.check().is_err(), "{config:?}");
        let mut trust = TrustStore::new();
        trust.insert(pack_key().public()).unwrap();
        let mut v = Verifier::new(trust, config);
        let bytes = seal(&batch(1), &pack_key(), 1, now()).unwrap();
        assert!(v.open(&bytes, now()).is_err(), "{config:?} accepted a message");
    }
    assert!(VerifyConfig::default().check().is_ok());
}

#[test]
fn an_unknown_schema_version_is_rejected_and_counted() {
    let mut v = verifier();
    let mut bytes = seal(&batch(1), &pack_key(), 1, now()).unwrap();
    bytes[4..6].copy_from_slice(&(SCHEMA_VERSION + 1).to_le_bytes());
    assert_eq!(v.open(&bytes, now()), Err(Rejection::UnknownVersion(SCHEMA_VERSION + 1)));
    // Even a message that is only a magic and a version.
    let mut short = b"ILWM".to_vec();
    short.extend_from_slice(&7u16.to_le_bytes());
    assert_eq!(v.open(&short, now()), Err(Rejection::UnknownVersion(7)));
    assert_eq!(v.counts().unknown_version, 2);
}

#[test]
fn a_trusted_pack_posing_as_another_is_rejected() {
    let mut v = verifier();
    let key = pack_key();
    // `seal` refuses it on the sending side ...
    let mut posing = batch(1);
    if let Payload::Tracks(b) = &mut posing {
        b.pack_id = "mssp-02".into();
    }
    assert!(seal(&posing, &key, 1, now()).is_err());
    // ... and a sender that frames it by hand is rejected on the receiving side.
    let body = infraloc_wire::codec::encode_payload(&posing).unwrap();
    let bytes = seal_encoded(PayloadKind::Tracks, &body, &key, 1, now()).unwrap();
    assert!(matches!(
        v.open(&bytes, now()),
        Err(Rejection::IdentityMismatch { ref claimed, .. }) if claimed == "mssp-02"
    ));
    assert_eq!(v.counts().identity_mismatch, 1);
    // It moved no window.
    assert!(v.open(&seal(&batch(1), &key, 1, now()).unwrap(), now()).is_ok());
}

#[test]
fn a_signed_body_that_breaks_the_schema_is_malformed() {
    let mut v = verifier();
    let key = pack_key();
    let Payload::Tracks(mut one) = batch(0) else { unreachable!() };
    one.tracks.push(track(1)); // no announced id: the body ends with the covariance, then 0u32
    let good = infraloc_wire::codec::encode_payload(&Payload::Tracks(one)).unwrap();
    let mut nan = good.clone();
    // The 8 bytes before the optional id's count are the covariance's last term.
    let at = nan.len() - 4 - 8;
    nan[at..at + 8].copy_from_slice(&f64::NAN.to_le_bytes());
    for body in [good[..good.len() - 1].to_vec(), nan, vec![0, 1, 0, 0]] {
        let bytes = seal_encoded(PayloadKind::Tracks, &body, &key, 1, now()).unwrap();
        assert!(matches!(v.open(&bytes, now()), Err(Rejection::Malformed(_))));
    }
    // A vehicle payload announced as tracks.
    let est = infraloc_wire::codec::encode_payload(&estimate()).unwrap();
    let bytes = seal_encoded(PayloadKind::Tracks, &est, &vehicle_key(), 1, now()).unwrap();
    assert!(matches!(v.open(&bytes, now()), Err(Rejection::Malformed(_))));
    assert_eq!(v.counts().malformed, 4);
}

#[test]
fn the_sender_refuses_invalid_payloads_naming_the_field() {
    let key = pack_key();
    let cases: Vec<(Box<dyn Fn(&mut TrackBatch)>, &str)> = vec![
        (Box::new(|b| b.region = "a/b".into()), "region"),
        (Box::new(|b| b.tracks[1].position_m[0] = f64::INFINITY), "tracks[1].position_m"),
        (Box::new(|b| b.tracks[0].cov[2][2] = -1.0), "tracks[0].cov"),
        (Box::new(|b| b.tracks[0].cov[0][3] = 0.5), "tracks[0].cov"),
        (Box::new(|b| b.tracks[0].class = "x".repeat(MAX_CLASS_BYTES + 1)), "tracks[0].class"),
        (Box::new(|b| b.tracks[0].class = "car\0".into()), "tracks[0].class"),
        (Box::new(|b| b.tracks[0].announced_id = Some(String::new())), "tracks[0].announced_id"),
        (Box::new(|b| b.tracks = vec![track(0); MAX_TRACKS_PER_BATCH + 1]), "tracks"),
    ];
    for (edit, field) in cases {
        let Payload::Tracks(mut b) = batch(2) else { unreachable!() };
        edit(&mut b);
        let err = seal(&Payload::Tracks(b), &key, 1, now()).unwrap_err().to_string();
        assert!(err.contains(&format!("`{field}`")), "{field}: {err}");
    }
    let Payload::Vehicle(mut e) = estimate() else { unreachable!() };
    e.hpl_m = f64::NAN;
    let err = seal(&Payload::Vehicle(e), &vehicle_key(), 1, now()).unwrap_err().to_string();
    assert!(err.contains("hpl_m"), "{err}");
}

#[test]
fn the_largest_batch_fits_in_a_message() {
    let key = infraloc_wire::PackKey::from_seed("p".repeat(MAX_ID_BYTES), [1; 32]).unwrap();
    let t = WireTrack {
        class: "c".repeat(MAX_CLASS_BYTES),
        announced_id: Some("v".repeat(MAX_ID_BYTES)),
        ..track(1)
    };
    let b = Payload::Tracks(TrackBatch {
        pack_id: key.pack_id().to_owned(),
        region: "r".repeat(MAX_ID_BYTES),
        stamp: now(),
        tracks: vec![t; MAX_TRACKS_PER_BATCH],
    });
    let bytes = seal(&b, &key, 1, now()).unwrap();
    assert!(bytes.len() <= MAX_MESSAGE_BYTES, "{} bytes", bytes.len());
}

#[test]
fn a_typical_batch_is_compact() {
    // 200 tracks (issue 11's busy pack): the encoding's size per track, bytes.
    let bytes = seal(&batch(200), &pack_key(), 1, now()).unwrap();
    let per_track = bytes.len() / 200;
    assert!(per_track < 160, "{per_track} bytes per track");
}

#[test]
fn core_road_tracks_cross_the_wire_unchanged() {
    use infraloc_core::frames::{Point2, Vector2F};
    use infraloc_core::linalg::Matrix;
    use infraloc_core::stream::{RoadTrack, TrackStatus};
    let mut cov = Matrix::<4, 4>::identity() * 0.5;
    cov[(0, 2)] = 0.1;
    cov[(2, 0)] = 0.1;
    let road = RoadTrack {
        track_id: 42,
        class: "pedestrian".into(),
        status: TrackStatus::Coasting,
        position: Point2::new(-1.25, 7.5),
        velocity: Vector2F::new(0.3, -1.1),
        cov,
        announced_id: None,
    };
    let payload = Payload::Tracks(TrackBatch {
        pack_id: "mssp-01".into(),
        region: "r".into(),
        stamp: now(),
        tracks: vec![WireTrack::from(&road)],
    });
    let mut v = verifier();
    let opened = v.open(&seal(&payload, &pack_key(), 1, now()).unwrap(), now()).unwrap();
    let Payload::Tracks(b) = opened.payload else { panic!("not tracks") };
    assert_eq!(b.tracks[0].to_road_track(), road);
}

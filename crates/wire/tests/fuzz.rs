//! Fuzzing, bounded and seeded: `Verifier::open` and the payload decoder take random and mutated
//! bytes without panicking, and whatever they accept satisfies the schema.
//!
//! 100 000 inputs reach `open` (random bytes, mutated messages, validly signed envelopes around
//! mutated payloads) and 100 000 mutated payloads reach the decoder directly.

mod common;

use common::*;
use infraloc_core::time::Timestamp;
use infraloc_wire::codec::{decode_payload, encode_payload};
use infraloc_wire::envelope::seal_encoded;
use infraloc_wire::{PackKey, Payload, PayloadKind, Rejection, seal};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

const OPEN_INPUTS: usize = 100_000;
const DECODE_INPUTS: usize = 100_000;

/// Mutates `bytes` in one of several ways: flipped bits, overwritten bytes, truncation,
/// extension, insertion, deletion, or a length / count field set to an extreme value.
fn mutate(rng: &mut ChaCha8Rng, bytes: &[u8]) -> Vec<u8> {
    let mut b = bytes.to_vec();
    let rounds = 1 + rng.random_range(0..4);
    for _ in 0..rounds {
        let len = b.len().max(1);
        match rng.random_range(0..8) {
            0 => {
                let i = rng.random_range(0..len);
                if let Some(x) = b.get_mut(i) {
                    *x ^= 1 << rng.random_range(0..8);
                }
            }
            1 => {
                let i = rng.random_range(0..len);
                if let Some(x) = b.get_mut(i) {
                    *x = rng.random();
                }
            }
            2 => b.truncate(rng.random_range(0..len)),
            3 => {
                let n = rng.random_range(1..64);
                b.extend((0..n).map(|_| rng.random::<u8>()));
            }
            4 => {
                let i = rng.random_range(0..=b.len());
                b.insert(i, rng.random());
            }
            5 => {
                if !b.is_empty() {
                    let i = rng.random_range(0..b.len());
                    b.remove(i);
                }
            }
            6 => {
                // An extreme u32 (a length or a count) at a random 4-aligned offset.
                let i = rng.random_range(0..len) & !3;
                let v: u32 = [0, 1, 0xffff_ffff, 0x8000_0000, 4097][rng.random_range(0..5)];
                if i + 4 <= b.len() {
                    b[i..i + 4].copy_from_slice(&v.to_le_bytes());
                }
            }
            _ => {
                // A non-finite f64 at a random 8-aligned offset.
                let i = rng.random_range(0..len) & !7;
                let v = [f64::NAN, f64::INFINITY, -0.0, f64::MAX][rng.random_range(0..4)];
                if i + 8 <= b.len() {
                    b[i..i + 8].copy_from_slice(&v.to_le_bytes());
                }
            }
        }
    }
    b
}

fn payloads() -> Vec<(Payload, PackKey)> {
    vec![
        (batch(0), pack_key()),
        (batch(1), pack_key()),
        (batch(4), pack_key()),
        (estimate(), vehicle_key()),
    ]
}

/// Whatever was accepted satisfies the schema and survives a re-encoding unchanged.
fn assert_sound(payload: &Payload) {
    payload.check().expect("an accepted payload passes the schema");
    let again = encode_payload(payload).unwrap();
    assert_eq!(&decode_payload(payload.kind(), &again).unwrap(), payload);
}

#[test]
fn open_never_panics_on_random_and_mutated_messages() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x1f0c_2026);
    let corpus: Vec<Vec<u8>> =
        payloads().iter().map(|(p, k)| seal(p, k, 1, now()).unwrap()).collect();
    let bodies: Vec<(PayloadKind, Vec<u8>, PackKey)> =
        payloads().into_iter().map(|(p, k)| (p.kind(), encode_payload(&p).unwrap(), k)).collect();
    let mut v = verifier();
    let mut seq = 10u64;
    let mut reasons = std::collections::BTreeMap::<&str, usize>::new();
    for i in 0..OPEN_INPUTS {
        let input = match i % 4 {
            0 => {
                let n = rng.random_range(0..300);
                let mut b: Vec<u8> = (0..n).map(|_| rng.random()).collect();
                if rng.random_bool(0.5) && b.len() >= 6 {
                    b[..4].copy_from_slice(b"ILWM");
                    b[4..6].copy_from_slice(&1u16.to_le_bytes());
                }
                b
            }
            1 | 2 => {
                let base = rng.random_range(0..corpus.len());
                mutate(&mut rng, &corpus[base])
            }
            _ => {
                // A validly signed envelope around a mutated (or foreign-kind) payload.
                let (kind, body, key) = &bodies[rng.random_range(0..bodies.len())];
                let kind = if rng.random_bool(0.1) {
                    [PayloadKind::Tracks, PayloadKind::Vehicle][rng.random_range(0..2)]
                } else {
                    *kind
                };
                seq += 1;
                seal_encoded(kind, &mutate(&mut rng, body), key, seq, now()).unwrap()
            }
        };
        let jitter_ns = rng.random_range(-200_000_000i64..200_000_000);
        let at = Timestamp::from_nanos(NOW_NS + jitter_ns);
        match v.open(&input, at) {
            Ok(opened) => {
                assert_sound(&opened.payload);
                *reasons.entry("accepted").or_default() += 1;
            }
            Err(r) => *reasons.entry(r.reason()).or_default() += 1,
        }
    }
    eprintln!("outcomes of {OPEN_INPUTS} inputs: {reasons:?}");
    let counts = v.counts();
    assert_eq!((counts.accepted + counts.rejected()) as usize, OPEN_INPUTS);
    // Each path was exercised.
    for reason in ["malformed", "unknown_key", "bad_signature", "accepted"] {
        assert!(reasons.get(reason).copied().unwrap_or(0) > 0, "{reason}: {reasons:?}");
    }
    // Only signed envelopes can be accepted: mutated signed messages never are, unless the
    // mutation left the message intact.
    assert!(counts.accepted < (OPEN_INPUTS / 4) as u64, "{reasons:?}");
}

#[test]
fn the_decoder_never_panics_on_mutated_payloads() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x0dec_0de5);
    let bodies: Vec<(PayloadKind, Vec<u8>)> =
        payloads().into_iter().map(|(p, _)| (p.kind(), encode_payload(&p).unwrap())).collect();
    let mut ok = 0usize;
    for i in 0..DECODE_INPUTS {
        let (kind, body) = &bodies[i % bodies.len()];
        let kind =
            if i % 10 == 0 { [PayloadKind::Tracks, PayloadKind::Vehicle][i % 2] } else { *kind };
        let input = mutate(&mut rng, body);
        if let Ok(p) = decode_payload(kind, &input) {
            assert_sound(&p);
            ok += 1;
        }
    }
    eprintln!("{ok} of {DECODE_INPUTS} mutated payloads decoded (and passed the schema)");
    // Most mutations break the payload; some (a changed digit of a number) do not.
    assert!(ok > 0 && ok < DECODE_INPUTS / 2, "{ok} decoded");
}

#[test]
fn garbage_never_moves_a_replay_window() {
    // After any amount of rejected traffic, the next genuine message is accepted.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut v = verifier();
    let genuine = seal(&batch(2), &pack_key(), 1_000, now()).unwrap();
    for _ in 0..2_000 {
        let bad = mutate(&mut rng, &genuine);
        if bad != genuine {
            assert!(v.open(&bad, now()).is_err(), "a mutated message was accepted");
        }
    }
    assert!(v.open(&genuine, now()).is_ok());
    assert_eq!(v.open(&genuine, now()), Err(Rejection::Replayed { seq: 1_000 }));
}

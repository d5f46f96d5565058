//! A corridor of three packs (the `corridor` scenario: `mssp1`, `mssp2`, `mssp3`, two poles
//! each) without the network: each pack's runner on the log's frames, every batch sealed with
//! its pack's key and handed to its neighbours (hand-over) and to two vehicles, one trusting the
//! three packs and one trusting none (passive only), and the same two with only their CAN and IMU
//! (no sign camera, no radar). Checks: the ego keeps its corridor id from pack to pack (each
//! pack's first track of the ego inherits the id the previous pack published), the overtaking
//! cars too; the fused vehicle matched itself in every pack, is no worse than the passive-only
//! one (the signs give about 1 cm, the road 1.5 m) and its estimate does not jump when it
//! switches packs; with only CAN and IMU the fused vehicle is far better than the dead-reckoned
//! one.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::OnceLock;

use infraloc_core::frames::Point2;
use infraloc_core::geo::LocalTangentPlane;
use infraloc_core::passive::config::RoadTrackConfig;
use infraloc_core::passive::{Method, PoseEstimate, SignMap};
use infraloc_core::stream::SensorId;
use infraloc_core::track::TrackerConfig;
use infraloc_core::track::handover::HandOverConfig;
use infraloc_eval::active::combined::MKZ_TRACK_POINT_X_M;
use infraloc_eval::active::score::EGO_TARGET_ID;
use infraloc_eval::active::{calibrate_scenario, calibrated_pack_of};
use infraloc_eval::passive::{default_config, draw_prior, evaluation_start};
use infraloc_eval::score::{PositionSample, score};
use infraloc_node::pack::{DEFAULT_PACK_REORDER_WINDOW_S, PackRunner};
use infraloc_node::vehicle::{VehicleRunner, road_tracks_source};
use infraloc_node::wire::{PackKey, Payload, TrustStore, Verifier, VerifyConfig, seal};
use infraloc_sim::{Scenario, SimOutput, TargetTruth, simulate};

const SEED: u64 = 1;
const REGION: &str = "corridor";
const PACKS: [&str; 3] = ["mssp1", "mssp2", "mssp3"];
/// The ego's sensors of the signs (the scenario's `[sensors.sign_camera]` and `[sensors.radar]`).
const SIGN_SENSORS: [&str; 2] = ["sign_camera", "radar"];

fn key(id: &str, seed: u8) -> PackKey {
    PackKey::from_seed(id, [seed; 32]).unwrap()
}

fn verifier(trusted: &[PackKey]) -> Verifier {
    let mut t = TrustStore::new();
    for k in trusted {
        t.insert(k.public()).unwrap();
    }
    Verifier::new(t, VerifyConfig::default())
}

/// One published track as the vehicle heard it: (t, pack, corridor id, x, y).
type Heard = (f64, usize, u64, f64, f64);

struct Run {
    sim: SimOutput,
    heard: Vec<Heard>,
    fused: Vec<PoseEstimate>,
    passive: Vec<PoseEstimate>,
    /// The same two with only their CAN and IMU.
    blind_fused: Vec<PoseEstimate>,
    blind_passive: Vec<PoseEstimate>,
    /// Frames each pack's self-matcher matched the vehicle, by source.
    matched: BTreeMap<SensorId, u64>,
    inherited: Vec<u64>,
}

fn run() -> &'static Run {
    static R: OnceLock<Run> = OnceLock::new();
    R.get_or_init(|| run_seed(SEED))
}

/// The corridor of `seed`, packs and vehicles fed the log's frames in its order.
fn run_seed(seed: u64) -> Run {
    {
        let scenario = Scenario::embedded("corridor").unwrap().with_seed(seed);
        assert_eq!(scenario.packs(), PACKS);
        let sim = simulate(&scenario);
        let cal = calibrate_scenario(&scenario).unwrap();
        assert!(cal.uncalibrated.is_empty(), "{:?}", cal.uncalibrated);
        let tracker = TrackerConfig::default();
        let keys: Vec<PackKey> = PACKS.iter().zip(1u8..).map(|(p, s)| key(p, s)).collect();
        let mut packs: Vec<PackRunner> = PACKS
            .iter()
            .enumerate()
            .map(|(i, id)| {
                let pack = calibrated_pack_of(&scenario, &cal, tracker.method, Some(id)).unwrap();
                let neighbours: Vec<String> = [i.checked_sub(1), Some(i + 1)]
                    .into_iter()
                    .flatten()
                    .filter_map(|j| PACKS.get(j).map(|p| p.to_string()))
                    .collect();
                PackRunner::new(pack, tracker, REGION, id, DEFAULT_PACK_REORDER_WINDOW_S)
                    .unwrap()
                    .with_neighbours(neighbours, verifier(&keys), HandOverConfig::default())
                    .unwrap()
            })
            .collect();
        let pack_sensors: BTreeSet<SensorId> = packs.iter().flat_map(|p| p.sensors()).collect();
        let ltp = LocalTangentPlane::new(sim.origin);
        let mut cfg = default_config().unwrap();
        draw_prior(&mut cfg, &ltp, &sim.truth[0], seed).unwrap();
        cfg.road_tracks = Some(RoadTrackConfig {
            track_point_x_m: MKZ_TRACK_POINT_X_M,
            ..RoadTrackConfig::default()
        });
        infraloc_node::vehicle::widen_for_road(
            &mut cfg,
            infraloc_node::vehicle::DEFAULT_ROAD_LATENCY_S,
        );
        // A vehicle with only its CAN and IMU (no sign camera or radar of its own, or both
        // failed) has only the road to go by: while its position is vague it finds itself by its
        // kinematic signature.
        let mut blind_cfg = cfg.clone();
        if let Some(rt) = blind_cfg.road_tracks.as_mut() {
            rt.kinematic_match = true;
        }
        let vehicle = |cfg: &infraloc_core::passive::LocalizerConfig, trusted: &[PackKey]| {
            let map = SignMap::new(sim.signs.clone()).unwrap();
            VehicleRunner::new("ego", cfg.clone(), map, &ltp, Method::Infraloc, verifier(trusted))
                .unwrap()
        };
        // (runner, estimates, senses the signs): fused, passive only, and the same two blind.
        let mut vehicles: Vec<(VehicleRunner, Vec<PoseEstimate>, bool)> = vec![
            (vehicle(&cfg, &keys), Vec::new(), true),
            (vehicle(&cfg, &[]), Vec::new(), true),
            (vehicle(&blind_cfg, &keys), Vec::new(), false),
            (vehicle(&blind_cfg, &[]), Vec::new(), false),
        ];
        let mut heard = Vec::new();
        let mut seq = 0u64;
        let mut deliver =
            |i: usize,
             batches: Vec<infraloc_node::wire::TrackBatch>,
             packs: &mut Vec<PackRunner>,
             vehicles: &mut Vec<(VehicleRunner, Vec<PoseEstimate>, bool)>| {
                for b in batches {
                    for t in &b.tracks {
                        heard.push((
                            b.stamp.as_secs_f64(),
                            i,
                            t.track_id,
                            t.position_m[0],
                            t.position_m[1],
                        ));
                    }
                    seq += 1;
                    let sent = packs[i].now().unwrap_or(b.stamp);
                    let msg = seal(&Payload::Tracks(b), &keys[i], seq, sent).unwrap();
                    for (j, p) in packs.iter_mut().enumerate() {
                        if j != i {
                            p.push_neighbour(&msg).unwrap();
                        }
                    }
                    for (v, est, _) in vehicles.iter_mut() {
                        if let Ok(e) = v.push_tracks(&msg) {
                            est.extend(e);
                        }
                    }
                }
            };
        for f in &sim.frames {
            if pack_sensors.contains(&f.sensor) {
                for i in 0..packs.len() {
                    let batches = packs[i].push(f.clone()).unwrap();
                    deliver(i, batches, &mut packs, &mut vehicles);
                }
            } else {
                for (v, est, signs) in vehicles.iter_mut() {
                    if *signs || !SIGN_SENSORS.contains(&f.sensor.as_str()) {
                        est.extend(v.push_sensor(f.clone()));
                    }
                }
            }
        }
        for i in 0..packs.len() {
            let batches = packs[i].finish().unwrap();
            deliver(i, batches, &mut packs, &mut vehicles);
        }
        for (v, est, _) in vehicles.iter_mut() {
            est.extend(v.finish());
        }
        let matched = vehicles[0]
            .0
            .self_matchers()
            .iter()
            .map(|(s, m)| (s.clone(), m.matches().values().sum()))
            .collect();
        let inherited = packs.iter().map(|p| p.stats().handover.inherited).collect();
        let mut est = vehicles.into_iter().map(|v| v.1);
        let (fused, passive) = (est.next().unwrap(), est.next().unwrap());
        let (blind_fused, blind_passive) = (est.next().unwrap(), est.next().unwrap());
        Run { sim, heard, fused, passive, blind_fused, blind_passive, matched, inherited }
    }
}

/// The true road user nearest a heard track at its instant (target truth at 10 Hz).
fn nearest_user(targets: &[TargetTruth], t: f64, x: f64, y: f64) -> Option<(u64, f64)> {
    let stamp = infraloc_core::time::Timestamp::from_secs_f64(t);
    let i = targets.partition_point(|u| u.stamp < stamp);
    // The instant nearest `t`, all of its road users.
    let at = [i.checked_sub(1), Some(i)]
        .into_iter()
        .flatten()
        .filter_map(|k| targets.get(k))
        .min_by_key(|u| (u.stamp.as_nanos() - stamp.as_nanos()).abs())?
        .stamp;
    targets
        .iter()
        .filter(|u| u.stamp == at)
        .map(|u| (u.target_id, (u.x_m - x).hypot(u.y_m - y)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// For each true moving road user, each pack's confirmed-track ids (by rows nearest it, within
/// 3 m), in order of first appearance.
fn ids_by_user(r: &Run) -> BTreeMap<u64, Vec<Vec<u64>>> {
    // (user, pack, id) -> (rows, first t).
    let mut rows: BTreeMap<(u64, usize, u64), (usize, f64)> = BTreeMap::new();
    for &(t, pack, id, x, y) in &r.heard {
        if let Some((user, d)) = nearest_user(&r.sim.targets, t, x, y)
            && d < 3.0
        {
            let e = rows.entry((user, pack, id)).or_insert((0, t));
            e.0 += 1;
        }
    }
    let mut out: BTreeMap<u64, Vec<Vec<(f64, u64)>>> = BTreeMap::new();
    for (&(user, pack, id), &(n, first)) in &rows {
        // A track counts for a user once it has held it for a second of 15 fps scans.
        if n >= 15 {
            out.entry(user).or_insert_with(|| vec![Vec::new(); PACKS.len()])[pack]
                .push((first, id));
        }
    }
    out.into_iter()
        .map(|(user, per)| {
            let per = per
                .into_iter()
                .map(|mut v| {
                    v.sort_by(|a, b| a.0.total_cmp(&b.0));
                    v.into_iter().map(|(_, id)| id).collect()
                })
                .collect();
            (user, per)
        })
        .collect()
}

#[test]
fn one_road_user_keeps_one_id_from_pack_to_pack() {
    let r = run();
    let users = ids_by_user(r);
    eprintln!("ids by user and pack: {users:?}; inherited per pack {:?}", r.inherited);
    let ego = users.get(&EGO_TARGET_ID).expect("the packs track the ego");
    for k in 1..PACKS.len() {
        assert!(!ego[k].is_empty(), "{} never tracked the ego", PACKS[k]);
        // The next pack's first track of the ego is a track the previous pack published.
        assert!(
            ego[k - 1].contains(&ego[k][0]),
            "{} gave the ego id {} (ids of {}: {:?})",
            PACKS[k],
            ego[k][0],
            PACKS[k - 1],
            ego[k - 1]
        );
    }
    // Every road user two neighbouring packs track: the next pack publishes it under an id the
    // previous pack published (the ego and the two overtaking cars pass all three). A pack's own
    // duplicate of the road user (two tracks of one car within one pack, issue 9) cannot hold
    // the same id and gets its own.
    let (handed, boundaries) = hand_overs(&users);
    assert_eq!(handed, boundaries, "{users:?}");
    assert!(boundaries >= 6, "{boundaries} pack boundaries crossed: {users:?}");
}

/// (Pack boundaries where a road user's id carried over, boundaries crossed: road users tracked
/// by both packs of a boundary.)
fn hand_overs(users: &BTreeMap<u64, Vec<Vec<u64>>>) -> (usize, usize) {
    let (mut handed, mut crossed) = (0, 0);
    for per in users.values() {
        for k in 1..PACKS.len() {
            if per[k - 1].is_empty() || per[k].is_empty() {
                continue;
            }
            crossed += 1;
            if per[k].iter().any(|id| per[k - 1].contains(id)) {
                handed += 1;
            }
        }
    }
    (handed, crossed)
}

/// Diagnostic over seeds (`cargo test -p infraloc-node --release --test corridor -- --ignored
/// --nocapture`): hand-overs, fused and passive RMSE, largest steps.
#[test]
#[ignore]
fn corridor_over_seeds() {
    let seeds: u64 = std::env::var("SEEDS").ok().and_then(|s| s.parse().ok()).unwrap_or(10);
    for seed in 1..=seeds {
        let r = run_seed(seed);
        let (handed, crossed) = hand_overs(&ids_by_user(&r));
        eprintln!(
            "seed {seed}: hand-overs {handed}/{crossed}, rms fused {:.4} passive {:.4} m, max step \
             fused {:.4} passive {:.4} m, matched {:?}",
            rms(&r, &r.fused),
            rms(&r, &r.passive),
            max_jump(&r, &r.fused),
            max_jump(&r, &r.passive),
            r.matched.values().collect::<Vec<_>>()
        );
        eprintln!(
            "   without signs: rms fused {:.3} passive {:.3} m",
            rms(&r, &r.blind_fused),
            rms(&r, &r.blind_passive)
        );
    }
}

fn rms(r: &Run, est: &[PoseEstimate]) -> f64 {
    let start = evaluation_start(&r.sim.truth, &r.sim.signs);
    let samples = est.iter().map(|e| PositionSample {
        stamp: e.stamp,
        position: Point2::new(e.state.mean[0], e.state.mean[1]),
        cov: None,
        integrity: None,
    });
    score(samples, &r.sim.truth, start).horizontal.rms_m
}

/// The largest change of an estimate between consecutive epochs beyond what the truth moved.
fn max_jump(r: &Run, est: &[PoseEstimate]) -> f64 {
    let truth_at = |s: infraloc_core::time::Timestamp| {
        let i = r.sim.truth.partition_point(|t| t.stamp < s).min(r.sim.truth.len() - 1);
        (r.sim.truth[i].x_m, r.sim.truth[i].y_m)
    };
    let start = evaluation_start(&r.sim.truth, &r.sim.signs);
    est.windows(2)
        .filter(|w| start.is_some_and(|s| w[0].stamp >= s))
        .map(|w| {
            let (a, b) = (truth_at(w[0].stamp), truth_at(w[1].stamp));
            let dx = (w[1].state.mean[0] - w[0].state.mean[0]) - (b.0 - a.0);
            let dy = (w[1].state.mean[1] - w[0].state.mean[1]) - (b.1 - a.1);
            dx.hypot(dy)
        })
        .fold(0.0, f64::max)
}

#[test]
fn the_vehicle_fuses_every_pack_and_switches_without_a_jump() {
    let r = run();
    let (fused, passive) = (rms(r, &r.fused), rms(r, &r.passive));
    let (jf, jp) = (max_jump(r, &r.fused), max_jump(r, &r.passive));
    eprintln!(
        "fused rms {fused:.4} m, passive {passive:.4} m; max step beyond the truth's: fused \
         {jf:.4} m, passive {jp:.4} m; matched frames per source {:?}",
        r.matched
    );
    for p in PACKS {
        let n = r.matched.get(&road_tracks_source(p)).copied().unwrap_or(0);
        assert!(n > 0, "the vehicle never matched itself in {p}: {:?}", r.matched);
    }
    assert!(fused <= passive * 1.1, "fused {fused} m, passive-only {passive} m");
    // With only CAN and IMU the passive vehicle dead-reckons from its prior; the road's tracks
    // localize the fused one (10 seeds, `corridor_over_seeds`: fused better on every one,
    // median 1.28 m against 7.17 m; 0.18 of it on this seed, 0.81 on the closest). The
    // kinematic match holds here because the packs see three moving road users; among traffic
    // in both directions it took other road users' tracks (17-50 m, 5 seeds; README).
    let (bf, bp) = (rms(r, &r.blind_fused), rms(r, &r.blind_passive));
    eprintln!("without signs: fused rms {bf:.3} m, passive-only {bp:.3} m");
    assert!(bf < 0.5 * bp, "without signs: fused {bf} m, passive-only {bp} m");
    // Switching packs moves the estimate no more than a sign fix of the passive run does.
    assert!(jf <= jp.max(0.05) * 1.5, "fused max step {jf} m, passive {jp} m");
}

//! Live mode end to end in one process, over Zenoh on 127.0.0.1 only: a replay of the simulated
//! `combined` run -> a pack node (the calibrated pack's tracker) -> two vehicle nodes, one that
//! trusts the pack's key and one that trusts none (passive only), while a rogue publishes
//! plausible fake tracks under its own key. Checks: the trusting vehicle fused the road and is
//! no worse than the passive-only one against the truth (here the signs give about 1 cm and the
//! road's track of the car about 1.6 m: the road cannot improve the car, it must not pull it
//! away); every rogue message was rejected.
//!
//! Bounded: every wait has a deadline; the sessions close at the end.

use std::sync::{Arc, Mutex, OnceLock};
use std::time::Duration;

use infraloc_core::frames::Point2;
use infraloc_core::geo::LocalTangentPlane;
use infraloc_core::passive::config::RoadTrackConfig;
use infraloc_core::passive::{LocalizerConfig, Method, SignMap};
use infraloc_core::stream::{SensorFrame, SensorId};
use infraloc_core::track::TrackerConfig;
use infraloc_eval::active::combined::MKZ_TRACK_POINT_X_M;
use infraloc_eval::active::{calibrate_scenario, calibrated_pack};
use infraloc_eval::passive::{default_config, draw_prior, evaluation_start};
use infraloc_eval::score::{PositionSample, score};
use infraloc_node::net::NetConfig;
use infraloc_node::pack::{DEFAULT_PACK_REORDER_WINDOW_S, PackRunner};
use infraloc_node::replay::{ReplayOptions, replay};
use infraloc_node::vehicle::{VehicleKeys, VehicleRunner, widen_for_road};
use infraloc_node::wire::{
    PackKey, Payload, TrackBatch, TrustStore, Verifier, VerifyConfig, WireTrack, seal,
};
use infraloc_node::{Shutdown, keyexpr, pack, vehicle};
use infraloc_sim::{Scenario, SimOutput, simulate};

const SEED: u64 = 3;
const REGION: &str = "test";
/// Replay speed-up: the ~90 s run in about 10 s.
const RATE: f64 = 10.0;

struct Fixture {
    scenario: Scenario,
    sim: SimOutput,
    cfg: LocalizerConfig,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let scenario = Scenario::embedded("combined").unwrap().with_seed(SEED);
        let sim = simulate(&scenario);
        let mut cfg = default_config().unwrap();
        let ltp = LocalTangentPlane::new(sim.origin);
        draw_prior(&mut cfg, &ltp, &sim.truth[0], SEED).unwrap();
        cfg.road_tracks = Some(RoadTrackConfig {
            track_point_x_m: MKZ_TRACK_POINT_X_M,
            ..RoadTrackConfig::default()
        });
        widen_for_road(&mut cfg, TEST_LATENCY_S);
        Fixture { scenario, sim, cfg }
    })
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// Node `i` of `ports` listens on its own port and connects to every earlier one (a full mesh:
/// peers do not forward for each other).
fn mesh(ports: &[u16], i: usize) -> NetConfig {
    NetConfig {
        listen: vec![format!("tcp/127.0.0.1:{}", ports[i])],
        connect: ports[..i].iter().map(|p| format!("tcp/127.0.0.1:{p}")).collect(),
    }
}

fn key(id: &str, seed: u8) -> PackKey {
    PackKey::from_seed(id, [seed; 32]).unwrap()
}

/// The test's staleness limits and road latency, s of log time: the replay runs `RATE` times
/// faster than the log, so a pack that lags 0.1 s of wall time under a loaded test machine lags
/// 1 s of log time; the defaults are for real time.
const TEST_LATENCY_S: f64 = 3.0;

fn verifier(trusted: &[&PackKey]) -> Verifier {
    let mut t = TrustStore::new();
    for k in trusted {
        t.insert(k.public()).unwrap();
    }
    Verifier::new(t, VerifyConfig { max_age_s: TEST_LATENCY_S, max_future_s: TEST_LATENCY_S })
}

fn vehicle_runner(f: &Fixture, id: &str, trusted: &[&PackKey]) -> VehicleRunner {
    let ltp = LocalTangentPlane::new(f.sim.origin);
    let map = SignMap::new(f.sim.signs.clone()).unwrap();
    VehicleRunner::new(id, f.cfg.clone(), map, &ltp, Method::Infraloc, verifier(trusted)).unwrap()
}

fn pack_runner(f: &Fixture) -> PackRunner {
    let tracker = TrackerConfig::default();
    let cal = calibrate_scenario(&f.scenario).unwrap();
    let pack = calibrated_pack(&f.scenario, &cal, tracker.method).unwrap();
    PackRunner::new(pack, tracker, REGION, "mssp1", DEFAULT_PACK_REORDER_WINDOW_S).unwrap()
}

/// Horizontal RMS error of estimates (stamp, x, y) against the truth over the evaluation window.
fn rms(f: &Fixture, est: &[(infraloc_core::time::Timestamp, f64, f64)]) -> f64 {
    let start = evaluation_start(&f.sim.truth, &f.sim.signs);
    let samples = est.iter().map(|&(stamp, x, y)| PositionSample {
        stamp,
        position: Point2::new(x, y),
        cov: None,
        integrity: None,
    });
    score(samples, &f.sim.truth, start).horizontal.rms_m
}

/// The vehicle's own sensors: everything the log has but the pack's.
fn own_sensors(f: &Fixture, pack: &PackRunner) -> Vec<String> {
    let pack_sensors: Vec<SensorId> = pack.sensors();
    let mut s: Vec<String> = f
        .sim
        .frames
        .iter()
        .map(|fr| fr.sensor.clone())
        .filter(|id| !pack_sensors.contains(id))
        .map(|id| id.to_string())
        .collect();
    s.sort();
    s.dedup();
    s
}

/// A rogue's plausible batch: one confirmed, tight track 4 m beside the vehicle's true position.
fn rogue_batch(f: &Fixture, frame: &SensorFrame) -> TrackBatch {
    let truth = f
        .sim
        .truth
        .iter()
        .min_by_key(|t| (t.stamp.as_nanos() - frame.stamp.as_nanos()).abs())
        .unwrap();
    let road = infraloc_core::stream::RoadTrack {
        track_id: 7,
        class: "car".into(),
        status: infraloc_core::stream::TrackStatus::Confirmed,
        position: Point2::new(truth.x_m, truth.y_m + 4.0),
        velocity: infraloc_core::frames::Vector2F::new(
            truth.speed_mps * truth.yaw_rad.cos(),
            truth.speed_mps * truth.yaw_rad.sin(),
        ),
        cov: infraloc_core::linalg::Matrix::<4, 4>::identity() * 0.01,
        announced_id: None,
    };
    TrackBatch {
        pack_id: "mssp1".into(),
        region: REGION.into(),
        stamp: frame.stamp,
        tracks: vec![WireTrack::from(&road)],
    }
}

#[test]
fn rogue_batches_do_not_move_the_vehicle() {
    // Without the network: the same own frames, once alone and once with a rogue's plausible
    // batches interleaved, signed with its own key (untrusted) or with its own key under the
    // pack's key id (a stolen-looking id): identical estimates, every batch rejected.
    let f = fixture();
    let pack_key = key("mssp1", 1);
    let rogue = key("mssp1", 9);
    let mut clean = vehicle_runner(f, "ego", &[&pack_key]);
    let mut attacked = vehicle_runner(f, "ego", &[&pack_key]);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    let (mut own_key, mut stolen_id) = (0u64, 0u64);
    for (i, fr) in f.sim.frames.iter().enumerate() {
        a.extend(clean.push_sensor(fr.clone()));
        b.extend(attacked.push_sensor(fr.clone()));
        if i % 10 == 0 {
            let payload = Payload::Tracks(rogue_batch(f, fr));
            let mut msg = seal(&payload, &rogue, i as u64 + 1, fr.stamp).unwrap();
            if i % 20 == 0 {
                // The envelope's key id (bytes 8..24, `infraloc_wire`'s layout) made the pack's.
                msg[8..24].copy_from_slice(pack_key.key_id().as_bytes());
                stolen_id += 1;
            } else {
                own_key += 1;
            }
            assert!(attacked.push_tracks(&msg).is_err());
        }
    }
    a.extend(clean.finish());
    b.extend(attacked.finish());
    assert!(!a.is_empty());
    assert_eq!(a, b, "the rogue moved the vehicle");
    let counts = attacked.stats().verify;
    assert_eq!(counts.unknown_key, own_key);
    assert_eq!(counts.bad_signature, stolen_id);
    assert_eq!(counts.accepted, 0);
    assert_eq!(attacked.stats().batches_accepted, 0);
}

type Collected = Arc<Mutex<Vec<(infraloc_core::time::Timestamp, f64, f64)>>>;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn replay_pack_vehicle_over_loopback() {
    let f = fixture();
    let pack_key = key("mssp1", 1);
    let fused_key = key("fused", 2);
    let passive_key = key("passive", 3);
    let rogue = key("mssp1", 9);
    let ports: Vec<u16> = (0..6).map(|_| free_port()).collect();
    let open = |i: usize| {
        let n = mesh(&ports, i);
        async move { n.open().await.unwrap() }
    };
    // Collector first (it listens), then the nodes, each connecting to all before it.
    let collector = open(0).await;
    let pack_s = open(1).await;
    let fused_s = open(2).await;
    let passive_s = open(3).await;
    let rogue_s = open(4).await;
    let replay_s = open(5).await;

    let runner = pack_runner(f);
    let sensors = own_sensors(f, &runner);
    let keys = |id: &str| VehicleKeys {
        sensors: sensors.iter().map(|s| keyexpr::sensor_key(REGION, s).unwrap()).collect(),
        tracks: vec![keyexpr::all_tracks_key(REGION).unwrap()],
        estimate: keyexpr::estimate_key(REGION, id).unwrap(),
    };
    let collect = |id: &str| {
        let got: Collected = Arc::default();
        let g = got.clone();
        // The collector judges the estimates on their signature only: any stamp is fresh.
        let mut t = TrustStore::new();
        t.insert(fused_key.public()).unwrap();
        t.insert(passive_key.public()).unwrap();
        let mut v = Verifier::new(t, VerifyConfig { max_age_s: 1e6, max_future_s: 1e6 });
        let sub = collector
            .declare_subscriber(keyexpr::estimate_key(REGION, id).unwrap())
            .callback_mut(move |s| {
                let now = infraloc_core::time::Timestamp::from_nanos(0);
                if let Ok(o) = v.open(&s.payload().to_bytes(), now)
                    && let Payload::Vehicle(e) = o.payload
                {
                    g.lock().unwrap().push((e.stamp, e.x_m, e.y_m));
                }
            });
        (got, sub)
    };
    let (fused_est, fused_sub) = collect("fused");
    let (passive_est, passive_sub) = collect("passive");
    let _subs = (fused_sub.await.unwrap(), passive_sub.await.unwrap());

    let shutdown = Shutdown::new();
    let pack_task = {
        let (s, k, sd) = (pack_s.clone(), pack_key.clone(), shutdown.clone());
        tokio::spawn(async move { pack::run(&s, runner, k, 100_000, sd).await })
    };
    let fused_task = {
        let (s, k, sd, ks) = (fused_s.clone(), fused_key.clone(), shutdown.clone(), keys("fused"));
        let r = vehicle_runner(f, "fused", &[&pack_key]);
        tokio::spawn(async move { vehicle::run(&s, r, k, &ks, 100_000, sd, |_| {}).await })
    };
    let passive_task = {
        let (s, k, sd, ks) =
            (passive_s.clone(), passive_key.clone(), shutdown.clone(), keys("passive"));
        let r = vehicle_runner(f, "passive", &[]);
        tokio::spawn(async move { vehicle::run(&s, r, k, &ks, 100_000, sd, |_| {}).await })
    };
    let replay_task = {
        let s = replay_s.clone();
        let opts = ReplayOptions { region: REGION.into(), rate: RATE, wait_s: 5.0 };
        tokio::spawn(async move { replay(&s, &f.sim.frames, &opts, Shutdown::new()).await })
    };
    // The rogue: a fake batch beside the vehicle every 20th frame of log time 20 s to 40 s,
    // under its own (untrusted) key, paced with the replay.
    let rogue_task = {
        let t0 = f.sim.frames[0].stamp;
        let frames: Vec<SensorFrame> = f
            .sim
            .frames
            .iter()
            .filter(|fr| (20.0..40.0).contains(&fr.stamp.secs_since(t0)))
            .step_by(20)
            .cloned()
            .collect();
        let batches: Vec<TrackBatch> = frames.iter().map(|fr| rogue_batch(f, fr)).collect();
        let s = rogue_s.clone();
        tokio::spawn(async move {
            let p =
                s.declare_publisher(keyexpr::tracks_key(REGION, "rogue").unwrap()).await.unwrap();
            let start = tokio::time::Instant::now();
            let mut n = 0u64;
            for (fr, b) in frames.iter().zip(batches) {
                let due = Duration::from_secs_f64(fr.stamp.secs_since(t0) / RATE);
                tokio::time::sleep_until(start + due).await;
                n += 1;
                p.put(seal(&Payload::Tracks(b), &rogue, n, fr.stamp).unwrap()).await.unwrap();
            }
            n
        })
    };
    let stats = tokio::time::timeout(Duration::from_secs(180), replay_task)
        .await
        .expect("replay bounded")
        .unwrap()
        .unwrap();
    assert!(stats.unmatched.is_empty(), "sensors without a subscriber: {:?}", stats.unmatched);
    // Let the last frames through, then stop everything.
    tokio::time::sleep(Duration::from_millis(1500)).await;
    shutdown.trigger();
    let bounded = Duration::from_secs(10);
    let pack_stats = tokio::time::timeout(bounded, pack_task).await.unwrap().unwrap().unwrap();
    let (fused, fused_loc) =
        tokio::time::timeout(bounded, fused_task).await.unwrap().unwrap().unwrap();
    let (passive, _) = tokio::time::timeout(bounded, passive_task).await.unwrap().unwrap().unwrap();
    let rogue_sent = tokio::time::timeout(bounded, rogue_task).await.unwrap().unwrap();
    for s in [collector, pack_s, fused_s, passive_s, rogue_s, replay_s] {
        s.close().await.unwrap();
    }

    let fused_rms = rms(f, &fused_est.lock().unwrap());
    let passive_rms = rms(f, &passive_est.lock().unwrap());
    eprintln!(
        "pack {pack_stats:?}\nfused {fused:?} road fused {}\npassive {passive:?}\n\
         fused rms {fused_rms:.3} m, passive-only rms {passive_rms:.3} m",
        fused_loc.road_fixes
    );
    assert!(pack_stats.batches > 100, "the pack published {} batches", pack_stats.batches);
    assert_eq!(pack_stats.bad_frames, 0);
    assert!(fused.batches_accepted > 100);
    assert!(fused_loc.road_fixes > 10, "road fixes fused: {}", fused_loc.road_fixes);
    assert_eq!(passive.batches_accepted, 0);
    // Every message on the track keys reached both vehicles: the pack's (trusted by one) and
    // the rogue's (trusted by none).
    assert_eq!(fused.verify.unknown_key, rogue_sent);
    assert!(fused_rms.is_finite() && passive_rms.is_finite());
    // No worse than passive-only by more than a tenth (and a few millimetres): the combined
    // experiment's fused / passive-only ratio on this scenario is 1.01 over 20 seeds.
    assert!(
        fused_rms <= 1.1 * passive_rms + 0.005,
        "fused {fused_rms} m is worse than passive-only {passive_rms} m"
    );
}

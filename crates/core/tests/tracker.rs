//! The multi-target tracker on simulated scenes (a test-local generator seeded with ChaCha):
//! recovery of targets on straight lanes with misses and clutter (confirmation delay, spurious
//! tracks, position RMSE against the noise-limited value, NEES in its Monte-Carlo band), GNN vs
//! NN on close targets, JPDA, a stationary target, a radar-only target, the thesis method, late
//! scans and bad input.

use infraloc_core::assoc::{chi2_quantile, nees_mean_band};
use infraloc_core::filter::kf;
use infraloc_core::frames::{Point2, Pose2};
use infraloc_core::gaussian::Gaussian;
use infraloc_core::linalg::{Matrix, Vector};
use infraloc_core::models::{ConstantVelocity, PositionSensor};
use infraloc_core::stream::SensorId;
use infraloc_core::time::Timestamp;
use infraloc_core::track::*;
use infraloc_core::{Error, config};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const DT: f64 = 0.1;

/// A target in the test world: CV state `[x, vx, y, vy]`.
#[derive(Debug, Clone, Copy)]
struct Target {
    s: [f64; 4],
}

/// The test-local world: targets moving with piecewise-constant random accelerations (exactly
/// the tracker's CV model when `accel_sigma` matches), one position sensor.
struct World {
    targets: Vec<Target>,
    accel_sigma: [f64; 2],
    pd: f64,
    sigma_m: f64,
    clutter_per_scan: usize,
    area: [f64; 4],
    rng: ChaCha8Rng,
    k: u64,
}

impl World {
    fn lanes(seed: u64, n: usize) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let targets = (0..n)
            .map(|i| {
                let dir = if i % 2 == 0 { 1.0 } else { -1.0 };
                let x = 40.0 + 30.0 * i as f64 + rng.random::<f64>() * 10.0;
                Target {
                    s: [x, dir * (10.0 + 8.0 * rng.random::<f64>()), 1.75 + 3.5 * i as f64, 0.0],
                }
            })
            .collect();
        Self {
            targets,
            accel_sigma: [1.0, 0.05],
            pd: 0.9,
            sigma_m: 0.5,
            clutter_per_scan: 3,
            area: [-50.0, 250.0, -2.0, 16.0],
            rng,
            k: 0,
        }
    }

    fn stamp(&self) -> Timestamp {
        Timestamp::from_nanos(self.k as i64 * 100_000_000)
    }

    /// Moves the targets one period and returns the scan and the truth at its stamp.
    fn next(&mut self) -> (Scan, Vec<Target>) {
        if self.k > 0 {
            let n = Normal::new(0.0, 1.0).unwrap();
            for t in &mut self.targets {
                let (ax, ay) = (
                    self.accel_sigma[0] * n.sample(&mut self.rng),
                    self.accel_sigma[1] * n.sample(&mut self.rng),
                );
                t.s[0] += t.s[1] * DT + 0.5 * ax * DT * DT;
                t.s[1] += ax * DT;
                t.s[2] += t.s[3] * DT + 0.5 * ay * DT * DT;
                t.s[3] += ay * DT;
            }
        }
        let stamp = self.stamp();
        self.k += 1;
        let noise = Normal::new(0.0, self.sigma_m).unwrap();
        let mut dets = Vec::new();
        for t in &self.targets {
            if self.rng.random::<f64>() < self.pd {
                let (x, y) =
                    (t.s[0] + noise.sample(&mut self.rng), t.s[2] + noise.sample(&mut self.rng));
                dets.push(position(stamp, "cam", x, y, self.sigma_m, "car"));
            }
        }
        for _ in 0..self.clutter_per_scan {
            let x = self.area[0] + (self.area[1] - self.area[0]) * self.rng.random::<f64>();
            let y = self.area[2] + (self.area[3] - self.area[2]) * self.rng.random::<f64>();
            dets.push(position(stamp, "cam", x, y, self.sigma_m, "pedestrian"));
        }
        (Scan { stamp, sensor: SensorId::new("cam"), detections: dets }, self.targets.clone())
    }
}

fn position(stamp: Timestamp, sensor: &str, x: f64, y: f64, sigma: f64, class: &str) -> Detection {
    Detection {
        systematic_cov: None,
        stamp,
        sensor: SensorId::new(sensor),
        class: class.to_string(),
        score: 0.8,
        measurement: DetectionMeasurement::Position {
            position: Point2::new(x, y),
            cov: Matrix::<2, 2>::identity() * sigma * sigma,
        },
    }
}

fn matched_config(world: &World) -> TrackerConfig {
    let mut c = TrackerConfig::default();
    c.motion.accel_sigma_x_mps2 = world.accel_sigma[0];
    c.motion.accel_sigma_y_mps2 = world.accel_sigma[1];
    // This world stamps every detection at its true time.
    c.stamp_sigma_s = infraloc_core::track::config::StampSigma(0.0);
    c
}

fn dist(t: &Track, g: &Target) -> f64 {
    (t.position() - Vector::<2>::new(g.s[0], g.s[2])).norm()
}

/// What one run scored.
#[derive(Debug, Default)]
struct Score {
    /// Per target, the first scan at which a confirmed track lay within 2 m.
    confirmed_at: Vec<Option<u64>>,
    /// Confirmed tracks more than 5 m from every target for longer than 1 s.
    spurious_long: usize,
    /// Squared position errors of the confirmed track nearest each target after `burn_in`.
    sq_err: Vec<f64>,
    /// Position NEES of those, per scan after `burn_in`.
    nees: Vec<Vec<f64>>,
    /// Mean trace of their position covariances.
    trace: Vec<f64>,
}

fn run(world: &mut World, config: TrackerConfig, scans: u64, burn_in: u64) -> Score {
    let mut tracker = Tracker::new(config).unwrap();
    let mut score = Score { confirmed_at: vec![None; world.targets.len()], ..Score::default() };
    let mut far_since: std::collections::HashMap<u64, u64> = Default::default();
    let mut long: std::collections::HashSet<u64> = Default::default();
    for k in 0..scans {
        let (scan, truth) = world.next();
        let report = tracker.step(&scan).unwrap();
        let mut nees_k = Vec::new();
        for (ti, g) in truth.iter().enumerate() {
            let best = report
                .tracks
                .iter()
                .filter(|t| t.status.is_confirmed())
                .min_by(|a, b| dist(a, g).total_cmp(&dist(b, g)));
            if let Some(t) = best.filter(|t| dist(t, g) < 2.0) {
                score.confirmed_at[ti].get_or_insert(k);
                if k >= burn_in {
                    let e = t.position() - Vector::<2>::new(g.s[0], g.s[2]);
                    score.sq_err.push(e.norm_squared());
                    let p = t.position_cov();
                    nees_k.push(e.dot(&p.cholesky().unwrap().solve(&e)));
                    score.trace.push(p.trace());
                }
            }
        }
        if k >= burn_in {
            score.nees.push(nees_k);
        }
        for t in report.tracks.iter().filter(|t| t.status.is_confirmed()) {
            let far = truth.iter().all(|g| dist(t, g) > 5.0);
            if far {
                let since = *far_since.entry(t.id).or_insert(k);
                if (k - since) as f64 * DT > 1.0 {
                    long.insert(t.id);
                }
            } else {
                far_since.remove(&t.id);
            }
        }
    }
    score.spurious_long = long.len();
    score
}

/// The steady-state position error the KF reaches with perfect association: sqrt(trace P_xy)
/// of the Riccati recursion of the same model and noise (the noise-limited RMSE).
fn noise_limited_rmse(world: &World) -> f64 {
    let model = ConstantVelocity {
        accel_var_x: world.accel_sigma[0].powi(2),
        accel_var_y: world.accel_sigma[1].powi(2),
    };
    let sensor = PositionSensor::new(0, 2, Matrix::<2, 2>::identity() * world.sigma_m.powi(2));
    let mut g = Gaussian { mean: Vector::<4>::zeros(), cov: Matrix::<4, 4>::identity() * 100.0 };
    for _ in 0..500 {
        let p = kf::predict(&model, &g, &Vector::<0>::zeros(), DT).unwrap();
        g = kf::update(&sensor, &p, &Vector::<2>::zeros()).unwrap().posterior;
    }
    (g.cov[(0, 0)] + g.cov[(2, 2)]).sqrt()
}

#[test]
fn targets_on_lanes_are_recovered_with_noise_limited_error_and_consistent_nees() {
    const RUNS: u64 = 20;
    const SCANS: u64 = 100;
    const BURN_IN: u64 = 30;
    let mut all_sq = Vec::new();
    let mut nees_by_scan: Vec<Vec<f64>> = vec![Vec::new(); (SCANS - BURN_IN) as usize];
    let mut expected = 0.0;
    for seed in 0..RUNS {
        let mut world = World::lanes(seed, 4);
        expected = noise_limited_rmse(&world);
        let cfg = matched_config(&world);
        let s = run(&mut world, cfg, SCANS, BURN_IN);
        for (ti, c) in s.confirmed_at.iter().enumerate() {
            // Born on scan 0 or 1 (Pd 0.9), 3 of 4 looks: confirmed within 6 scans.
            assert!(c.is_some_and(|k| k <= 6), "seed {seed} target {ti}: confirmed at {c:?}");
        }
        assert_eq!(s.spurious_long, 0, "seed {seed}: spurious confirmed tracks lasting > 1 s");
        all_sq.extend(s.sq_err);
        for (k, v) in s.nees.into_iter().enumerate() {
            nees_by_scan[k].extend(v);
        }
    }
    let rmse = (all_sq.iter().sum::<f64>() / all_sq.len() as f64).sqrt();
    eprintln!("lanes: position RMSE {rmse:.3} m, noise-limited {expected:.3} m");
    assert!(
        rmse < 1.2 * expected && rmse > 0.8 * expected,
        "RMSE {rmse} vs noise-limited {expected}"
    );
    // Average NEES per scan over the runs' target tracks against the 95 % band of its mean.
    let mut inside = 0;
    let mut mean_all = 0.0;
    for v in &nees_by_scan {
        let (lo, hi) = nees_mean_band(2, v.len(), 0.95).unwrap();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        mean_all += m / nees_by_scan.len() as f64;
        inside += usize::from(m >= lo && m <= hi);
    }
    let frac = inside as f64 / nees_by_scan.len() as f64;
    eprintln!(
        "lanes: mean position NEES {mean_all:.3} (dof 2), {:.0} % of scans in the 95 % band",
        100.0 * frac
    );
    assert!(frac >= 0.85, "only {frac} of the scans have their average NEES in the 95 % band");
}

#[test]
fn jpda_recovers_the_lanes_too() {
    let mut world = World::lanes(3, 4);
    let mut cfg = matched_config(&world);
    cfg.association = Some(Association::Jpda);
    let expected = noise_limited_rmse(&world);
    let s = run(&mut world, cfg, 100, 30);
    assert!(s.confirmed_at.iter().all(|c| c.is_some_and(|k| k <= 6)), "{:?}", s.confirmed_at);
    assert_eq!(s.spurious_long, 0);
    let rmse = (s.sq_err.iter().sum::<f64>() / s.sq_err.len() as f64).sqrt();
    assert!(rmse < 1.3 * expected, "JPDA RMSE {rmse} vs {expected}");
}

#[test]
fn the_thesis_method_confirms_clutter_at_once() {
    let mut cfg = TrackerConfig { method: Method::Thesis, ..TrackerConfig::default() };
    cfg.thesis.position_sigma_m = 0.5;
    let mut world = World::lanes(5, 4);
    world.clutter_per_scan = 10;
    let mut thesis = Tracker::new(cfg).unwrap();
    let mut ours = Tracker::new(matched_config(&world)).unwrap();
    let confirmations = |t: &mut Tracker, scan: &Scan| {
        let events = t.step(scan).unwrap().events;
        events.iter().filter(|e| matches!(e, TrackEvent::Confirmed { .. })).count()
    };
    let (mut thesis_confirmed, mut ours_confirmed) = (0, 0);
    for _ in 0..50 {
        let (scan, _) = world.next();
        thesis_confirmed += confirmations(&mut thesis, &scan);
        ours_confirmed += confirmations(&mut ours, &scan);
    }
    // One-point initiation: every clutter detection is a confirmed track (about 10 per scan).
    assert!(thesis_confirmed > 150, "{thesis_confirmed}");
    assert!(ours_confirmed < 20, "{ours_confirmed}");
}

/// Two targets side by side at 10 m/s, 3 m apart laterally, converging smoothly (a Gaussian
/// bump, lateral acceleration at most 1.25 m/s^2) to [`LATERAL_GAP_M`] at t = 8 s and diverging
/// again. NN lets both tracks take the same detection, so they
/// coalesce onto one target; GNN keeps one track per target. Returns (scans with both first
/// tracks on distinct targets, scans checked).
/// Lateral gap of the close pair, m (two detection sigmas).
const LATERAL_GAP_M: f64 = 0.5;

fn close_pair(assoc: Association, seed: u64) -> (usize, usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 0.3).unwrap();
    let mut cfg = TrackerConfig { association: Some(assoc), ..TrackerConfig::default() };
    cfg.motion.accel_sigma_y_mps2 = 1.0;
    let mut tracker = Tracker::new(cfg).unwrap();
    let truth = |k: u64| {
        let t = k as f64 * DT;
        let u = (t - 8.0) / 2.0;
        let gap = LATERAL_GAP_M + (3.0 - LATERAL_GAP_M) * (1.0 - (-u * u).exp());
        [(10.0 * t, 0.0), (10.0 * t, gap)]
    };
    let mut first: Vec<u64> = Vec::new();
    let (mut good, mut checked) = (0, 0);
    for k in 0..160u64 {
        let stamp = Timestamp::from_nanos(k as i64 * 100_000_000);
        let dets = truth(k)
            .iter()
            .map(|(x, y)| {
                position(
                    stamp,
                    "cam",
                    x + noise.sample(&mut rng),
                    y + noise.sample(&mut rng),
                    0.3,
                    "car",
                )
            })
            .collect();
        let report =
            tracker.step(&Scan { stamp, sensor: SensorId::new("cam"), detections: dets }).unwrap();
        if k == 10 {
            first =
                report.tracks.iter().filter(|t| t.status.is_confirmed()).map(|t| t.id).collect();
            assert_eq!(first.len(), 2, "two confirmed tracks before they meet");
        }
        if k > 10 {
            let pos: Vec<Vector<2>> = first
                .iter()
                .filter_map(|id| report.tracks.iter().find(|t| t.id == *id).map(|t| t.position()))
                .collect();
            let [a, b] = truth(k);
            let near = |p: &Vector<2>, q: (f64, f64)| (p - Vector::<2>::new(q.0, q.1)).norm() < 1.5;
            let ok = pos.len() == 2
                && ((near(&pos[0], a) && near(&pos[1], b))
                    || (near(&pos[0], b) && near(&pos[1], a)));
            good += usize::from(ok);
            checked += 1;
        }
    }
    (good, checked)
}

#[test]
fn gnn_keeps_close_targets_apart_where_nn_coalesces() {
    let (mut gnn, mut nn, mut total) = (0, 0, 0);
    for seed in 0..6 {
        let (g, n) = (close_pair(Association::Gnn, seed), close_pair(Association::Nn, seed));
        gnn += g.0;
        nn += n.0;
        total += g.1;
    }
    eprintln!(
        "close pair: both tracks on distinct targets in {gnn}/{total} scans (GNN), {nn}/{total} (NN)"
    );
    assert!(gnn as f64 >= 0.95 * total as f64, "GNN {gnn}/{total}");
    assert!((nn as f64) < 0.85 * total as f64, "NN {nn}/{total} vs GNN {gnn}");
}

#[test]
fn a_stationary_target_is_kept() {
    let mut world = World::lanes(9, 1);
    world.targets[0].s = [5.0, 0.0, 5.0, 0.0];
    world.accel_sigma = [0.0, 0.0];
    world.clutter_per_scan = 2;
    let mut tracker = Tracker::new(TrackerConfig::default()).unwrap();
    let mut id = None;
    for k in 0..600 {
        let (scan, _) = world.next();
        let r = tracker.step(&scan).unwrap();
        let near: Vec<&Track> = r
            .tracks
            .iter()
            .filter(|t| {
                t.status.is_confirmed() && (t.position() - Vector::<2>::new(5.0, 5.0)).norm() < 1.0
            })
            .collect();
        if k >= 10 {
            assert_eq!(near.len(), 1, "scan {k}");
            assert_eq!(
                *id.get_or_insert(near[0].id),
                near[0].id,
                "scan {k}: the base station's track changed"
            );
        }
    }
    let t = tracker.tracks().iter().find(|t| Some(t.id) == id).unwrap();
    assert!(t.velocity().norm() < 0.5, "{:?}", t.velocity());
}

#[test]
fn a_radar_only_target_is_tracked_with_its_range_rate() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let radar = Pose2::new(0.0, -5.0, std::f64::consts::FRAC_PI_2);
    let (sr, sa, sv) = (0.3, 0.01, 0.1);
    let cov = Matrix::<3, 3>::from_diagonal(&Vector::<3>::new(sr * sr, sa * sa, sv * sv));
    let n = Normal::new(0.0, 1.0).unwrap();
    let mut tracker = Tracker::new(TrackerConfig::default()).unwrap();
    let mut sq = Vec::new();
    for k in 0..80 {
        let stamp = Timestamp::from_nanos(k as i64 * 100_000_000);
        let (x, y, vx, vy) = (-20.0 + 8.0 * k as f64 * DT, 25.0, 8.0, 0.0);
        let (dx, dy) = (x - 0.0, y + 5.0);
        let r = f64::hypot(dx, dy);
        let det = Detection {
            systematic_cov: None,
            stamp,
            sensor: SensorId::new("radar1"),
            class: "unknown".into(),
            score: 1.0,
            measurement: DetectionMeasurement::Radar {
                enu_from_radar: radar,
                range_m: r + sr * n.sample(&mut rng),
                azimuth_rad: dy.atan2(dx) - radar.yaw + sa * n.sample(&mut rng),
                range_rate_mps: Some((dx * vx + dy * vy) / r + sv * n.sample(&mut rng)),
                cov,
            },
        };
        let rep = tracker
            .step(&Scan { stamp, sensor: SensorId::new("radar1"), detections: vec![det] })
            .unwrap();
        assert!(rep.tracks.len() <= 1);
        if k >= 30 {
            let t = &rep.tracks[0];
            assert!(t.status.is_confirmed());
            assert_eq!(t.class(), "unknown");
            sq.push((t.position() - Vector::<2>::new(x, y)).norm_squared());
            assert!((t.velocity() - Vector::<2>::new(vx, vy)).norm() < 1.5, "{:?}", t.velocity());
        }
    }
    let rmse = (sq.iter().sum::<f64>() / sq.len() as f64).sqrt();
    // Cross-range sigma 0.01 rad x ~30 m = 0.3 m, range 0.3 m: the filter does better than one return.
    assert!(rmse < 0.4, "radar-only RMSE {rmse}");
}

#[test]
fn a_late_scan_is_an_outcome_and_changes_nothing() {
    let mut tracker = Tracker::new(TrackerConfig::default()).unwrap();
    let at = |s: i64| Timestamp::from_nanos(s * 100_000_000);
    let scan = |k: i64| Scan {
        stamp: at(k),
        sensor: SensorId::new("cam"),
        detections: vec![position(at(k), "cam", k as f64, 0.0, 0.3, "car")],
    };
    tracker.step(&scan(0)).unwrap();
    tracker.step(&scan(2)).unwrap();
    let before = tracker.tracks().to_vec();
    let r = tracker.step(&scan(1)).unwrap();
    assert!(r.stats.late);
    assert!(matches!(r.events[..], [TrackEvent::LateScan { .. }]));
    assert_eq!(tracker.late_scans(), 1);
    assert_eq!(tracker.tracks(), &before[..]);
    // Same stamp again (another sensor at the same instant) is not late.
    let same = Scan { stamp: at(2), sensor: SensorId::new("cam2"), detections: vec![] };
    assert!(!tracker.step(&same).unwrap().stats.late);
}

#[test]
fn bad_detections_are_counted_never_a_panic() {
    let mut tracker = Tracker::new(TrackerConfig::default()).unwrap();
    let stamp = Timestamp::from_nanos(0);
    let mut dets = vec![
        position(stamp, "cam", f64::NAN, 0.0, 0.3, "car"),
        position(stamp, "cam", 1.0, 0.0, 0.3, "car"),
    ];
    let mut bad_cov = position(stamp, "cam", 5.0, 0.0, 0.3, "car");
    bad_cov.measurement = DetectionMeasurement::Position {
        position: Point2::new(5.0, 0.0),
        cov: Matrix::<2, 2>::new(1.0, 2.0, 2.0, 1.0),
    };
    dets.push(bad_cov);
    let radar = |range: f64, rate: Option<f64>| Detection {
        systematic_cov: None,
        stamp,
        sensor: SensorId::new("cam"),
        class: "unknown".into(),
        score: 1.0,
        measurement: DetectionMeasurement::Radar {
            enu_from_radar: Pose2::identity(),
            range_m: range,
            azimuth_rad: 0.1,
            range_rate_mps: rate,
            cov: Matrix::<3, 3>::identity() * 0.01,
        },
    };
    dets.push(radar(-1.0, None));
    dets.push(radar(10.0, Some(f64::INFINITY)));
    dets.push(radar(20.0, None));
    let r = tracker.step(&Scan { stamp, sensor: SensorId::new("cam"), detections: dets }).unwrap();
    assert_eq!(r.stats.rejected, 4);
    let rejected: Vec<usize> = r
        .events
        .iter()
        .filter_map(|e| match e {
            TrackEvent::DetectionRejected { index, .. } => Some(*index),
            _ => None,
        })
        .collect();
    assert_eq!(rejected, vec![0, 2, 3, 4]);
    assert_eq!(r.tracks.len(), 2);
    assert!(r.tracks.iter().all(|t| t.state.is_finite()));
    // A detection of another sensor or stamp inside a scan is an error naming it.
    let wrong = Scan {
        stamp,
        sensor: SensorId::new("cam"),
        detections: vec![position(Timestamp::from_nanos(5), "cam", 0.0, 0.0, 1.0, "car")],
    };
    assert!(matches!(tracker.step(&wrong), Err(Error::Scan { index: 0, .. })));
    let other = Scan {
        stamp,
        sensor: SensorId::new("cam"),
        detections: vec![position(stamp, "radar", 0.0, 0.0, 1.0, "car")],
    };
    assert!(matches!(tracker.step(&other), Err(Error::Scan { index: 0, .. })));
}

#[test]
fn the_gate_is_the_chi_square_quantile() {
    // A detection just inside the 99 % gate of a fresh track is taken, one just outside is not.
    let cfg: TrackerConfig =
        config::load("[initiator]\nvx_sigma_mps = 0.001\nvy_sigma_mps = 0.001").unwrap();
    let gamma = chi2_quantile(0.99, 2).unwrap();
    for (scale, taken) in [(0.99, true), (1.01, false)] {
        let mut tracker = Tracker::new(cfg).unwrap();
        let s0 = Timestamp::ZERO;
        tracker
            .step(&Scan {
                stamp: s0,
                sensor: SensorId::new("c"),
                detections: vec![position(s0, "c", 0.0, 0.0, 1.0, "car")],
            })
            .unwrap();
        // S = P + R = 2 I (no time passes): d^2 = x^2 / 2.
        let x = (scale * gamma * 2.0f64).sqrt();
        let r = tracker
            .step(&Scan {
                stamp: s0,
                sensor: SensorId::new("c"),
                detections: vec![position(s0, "c", x, 0.0, 1.0, "car")],
            })
            .unwrap();
        assert_eq!(r.stats.updated == 1, taken, "scale {scale}");
    }
}

/// A car accelerating at 3 m/s^2 from rest for 8 s: constant acceleration follows it with one
/// confirmed track; constant velocity tuned for cruising traffic (0.5 m/s^2) lags until the car
/// leaves its gate and the track breaks (another is confirmed), or at best follows it with a
/// larger error.
#[test]
fn constant_acceleration_follows_an_accelerating_car() {
    // (confirmed track ids seen after 2 s, position RMSE of the nearest confirmed track then).
    let run_model = |model: MotionKind| {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let noise = Normal::new(0.0, 0.3).unwrap();
        let mut cfg = TrackerConfig::default();
        cfg.motion.model = model;
        cfg.motion.accel_sigma_x_mps2 = 0.5;
        cfg.motion.accel_sigma_y_mps2 = 0.5;
        cfg.motion.jerk_sigma_x_mps3 = 0.5;
        cfg.motion.jerk_sigma_y_mps3 = 0.5;
        let mut tracker = Tracker::new(cfg).unwrap();
        let (mut sq, mut ids) = (Vec::new(), std::collections::BTreeSet::<u64>::new());
        for k in 0..80u64 {
            let t = k as f64 * DT;
            let truth = Vector::<2>::new(1.5 * t * t, 2.0);
            let stamp = Timestamp::from_nanos(k as i64 * 100_000_000);
            let det = position(
                stamp,
                "cam",
                truth[0] + noise.sample(&mut rng),
                truth[1] + noise.sample(&mut rng),
                0.3,
                "car",
            );
            let r = tracker
                .step(&Scan { stamp, sensor: SensorId::new("cam"), detections: vec![det] })
                .unwrap();
            if k >= 20 {
                ids.extend(r.tracks.iter().filter(|t| t.status.is_confirmed()).map(|t| t.id));
                let errors = r
                    .tracks
                    .iter()
                    .filter(|t| t.status.is_confirmed())
                    .map(|t| (t.position() - truth).norm_squared());
                if let Some(e) = errors.min_by(f64::total_cmp) {
                    sq.push(e);
                }
                if model == MotionKind::Ca {
                    assert!(r.tracks.iter().all(|t| matches!(t.state, TrackState::Ca(_))));
                }
            }
        }
        (ids.len(), (sq.iter().sum::<f64>() / sq.len().max(1) as f64).sqrt())
    };
    let (cv, ca) = (run_model(MotionKind::Cv), run_model(MotionKind::Ca));
    eprintln!(
        "accelerating car: CV {} confirmed tracks, RMSE {:.3} m; CA {}, RMSE {:.3} m",
        cv.0, cv.1, ca.0, ca.1
    );
    assert_eq!(ca.0, 1, "CA broke the track");
    assert!(ca.1 < 0.3, "CA RMSE {}", ca.1);
    assert!(cv.0 > 1 || cv.1 > 1.5 * ca.1, "CV {cv:?} vs CA {ca:?}");
}

#[test]
fn constant_acceleration_recovers_the_lanes() {
    let mut world = World::lanes(4, 4);
    let mut cfg = matched_config(&world);
    cfg.motion.model = MotionKind::Ca;
    // The truth's acceleration (sigma 1 and 0.05 m/s^2) is redrawn every 0.1 s: a jerk of
    // about sqrt(2) sigma / 0.1 s.
    cfg.motion.jerk_sigma_x_mps3 = 14.0;
    cfg.motion.jerk_sigma_y_mps3 = 0.7;
    let expected = noise_limited_rmse(&world);
    let s = run(&mut world, cfg, 100, 30);
    assert!(s.confirmed_at.iter().all(|c| c.is_some_and(|k| k <= 6)), "{:?}", s.confirmed_at);
    assert_eq!(s.spurious_long, 0);
    let rmse = (s.sq_err.iter().sum::<f64>() / s.sq_err.len() as f64).sqrt();
    eprintln!("lanes, constant acceleration: RMSE {rmse:.3} m (CV noise-limited {expected:.3} m)");
    // A worse model of this truth (white acceleration) than CV, so less accurate, but bounded.
    assert!(rmse < 2.0 * expected, "CA lanes RMSE {rmse} vs {expected}");
}

/// One car (5 m/s east) seen by two cameras whose calibrations disagree by 1 m along the road
/// (each 0.2 m noise, 10 Hz, interleaved): the longest time, s, any confirmed track other than
/// the oldest lived beside it (a duplicate), with the merger on or off.
fn longest_duplicate_s(merger: bool, seed: u64) -> f64 {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 0.2).unwrap();
    let mut cfg = TrackerConfig::default();
    cfg.merger.enabled = merger;
    let mut tracker = Tracker::new(cfg).unwrap();
    let mut confirmed_since: std::collections::BTreeMap<u64, f64> = Default::default();
    let mut longest: f64 = 0.0;
    for k in 0..300u64 {
        let (sensor, bias) = if k % 2 == 0 { ("cam_a", 0.0) } else { ("cam_b", 1.0) };
        let t = k as f64 * 0.05;
        let stamp = Timestamp::from_nanos(k as i64 * 50_000_000);
        let x = 5.0 * t + bias + noise.sample(&mut rng);
        let det = position(stamp, sensor, x, noise.sample(&mut rng), 0.2, "car");
        let scan = Scan { stamp, sensor: SensorId::new(sensor), detections: vec![det] };
        let report = tracker.step(&scan).unwrap();
        let live: Vec<u64> =
            report.tracks.iter().filter(|t| t.status.is_confirmed()).map(|t| t.id).collect();
        confirmed_since.retain(|id, _| live.contains(id));
        for id in &live {
            confirmed_since.entry(*id).or_insert(t);
        }
        let oldest = live.iter().min().copied();
        for (id, since) in &confirmed_since {
            if Some(*id) != oldest {
                longest = longest.max(t - since);
            }
        }
    }
    longest
}

#[test]
fn two_cameras_disagreeing_give_one_track_with_the_merger() {
    for seed in 0..4 {
        let (on, off) = (longest_duplicate_s(true, seed), longest_duplicate_s(false, seed));
        eprintln!("seed {seed}: longest duplicate {on:.2} s merged, {off:.2} s without merging");
        assert!(on < 1.0, "seed {seed}: a duplicate lived {on:.2} s beside the track");
        assert!(
            off > 5.0,
            "seed {seed}: without merging the duplicate should persist ({off:.2} s)"
        );
    }
}

/// A stationary object seen 300 times by one camera whose calibration puts every detection off
/// by the same bias `b ~ N(0, F)` (redrawn per run) plus white noise: the filter's own
/// covariance shrinks as if the bias averaged away (its NEES far above the band), while the
/// covariance the track reports (`reported_xy_vxvy`, the detections' `systematic_cov` added)
/// is never overconfident (NEES at most the Monte-Carlo band's top). Two such cameras with
/// independent biases: the floor is their information sum (half of either alone).
#[test]
fn the_reported_covariance_keeps_a_shared_bias() {
    let runs = 200;
    let f = Matrix::<2, 2>::new(0.09, 0.02, 0.02, 0.04);
    let chol = f.cholesky().unwrap().l();
    let noise_sigma = 0.3;
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let normal = Normal::new(0.0, 1.0).unwrap();
    let (mut nees_reported, mut nees_filter) = (0.0, 0.0);
    for _ in 0..runs {
        let b = chol * Vector::<2>::new(normal.sample(&mut rng), normal.sample(&mut rng));
        let mut tracker = Tracker::new(TrackerConfig::default()).unwrap();
        for k in 0..300u64 {
            let stamp = Timestamp::from_nanos(k as i64 * 100_000_000);
            let e =
                Vector::<2>::new(normal.sample(&mut rng), normal.sample(&mut rng)) * noise_sigma;
            let mut d = position(stamp, "cam", 5.0 + b.x + e.x, 5.0 + b.y + e.y, 0.0, "car");
            d.measurement = DetectionMeasurement::Position {
                position: Point2::new(5.0 + b.x + e.x, 5.0 + b.y + e.y),
                cov: Matrix::<2, 2>::identity() * noise_sigma.powi(2) + f,
            };
            d.systematic_cov = Some(f);
            let scan = Scan { stamp, sensor: SensorId::new("cam"), detections: vec![d] };
            tracker.step(&scan).unwrap();
        }
        let t = tracker.tracks().iter().find(|t| t.status.is_confirmed()).unwrap();
        let err = t.position() - Vector::<2>::new(5.0, 5.0);
        let (_, reported) = t.reported_xy_vxvy();
        let p = reported.fixed_view::<2, 2>(0, 0).into_owned();
        nees_reported += (err.transpose() * p.try_inverse().unwrap() * err)[0];
        nees_filter += (err.transpose() * t.position_cov().try_inverse().unwrap() * err)[0];
    }
    let (lo, hi) = nees_mean_band(2, runs, 0.99).unwrap();
    let (reported, filter) = (nees_reported / runs as f64, nees_filter / runs as f64);
    assert!(
        reported >= lo && reported <= hi,
        "reported NEES {reported:.2} not in [{lo:.2}, {hi:.2}]"
    );
    assert!(filter > hi, "the filter's own NEES {filter:.2} should be far above {hi:.2}");
}

/// The floor of two sensors with independent biases is their information sum, and a sensor
/// whose last detection is older than `SYSTEMATIC_MEMORY_S` no longer counts.
#[test]
fn the_systematic_floor_fuses_sensors_and_forgets_old_ones() {
    let f = Matrix::<2, 2>::identity() * 0.04;
    let mut tracker = Tracker::new(TrackerConfig::default()).unwrap();
    let step = |k: i64, sensor: &str, tracker: &mut Tracker| {
        let stamp = Timestamp::from_nanos(k * 100_000_000);
        let mut d = position(stamp, sensor, 5.0, 5.0, 0.3, "car");
        d.systematic_cov = Some(f);
        tracker.step(&Scan { stamp, sensor: SensorId::new(sensor), detections: vec![d] }).unwrap();
    };
    for k in 0..20 {
        step(2 * k, "cam1", &mut tracker);
        step(2 * k + 1, "cam2", &mut tracker);
    }
    let t = &tracker.tracks()[0];
    let both = t.systematic_cov().unwrap();
    assert!((both - f * 0.5).norm() < 1e-12, "{both}");
    // cam1 goes on alone for more than the memory: cam2's bias no longer pins the track.
    let gap = (SYSTEMATIC_MEMORY_S / 0.1).ceil() as i64 + 2;
    for k in 40..40 + gap {
        step(k, "cam1", &mut tracker);
    }
    let one = tracker.tracks()[0].systematic_cov().unwrap();
    assert!((one - f).norm() < 1e-12, "{one}");
}

/// A moving object: the stamp's uncertainty (`stamp_sigma_s`, mostly a clock offset every
/// detection of the sensor shares) joins the systematic covariance along the motion,
/// `v v^T sigma_t^2`, and nothing across it.
#[test]
fn a_clock_offset_is_systematic_along_the_motion() {
    let f = Matrix::<2, 2>::identity() * 0.01;
    let cfg = TrackerConfig::default();
    let sigma_t = cfg.stamp_sigma_s.0;
    let mut tracker = Tracker::new(cfg).unwrap();
    for k in 0..100i64 {
        let stamp = Timestamp::from_nanos(k * 100_000_000);
        let mut d = position(stamp, "cam", 10.0 * k as f64 * 0.1, 3.0, 0.1, "car");
        d.systematic_cov = Some(f);
        tracker.step(&Scan { stamp, sensor: SensorId::new("cam"), detections: vec![d] }).unwrap();
    }
    let t = &tracker.tracks()[0];
    let v = t.velocity();
    assert!((v.x - 10.0).abs() < 0.2 && v.y.abs() < 0.2, "{v:?}");
    let s = t.systematic_cov().unwrap();
    let along = s[(0, 0)] - f[(0, 0)];
    let expected = v.x * v.x * sigma_t * sigma_t;
    assert!((along - expected).abs() < 0.05 * expected, "along {along}, expected {expected}");
    assert!((s[(1, 1)] - f[(1, 1)]).abs() < 0.05 * expected, "across {}", s[(1, 1)]);
}

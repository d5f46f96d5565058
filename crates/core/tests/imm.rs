//! The manoeuvring-target filters of the tracker (CTRV, the IMM of CV and CTRV) on a target
//! that drives straight, turns at a constant rate, then drives straight again (a test-local
//! generator seeded with ChaCha: random speed, heading, turn rate and direction per run, a
//! little along-track acceleration, camera positions with misses). Recovery: IMM's position
//! RMSE against CV's over the turn and the straights, the mode probabilities switching to CTRV
//! in the turn, the IMM's NEES in its Monte-Carlo band; and a property test of the IMM under
//! random inputs.

use infraloc_core::assoc::nees_mean_band;
use infraloc_core::frames::Point2;
use infraloc_core::linalg::{Matrix, Vector};
use infraloc_core::stream::SensorId;
use infraloc_core::time::Timestamp;
use infraloc_core::track::imm::{CTRV_MODE, CV_MODE, MarkovChain};
use infraloc_core::track::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Scan interval, s (a 10 Hz camera).
const DT: f64 = 0.1;
/// Straight, turn, straight: seconds of each phase.
const PHASES_S: [f64; 3] = [10.0, 6.0, 10.0];
/// Camera position noise, m.
const SIGMA_M: f64 = 0.3;
/// Detection probability.
const PD: f64 = 0.95;
/// The truth's along-track acceleration sigma (piecewise constant per scan), m/s^2.
const TRUTH_ACCEL_SIGMA: f64 = 0.3;
/// Scans excluded at the start (initiation and convergence).
const BURN_IN_S: f64 = 3.0;

/// Which phase a time belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    Straight,
    Turn,
}

/// One run's truth: per scan `(t, [x, y, vx, vy], omega, phase)`.
struct Truth {
    steps: Vec<(f64, [f64; 4], f64, Phase)>,
}

fn truth(seed: u64) -> Truth {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut speed = 8.0 + 7.0 * rng.random::<f64>();
    let mut heading = std::f64::consts::TAU * rng.random::<f64>();
    let sign = if rng.random::<f64>() < 0.5 { -1.0 } else { 1.0 };
    let turn_rate = sign * (0.15 + 0.2 * rng.random::<f64>());
    let accel = Normal::new(0.0, TRUTH_ACCEL_SIGMA).unwrap();
    let (mut x, mut y) = (0.0, 0.0);
    let total: f64 = PHASES_S.iter().sum();
    let n = (total / DT).round() as usize;
    let mut steps = Vec::with_capacity(n);
    for k in 0..n {
        let t = k as f64 * DT;
        let phase = if (PHASES_S[0]..PHASES_S[0] + PHASES_S[1]).contains(&t) {
            Phase::Turn
        } else {
            Phase::Straight
        };
        let w = if phase == Phase::Turn { turn_rate } else { 0.0 };
        steps.push((t, [x, y, speed * heading.cos(), speed * heading.sin()], w, phase));
        // Exact arc over the scan interval (fine sub-steps), then the speed change.
        const SUB: usize = 10;
        let h = DT / SUB as f64;
        for _ in 0..SUB {
            let mid = heading + 0.5 * w * h;
            x += speed * h * mid.cos();
            y += speed * h * mid.sin();
            heading += w * h;
        }
        speed = (speed + accel.sample(&mut rng) * DT).max(1.0);
    }
    Truth { steps }
}

/// Per-scan scores of one run of one tracker configuration.
#[derive(Default)]
struct RunScore {
    /// (phase, squared position error) per scan after the burn-in with a confirmed track.
    sq_err: Vec<(Phase, f64)>,
    /// (scan index, 4-D NEES of x, y, vx, vy) after the burn-in.
    nees: Vec<(usize, f64)>,
    /// (phase, the CTRV mode probability) per scan after the burn-in (IMM only).
    mu_ctrv: Vec<(Phase, f64)>,
}

fn run(seed: u64, model: MotionKind) -> RunScore {
    let mut cfg = TrackerConfig::default();
    cfg.motion.model = model;
    run_on(&truth(seed), cfg, seed)
}

/// Under JPDA the IMM's modes are updated with every gated detection (the PDA-weighted
/// update): through the turn it still beats CV, and on the straights it stays close to it.
#[test]
fn imm_under_jpda_beats_cv_in_the_turn() {
    const RUNS: u64 = 10;
    let runs = |model: MotionKind| -> Vec<RunScore> {
        (100..100 + RUNS)
            .map(|seed| {
                let mut cfg = TrackerConfig::default();
                cfg.motion.model = model;
                cfg.association = Some(Association::Jpda);
                run_on(&truth(seed), cfg, seed)
            })
            .collect()
    };
    let (cv, imm) = (runs(MotionKind::Cv), runs(MotionKind::Imm));
    let (cv_turn, imm_turn) = (rmse(&cv, Phase::Turn), rmse(&imm, Phase::Turn));
    let (cv_straight, imm_straight) = (rmse(&cv, Phase::Straight), rmse(&imm, Phase::Straight));
    eprintln!(
        "JPDA, {RUNS} runs, position RMSE turn / straight: CV {cv_turn:.3} / {cv_straight:.3} m, \
         IMM {imm_turn:.3} / {imm_straight:.3} m"
    );
    assert!(imm_turn < cv_turn, "IMM {imm_turn} vs CV {cv_turn}");
    assert!(imm_straight < 1.5 * cv_straight, "IMM {imm_straight} vs CV {cv_straight}");
}

fn run_on(truth: &Truth, mut cfg: TrackerConfig, seed: u64) -> RunScore {
    // The detections here are stamped at their exact sample times: no stamp uncertainty.
    cfg.stamp_sigma_s = infraloc_core::track::config::StampSigma(0.0);
    let mut tracker = Tracker::new(cfg).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let noise = Normal::new(0.0, SIGMA_M).unwrap();
    let mut score = RunScore::default();
    for (k, (t, s, _w, phase)) in truth.steps.iter().enumerate() {
        let stamp = Timestamp::from_nanos((*t * 1e9).round() as i64);
        let sensor = SensorId::new("cam");
        let mut detections = Vec::new();
        if rng.random::<f64>() < PD {
            detections.push(Detection {
                systematic_cov: None,
                stamp,
                sensor: sensor.clone(),
                class: "car".into(),
                score: 0.9,
                measurement: DetectionMeasurement::Position {
                    position: Point2::new(
                        s[0] + noise.sample(&mut rng),
                        s[1] + noise.sample(&mut rng),
                    ),
                    cov: Matrix::<2, 2>::identity() * SIGMA_M * SIGMA_M,
                },
            });
        }
        let report = tracker.step(&Scan { stamp, sensor, detections }).unwrap();
        if *t < BURN_IN_S {
            continue;
        }
        let truth_xy = Vector::<2>::new(s[0], s[1]);
        let Some(track) =
            report.tracks.iter().filter(|t| t.status.is_confirmed()).min_by(|a, b| {
                (a.position() - truth_xy).norm().total_cmp(&(b.position() - truth_xy).norm())
            })
        else {
            continue;
        };
        let (m, p) = track.xy_vxvy();
        let e = m - Vector::<4>::new(s[0], s[1], s[2], s[3]);
        score.sq_err.push((*phase, e.fixed_rows::<2>(0).norm_squared()));
        score.nees.push((k, e.dot(&p.cholesky().unwrap().solve(&e))));
        if let TrackState::Imm(imm) = &track.state {
            score.mu_ctrv.push((*phase, imm.probabilities()[CTRV_MODE]));
        }
    }
    score
}

fn rmse(s: &[RunScore], phase: Phase) -> f64 {
    let v: Vec<f64> =
        s.iter().flat_map(|r| r.sq_err.iter()).filter(|e| e.0 == phase).map(|e| e.1).collect();
    (v.iter().sum::<f64>() / v.len() as f64).sqrt()
}

fn mean_mu(s: &[RunScore], phase: Phase) -> f64 {
    let v: Vec<f64> =
        s.iter().flat_map(|r| r.mu_ctrv.iter()).filter(|e| e.0 == phase).map(|e| e.1).collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// The fraction of scans whose NEES averaged over the runs lies in its 95 % band (dof 4), and
/// the overall mean.
fn nees_in_band(s: &[RunScore]) -> (f64, f64) {
    let mut by_scan: std::collections::BTreeMap<usize, Vec<f64>> = Default::default();
    for r in s {
        for (k, n) in &r.nees {
            by_scan.entry(*k).or_default().push(*n);
        }
    }
    let (mut inside, mut mean) = (0usize, 0.0);
    for v in by_scan.values() {
        let (lo, hi) = nees_mean_band(4, v.len(), 0.95).unwrap();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        inside += usize::from(m >= lo && m <= hi);
        mean += m / by_scan.len() as f64;
    }
    (inside as f64 / by_scan.len() as f64, mean)
}

#[test]
fn imm_beats_cv_in_the_turn_switches_modes_and_stays_consistent() {
    const RUNS: u64 = 50;
    let cv: Vec<RunScore> = (0..RUNS).map(|s| run(s, MotionKind::Cv)).collect();
    let imm: Vec<RunScore> = (0..RUNS).map(|s| run(s, MotionKind::Imm)).collect();
    let ctrv: Vec<RunScore> = (0..RUNS).map(|s| run(s, MotionKind::Ctrv)).collect();
    let (cv_turn, cv_straight) = (rmse(&cv, Phase::Turn), rmse(&cv, Phase::Straight));
    let (imm_turn, imm_straight) = (rmse(&imm, Phase::Turn), rmse(&imm, Phase::Straight));
    let (ct_turn, ct_straight) = (rmse(&ctrv, Phase::Turn), rmse(&ctrv, Phase::Straight));
    let (mu_turn, mu_straight) = (mean_mu(&imm, Phase::Turn), mean_mu(&imm, Phase::Straight));
    let (imm_band, imm_nees) = nees_in_band(&imm);
    let (cv_band, cv_nees) = nees_in_band(&cv);
    let (ct_band, ct_nees) = nees_in_band(&ctrv);
    eprintln!(
        "{RUNS} runs, position RMSE turn / straight: CV {cv_turn:.3} / {cv_straight:.3} m, \
         CTRV {ct_turn:.3} / {ct_straight:.3} m, IMM {imm_turn:.3} / {imm_straight:.3} m; \
         IMM mean CTRV probability turn {mu_turn:.3}, straight {mu_straight:.3}; \
         NEES (dof 4) mean / in the 95 % band: CV {cv_nees:.2} / {cv_band:.2}, \
         CTRV {ct_nees:.2} / {ct_band:.2}, IMM {imm_nees:.2} / {imm_band:.2}"
    );
    assert!(imm_turn < cv_turn, "IMM {imm_turn} vs CV {cv_turn} in the turn");
    assert!(imm_straight < 1.5 * cv_straight, "IMM {imm_straight} vs CV {cv_straight} straight");
    assert!(
        mu_turn > 0.5 && mu_straight < 0.3,
        "CTRV mode {mu_turn} in the turn, {mu_straight} straight"
    );
    // Default noises are wider than this truth's: the IMM errs on the cautious side (mean NEES
    // below 4) where CV is overconfident through the turn (its NEES above 4).
    assert!(imm_nees < 4.0 && cv_nees > imm_nees, "NEES IMM {imm_nees}, CV {cv_nees}");
}

/// A target drawn from the IMM's own model (a Markov-switching CV / CTRV system with the
/// configured chain and noises): the IMM's NEES stays in its Monte-Carlo band.
#[test]
fn imm_nees_is_in_its_monte_carlo_band_on_its_own_model() {
    const RUNS: u64 = 50;
    const SCANS: usize = 300;
    let mut cfg = TrackerConfig::default();
    cfg.motion.model = MotionKind::Imm;
    let imm = cfg.motion.imm;
    let chain = MarkovChain::from_matrix(imm.transition, imm.transition_interval_s);
    let p = chain.over(DT);
    let mut scores = Vec::new();
    let mut ctrv_share = 0.0;
    for seed in 0..RUNS {
        let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
        let unit = Normal::new(0.0, 1.0).unwrap();
        let heading = std::f64::consts::TAU * rng.random::<f64>();
        let speed = 8.0 + 7.0 * rng.random::<f64>();
        let mut x = [0.0, speed * heading.cos(), 0.0, speed * heading.sin(), 0.0];
        let mut mode = CV_MODE;
        let mut steps = Vec::with_capacity(SCANS);
        for k in 0..SCANS {
            let phase = if mode == CTRV_MODE { Phase::Turn } else { Phase::Straight };
            steps.push((k as f64 * DT, [x[0], x[2], x[1], x[3]], x[4], phase));
            ctrv_share += f64::from(u8::from(mode == CTRV_MODE)) / (RUNS as f64 * SCANS as f64);
            // The mode's transition, then its noise (the piecewise-constant accelerations).
            let (sa, sw) = if mode == CTRV_MODE {
                let w = x[4];
                let (s, c) = (w * DT).sin_cos();
                let (ts, tc) = if w.abs() < 1e-9 { (DT, 0.0) } else { (s / w, (1.0 - c) / w) };
                let (vx, vy) = (x[1], x[3]);
                x = [
                    x[0] + ts * vx - tc * vy,
                    c * vx - s * vy,
                    x[2] + tc * vx + ts * vy,
                    s * vx + c * vy,
                    w,
                ];
                (imm.ctrv_accel_sigma_mps2, imm.ctrv_turn_accel_sigma_radps2)
            } else {
                x[0] += x[1] * DT;
                x[2] += x[3] * DT;
                (imm.cv_accel_sigma_mps2, 0.0)
            };
            for (pos, vel) in [(0, 1), (2, 3)] {
                let a = sa * unit.sample(&mut rng);
                x[pos] += 0.5 * a * DT * DT;
                x[vel] += a * DT;
            }
            x[4] += sw * DT * unit.sample(&mut rng);
            if rng.random::<f64>() < p[mode][1 - mode] {
                mode = 1 - mode;
            }
        }
        scores.push(run_on(&Truth { steps }, cfg, seed));
    }
    let (band, nees) = nees_in_band(&scores);
    let (mu_turn, mu_straight) = (mean_mu(&scores, Phase::Turn), mean_mu(&scores, Phase::Straight));
    eprintln!(
        "{RUNS} runs of the IMM's own model ({:.0} % of the time in CTRV): NEES (dof 4) mean \
         {nees:.2}, {:.0} % of scans in the 95 % band; CTRV probability {mu_turn:.3} in CTRV, \
         {mu_straight:.3} in CV",
        100.0 * ctrv_share,
        100.0 * band
    );
    assert!((nees - 4.0).abs() < 0.6, "mean NEES {nees}");
    assert!(band > 0.8, "{band} of the scans in the band");
    assert!(mu_turn > mu_straight + 0.2, "CTRV probability {mu_turn} vs {mu_straight}");
}

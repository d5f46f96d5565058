//! The tracker on Stone Soup's 20-target run (`tests/data/stonesoup/mtt20_seed42/`, copied from
//! `shared/fixtures/stonesoup/mtt20_seed42/`; see the workspace `tests/data/README.md`), with the
//! fixture's settings from its `scenario.json`: CV with q_x 0.5, q_y 0.001 (Stone Soup's
//! continuous white-noise acceleration, matched here by the velocity variance it adds per 0.1 s
//! step: sigma_a^2 = q / dt), measurement sigma 1 m, Mahalanobis gate 3 (d^2 = 9), velocity
//! priors 30 and 2 m/s, min_points 3, init_delete 2, delete 5.
//!
//! Asserted: every truth target is held by a confirmed track within 5 m on at least 90 % of the
//! scans after the first second; no confirmed track lies more than 5 m from every target for
//! longer than 1 s; the mean distance target -> nearest confirmed track (within 5 m) is no worse
//! than 10 % above Stone Soup's own tracks in `tracks.csv` scored the same way.

use std::collections::{BTreeMap, HashMap, HashSet};

use infraloc_core::assoc::chi2_cdf;
use infraloc_core::frames::Point2;
use infraloc_core::linalg::{Matrix, Vector};
use infraloc_core::stream::SensorId;
use infraloc_core::time::Timestamp;
use infraloc_core::track::{Detection, DetectionMeasurement, Scan, Tracker, TrackerConfig};

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/stonesoup/mtt20_seed42/");
const SCANS: usize = 200;
const DT: f64 = 0.1;
/// The matching distance of the fixture's MOT scoring, m.
const MATCH_M: f64 = 5.0;
/// Scans before scoring starts (one second: initiation).
const SETTLE: usize = 10;

fn rows(file: &str) -> (csv::StringRecord, Vec<csv::StringRecord>) {
    let mut r = csv::Reader::from_path(format!("{DIR}{file}")).unwrap();
    let header = r.headers().unwrap().clone();
    (header.clone(), r.records().map(|x| x.unwrap()).collect())
}

fn col(h: &csv::StringRecord, name: &str) -> usize {
    h.iter().position(|c| c == name).unwrap_or_else(|| panic!("column {name}"))
}

/// Per scan, (id, x, y) rows of a CSV with columns `scan`, `id_col`, `x`, `y`.
fn by_scan(file: &str, id_col: &str, x: &str, y: &str) -> Vec<Vec<(i64, f64, f64)>> {
    let (h, recs) = rows(file);
    let (s, i, xi, yi) = (col(&h, "scan"), col(&h, id_col), col(&h, x), col(&h, y));
    let mut out = vec![Vec::new(); SCANS];
    for r in recs {
        let k: usize = r[s].parse().unwrap();
        out[k].push((r[i].parse().unwrap(), r[xi].parse().unwrap(), r[yi].parse().unwrap()));
    }
    out
}

fn config() -> TrackerConfig {
    let mut c = TrackerConfig::default();
    c.gate_probability.0 = chi2_cdf(9.0, 2).unwrap();
    c.motion.accel_sigma_x_mps2 = (0.5 / DT).sqrt();
    c.motion.accel_sigma_y_mps2 = (0.001 / DT).sqrt();
    c.initiator.vx_sigma_mps = 30.0;
    c.initiator.vy_sigma_mps = 2.0;
    c.initiator.confirm_hits = 3;
    c.initiator.confirm_window = 32;
    c.deleter.tentative_misses = 2;
    c.deleter.coast_misses = 5;
    c.deleter.max_position_sigma_m = 50.0;
    c
}

/// Mean distance from each target to its nearest track within `MATCH_M` (after `SETTLE`), and
/// per target the fraction of scans it was matched.
fn score(
    truth: &[Vec<(i64, f64, f64)>],
    tracks: &[Vec<(i64, f64, f64)>],
) -> (f64, BTreeMap<i64, f64>) {
    let (mut sum, mut n) = (0.0, 0usize);
    let mut held: BTreeMap<i64, (usize, usize)> = BTreeMap::new();
    for k in SETTLE..SCANS {
        for &(id, x, y) in &truth[k] {
            let d =
                tracks[k].iter().map(|t| (t.1 - x).hypot(t.2 - y)).fold(f64::INFINITY, f64::min);
            let e = held.entry(id).or_default();
            e.1 += 1;
            if d <= MATCH_M {
                e.0 += 1;
                sum += d;
                n += 1;
            }
        }
    }
    (sum / n as f64, held.into_iter().map(|(id, (a, b))| (id, a as f64 / b as f64)).collect())
}

#[test]
fn every_stone_soup_target_gets_a_confirmed_track() {
    let dets = by_scan("detections.csv", "det_id", "z_x", "z_y");
    let truth = by_scan("truth.csv", "target_id", "x", "y");
    let theirs = by_scan("tracks.csv", "track_id", "x", "y");
    let mut tracker = Tracker::new(config()).unwrap();
    let sensor = SensorId::new("stonesoup");
    let mut ours = vec![Vec::new(); SCANS];
    let mut far_since: HashMap<u64, usize> = HashMap::new();
    let mut spurious: HashSet<u64> = HashSet::new();
    let mut ever_confirmed: HashSet<u64> = HashSet::new();
    let mut ever_far: HashSet<u64> = HashSet::new();
    for k in 0..SCANS {
        let stamp = Timestamp::from_nanos(k as i64 * 100_000_000);
        let detections = dets[k]
            .iter()
            .map(|&(_, x, y)| Detection {
                systematic_cov: None,
                stamp,
                sensor: sensor.clone(),
                class: "unknown".into(),
                score: 1.0,
                measurement: DetectionMeasurement::Position {
                    position: Point2::new(x, y),
                    cov: Matrix::<2, 2>::identity(),
                },
            })
            .collect();
        let report = tracker.step(&Scan { stamp, sensor: sensor.clone(), detections }).unwrap();
        for t in report.tracks.iter().filter(|t| t.status.is_confirmed()) {
            let p = t.position();
            ours[k].push((t.id as i64, p[0], p[1]));
            ever_confirmed.insert(t.id);
            let near = truth[k].iter().any(|g| (Vector::<2>::new(g.1, g.2) - p).norm() <= MATCH_M);
            if near {
                far_since.remove(&t.id);
            } else {
                ever_far.insert(t.id);
                let since = *far_since.entry(t.id).or_insert(k);
                if (k - since) as f64 * DT > 1.0 {
                    spurious.insert(t.id);
                }
            }
        }
    }
    let (our_err, our_held) = score(&truth, &ours);
    let (their_err, their_held) = score(&truth, &theirs);
    let worst = our_held.values().copied().fold(1.0, f64::min);
    let their_worst = their_held.values().copied().fold(1.0, f64::min);
    eprintln!(
        "stonesoup mtt20: {} tracks ever confirmed ({} Stone Soup), {} ever > 5 m from every target, \
         {} of them for > 1 s; target held >= {:.3} of scans \
         (Stone Soup {:.3}); mean matched distance {our_err:.3} m (Stone Soup {their_err:.3} m)",
        ever_confirmed.len(),
        theirs.iter().flatten().map(|t| t.0).collect::<HashSet<_>>().len(),
        ever_far.len(),
        spurious.len(),
        worst,
        their_worst
    );
    assert_eq!(our_held.len(), 20);
    for (id, f) in &our_held {
        assert!(*f >= 0.9, "target {id} held on only {f:.3} of the scans");
    }
    assert!(spurious.is_empty(), "spurious confirmed tracks lasting > 1 s: {spurious:?}");
    assert!(our_err <= 1.1 * their_err, "{our_err} vs Stone Soup {their_err}");
}

//! `infraloc bench`: short benchmarks a user runs on their own machine, and the workloads the
//! criterion benches (`cargo bench -p infraloc`) measure — the same code for both.
//!
//! Every figure is a median over batches measured in this run; nothing is hard-coded.

use std::hint::black_box;
use std::time::Instant;

use infraloc_core::assoc::Assigner;
use infraloc_core::assoc::bench_support::random_cost_matrix;
use infraloc_core::filter::{ekf, kf, kf_cv, ukf::Ukf};
use infraloc_core::models::{ConstantVelocity, KinematicBicycle, PositionSensor};
use infraloc_core::track::bench_support::{Corridor, confirmed_tracker};
use infraloc_core::{
    gaussian::Gaussian,
    linalg::{Matrix, Vector},
};

/// A constant-velocity KF predict + update workload (state 4, measurement 2).
#[derive(Debug, Clone)]
pub struct KfCvStep {
    model: ConstantVelocity,
    sensor: PositionSensor,
    est: Gaussian<4>,
    k: u64,
}

impl Default for KfCvStep {
    fn default() -> Self {
        Self {
            model: ConstantVelocity::new(1.0),
            sensor: PositionSensor::new(0, 2, Matrix::<2, 2>::identity() * 0.25),
            est: Gaussian { mean: Vector::<4>::zeros(), cov: Matrix::<4, 4>::identity() },
            k: 0,
        }
    }
}

impl KfCvStep {
    /// The next step's synthetic measurement.
    #[inline]
    fn next_z(&mut self) -> Vector<2> {
        self.k += 1;
        let t = self.k as f64 * 0.1;
        Vector::<2>::new(10.0 * t + (self.k % 7) as f64 * 0.1, 5.0 * t - (self.k % 5) as f64 * 0.1)
    }

    /// One predict (dt = 0.1 s) + update with a synthetic measurement, through the
    /// written-out `kf_cv`.
    #[inline]
    pub fn step(&mut self) {
        let z = self.next_z();
        let pred = kf_cv::predict(&self.model, &self.est, 0.1);
        if let Ok(pred) = pred
            && let Ok(up) = kf_cv::update(&self.sensor, &pred, black_box(&z))
        {
            self.est = up.posterior;
        }
    }

    /// [`KfCvStep::step`] through the generic `kf::predict` / `kf::update` (the same result; the
    /// path `kf_cv` replaces, measured beside it for the ratio).
    #[inline]
    pub fn step_generic(&mut self) {
        let z = self.next_z();
        let pred = kf::predict(&self.model, &self.est, &Vector::<0>::zeros(), 0.1);
        if let Ok(pred) = pred
            && let Ok(up) = kf::update(&self.sensor, &pred, black_box(&z))
        {
            self.est = up.posterior;
        }
    }
}

/// A kinematic-bicycle predict + position update workload, EKF or UKF.
#[derive(Debug, Clone)]
pub struct BicycleStep {
    model: KinematicBicycle,
    sensor: PositionSensor,
    est: Gaussian<4>,
    ukf: Option<Ukf>,
    k: u64,
}

impl BicycleStep {
    /// The EKF variant.
    pub fn ekf() -> Self {
        Self::new(None)
    }
    /// The UKF variant (default sigma-point parameters).
    pub fn ukf() -> Self {
        Self::new(Some(Ukf::default()))
    }
    fn new(ukf: Option<Ukf>) -> Self {
        Self {
            model: KinematicBicycle::new(1.4, 1.4, 0.5, 0.02).with_q_floor([1e-6; 4]),
            sensor: PositionSensor::new(0, 1, Matrix::<2, 2>::identity() * 0.25),
            est: Gaussian {
                mean: Vector::<4>::new(0.0, 0.0, 10.0, 0.0),
                cov: Matrix::<4, 4>::from_diagonal(&Vector::<4>::new(1.0, 1.0, 4.0, 0.1)),
            },
            ukf,
            k: 0,
        }
    }

    /// One predict (dt = 0.1 s, gentle steering) + position update.
    #[inline]
    pub fn step(&mut self) {
        self.k += 1;
        let u = Vector::<2>::new(0.1, 0.02 * ((self.k % 20) as f64 - 10.0) / 10.0);
        let z = Vector::<2>::new(self.est.mean[0] + 0.3, self.est.mean[1] - 0.2);
        let next = match &self.ukf {
            None => ekf::predict(&self.model, &self.est, black_box(&u), 0.1)
                .and_then(|p| ekf::update(&self.sensor, &p, black_box(&z))),
            Some(f) => f
                .predict(&self.model, &self.est, black_box(&u), 0.1)
                .and_then(|p| f.update(&self.sensor, &p, black_box(&z))),
        };
        if let Ok(up) = next {
            self.est = up.posterior;
        }
    }
}

/// Median microseconds of one tracker scan (predict + hypothesise + associate + update +
/// initiate + delete) on the multi-lane corridor of `targets` vehicles
/// (`core::track::bench_support`), over `scans` scans after the tracks are confirmed; the
/// scans are generated outside the timing.
pub fn tracker_scan_us(targets: usize, scans: usize) -> f64 {
    let mut corridor = Corridor::new(targets, 42 + targets as u64);
    let Ok(mut tracker) = confirmed_tracker(&mut corridor) else { return f64::NAN };
    let mut samples: Vec<f64> = (0..scans.max(1))
        .map(|_| {
            let scan = corridor.next_scan();
            let t0 = Instant::now();
            let updated = tracker.step(black_box(&scan)).map(|r| r.stats.updated);
            let us = t0.elapsed().as_nanos() as f64 / 1000.0;
            black_box(updated.ok());
            us
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

/// The unassigned cost of the GNN benchmark: every feasible pair of `random_cost_matrix`
/// (costs in [0, 30), about 75 % feasible) is eligible, the dense hard case the criterion bench
/// `gnn_dense` measures too.
pub const GNN_UNASSIGNED_COST: f64 = 15.0;

/// Median time per call of `f`, in nanoseconds: `batches` batches of `per_batch` calls each
/// after a warm-up batch.
pub fn median_ns(batches: usize, per_batch: usize, mut f: impl FnMut()) -> f64 {
    for _ in 0..per_batch {
        f();
    }
    let mut samples: Vec<f64> = (0..batches.max(1))
        .map(|_| {
            let t0 = Instant::now();
            for _ in 0..per_batch {
                f();
            }
            t0.elapsed().as_nanos() as f64 / per_batch as f64
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[samples.len() / 2]
}

/// Seconds of sensor log processed per second of wall time by the passive localizer (method
/// infraloc, EKF) on the 40 mph scenario, median over `runs` runs. The log is simulated once
/// beforehand; only localization is timed.
pub fn passive_realtime_factor(runs: usize) -> f64 {
    let Ok(scenario) = infraloc_sim::Scenario::embedded("passive-40mph") else { return f64::NAN };
    let out = infraloc_sim::simulate(&scenario);
    let Ok(cfg) = infraloc_eval::passive::default_config() else { return f64::NAN };
    let span = match (out.frames.first(), out.frames.last()) {
        (Some(a), Some(b)) => b.stamp.secs_since(a.stamp),
        _ => return f64::NAN,
    };
    let mut factors: Vec<f64> = (0..runs.max(1))
        .map(|_| {
            let t0 = Instant::now();
            let r = infraloc_eval::passive::run_on(
                &out,
                "bench",
                1,
                infraloc_core::passive::Method::Infraloc,
                &cfg,
            );
            let wall = t0.elapsed().as_secs_f64();
            black_box(r.ok());
            span / wall
        })
        .collect();
    infraloc_eval::passive::median(&mut factors)
}

/// Runs the short benchmarks and returns one JSON object (see the README for the keys).
///
/// `quick` shrinks every batch (for tests); figures are then noisier.
pub fn run(quick: bool) -> serde_json::Value {
    let (batches, per) = if quick { (5, 200) } else { (31, 20_000) };
    let mut kfw = KfCvStep::default();
    let kf_ns = median_ns(batches, per, || kfw.step());
    let mut kfg = KfCvStep::default();
    let kf_generic_ns = median_ns(batches, per, || kfg.step_generic());
    let mut ew = BicycleStep::ekf();
    let ekf_ns = median_ns(batches, per, || ew.step());
    let mut uw = BicycleStep::ukf();
    let ukf_ns = median_ns(batches, per / 4, || uw.step());
    let mut gnn = serde_json::Map::new();
    for n in [10usize, 100, 1000] {
        let cost = random_cost_matrix(n, n, 42 + n as u64);
        let mut assigner = Assigner::new();
        let (b, p) = match (quick, n) {
            (true, 1000) => (1, 1),
            (true, _) => (3, 5),
            (false, 1000) => (5, 1),
            (false, 100) => (11, 20),
            (false, _) => (31, 2000),
        };
        let ns = median_ns(b, p, || {
            let _ = black_box(assigner.solve(black_box(&cost), GNN_UNASSIGNED_COST));
        });
        gnn.insert(n.to_string(), serde_json::json!(ns / 1000.0));
    }
    let mut tracker = serde_json::Map::new();
    for n in [100usize, 1000, 10_000] {
        let scans = match (quick, n) {
            (true, 10_000) => 1,
            (true, _) => 3,
            (false, 10_000) => 21,
            (false, 1000) => 101,
            (false, _) => 301,
        };
        tracker.insert(n.to_string(), serde_json::json!(tracker_scan_us(n, scans)));
    }
    let realtime = passive_realtime_factor(if quick { 1 } else { 5 });
    serde_json::json!({
        "passive_realtime_factor": realtime,
        "gnn_assign_us": gnn,
        "tracker_scan_us": tracker,
        "kf_cv_step_ns": kf_ns,
        "kf_cv_step_generic_ns": kf_generic_ns,
        "ekf_bicycle_step_ns": ekf_ns,
        "ukf_bicycle_step_ns": ukf_ns,
        "batches": batches,
        "calls_per_batch": per,
    })
}

/// The report of [`run`] as a two-column table (`infraloc bench` without `--json`): one line per
/// key of the JSON object (README.md lists them), nested groups as `group[key]`, sorted by key.
///
/// ```
/// let v = serde_json::json!({"kf_cv_step_ns": 41.5, "gnn_assign_us": {"10": 1.25}});
/// let t = infraloc::bench::table(&v);
/// assert!(t.contains("kf_cv_step_ns") && t.contains("41.5"));
/// assert!(t.contains("gnn_assign_us[10]") && t.contains("1.25"));
/// ```
pub fn table(report: &serde_json::Value) -> String {
    fn rows(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, String)>) {
        match v {
            serde_json::Value::Object(m) => {
                for (k, x) in m {
                    let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}[{k}]") };
                    rows(&key, x, out);
                }
            }
            serde_json::Value::Number(n) => {
                let s = n.as_f64().map_or_else(|| n.to_string(), |f| format!("{f:.3}"));
                out.push((
                    prefix.to_string(),
                    s.trim_end_matches('0').trim_end_matches('.').to_string(),
                ));
            }
            other => out.push((prefix.to_string(), other.to_string())),
        }
    }
    let mut r = Vec::new();
    rows("", report, &mut r);
    let header = "figure (medians; README.md, bench keys)";
    let width = r.iter().map(|(k, _)| k.len()).max().unwrap_or(0).max(header.len());
    let mut s = format!("{header:<width$}  {:>14}\n", "value");
    for (k, v) in r {
        s.push_str(&format!("{k:<width$}  {v:>14}\n"));
    }
    s
}

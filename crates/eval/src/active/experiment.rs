//! The active Monte-Carlo experiment (issue 9, Targets; thesis section 4.5, Table 4.1): every
//! (scenario, seed) simulated once, its cameras calibrated once, each method tracked on the
//! same log, and the figures summarised per (scenario, method) as medians over the seeds.
//! Runs are spread over worker threads; progress is reported through a callback.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use infraloc_core::assoc::nees_mean_band;
use infraloc_core::method::Method;
use infraloc_core::track::TrackerConfig;
use infraloc_sim::{Scenario, simulate};

use super::{ActiveRun, calibrate_scenario, run_calibrated};
use crate::error::EvalError;
use crate::mot::TrackEvalOptions;
use crate::mot::consistency::NEES_BAND_PROBABILITY;
use crate::passive::median;

/// The embedded active scenarios of the Monte-Carlo experiment.
pub const ACTIVE_SCENARIOS: [&str; 3] =
    ["active-single-lane", "active-lane-change", "active-traffic"];

/// The thesis' Table 4.1 (Weaver 2021, section 4.5, p. 36), "Active IEA experimental RMSEs":
/// (scenario, longitudinal, lateral) RMSE of the vehicle's track, m. The thesis ran no traffic
/// experiment.
pub const THESIS_TABLE_4_1: [(&str, f64, f64); 2] =
    [("active-single-lane", 2.25, 0.48), ("active-lane-change", 6.84, 0.44)];

/// Degrees of freedom of the track position NEES.
const POSITION_DOF: usize = 2;

/// The thesis' published (longitudinal, lateral) RMSE of `scenario`, m, if it ran it.
pub fn thesis_rmse(scenario: &str) -> Option<(f64, f64)> {
    THESIS_TABLE_4_1.iter().find(|(s, _, _)| *s == scenario).map(|(_, l, t)| (*l, *t))
}

/// One seed's runs of every method on one log (or why it failed).
pub type SeedRuns = Result<Vec<ActiveRun>, EvalError>;

/// Simulates `scenario` with `seed`, calibrates its cameras and runs each method on the log.
///
/// # Errors
/// As [`super::run_on`].
pub fn run_methods(
    scenario: &Scenario,
    seed: u64,
    methods: &[Method],
    base: &TrackerConfig,
    options: &TrackEvalOptions,
) -> SeedRuns {
    let scenario = scenario.clone().with_seed(seed);
    let sim = simulate(&scenario);
    let calibrations = calibrate_scenario(&scenario)?;
    methods
        .iter()
        .map(|&method| {
            let tracker = TrackerConfig { method, ..*base };
            run_calibrated(&scenario, &sim, &calibrations, &tracker, options)
        })
        .collect()
}

/// `f` of every item on `threads` worker threads (at least one), results in item order;
/// `progress(done, total)` after each item.
pub fn parallel_map<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    let total = items.len();
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<R>>> = Mutex::new((0..total).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..threads.clamp(1, total.max(1)) {
            s.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(item) = items.get(k) else { break };
                    let r = f(item);
                    // A poisoned lock only means another worker panicked (which the scope
                    // re-raises); the slots are still well formed.
                    results.lock().unwrap_or_else(|e| e.into_inner())[k] = Some(r);
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                }
            });
        }
    });
    // Every slot was filled: each index below `total` was taken by exactly one worker.
    results.into_inner().unwrap_or_else(|e| e.into_inner()).into_iter().flatten().collect()
}

/// A Monte-Carlo experiment to run.
#[derive(Debug, Clone)]
pub struct MonteCarlo {
    /// The scenarios.
    pub scenarios: Vec<Scenario>,
    /// The seeds, 1..=seeds.
    pub seeds: u64,
    /// The methods, each on the same logs.
    pub methods: Vec<Method>,
    /// The tracker configuration (its `method` replaced by each of `methods`).
    pub tracker: TrackerConfig,
    /// The scoring options.
    pub options: TrackEvalOptions,
    /// Worker threads (at least 1).
    pub threads: usize,
}

impl MonteCarlo {
    /// The embedded [`ACTIVE_SCENARIOS`], both methods, default tracker and scoring.
    ///
    /// # Errors
    /// [`EvalError::Sim`] if an embedded scenario does not load.
    pub fn embedded(seeds: u64, threads: usize) -> Result<Self, EvalError> {
        Ok(Self {
            scenarios: ACTIVE_SCENARIOS
                .iter()
                .map(|n| Scenario::embedded(n))
                .collect::<Result<_, _>>()?,
            seeds,
            methods: vec![Method::Thesis, Method::Infraloc],
            tracker: TrackerConfig::default(),
            options: TrackEvalOptions::default(),
            threads,
        })
    }

    /// The (scenario, seed) jobs.
    pub fn jobs(&self) -> usize {
        self.scenarios.len() * self.seeds as usize
    }

    /// Runs every job; `progress(done, total)` after each. Returns, per scenario, each seed's
    /// runs in seed order.
    pub fn run(&self, progress: &(dyn Fn(usize, usize) + Sync)) -> Vec<Vec<(u64, SeedRuns)>> {
        let jobs: Vec<(usize, u64)> = (0..self.scenarios.len())
            .flat_map(|i| (1..=self.seeds).map(move |seed| (i, seed)))
            .collect();
        let runs = parallel_map(&jobs, self.threads, progress, |&(i, seed)| {
            run_methods(&self.scenarios[i], seed, &self.methods, &self.tracker, &self.options)
        });
        let mut out: Vec<Vec<(u64, SeedRuns)>> =
            self.scenarios.iter().map(|_| Vec::new()).collect();
        for ((i, seed), r) in jobs.into_iter().zip(runs) {
            out[i].push((seed, r));
        }
        out
    }

    /// [`MonteCarlo::run`] summarised: one [`ActiveSummary`] per (scenario, method).
    pub fn summarise(&self, progress: &(dyn Fn(usize, usize) + Sync)) -> Vec<ActiveSummary> {
        let results = self.run(progress);
        let mut out = Vec::new();
        for (scenario, seeds) in self.scenarios.iter().zip(&results) {
            for &method in &self.methods {
                out.push(ActiveSummary::of(scenario.name(), method, seeds));
            }
        }
        out
    }
}

/// One (scenario, method) over the seeds: medians of the per-seed figures.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ActiveSummary {
    /// Scenario name.
    pub scenario: String,
    /// Method name.
    pub method: String,
    /// Seeds that ran through the chain.
    pub seeds: usize,
    /// Seeds that failed (no sensor calibrated, a tracker error, ...), with the reason.
    pub failed_seeds: Vec<(u64, String)>,
    /// The sensors that did not calibrate, as (seed, sensor): those runs went on without them
    /// (documented recovery), and are counted in the medians.
    pub uncalibrated_sensors: Vec<(u64, String)>,
    /// Median over seeds of the ego track's RMSE along its true heading, m (seeds whose ego
    /// vehicle was never matched are left out and counted in `ego_unmatched_seeds`).
    pub rmse_long_m: Option<f64>,
    /// Median of the ego track's RMSE across its true heading, m.
    pub rmse_lat_m: Option<f64>,
    /// Median fraction of the ego vehicle's truth steps with a track assigned.
    pub ego_coverage: f64,
    /// Seeds whose ego vehicle was never matched.
    pub ego_unmatched_seeds: usize,
    /// Median count of spurious confirmed tracks (unmatched for more than 1 s).
    pub spurious_tracks: f64,
    /// Median total duration of the spurious runs, s.
    pub spurious_duration_s: f64,
    /// The longest spurious run over every seed, s.
    pub spurious_longest_s: f64,
    /// Median GOSPA mean (c, p = 1, alpha = 2), m.
    pub gospa_mean: f64,
    /// Median MOTA.
    pub mota: f64,
    /// Median MOTP, m.
    pub motp_m: Option<f64>,
    /// Median HOTA.
    pub hota: f64,
    /// Median count of ID switches.
    pub id_switches: f64,
    /// Fraction of the seeds whose base station was tracked (`None` without one).
    pub base_station_tracked: Option<f64>,
    /// Mean track position NEES over every matched state of every seed (2 if consistent).
    pub track_nees: Option<f64>,
    /// The 95 % band of that mean if the samples were independent (they are not: a lower
    /// bound on its spread).
    pub track_nees_band: Option<(f64, f64)>,
    /// Median over seeds of the fraction of matched states whose NEES lies in its 95 %
    /// chi-square band (0.95 if consistent).
    pub track_nees_in_band: Option<f64>,
    /// The thesis' published longitudinal RMSE (Table 4.1), m.
    pub thesis_rmse_long_m: Option<f64>,
    /// The thesis' published lateral RMSE, m.
    pub thesis_rmse_lat_m: Option<f64>,
}

/// The median of the values, `None` without any.
fn median_of(mut v: Vec<f64>) -> Option<f64> {
    (!v.is_empty()).then(|| median(&mut v))
}

impl ActiveSummary {
    /// The summary of `method`'s runs among each seed's runs.
    pub fn of(scenario: &str, method: Method, seeds: &[(u64, SeedRuns)]) -> Self {
        let mut failed_seeds = Vec::new();
        let mut uncalibrated_sensors = Vec::new();
        let mut runs: Vec<&ActiveRun> = Vec::new();
        for (seed, r) in seeds {
            match r {
                Ok(rs) => {
                    let mine: Vec<&ActiveRun> = rs.iter().filter(|r| r.method == method).collect();
                    if let Some(first) = mine.first() {
                        let names = first.calibrations.uncalibrated_sensors();
                        uncalibrated_sensors.extend(names.into_iter().map(|n| (*seed, n)));
                    }
                    runs.extend(mine);
                }
                Err(e) => failed_seeds.push((*seed, e.to_string())),
            }
        }
        let col = |f: &dyn Fn(&ActiveRun) -> Option<f64>| {
            median_of(runs.iter().filter_map(|r| f(r)).collect())
        };
        let zero = |v: Option<f64>| v.unwrap_or(0.0);
        let nees_samples: usize = runs.iter().map(|r| r.score.mot.nees_samples).sum();
        let nees_sum: f64 = runs
            .iter()
            .filter_map(|r| r.score.mot.nees_mean.map(|m| m * r.score.mot.nees_samples as f64))
            .sum();
        let track_nees = (nees_samples > 0).then(|| nees_sum / nees_samples as f64);
        let base: Vec<bool> = runs.iter().filter_map(|r| r.score.base_station_tracked).collect();
        let thesis = thesis_rmse(scenario);
        Self {
            scenario: scenario.to_string(),
            method: method.name().to_string(),
            seeds: runs.len(),
            failed_seeds,
            uncalibrated_sensors,
            rmse_long_m: col(&|r| r.score.ego.rmse_long_m),
            rmse_lat_m: col(&|r| r.score.ego.rmse_lat_m),
            ego_coverage: zero(col(&|r| {
                let e = &r.score.ego;
                Some(if e.truth_steps == 0 {
                    0.0
                } else {
                    e.matched_steps as f64 / e.truth_steps as f64
                })
            })),
            ego_unmatched_seeds: runs.iter().filter(|r| r.score.ego.rmse_long_m.is_none()).count(),
            spurious_tracks: zero(col(&|r| Some(r.score.mot.tracks.spurious_tracks as f64))),
            spurious_duration_s: zero(col(&|r| Some(r.score.mot.tracks.spurious_track_duration_s))),
            spurious_longest_s: runs
                .iter()
                .map(|r| r.score.mot.tracks.spurious_longest_s)
                .fold(0.0, f64::max),
            gospa_mean: zero(col(&|r| Some(r.score.mot.gospa_mean))),
            mota: zero(col(&|r| Some(r.score.mot.clear.mota))),
            motp_m: col(&|r| r.score.mot.clear.motp_m),
            hota: zero(col(&|r| Some(r.score.mot.hota))),
            id_switches: zero(col(&|r| Some(r.score.mot.clear.id_switches as f64))),
            base_station_tracked: (!base.is_empty())
                .then(|| base.iter().filter(|b| **b).count() as f64 / base.len() as f64),
            track_nees,
            track_nees_band: track_nees.and_then(|_| {
                nees_mean_band(POSITION_DOF, nees_samples, NEES_BAND_PROBABILITY).ok()
            }),
            track_nees_in_band: col(&|r| r.score.mot.nees_in_band_fraction),
            thesis_rmse_long_m: thesis.map(|t| t.0),
            thesis_rmse_lat_m: thesis.map(|t| t.1),
        }
    }
}

//! The active tracker's Monte-Carlo before / after: every (scenario, seed) simulated and
//! calibrated once, then the thesis method, infraloc with the merger off (the tracker before
//! it) and infraloc with the merger on, each on the same log; medians over the seeds.
//!
//! `cargo run -p infraloc-eval --example tracker_mc -- SEEDS THREADS [TRACKER.toml] [truecal]
//! [SCENARIO ...]`
//!
//! `truecal`: the packs get the simulator's true calibration (evaluation only), the tracker's
//! own behaviour without calibration error.

use infraloc_core::method::Method;
use infraloc_core::track::TrackerConfig;
use infraloc_eval::active::experiment::{ACTIVE_SCENARIOS, parallel_map};
use infraloc_eval::active::{ActiveRun, calibrate_scenario, run_calibrated};
use infraloc_eval::mot::TrackEvalOptions;
use infraloc_sim::{Scenario, simulate};

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    let seeds: u64 = a.get(1).map_or(Ok(5), |s| s.parse())?;
    let threads: usize = a.get(2).map_or(Ok(2), |s| s.parse())?;
    let base: TrackerConfig = match a.iter().find(|s| s.ends_with(".toml")) {
        Some(p) => infraloc_core::config::load(&std::fs::read_to_string(p)?)?,
        None => TrackerConfig::default(),
    };
    let truecal = a.iter().any(|s| s == "truecal");
    let rest: Vec<String> =
        a.iter().skip(3).filter(|s| !s.ends_with(".toml") && *s != "truecal").cloned().collect();
    let names: Vec<String> = if !rest.is_empty() {
        rest
    } else {
        ACTIVE_SCENARIOS.iter().map(|s| s.to_string()).collect()
    };
    let variants: [(&str, TrackerConfig); 3] = {
        let thesis = TrackerConfig { method: Method::Thesis, ..base };
        let mut before = base;
        before.merger.enabled = false;
        let mut after = base;
        after.merger.enabled = true;
        [("thesis", thesis), ("infraloc-before", before), ("infraloc-merger", after)]
    };
    let options = TrackEvalOptions::default();
    for name in &names {
        let scenario = Scenario::embedded(name)?;
        let jobs: Vec<u64> = (1..=seeds).collect();
        let runs = parallel_map(&jobs, threads, &|_, _| {}, |&seed| {
            let sc = scenario.clone().with_seed(seed);
            let sim = simulate(&sc);
            let cal = if truecal {
                infraloc_eval::active::calibrate::true_calibrations(&sc)
            } else {
                calibrate_scenario(&sc).map_err(|e| e.to_string())?
            };
            variants
                .iter()
                .map(|(_, cfg)| {
                    run_calibrated(&sc, &sim, &cal, cfg, &options).map_err(|e| e.to_string())
                })
                .collect::<Result<Vec<ActiveRun>, String>>()
        });
        let ok: Vec<&Vec<ActiveRun>> = runs.iter().filter_map(|r| r.as_ref().ok()).collect();
        for r in runs.iter().filter_map(|r| r.as_ref().err()) {
            println!("{name}: failed seed: {r}");
        }
        println!(
            "{name} ({} seeds): variant spurious longest_max_s spurious_dur_s mota hota gospa \
             track_nees ego_nees long_m lat_m base_tracked",
            ok.len()
        );
        for (k, (label, _)) in variants.iter().enumerate() {
            let col = |f: &dyn Fn(&ActiveRun) -> f64| median(ok.iter().map(|r| f(&r[k])).collect());
            let longest =
                ok.iter().map(|r| r[k].score.mot.tracks.spurious_longest_s).fold(0.0, f64::max);
            let base = ok.iter().filter(|r| r[k].score.base_station_tracked == Some(true)).count();
            println!(
                "  {label:16} {:5.1} {:6.1} {:6.1} {:7.3} {:6.3} {:6.2} {:7.1} {:7.1} {:5.2} {:5.2} {base}/{}",
                col(&|r| r.score.mot.tracks.spurious_tracks as f64),
                longest,
                col(&|r| r.score.mot.tracks.spurious_track_duration_s),
                col(&|r| r.score.mot.clear.mota),
                col(&|r| r.score.mot.hota),
                col(&|r| r.score.mot.gospa_mean),
                col(&|r| r.score.mot.nees_mean.unwrap_or(f64::NAN)),
                col(&|r| r.score.ego.nees_mean.unwrap_or(f64::NAN)),
                col(&|r| r.score.ego.rmse_long_m.unwrap_or(f64::NAN)),
                col(&|r| r.score.ego.rmse_lat_m.unwrap_or(f64::NAN)),
                ok.len(),
            );
        }
    }
    Ok(())
}

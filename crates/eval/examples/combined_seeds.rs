//! The vehicle fusing the road's track of itself, seed by seed: passive-only, road-only and
//! fused RMSE (m) with the localizer's road-track counts.
//!
//! `cargo run --release -p infraloc-eval --example combined_seeds -- SEEDS [SCENARIO]`
use infraloc_core::track::TrackerConfig;
use infraloc_eval::active::experiment::parallel_map;
use infraloc_eval::active::run_combined;
use infraloc_sim::Scenario;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    let seeds: u64 = a.get(1).map_or(Ok(5), |s| s.parse())?;
    let name = a.get(2).cloned().unwrap_or_else(|| "combined-realistic".into());
    let scenario = Scenario::embedded(&name)?;
    let base = infraloc_eval::passive::default_config()?;
    let tracker = TrackerConfig::default();
    let jobs: Vec<u64> = (1..=seeds).collect();
    let runs =
        parallel_map(&jobs, 2, &|_, _| {}, |&seed| run_combined(&scenario, seed, &base, &tracker));
    for (seed, r) in jobs.iter().zip(runs) {
        match r {
            Ok(r) => println!(
                "seed {seed:2}: long/lat passive {:.3}/{:.3} road {:.3}/{:.3} fused {:.3}/{:.3} | fused: road fixes {} unmatched {} ambiguous {} too uncertain {} wrong {} reinit {} cam fixes {} gated {}",
                r.passive_only.errors.rmse_long_m,
                r.passive_only.errors.rmse_lat_m,
                r.road_only.errors.rmse_long_m,
                r.road_only.errors.rmse_lat_m,
                r.fused.errors.rmse_long_m,
                r.fused.errors.rmse_lat_m,
                r.fused.stats.road_fixes,
                r.fused.stats.road_unmatched,
                r.fused.stats.road_ambiguous,
                r.fused.stats.road_too_uncertain,
                r.fused.wrong_matches,
                r.fused.stats.reinitialisations,
                r.fused.stats.camera_fixes,
                r.fused.stats.camera_gated,
            ),
            Err(e) => println!("seed {seed}: {e}"),
        }
    }
    Ok(())
}

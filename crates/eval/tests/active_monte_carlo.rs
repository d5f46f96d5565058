//! The active Monte-Carlo of issue 9 (Targets: medians over 20 seeds), as a measurement: ignored
//! by default (minutes on two cores). `INFRALOC_MC_SEEDS` (default 20) and
//! `INFRALOC_MC_SCENARIOS` (comma-separated, default every active scenario) choose the runs;
//! the summaries are printed as one JSON array.
//!
//! ```text
//! INFRALOC_MC_SEEDS=20 cargo test -p infraloc-eval --test active_monte_carlo -- --ignored --nocapture
//! ```

use infraloc_eval::active::MonteCarlo;
use infraloc_sim::Scenario;

#[test]
#[ignore]
fn active_monte_carlo_medians() {
    let seeds: u64 =
        std::env::var("INFRALOC_MC_SEEDS").ok().and_then(|s| s.parse().ok()).unwrap_or(20);
    let threads = std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get);
    let mut mc = MonteCarlo::embedded(seeds, threads).unwrap();
    if let Ok(names) = std::env::var("INFRALOC_MC_SCENARIOS") {
        mc.scenarios = names.split(',').map(|n| Scenario::embedded(n.trim()).unwrap()).collect();
    }
    let rows = mc.summarise(&|done, total| eprintln!("{done}/{total}"));
    println!("{}", serde_json::to_string_pretty(&rows).unwrap());
    assert!(rows.iter().all(|r| r.seeds + r.failed_seeds.len() == seeds as usize));
}

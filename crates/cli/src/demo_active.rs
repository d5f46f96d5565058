//! The active half of `infraloc demo`: the active experiments (thesis section 4.5, Table 4.1)
//! for both methods on the same simulated logs, beside the thesis' published numbers, and the
//! vehicle fusing the road's track of itself (`combined`: passive-only, road-only, fused).
//! The runs come from [`infraloc_eval::active`]; this module only runs them with a progress bar
//! and prints them.

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use infraloc_eval::active::combined::{CombinedSummary, combined_monte_carlo};
use infraloc_eval::active::{ActiveSummary, MonteCarlo};

/// Seeds per active scenario in the demo by default: the 20 the targets' medians are stated
/// over (issue 9): with five, a seed or two with a badly calibrated camera move the medians by
/// decimetres. The 20 take about a minute on two cores.
pub const ACTIVE_DEMO_SEEDS: u64 = 20;

/// The active table and the combined rows.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ActiveDemo {
    /// One row per (scenario, method).
    pub active: Vec<ActiveSummary>,
    /// One row per combined scenario.
    pub combined: Vec<CombinedSummary>,
}

/// The worker threads: the machine's parallelism.
fn threads() -> usize {
    std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
}

/// A progress bar over `len` runs (hidden without `progress`).
fn bar(progress: bool, len: usize, what: &'static str) -> Result<ProgressBar> {
    if !progress {
        return Ok(ProgressBar::hidden());
    }
    let b = ProgressBar::new(len as u64);
    b.set_style(ProgressStyle::with_template(
        "{msg:>14} [{bar:40}] {pos}/{len} runs ({eta} left)",
    )?);
    b.set_message(what);
    Ok(b)
}

/// Runs the active Monte-Carlo and the combined fusion over `seeds` seeds each.
pub fn active_demo(seeds: u64, progress: bool) -> Result<ActiveDemo> {
    let mc = MonteCarlo::embedded(seeds, threads())?;
    let b = bar(progress, mc.jobs(), "active")?;
    let active = mc.summarise(&|done, _| b.set_position(done as u64));
    b.finish_and_clear();
    let jobs = seeds as usize * infraloc_eval::active::combined::COMBINED_SCENARIOS.len();
    let b = bar(progress, jobs, "combined")?;
    let combined = combined_monte_carlo(seeds, threads(), &|done, _| b.set_position(done as u64))?;
    b.finish_and_clear();
    Ok(ActiveDemo { active, combined })
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".to_string(), |x| format!("{x:.digits$}"))
}

/// Prints the active table in the layout of the thesis' Table 4.1 (Weaver 2021, p. 36: rows
/// lateral and longitudinal error, columns the runs), with the thesis' published numbers beside
/// both methods' medians, then the tracking figures and the combined rows.
pub fn print(demo: &ActiveDemo) {
    let rows = &demo.active;
    let scenarios: Vec<&str> = {
        let mut s: Vec<&str> = rows.iter().map(|r| r.scenario.as_str()).collect();
        s.dedup();
        s
    };
    let find = |sc: &str, m: &str| rows.iter().find(|r| r.scenario == sc && r.method == m);
    let seeds = rows.iter().map(|r| r.seeds).max().unwrap_or(0);
    println!(
        "Active IEA (thesis 4.5, Table 4.1): the ego vehicle's road track, RMSE in m, median over {seeds} seeds"
    );
    print!("{:<44}", "");
    for s in &scenarios {
        print!(" {:>20}", s);
    }
    println!();
    let line = |label: &str, method: &str, cell: &dyn Fn(&ActiveSummary) -> String| {
        print!("{label:<44}");
        for s in &scenarios {
            print!(" {:>20}", find(s, method).map_or_else(|| "-".into(), cell));
        }
        println!();
    };
    for (what, pick) in [
        ("Lateral error", (|r: &ActiveSummary| (r.thesis_rmse_lat_m, r.rmse_lat_m)) as fn(&_) -> _),
        ("Longitudinal error", |r: &ActiveSummary| (r.thesis_rmse_long_m, r.rmse_long_m)),
    ] {
        line(&format!("{what}, thesis (published)"), "thesis", &|r| opt(pick(r).0, 2));
        line(&format!("{what}, thesis method"), "thesis", &|r| opt(pick(r).1, 3));
        line(&format!("{what}, infraloc"), "infraloc", &|r| opt(pick(r).1, 3));
    }
    for m in ["thesis", "infraloc"] {
        line(&format!("Ego track coverage, {m}"), m, &|r| format!("{:.2}", r.ego_coverage));
        line(&format!("Spurious tracks > 1 s (median), {m}"), m, &|r| {
            format!("{:.1} ({:.0} s)", r.spurious_tracks, r.spurious_duration_s)
        });
        line(&format!("GOSPA mean (m), {m}"), m, &|r| format!("{:.2}", r.gospa_mean));
        line(&format!("MOTA / HOTA, {m}"), m, &|r| format!("{:.2} / {:.2}", r.mota, r.hota));
        line(&format!("Base station tracked (seeds), {m}"), m, &|r| opt(r.base_station_tracked, 2));
        line(&format!("Track NEES (2 if consistent), {m}"), m, &|r| opt(r.track_nees, 2));
    }
    let failed: usize = rows.iter().map(|r| r.failed_seeds.len()).sum();
    if failed > 0 {
        println!("{failed} (scenario, method, seed) runs failed and are left out:");
        for r in rows {
            for (seed, why) in &r.failed_seeds {
                println!("  {} {} seed {seed}: {why}", r.scenario, r.method);
            }
        }
    }
    let uncalibrated: Vec<String> = rows
        .iter()
        .filter(|r| r.method == "infraloc")
        .flat_map(|r| {
            r.uncalibrated_sensors
                .iter()
                .map(move |(seed, s)| format!("{} seed {seed}: {s}", r.scenario))
        })
        .collect();
    if uncalibrated.is_empty() {
        println!("Every road-side sensor calibrated on every seed.");
    } else {
        println!(
            "{} sensors did not calibrate; those runs went on without them: {}",
            uncalibrated.len(),
            uncalibrated.join(", ")
        );
    }
    println!(
        "Cameras calibrated from the simulated drive-through (cameras 1 and 4 from poor control points, as in the"
    );
    println!(
        "thesis); the radar from its drive-through pairs. The thesis ran no traffic experiment ('-')."
    );
    for c in &demo.combined {
        println!();
        println!(
            "The vehicle fusing the road's track of itself ({}): horizontal RMSE in m, median over {} seeds",
            c.scenario, c.seeds
        );
        for (label, w) in [
            ("passive-only (signs)", c.passive_only),
            ("road-only (no signs)", c.road_only),
            ("fused", c.fused),
        ] {
            println!(
                "  {label:<24} {:.3}  (long {:.3}, lat {:.3}; {:.0} of {:.0} road-track frames fused, {} wrong self-matches)",
                w.rmse_m, w.rmse_long_m, w.rmse_lat_m, w.road_fixes, c.road_frames, w.wrong_matches
            );
        }
        println!("  fused / better of the two: {:.2} (target <= 0.7)", c.fused_over_best);
    }
}

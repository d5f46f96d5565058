//! `infraloc demo`: the main job on embedded defaults: the passive experiments of thesis
//! section 3.2 (Table 3.1), both methods on the same simulated logs, over 20 seeds, beside the
//! thesis' published numbers.

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use infraloc_core::passive::Method;

use crate::passive::{RunResult, default_config, median, run_scenario};

/// The embedded passive scenarios with their speed (mph) and the thesis' Table 3.1 RMSE
/// (longitudinal, lateral), m.
pub const PASSIVE_SCENARIOS: [(&str, f64, f64, f64); 4] = [
    ("passive-10mph", 10.0, 0.02, 0.18),
    ("passive-20mph", 20.0, 0.02, 0.17),
    ("passive-30mph", 30.0, 0.24, 0.13),
    ("passive-40mph", 40.0, 0.39, 0.13),
];

/// Seeds per scenario.
pub const SEEDS: u64 = 20;

/// One (scenario, method) row of the demo: medians over seeds.
#[derive(Debug, Clone, serde::Serialize)]
pub struct PassiveRow {
    /// Scenario name.
    pub scenario: String,
    /// Vehicle speed, mph.
    pub speed_mph: f64,
    /// Method name.
    pub method: String,
    /// Median over seeds of the longitudinal RMSE, m.
    pub rmse_long_m: f64,
    /// Median over seeds of the lateral RMSE, m.
    pub rmse_lat_m: f64,
    /// Median over seeds of the largest longitudinal error, m.
    pub max_long_m: f64,
    /// Median over seeds of the largest lateral error, m.
    pub max_lat_m: f64,
    /// Mean over seeds of the mean position NEES (2 dof).
    pub nees_mean: f64,
    /// 95 % band of that mean for independent samples.
    pub nees_band: (f64, f64),
    /// Median over seeds of RMSE / posterior Cramer-Rao bound (None until computed).
    pub crlb_ratio: Option<f64>,
    /// The thesis' published longitudinal RMSE, m.
    pub thesis_rmse_long_m: f64,
    /// The thesis' published lateral RMSE, m.
    pub thesis_rmse_lat_m: f64,
    /// Seeds.
    pub seeds: u64,
}

/// Runs every passive scenario with both methods over `seeds` seeds.
pub fn passive_rows(seeds: u64, progress: bool) -> Result<Vec<PassiveRow>> {
    let cfg = default_config()?;
    let methods = [Method::Thesis, Method::Infraloc];
    let bar = if progress {
        let b = ProgressBar::new(seeds * PASSIVE_SCENARIOS.len() as u64);
        b.set_style(ProgressStyle::with_template(
            "{msg:>14} [{bar:40}] {pos}/{len} runs ({eta} left)",
        )?);
        b
    } else {
        ProgressBar::hidden()
    };
    let mut rows = Vec::new();
    for (name, mph, th_long, th_lat) in PASSIVE_SCENARIOS {
        bar.set_message(name);
        let mut runs: Vec<Vec<RunResult>> = vec![Vec::new(); methods.len()];
        for seed in 1..=seeds {
            for (i, r) in run_scenario(name, seed, &methods, &cfg)?.into_iter().enumerate() {
                runs[i].push(r);
            }
            bar.inc(1);
        }
        for (m, rs) in methods.iter().zip(runs) {
            let col =
                |f: &dyn Fn(&RunResult) -> f64| median(&mut rs.iter().map(f).collect::<Vec<_>>());
            let nees = rs.iter().map(|r| r.errors.nees_mean).sum::<f64>() / rs.len().max(1) as f64;
            let k: usize = rs.iter().map(|r| r.errors.samples).sum();
            rows.push(PassiveRow {
                scenario: name.to_string(),
                speed_mph: mph,
                method: m.name().to_string(),
                rmse_long_m: col(&|r| r.errors.rmse_long_m),
                rmse_lat_m: col(&|r| r.errors.rmse_lat_m),
                max_long_m: col(&|r| r.errors.max_long_m),
                max_lat_m: col(&|r| r.errors.max_lat_m),
                nees_mean: nees,
                nees_band: infraloc_core::assoc::nees_mean_band(2, k.max(1), 0.95)
                    .unwrap_or((f64::NAN, f64::NAN)),
                crlb_ratio: None,
                thesis_rmse_long_m: th_long,
                thesis_rmse_lat_m: th_lat,
                seeds,
            });
        }
    }
    bar.finish_and_clear();
    Ok(rows)
}

fn print_table(rows: &[PassiveRow]) {
    let by =
        |method: &str| -> Vec<&PassiveRow> { rows.iter().filter(|r| r.method == method).collect() };
    let (thesis, ours) = (by("thesis"), by("infraloc"));
    let seeds = rows.first().map_or(0, |r| r.seeds);
    println!(
        "Passive IEA (thesis 3.2, Table 3.1): RMSE in m, median over {seeds} seeds, same simulated logs for both methods"
    );
    println!("{:<40} {:>8} {:>8} {:>8} {:>8}", "", "10mph", "20mph", "30mph", "40mph");
    let line = |label: &str, v: Vec<f64>, digits: usize| {
        print!("{label:<40}");
        for x in v {
            print!(" {:>8.*}", digits, x);
        }
        println!();
    };
    line(
        "Longitudinal error, thesis (published)",
        thesis.iter().map(|r| r.thesis_rmse_long_m).collect(),
        2,
    );
    line("Longitudinal error, thesis method", thesis.iter().map(|r| r.rmse_long_m).collect(), 3);
    line("Longitudinal error, infraloc", ours.iter().map(|r| r.rmse_long_m).collect(), 3);
    line(
        "Lateral error, thesis (published)",
        thesis.iter().map(|r| r.thesis_rmse_lat_m).collect(),
        2,
    );
    line("Lateral error, thesis method", thesis.iter().map(|r| r.rmse_lat_m).collect(), 3);
    line("Lateral error, infraloc", ours.iter().map(|r| r.rmse_lat_m).collect(), 3);
    line("Mean NEES (2 dof), thesis method", thesis.iter().map(|r| r.nees_mean).collect(), 2);
    line("Mean NEES (2 dof), infraloc", ours.iter().map(|r| r.nees_mean).collect(), 2);
    if ours.iter().all(|r| r.crlb_ratio.is_some()) {
        line(
            "RMSE / PCRB, infraloc",
            ours.iter().map(|r| r.crlb_ratio.unwrap_or(f64::NAN)).collect(),
            2,
        );
    }
    println!(
        "Errors are scored from the moment the car passes the first sign to the end of the run; longitudinal"
    );
    println!("and lateral along the true heading. A consistent filter has mean NEES near 2.");
}

/// Runs the demo and prints the table (or one JSON object with `json`).
pub fn run(json: bool) -> Result<()> {
    let rows = passive_rows(SEEDS, !json)?;
    if json {
        println!("{}", serde_json::json!({ "passive": rows }));
    } else {
        print_table(&rows);
    }
    Ok(())
}

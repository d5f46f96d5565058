//! `infraloc demo`: the main job on embedded defaults: the passive experiments of thesis
//! section 3.2 (Table 3.1), both methods on the same simulated logs, over 20 seeds, beside the
//! thesis' published numbers; then the active experiments (section 4.5, Table 4.1) and the
//! combined fusion ([`crate::demo_active`]).

use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use infraloc_core::passive::Method;

use infraloc_sim::{BoundOptions, Scenario, simulate};

use std::path::Path;

use infraloc_core::metrics::monte_carlo_nees;
use infraloc_eval::comma::{CommaResult, UbloxErrors, run_comma2k19};
use infraloc_eval::crlb::{BoundConfig, crlb_ratio, prior_covariance, scenario_bound};
use infraloc_eval::passive::{RunResult, default_config, median, run_on_with_estimates};
use infraloc_eval::score::score_estimates;
use infraloc_eval::sensitivity::thesis_doppler_sensitivity;

use crate::plot::{BoundTrace, ErrorTrace, Series, error_plot, series_plot};

/// The embedded passive scenarios with their speed (mph) and the thesis' Table 3.1 RMSE
/// (longitudinal, lateral), m.
pub const PASSIVE_SCENARIOS: [(&str, f64, f64, f64); 4] = [
    ("passive-10mph", 10.0, 0.02, 0.18),
    ("passive-20mph", 20.0, 0.02, 0.17),
    ("passive-30mph", 30.0, 0.24, 0.13),
    ("passive-40mph", 40.0, 0.39, 0.13),
];

/// Metres per second in one mile per hour.
const MPS_PER_MPH: f64 = 0.44704;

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
    /// Median over seeds of the horizontal RMSE `sqrt(long^2 + lat^2)`, m.
    pub rmse_horizontal_m: f64,
    /// Median over seeds of the largest longitudinal error, m.
    pub max_long_m: f64,
    /// Median over seeds of the largest lateral error, m.
    pub max_lat_m: f64,
    /// Mean position NEES (2 dof): the time average of the NEES averaged over the seeds.
    pub nees_mean: f64,
    /// 95 % band of the NEES averaged over the seeds at one time step, `chi2(2 seeds) / seeds`
    /// (Bar-Shalom's Monte-Carlo test, [`infraloc_core::metrics::monte_carlo_nees`]).
    pub nees_band: (f64, f64),
    /// Fraction of the evaluation time steps at which the seed-averaged NEES is inside
    /// `nees_band` (about 0.95 for a consistent filter).
    pub nees_in_band: f64,
    /// Median over seeds of the horizontal RMSE / posterior Cramer-Rao bound
    /// (`sqrt(rmse_long^2 + rmse_lat^2) / sqrt(b_long^2 + b_lat^2)`, the bound computed along the
    /// true trajectory with the simulator's noise model, detection probabilities in the
    /// information-reduction-factor form, sign survey error and wheel-speed scale unknown).
    pub crlb_ratio: Option<f64>,
    /// The thesis' published longitudinal RMSE, m.
    pub thesis_rmse_long_m: f64,
    /// The thesis' published lateral RMSE, m.
    pub thesis_rmse_lat_m: f64,
    /// Availability of each seed's run (fraction of the evaluation epochs `tracking`), in seed
    /// order (empty where the runs report no integrity).
    pub availability: Vec<f64>,
    /// Misleading-information rate of each seed's run (fraction of the evaluation epochs
    /// `tracking` with the true horizontal error above the protection level), in seed order.
    pub misleading_information_rate: Vec<f64>,
    /// Seeds.
    pub seeds: u64,
}

/// Runs every passive scenario with both methods over `seeds` seeds. With `plots`, also writes
/// `DIR/SCENARIO.png`: the errors of both methods on seed 1 over time, with each filter's
/// ±2 sigma and the bound's ([`crate::plot::error_plot`]).
pub fn passive_rows(seeds: u64, progress: bool, plots: Option<&Path>) -> Result<Vec<PassiveRow>> {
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
        let mut ratios: Vec<Vec<f64>> = vec![Vec::new(); methods.len()];
        let bound_cfg = BoundConfig::for_estimator(&cfg);
        let prior_cov = prior_covariance(&cfg);
        for seed in 1..=seeds {
            let scenario = Scenario::embedded(name)?.with_seed(seed);
            let out = simulate(&scenario);
            let bound =
                scenario_bound(&scenario, &out, &prior_cov, &BoundOptions::default(), &bound_cfg)?;
            let mut traces = Vec::new();
            for (i, m) in methods.iter().enumerate() {
                let (r, est) = run_on_with_estimates(&out, name, seed, *m, &cfg)?;
                if plots.is_some() && seed == 1 {
                    let scored = score_estimates(&est, &out.truth, bound.eval_start);
                    let label = format!("{} method", m.name());
                    traces.push(ErrorTrace::from_score(label, &scored));
                }
                ratios[i].push(crlb_ratio(&r.errors, (bound.long_m, bound.lat_m)).horizontal);
                runs[i].push(r);
            }
            if let Some(dir) = plots.filter(|_| seed == 1) {
                let b = BoundTrace::new(&bound.bound, &out.truth, bound.eval_start);
                let title = format!("{name}, seed 1: error along / across the true heading");
                error_plot(&dir.join(format!("{name}.png")), &title, &traces, Some(&b))?;
            }
            bar.inc(1);
        }
        for ((m, rs), mut ratio) in methods.iter().zip(runs).zip(ratios) {
            let col =
                |f: &dyn Fn(&RunResult) -> f64| median(&mut rs.iter().map(f).collect::<Vec<_>>());
            let series: Vec<Vec<f64>> = rs.iter().map(|r| r.nees_series.clone()).collect();
            let mc = monte_carlo_nees(2, &series, 0.95).unwrap_or_default();
            rows.push(PassiveRow {
                scenario: name.to_string(),
                speed_mph: mph,
                method: m.name().to_string(),
                rmse_long_m: col(&|r| r.errors.rmse_long_m),
                rmse_lat_m: col(&|r| r.errors.rmse_lat_m),
                rmse_horizontal_m: col(&|r| r.errors.rmse_long_m.hypot(r.errors.rmse_lat_m)),
                max_long_m: col(&|r| r.errors.max_long_m),
                max_lat_m: col(&|r| r.errors.max_lat_m),
                nees_mean: mc.mean,
                nees_band: mc.band,
                nees_in_band: mc.in_band,
                crlb_ratio: Some(median(&mut ratio)),
                thesis_rmse_long_m: th_long,
                thesis_rmse_lat_m: th_lat,
                availability: rs.iter().filter_map(|r| r.integrity.availability).collect(),
                misleading_information_rate: rs
                    .iter()
                    .filter_map(|r| r.integrity.misleading_information_rate)
                    .collect(),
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
    line(
        "NEES over seeds in its 95 % band, thesis",
        thesis.iter().map(|r| r.nees_in_band).collect(),
        2,
    );
    line(
        "NEES over seeds in its 95 % band, infraloc",
        ours.iter().map(|r| r.nees_in_band).collect(),
        2,
    );
    let ratio =
        |rows: &[&PassiveRow]| rows.iter().map(|r| r.crlb_ratio.unwrap_or(f64::NAN)).collect();
    line("RMSE / PCRB (horizontal), thesis method", ratio(&thesis), 2);
    line("RMSE / PCRB (horizontal), infraloc", ratio(&ours), 2);
    println!(
        "Errors are scored from the moment the car passes the first sign to the end of the run; longitudinal"
    );
    if let Some(r) = ours.first() {
        println!(
            "and lateral along the true heading. A consistent filter has mean NEES near 2; the NEES averaged over the"
        );
        println!(
            "{seeds} seeds lies in [{:.2}, {:.2}] at about 95 % of the time steps (Bar-Shalom's Monte-Carlo test).",
            r.nees_band.0, r.nees_band.1
        );
    }
}

/// The comma2k19 segment shipped in the repository (`tests/data/comma2k19/`, MIT licence).
pub const COMMA2K19_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/data/comma2k19");

/// The real drive (`passive-comma2k19`): real CAN + IMU of a Toyota RAV4 on I-280, virtual signs
/// every 42 m with synthetic camera and radar observations, both methods over `seeds` seeds, as
/// demo rows (RMSE over the whole drive, the acquisition from the prior included), plus the
/// medians of dead reckoning and the car's own u-blox GPS. `None` when the data is not there
/// (an installed binary away from the repository).
pub fn comma_rows(
    seeds: u64,
    plots: Option<&Path>,
) -> Result<Option<(Vec<PassiveRow>, f64, UbloxErrors)>> {
    let dir = std::path::Path::new(COMMA2K19_DIR);
    if !dir.exists() {
        return Ok(None);
    }
    let mut rows = Vec::new();
    let mut dr = Vec::new();
    let mut ublox = UbloxErrors::default();
    let mut series = Vec::new();
    for m in [Method::Thesis, Method::Infraloc] {
        let mut rs = Vec::new();
        for seed in 1..=seeds {
            rs.push(run_comma2k19(dir, m, seed)?);
        }
        let col =
            |f: &dyn Fn(&CommaResult) -> f64| median(&mut rs.iter().map(f).collect::<Vec<_>>());
        if m == Method::Infraloc {
            dr = rs.iter().map(|r| r.dead_reckoning.rmse_m).collect();
            // The same for every seed (the fixes are the car's own).
            ublox = rs.first().map(|r| r.ublox).unwrap_or_default();
        }
        if let Some(r) = rs.first() {
            let label = format!("{} method, signs, no GPS", m.name());
            series.push(Series { label, points: r.error_series.with_signs.clone() });
            if m == Method::Infraloc {
                let e = &r.error_series;
                let dr = "dead reckoning (CAN + IMU)".to_string();
                series.push(Series { label: dr, points: e.dead_reckoning.clone() });
                let gps = "the car's u-blox GPS".to_string();
                series.push(Series { label: gps, points: e.ublox.clone() });
            }
        }
        let mph = rs.first().map_or(0.0, |r| r.distance_m / r.duration_s / MPS_PER_MPH);
        rows.push(PassiveRow {
            scenario: "passive-comma2k19".into(),
            speed_mph: mph,
            method: m.name().into(),
            rmse_long_m: col(&|r| r.with_signs.rmse_long_m),
            rmse_lat_m: col(&|r| r.with_signs.rmse_lat_m),
            rmse_horizontal_m: col(&|r| r.with_signs.rmse_m),
            max_long_m: f64::NAN,
            max_lat_m: f64::NAN,
            nees_mean: rs.iter().map(|r| r.with_signs.nees_mean).sum::<f64>() / seeds.max(1) as f64,
            nees_band: (f64::NAN, f64::NAN),
            nees_in_band: f64::NAN,
            crlb_ratio: None,
            thesis_rmse_long_m: f64::NAN,
            thesis_rmse_lat_m: f64::NAN,
            availability: Vec::new(),
            misleading_information_rate: Vec::new(),
            seeds,
        });
    }
    if let Some(dir) = plots {
        let title = "passive-comma2k19, seed 1: horizontal error against the reference pose";
        let path = dir.join("passive-comma2k19.png");
        series_plot(&path, title, ("time (s)", "error (m), log scale"), true, &series)?;
    }
    Ok(Some((rows, median(&mut dr), ublox)))
}

/// Runs the demo and prints the table (or one JSON object with `json`); with `plots`, also
/// writes one error plot per passive scenario into that directory (created if missing). The
/// active experiments and the combined fusion run over `active_seeds` seeds
/// ([`crate::demo_active`]). With `out`, the run directory of [`crate::report`] is written
/// there too: the plots, `demo.json`, the report's figures and `report.html`.
pub fn run(json: bool, plots: Option<&Path>, active_seeds: u64, out: Option<&Path>) -> Result<()> {
    let plots = out.or(plots);
    if let Some(dir) = plots {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let rows = passive_rows(SEEDS, !json, plots)?;
    let comma = comma_rows(SEEDS, plots)?;
    let doppler = thesis_doppler_sensitivity(&default_config()?, SEEDS)?;
    let active = crate::demo_active::active_demo(active_seeds, !json)?;
    if json || out.is_some() {
        let mut rows = rows.clone();
        let mut extra = serde_json::Map::new();
        extra.insert("thesis_doppler_sensitivity".into(), serde_json::to_value(&doppler)?);
        if let Some((c, dr, ublox)) = &comma {
            rows.extend(c.iter().cloned());
            extra.insert("comma2k19_dead_reckoning_rmse_m".into(), serde_json::json!(dr));
            extra.insert("comma2k19_ublox_rmse_m".into(), serde_json::json!(ublox.rmse_m));
            extra.insert("comma2k19_ublox_latency_s".into(), serde_json::json!(ublox.latency_s));
            extra.insert(
                "comma2k19_ublox_latency_corrected_rmse_m".into(),
                serde_json::json!(ublox.latency_corrected_rmse_m),
            );
        }
        let mut obj = serde_json::Map::new();
        obj.insert("passive".into(), serde_json::to_value(&rows)?);
        obj.insert("active".into(), serde_json::to_value(&active.active)?);
        obj.insert("combined".into(), serde_json::to_value(&active.combined)?);
        obj.extend(extra);
        let obj = serde_json::Value::Object(obj);
        if let Some(dir) = out {
            let path = dir.join(crate::report::DEMO_JSON);
            infraloc_io::atomic::write_atomic(
                &path,
                serde_json::to_string_pretty(&obj)?.as_bytes(),
            )?;
            crate::report::figures(dir, &obj, SEEDS)?;
            crate::report::write_report(dir)?;
        }
        if json {
            println!("{obj}");
            return Ok(());
        }
    }
    if !json {
        print_table(&rows);
        println!();
        println!(
            "The thesis method's radar at 30-40 mph depends on one assumed figure, the chirp's maximum"
        );
        println!("unambiguous radial speed (median of {SEEDS} seeds):");
        for r in &doppler {
            println!(
                "  {:<14} limit {:>4.0} m/s: long {:.3} m, lat {:.3} m, {:.0} radar fixes",
                r.scenario, r.max_unambiguous_speed_mps, r.rmse_long_m, r.rmse_lat_m, r.radar_fixes
            );
        }
        if let Some((c, dr, ublox)) = comma {
            println!();
            println!(
                "A real drive, GPS-denied (passive-comma2k19): Toyota RAV4 on I-280, 60 s, 1 km, real CAN + IMU,"
            );
            println!(
                "virtual signs every 42 m with synthetic camera/radar; horizontal RMSE over the whole drive (m), median of {SEEDS} seeds"
            );
            for r in &c {
                println!(
                    "  {:<28} {:.3}  (long {:.3}, lat {:.3})",
                    format!("{} method", r.method),
                    r.rmse_horizontal_m,
                    r.rmse_long_m,
                    r.rmse_lat_m
                );
            }
            println!("  {:<28} {:.3}", "dead reckoning (CAN + IMU)", dr);
            println!("  {:<28} {:.3}", "the car's u-blox GPS", ublox.rmse_m);
            println!(
                "  {:<28} {:.3}  (its {:.0} ms latency removed, fitted against the reference)",
                "  ... latency-corrected",
                ublox.latency_corrected_rmse_m,
                1e3 * ublox.latency_s
            );
        }
        println!();
        crate::demo_active::print(&active);
    }
    Ok(())
}

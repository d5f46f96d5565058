//! Runs passive scenarios over seeds 1..=N with the infraloc method and prints, per scenario,
//! the medians over seeds (a development aid for the realistic-world work of issue 8).
//!
//! `cargo run -p infraloc-eval --example passive_sweep -- [--seeds N] [--selfcal | --no-selfcal]
//!  [--no-hold] [--pinhole] [--no-stamps] SCENARIO...`
//!
//! `--selfcal` / `--no-selfcal` switch `[self_calibration] enabled` of the embedded
//! configuration, `--no-hold` its `hold_until_tracking`; `--pinhole` drops its `sign_camera.dist` (the estimator before it undistorted
//! the boxes); `--no-stamps` zeroes the scenario's `[realism] stamp_offset_sigma_s` (a
//! diagnostic: what is left without the stamp offsets). Columns: median longitudinal / lateral RMSE (m), the worst seed's horizontal
//! RMSE (m) and its seed, the median availability, the median and worst misleading-information
//! rate, the mean NEES.

use infraloc_core::passive::Method;
use infraloc_eval::passive::{default_config, median, run_on};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut seeds = 20u64;
    let mut names = Vec::new();
    let mut cfg = default_config()?;
    let mut no_stamps = false;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--seeds" => seeds = args.next().ok_or("--seeds N")?.parse()?,
            "--selfcal" => cfg.self_calibration.enabled = true,
            "--no-selfcal" => cfg.self_calibration.enabled = false,
            "--no-stamps" => no_stamps = true,
            "--no-hold" => cfg.self_calibration.hold_until_tracking = false,
            "--pinhole" => {
                if let Some(c) = cfg.sign_camera.as_mut() {
                    c.dist = [0.0; 5];
                }
            }
            _ => names.push(a),
        }
    }
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(2);
    for name in &names {
        let seed_list: Vec<u64> = (1..=seeds).collect();
        let results: Vec<_> = std::thread::scope(|s| {
            let chunks: Vec<_> = seed_list
                .chunks(seed_list.len().div_ceil(threads))
                .map(|chunk| {
                    let cfg = &cfg;
                    s.spawn(move || {
                        chunk
                            .iter()
                            .map(|&seed| {
                                let sc = infraloc_sim::Scenario::embedded(name).and_then(|sc| {
                                    let mut c = sc.with_seed(seed).config().clone();
                                    if no_stamps {
                                        c.realism.stamp_offset_sigma_s = 0.0;
                                    }
                                    infraloc_sim::Scenario::from_config(c)
                                });
                                sc.map_err(|e| e.to_string()).and_then(|sc| {
                                    let out = infraloc_sim::simulate(&sc);
                                    run_on(&out, name, seed, Method::Infraloc, cfg)
                                        .map_err(|e| e.to_string())
                                })
                            })
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            chunks.into_iter().flat_map(|h| h.join().expect("worker")).collect()
        });
        let ok: Vec<_> = results.into_iter().collect::<Result<_, _>>()?;
        let mut long: Vec<f64> = ok.iter().map(|r| r.errors.rmse_long_m).collect();
        let mut lat: Vec<f64> = ok.iter().map(|r| r.errors.rmse_lat_m).collect();
        let horiz =
            |r: &infraloc_eval::passive::RunResult| r.errors.rmse_long_m.hypot(r.errors.rmse_lat_m);
        let worst = ok.iter().max_by(|a, b| horiz(a).total_cmp(&horiz(b))).ok_or("no seeds")?;
        let mut avail: Vec<f64> =
            ok.iter().map(|r| r.integrity.availability.unwrap_or(0.0)).collect();
        let mut mi: Vec<f64> =
            ok.iter().map(|r| r.integrity.misleading_information_rate.unwrap_or(0.0)).collect();
        let mi_max = mi.iter().copied().fold(0.0, f64::max);
        let nees = ok.iter().map(|r| r.errors.nees_mean).sum::<f64>() / ok.len() as f64;
        let bad: Vec<u64> = ok.iter().filter(|r| horiz(r) > 0.5).map(|r| r.seed).collect();
        println!(
            "{name:<26} long {:.4} lat {:.4} worst {:.3} (seed {}) avail {:.3} MI {:.2e} (max {:.2e}) \
             nees {:.2} >0.5m {:?}",
            median(&mut long),
            median(&mut lat),
            horiz(worst),
            worst.seed,
            median(&mut avail),
            median(&mut mi),
            mi_max,
            nees,
            bad
        );
    }
    Ok(())
}

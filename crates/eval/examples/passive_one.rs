//! Runs one passive scenario with both methods and prints the errors, and with `--trace` the
//! error along the run once a second (a development aid).
//!
//! `cargo run --release -p infraloc-eval --example passive_one -- passive-40mph 1 [--trace]`

use infraloc_core::metrics::interpolate_truth;
use infraloc_core::models::bicycle::{PSI, V};
use infraloc_core::passive::Method;
use infraloc_eval::score::score_estimates;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map(String::as_str).unwrap_or("passive-10mph");
    let seed: u64 = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(1);
    let trace = args.iter().any(|a| a == "--trace");
    let cfg = infraloc_eval::passive::default_config()?;
    let out = infraloc_sim::simulate(&infraloc_sim::Scenario::embedded(name)?.with_seed(seed));
    for m in [Method::Thesis, Method::Infraloc] {
        let (r, est) = infraloc_eval::passive::run_on_with_estimates(&out, name, seed, m, &cfg)?;
        println!(
            "{:<9} long {:.3} lat {:.3} (max {:.2}/{:.2}) nees {:.2} n {} start {:?}",
            r.method.name(),
            r.errors.rmse_long_m,
            r.errors.rmse_lat_m,
            r.errors.max_long_m,
            r.errors.max_lat_m,
            r.errors.nees_mean,
            r.errors.samples,
            r.eval_start_s
        );
        println!("  {}", serde_json::to_string(&r.stats)?);
        if trace {
            let scored = score_estimates(&est, &out.truth, None);
            let by_stamp = |stamp| est.iter().find(|e| e.stamp == stamp);
            for s in scored.samples.iter().step_by(10) {
                let (Some(e), Some(t)) =
                    (by_stamp(s.stamp), interpolate_truth(&out.truth, s.stamp))
                else {
                    continue;
                };
                let (sd_long, sd_lat) = s.sigma_long_lat_m.unwrap_or((f64::NAN, f64::NAN));
                println!(
                    "  t {:6.1} x {:7.1} long {:+.3} lat {:+.3} sd {:.3} {:.3} v {:.2}/{:.2} yaw {:+.4} s {:.4}",
                    s.stamp.as_secs_f64(),
                    t.x_m,
                    s.error.long_m,
                    s.error.lat_m,
                    sd_long,
                    sd_lat,
                    e.state.mean[V],
                    t.speed_mps,
                    e.state.mean[PSI] - t.yaw_rad,
                    e.wheel_speed_scale
                );
            }
        }
    }
    Ok(())
}
